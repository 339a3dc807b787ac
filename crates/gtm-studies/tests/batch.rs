//! Emit, run and collect on the tiny size: a study whose cases ran as job files (through
//! `gtm_studies::batch::run_job_file`, what `gtm case run` calls) and were collected gives the
//! same run files, tables and figures as the same study run locally, except for the fields that
//! measure the run itself:
//!
//! * in a run file: `run_time_s` (the case's wall-clock time), `report.run_time_s` of each test,
//!   `specimen.from_cache` (the jobs load the specimens the local run generated) and
//!   `specimen.generation_time_s` (the generation's wall-clock time: the local cases that need
//!   the same specimen at the same time each generate it, and the cache keeps one of them);
//! * in the tables: the run-time columns (`run time (s)` of a sweep's `cases.csv`, `run time
//!   mean (s)` / `run time std (s)` of the convergence `table.csv`, `run time (s)` of
//!   `convergence.md`);
//! * the convergence figure `error_vs_time.png`, whose x axis is the run time.

use gtm_io::test_util::TempDir;
use gtm_studies::batch::{self, StudySpec, JOB_LIST};
use gtm_studies::cases::{specimen_cache_dir, SpecimenSize};
use gtm_studies::convergence::ConvergenceOptions;
use gtm_studies::executor::Study;
use gtm_studies::sweep::{SweepKind, SweepOptions};
use serde_json::Value;
use std::path::Path;

/// Run `spec` locally under `a`, and as batch jobs (emit, run each job, collect) under `b`,
/// the jobs loading the specimens from `a`'s cache. Returns the study name.
fn local_and_batch(spec: &StudySpec, a: &Path, b: &Path) -> String {
    let name = spec.study_name();
    let local = Study {
        verbose: false,
        jobs: 2,
        ..Study::new(name.clone(), spec.version(), a)
    };
    spec.summarise(&local).unwrap();
    let remote = Study {
        verbose: false,
        ..Study::new(name.clone(), spec.version(), b)
    };
    let jobs = b.join("jobs");
    let e = batch::emit(&remote, spec, &jobs).unwrap();
    let list = std::fs::read_to_string(jobs.join(JOB_LIST)).unwrap();
    assert_eq!(list.lines().count(), e.jobs);
    let cache = specimen_cache_dir(a);
    for job in list.lines() {
        let r = batch::run_job_file(&jobs.join(job), None, Some(&cache), 1).unwrap();
        assert_eq!(r.error, None, "{}", r.label);
    }
    let c = batch::collect(&jobs, None, b, false).unwrap();
    assert_eq!(c.copied, e.jobs);
    assert_eq!(c.study, name);
    name
}

/// A run file as JSON with its run-time fields removed, and those fields: the case's
/// `run_time_s`, the specimen's `from_cache` and `generation_time_s`, each test's
/// `report.run_time_s`.
fn masked(text: &str) -> (Value, Vec<Value>) {
    let mut v: Value = serde_json::from_str(text).unwrap();
    let mut taken = vec![v["run_time_s"].take()];
    let o = &mut v["outcome"]["Finished"];
    assert!(o.is_object(), "a finished case");
    taken.push(o["specimen"]["from_cache"].take());
    taken.push(o["specimen"]["generation_time_s"].take());
    for t in o["tests"].as_array_mut().unwrap() {
        taken.push(t["report"]["run_time_s"].take());
    }
    (v, taken)
}

/// The paths at which two JSON values differ.
fn differences(a: &Value, b: &Value, at: &str, out: &mut Vec<String>) {
    match (a, b) {
        (Value::Object(x), Value::Object(y)) => {
            for (k, va) in x {
                match y.get(k) {
                    Some(vb) => differences(va, vb, &format!("{at}.{k}"), out),
                    None => out.push(format!("{at}.{k} (only in the first)")),
                }
            }
            out.extend(
                y.keys()
                    .filter(|k| !x.contains_key(*k))
                    .map(|k| format!("{at}.{k} (only in the second)")),
            );
        }
        (Value::Array(x), Value::Array(y)) if x.len() == y.len() => {
            for (k, (va, vb)) in x.iter().zip(y).enumerate() {
                differences(va, vb, &format!("{at}[{k}]"), out);
            }
        }
        _ if a != b => out.push(format!("{at}: {a} != {b}")),
        _ => {}
    }
}

/// Every run file of `a` is in `b` (and no other), equal but for the run-time fields.
fn same_run_files(a: &Path, b: &Path) {
    let names = |d: &Path| {
        let mut v: Vec<String> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    };
    assert_eq!(names(a), names(b));
    assert!(!names(a).is_empty());
    for n in names(a) {
        let ta = std::fs::read_to_string(a.join(&n)).unwrap();
        let tb = std::fs::read_to_string(b.join(&n)).unwrap();
        let (va, fa) = masked(&ta);
        let (vb, fb) = masked(&tb);
        let mut diff = Vec::new();
        differences(&va, &vb, "", &mut diff);
        assert!(diff.is_empty(), "{n}: {}", diff.join("\n"));
        // The jobs loaded the specimens the local run generated.
        assert_eq!(fb[1], Value::Bool(true), "{n}");
        assert!(fa[0].as_f64().unwrap() > 0.0 && fb[0].as_f64().unwrap() > 0.0);
    }
}

/// `text` with the cells of the columns named `columns` emptied, in CSV (`,`-separated, no
/// quoted commas in these columns) or in every Markdown table (`|`-separated) of it.
fn without_columns(text: &str, columns: &[&str], sep: char) -> String {
    let mut drop: Vec<usize> = Vec::new();
    let mut out = String::new();
    for line in text.lines() {
        let cells: Vec<&str> = line.split(sep).collect();
        if cells.iter().any(|c| columns.contains(&c.trim())) {
            drop = (0..cells.len())
                .filter(|&k| columns.contains(&cells[k].trim()))
                .collect();
        } else if line.trim().is_empty() {
            drop.clear();
        }
        let kept: Vec<&str> = cells
            .iter()
            .enumerate()
            .map(|(k, c)| if drop.contains(&k) { "" } else { *c })
            .collect();
        out.push_str(&kept.join(&sep.to_string()));
        out.push('\n');
    }
    out
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn text(p: &Path) -> String {
    String::from_utf8(read(p)).unwrap()
}

/// The confining sweep (uniaxial only, one seed): run files, `summary.csv`, `summary.md` and
/// the figures byte for byte; `cases.csv` but for its run-time column.
#[test]
fn a_collected_sweep_equals_the_local_one() {
    let d = TempDir::new("batch-sweep");
    let (a, b) = (d.path().join("local"), d.path().join("batch"));
    let spec = StudySpec::Sweep(Box::new(SweepOptions::new(
        SweepKind::Confining,
        1,
        SpecimenSize::Tiny,
        vec![],
    )));
    let name = local_and_batch(&spec, &a, &b);
    let (da, db) = (a.join(&name), b.join(&name));
    same_run_files(&da.join("runs"), &db.join("runs"));
    for f in ["summary.csv", "summary.md", "envelope.png", "curves.png"] {
        assert!(read(&da.join(f)) == read(&db.join(f)), "{f} differs");
    }
    let col = ["run time (s)"];
    let (ca, cb) = (text(&da.join("cases.csv")), text(&db.join("cases.csv")));
    assert_eq!(
        without_columns(&ca, &col, ','),
        without_columns(&cb, &col, ',')
    );
    assert!(ca.contains("run time (s)"));
}

/// The convergence study on one factor and one seed (four tests): run files, `table.csv` and
/// `convergence.md` but for their run-time columns.
#[test]
fn a_collected_convergence_study_equals_the_local_one() {
    let d = TempDir::new("batch-convergence");
    let (a, b) = (d.path().join("local"), d.path().join("batch"));
    let spec = StudySpec::Convergence(ConvergenceOptions {
        size: SpecimenSize::Tiny,
        seeds: 1,
        factors: vec!["density-scaling".into()],
    });
    let name = local_and_batch(&spec, &a, &b);
    let (da, db) = (a.join(&name), b.join(&name));
    same_run_files(&da.join("runs"), &db.join("runs"));
    let cols = ["run time mean (s)", "run time std (s)"];
    let (ta, tb) = (text(&da.join("table.csv")), text(&db.join("table.csv")));
    assert_eq!(
        without_columns(&ta, &cols, ','),
        without_columns(&tb, &cols, ',')
    );
    let col = ["run time (s)"];
    let (ma, mb) = (
        text(&da.join("convergence.md")),
        text(&db.join("convergence.md")),
    );
    assert_eq!(
        without_columns(&ma, &col, '|'),
        without_columns(&mb, &col, '|')
    );
    assert!(ma.contains("density-scaling"));
    assert!(db.join("error_vs_time.png").is_file());
}
