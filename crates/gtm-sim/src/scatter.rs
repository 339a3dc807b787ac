//! Strength scatter (docs/physics.md §2 notes): per-contact bond strengths drawn from normal
//! distributions, one draw per contact, deterministic from the seed.
//!
//! `σc ~ N(σ̄c, (cv_t σ̄c)²)`, `c ~ N(c̄, (cv_c c̄)²)`, with the mean taken from each contact's own
//! installed strength. **Truncation rule:** a draw outside `mean ± k·sd` (k =
//! `truncate_sigmas`) or not strictly positive is redrawn, so every strength is positive and the
//! distribution is a symmetric truncated normal (its mean stays the installed mean). Normal
//! deviates come from the Box–Muller transform of the portable PCG generator, so the same seed
//! gives the same strengths on every machine. Contacts are visited in bucket order (parallel
//! bonds, then flat joints, then contact bonds, each sorted by particle pair); a flat joint's
//! elements share its draw. A contact bond's strengths are forces: its tensile strength `F_n,c`
//! takes the tensile scatter and its shear strength `F_s,c` the cohesion scatter.

use crate::cracks::BondLaw;
use crate::sim::Simulation;
use gtm_core::error::{require_non_negative, require_positive};
use gtm_core::rng::{rng_stream, GtmRng};
use gtm_core::{Real, Result};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// Scatter of the bond strengths.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StrengthScatter {
    /// Coefficient of variation (sd/mean) of the tensile strength \[-\].
    pub tensile_cv: Real,
    /// Coefficient of variation of the cohesion \[-\].
    pub cohesion_cv: Real,
    /// Draws beyond this many standard deviations from the mean are redrawn \[-\].
    pub truncate_sigmas: Real,
}

impl StrengthScatter {
    /// Check the fields; errors name `{prefix}.field`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        require_non_negative(&format!("{prefix}.tensile_cv"), self.tensile_cv)?;
        require_non_negative(&format!("{prefix}.cohesion_cv"), self.cohesion_cv)?;
        require_positive(&format!("{prefix}.truncate_sigmas"), self.truncate_sigmas)
    }
}

/// One standard normal deviate (Box–Muller).
fn standard_normal(rng: &mut GtmRng) -> Real {
    // u1 in (0, 1]: avoids ln(0).
    let u1: Real = 1.0 - rng.random::<Real>();
    let u2: Real = rng.random::<Real>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// A draw from `N(mean, (cv mean)²)` truncated to `(0, ∞) ∩ [mean − k sd, mean + k sd]`.
pub fn truncated_normal(rng: &mut GtmRng, mean: Real, cv: Real, k: Real) -> Real {
    let sd = cv * mean;
    if sd <= 0.0 {
        return mean;
    }
    for _ in 0..10_000 {
        let z = standard_normal(rng);
        let v = mean + sd * z;
        if z.abs() <= k && v > 0.0 {
            return v;
        }
    }
    mean
}

impl Simulation {
    /// Draw every bond's tensile strength and cohesion (see the module docs).
    pub fn scatter_bond_strengths(&mut self, seed: u64, s: &StrengthScatter) -> Result<()> {
        s.validate("strength_scatter")?;
        let mut rng = rng_stream(seed, 0x5CA7_7E12);
        self.for_each_bond_strength(|_law: BondLaw, _c, st| {
            *st.tensile = truncated_normal(&mut rng, *st.tensile, s.tensile_cv, s.truncate_sigmas);
            *st.shear = truncated_normal(&mut rng, *st.shear, s.cohesion_cv, s.truncate_sigmas);
        });
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gtm_core::rng::rng_from_seed;

    #[test]
    fn truncated_normal_statistics() {
        let mut rng = rng_from_seed(1);
        let n = 200_000;
        let v: Vec<Real> = (0..n)
            .map(|_| truncated_normal(&mut rng, 10.0, 0.2, 2.0))
            .collect();
        let mean = v.iter().sum::<Real>() / n as Real;
        let var = v.iter().map(|x| (x - mean).powi(2)).sum::<Real>() / n as Real;
        assert!((mean - 10.0).abs() < 0.01, "{mean}");
        // Variance of a normal truncated at ±2σ: σ²(1 − 2·2φ(2)/(2Φ(2) − 1)) = 0.7737 σ².
        let expected = 0.7737 * 4.0;
        assert!(
            (var - expected).abs() < 0.02 * expected,
            "{var} vs {expected}"
        );
        assert!(v.iter().all(|&x| (6.0..=14.0).contains(&x)));
        // A wide scatter never gives a non-positive strength.
        let w: Vec<Real> = (0..10_000)
            .map(|_| truncated_normal(&mut rng, 1.0, 1.0, 10.0))
            .collect();
        assert!(w.iter().all(|&x| x > 0.0));
    }

    #[test]
    fn deterministic_and_zero_cv_is_identity() {
        let mut a = rng_from_seed(9);
        let mut b = rng_from_seed(9);
        for _ in 0..100 {
            assert_eq!(
                truncated_normal(&mut a, 5.0, 0.3, 3.0).to_bits(),
                truncated_normal(&mut b, 5.0, 0.3, 3.0).to_bits()
            );
        }
        assert_eq!(truncated_normal(&mut a, 5.0, 0.0, 3.0), 5.0);
    }
}
