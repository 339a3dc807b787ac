//! Mixed grain-boundary properties (Zhao et al. 2021, Eq. 7–8, as corrected in docs/grain-texture.md
//! step 6: `E_b,2` for the misprinted `E_p2`, and `α_μ` applied to the friction).

use crate::rock::{Attenuation, MicroParams};
use gtm_core::Real;

/// Boundary micro-parameters between minerals 1 and 2:
///
/// * `E_c = α_E 2 E1 E2 / (E1 + E2)`, `E_b` likewise with the bond moduli;
/// * `k_c = α_k (k1 E2 + k2 E1) / (E1 + E2)` (contact moduli), `k_b` likewise with `E_b`, `k_b`;
/// * `μ = α_μ min(μ1, μ2)`;
/// * `σ_t,b = α_t (σ1 + σ2)/2`, `C_b = α_C (C1 + C2)/2`, `φ_b = α_φ (φ1 + φ2)/2`.
///
/// Same-mineral boundaries use the same formulas with 1 = 2.
pub fn boundary_params(m1: &MicroParams, m2: &MicroParams, a: &Attenuation) -> MicroParams {
    let harm = |x: Real, y: Real| 2.0 * x * y / (x + y);
    let kmix = |k1: Real, e1: Real, k2: Real, e2: Real| (k1 * e2 + k2 * e1) / (e1 + e2);
    MicroParams {
        contact_modulus: a.alpha_e * harm(m1.contact_modulus, m2.contact_modulus),
        contact_kratio: a.alpha_k
            * kmix(
                m1.contact_kratio,
                m1.contact_modulus,
                m2.contact_kratio,
                m2.contact_modulus,
            ),
        friction: a.alpha_mu * m1.friction.min(m2.friction),
        bond_modulus: a.alpha_e * harm(m1.bond_modulus, m2.bond_modulus),
        bond_kratio: a.alpha_k
            * kmix(
                m1.bond_kratio,
                m1.bond_modulus,
                m2.bond_kratio,
                m2.bond_modulus,
            ),
        tensile_strength: a.alpha_t * 0.5 * (m1.tensile_strength + m2.tensile_strength),
        cohesion: a.alpha_c * 0.5 * (m1.cohesion + m2.cohesion),
        friction_angle: a.alpha_phi * 0.5 * (m1.friction_angle + m2.friction_angle),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rock::{Rock, LAC_DU_BONNET_RON};

    /// docs/validation.md §1.4, "Derived, not in the paper": (pair, Ec GPa, kc, mu, sigma_t MPa,
    /// C MPa, phi deg), rounded as printed there.
    type Row = (
        &'static str,
        &'static str,
        Real,
        Real,
        Real,
        Real,
        Real,
        Real,
    );
    const TABLE: [Row; 10] = [
        ("Pl", "Pl", 49.50, 3.20, 0.6, 12.50, 121.8, 50.0),
        ("Pl", "Kfs", 46.14, 3.20, 0.6, 11.25, 126.7, 50.0),
        ("Pl", "Qz", 50.81, 2.62, 0.6, 13.50, 163.1, 55.0),
        ("Pl", "Bt", 41.68, 3.66, 0.6, 9.50, 92.4, 45.0),
        ("Kfs", "Kfs", 43.20, 3.20, 0.6, 10.00, 131.6, 50.0),
        ("Kfs", "Qz", 47.28, 2.66, 0.6, 12.25, 168.0, 55.0),
        ("Kfs", "Bt", 39.27, 3.64, 0.6, 8.25, 97.3, 45.0),
        ("Qz", "Qz", 52.20, 2.00, 0.6, 14.50, 204.4, 60.0),
        ("Qz", "Bt", 42.61, 3.18, 0.6, 10.50, 133.7, 50.0),
        ("Bt", "Bt", 36.00, 4.00, 0.6, 6.50, 63.0, 40.0),
    ];

    #[test]
    fn lac_du_bonnet_boundaries_match_the_derived_table() {
        let rock = Rock::from_ron_str(LAC_DU_BONNET_RON, "ldb").unwrap();
        let idx = |s: &str| {
            rock.minerals
                .iter()
                .position(|m| m.abbreviation == s)
                .unwrap()
        };
        for (a, b, ec, kc, mu, st, c, phi) in TABLE {
            let p = boundary_params(
                &rock.minerals[idx(a)].micro,
                &rock.minerals[idx(b)].micro,
                &rock.attenuation,
            );
            let q = boundary_params(
                &rock.minerals[idx(b)].micro,
                &rock.minerals[idx(a)].micro,
                &rock.attenuation,
            );
            assert_eq!(p, q, "{a}-{b} not symmetric");
            let near = |x: Real, y: Real, tol: Real, what: &str| {
                assert!((x - y).abs() <= tol, "{a}-{b} {what}: {x} vs {y}");
            };
            near(p.contact_modulus / 1e9, ec, 0.006, "Ec");
            near(p.bond_modulus / 1e9, ec, 0.006, "Eb");
            near(p.contact_kratio, kc, 0.006, "kc");
            near(p.bond_kratio, kc, 0.006, "kb");
            near(p.friction, mu, 1e-12, "mu");
            near(p.tensile_strength / 1e6, st, 0.006, "sigma_t");
            near(p.cohesion / 1e6, c, 0.06, "C");
            near(p.friction_angle.to_degrees(), phi, 1e-9, "phi");
        }
    }

    #[test]
    fn independent_formula_evaluation() {
        // Hand evaluation for unequal moduli and ratios (not the LdB case where Ec = Eb).
        let m1 = MicroParams {
            contact_modulus: 40e9,
            contact_kratio: 1.0,
            friction: 0.5,
            bond_modulus: 20e9,
            bond_kratio: 3.0,
            tensile_strength: 10e6,
            cohesion: 100e6,
            friction_angle: 0.6,
        };
        let m2 = MicroParams {
            contact_modulus: 60e9,
            contact_kratio: 3.0,
            friction: 0.7,
            bond_modulus: 80e9,
            bond_kratio: 1.0,
            tensile_strength: 30e6,
            cohesion: 200e6,
            friction_angle: 0.8,
        };
        let a = Attenuation {
            alpha_e: 0.5,
            alpha_k: 2.0,
            alpha_mu: 0.8,
            alpha_t: 0.1,
            alpha_c: 0.3,
            alpha_phi: 0.9,
        };
        let p = boundary_params(&m1, &m2, &a);
        assert!((p.contact_modulus - 0.5 * 48e9).abs() < 1.0);
        // (1*60 + 3*40)/100 = 1.8, times 2.
        assert!((p.contact_kratio - 3.6).abs() < 1e-12);
        // Bond: 2*20*80/100 = 32 GPa; k = (3*80 + 1*20)/100 = 2.6.
        assert!((p.bond_modulus - 0.5 * 32e9).abs() < 1.0);
        assert!((p.bond_kratio - 5.2).abs() < 1e-12);
        assert!((p.friction - 0.4).abs() < 1e-12);
        assert!((p.tensile_strength - 2e6).abs() < 1e-6);
        assert!((p.cohesion - 45e6).abs() < 1e-6);
        assert!((p.friction_angle - 0.63).abs() < 1e-12);
    }
}
