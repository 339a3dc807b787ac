//! Reading a checkpoint back: the envelope ([`crate::envelope`], magic [`SIM_MAGIC`]) and the
//! checks of the decoded state before anything indexes with it.
//!
//! A checkpoint comes from a disk and may be truncated, damaged or written by hand; the
//! envelope's checksum refuses the first two. What passes is checked here as a whole: every
//! array of a bucket has one entry per contact, every particle and wall index is in range, the
//! ball–ball pairs are ordered `i < j` and every bucket is sorted as the merge at a rebuild
//! expects, the bonded keys are those of the bonded buckets, the contact parameters and
//! materials are valid, the time step, skin and times are finite and positive where they must
//! be, and no value anywhere is NaN. Each error names the place
//! (`checkpoint: fjoint.pairs[3]`, `checkpoint: walls[1].shape.normal`, ...).

use super::Simulation;
use crate::bucket::Bucket;
use crate::laws::{BondVisitor, StoredBond};
use crate::wall::WallArea;
use gtm_core::contact::ContactLaw;
use gtm_core::error::{require_non_negative, require_positive};
use gtm_core::{GtmError, Result};

/// Magic of a [`Simulation::checkpoint`]: format version 2 (version 1 had no contact-bond
/// bucket).
pub const SIM_MAGIC: &[u8; 8] = b"GTMSIM02";

fn bad(field: impl Into<String>, value: impl std::fmt::Display, reason: &str) -> GtmError {
    GtmError::invalid(format!("checkpoint: {}", field.into()), value, reason)
}

/// Every array of `b` has one entry per pair, and every pair is in range and ordered.
fn check_bucket<L: ContactLaw>(
    name: &str,
    b: &Bucket<L>,
    first_max: usize,
    second_max: usize,
    ball_ball: bool,
) -> Result<()> {
    let n = b.pairs.len();
    let lens = [b.params.len(), b.state.len(), b.frame.len(), b.tag.len()];
    if lens.iter().any(|&l| l != n) {
        return Err(bad(
            format!("{name}.params/state/frame/tag"),
            format!("{lens:?}"),
            &format!("every array of the bucket must have one entry per pair ({n})"),
        ));
    }
    for (c, p) in b.pairs.iter().enumerate() {
        let ok = (p[0] as usize) < first_max
            && (p[1] as usize) < second_max
            && (!ball_ball || p[0] < p[1]);
        if !ok {
            return Err(bad(
                format!("{name}.pairs[{c}]"),
                format!("{p:?}"),
                &if ball_ball {
                    format!("must be two particles i < j below {first_max}")
                } else {
                    format!("must be a particle below {first_max} and a wall below {second_max}")
                },
            ));
        }
    }
    // Sorted as the rebuild's merge expects: by pair, or by (wall, particle) for walls.
    let key = |p: &[u32; 2]| {
        if ball_ball {
            (p[0], p[1])
        } else {
            (p[1], p[0])
        }
    };
    if let Some(c) = b.pairs.windows(2).position(|w| key(&w[0]) >= key(&w[1])) {
        return Err(bad(
            format!("{name}.pairs[{}]", c + 1),
            format!("{:?}", b.pairs[c + 1]),
            "the pairs must be sorted without repeats",
        ));
    }
    for (c, f) in b.frame.iter().enumerate() {
        let unit = |v: gtm_core::Vec3| (v.length() - 1.0).abs() < 1e-6;
        let orthogonal = f.n.dot(f.s).abs() < 1e-6;
        if !(unit(f.n) && unit(f.s) && orthogonal) {
            return Err(bad(
                format!("{name}.frame[{c}]"),
                format!("n {}, s {}", f.n, f.s),
                "must be two orthonormal axes n, s (t = n x s)",
            ));
        }
    }
    Ok(())
}

/// Checks every bonded bucket: its arrays and pairs ([`check_bucket`]), its parameters
/// ([`gtm_contact::BondedLaw::validate`]) and states ([`gtm_contact::BondedLaw::check_state`]).
struct CheckBonded {
    n: usize,
    result: Result<()>,
}

impl BondVisitor for CheckBonded {
    fn visit<L: StoredBond>(&mut self, b: &Bucket<L>) {
        if self.result.is_err() {
            return;
        }
        self.result = check_bucket(L::BUCKET, b, self.n, self.n, true).and_then(|()| {
            for (c, (prm, st)) in b.params.iter().zip(&b.state).enumerate() {
                L::validate(prm).map_err(|e| prefix(e, &format!("{}.params[{c}]", L::BUCKET)))?;
                L::check_state(prm, st)
                    .map_err(|e| prefix(e, &format!("{}.state[{c}]", L::BUCKET)))?;
            }
            Ok(())
        });
    }
}

impl Simulation {
    /// Check a decoded checkpoint before it is used (see the module docs).
    pub(super) fn check_restored(&self) -> Result<()> {
        if let Some(path) = gtm_core::finite::first_nan(self) {
            return Err(bad(path, "NaN", "a checkpoint holds no NaN"));
        }
        let p = &self.particles;
        p.validate().map_err(|e| match e {
            GtmError::InvalidInput {
                field,
                value,
                reason,
            } => bad(field, value, &reason),
            e => e,
        })?;
        let n = p.len();
        if n > u32::MAX as usize {
            return Err(bad("particles", n, "more particles than u32 ids"));
        }
        for (k, m) in self.materials.iter().enumerate() {
            m.validate(&format!("checkpoint: materials[{k}]"))?;
        }
        for i in 0..n {
            require_positive(&format!("checkpoint: particles[{i}].inertia"), p.inertia[i])?;
            if p.material[i] as usize >= self.materials.len() {
                return Err(bad(
                    format!("particles[{i}].material"),
                    p.material[i],
                    &format!("there are only {} materials", self.materials.len()),
                ));
            }
        }
        self.settings.validate("checkpoint: settings")?;
        for (k, w) in self.walls.iter().enumerate() {
            let f = format!("checkpoint: walls[{k}].shape");
            let v = w.shape.validated(&f)?;
            if v != w.shape {
                return Err(bad(
                    format!("walls[{k}].shape"),
                    format!("{:?}", w.shape),
                    "its direction must be a unit vector",
                ));
            }
            w.motion
                .validate(&format!("checkpoint: walls[{k}].motion"))?;
            let m = &w.material;
            require_positive(
                &format!("checkpoint: walls[{k}].material.effective_modulus"),
                m.effective_modulus,
            )?;
            require_positive(
                &format!("checkpoint: walls[{k}].material.stiffness_ratio"),
                m.stiffness_ratio,
            )?;
            require_non_negative(
                &format!("checkpoint: walls[{k}].material.friction"),
                m.friction,
            )?;
            if let WallArea::Fixed(a) = w.area {
                require_positive(&format!("checkpoint: walls[{k}].area"), a)?;
            }
        }
        let nw = self.walls.len();
        if nw > u32::MAX as usize {
            return Err(bad("walls", nw, "more walls than u32 ids"));
        }
        require_positive("checkpoint: dt", self.dt)?;
        require_positive("checkpoint: dt_critical", self.dt_critical)?;
        require_positive("checkpoint: skin", self.skin)?;
        require_non_negative("checkpoint: time", self.time)?;
        if self.ref_pos.len() != n {
            return Err(bad(
                "ref_pos",
                self.ref_pos.len(),
                &format!("must hold one position per particle ({n})"),
            ));
        }
        if let Some(i) = self.ref_pos.iter().position(|x| !x.is_finite()) {
            return Err(bad(
                format!("ref_pos[{i}]"),
                self.ref_pos[i],
                "must be finite",
            ));
        }
        if self.ref_walls.len() != nw {
            return Err(bad(
                "ref_walls",
                self.ref_walls.len(),
                &format!("must hold one shape per wall ({nw})"),
            ));
        }
        for (k, s) in self.ref_walls.iter().enumerate() {
            s.validated(&format!("checkpoint: ref_walls[{k}]"))?;
        }
        check_bucket("linear", &self.linear, n, n, true)?;
        check_bucket("wall_linear", &self.wall_linear, n, nw, false)?;
        let mut bonded = CheckBonded { n, result: Ok(()) };
        self.bonds.visit(&mut bonded);
        bonded.result?;
        // The bonded keys are exactly the pairs of the bonded buckets, sorted.
        let keys = self.bonds.sorted_keys();
        if keys != self.bonded_keys {
            return Err(bad(
                "bonded_keys",
                self.bonded_keys.len(),
                &format!(
                    "must be the {} sorted pairs of the bonded buckets",
                    keys.len()
                ),
            ));
        }
        if keys.windows(2).any(|w| w[0] == w[1]) {
            return Err(bad(
                "bonded pairs",
                "a pair bonded twice",
                "a pair has at most one bond",
            ));
        }
        for (k, c) in self.cracks.iter().enumerate() {
            let [i, j] = c.particles;
            let bucket = self.bonds.lens()[c.law.index()];
            if i as usize >= n || j as usize >= n || c.contact as usize >= bucket {
                return Err(bad(
                    format!("cracks[{k}]"),
                    format!("particles {:?}, contact {}", c.particles, c.contact),
                    &format!(
                        "must name particles below {n} and a contact below {bucket} of its law"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Put `checkpoint: {place}.` in front of the field of an invalid-input error.
fn prefix(e: GtmError, place: &str) -> GtmError {
    match e {
        GtmError::InvalidInput {
            field,
            value,
            reason,
        } => GtmError::InvalidInput {
            field: format!("checkpoint: {place}.{field}"),
            value,
            reason,
        },
        e => e,
    }
}
