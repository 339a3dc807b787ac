//! Specimen size presets, one list for the lab commands of `gtm` and for the studies.
//!
//! | preset | cylinder (diameter × height) | Brazilian disc (diameter × thickness) | `R_min` |
//! |---|---|---|---|
//! | `tiny` | 6 × 12 mm | — | 0.3 mm (about 800 particles) |
//! | `small` | 10 × 20 mm | 12 × 6 mm | the rock file's (0.35 mm: about 2,200 particles) |
//! | `paper` | 25 × 50 mm | 25 × 12.5 mm | the rock file's (about 35,000 particles) |
//!
//! The Brazilian disc is as thick as half its diameter; 6 mm is the largest grain seed of Lac
//! du Bonnet (plagioclase), so the tiny cylinder has no disc.

use gtm_core::Real;
use gtm_texture::{Rock, Vessel};
use serde::{Deserialize, Serialize};

/// One millimetre \[m\].
const MM: Real = 1e-3;

/// A specimen size preset (module docs). With the feature `clap` it is a `clap::ValueEnum`
/// (`tiny`, `small`, `paper`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum SpecimenSize {
    /// 6 × 12 mm cylinder, `R_min` 0.3 mm (about 800 particles; seconds per test): smoke runs
    /// and the stability matrix.
    Tiny,
    /// 10 × 20 mm cylinder with the rock file's `R_min` (0.35 mm: about 2,200 particles, the
    /// paper's small model).
    Small,
    /// 25 × 50 mm cylinder with the rock file's `R_min` (about 35,000 particles, the paper's
    /// specimen; hours).
    Paper,
}

impl SpecimenSize {
    /// Diameter and height of the cylinder \[m\].
    pub fn dimensions_m(self) -> (Real, Real) {
        match self {
            SpecimenSize::Tiny => (6.0 * MM, 12.0 * MM),
            SpecimenSize::Small => (10.0 * MM, 20.0 * MM),
            SpecimenSize::Paper => (25.0 * MM, 50.0 * MM),
        }
    }

    /// Diameter and thickness of the Brazilian disc \[m\]; `None` for [`SpecimenSize::Tiny`]
    /// (module docs).
    pub fn disc_dimensions_m(self) -> Option<(Real, Real)> {
        match self {
            SpecimenSize::Tiny => None,
            SpecimenSize::Small => Some((12.0 * MM, 6.0 * MM)),
            SpecimenSize::Paper => Some((25.0 * MM, 12.5 * MM)),
        }
    }

    /// The cylinder vessel.
    pub fn vessel(self) -> Vessel {
        let (d, h) = self.dimensions_m();
        Vessel::Cylinder {
            diameter_m: d,
            height_m: h,
        }
    }

    /// `R_min` to use instead of the rock file's, if any \[m\].
    pub fn radius_min_m(self) -> Option<Real> {
        match self {
            SpecimenSize::Tiny => Some(0.3 * MM),
            SpecimenSize::Small | SpecimenSize::Paper => None,
        }
    }

    /// Name used in outputs: `tiny`, `small`, `paper`.
    pub fn name(self) -> &'static str {
        match self {
            SpecimenSize::Tiny => "tiny",
            SpecimenSize::Small => "small",
            SpecimenSize::Paper => "paper",
        }
    }

    /// The rock with this size's `R_min` override.
    pub fn rock(self, mut rock: Rock) -> Rock {
        if let Some(r) = self.radius_min_m() {
            rock.packing.radius_min = r;
        }
        rock
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_the_documented_sizes() {
        assert_eq!(SpecimenSize::Small.dimensions_m(), (0.01, 0.02));
        assert_eq!(SpecimenSize::Paper.dimensions_m(), (0.025, 0.05));
        assert_eq!(SpecimenSize::Tiny.dimensions_m(), (0.006, 0.012));
        assert_eq!(SpecimenSize::Tiny.disc_dimensions_m(), None);
        assert_eq!(
            SpecimenSize::Paper.disc_dimensions_m(),
            Some((0.025, 0.0125))
        );
        for s in [SpecimenSize::Small, SpecimenSize::Paper] {
            let (d, t) = s.disc_dimensions_m().unwrap();
            assert_eq!(t, 0.5 * d, "{}", s.name());
            assert_eq!(s.radius_min_m(), None);
        }
    }

    #[test]
    fn tiny_overrides_the_minimum_radius_only() {
        let rock =
            Rock::from_ron_str(gtm_texture::rock::LAC_DU_BONNET_RON, "ldb").expect("shipped rock");
        let tiny = SpecimenSize::Tiny.rock(rock.clone());
        assert_eq!(tiny.packing.radius_min, 0.3e-3);
        assert_eq!(tiny.packing.radius_ratio, rock.packing.radius_ratio);
        assert_eq!(SpecimenSize::Small.rock(rock.clone()), rock);
    }
}
