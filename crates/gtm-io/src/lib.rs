//! `gtm-io`: the file formats of gtm. Scene files (RON), particle CSV, results (CSV/JSON), VTK
//! files for ParaView; atomic writes. It depends on the simulation crates only (not on
//! `gtm-texture` or `gtm-lab`): reading a CSV does not pull in the lab. The jobs that write run
//! directories (`gtm run`, the lab tests) are in `gtm-jobs`.
//!
//! * [`atomic`]: write to a temporary file, fsync, rename ([`write_atomic`],
//!   [`write_json_atomic`], [`write_ron_atomic`]). Every finished result file goes through it.
//! * [`fuzz`]: the deterministic mutation fuzzer every reader is run through
//!   (`gtm-jobs/tests/fuzz.rs`, and the unit tests of the readers above this crate).
//! * [`fault`]: the fault points (`GTM_FAULT`) of the tests that kill a run from outside.
//! * [`particles_csv`]: the sphere exchange format with other DEM codes (`x,y,z,r` in metres),
//!   bit-exact round trip.
//! * [`vtk`]: `.vtu` point clouds (particles, crack discs) and the `.pvd` time-series index for
//!   ParaView, written by hand.
//! * [`history`]: incremental time-series CSV ([`HistoryWriter`]) that survives a crash, and
//!   [`read_csv_table`].
//! * [`scene`]: the RON scene file ([`load_scene`], [`parse_scene`], [`Scene::validate`]) and
//!   [`build_simulation`].
//! * `test_util` (in tests, or with the feature `test-util`): a temporary directory removed on
//!   drop.
//!
//! Everything is SI; column and array names carry their unit (`time_s`, `axial_stress_pa`).
//! All errors are [`gtm_core::GtmError`]: [`GtmError::Io`](gtm_core::GtmError::Io) names the
//! path, [`GtmError::Parse`](gtm_core::GtmError::Parse) the file, the 1-based line and the
//! column. Nothing here panics on bad input.

#![warn(missing_docs)]

pub mod atomic;
pub mod fault;
pub mod fuzz;
pub mod history;
pub mod particles_csv;
pub mod scene;
pub mod vtk;

pub use atomic::{write_atomic, write_json_atomic, write_ron_atomic};
pub use history::{parse_csv_table, read_csv_table, HistoryWriter};
pub use particles_csv::{
    parse_packing_csv, parse_particles_csv, read_packing_csv, read_particles_csv,
    write_particles_csv, PARTICLES_CSV_HEADER,
};
pub use scene::{build_simulation, load_scene, parse_scene, Scene};
pub use vtk::{
    write_discs_vtu, write_points_vtu, write_points_vtu_with, PointData, PvdIndex, VtuEncoding,
};

/// Helpers shared by the unit tests of this crate and of the crates above it (feature
/// `test-util`).
#[cfg(any(test, feature = "test-util"))]
pub mod test_util {
    use std::path::{Path, PathBuf};
    use std::sync::atomic::{AtomicU64, Ordering};

    static COUNTER: AtomicU64 = AtomicU64::new(0);

    /// A fresh directory under the system temp dir, removed on drop.
    pub struct TempDir(PathBuf);

    impl TempDir {
        /// Create `gtm-io-test-<tag>-<pid>-<n>-<nanos>` under [`std::env::temp_dir`].
        pub fn new(tag: &str) -> Self {
            let nanos = std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos())
                .unwrap_or(0);
            let n = COUNTER.fetch_add(1, Ordering::Relaxed);
            let p = std::env::temp_dir().join(format!(
                "gtm-io-test-{tag}-{}-{n}-{nanos}",
                std::process::id()
            ));
            std::fs::create_dir_all(&p).expect("create temp dir");
            TempDir(p)
        }

        /// The directory.
        pub fn path(&self) -> &Path {
            &self.0
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}
