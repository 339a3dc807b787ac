//! Bonding: the bond rule, the installation of bonds on the contacts of a packing, the bond
//! strengths (for the scatter), and the intact bonds.

use super::Simulation;
use crate::bucket::Bucket;
use crate::laws::{
    BondBuckets, BondChoice, BondCounts, BondLaw, BondVisitor, BondVisitorMut, PendingBonds,
    StoredBond,
};
use gtm_contact::{BondStrength, FlatJointParams, LinearParams, LinearState, ScatteredStrengths};
use gtm_core::contact::{ContactFrame, StoredFrame};
use gtm_core::error::require_range;
use gtm_core::{GtmError, Real, Result};

/// A particle–particle contact offered for bonding by [`Simulation::install_bonds`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BondCandidate {
    /// Piece 1 (the lower id).
    pub i: usize,
    /// Piece 2.
    pub j: usize,
    /// Radii `[R_i, R_j]` of the two particles \[m\].
    pub radius: [Real; 2],
    /// Material indices of the two particles (into [`Simulation::materials`]).
    pub material: [u32; 2],
    /// Mineral ids of the two particles (`ParticleStore::mineral`).
    pub mineral: [u32; 2],
    /// Contact gap `|x_j − x_i| − R_i − R_j` \[m\] (negative when overlapping).
    pub gap: Real,
    /// The linear parameters the contact has from its materials.
    pub linear: LinearParams,
}

/// Chooses the bond of each contact offered by [`Simulation::install_bonds`]: `Ok(Some((bond,
/// tag)))` installs `bond` with class tag `tag` (kept in the crack log), `Ok(None)` leaves the
/// contact frictional, and an error stops the installation (nothing is installed) and is
/// returned by `install_bonds`.
///
/// A closure `|c: &BondCandidate| -> Result<Option<(BondChoice, u32)>>` is a bond rule.
pub trait BondRule {
    /// The bond of contact `c`, if any.
    fn choose(&mut self, c: &BondCandidate) -> Result<Option<(BondChoice, u32)>>;
}

impl<F: FnMut(&BondCandidate) -> Result<Option<(BondChoice, u32)>>> BondRule for F {
    fn choose(&mut self, c: &BondCandidate) -> Result<Option<(BondChoice, u32)>> {
        self(c)
    }
}

/// Hands every bond's scattered strengths to a callback, bucket by bucket.
struct Strengths<'f, F>(&'f mut F);

impl<F: FnMut(BondLaw, usize, ScatteredStrengths<'_>)> BondVisitorMut for Strengths<'_, F> {
    fn visit<L: StoredBond>(&mut self, b: &mut Bucket<L>) {
        for (c, p) in b.params.iter_mut().enumerate() {
            (self.0)(L::LAW, c, L::strengths_mut(p));
        }
    }
}

/// Collects the intact bonds of every bucket.
#[derive(Default)]
struct Intact {
    counts: BondCounts,
    pairs: Vec<(BondLaw, [u32; 2])>,
    keep_pairs: bool,
}

impl BondVisitor for Intact {
    fn visit<L: StoredBond>(&mut self, b: &Bucket<L>) {
        for (c, pair) in b.pairs.iter().enumerate() {
            if L::is_bonded(&b.params[c], &b.state[c]) {
                *self.counts.get_mut(L::LAW) += 1;
                if self.keep_pairs {
                    self.pairs.push((L::LAW, *pair));
                }
            }
        }
    }
}

impl BondBuckets {
    /// The sorted keys of every bonded pair.
    pub(crate) fn sorted_keys(&self) -> Vec<[u32; 2]> {
        let mut keys: Vec<[u32; 2]> = self
            .pairs()
            .iter()
            .flat_map(|p| p.iter().copied())
            .collect();
        keys.sort_unstable();
        keys
    }
}

impl Simulation {
    /// Install bonds (docs/physics.md §5 step 4): every particle–particle contact whose gap is at or
    /// below `installation_gap` \[m\] is offered to `rule` ([`BondRule`]), which returns the bond
    /// to install and its class tag, or `None` to leave the contact frictional. A chosen contact
    /// leaves the frictional bucket (its linear force is kept by a parallel bond or a contact
    /// bond, as PFC does); bonds start stress-free. Contacts that form later are frictional with
    /// the material's linear law. Returns the number of bonds installed per law.
    ///
    /// # Errors
    /// `installation_gap` when it is not finite or exceeds the Verlet skin; the first error of
    /// `rule` or of a chosen bond's parameters (named): nothing is installed then.
    pub fn install_bonds(
        &mut self,
        installation_gap: Real,
        mut rule: impl BondRule,
    ) -> Result<BondCounts> {
        require_range(
            "installation_gap",
            installation_gap,
            -Real::INFINITY,
            self.skin,
        )
        .map_err(|_| {
            GtmError::invalid(
                "installation_gap",
                installation_gap,
                format!(
                    "must be finite and at most the Verlet skin {:e} m",
                    self.skin
                ),
            )
        })?;
        self.rebuild_contacts()?;
        let p = &self.particles;
        let mut pending = PendingBonds::default();
        for c in 0..self.linear.len() {
            let pair = self.linear.pairs[c];
            let (i, j) = (pair[0] as usize, pair[1] as usize);
            let d = p.pos[j] - p.pos[i];
            let gap = d.length() - p.radius[i] - p.radius[j];
            if gap > installation_gap {
                continue;
            }
            let cand = BondCandidate {
                i,
                j,
                radius: [p.radius[i], p.radius[j]],
                material: [p.material[i], p.material[j]],
                mineral: [p.mineral[i], p.mineral[j]],
                gap,
                linear: self.linear.params[c],
            };
            let Some((choice, tag)) = rule.choose(&cand)? else {
                continue;
            };
            let lin_state: LinearState = self.linear.state[c];
            let frame: StoredFrame = if lin_state.active {
                self.linear.frame[c]
            } else {
                ContactFrame::from_normal(d.normalize()).into()
            };
            choice.queue(&mut pending, pair, lin_state, gap, frame, tag)?;
        }
        let counts = self.bonds.merge(pending);
        self.bonded_keys = self.bonds.sorted_keys();
        self.rebuild_contacts()?;
        Ok(counts)
    }

    /// Bond every contact whose gap is at or below `installation_gap` \[m\] with the same
    /// flat joint (via [`Simulation::install_bonds`]): effective modulus `modulus_pa`, stiffness
    /// ratio `stiffness_ratio`, friction `friction`, `strength`, `N_r = 1`, `N_α = 3`, radius
    /// multiplier 1, bonded, tag 0; `kn = E/(R_i + R_j)` per contact from its radii. The bonded
    /// one-material block of tests and examples. Returns the flat joints installed.
    ///
    /// # Errors
    /// An invalid flat-joint parameter (named) or installation gap.
    pub fn install_uniform_flat_joints(
        &mut self,
        installation_gap: Real,
        modulus_pa: Real,
        stiffness_ratio: Real,
        friction: Real,
        strength: BondStrength,
    ) -> Result<usize> {
        let counts = self.install_bonds(installation_gap, |c: &BondCandidate| {
            let p = FlatJointParams::ball_ball(
                &gtm_contact::FlatJointProperties {
                    modulus_pa,
                    stiffness_ratio,
                    radius_multiplier: 1.0,
                    friction,
                    strength,
                    radial_elements: 1,
                    circumferential_elements: 3,
                    microstructure: gtm_contact::Microstructure::Bonded,
                },
                c.radius[0],
                c.radius[1],
            )?;
            Ok(Some((BondChoice::FlatJoint(p), 0)))
        })?;
        Ok(counts.flat_joint)
    }

    /// Mutable access to the strengths of the bonded contacts (for strength scatter): calls `f`
    /// with the law, the contact's index in its bucket and its strengths
    /// ([`gtm_contact::BondedLaw::strengths_mut`]) for every bond, bucket by bucket in
    /// registration order (parallel bonds, flat joints, contact bonds), each in pair order.
    pub fn for_each_bond_strength(
        &mut self,
        mut f: impl FnMut(BondLaw, usize, ScatteredStrengths<'_>),
    ) {
        self.bonds.visit_mut(&mut Strengths(&mut f));
    }

    /// Intact bonds per law (a flat joint counts while any element is bonded).
    pub fn intact_bonds(&self) -> BondCounts {
        let mut v = Intact::default();
        self.bonds.visit(&mut v);
        v.counts
    }

    /// The pairs `[i, j]` of the intact bonds with their law, bucket by bucket in registration
    /// order, each in pair order.
    pub fn intact_bonded_pairs(&self) -> Vec<(BondLaw, [u32; 2])> {
        let mut v = Intact {
            keep_pairs: true,
            ..Default::default()
        };
        self.bonds.visit(&mut v);
        v.pairs
    }

    /// Bonds per law, intact or broken (every contact of the bonded buckets).
    pub fn bond_counts(&self) -> BondCounts {
        let mut c = BondCounts::default();
        for (law, n) in BondLaw::ALL.iter().zip(self.bonds.lens()) {
            *c.get_mut(*law) = n;
        }
        c
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::SimSettings;
    use gtm_contact::ContactBondParams;
    use gtm_core::contact::BreakMode;
    use gtm_core::particles::{Motion, ParticleStore};
    use gtm_core::Vec3;

    const R: Real = 1e-3;

    /// Three spheres along x, 1 nm apart.
    fn chain3() -> Simulation {
        let mut p = ParticleStore::new();
        for i in 0..3 {
            p.push(
                Vec3::new(i as Real * (2.0 * R + 1e-9), 0.0, 0.0),
                R,
                2650.0,
                0,
            )
            .unwrap();
        }
        let mat = crate::sim::tests::material(1e9);
        let settings = SimSettings {
            record_cracks: true,
            ..Default::default()
        };
        Simulation::new(p, vec![mat], vec![], settings).unwrap()
    }

    /// Contact bonds installed by a rule (from the candidate's radii and linear part) carry
    /// tension `k_n δ` until the tensile strength; the pulled pair breaks in tension, the other
    /// stays intact, and the crack log, the break counts and the intact bonds say so.
    #[test]
    fn contact_bonds_from_a_rule_break_one_pulled_pair() {
        let fc = 0.05; // N
        let mut sim = chain3();
        let installed = sim
            .install_bonds(1e-8, |c: &BondCandidate| {
                let [ri, rj] = c.radius;
                let p = ContactBondParams::ball_ball(c.linear, ri, rj, fc, 10.0 * fc)?;
                Ok(Some((BondChoice::ContactBond(p), 5)))
            })
            .unwrap();
        assert_eq!(installed.contact_bond, 2);
        assert_eq!(installed.total(), 2);
        assert_eq!(sim.intact_bonds().contact_bond, 2);
        assert!(
            sim.linear_contacts().is_empty(),
            "bonded pairs leave the frictional bucket"
        );
        // Hold particles 0 and 1, pull particle 2 along +x.
        sim.particles.motion = vec![Motion::Prescribed; 3];
        sim.particles.vel[2] = Vec3::new(1e-3, 0.0, 0.0);
        let off = sim.output_offsets()[4];
        let kn = sim.contact_bonds().params[1].linear.kn;
        let mut max_tension: Real = 0.0;
        let g_r = sim.contact_bonds().state[1].reference_gap;
        assert!(
            (g_r - 1e-9).abs() < 1e-15,
            "stress-free across the installation gap"
        );
        for _ in 0..100_000 {
            // The force pass sees the positions at the start of the step.
            let gap = (sim.particles.pos[2] - sim.particles.pos[1]).length() - 2.0 * R;
            sim.step().unwrap();
            if sim.breaks.total() > 0 {
                break;
            }
            let o = sim.contact_outputs()[off + 1];
            let normal_force = o.force.dot(sim.contact_bonds().frame[1].n);
            // Tension k_n (g − g_r): the force on piece 2 points back along −n.
            let want = kn * (gap - g_r);
            assert!((-normal_force - want).abs() <= 1e-9 * want + 1e-15);
            max_tension = max_tension.max(-normal_force);
        }
        assert!(max_tension > 0.9 * fc && max_tension < fc, "{max_tension}");
        assert_eq!(sim.breaks.contact_bond_tension, 1);
        assert_eq!(sim.breaks.total(), 1);
        let c = sim.cracks[0];
        assert_eq!(
            (c.law, c.mode, c.particles, c.tag),
            (BondLaw::ContactBond, BreakMode::Tension, [1, 2], 5)
        );
        assert_eq!(sim.intact_bonds().contact_bond, 1);
        assert_eq!(
            sim.intact_bonded_pairs(),
            vec![(BondLaw::ContactBond, [0, 1])]
        );
        assert_eq!(
            sim.bond_counts().contact_bond,
            2,
            "a broken bond stays in its bucket"
        );
        // Broken and apart: no tension any more.
        sim.run(10).unwrap();
        assert_eq!(sim.contact_outputs()[off + 1].force, Vec3::ZERO);
    }

    /// An error of the rule stops the installation: nothing is installed and the error is
    /// returned.
    #[test]
    fn a_rule_error_installs_nothing() {
        let mut sim = chain3();
        let e = sim
            .install_bonds(1e-8, |c: &BondCandidate| {
                let p = ContactBondParams::ball_ball(c.linear, R, R, -1.0, 1.0)?;
                Ok(Some((BondChoice::ContactBond(p), 0)))
            })
            .unwrap_err();
        assert!(
            e.to_string().contains("contact_bond.tensile_strength"),
            "{e}"
        );
        assert_eq!(sim.bond_counts().total(), 0);
    }

    /// The strength callback sees every bond with its law, in bucket order.
    #[test]
    fn bond_strengths_are_visited_per_law() {
        let mut sim = chain3();
        sim.install_bonds(1e-8, |c: &BondCandidate| {
            let p = ContactBondParams::ball_ball(c.linear, R, R, 1.0, 2.0)?;
            Ok(Some((BondChoice::ContactBond(p), 0)))
        })
        .unwrap();
        let mut seen = Vec::new();
        sim.for_each_bond_strength(|law, c, s| {
            seen.push((law, c, *s.tensile, *s.shear));
            *s.tensile *= 3.0;
        });
        assert_eq!(
            seen,
            vec![
                (BondLaw::ContactBond, 0, 1.0, 2.0),
                (BondLaw::ContactBond, 1, 1.0, 2.0)
            ]
        );
        assert_eq!(sim.contact_bonds().params[0].tensile_strength, 3.0);
    }
}
