//! `cargo xtask`: project workflows (rust-analyzer style). The alias in `.cargo/config.toml` builds
//! this crate in release.
//!
//! * `cargo xtask bench [FILTER]`: run the criterion benchmarks (neighbour search, contact kernels,
//!   full step) and print their throughput (pairs or contacts per second) in one table.
//! * `cargo xtask ci`: what CI runs (`.ci/run`): fmt check, clippy with `-D warnings`, the tests,
//!   the doc build.

use anyhow::{bail, Context, Result};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::Command;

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
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("xtask lives in the workspace")
        .to_path_buf()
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
const BENCHES: &[(&str, &str)] = &[("gtm-geom", "neighbour"), ("gtm-sim", "step")];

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
    }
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
