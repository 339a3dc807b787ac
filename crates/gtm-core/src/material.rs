//! Materials: the per-particle properties from which contact stiffness and friction are resolved.
//!
//! The linear contact's stiffness follows PFC's deformability method (docs/physics.md §1):
//! `kn = A E* / L`, `ks = kn / kratio`, with `A = π r²`, `r = min(R1, R2)`, `L = R1 + R2` for a
//! ball–ball contact and `r = L = R_ball` for a ball–wall contact.

use crate::error::{require_non_negative, require_positive, Result};
use crate::Real;
use serde::{Deserialize, Serialize};

/// A particle material. SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Name used in messages and outputs.
    pub name: String,
    /// Density ρ \[kg/m³\].
    pub density_kg_m3: Real,
    /// Effective modulus E* of the linear contact \[Pa\] (`kn = A E*/L`).
    pub effective_modulus_pa: Real,
    /// Normal-to-shear stiffness ratio κ* (`ks = kn/κ*`) \[-\].
    pub stiffness_ratio: Real,
    /// Friction coefficient μ \[-\].
    pub friction: Real,
    /// Normal critical-damping ratio of the contact dashpot β_n \[-\] (0: no dashpot).
    #[serde(default)]
    pub normal_damping_ratio: Real,
    /// Shear critical-damping ratio of the contact dashpot β_s \[-\] (0: no dashpot).
    #[serde(default)]
    pub shear_damping_ratio: Real,
}

impl Material {
    /// Check every field; the error names the field as `{prefix}.field`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        require_positive(&format!("{prefix}.density_kg_m3"), self.density_kg_m3)?;
        require_positive(
            &format!("{prefix}.effective_modulus_pa"),
            self.effective_modulus_pa,
        )?;
        require_positive(&format!("{prefix}.stiffness_ratio"), self.stiffness_ratio)?;
        require_non_negative(&format!("{prefix}.friction"), self.friction)?;
        require_non_negative(
            &format!("{prefix}.normal_damping_ratio"),
            self.normal_damping_ratio,
        )?;
        require_non_negative(
            &format!("{prefix}.shear_damping_ratio"),
            self.shear_damping_ratio,
        )?;
        Ok(())
    }
}

/// Contact properties resolved from two materials (or a material and a wall).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ContactMaterial {
    /// Effective modulus E* \[Pa\].
    pub effective_modulus: Real,
    /// Stiffness ratio κ* \[-\].
    pub stiffness_ratio: Real,
    /// Friction coefficient μ \[-\].
    pub friction: Real,
    /// Normal dashpot ratio β_n \[-\].
    pub normal_damping_ratio: Real,
    /// Shear dashpot ratio β_s \[-\].
    pub shear_damping_ratio: Real,
}

impl ContactMaterial {
    /// The contact properties of one material with itself.
    pub fn of(m: &Material) -> Self {
        ContactMaterial {
            effective_modulus: m.effective_modulus_pa,
            stiffness_ratio: m.stiffness_ratio,
            friction: m.friction,
            normal_damping_ratio: m.normal_damping_ratio,
            shear_damping_ratio: m.shear_damping_ratio,
        }
    }

    /// Mix two materials for a contact between them.
    ///
    /// Each particle contributes a half-length spring, so the moduli combine in series:
    /// `E* = 2 E1 E2 / (E1 + E2)`, and likewise the shear moduli `G_i = E_i/κ_i`, giving
    /// `κ* = E*/G*`. Friction is `μ = min(μ1, μ2)` (PFC's inheritance rule), the dashpot ratios are the
    /// arithmetic means. With equal materials the result equals the material itself.
    pub fn mix(a: &Material, b: &Material) -> Self {
        let series = |x: Real, y: Real| 2.0 * x * y / (x + y);
        let e = series(a.effective_modulus_pa, b.effective_modulus_pa);
        let g = series(
            a.effective_modulus_pa / a.stiffness_ratio,
            b.effective_modulus_pa / b.stiffness_ratio,
        );
        ContactMaterial {
            effective_modulus: e,
            stiffness_ratio: e / g,
            friction: a.friction.min(b.friction),
            normal_damping_ratio: 0.5 * (a.normal_damping_ratio + b.normal_damping_ratio),
            shear_damping_ratio: 0.5 * (a.shear_damping_ratio + b.shear_damping_ratio),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn mat(e: Real, k: Real, mu: Real) -> Material {
        Material {
            name: "m".into(),
            density_kg_m3: 2650.0,
            effective_modulus_pa: e,
            stiffness_ratio: k,
            friction: mu,
            normal_damping_ratio: 0.0,
            shear_damping_ratio: 0.0,
        }
    }

    #[test]
    fn mixing_equal_materials_is_identity() {
        let a = mat(50e9, 2.0, 0.5);
        let c = ContactMaterial::mix(&a, &a);
        assert_relative_eq!(c.effective_modulus, 50e9, max_relative = 1e-14);
        assert_relative_eq!(c.stiffness_ratio, 2.0, max_relative = 1e-14);
        assert_eq!(c.friction, 0.5);
    }

    #[test]
    fn mixing_is_series_and_min_friction() {
        let a = mat(40e9, 1.0, 0.3);
        let b = mat(60e9, 3.0, 0.7);
        let c = ContactMaterial::mix(&a, &b);
        assert_relative_eq!(c.effective_modulus, 48e9, max_relative = 1e-14);
        // G1 = 40e9, G2 = 20e9 -> G* = 2*40*20/60 e9 = 26.667e9, kappa = 48/26.667 = 1.8
        assert_relative_eq!(c.stiffness_ratio, 1.8, max_relative = 1e-12);
        assert_eq!(c.friction, 0.3);
    }

    #[test]
    fn validation_names_field() {
        let mut a = mat(-1.0, 1.0, 0.3);
        let e = a.validate("materials[2]").unwrap_err().to_string();
        assert!(e.contains("materials[2].effective_modulus_pa"), "{e}");
        a.effective_modulus_pa = 1e9;
        a.friction = f64::NAN;
        assert!(a
            .validate("m")
            .unwrap_err()
            .to_string()
            .contains("m.friction"));
    }
}
