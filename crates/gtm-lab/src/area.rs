//! The stress area of the uniaxial and direct tension tests: how the platen (grip) force becomes
//! a stress.
//!
//! * [`StressArea::Auto`] (default): the outer cross-section of the particles, `A = π R0²` with
//!   `R0 = max(ρ + r)` ([`crate::platens::CylinderExtent::radius`]), in the uniaxial test
//!   following the lateral strain, `π (R0 (1 − ε_l))²`. On a specimen packed inside a
//!   cylindrical vessel `R0` is the vessel radius; on a cylinder carved from a larger packing by
//!   particle centre (as other codes carve them) `R0` is the nominal radius plus about one
//!   particle radius, and `A` about 1.23 times the nominal area for 10 mm, 0.55 mm particles.
//! * [`StressArea::Nominal`]: the nominal section `π R²` of a cylinder of radius `R` (the
//!   vessel's, or the one a user gives), following the lateral strain in the same way,
//!   `π (R (1 − ε_l))²`.
//! * [`StressArea::Fixed`]: a constant area.
//!
//! The area at the start of the loading, and the rule, go into the report
//! ([`StressAreaUsed`]).

use gtm_core::{GtmError, Real, Result};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How a test turns a force into a stress (module docs).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub enum StressArea {
    /// `π R0²`, `R0 = max(ρ + r)` of the particles (the default).
    #[default]
    Auto,
    /// `π R²` of the nominal specimen radius `R`.
    Nominal {
        /// Nominal radius of the specimen \[m\].
        radius_m: Real,
    },
    /// A constant area.
    Fixed {
        /// The area \[m²\].
        area_m2: Real,
    },
}

impl StressArea {
    /// Whether this is [`StressArea::Auto`].
    pub fn is_auto(&self) -> bool {
        *self == StressArea::Auto
    }

    /// Resolve the rule on a specimen of outer radius `r0` \[m\] (`max(ρ + r)`). `field` names
    /// the setting in errors (`uniaxial.stress_area`).
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] naming `field`: an automatic area whose radius `r0` is not a
    /// finite number > 0 (it cannot be determined), a nominal radius or a fixed area that is
    /// not a finite number > 0.
    pub fn resolve(&self, r0: Real, field: &str) -> Result<AreaRule> {
        let positive = |v: Real| v.is_finite() && v > 0.0;
        match *self {
            StressArea::Auto if positive(r0) => Ok(AreaRule {
                scale: 1.0,
                fixed_m2: None,
            }),
            StressArea::Auto => Err(GtmError::invalid(
                field,
                format!("Auto (outer radius {r0:e} m)"),
                "the automatic stress area cannot be determined: the particles give no outer \
                 radius max(ρ + r) > 0 about the z axis; give the nominal radius or a fixed area",
            )),
            StressArea::Nominal { radius_m } if positive(radius_m) && positive(r0) => {
                let k = radius_m / r0;
                Ok(AreaRule {
                    scale: k * k,
                    fixed_m2: None,
                })
            }
            StressArea::Nominal { radius_m } => Err(GtmError::invalid(
                format!("{field}.radius_m"),
                radius_m,
                format!(
                    "the nominal radius must be a finite number > 0 (m), on a specimen of outer \
                     radius {r0:e} m"
                ),
            )),
            StressArea::Fixed { area_m2 } if positive(area_m2) => Ok(AreaRule {
                scale: 1.0,
                fixed_m2: Some(area_m2),
            }),
            StressArea::Fixed { area_m2 } => Err(GtmError::invalid(
                format!("{field}.area_m2"),
                area_m2,
                "the stress area must be a finite number > 0 (m²)",
            )),
        }
    }

    /// The rule in words on a specimen of outer radius `r0` \[m\]; `follows`: whether the
    /// area follows the lateral strain.
    fn describe(&self, r0: Real, follows: bool) -> String {
        let section = |r: &str| {
            if follows {
                format!("pi ({r} (1 - e_l))^2")
            } else {
                format!("pi {r}^2")
            }
        };
        match *self {
            StressArea::Auto => format!(
                "auto: {}, R0 = max(rho + r) = {:.4} mm",
                section("R0"),
                r0 * 1e3
            ),
            StressArea::Nominal { radius_m } => format!(
                "nominal: {}, R = {:.4} mm (the particles reach R0 = max(rho + r) = {:.4} mm)",
                section("R"),
                radius_m * 1e3,
                r0 * 1e3
            ),
            StressArea::Fixed { area_m2 } => format!("fixed: {:.4} mm^2", area_m2 * 1e6),
        }
    }

    /// What the report states about the area of a test run on a specimen of outer radius `r0`
    /// \[m\] with the resolved `rule`; `follows`: whether the area follows the lateral strain
    /// (uniaxial test).
    pub fn used(&self, rule: &AreaRule, r0: Real, follows: bool) -> StressAreaUsed {
        StressAreaUsed {
            initial_area_m2: rule.area(PI * r0 * r0),
            rule: self.describe(r0, follows),
        }
    }
}

/// A [`StressArea`] resolved on a specimen: the automatic area times `scale`, or a fixed area.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AreaRule {
    /// Factor on the automatic area (1 for [`StressArea::Auto`], `(R/R0)²` for
    /// [`StressArea::Nominal`]).
    pub scale: Real,
    /// The constant area of [`StressArea::Fixed`] \[m²\].
    pub fixed_m2: Option<Real>,
}

impl AreaRule {
    /// The area to divide by, given the automatic area `auto_m2` \[m²\]. For
    /// [`StressArea::Auto`] this is `auto_m2` itself, bit for bit.
    #[inline]
    pub fn area(&self, auto_m2: Real) -> Real {
        match self.fixed_m2 {
            Some(a) => a,
            None => auto_m2 * self.scale,
        }
    }

    /// Check a rule restored from a checkpoint; errors name `field`.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] when the scale or the fixed area is not a finite number > 0.
    pub fn check(&self, field: &str) -> Result<()> {
        gtm_core::error::require_positive(&format!("{field}.scale"), self.scale)?;
        if let Some(a) = self.fixed_m2 {
            gtm_core::error::require_positive(&format!("{field}.fixed_m2"), a)?;
        }
        Ok(())
    }
}

/// The stress area of a test as reported.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StressAreaUsed {
    /// The area at the start of the loading \[m²\].
    pub initial_area_m2: Real,
    /// The rule in words (`auto: ...`, `nominal: ...`, `fixed: ...`).
    pub rule: String,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn auto_is_the_automatic_area_bit_for_bit() {
        let r = StressArea::Auto
            .resolve(5e-3, "uniaxial.stress_area")
            .unwrap();
        for a in [1.0, 0.1 + 0.2, PI * 5.1e-3 * 5.1e-3, 7.3e-5 / 3.0] {
            assert_eq!(r.area(a).to_bits(), a.to_bits());
        }
    }

    #[test]
    fn nominal_and_fixed_areas() {
        let r0 = 5.5e-3;
        let n = StressArea::Nominal { radius_m: 5e-3 };
        let rule = n.resolve(r0, "f").unwrap();
        let a = rule.area(PI * r0 * r0);
        assert!((a - PI * 25e-6).abs() < 1e-15, "{a}");
        let used = n.used(&rule, r0, true);
        assert!((used.initial_area_m2 - PI * 25e-6).abs() < 1e-15);
        assert!(used.rule.starts_with("nominal"), "{}", used.rule);
        assert!(used.rule.contains("5.0000 mm"), "{}", used.rule);
        let f = StressArea::Fixed { area_m2: 7e-5 };
        let rule = f.resolve(r0, "f").unwrap();
        assert_eq!(rule.area(123.0), 7e-5);
        assert_eq!(f.used(&rule, r0, false).rule, "fixed: 70.0000 mm^2");
    }

    #[test]
    fn an_area_that_cannot_be_determined_is_an_error_naming_the_field() {
        for r0 in [0.0, -1.0, Real::NAN, Real::INFINITY] {
            let e = StressArea::Auto
                .resolve(r0, "uniaxial.stress_area")
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("uniaxial.stress_area") && e.contains("cannot be determined"),
                "{e}"
            );
        }
        let e = StressArea::Nominal { radius_m: -1.0 }
            .resolve(1e-3, "s")
            .unwrap_err()
            .to_string();
        assert!(e.contains("s.radius_m"), "{e}");
        let e = StressArea::Fixed { area_m2: 0.0 }
            .resolve(1e-3, "s")
            .unwrap_err()
            .to_string();
        assert!(e.contains("s.area_m2"), "{e}");
    }
}
