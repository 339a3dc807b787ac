//! Checkpoints of a running test: a long test (a paper-size UCS takes hours) written
//! every [`Checkpointing::interval_s`] of wall time, atomically, to `<run dir>.checkpoint.bin`
//! beside its run directory, and resumed from there with [`Checkpointing::resume`]
//! (`gtm ucs|triaxial|tension|brazilian|envelope --resume`). A resumed test gives the result of
//! an uninterrupted one, bit for bit.
//! The file is removed once the run directory is written.

use std::path::{Path, PathBuf};

use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_lab::{BrazilianRun, TensionRun, TriaxialRun, UniaxialRun};
use gtm_sim::Simulation;
use serde::{Deserialize, Serialize};

use super::RunRecord;
use crate::atomic::write_atomic;

/// When to checkpoint a test, and whether to resume from a checkpoint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Checkpointing {
    /// Wall time between two checkpoints \[s\].
    pub interval_s: Real,
    /// Continue from the checkpoint beside the run directory, if there is one.
    pub resume: bool,
}

impl Default for Checkpointing {
    /// Every 10 minutes; no resume.
    fn default() -> Self {
        Checkpointing {
            interval_s: 600.0,
            resume: false,
        }
    }
}

/// The checkpoint file of the run directory `dir`: `<dir>.checkpoint.bin` beside it.
pub fn checkpoint_path(dir: &Path) -> PathBuf {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "run".into());
    dir.with_file_name(format!("{name}.checkpoint.bin"))
}

/// The state of the protocol in a checkpoint.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub(crate) enum RunState {
    Uniaxial(UniaxialRun),
    Triaxial(TriaxialRun),
    Tension(TensionRun),
    Brazilian(BrazilianRun),
}

/// What a checkpoint holds: the inputs it was written for, the simulation, the protocol state
/// and what the run directory needs from the start of the test.
#[derive(Debug, Serialize, Deserialize)]
pub(crate) struct TestCheckpoint {
    /// `run.ron` of the test (threads left out: results do not depend on them), as RON text.
    pub inputs: String,
    /// [`Simulation::checkpoint`] bytes.
    pub sim: Vec<u8>,
    pub run: RunState,
    pub cracks0: usize,
    pub initial: Vec<Vec3>,
    pub t_start: Real,
    pub contacts: usize,
    /// Wall time of the test before the checkpoint \[s\].
    pub elapsed_s: Real,
}

/// The record as compared between a checkpoint and a resumed run.
pub(crate) fn inputs_of(record: &RunRecord) -> Result<String> {
    let mut r = record.clone();
    r.threads = None;
    ron::ser::to_string(&r).map_err(|e| GtmError::Io {
        path: "checkpoint".into(),
        message: e.to_string(),
    })
}

pub(crate) fn write(path: &Path, ck: &TestCheckpoint) -> Result<()> {
    let bytes = bincode::serialize(ck).map_err(|e| GtmError::Io {
        path: path.display().to_string(),
        message: format!("cannot encode the checkpoint: {e}"),
    })?;
    write_atomic(path, &bytes)
}

/// Read the checkpoint at `path` and check that it was written for `inputs`.
///
/// # Errors
/// [`GtmError::Io`] when it cannot be read, [`GtmError::Parse`] when it is not a checkpoint of
/// this version, [`GtmError::InvalidInput`] naming `--resume` when its inputs differ.
pub(crate) fn read(path: &Path, inputs: &str) -> Result<(TestCheckpoint, Simulation)> {
    let bytes = std::fs::read(path).map_err(|e| GtmError::Io {
        path: path.display().to_string(),
        message: format!("cannot read the checkpoint: {e}"),
    })?;
    let ck: TestCheckpoint = bincode::deserialize(&bytes).map_err(|e| GtmError::Parse {
        file: path.display().to_string(),
        line: 0,
        message: format!("not a gtm test checkpoint of this version: {e}"),
    })?;
    if ck.inputs != inputs {
        return Err(GtmError::invalid(
            "--resume",
            path.display(),
            "the checkpoint was written for other inputs (rock, specimen, protocol, analysis or \
             version); run without --resume to start again",
        ));
    }
    let sim = Simulation::from_checkpoint(&ck.sim)?;
    Ok((ck, sim))
}

/// Writes the checkpoints of one test run at most every `interval_s` of wall time.
pub(crate) struct Saver {
    pub path: PathBuf,
    pub inputs: String,
    pub interval_s: Real,
    pub last: std::time::Instant,
    pub cracks0: usize,
    pub initial: Vec<Vec3>,
    pub t_start: Real,
    pub contacts: usize,
    /// Wall time before this process took the test up \[s\], and when it did.
    pub elapsed_before: Real,
    pub clock: std::time::Instant,
}

impl Saver {
    /// Write a checkpoint of `sim` and the protocol state if `interval_s` has passed.
    pub fn maybe_save(&mut self, sim: &Simulation, state: impl FnOnce() -> RunState) -> Result<()> {
        if self.last.elapsed().as_secs_f64() < self.interval_s {
            return Ok(());
        }
        let ck = TestCheckpoint {
            inputs: self.inputs.clone(),
            sim: sim.checkpoint()?,
            run: state(),
            cracks0: self.cracks0,
            initial: self.initial.clone(),
            t_start: self.t_start,
            contacts: self.contacts,
            elapsed_s: self.elapsed_before + self.clock.elapsed().as_secs_f64(),
        };
        write(&self.path, &ck)?;
        self.last = std::time::Instant::now();
        Ok(())
    }
}
