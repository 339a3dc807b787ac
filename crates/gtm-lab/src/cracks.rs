//! Crack statistics from the simulation's crack log ([`CrackRecord`], docs/physics.md §6).
//!
//! In the grain texture model a **flat-joint** contact lies inside a grain, so its element
//! breaks are **intra-grain** cracks; a **parallel bond** lies on a grain boundary, so its breaks
//! are **grain-boundary** (inter-grain) cracks. With the break mode (tension/shear) this gives
//! four categories. Counts are also kept per contact-class tag (the tag given when the bond was
//! installed: intra-grain per mineral, grain boundary per mineral pair).

use crate::curve::invalid;
use gtm_core::contact::BreakMode;
use gtm_core::Result;
use gtm_sim::{BondLaw, BreakCounts, CrackRecord};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The four GTM crack categories.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum CrackCategory {
    /// Flat-joint element broken in tension.
    IntraGrainTensile,
    /// Flat-joint element broken in shear.
    IntraGrainShear,
    /// Parallel bond broken in tension.
    GrainBoundaryTensile,
    /// Parallel bond broken in shear.
    GrainBoundaryShear,
}

impl CrackCategory {
    /// All four categories, in output order.
    pub const ALL: [CrackCategory; 4] = [
        CrackCategory::IntraGrainTensile,
        CrackCategory::IntraGrainShear,
        CrackCategory::GrainBoundaryTensile,
        CrackCategory::GrainBoundaryShear,
    ];

    /// Category of a break: `FlatJoint → intra-grain`, `ParallelBond` and `ContactBond → grain
    /// boundary`, then
    /// `Tension → tensile`, `Shear → shear`.
    pub fn of(law: BondLaw, mode: BreakMode) -> Self {
        match (law, mode) {
            (BondLaw::FlatJoint, BreakMode::Tension) => CrackCategory::IntraGrainTensile,
            (BondLaw::FlatJoint, BreakMode::Shear) => CrackCategory::IntraGrainShear,
            (BondLaw::ParallelBond, BreakMode::Tension) => CrackCategory::GrainBoundaryTensile,
            (BondLaw::ParallelBond, BreakMode::Shear) => CrackCategory::GrainBoundaryShear,
            // A contact bond, like a parallel bond, joins two particles at a point.
            (BondLaw::ContactBond, BreakMode::Tension) => CrackCategory::GrainBoundaryTensile,
            (BondLaw::ContactBond, BreakMode::Shear) => CrackCategory::GrainBoundaryShear,
        }
    }

    /// Category of a record, [`CrackCategory::of`]`(record.law, record.mode)`.
    pub fn of_record(record: &CrackRecord) -> Self {
        Self::of(record.law, record.mode)
    }

    /// Name used in outputs.
    pub fn name(self) -> &'static str {
        match self {
            CrackCategory::IntraGrainTensile => "intra_grain_tensile",
            CrackCategory::IntraGrainShear => "intra_grain_shear",
            CrackCategory::GrainBoundaryTensile => "grain_boundary_tensile",
            CrackCategory::GrainBoundaryShear => "grain_boundary_shear",
        }
    }
}

/// Tensile and shear counts of one contact class.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModeCounts {
    /// Breaks in tension.
    pub tensile: u64,
    /// Breaks in shear.
    pub shear: u64,
}

impl ModeCounts {
    /// `tensile + shear`.
    pub fn total(&self) -> u64 {
        self.tensile + self.shear
    }
}

/// Crack counts by category, in total and per contact-class tag.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CrackCounts {
    /// Flat-joint tension breaks.
    pub intra_grain_tensile: u64,
    /// Flat-joint shear breaks.
    pub intra_grain_shear: u64,
    /// Parallel-bond tension breaks.
    pub grain_boundary_tensile: u64,
    /// Parallel-bond shear breaks.
    pub grain_boundary_shear: u64,
    /// All breaks counted.
    pub total: u64,
    /// Per contact-class tag: (tensile, shear).
    pub by_tag: BTreeMap<u32, ModeCounts>,
}

impl CrackCounts {
    /// Counts of all `records`.
    pub fn from_records(records: &[CrackRecord]) -> Self {
        let mut c = CrackCounts::default();
        for r in records {
            c.add(r);
        }
        c
    }

    /// Count one record: its category, the total, and its tag's mode count.
    pub fn add(&mut self, r: &CrackRecord) {
        match CrackCategory::of_record(r) {
            CrackCategory::IntraGrainTensile => self.intra_grain_tensile += 1,
            CrackCategory::IntraGrainShear => self.intra_grain_shear += 1,
            CrackCategory::GrainBoundaryTensile => self.grain_boundary_tensile += 1,
            CrackCategory::GrainBoundaryShear => self.grain_boundary_shear += 1,
        }
        self.total += 1;
        let t = self.by_tag.entry(r.tag).or_default();
        match r.mode {
            BreakMode::Tension => t.tensile += 1,
            BreakMode::Shear => t.shear += 1,
        }
    }

    /// Count of one category.
    pub fn category(&self, c: CrackCategory) -> u64 {
        match c {
            CrackCategory::IntraGrainTensile => self.intra_grain_tensile,
            CrackCategory::IntraGrainShear => self.intra_grain_shear,
            CrackCategory::GrainBoundaryTensile => self.grain_boundary_tensile,
            CrackCategory::GrainBoundaryShear => self.grain_boundary_shear,
        }
    }

    /// Intra-grain (flat-joint) cracks: tensile + shear.
    pub fn intra_grain(&self) -> u64 {
        self.intra_grain_tensile + self.intra_grain_shear
    }

    /// Grain-boundary (parallel-bond) cracks: tensile + shear.
    pub fn grain_boundary(&self) -> u64 {
        self.grain_boundary_tensile + self.grain_boundary_shear
    }

    /// Tensile cracks of both laws.
    pub fn tensile(&self) -> u64 {
        self.intra_grain_tensile + self.grain_boundary_tensile
    }

    /// Shear cracks of both laws.
    pub fn shear(&self) -> u64 {
        self.intra_grain_shear + self.grain_boundary_shear
    }

    /// Consistency check: the four categories sum to `total`, and the per-tag counts sum to
    /// `total` with per-tag tensile/shear sums equal to [`tensile`](Self::tensile) /
    /// [`shear`](Self::shear). Errors name the sum that disagrees.
    pub fn check(&self) -> Result<()> {
        let cats: u64 = CrackCategory::ALL.iter().map(|&c| self.category(c)).sum();
        if cats != self.total {
            return Err(invalid(
                "crack_counts.total",
                self.total,
                format!("the four categories sum to {cats}"),
            ));
        }
        let tt: u64 = self.by_tag.values().map(|m| m.tensile).sum();
        let ts: u64 = self.by_tag.values().map(|m| m.shear).sum();
        if tt != self.tensile() || ts != self.shear() {
            return Err(invalid(
                "crack_counts.by_tag",
                format!("{tt} tensile, {ts} shear"),
                format!(
                    "the categories give {} tensile, {} shear",
                    self.tensile(),
                    self.shear()
                ),
            ));
        }
        Ok(())
    }

    /// Whether the counts agree with the simulation's always-kept [`BreakCounts`]
    /// (flat joint ↔ intra-grain, parallel and contact bonds ↔ grain boundary, mode by mode).
    pub fn matches_break_counts(&self, b: &BreakCounts) -> bool {
        self.intra_grain_tensile == b.flat_joint_tension
            && self.intra_grain_shear == b.flat_joint_shear
            && self.grain_boundary_tensile == b.parallel_bond_tension + b.contact_bond_tension
            && self.grain_boundary_shear == b.parallel_bond_shear + b.contact_bond_shear
            && self.total == b.total()
    }
}

/// A point on the simulation clock.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum CrackClock {
    /// Simulated time \[s\]: counts records with `time_s ≤ t`.
    Time(f64),
    /// Step: counts records with `step ≤ n`.
    Step(u64),
}

impl CrackClock {
    fn includes(self, r: &CrackRecord) -> bool {
        match self {
            CrackClock::Time(t) => r.time_s <= t,
            CrackClock::Step(s) => r.step <= s,
        }
    }
}

/// Crack counts up to (inclusive) a time or step: [`CrackCounts::from_records`] of the records
/// with `time_s ≤ t` (or `step ≤ n`). The records need not be sorted.
pub fn counts_until(records: &[CrackRecord], until: CrackClock) -> CrackCounts {
    let mut c = CrackCounts::default();
    for r in records.iter().filter(|r| until.includes(r)) {
        c.add(r);
    }
    c
}

/// Cumulative total crack count at each sample step: `n_i = #{records with step ≤ steps[i]}`
/// (the `crack_count` column of a [`crate::TestCurve`]). Records need not be sorted;
/// O((n + m) log n).
pub fn crack_count_at_steps(records: &[CrackRecord], steps: &[u64]) -> Vec<u64> {
    let mut s: Vec<u64> = records.iter().map(|r| r.step).collect();
    s.sort_unstable();
    steps
        .iter()
        .map(|&k| s.partition_point(|&x| x <= k) as u64)
        .collect()
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use gtm_core::Vec3;

    /// A crack record with only step, law, mode and tag set (shared with the report tests).
    pub(crate) fn rec(step: u64, law: BondLaw, mode: BreakMode, tag: u32) -> CrackRecord {
        CrackRecord {
            time_s: step as f64 * 1e-7,
            step,
            law,
            contact: 0,
            particles: [0, 1],
            position_m: Vec3::ZERO,
            normal: Vec3::X,
            radius_m: 1e-4,
            mode,
            element: 0,
            tag,
            sigma_pa: 0.0,
            tau_pa: 0.0,
            strength_pa: 0.0,
            energy_j: 0.0,
        }
    }

    /// 3 FJ tension (tag 1), 2 FJ shear (tag 1), 4 PB tension (tag 7), 1 PB shear (tag 7),
    /// 1 PB shear (tag 9); steps 10..=110, deliberately shuffled.
    fn sample() -> Vec<CrackRecord> {
        use BondLaw::*;
        use BreakMode::*;
        vec![
            rec(50, FlatJoint, Tension, 1),
            rec(10, FlatJoint, Tension, 1),
            rec(110, ParallelBond, Shear, 9),
            rec(20, FlatJoint, Tension, 1),
            rec(30, FlatJoint, Shear, 1),
            rec(40, ParallelBond, Tension, 7),
            rec(60, ParallelBond, Tension, 7),
            rec(70, FlatJoint, Shear, 1),
            rec(80, ParallelBond, Tension, 7),
            rec(90, ParallelBond, Tension, 7),
            rec(100, ParallelBond, Shear, 7),
        ]
    }

    #[test]
    fn categories_follow_law_and_mode() {
        use BondLaw::*;
        use BreakMode::*;
        assert_eq!(
            CrackCategory::of(FlatJoint, Tension),
            CrackCategory::IntraGrainTensile
        );
        assert_eq!(
            CrackCategory::of(FlatJoint, Shear),
            CrackCategory::IntraGrainShear
        );
        assert_eq!(
            CrackCategory::of(ParallelBond, Tension),
            CrackCategory::GrainBoundaryTensile
        );
        assert_eq!(
            CrackCategory::of(ParallelBond, Shear),
            CrackCategory::GrainBoundaryShear
        );
        let names: Vec<_> = CrackCategory::ALL.iter().map(|c| c.name()).collect();
        assert_eq!(names.len(), 4);
        assert!(names.iter().all(|n| !n.is_empty()));
    }

    #[test]
    fn counts_add_up_and_match_per_class() {
        let c = CrackCounts::from_records(&sample());
        assert_eq!(c.intra_grain_tensile, 3);
        assert_eq!(c.intra_grain_shear, 2);
        assert_eq!(c.grain_boundary_tensile, 4);
        assert_eq!(c.grain_boundary_shear, 2);
        assert_eq!(c.total, 11);
        assert_eq!(c.intra_grain(), 5);
        assert_eq!(c.grain_boundary(), 6);
        assert_eq!(c.tensile(), 7);
        assert_eq!(c.shear(), 4);
        assert_eq!(c.by_tag.len(), 3);
        assert_eq!(
            c.by_tag[&1],
            ModeCounts {
                tensile: 3,
                shear: 2
            }
        );
        assert_eq!(
            c.by_tag[&7],
            ModeCounts {
                tensile: 4,
                shear: 1
            }
        );
        assert_eq!(
            c.by_tag[&9],
            ModeCounts {
                tensile: 0,
                shear: 1
            }
        );
        assert_eq!(
            c.by_tag.values().map(ModeCounts::total).sum::<u64>(),
            c.total
        );
        c.check().unwrap();
        // agrees with the simulation's own counter fed the same breaks
        let mut b = BreakCounts::default();
        for r in sample() {
            b.count(r.law, r.mode);
        }
        assert!(c.matches_break_counts(&b));
        b.count(BondLaw::FlatJoint, BreakMode::Shear);
        assert!(!c.matches_break_counts(&b));
    }

    #[test]
    fn check_catches_inconsistent_counts() {
        let mut c = CrackCounts::from_records(&sample());
        c.total += 1;
        assert!(c.check().unwrap_err().to_string().contains("total"));
        let mut c = CrackCounts::from_records(&sample());
        c.by_tag.get_mut(&7).unwrap().tensile -= 1;
        assert!(c.check().unwrap_err().to_string().contains("by_tag"));
        CrackCounts::default().check().unwrap();
    }

    #[test]
    fn counts_over_time_and_steps() {
        let r = sample();
        let c = counts_until(&r, CrackClock::Step(45));
        assert_eq!(c.total, 4); // steps 10, 20, 30, 40
        assert_eq!(c.intra_grain_tensile, 2);
        assert_eq!(c.intra_grain_shear, 1);
        assert_eq!(c.grain_boundary_tensile, 1);
        c.check().unwrap();
        let t = counts_until(&r, CrackClock::Time(45.0 * 1e-7));
        assert_eq!(t, c);
        assert_eq!(
            counts_until(&r, CrackClock::Step(5)),
            CrackCounts::default()
        );
        assert_eq!(counts_until(&r, CrackClock::Step(110)).total, 11); // inclusive
        assert_eq!(
            crack_count_at_steps(&r, &[0, 10, 45, 100, 200]),
            vec![0, 1, 4, 10, 11]
        );
    }
}
