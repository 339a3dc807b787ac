//! What the integration tests of gtm-jobs share: a fresh temporary directory and the tiny rock.

use std::path::PathBuf;

use gtm_texture::rock::LAC_DU_BONNET_RON;
use gtm_texture::Rock;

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
