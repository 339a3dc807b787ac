//! Batch runs: a study's cases as job files that any batch system can run, one process per
//! case, and the results collected back into the study.
//!
//! 1. [`emit`] writes into a directory one **job file** per case that has no finished run file
//!    yet (`<key>.ron`, [`JobFile`]: the format, the study name and version, the case's key and
//!    label, and the case's inputs), `jobs.txt` (the job file names, one per line, in case
//!    order: the list a Slurm array or GNU parallel indexes) and the **manifest** `study.ron`
//!    ([`Manifest`]: the study and its options, which [`collect`] needs to build the summary).
//! 2. [`run_job_file`] (`gtm case run FILE`) checks a job file and runs its case through
//!    [`Study::compute`], the function a local study run calls for every case, and writes the
//!    run file `<key>.json` (by default beside the job file).
//! 3. [`collect`] checks every run file of a directory against the manifest's study
//!    ([`Study::check_run_file`]: study, version, key = file name = hash of the inputs); it
//!    refuses them all, naming each bad file and field, if one is foreign or damaged; else it
//!    copies them into `<results>/<study>/runs/` and builds the study's summary from its run
//!    files with [`Study::only_reuse`]: no case is run, and a case without a run file is an
//!    error naming it.
//!
//! A collected study is the same as a study run locally: the same run files, tables and
//! figures, except for what measures the run itself (the run times, `threads`, whether the
//! specimen came from the cache and its generation time; see `docs/batch.md`).
//!
//! The sweeps ([`crate::sweep`]) and the convergence study ([`crate::convergence`]) can be
//! emitted. The calibration cannot: each evaluation's parameters come from the solver's
//! previous results, so it has one evaluation per problem in flight at a time and runs with the
//! local executor.

use crate::cases::{run_lab_case, LabCase, LabOutcome};
use crate::convergence::{self, ConvergenceOptions};
use crate::executor::{write_run_file, RunFile, Study, StudyCase};
use crate::sweep::{self, SweepCase, SweepOptions};
use anyhow::{anyhow, bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Version of the job-file and manifest format.
pub const JOB_FORMAT: u32 = 1;
/// Name of the manifest in a job directory.
pub const MANIFEST: &str = "study.ron";
/// Name of the job list in a job directory.
pub const JOB_LIST: &str = "jobs.txt";

/// A study that can be run as batch jobs, with its options.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum StudySpec {
    /// A sweep ([`crate::sweep`]).
    Sweep(Box<SweepOptions>),
    /// The convergence study ([`crate::convergence`]).
    Convergence(ConvergenceOptions),
}

impl StudySpec {
    /// The study's name (its directory under the results).
    pub fn study_name(&self) -> String {
        match self {
            StudySpec::Sweep(o) => {
                sweep::study_name(o.kind, o.size, o.rock_file.as_deref(), o.confinement)
            }
            StudySpec::Convergence(o) => convergence::study_name(o.size),
        }
    }

    /// The version of the study's code in this build.
    pub fn version(&self) -> u32 {
        match self {
            StudySpec::Sweep(_) => sweep::VERSION,
            StudySpec::Convergence(_) => convergence::VERSION,
        }
    }

    /// The study's cases as job cases.
    ///
    /// # Errors
    /// When the options are invalid.
    pub fn cases(&self) -> Result<Vec<JobCase>> {
        Ok(match self {
            StudySpec::Sweep(o) => sweep::cases(o).into_iter().map(JobCase::Sweep).collect(),
            StudySpec::Convergence(o) => convergence::cases(o)?
                .0
                .into_iter()
                .map(JobCase::Convergence)
                .collect(),
        })
    }

    /// Build the study's outputs (tables, figures, summary) with `study` and return the path
    /// of its Markdown summary.
    ///
    /// # Errors
    /// Those of the study's run.
    pub fn summarise(&self, study: &Study) -> Result<PathBuf> {
        Ok(match self {
            StudySpec::Sweep(o) => {
                sweep::run(study, o)?;
                study.dir().join("summary.md")
            }
            StudySpec::Convergence(o) => {
                convergence::run(study, o)?;
                study.dir().join("convergence.md")
            }
        })
    }
}

/// The case of a job file: the case type of its study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum JobCase {
    /// A case of a sweep.
    Sweep(SweepCase),
    /// A case of the convergence study.
    Convergence(LabCase),
}

impl JobCase {
    /// The version of the case's study code in this build.
    pub fn version(&self) -> u32 {
        match self {
            JobCase::Sweep(_) => sweep::VERSION,
            JobCase::Convergence(_) => convergence::VERSION,
        }
    }

    /// Human label.
    pub fn label(&self) -> String {
        match self {
            JobCase::Sweep(c) => c.label(),
            JobCase::Convergence(c) => c.label(),
        }
    }

    /// The key of the case in `study` (16 hex digits).
    ///
    /// # Errors
    /// When the case cannot be serialised.
    pub fn key(&self, study: &Study) -> Result<String> {
        Ok(crate::executor::key_hex(match self {
            JobCase::Sweep(c) => study.key(c)?,
            JobCase::Convergence(c) => study.key(c)?,
        }))
    }
}

/// A job file `<key>.ron`: one case of a study.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JobFile {
    /// [`JOB_FORMAT`].
    pub format: u32,
    /// Study name.
    pub study: String,
    /// Study version (must be the version of this build's study code).
    pub version: u32,
    /// The case's key, 16 hex digits (also the file name).
    pub key: String,
    /// Human label of the case.
    pub label: String,
    /// The inputs.
    pub case: JobCase,
}

/// The manifest `study.ron` of a job directory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// [`JOB_FORMAT`].
    pub format: u32,
    /// Study name.
    pub study: String,
    /// Study version.
    pub version: u32,
    /// The study and its options.
    pub spec: StudySpec,
    /// Keys of the job files written (the cases not finished when they were emitted).
    pub jobs: Vec<String>,
}

/// What [`emit`] wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct Emitted {
    /// Job files written.
    pub jobs: usize,
    /// Cases left out because their finished run file is in the study already.
    pub finished: usize,
    /// The job list (`jobs.txt`).
    pub list: PathBuf,
}

/// Write the job files of `spec`'s cases that `study` has not finished (every case with
/// [`Study::rerun`]) into `dir`, with the job list and the manifest.
///
/// # Errors
/// When `study` is not `spec`'s study (name or version), `dir` holds the manifest of another
/// study (field `study`), or a file cannot be written.
pub fn emit(study: &Study, spec: &StudySpec, dir: &Path) -> Result<Emitted> {
    if study.name != spec.study_name() || study.version != spec.version() {
        bail!(
            "study {} version {} is not the study of these options ({} version {})",
            study.name,
            study.version,
            spec.study_name(),
            spec.version()
        );
    }
    let manifest_path = dir.join(MANIFEST);
    if manifest_path.exists() {
        let old = read_manifest(&manifest_path)?;
        if old.study != study.name {
            bail!(
                "{}: `study` is {}, not {}: emit the jobs of each study into a directory of its own",
                manifest_path.display(),
                old.study,
                study.name
            );
        }
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut keys = Vec::new();
    let mut finished = 0;
    for case in spec.cases()? {
        let done = !study.rerun
            && match &case {
                JobCase::Sweep(c) => study.load_finished::<SweepCase, LabOutcome>(c).is_some(),
                JobCase::Convergence(c) => study.load_finished::<LabCase, LabOutcome>(c).is_some(),
            };
        if done {
            finished += 1;
            continue;
        }
        let key = case.key(study)?;
        let job = JobFile {
            format: JOB_FORMAT,
            study: study.name.clone(),
            version: study.version,
            key: key.clone(),
            label: case.label(),
            case,
        };
        let text = ron::ser::to_string_pretty(&job, ron::ser::PrettyConfig::default())
            .context("serialising a job file")?;
        crate::output::write_text(&dir.join(format!("{key}.ron")), &text)?;
        keys.push(key);
    }
    let list = dir.join(JOB_LIST);
    let names: String = keys.iter().map(|k| format!("{k}.ron\n")).collect();
    crate::output::write_text(&list, &names)?;
    let manifest = Manifest {
        format: JOB_FORMAT,
        study: study.name.clone(),
        version: study.version,
        spec: spec.clone(),
        jobs: keys.clone(),
    };
    let text = ron::ser::to_string_pretty(&manifest, ron::ser::PrettyConfig::default())
        .context("serialising the manifest")?;
    crate::output::write_text(&manifest_path, &text)?;
    Ok(Emitted {
        jobs: keys.len(),
        finished,
        list,
    })
}

/// Parse a RON file, the error naming the file (RON's message names the field and position).
fn read_ron<T: serde::de::DeserializeOwned>(path: &Path, what: &str) -> Result<T> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading {what} {}", path.display()))?;
    ron::from_str(&text).map_err(|e| anyhow!("{what} {}: {e}", path.display()))
}

/// Check the `format` and `version` fields of a job file or manifest.
fn check_format(path: &Path, what: &str, format: u32, version: u32, want: u32) -> Result<()> {
    if format != JOB_FORMAT {
        bail!(
            "{what} {}: `format` is {format}, this build reads format {JOB_FORMAT}",
            path.display()
        );
    }
    if version != want {
        bail!(
            "{what} {}: `version` is {version}, this build runs version {want} of the study \
             (emit the jobs again with this build)",
            path.display()
        );
    }
    Ok(())
}

/// Read and check a manifest: its format, and its version and study name against this build's
/// study of its options.
///
/// # Errors
/// Naming the file and the field.
pub fn read_manifest(path: &Path) -> Result<Manifest> {
    let m: Manifest = read_ron(path, "manifest")?;
    check_format(path, "manifest", m.format, m.version, m.spec.version())?;
    if m.study != m.spec.study_name() {
        bail!(
            "manifest {}: `study` is {}, but its `spec` is study {}",
            path.display(),
            m.study,
            m.spec.study_name()
        );
    }
    Ok(m)
}

/// Read and check a job file: format, version (this build's) and key (the hash of its case
/// in its study, and the file name).
///
/// # Errors
/// Naming the file and the field.
pub fn read_job_file(path: &Path) -> Result<JobFile> {
    let job: JobFile = read_ron(path, "job file")?;
    check_format(
        path,
        "job file",
        job.format,
        job.version,
        job.case.version(),
    )?;
    let study = Study::new(job.study.clone(), job.version, Path::new(""));
    let key = job.case.key(&study)?;
    if job.key != key {
        bail!(
            "job file {}: `key` is {}, but its `case` has key {key} (the file was changed)",
            path.display(),
            job.key
        );
    }
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    if stem != key {
        bail!(
            "job file {}: `key` is {key}, but the file is named {stem}.ron",
            path.display()
        );
    }
    Ok(job)
}

/// What [`run_job_file`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct JobRun {
    /// The run file written.
    pub run_file: PathBuf,
    /// The case's label.
    pub label: String,
    /// The error of a failed case (its run file records it too).
    pub error: Option<String>,
    /// Wall-clock time of the case \[s\].
    pub run_time_s: f64,
}

/// Run the case of the job file at `path` and write its run file `<key>.json` into `out_dir`
/// (default: the job file's directory), the specimen from and into `cache` (none: generated);
/// the case runs in a pool of `threads` threads. A failing case is recorded in its run file,
/// as in a local study run, and reported in [`JobRun::error`].
///
/// # Errors
/// A bad job file ([`read_job_file`]), or a run file that cannot be written (naming
/// `out_dir`).
pub fn run_job_file(
    path: &Path,
    out_dir: Option<&Path>,
    cache: Option<&Path>,
    threads: usize,
) -> Result<JobRun> {
    let job = read_job_file(path)?;
    let dir = match out_dir {
        Some(d) => d.to_path_buf(),
        None => path.parent().unwrap_or(Path::new(".")).to_path_buf(),
    };
    std::fs::create_dir_all(&dir)
        .with_context(|| format!("`out_dir` {}: cannot create it", dir.display()))?;
    let study = Study {
        threads_per_case: threads.max(1),
        verbose: false,
        ..Study::new(job.study.clone(), job.version, Path::new(""))
    };
    fn finish<C: StudyCase>(dir: &Path, file: RunFile<C, LabOutcome>) -> Result<JobRun> {
        write_run_file(dir, &file)?;
        Ok(JobRun {
            run_file: dir.join(format!("{}.json", file.key)),
            label: file.label.clone(),
            error: file.outcome.error().map(str::to_string),
            run_time_s: file.run_time_s,
        })
    }
    match &job.case {
        JobCase::Sweep(c) => finish(
            &dir,
            study.compute(c, |c: &SweepCase| run_lab_case(&c.lab, cache))?,
        ),
        JobCase::Convergence(c) => finish(
            &dir,
            study.compute(c, |c: &LabCase| run_lab_case(c, cache))?,
        ),
    }
}

/// What [`collect`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct Collected {
    /// The study's name.
    pub study: String,
    /// Run files copied into the study.
    pub copied: usize,
    /// The study's Markdown summary, rebuilt.
    pub summary: PathBuf,
}

/// Check the run files `*.json` of `runs_from` (default: `jobs_dir`) against the study of the
/// manifest in `jobs_dir`, copy them into `<results_dir>/<study>/runs/` and build the study's
/// summary from its run files, running no case. `study` sets the study's other options
/// (verbosity; its name, version and results directory are the manifest's and
/// `results_dir`).
///
/// # Errors
/// A bad manifest; every foreign or damaged run file, each named with its field (nothing is
/// copied then); a case of the study with no run file (naming it); or a failed write.
pub fn collect(
    jobs_dir: &Path,
    runs_from: Option<&Path>,
    results_dir: &Path,
    verbose: bool,
) -> Result<Collected> {
    let manifest = read_manifest(&jobs_dir.join(MANIFEST))?;
    let study = Study {
        verbose,
        only_reuse: true,
        ..Study::new(manifest.study.clone(), manifest.version, results_dir)
    };
    let from = runs_from.unwrap_or(jobs_dir);
    let mut paths: Vec<PathBuf> = std::fs::read_dir(from)
        .with_context(|| format!("reading the run files in {}", from.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    paths.sort();
    let mut good = Vec::new();
    let mut bad = Vec::new();
    for p in &paths {
        let checked = match &manifest.spec {
            StudySpec::Sweep(_) => study
                .check_run_file::<SweepCase, LabOutcome>(p)
                .map(|(f, t)| (f.key, t)),
            StudySpec::Convergence(_) => study
                .check_run_file::<LabCase, LabOutcome>(p)
                .map(|(f, t)| (f.key, t)),
        };
        match checked {
            Ok(kt) => good.push(kt),
            Err(e) => bad.push(format!("{e:#}")),
        }
    }
    if !bad.is_empty() {
        bail!(
            "{} of {} run file(s) refused, none copied:\n  {}",
            bad.len(),
            paths.len(),
            bad.join("\n  ")
        );
    }
    let runs = study.runs_dir();
    std::fs::create_dir_all(&runs).with_context(|| format!("creating {}", runs.display()))?;
    for (key, text) in &good {
        crate::output::write_text(&runs.join(format!("{key}.json")), text)?;
    }
    let summary = manifest.spec.summarise(&study)?;
    Ok(Collected {
        study: study.name.clone(),
        copied: good.len(),
        summary,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::SpecimenSize;
    use crate::sweep::SweepKind;
    use crate::test_util::TempDir;

    fn spec() -> StudySpec {
        StudySpec::Sweep(Box::new(SweepOptions::new(
            SweepKind::Confining,
            2,
            SpecimenSize::Tiny,
            vec![10.0],
        )))
    }

    fn emitted(d: &TempDir) -> (Study, PathBuf) {
        let spec = spec();
        let study = Study {
            verbose: false,
            ..Study::new(spec.study_name(), spec.version(), &d.path().join("results"))
        };
        let jobs = d.path().join("jobs");
        let e = emit(&study, &spec, &jobs).unwrap();
        assert_eq!((e.jobs, e.finished), (4, 0));
        (study, jobs)
    }

    /// Emitted job files read back with their keys; the list names them in case order.
    #[test]
    fn emitted_jobs_read_back() {
        let d = TempDir::new("emit");
        let (study, jobs) = emitted(&d);
        let list = std::fs::read_to_string(jobs.join(JOB_LIST)).unwrap();
        let names: Vec<&str> = list.lines().collect();
        assert_eq!(names.len(), 4);
        let cases = spec().cases().unwrap();
        for (name, case) in names.iter().zip(&cases) {
            let job = read_job_file(&jobs.join(name)).unwrap();
            assert_eq!(&job.case, case);
            assert_eq!(format!("{}.ron", job.key), *name);
            assert_eq!(job.key, case.key(&study).unwrap());
        }
        let m = read_manifest(&jobs.join(MANIFEST)).unwrap();
        assert_eq!(m.spec, spec());
        assert_eq!(m.jobs.len(), 4);
        // Another study's jobs into the same directory are refused.
        let other = StudySpec::Convergence(ConvergenceOptions::new(SpecimenSize::Tiny, 1));
        let s2 = Study::new(other.study_name(), other.version(), d.path());
        let e = emit(&s2, &other, &jobs).unwrap_err().to_string();
        assert!(e.contains("`study` is sweep-confining-tiny"), "{e}");
    }

    /// Every sweep and the convergence study emit one job per case, and emit again only the
    /// cases without a finished run file.
    #[test]
    fn every_sweep_and_the_convergence_study_emit_their_cases() {
        let d = TempDir::new("emit-all");
        let specs = [
            (SweepKind::AspectRatio, 3),
            (SweepKind::DipAngle, 7),
            (SweepKind::Confining, 3),
        ]
        .map(|(k, n)| {
            let o = SweepOptions::new(k, 1, SpecimenSize::Tiny, vec![5.0, 10.0]);
            (StudySpec::Sweep(Box::new(o)), n)
        });
        let conv = StudySpec::Convergence(ConvergenceOptions {
            size: SpecimenSize::Tiny,
            seeds: 2,
            factors: vec!["damping".into()],
        });
        for (k, (spec, n)) in specs.into_iter().chain([(conv, 16)]).enumerate() {
            let study = Study {
                verbose: false,
                ..Study::new(spec.study_name(), spec.version(), d.path())
            };
            let dir = d.path().join(format!("jobs{k}"));
            let e = emit(&study, &spec, &dir).unwrap();
            assert_eq!((e.jobs, e.finished), (n, 0), "{}", study.name);
            // A failed case is emitted again.
            if let JobCase::Sweep(c) = &spec.cases().unwrap()[0] {
                let f = study
                    .compute(c, |_| -> Result<LabOutcome> { bail!("x") })
                    .unwrap();
                std::fs::create_dir_all(study.runs_dir()).unwrap();
                write_run_file(&study.runs_dir(), &f).unwrap();
                assert!(study.load_any::<SweepCase, LabOutcome>(c).is_some());
            }
            let again = emit(&study, &spec, &dir).unwrap();
            assert_eq!(
                (again.jobs, again.finished),
                (n, 0),
                "a failed case is emitted again"
            );
        }
    }

    /// Bad job files: each error names the file and the field.
    #[test]
    fn bad_job_files_name_the_file_and_the_field() {
        let d = TempDir::new("badjobs");
        let (_, jobs) = emitted(&d);
        let name = std::fs::read_to_string(jobs.join(JOB_LIST))
            .unwrap()
            .lines()
            .next()
            .unwrap()
            .to_string();
        let good = std::fs::read_to_string(jobs.join(&name)).unwrap();
        let try_text = |text: &str, file: &str| {
            let p = jobs.join(file);
            std::fs::write(&p, text).unwrap();
            let e = read_job_file(&p).unwrap_err().to_string();
            assert!(e.contains(&p.display().to_string()), "{e}");
            e
        };
        let e = try_text(
            &good.replace("\n    version: 1,", "\n    version: 0,"),
            &name,
        );
        assert!(
            e.contains("`version` is 0") && e.contains("version 1"),
            "{e}"
        );
        let e = try_text(&good.replace("\n    format: 1,", "\n    format: 7,"), &name);
        assert!(e.contains("`format` is 7"), "{e}");
        let e = try_text(&good.replace("seed: 1,", "seed: 9,"), &name);
        assert!(e.contains("`key`"), "{e}");
        let e = try_text(&good.replace("\n    version: 1,\n", "\n"), &name);
        assert!(e.contains("version"), "{e}");
        let e = try_text(&good[..good.len() / 2], &name);
        assert!(e.contains("job file"), "{e}");
        let e = try_text(&good, "0000000000000000.ron");
        assert!(e.contains("named 0000000000000000.ron"), "{e}");
        let e = run_job_file(&jobs.join("absent.ron"), None, None, 1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("absent.ron"), "{e}");
    }

    /// Collect refuses foreign and damaged run files (naming each, copying none), copies
    /// good ones, builds the summary without running a case, and names a case left without
    /// a run file. The cases here fail at once (no engine run), which the run files record.
    #[test]
    fn collect_checks_copies_and_summarises() {
        let d = TempDir::new("collect");
        let (study, jobs) = emitted(&d);
        let names: Vec<String> = std::fs::read_to_string(jobs.join(JOB_LIST))
            .unwrap()
            .lines()
            .map(str::to_string)
            .collect();
        for n in &names {
            let job = read_job_file(&jobs.join(n)).unwrap();
            let JobCase::Sweep(c) = job.case else {
                panic!("a sweep case expected")
            };
            let f: RunFile<SweepCase, LabOutcome> = study
                .compute(&c, |_| -> Result<LabOutcome> {
                    bail!("not run in this test")
                })
                .unwrap();
            write_run_file(&jobs, &f).unwrap();
        }
        let run_file = |k: usize| jobs.join(names[k].replace(".ron", ".json"));
        let good0 = std::fs::read_to_string(run_file(0)).unwrap();
        // Foreign: another study's name. Damaged: truncated. Renamed: under another key.
        let foreign = jobs.join("1111111111111111.json");
        std::fs::write(&foreign, good0.replace("sweep-confining-tiny", "sweep-x")).unwrap();
        let damaged = jobs.join("2222222222222222.json");
        std::fs::write(&damaged, &good0[..good0.len() / 2]).unwrap();
        let renamed = jobs.join("3333333333333333.json");
        std::fs::write(&renamed, &good0).unwrap();
        let results = d.path().join("results");
        let e = collect(&jobs, None, &results, false)
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("3 of 7 run file(s) refused"), "{e}");
        assert!(
            e.contains(&format!("{}: `study` is sweep-x", foreign.display())),
            "{e}"
        );
        assert!(
            e.contains(&format!("{}: not a run file", damaged.display())),
            "{e}"
        );
        assert!(
            e.contains(&format!("{}: `key` is", renamed.display())) && e.contains("file name"),
            "{e}"
        );
        assert!(!study.runs_dir().exists(), "nothing copied");
        for p in [&foreign, &damaged, &renamed] {
            std::fs::remove_file(p).unwrap();
        }
        let c = collect(&jobs, None, &results, false).unwrap();
        assert_eq!(c.copied, 4);
        assert_eq!(
            std::fs::read_to_string(study.runs_dir().join(names[0].replace(".ron", ".json")))
                .unwrap(),
            good0
        );
        let md = std::fs::read_to_string(&c.summary).unwrap();
        assert!(md.contains("0 case(s) finished, 4 failed"), "{md}");
        assert!(
            md.contains("sigma3 10, seed 2: not run in this test"),
            "{md}"
        );
        // A case without a run file anywhere: named, nothing run.
        std::fs::remove_file(run_file(3)).unwrap();
        std::fs::remove_file(study.runs_dir().join(names[3].replace(".ron", ".json"))).unwrap();
        let e = collect(&jobs, None, &results, false)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("1 of 4 case(s)") && e.contains("sigma3 10, seed 2"),
            "{e}"
        );
    }
}
