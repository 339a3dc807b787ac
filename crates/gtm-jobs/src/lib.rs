//! `gtm-jobs`: the jobs that write run directories, over the file formats of `gtm-io`.
//!
//! * [`runner`]: [`run_scene`], the `gtm run` job: `run.ron`, `history.csv`, `.vtu` frames with a
//!   `.pvd` index, `checkpoint.bin`, `particles.csv` and `summary.json` in one directory, with
//!   resume from the checkpoint.
//! * [`lab`]: the lab jobs ([`lab::run_ucs_job`], [`lab::run_triaxial_job`],
//!   [`lab::run_tension_job`], [`lab::run_brazilian_job`], [`lab::run_envelope_job`],
//!   [`lab::run_specimen_job`]): a cached textured specimen ([`lab::specimen_cached`]), a
//!   virtual test with its checkpoints, and one run directory with `summary.json`,
//!   `history.csv`, `cracks.csv`, VTU frames with `.pvd` indexes, PNG plots and `run.ron`.
//! * [`lock`]: one process per run directory ([`lock::RunLock`], `<dir>.lock` beside it).
//! * [`size`]: the specimen size presets ([`SpecimenSize`]: tiny, small, paper) of the lab
//!   commands and the studies.
//!
//! Everything is SI. All errors are [`gtm_core::GtmError`]; they name the field of the job (for
//! example `out_dir`, `resume`), never a command-line flag: the CLI says which flag sets a
//! field. Nothing here panics on bad input.

#![warn(missing_docs)]

pub mod lab;
pub mod lock;
pub mod runner;
pub mod size;

pub use size::SpecimenSize;

pub use runner::{
    check_scene_file, run_scene, run_scene_file, RunOutputs, RunStopReason, RunSummary, SceneCheck,
};
