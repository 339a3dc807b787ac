//! A sampled compression-test curve ([`TestCurve`]) and the quantities derived point by point.
//!
//! # Sign convention (rock mechanics)
//!
//! - Stresses are **compression-positive**, in Pa. `axial_stress_pa` is the major principal
//!   stress σ1 applied by the platens; `confining_stress_pa` is σ3 (0 for a UCS test).
//! - Strains are **contraction-positive** (dimensionless). Axial shortening gives ε_a > 0;
//!   lateral *expansion* gives ε_l < 0.
//! - Volumetric strain of a cylinder (small strain): `ε_v = ε_a + 2 ε_l`. So ε_v > 0 is
//!   compaction and ε_v < 0 is net dilation. The maximum of ε_v is the volumetric reversal.
//! - Strains are measured from the start of the *axial* loading stage: in a triaxial test the
//!   isotropic confinement is applied first, and the curve starts there with σ1 = σ3 and ε ≈ 0.
//!   Elastic relations therefore use the deviatoric stress `q = σ1 − σ3`.
//! - Axial strain is expected to grow monotonically (platen-driven loading).

use gtm_core::{GtmError, Result};
use serde::{Deserialize, Serialize};

/// One sampled compression test (UCS or triaxial), validated on construction.
///
/// Invariants: every vector has the same length n ≥ 1, every value is finite, the crack count
/// is cumulative (non-decreasing), and σ3 ≥ 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TestCurveData", into = "TestCurveData")]
pub struct TestCurve {
    axial_strain: Vec<f64>,
    lateral_strain: Vec<f64>,
    axial_stress_pa: Vec<f64>,
    confining_stress_pa: f64,
    crack_count: Vec<u64>,
}

/// The unvalidated fields of a [`TestCurve`], as (de)serialised. Conversion into a
/// [`TestCurve`] runs the same checks as [`TestCurve::new`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestCurveData {
    /// Axial strain ε_a per sample, contraction-positive.
    pub axial_strain: Vec<f64>,
    /// Lateral strain ε_l per sample, contraction-positive (expansion < 0).
    pub lateral_strain: Vec<f64>,
    /// Axial stress σ1 per sample, compression-positive \[Pa\].
    pub axial_stress_pa: Vec<f64>,
    /// Confining stress σ3, compression-positive \[Pa\].
    pub confining_stress_pa: f64,
    /// Cumulative crack count per sample.
    pub crack_count: Vec<u64>,
}

impl TryFrom<TestCurveData> for TestCurve {
    type Error = GtmError;
    fn try_from(d: TestCurveData) -> Result<Self> {
        TestCurve::new(
            d.axial_strain,
            d.lateral_strain,
            d.axial_stress_pa,
            d.confining_stress_pa,
            d.crack_count,
        )
    }
}

impl From<TestCurve> for TestCurveData {
    fn from(c: TestCurve) -> Self {
        TestCurveData {
            axial_strain: c.axial_strain,
            lateral_strain: c.lateral_strain,
            axial_stress_pa: c.axial_stress_pa,
            confining_stress_pa: c.confining_stress_pa,
            crack_count: c.crack_count,
        }
    }
}

pub(crate) fn invalid(field: &str, value: impl ToString, reason: impl Into<String>) -> GtmError {
    GtmError::InvalidInput {
        field: field.to_string(),
        value: value.to_string(),
        reason: reason.into(),
    }
}

fn check_finite(field: &str, v: &[f64]) -> Result<()> {
    match v.iter().position(|x| !x.is_finite()) {
        Some(i) => Err(invalid(&format!("{field}[{i}]"), v[i], "must be finite")),
        None => Ok(()),
    }
}

impl TestCurve {
    /// Build a curve. Errors (naming the field) unless all vectors have the same non-zero length,
    /// all values are finite, σ3 ≥ 0 and `crack_count` never decreases.
    pub fn new(
        axial_strain: Vec<f64>,
        lateral_strain: Vec<f64>,
        axial_stress_pa: Vec<f64>,
        confining_stress_pa: f64,
        crack_count: Vec<u64>,
    ) -> Result<Self> {
        let n = axial_strain.len();
        if n == 0 {
            return Err(invalid(
                "axial_strain",
                "[]",
                "a curve needs at least one sample",
            ));
        }
        for (name, len) in [
            ("lateral_strain", lateral_strain.len()),
            ("axial_stress_pa", axial_stress_pa.len()),
            ("crack_count", crack_count.len()),
        ] {
            if len != n {
                return Err(invalid(
                    name,
                    format!("length {len}"),
                    format!("must have the same length as axial_strain ({n})"),
                ));
            }
        }
        check_finite("axial_strain", &axial_strain)?;
        check_finite("lateral_strain", &lateral_strain)?;
        check_finite("axial_stress_pa", &axial_stress_pa)?;
        if !confining_stress_pa.is_finite() || confining_stress_pa < 0.0 {
            return Err(invalid(
                "confining_stress_pa",
                confining_stress_pa,
                "must be finite and ≥ 0 (compression-positive)",
            ));
        }
        if let Some(i) = crack_count.windows(2).position(|w| w[1] < w[0]) {
            return Err(invalid(
                &format!("crack_count[{}]", i + 1),
                crack_count[i + 1],
                format!(
                    "is cumulative and must not fall below the previous {}",
                    crack_count[i]
                ),
            ));
        }
        Ok(TestCurve {
            axial_strain,
            lateral_strain,
            axial_stress_pa,
            confining_stress_pa,
            crack_count,
        })
    }

    /// Number of samples n (≥ 1).
    pub fn len(&self) -> usize {
        self.axial_strain.len()
    }

    /// Always `false`: a valid curve has at least one sample.
    pub fn is_empty(&self) -> bool {
        self.axial_strain.is_empty()
    }

    /// Axial strain ε_a, contraction-positive.
    pub fn axial_strain(&self) -> &[f64] {
        &self.axial_strain
    }

    /// Lateral strain ε_l, contraction-positive (lateral expansion is negative).
    pub fn lateral_strain(&self) -> &[f64] {
        &self.lateral_strain
    }

    /// Axial stress σ1, compression-positive \[Pa\].
    pub fn axial_stress_pa(&self) -> &[f64] {
        &self.axial_stress_pa
    }

    /// Confining stress σ3, compression-positive \[Pa\].
    pub fn confining_stress_pa(&self) -> f64 {
        self.confining_stress_pa
    }

    /// Cumulative crack count.
    pub fn crack_count(&self) -> &[u64] {
        &self.crack_count
    }

    /// Volumetric strain per sample: `ε_v = ε_a + 2 ε_l` (contraction-positive; ε_v > 0 is
    /// compaction).
    pub fn volumetric_strain(&self) -> Vec<f64> {
        self.axial_strain
            .iter()
            .zip(&self.lateral_strain)
            .map(|(a, l)| a + 2.0 * l)
            .collect()
    }

    /// Deviatoric stress per sample: `q = σ1 − σ3` \[Pa\] (equal to σ1 in a UCS test).
    pub fn deviatoric_stress_pa(&self) -> Vec<f64> {
        self.axial_stress_pa
            .iter()
            .map(|s| s - self.confining_stress_pa)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ok_curve() -> TestCurve {
        TestCurve::new(
            vec![0.0, 1e-3, 2e-3],
            vec![0.0, -0.25e-3, -1.5e-3],
            vec![10e6, 80e6, 150e6],
            10e6,
            vec![0, 0, 3],
        )
        .unwrap()
    }

    #[test]
    fn volumetric_is_axial_plus_twice_lateral() {
        let c = ok_curve();
        let ev = c.volumetric_strain();
        assert_eq!(ev.len(), 3);
        assert_eq!(ev[0], 0.0);
        assert!((ev[1] - 0.5e-3).abs() < 1e-18); // compaction
        assert!((ev[2] - (-1.0e-3)).abs() < 1e-18); // net dilation
        assert_eq!(c.deviatoric_stress_pa(), vec![0.0, 70e6, 140e6]);
        assert_eq!(c.len(), 3);
        assert!(!c.is_empty());
    }

    #[test]
    fn validation_names_the_bad_field() {
        let e =
            TestCurve::new(vec![0.0, 1.0], vec![0.0], vec![0.0, 1.0], 0.0, vec![0, 0]).unwrap_err();
        assert!(e.to_string().contains("lateral_strain"), "{e}");
        let e = TestCurve::new(
            vec![0.0, f64::NAN],
            vec![0.0; 2],
            vec![0.0; 2],
            0.0,
            vec![0; 2],
        )
        .unwrap_err();
        assert!(e.to_string().contains("axial_strain[1]"), "{e}");
        let e =
            TestCurve::new(vec![0.0; 2], vec![0.0; 2], vec![0.0; 2], -1.0, vec![0; 2]).unwrap_err();
        assert!(e.to_string().contains("confining_stress_pa"), "{e}");
        let e =
            TestCurve::new(vec![0.0; 2], vec![0.0; 2], vec![0.0; 2], 0.0, vec![2, 1]).unwrap_err();
        assert!(e.to_string().contains("crack_count[1]"), "{e}");
        let e = TestCurve::new(vec![], vec![], vec![], 0.0, vec![]).unwrap_err();
        assert!(e.to_string().contains("axial_strain"), "{e}");
    }

    #[test]
    fn data_conversion_validates() {
        let d: TestCurveData = ok_curve().into();
        assert_eq!(TestCurve::try_from(d.clone()).unwrap(), ok_curve());
        let mut bad = d;
        bad.crack_count.pop();
        assert!(TestCurve::try_from(bad).is_err());
    }
}
