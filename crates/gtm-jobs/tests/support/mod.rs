//! What the integration tests of gtm-jobs share: a fresh temporary directory, the tiny rock, its
//! 3 x 6 mm cylinder and fast protocols.

use std::path::PathBuf;

use gtm_lab::{TensionSettings, UniaxialSettings};
use gtm_texture::rock::LAC_DU_BONNET_RON;
use gtm_texture::{Rock, SpecimenSpec, Vessel};

/// A fresh directory under the system temp dir, named after the test's `tag`.
pub fn temp_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let p = std::env::temp_dir().join(format!("gtm-jobs-{tag}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&p).unwrap();
    p
}

/// Lac du Bonnet with `R_min` 0.2 mm and grain seeds of 1–1.5 mm, so that the grains fit in a
/// specimen of a few millimetres (a few hundred particles).
pub fn tiny_rock() -> Rock {
    let mut r = Rock::from_ron_str(LAC_DU_BONNET_RON, "lac_du_bonnet.ron").unwrap();
    r.packing.radius_min = 0.2e-3;
    for m in &mut r.minerals {
        m.seed_diameter_min = 1.0e-3;
        m.seed_diameter_max = 1.5e-3;
    }
    r
}

/// The tiny rock's 3 x 6 mm cylinder with random-number seed `seed` (a few hundred particles).
pub fn tiny_cylinder(seed: u64) -> SpecimenSpec {
    SpecimenSpec::new(
        Vessel::Cylinder {
            diameter_m: 3e-3,
            height_m: 6e-3,
        },
        seed,
    )
}

/// A fast uniaxial test: platens at 0.05 m/s after a 500-step ramp.
pub fn fast_ucs() -> UniaxialSettings {
    UniaxialSettings {
        platen_speed_m_s: 0.05,
        ramp_steps: 500,
        max_steps: 300_000,
        ..Default::default()
    }
}

/// A fast direct tension test: 1 mm grips at 0.05 m/s after a 500-step ramp.
pub fn fast_tension() -> TensionSettings {
    TensionSettings {
        grip_thickness_m: 1.0e-3,
        grip_speed_m_s: 0.05,
        ramp_steps: 500,
        max_steps: 300_000,
        ..Default::default()
    }
}
