//! `cargo xtask`: project workflows (rust-analyzer style). The alias in `.cargo/config.toml` builds
//! this crate in release.
//!
//! * `cargo xtask bench [FILTER]`: run the criterion benchmarks (neighbour search, contact kernels,
//!   full step) and print their throughput (pairs or contacts per second) in one table.
//! * `cargo xtask ci`: what CI runs (`.ci/run`): fmt check, clippy with `-D warnings`, the tests,
//!   the doc build.
//! * `cargo xtask stability [--only TEXT]`: the stability matrix ([`gtm_studies::stability`]).
//! * `cargo xtask sweep aspect-ratio|dip-angle|confining`: parameter sweeps
//!   ([`gtm_studies::sweep`]).
//! * `cargo xtask convergence [--seeds N] [--factors a,b]`: bias against run time over paired
//!   seeds ([`gtm_studies::convergence`]).
//! * `cargo xtask collect DIR`: merge the run files of batch jobs back into their study
//!   ([`gtm_studies::batch`]); the sweeps and the convergence study write their cases as job
//!   files with `--emit-jobs DIR`, and `gtm case run FILE` runs one.
//! * `cargo xtask calibrate`: the two-stage calibration to the targets file
//!   ([`gtm_studies::calibrate`]).
//! * `cargo xtask report`: every study's Markdown summary gathered into `results/REPORT.md`.
//!
//! The studies are the library `gtm-studies`; this file only parses their arguments and prints
//! what they return. They share the options `--results DIR` (default `results/` in the
//! workspace), `--jobs N` (cases at the same time, default the number of cores),
//! `--threads-per-case N` (default 1), `--fail-fast` and `--rerun`; they run on the executor of
//! [`gtm_studies::executor`]: results are cached by their inputs and an interrupted study
//! resumes where it stopped.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::Command;

use gtm_studies::cases::SpecimenSize;
use gtm_studies::executor::Study;
use gtm_studies::{
    batch, calibrate, convergence, report, stability, sweep, workspace_relative, workspace_root,
};

#[derive(Parser)]
#[command(name = "cargo xtask", about = "gtm project workflows")]
struct Cli {
    #[command(subcommand)]
    job: Job,
}

#[derive(Subcommand)]
enum Job {
    /// Run the criterion benchmarks and print throughput (elements per second) per benchmark.
    Bench {
        /// Only benchmarks whose id contains this text.
        filter: Option<String>,
        /// Only print the table from the last run (no new measurement).
        #[arg(long)]
        report_only: bool,
    },
    /// Run what CI runs: fmt check, clippy -D warnings, tests, docs.
    Ci,
    /// The stability matrix on tiny specimens: stable, clear error, or FAILED per case.
    Stability {
        /// Only the cases whose name contains this text.
        #[arg(long)]
        only: Option<String>,
        /// Specimen size.
        #[arg(long, value_enum, default_value_t = SpecimenSize::Tiny)]
        size: SpecimenSize,
        #[command(flatten)]
        run: RunOptions,
    },
    /// A parameter sweep: aspect-ratio, dip-angle or confining.
    Sweep {
        /// Which sweep.
        #[arg(value_enum)]
        kind: sweep::SweepKind,
        /// Seeds per case (mean and spread over them).
        #[arg(long, default_value_t = 3)]
        seeds: u64,
        /// Specimen size (small: 10 x 20 mm cylinder, about 2,200 particles).
        #[arg(long, value_enum, default_value_t = SpecimenSize::Small)]
        size: SpecimenSize,
        /// Confining stresses of the `confining` sweep, MPa (the uniaxial test is added).
        #[arg(long, value_delimiter = ',', default_values_t = vec![5.0, 10.0, 20.0, 40.0])]
        confining_mpa: Vec<f64>,
        /// Rock file to sweep (default: the shipped Lac du Bonnet file; for example the output of
        /// `cargo xtask calibrate`). The results go to `sweep-<kind>[-<size>]-<file stem>`.
        #[arg(long)]
        rock: Option<PathBuf>,
        /// Confine the triaxial tests of the `confining` sweep with the flexible membrane (σ3 as
        /// a uniform traction on the outermost particles) instead of the servo wall; the results
        /// go to `...-membrane`.
        #[arg(long)]
        membrane: bool,
        /// Run nothing: write the unfinished cases as job files into DIR, for `gtm case run`
        /// and `cargo xtask collect DIR` (docs/batch.md).
        #[arg(long, value_name = "DIR")]
        emit_jobs: Option<PathBuf>,
        #[command(flatten)]
        run: RunOptions,
    },
    /// Bias against run time of the uniaxial and tension tests over seeds, and the recommended
    /// setting.
    Convergence {
        /// Specimen size.
        #[arg(long, value_enum, default_value_t = SpecimenSize::Small)]
        size: SpecimenSize,
        /// Seeds per level (the same specimens at every level).
        #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..))]
        seeds: u64,
        /// Only these factors (comma-separated; default all): platen-speed, grip-speed,
        /// timestep-factor, damping, density-scaling, neighbour-skin, resolution.
        #[arg(long, value_delimiter = ',')]
        factors: Vec<String>,
        /// Run nothing: write the unfinished cases as job files into DIR (docs/batch.md).
        #[arg(long, value_name = "DIR", conflicts_with = "stability")]
        emit_jobs: Option<PathBuf>,
        /// Run the stability matrix instead (`cargo xtask stability`, tiny specimens; `--size` is
        /// not used).
        #[arg(long)]
        stability: bool,
        #[command(flatten)]
        run: RunOptions,
    },
    /// Calibrate the micro-parameters to laboratory targets: stage 1 per mineral on the
    /// single-mineral model, stage 2 (attenuation coefficients) on the textured specimen.
    Calibrate {
        #[command(flatten)]
        calibrate: CalibrateArgs,
        #[command(flatten)]
        run: RunOptions,
    },
    /// Merge the run files of batch jobs (`gtm case run`) back into their study and build its
    /// summary, running no case.
    Collect {
        /// The directory the jobs were emitted into (`--emit-jobs DIR`; holds `study.ron`).
        dir: PathBuf,
        /// Directory of the run files, if not DIR (`gtm case run --out`).
        #[arg(long, value_name = "DIR")]
        runs_from: Option<PathBuf>,
        /// Results directory.
        #[arg(long, default_value_os_t = workspace_root().join("results"))]
        results: PathBuf,
    },
    /// Gather every study's Markdown summary into `<results>/REPORT.md`.
    Report {
        /// Results directory.
        #[arg(long, default_value_os_t = workspace_root().join("results"))]
        results: PathBuf,
    },
}

/// The arguments of `cargo xtask calibrate` ([`calibrate::CalibrateOptions`]).
#[derive(clap::Args, Debug, Clone)]
struct CalibrateArgs {
    /// Targets file (RON).
    #[arg(long = "targets", default_value_os_t = workspace_root().join("data/targets/lac_du_bonnet.ron"))]
    targets_path: PathBuf,
    /// Specimen size of the calibration models (small: the paper's 10 x 20 mm model).
    #[arg(long, value_enum, default_value_t = SpecimenSize::Small)]
    size: SpecimenSize,
    /// Seed of the (first) specimen.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Specimens per evaluation (seeds `seed`, `seed + 1`, …): each result is the mean over
    /// them, so that the calibration fits the rock rather than one packing.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
    seeds: u64,
    /// Evaluations (3 tests each) per mineral and for the rock, at most.
    #[arg(long, default_value_t = 8, value_parser = clap::value_parser!(u64).range(1..))]
    max_evaluations: u64,
    /// Skip stage 1 (keep the rock file's mineral parameters).
    #[arg(long, conflicts_with = "stage1_only")]
    skip_stage1: bool,
    /// Run stage 1 only.
    #[arg(long)]
    stage1_only: bool,
    /// Also write the calibrated rock file here.
    #[arg(long)]
    write_rock: Option<PathBuf>,
}

impl From<CalibrateArgs> for calibrate::CalibrateOptions {
    fn from(a: CalibrateArgs) -> Self {
        calibrate::CalibrateOptions {
            targets_path: a.targets_path,
            size: a.size,
            seed: a.seed,
            seeds: a.seeds,
            max_evaluations: a.max_evaluations,
            skip_stage1: a.skip_stage1,
            stage1_only: a.stage1_only,
            write_rock: a.write_rock,
        }
    }
}

/// Options shared by the studies.
#[derive(clap::Args, Debug, Clone)]
struct RunOptions {
    /// Results directory (relative paths are taken from the current directory).
    #[arg(long, default_value_os_t = workspace_root().join("results"))]
    results: PathBuf,
    /// Cases run at the same time (default: the number of cores).
    #[arg(long)]
    jobs: Option<usize>,
    /// Threads of each case's simulation.
    #[arg(long, default_value_t = 1)]
    threads_per_case: usize,
    /// Stop starting new cases after the first failed one (the next run resumes).
    #[arg(long)]
    fail_fast: bool,
    /// Run every case again, ignoring finished results (after a change of the engine or
    /// protocol code, which the cache keys do not see).
    #[arg(long)]
    rerun: bool,
}

impl RunOptions {
    fn study(&self, name: &str, version: u32) -> Study {
        let mut s = Study::new(name, version, &self.results);
        if let Some(j) = self.jobs {
            s.jobs = j.max(1);
        }
        s.threads_per_case = self.threads_per_case.max(1);
        s.fail_fast = self.fail_fast;
        s.rerun = self.rerun;
        s
    }
}

fn cargo(root: &Path, args: &[&str]) -> Result<()> {
    eprintln!("$ cargo {}", args.join(" "));
    let status = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(args)
        .current_dir(root)
        .status()
        .with_context(|| format!("running cargo {}", args.join(" ")))?;
    if !status.success() {
        bail!("cargo {} failed ({status})", args.join(" "));
    }
    Ok(())
}

/// Benchmarks shipped with the workspace: (package, bench target).
const BENCHES: &[(&str, &str)] = &[
    ("gtm-geom", "neighbour"),
    ("gtm-sim", "step"),
    ("gtm-jobs", "lab_step"),
];

fn main() -> Result<()> {
    let cli = Cli::parse();
    let root = workspace_root();
    match cli.job {
        Job::Bench {
            filter,
            report_only,
        } => {
            if !report_only {
                for (pkg, bench) in BENCHES {
                    let mut args = vec!["bench", "-p", pkg, "--bench", bench];
                    if let Some(f) = &filter {
                        args.push("--");
                        args.push(f);
                    }
                    cargo(&root, &args)?;
                }
            }
            print_report(&root.join("target").join("criterion"), filter.as_deref())
        }
        Job::Ci => {
            cargo(&root, &["fmt", "--all", "--", "--check"])?;
            cargo(
                &root,
                &[
                    "clippy",
                    "--workspace",
                    "--all-targets",
                    "--",
                    "-D",
                    "warnings",
                ],
            )?;
            cargo(&root, &["test", "--workspace"])?;
            cargo(&root, &["doc", "--workspace", "--no-deps"])
        }
        Job::Stability { only, size, run } => run_stability(&run, size, only.as_deref()),
        Job::Convergence {
            stability: true,
            run,
            ..
        } => run_stability(&run, SpecimenSize::Tiny, None),
        Job::Convergence {
            size,
            seeds,
            factors,
            emit_jobs,
            run,
            ..
        } => {
            let o = convergence::ConvergenceOptions {
                size,
                seeds,
                factors,
            };
            let study = run.study(&convergence::study_name(size), convergence::VERSION);
            if let Some(dir) = emit_jobs {
                return emit(&study, &batch::StudySpec::Convergence(o), &dir);
            }
            let t0 = std::time::Instant::now();
            let rows = convergence::run(&study, &o)?;
            for r in convergence::recommend(&rows) {
                println!(
                    "{:<16} recommended: {} ({})",
                    r.level.factor,
                    r.level.shown,
                    r.verdict.show(convergence::TOLERANCE)
                );
            }
            println!(
                "written: {} ({:.0} s)",
                study.dir().join("convergence.md").display(),
                t0.elapsed().as_secs_f64()
            );
            Ok(())
        }
        Job::Collect {
            dir,
            runs_from,
            results,
        } => {
            let c = batch::collect(&dir, runs_from.as_deref(), &results, true)?;
            println!(
                "{}: {} run file(s) collected; written: {}",
                c.study,
                c.copied,
                c.summary.display()
            );
            Ok(())
        }
        Job::Calibrate { calibrate: o, run } => {
            let o = calibrate::CalibrateOptions::from(o);
            let study = run.study(&format!("calibrate-{}", o.size.name()), calibrate::VERSION);
            let (_, evals) = calibrate::run(&study, &o, &root)?;
            let last: Vec<&calibrate::Evaluation> = {
                let mut v: Vec<&calibrate::Evaluation> = Vec::new();
                for e in evals.iter().rev() {
                    if !v.iter().any(|x| x.problem == e.problem) {
                        v.push(e);
                    }
                }
                v.reverse();
                v
            };
            for e in last {
                println!(
                    "{:<5} {} after {} evaluation(s)",
                    e.problem,
                    if e.inside {
                        "every target inside"
                    } else {
                        "NOT every target inside"
                    },
                    e.iteration
                );
            }
            println!("written: {}", study.dir().join("calibration.md").display());
            Ok(())
        }
        Job::Report { results } => {
            let (path, n) = report::gather(&results)?;
            println!("{n} studies gathered into {}", path.display());
            Ok(())
        }
        Job::Sweep {
            kind,
            seeds,
            size,
            confining_mpa,
            rock,
            membrane,
            emit_jobs,
            run,
        } => {
            let mut o = sweep::SweepOptions::new(kind, seeds, size, confining_mpa);
            if membrane {
                o.confinement = gtm_lab::Confinement::Membrane;
            }
            if let Some(path) = rock {
                let shown = workspace_relative(&path);
                let text = std::fs::read_to_string(&path)
                    .with_context(|| format!("reading the rock file {}", path.display()))?;
                o.rock = gtm_texture::Rock::from_ron_str(&text, &shown)
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
                o.rock_file = Some(shown);
            }
            let study = run.study(
                &sweep::study_name(kind, size, o.rock_file.as_deref(), o.confinement),
                sweep::VERSION,
            );
            if let Some(dir) = emit_jobs {
                return emit(&study, &batch::StudySpec::Sweep(Box::new(o)), &dir);
            }
            let (rows, failed) = sweep::run(&study, &o)?;
            println!(
                "{} case(s) finished, {} failed; written: {}",
                rows.len(),
                failed.len(),
                study.dir().join("summary.md").display()
            );
            for (l, e) in &failed {
                println!("FAILED {l}: {e}");
            }
            Ok(())
        }
    }
}

/// Write a study's unfinished cases as job files into `dir` and say how to run them.
fn emit(study: &Study, spec: &batch::StudySpec, dir: &Path) -> Result<()> {
    let e = batch::emit(study, spec, dir)?;
    println!(
        "{}: {} job file(s) written to {} ({} case(s) finished already); run each with \
         `gtm case run {}/<job>` (the list: {}), then `cargo xtask collect {}`",
        study.name,
        e.jobs,
        dir.display(),
        e.finished,
        dir.display(),
        e.list.display(),
        dir.display()
    );
    Ok(())
}

fn run_stability(run: &RunOptions, size: SpecimenSize, only: Option<&str>) -> Result<()> {
    let study = run.study("stability", stability::VERSION);
    let rows = stability::run(&study, size, only)?;
    stability::print(&rows);
    println!("written: {}", study.dir().join("matrix.md").display());
    Ok(())
}

/// One measured benchmark.
struct Row {
    id: String,
    mean_ns: f64,
    elements: Option<f64>,
}

/// Walk `target/criterion` for `new/benchmark.json` + `new/estimates.json` and print a table.
fn print_report(dir: &Path, filter: Option<&str>) -> Result<()> {
    let mut rows = Vec::new();
    collect(dir, &mut rows)?;
    rows.retain(|r| filter.is_none_or(|f| r.id.contains(f)));
    rows.sort_by(|a, b| a.id.cmp(&b.id));
    if rows.is_empty() {
        bail!("no criterion results under {}", dir.display());
    }
    println!(
        "{:<48} {:>12} {:>16}",
        "benchmark", "time [ms]", "elements/s"
    );
    for r in rows {
        let per_s = r
            .elements
            .map(|e| format!("{:.3e}", e / (r.mean_ns * 1e-9)))
            .unwrap_or_else(|| "-".into());
        println!("{:<48} {:>12.3} {:>16}", r.id, r.mean_ns * 1e-6, per_s);
    }
    Ok(())
}

fn collect(dir: &Path, rows: &mut Vec<Row>) -> Result<()> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(());
    };
    for e in entries {
        let p = e?.path();
        if !p.is_dir() {
            continue;
        }
        let bench = p.join("new").join("benchmark.json");
        let est = p.join("new").join("estimates.json");
        if bench.is_file() && est.is_file() {
            let b: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&bench)?)?;
            let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&est)?)?;
            let id = b["full_id"].as_str().unwrap_or("?").to_string();
            let mean_ns = s["mean"]["point_estimate"].as_f64().unwrap_or(f64::NAN);
            let elements = b["throughput"]["Elements"].as_f64();
            rows.push(Row {
                id,
                mean_ns,
                elements,
            });
        } else {
            collect(&p, rows)?;
        }
    }
    Ok(())
}
