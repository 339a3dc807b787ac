//! The critical time step (docs/timestep.md): per-particle stiffness sums over every contact,
//! the Gershgorin bound, density scaling.

use super::Simulation;
use crate::bucket::Bucket;
use crate::laws::{BondVisitor, StoredBond};
use gtm_contact::Linear;
use gtm_core::contact::{ContactLaw, TimestepStiffness};
use gtm_core::{GtmError, Real, Result};
use gtm_integrate::{critical_timestep, density_scaling};

/// Adds each contact's time-step stiffness to its two particles' sums.
struct StiffnessSums<'a> {
    radius: &'a [Real],
    kt: Vec<Real>,
    kr: Vec<Real>,
}

impl StiffnessSums<'_> {
    /// `k_t += max(k_n, k_s)`, `k_r += max(k_twist, k_bend) + k_s R²`.
    fn add(&mut self, i: usize, k: TimestepStiffness) {
        let r = self.radius;
        self.kt[i] += k.kn.max(k.ks);
        self.kr[i] += k.k_twist.max(k.k_bend) + k.ks * r[i] * r[i];
    }

    /// Both particles of every contact of a ball–ball bucket.
    fn add_bucket<L: ContactLaw>(&mut self, b: &Bucket<L>) {
        for (c, p) in b.pairs.iter().enumerate() {
            let k = L::stiffness(&b.params[c], &b.state[c]);
            self.add(p[0] as usize, k);
            self.add(p[1] as usize, k);
        }
    }
}

impl BondVisitor for StiffnessSums<'_> {
    fn visit<L: StoredBond>(&mut self, b: &Bucket<L>) {
        self.add_bucket(b);
    }
}

impl Simulation {
    /// Per-particle translational and rotational stiffness sums over all contacts (candidates
    /// included) for the critical time step.
    fn stiffness_sums(&self) -> (Vec<Real>, Vec<Real>) {
        let n = self.particles.len();
        let r = &self.particles.radius;
        let mut sums = StiffnessSums {
            radius: r,
            kt: vec![0.0; n],
            kr: vec![0.0; n],
        };
        sums.add_bucket(&self.linear);
        for (c, p) in self.wall_linear.pairs.iter().enumerate() {
            let k = Linear::stiffness(&self.wall_linear.params[c], &self.wall_linear.state[c]);
            sums.add(p[0] as usize, k);
        }
        self.bonds.visit(&mut sums);
        let StiffnessSums { mut kt, mut kr, .. } = sums;
        // A particle without any candidate contact: assume one contact with an equal twin, so
        // that the step stays sensible while contacts form.
        for i in 0..n {
            if kt[i] == 0.0 {
                let m = &self.materials[self.particles.material[i] as usize];
                let kn = std::f64::consts::PI * r[i] * m.effective_modulus_pa / 2.0;
                let ks = kn / m.stiffness_ratio;
                kt[i] = kn.max(ks);
                kr[i] = ks * r[i] * r[i];
            }
        }
        (kt, kr)
    }

    /// Recompute the critical time step and the time step; check a fixed step against the limit.
    pub(super) fn update_timestep(&mut self) -> Result<()> {
        let n = self.particles.len();
        if n == 0 {
            self.dt = self.settings.fixed_timestep_s.unwrap_or(1.0);
            self.dt_critical = self.dt;
            return Ok(());
        }
        let (kt, kr) = self.stiffness_sums();
        let p = &self.particles;
        let f = self.settings.timestep_factor;
        if self.settings.density_scaling {
            let dt = match self.settings.fixed_timestep_s {
                Some(dt) => dt,
                None => {
                    // The mean of the per-particle limits with true masses.
                    let mut sum = 0.0;
                    for i in 0..n {
                        let (d, _) = critical_timestep(
                            &p.mass[i..=i],
                            &p.inertia[i..=i],
                            &kt[i..=i],
                            &kr[i..=i],
                        )
                        .unwrap_or((1.0, i));
                        sum += d;
                    }
                    f * sum / n as Real
                }
            };
            let (im, ii) = density_scaling(p, &kt, &kr, dt, f);
            self.scratch.inv_mass = im;
            self.scratch.inv_inertia = ii;
            self.dt = dt;
            self.dt_critical = dt / f;
            return Ok(());
        }
        let (dtc, _) = critical_timestep(&p.mass, &p.inertia, &kt, &kr).unwrap_or((1.0, 0));
        self.dt_critical = dtc;
        self.dt = match self.settings.fixed_timestep_s {
            Some(dt) => {
                if dt > dtc && !self.settings.allow_above_stable_limit {
                    return Err(GtmError::TimestepTooLarge {
                        dt,
                        dt_crit: dtc,
                        factor: dt / dtc,
                    });
                }
                dt
            }
            None => f * dtc,
        };
        self.scratch.inv_mass = p.mass.iter().map(|m| 1.0 / m).collect();
        self.scratch.inv_inertia = p.inertia.iter().map(|m| 1.0 / m).collect();
        Ok(())
    }
}
