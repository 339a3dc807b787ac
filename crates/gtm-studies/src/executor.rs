//! The run executor behind every study: a list of independent cases, run in parallel, each
//! result stored under the hash of its inputs, so that an interrupted study resumes where it
//! stopped.
//!
//! * A **case** is a serde-serialisable input struct ([`StudyCase`]). Its **key** is the FNV-1a
//!   hash ([`gtm_texture::fnv1a64`]) of the RON serialisation of `(study, version, case)`:
//!   the study name and its [`Study::version`] (bumped when the study's code changes what a
//!   case computes) are part of it, so changed inputs or changed code give new keys.
//! * A finished case is stored as `<results_dir>/<study>/runs/<key as 16 hex digits>.json`
//!   ([`RunFile`]: key, study, version, the case itself, the outcome, run time, threads), written
//!   atomically (temporary file + rename, [`gtm_io::atomic::write_json_atomic`]): a file is
//!   either complete or absent, never half-written.
//! * On a later run a case whose file exists, parses, and holds **the same inputs** (its key and
//!   the RON text the key was computed from, so a hash collision or a file copied under another
//!   name never hands back the wrong result) with a finished outcome is **not run again**. A
//!   file that does not parse is ignored and overwritten. The JSON is read with serde_json's
//!   exact float parsing (`float_roundtrip`), so a reused output is bit for bit the one
//!   computed.
//! * A case that returns an error or panics is recorded as [`RunOutcome::Failed`] with its
//!   message, and the study goes on with the other cases. Failed cases are run again on the
//!   next invocation (their failure may have been fixed); finished ones are not.
//! * The key sees the inputs, the study version and (through the cases) the genesis version,
//!   not the code of the engine or of the protocols: after such a change run the study with
//!   [`Study::rerun`] (`--rerun`), which ignores the finished files and overwrites them.
//! * With [`Study::fail_fast`] a failure stops the study: cases not yet started are skipped
//!   (not recorded) — the same state as a study killed at that point, which the next
//!   invocation resumes.
//! * **Parallelism**: the cases run on [`Study::jobs`] worker threads (default: the number of
//!   cores), each taking the next case not yet started. Each case runs inside its own local rayon pool of
//!   [`Study::threads_per_case`] threads (default 1), so the simulation inside a case (which
//!   parallelises its force pass with rayon) does not compete with the other cases for the
//!   cores. gtm simulations are bit-identical for any thread count, so the thread choice never
//!   changes a result (it is recorded in the run file all the same).
//! * **Batch runs** ([`crate::batch`]): a case can also be computed elsewhere, one process per
//!   case, by [`Study::compute`] (the function [`Study::run`] calls for every case it runs), and
//!   its run file checked ([`Study::check_run_file`]) and copied back. A study run with
//!   [`Study::only_reuse`] then takes every case from its run file, finished or failed, and
//!   computes none.

use anyhow::{Context, Result};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// An input of a study: serialisable (its key is the hash of its RON text) and labelled.
pub trait StudyCase: Serialize + DeserializeOwned + Clone + Send + Sync {
    /// A short human label for progress lines and tables (`AR 2, seed 1`).
    fn label(&self) -> String;
}

/// How a case ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum RunOutcome<O> {
    /// The case function returned this output.
    Finished(O),
    /// The case function returned an error or panicked.
    Failed {
        /// The error message (with its context chain) or the panic message.
        error: String,
    },
}

impl<O> RunOutcome<O> {
    /// The output of a finished case.
    pub fn finished(&self) -> Option<&O> {
        match self {
            RunOutcome::Finished(o) => Some(o),
            RunOutcome::Failed { .. } => None,
        }
    }

    /// The error message of a failed case.
    pub fn error(&self) -> Option<&str> {
        match self {
            RunOutcome::Finished(_) => None,
            RunOutcome::Failed { error } => Some(error),
        }
    }
}

/// The content of one run file `<study>/runs/<key>.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RunFile<C, O> {
    /// The key, 16 hex digits (also the file name).
    pub key: String,
    /// Study name.
    pub study: String,
    /// Study version.
    pub version: u32,
    /// Human label of the case.
    pub label: String,
    /// The RON text the key was computed from: compared on loading, so that a hash collision
    /// never hands back the result of other inputs (empty in files of the first format, which
    /// are matched by their key alone).
    #[serde(default)]
    pub inputs_ron: String,
    /// The inputs.
    pub case: C,
    /// The result.
    pub outcome: RunOutcome<O>,
    /// Wall-clock time of the case \[s\] (the original run's, when reused).
    pub run_time_s: f64,
    /// Threads the case ran on.
    pub threads: usize,
}

/// One case of a finished study run: the run file and whether it was reused from disk.
#[derive(Debug, Clone)]
pub struct CaseRun<C, O> {
    /// What is (now) stored on disk.
    pub file: RunFile<C, O>,
    /// Loaded from an earlier run rather than computed now.
    pub reused: bool,
}

/// A study: a name, a results directory and how to run its cases.
#[derive(Debug, Clone)]
pub struct Study {
    /// Name; the run files go to `<results_dir>/<name>/runs/`.
    pub name: String,
    /// Version of the study's code, part of every key.
    pub version: u32,
    /// Root of all results (`results/`).
    pub results_dir: PathBuf,
    /// Cases run at the same time (≥ 1).
    pub jobs: usize,
    /// Threads of each case's own rayon pool (≥ 1).
    pub threads_per_case: usize,
    /// Stop starting new cases after the first failure.
    pub fail_fast: bool,
    /// Run every case again, ignoring finished run files (the key sees the inputs, the study
    /// version and the genesis version, not the engine or protocol code).
    pub rerun: bool,
    /// Print one line per case to stderr.
    pub verbose: bool,
    /// Compute no case: take every case from its run file, finished or failed (after
    /// [`crate::batch::collect`]); a case without a valid run file is an error that names it.
    pub only_reuse: bool,
}

/// The number of cores (rayon's view, which honours `RAYON_NUM_THREADS`).
pub fn default_jobs() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// `key` as the 16-hex-digit file stem.
pub fn key_hex(key: u64) -> String {
    format!("{key:016x}")
}

impl Study {
    /// A study with the default parallelism (jobs = cores, 1 thread per case), verbose.
    pub fn new(name: impl Into<String>, version: u32, results_dir: &Path) -> Self {
        Study {
            name: name.into(),
            version,
            results_dir: results_dir.to_path_buf(),
            jobs: default_jobs(),
            threads_per_case: 1,
            fail_fast: false,
            rerun: false,
            verbose: true,
            only_reuse: false,
        }
    }

    /// `<results_dir>/<name>`: where the study writes its tables, plots and summary.
    pub fn dir(&self) -> PathBuf {
        self.results_dir.join(&self.name)
    }

    /// `<results_dir>/<name>/runs`.
    pub fn runs_dir(&self) -> PathBuf {
        self.dir().join("runs")
    }

    /// The RON text of `(study, version, case)`, which the key hashes.
    ///
    /// # Errors
    /// When the case cannot be serialised to RON.
    pub fn inputs_ron<C: Serialize>(&self, case: &C) -> Result<String> {
        ron::to_string(&(&self.name, self.version, case))
            .context("serialising a case to RON for its key")
    }

    /// The key of a case: FNV-1a of [`Study::inputs_ron`].
    ///
    /// # Errors
    /// When the case cannot be serialised to RON.
    pub fn key<C: Serialize>(&self, case: &C) -> Result<u64> {
        Ok(gtm_texture::fnv1a64(self.inputs_ron(case)?.as_bytes()))
    }

    /// The run file of a case.
    ///
    /// # Errors
    /// As [`Study::key`].
    pub fn run_file_path<C: Serialize>(&self, case: &C) -> Result<PathBuf> {
        Ok(self
            .runs_dir()
            .join(format!("{}.json", key_hex(self.key(case)?))))
    }

    /// A finished earlier run of `case`, if its file exists, parses, holds the same case and a
    /// finished outcome.
    pub fn load_finished<C: StudyCase, O: DeserializeOwned>(
        &self,
        case: &C,
    ) -> Option<RunFile<C, O>> {
        self.load_any(case)
            .filter(|f: &RunFile<C, O>| f.outcome.finished().is_some())
    }

    /// An earlier run of `case`, finished or failed, if its file exists, parses and holds the
    /// same case and version.
    pub fn load_any<C: StudyCase, O: DeserializeOwned>(&self, case: &C) -> Option<RunFile<C, O>> {
        let path = self.run_file_path(case).ok()?;
        let text = std::fs::read_to_string(path).ok()?;
        let file: RunFile<C, O> = serde_json::from_str(&text).ok()?;
        let inputs = self.inputs_ron(case).ok()?;
        let same = file.key == key_hex(gtm_texture::fnv1a64(inputs.as_bytes()))
            && (file.inputs_ron.is_empty() || file.inputs_ron == inputs);
        (same && file.version == self.version).then_some(file)
    }

    /// Read the run file at `path` (written by [`Study::compute`] somewhere else) and check that
    /// it belongs to this study: its `study` and `version` are this study's, its `key` is the
    /// file name and the hash of its `inputs_ron`, and `inputs_ron` is the RON text of its
    /// `case`. Returns the file and its text (to be copied as it is).
    ///
    /// # Errors
    /// Naming the file and the field: unreadable, not a run file of this case type (the JSON
    /// error with its line and column), or a field that does not match.
    pub fn check_run_file<C: StudyCase, O: DeserializeOwned>(
        &self,
        path: &Path,
    ) -> Result<(RunFile<C, O>, String)> {
        let shown = path.display();
        let text =
            std::fs::read_to_string(path).with_context(|| format!("reading run file {shown}"))?;
        let file: RunFile<C, O> = serde_json::from_str(&text).map_err(|e| {
            anyhow::anyhow!(
                "run file {shown}: not a run file of study {}: {e}",
                self.name
            )
        })?;
        let bad = |field: &str, value: &dyn std::fmt::Display, want: &dyn std::fmt::Display| {
            anyhow::anyhow!("run file {shown}: `{field}` is {value}, expected {want}")
        };
        if file.study != self.name {
            return Err(bad("study", &file.study, &self.name));
        }
        if file.version != self.version {
            return Err(bad("version", &file.version, &self.version));
        }
        let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
        if file.key != stem {
            return Err(bad("key", &file.key, &format!("{stem} (the file name)")));
        }
        let inputs = self.inputs_ron(&file.case)?;
        if file.inputs_ron != inputs {
            return Err(bad(
                "inputs_ron",
                &"not the RON text of `case`",
                &"the text the key was computed from",
            ));
        }
        let key = key_hex(gtm_texture::fnv1a64(inputs.as_bytes()));
        if file.key != key {
            return Err(bad(
                "key",
                &file.key,
                &format!("{key} (the hash of `inputs_ron`)"),
            ));
        }
        Ok((file, text))
    }

    /// Compute one case with `run` inside its own pool of [`Study::threads_per_case`] threads,
    /// catching errors and panics, and return its run file (not written: see
    /// [`write_run_file`]). Every case a study runs goes through here, locally
    /// ([`Study::run`]) or as a batch job ([`crate::batch::run_job_file`]).
    ///
    /// # Errors
    /// When the key cannot be computed or the thread pool cannot be built.
    pub fn compute<C, O, F>(&self, case: &C, run: F) -> Result<RunFile<C, O>>
    where
        C: StudyCase,
        F: Fn(&C) -> Result<O> + Sync,
        O: Send,
    {
        let inputs_ron = self.inputs_ron(case)?;
        let key = gtm_texture::fnv1a64(inputs_ron.as_bytes());
        let threads = self.threads_per_case.max(1);
        let inner = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .context("building a case's thread pool")?;
        let t0 = Instant::now();
        let result = inner.install(|| catch_unwind(AssertUnwindSafe(|| run(case))));
        let run_time_s = t0.elapsed().as_secs_f64();
        let outcome = match result {
            Ok(Ok(o)) => RunOutcome::Finished(o),
            Ok(Err(e)) => RunOutcome::Failed {
                error: format!("{e:#}"),
            },
            Err(panic) => RunOutcome::Failed {
                error: format!("panicked: {}", panic_message(&panic)),
            },
        };
        Ok(RunFile {
            key: key_hex(key),
            study: self.name.clone(),
            version: self.version,
            label: case.label(),
            inputs_ron,
            case: case.clone(),
            outcome,
            run_time_s,
            threads,
        })
    }

    /// Run every case not finished before, in parallel, and return all of them in the order of
    /// `cases` (`None` for cases skipped after a failure with [`Study::fail_fast`]). `run` is the
    /// case function; its errors and panics are recorded, not propagated.
    ///
    /// # Errors
    /// Only when a key cannot be computed, a thread pool cannot be built or a run file cannot be
    /// written.
    pub fn run<C, O, F>(&self, cases: &[C], run: F) -> Result<Vec<Option<CaseRun<C, O>>>>
    where
        C: StudyCase,
        O: Serialize + DeserializeOwned + Clone + Send + Sync,
        F: Fn(&C) -> Result<O> + Sync,
    {
        std::fs::create_dir_all(self.runs_dir())
            .with_context(|| format!("creating {}", self.runs_dir().display()))?;
        let total = cases.len();
        let done = AtomicUsize::new(0);
        let stop = AtomicBool::new(false);
        let log = Mutex::new(());
        let say = |line: String| {
            if self.verbose {
                let _g = log.lock();
                eprintln!("[{}] {line}", self.name);
            }
        };
        if self.only_reuse {
            let mut missing = Vec::new();
            let mut runs = Vec::new();
            for case in cases {
                match self.load_any::<C, O>(case) {
                    Some(file) => runs.push(Some(CaseRun { file, reused: true })),
                    None => missing.push(format!(
                        "{} ({})",
                        case.label(),
                        self.run_file_path(case)?.display()
                    )),
                }
            }
            if !missing.is_empty() {
                anyhow::bail!(
                    "{} of {} case(s) of study {} have no valid run file: {}",
                    missing.len(),
                    total,
                    self.name,
                    missing.join(", ")
                );
            }
            say(format!("{total} case(s) taken from their run files"));
            return Ok(runs);
        }
        let one = |case: &C| -> Result<Option<CaseRun<C, O>>> {
            if let Some(file) = (!self.rerun)
                .then(|| self.load_finished::<C, O>(case))
                .flatten()
            {
                let k = done.fetch_add(1, Ordering::Relaxed) + 1;
                say(format!(
                    "[{k}/{total}] {} (reused {})",
                    file.label, file.key
                ));
                return Ok(Some(CaseRun { file, reused: true }));
            }
            if stop.load(Ordering::Relaxed) {
                return Ok(None);
            }
            let label = case.label();
            say(format!("start {label}"));
            let file = self.compute(case, &run)?;
            if file.outcome.finished().is_none() && self.fail_fast {
                stop.store(true, Ordering::Relaxed);
            }
            if !write_run_file(&self.runs_dir(), &file)? {
                say(format!(
                    "warning: the result of {label} does not read back from JSON (a non-finite \
                     number?); it will be run again next time"
                ));
            }
            let run_time_s = file.run_time_s;
            let k = done.fetch_add(1, Ordering::Relaxed) + 1;
            match file.outcome.error() {
                None => say(format!("[{k}/{total}] {label}: done in {run_time_s:.1} s")),
                Some(e) => say(format!(
                    "[{k}/{total}] {label}: FAILED after {run_time_s:.1} s: {e}"
                )),
            }
            Ok(Some(CaseRun {
                file,
                reused: false,
            }))
        };
        // Plain worker threads pulling the next case from a shared index: a rayon pool would
        // let a worker that waits on a case's inner pool steal and start further cases.
        let next = AtomicUsize::new(0);
        let slots: Vec<Slot<C, O>> = cases.iter().map(|_| Mutex::new(None)).collect();
        std::thread::scope(|scope| {
            for _ in 0..self.jobs.max(1).min(cases.len().max(1)) {
                scope.spawn(|| loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    if k >= cases.len() {
                        break;
                    }
                    let r = one(&cases[k]);
                    *slots[k].lock().unwrap_or_else(|e| e.into_inner()) = Some(r);
                });
            }
        });
        let results: Vec<Result<Option<CaseRun<C, O>>>> = slots
            .into_iter()
            .map(|m| {
                m.into_inner()
                    .unwrap_or_else(|e| e.into_inner())
                    .unwrap_or(Ok(None))
            })
            .collect();
        let results: Vec<Option<CaseRun<C, O>>> = results.into_iter().collect::<Result<_>>()?;
        let reused = results.iter().flatten().filter(|r| r.reused).count();
        let failed = results
            .iter()
            .flatten()
            .filter(|r| r.file.outcome.finished().is_none())
            .count();
        let skipped = results.iter().filter(|r| r.is_none()).count();
        say(format!(
            "{} case(s): {} run now, {reused} reused, {failed} failed, {skipped} skipped",
            total,
            total - reused - skipped
        ));
        Ok(results)
    }
}

/// Write `file` atomically as `<dir>/<key>.json`; returns whether it reads back from JSON (a
/// non-finite number in an output does not, and the case is then run again next time).
///
/// # Errors
/// When the file cannot be written (the message names the case).
pub fn write_run_file<C, O>(dir: &Path, file: &RunFile<C, O>) -> Result<bool>
where
    C: Serialize + DeserializeOwned,
    O: Serialize + DeserializeOwned,
{
    let path = dir.join(format!("{}.json", file.key));
    let reads_back = serde_json::to_string(file)
        .ok()
        .and_then(|t| serde_json::from_str::<RunFile<C, O>>(&t).ok())
        .is_some();
    gtm_io::atomic::write_json_atomic(&path, file)
        .map_err(|e| anyhow::anyhow!("{e}"))
        .with_context(|| format!("writing the run file of {}", file.label))?;
    Ok(reads_back)
}

/// The result of one case while the study runs.
type Slot<C, O> = Mutex<Option<Result<Option<CaseRun<C, O>>>>>;

/// The finished cases of a study: case, output, run time \[s\].
pub type Finished<C, O> = Vec<(C, O, f64)>;

/// The failed cases of a study: label, error message.
pub type Failures = Vec<(String, String)>;

/// The message of a caught panic.
fn panic_message(p: &Box<dyn std::any::Any + Send>) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_string()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "(no message)".to_string()
    }
}

/// Split the runs of a study into the finished outputs (with their cases and run times) and
/// the failures `(label, message)`; skipped cases are counted in neither.
pub fn partition<C: Clone, O: Clone>(runs: &[Option<CaseRun<C, O>>]) -> (Finished<C, O>, Failures) {
    let mut ok = Vec::new();
    let mut failed = Vec::new();
    for r in runs.iter().flatten() {
        match &r.file.outcome {
            RunOutcome::Finished(o) => ok.push((r.file.case.clone(), o.clone(), r.file.run_time_s)),
            RunOutcome::Failed { error } => failed.push((r.file.label.clone(), error.clone())),
        }
    }
    (ok, failed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::TempDir;

    #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
    struct Fake {
        id: u32,
        x: f64,
    }

    impl StudyCase for Fake {
        fn label(&self) -> String {
            format!("fake {}", self.id)
        }
    }

    fn cases() -> Vec<Fake> {
        (0..8)
            .map(|id| Fake {
                id,
                // Not exactly representable, and with 17 significant digits: the comparison on
                // loading must not depend on how JSON writes and parses floats.
                x: id as f64 / 3.0 + 0.1 + 1e-9 * std::f64::consts::PI,
            })
            .collect()
    }

    fn study(dir: &Path) -> Study {
        Study {
            verbose: false,
            jobs: 2,
            ..Study::new("fake", 1, dir)
        }
    }

    /// Per-case counters of how often the case function ran.
    fn counters() -> Vec<AtomicUsize> {
        (0..8).map(|_| AtomicUsize::new(0)).collect()
    }

    fn count(c: &[AtomicUsize]) -> Vec<usize> {
        c.iter().map(|a| a.load(Ordering::SeqCst)).collect()
    }

    #[test]
    fn keys_follow_the_inputs_and_the_version() {
        let d = TempDir::new("keys");
        let s = study(d.path());
        let a = Fake { id: 1, x: 0.5 };
        let b = Fake { id: 1, x: 0.25 };
        assert_eq!(s.inputs_ron(&a).unwrap(), "(\"fake\",1,(id:1,x:0.5))");
        assert_eq!(s.key(&a).unwrap(), s.key(&a.clone()).unwrap());
        assert_ne!(s.key(&a).unwrap(), s.key(&b).unwrap());
        let s2 = Study {
            version: 2,
            ..s.clone()
        };
        assert_ne!(s.key(&a).unwrap(), s2.key(&a).unwrap());
        let text = ron::to_string(&("fake", 1u32, &a)).unwrap();
        assert_eq!(s.key(&a).unwrap(), gtm_texture::fnv1a64(text.as_bytes()));
        assert!(s
            .run_file_path(&a)
            .unwrap()
            .ends_with(format!("runs/{}.json", key_hex(s.key(&a).unwrap()))));
    }

    /// A study interrupted by a failing case resumes without redoing the finished
    /// cases; only the failed one runs again.
    #[test]
    fn an_interrupted_study_resumes_without_redoing_finished_cases() {
        let d = TempDir::new("resume");
        let s = study(d.path());
        let cs = cases();
        let ran = counters();
        let broken = AtomicBool::new(true);
        let f = |c: &Fake| -> Result<f64> {
            ran[c.id as usize].fetch_add(1, Ordering::SeqCst);
            if c.id == 3 && broken.load(Ordering::SeqCst) {
                anyhow::bail!("case 3 broke");
            }
            Ok(c.x * 2.0)
        };
        let first = s.run(&cs, f).unwrap();
        assert_eq!(count(&ran), vec![1; 8]);
        let (ok, failed) = partition(&first);
        assert_eq!(ok.len(), 7);
        assert_eq!(
            failed,
            vec![("fake 3".to_string(), "case 3 broke".to_string())]
        );
        // The failure is on disk with its message.
        let text = std::fs::read_to_string(s.run_file_path(&cs[3]).unwrap()).unwrap();
        assert!(text.contains("case 3 broke"), "{text}");
        // Second run: the cause is fixed; only case 3 runs again.
        broken.store(false, Ordering::SeqCst);
        let second = s.run(&cs, f).unwrap();
        assert_eq!(count(&ran), vec![1, 1, 1, 2, 1, 1, 1, 1]);
        for (k, r) in second.iter().enumerate() {
            let r = r.as_ref().unwrap();
            assert_eq!(r.reused, k != 3, "case {k}");
            assert_eq!(r.file.outcome, RunOutcome::Finished(cs[k].x * 2.0));
        }
        // Third run: nothing runs.
        s.run(&cs, f).unwrap();
        assert_eq!(count(&ran), vec![1, 1, 1, 2, 1, 1, 1, 1]);
        // With `rerun`, everything runs again.
        let again = Study {
            rerun: true,
            ..s.clone()
        };
        again.run(&cs, f).unwrap();
        assert_eq!(count(&ran), vec![2, 2, 2, 3, 2, 2, 2, 2]);
    }

    /// A panicking case is recorded, the others finish; with `fail_fast` (a study killed at that
    /// point) the cases not yet started are skipped and run on the next invocation, while the
    /// ones finished before the failure are not redone.
    #[test]
    fn an_aborted_study_resumes_where_it_stopped() {
        let d = TempDir::new("abort");
        let s = Study {
            jobs: 1,
            fail_fast: true,
            ..study(d.path())
        };
        let cs = cases();
        let ran = counters();
        let broken = AtomicBool::new(true);
        let f = |c: &Fake| -> Result<u32> {
            ran[c.id as usize].fetch_add(1, Ordering::SeqCst);
            if c.id == 3 && broken.load(Ordering::SeqCst) {
                panic!("abort in case 3");
            }
            Ok(c.id)
        };
        let first = s.run(&cs, f).unwrap();
        // One job, in order: 0, 1, 2 finished, 3 panicked, the rest never started.
        assert_eq!(count(&ran), vec![1, 1, 1, 1, 0, 0, 0, 0]);
        assert!(first[4..].iter().all(|r| r.is_none()));
        let e = first[3].as_ref().unwrap().file.outcome.error().unwrap();
        assert!(e.contains("panicked: abort in case 3"), "{e}");
        broken.store(false, Ordering::SeqCst);
        let second = s.run(&cs, f).unwrap();
        assert_eq!(count(&ran), vec![1, 1, 1, 2, 1, 1, 1, 1]);
        assert!(second.iter().all(|r| r.is_some()));
        let reused: Vec<bool> = second.iter().map(|r| r.as_ref().unwrap().reused).collect();
        assert_eq!(
            reused,
            [true, true, true, false, false, false, false, false]
        );
    }

    /// A truncated run file (or a stray temporary file of a killed write) does not count as
    /// finished, and a run file of other inputs under the same name is not taken.
    #[test]
    fn damaged_or_foreign_run_files_are_not_reused() {
        let d = TempDir::new("damaged");
        let s = study(d.path());
        let cs = cases();
        let ran = counters();
        let f = |c: &Fake| -> Result<u32> {
            ran[c.id as usize].fetch_add(1, Ordering::SeqCst);
            Ok(c.id)
        };
        s.run(&cs, f).unwrap();
        // Case 1: truncated. Case 2: the file of case 5 under case 2's name. A stray temp file.
        let p1 = s.run_file_path(&cs[1]).unwrap();
        let t = std::fs::read_to_string(&p1).unwrap();
        std::fs::write(&p1, &t[..t.len() / 2]).unwrap();
        let p2 = s.run_file_path(&cs[2]).unwrap();
        std::fs::copy(s.run_file_path(&cs[5]).unwrap(), &p2).unwrap();
        std::fs::write(s.runs_dir().join(".x.json.tmp.1.0"), "{").unwrap();
        let second = s.run(&cs, f).unwrap();
        assert_eq!(count(&ran), vec![1, 2, 2, 1, 1, 1, 1, 1]);
        assert_eq!(
            second[2].as_ref().unwrap().file.outcome,
            RunOutcome::Finished(2)
        );
    }

    /// With `only_reuse` every case comes from its run file, finished or failed, and none is
    /// computed; a case without a run file is an error that names it.
    #[test]
    fn only_reuse_computes_nothing_and_names_missing_cases() {
        let d = TempDir::new("reuse");
        let s = study(d.path());
        let cs = cases();
        let f = |c: &Fake| -> Result<u32> {
            if c.id == 2 {
                anyhow::bail!("two fails");
            }
            Ok(c.id)
        };
        s.run(&cs, f).unwrap();
        let offline = Study {
            only_reuse: true,
            ..s.clone()
        };
        let ran = AtomicUsize::new(0);
        let g = |_: &Fake| -> Result<u32> {
            ran.fetch_add(1, Ordering::SeqCst);
            Ok(99)
        };
        let runs = offline.run(&cs, g).unwrap();
        assert_eq!(ran.load(Ordering::SeqCst), 0);
        assert!(runs.iter().all(|r| r.as_ref().unwrap().reused));
        assert_eq!(
            runs[2].as_ref().unwrap().file.outcome.error(),
            Some("two fails")
        );
        assert_eq!(
            runs[5].as_ref().unwrap().file.outcome,
            RunOutcome::Finished(5)
        );
        std::fs::remove_file(s.run_file_path(&cs[4]).unwrap()).unwrap();
        let e = offline.run(&cs, g).unwrap_err().to_string();
        assert!(
            e.starts_with("1 of 8 case(s) of study fake have no valid run file: fake 4 ("),
            "{e}"
        );
        assert_eq!(ran.load(Ordering::SeqCst), 0);
    }

    /// A run file computed elsewhere is checked field by field before it is taken.
    #[test]
    fn run_files_from_elsewhere_are_checked_by_field() {
        let d = TempDir::new("check");
        let s = study(d.path());
        let c = Fake { id: 1, x: 0.5 };
        let file: RunFile<Fake, f64> = s.compute(&c, |c| Ok(c.x)).unwrap();
        assert_eq!(file.key, key_hex(s.key(&c).unwrap()));
        assert_eq!(file.outcome, RunOutcome::Finished(0.5));
        let out = d.path().join("out");
        std::fs::create_dir_all(&out).unwrap();
        assert!(write_run_file(&out, &file).unwrap());
        let good = out.join(format!("{}.json", file.key));
        let (back, text) = s.check_run_file::<Fake, f64>(&good).unwrap();
        assert_eq!(back.case, c);
        assert_eq!(text, std::fs::read_to_string(&good).unwrap());
        let original = text.clone();
        let bad = |name: &str, text: &str| -> String {
            let p = out.join(name);
            std::fs::write(&p, text).unwrap();
            let e = s.check_run_file::<Fake, f64>(&p).unwrap_err().to_string();
            assert!(e.contains(&p.display().to_string()), "{e}");
            e
        };
        let name = format!("{}.json", file.key);
        let e = bad(&name, &original.replace("\"version\": 1", "\"version\": 3"));
        assert!(e.contains("`version` is 3, expected 1"), "{e}");
        let e = bad(
            &name,
            &original.replace("\"study\": \"fake\"", "\"study\": \"other\""),
        );
        assert!(e.contains("`study` is other, expected fake"), "{e}");
        let e = bad("0000000000000001.json", &original);
        assert!(e.contains("`key`") && e.contains("file name"), "{e}");
        let e = bad(&name, &original.replace("\"id\": 1", "\"id\": 2"));
        assert!(e.contains("`inputs_ron`"), "{e}");
        let e = bad(&name, &original[..original.len() - 9]);
        assert!(e.contains("not a run file of study fake"), "{e}");
        // A failed case is recorded with its error, and a panic with its message.
        let failed: RunFile<Fake, f64> = s.compute(&c, |_| panic!("boom")).unwrap();
        assert_eq!(failed.outcome.error(), Some("panicked: boom"));
    }

    /// Cases run in parallel on `jobs` threads, each case inside a one-thread pool.
    #[test]
    fn cases_run_in_parallel_each_on_one_thread() {
        let d = TempDir::new("parallel");
        let s = study(d.path());
        let cs = cases();
        let live = AtomicUsize::new(0);
        let most = AtomicUsize::new(0);
        let f = |_: &Fake| -> Result<usize> {
            let n = live.fetch_add(1, Ordering::SeqCst) + 1;
            most.fetch_max(n, Ordering::SeqCst);
            std::thread::sleep(std::time::Duration::from_millis(30));
            live.fetch_sub(1, Ordering::SeqCst);
            Ok(rayon::current_num_threads())
        };
        let runs = s.run(&cs, f).unwrap();
        assert_eq!(most.load(Ordering::SeqCst), 2);
        for r in runs.iter().flatten() {
            assert_eq!(r.file.outcome, RunOutcome::Finished(1));
            assert_eq!(r.file.threads, 1);
        }
    }
}
