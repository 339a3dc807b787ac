//! `gtm-studies`: the studies behind `cargo xtask stability`, `sweep`, `convergence`, `calibrate`
//! and `report`, as a library.
//!
//! * [`stability`]: the stability matrix on tiny specimens (stable, clear error, or FAILED per
//!   case).
//! * [`sweep`]: parameter sweeps (aspect ratio, dip angle, confining stress).
//! * [`convergence`]: error against run time of the uniaxial and tension tests, and the
//!   recommended setting.
//! * [`calibrate`]: the two-stage calibration of the micro-parameters to a targets file.
//! * [`report`]: every study's Markdown summary gathered into `results/REPORT.md`.
//! * [`batch`]: a study's cases as job files for a batch system (`--emit-jobs`,
//!   `gtm case run`, `cargo xtask collect`).
//! * [`stats`]: paired statistics over seeds (standard error, Student's t, the verdict).
//! * [`cases`]: the lab cases the studies run (specimen, settings, test, outcome).
//! * [`executor`]: the run executor ([`executor::Study`]): results cached by the hash of their
//!   inputs, one atomic JSON per case, resume, parallel cases.
//! * [`output`]: Markdown tables, CSV files and number formatting of the studies.

#![warn(missing_docs)]

pub mod batch;
pub mod calibrate;
pub mod cases;
pub mod convergence;
pub mod executor;
pub mod output;
pub mod report;
pub mod stability;
pub mod stats;
pub mod sweep;

use std::path::{Path, PathBuf};

/// `p` relative to the workspace root when it lies inside it, else as given.
pub fn workspace_relative(p: &Path) -> String {
    let root = workspace_root();
    p.strip_prefix(&root)
        .map(|r| r.display().to_string())
        .unwrap_or_else(|_| p.display().to_string())
}

/// The root of the gtm workspace (two levels above this crate): where `data/` and `results/`
/// are.
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .ancestors()
        .nth(2)
        .expect("gtm-studies lives in crates/ of the workspace")
        .to_path_buf()
}

/// Helpers shared by the unit tests.
#[cfg(test)]
pub(crate) mod test_util {
    use gtm_contact::BondStrength;
    use gtm_core::material::Material;
    use gtm_core::particles::ParticleStore;
    use gtm_core::Vec3;
    use gtm_sim::reference_packings::relaxed_box_packing;
    use gtm_sim::{SimSettings, Simulation};

    pub use gtm_io::test_util::TempDir;

    /// A small flat-jointed box of about 200 spheres (no texture), for settings tests.
    pub fn bonded_block() -> Simulation {
        let mm = 1e-3;
        let (pos, rad) = relaxed_box_packing(
            200,
            Vec3::new(3.0, 3.0, 6.0) * mm,
            0.3 * mm,
            0.5 * mm,
            3,
            20,
        );
        let mut p = ParticleStore::new();
        for (x, r) in pos.iter().zip(&rad) {
            p.push(*x, *r, 2650.0, 0).unwrap();
        }
        let mat = Material {
            name: "rock".into(),
            density_kg_m3: 2650.0,
            effective_modulus_pa: 20e9,
            stiffness_ratio: 1.5,
            friction: 0.5,
            normal_damping_ratio: 0.0,
            shear_damping_ratio: 0.0,
        };
        let settings = SimSettings {
            local_damping: 0.7,
            ..Default::default()
        };
        let mut sim = Simulation::new(p, vec![mat], vec![], settings).unwrap();
        let strength = BondStrength::new(10e6, 30e6, 30f64.to_radians()).unwrap();
        sim.install_uniform_flat_joints(0.05 * 0.3 * mm, 20e9, 1.5, 0.5, strength)
            .unwrap();
        sim
    }
}
