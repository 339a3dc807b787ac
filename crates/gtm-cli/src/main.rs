//! `gtm`: the command-line tool. One subcommand per job; the work is done in `gtm-jobs`
//! (`gtm_jobs::runner`, `gtm_jobs::lab`) and, for `gtm case run`, `gtm_studies::batch`; this file and `lab.rs` only parse arguments, show progress
//! and print results.

mod flags;
mod lab;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use lab::{Common, Loading, Shape};

/// gtm: discrete-element simulations for rock mechanics.
#[derive(Debug, Parser)]
#[command(name = "gtm", version)]
struct Cli {
    #[command(subcommand)]
    job: Job,
}

#[derive(Debug, Subcommand)]
enum Job {
    /// Run a scene file; writes run.ron, history.csv, VTK frames, checkpoints, particles.csv and summary.json into --out
    Run {
        /// Scene file (RON), e.g. data/scenes/box_compaction.ron
        scene: PathBuf,
        /// Output directory (created if needed)
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Number of worker threads (default: one per core); results do not depend on it
        #[arg(long, value_name = "N")]
        threads: Option<usize>,
        /// Continue from DIR/checkpoint.bin if it exists (up to the scene's run.steps)
        #[arg(long)]
        resume: bool,
    },
    /// Study cases as batch jobs: `gtm case run FILE` runs one job file written by `cargo xtask ... --emit-jobs DIR`
    Case {
        #[command(subcommand)]
        action: CaseAction,
    },
    /// Check a scene file: parse, validate and build the particles and walls without running
    Check {
        /// Scene file (RON)
        scene: PathBuf,
    },
    /// Generate a textured specimen (or load it from the cache); writes its statistics, VTU files and a cross-section PNG into --out
    Specimen {
        /// Specimen shape
        #[arg(long, value_enum, default_value_t = Shape::Cylinder)]
        shape: Shape,
        #[command(flatten)]
        common: Common,
    },
    /// Uniaxial compression test (UCS) on a cylinder; writes summary.json, history.csv, cracks.csv, VTU, PNG and run.ron into --out
    Ucs {
        /// Area the platen force is divided by: auto (pi max(rho + r)^2 of the particles, following the lateral strain), nominal (the section of the nominal cylinder: the generated one, or --diameter-mm with --particles) or an area in mm^2
        #[arg(long, value_name = "auto|nominal|MM2", default_value = "auto", value_parser = lab::stress_area_arg, allow_hyphen_values = true)]
        stress_area: lab::StressAreaArg,
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        loading: Loading,
    },
    /// Triaxial compression tests, one per confining stress, each in --out/triaxial_<s3>mpa
    Triaxial {
        /// Confining stresses in MPa, comma-separated
        #[arg(long, value_name = "MPA,...", value_delimiter = ',', required = true, value_parser = lab::non_negative_arg, allow_hyphen_values = true)]
        confining_mpa: Vec<f64>,
        /// How sigma3 reaches the lateral surface: a servo-controlled rigid wall, or a flexible membrane (a uniform traction on the outermost particles, as a laboratory jacket)
        #[arg(long, value_enum, default_value_t = lab::ConfinementArg::Wall)]
        confinement: lab::ConfinementArg,
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        loading: Loading,
    },
    /// Direct tension test on a cylinder pulled by end grips
    Tension {
        /// Thickness of each grip layer in mm (default 2.5)
        #[arg(long, value_name = "MM", value_parser = lab::positive_arg, allow_hyphen_values = true)]
        grip_mm: Option<f64>,
        /// Area the grip force is divided by: auto (pi max(rho + r)^2 of the particles), nominal (the section of the nominal cylinder: the generated one, or --diameter-mm with --particles) or an area in mm^2
        #[arg(long, value_name = "auto|nominal|MM2", default_value = "auto", value_parser = lab::stress_area_arg, allow_hyphen_values = true)]
        stress_area: lab::StressAreaArg,
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        loading: Loading,
    },
    /// Brazilian test on a disc about z loaded along x (small: 12 x 6 mm, paper: 25 x 12.5 mm), tensile strength 2F/(pi D t)
    Brazilian {
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        loading: Loading,
    },
    /// Strength envelope: a UCS test and triaxial tests on one specimen, Hoek-Brown fits (s = 1 and s free) of the peak, crack-damage and crack-initiation stresses, and a linear fit of the latter
    Envelope {
        /// Confining stresses of the triaxial tests in MPa, comma-separated
        #[arg(long, value_name = "MPA,...", value_delimiter = ',', default_value = "5,10,20,40", value_parser = lab::non_negative_arg, allow_hyphen_values = true)]
        confining_mpa: Vec<f64>,
        /// How sigma3 reaches the lateral surface: a servo-controlled rigid wall, or a flexible membrane (a uniform traction on the outermost particles, as a laboratory jacket)
        #[arg(long, value_enum, default_value_t = lab::ConfinementArg::Wall)]
        confinement: lab::ConfinementArg,
        #[command(flatten)]
        common: Common,
        #[command(flatten)]
        loading: Loading,
    },
}

#[derive(Debug, Subcommand)]
enum CaseAction {
    /// Run the case of one job file and write its run file <key>.json (beside the job file unless --out), for `cargo xtask collect`
    Run {
        /// Job file (<key>.ron in a directory written by --emit-jobs)
        file: PathBuf,
        /// Directory of the run file (default: the job file's directory)
        #[arg(long, value_name = "DIR")]
        out: Option<PathBuf>,
        /// Specimen cache directory (shared safely by concurrent jobs: entries are written atomically)
        #[arg(long, value_name = "DIR", default_value = "runs/cache")]
        cache: PathBuf,
        /// Generate the specimen even if it is cached, and do not cache it
        #[arg(long)]
        no_cache: bool,
        /// Threads of the case's simulation; results do not depend on it
        #[arg(long, value_name = "N", default_value_t = 1)]
        threads: usize,
    },
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {}", flags::with_flags(&format!("{e:#}")));
            ExitCode::FAILURE
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.job {
        Job::Run {
            scene,
            out,
            threads,
            resume,
        } => {
            if let Some(n) = threads {
                anyhow::ensure!(n >= 1, "--threads must be at least 1 (got {n})");
                rayon::ThreadPoolBuilder::new()
                    .num_threads(n)
                    .build_global()
                    .context("cannot start the thread pool")?;
            }
            let bar = ProgressBar::new(0).with_style(
                ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:40}] {pos}/{len} steps ({per_sec}, eta {eta})",
                )?
                .progress_chars("=> "),
            );
            let result = gtm_jobs::run_scene_file(
                &scene,
                &out,
                &mut |step, max| {
                    bar.set_length(max);
                    bar.set_position(step);
                },
                resume,
            );
            bar.finish_and_clear();
            let s = result?;
            if let Some(k) = s.resumed_from_step {
                println!("resumed from step {k}");
            }
            println!(
                "{}: {} particles, {} steps ({:?}), {:.4e} s simulated, dt {:.3e} s, {:.1} s wall time ({:.0} steps/s)",
                s.scene,
                s.particles,
                s.steps,
                s.stop_reason,
                s.simulated_time_s,
                s.dt_s,
                s.run_time_s,
                s.steps_per_second
            );
            println!(
                "unbalanced force ratio {:.3e}, {} ball-ball + {} ball-wall contacts{}",
                s.unbalanced_force_ratio,
                s.active_ball_contacts,
                s.active_wall_contacts,
                s.solid_fraction
                    .map(|f| format!(", solid fraction {f:.4}"))
                    .unwrap_or_default()
            );
            if let Some(b) = &s.bonds {
                println!(
                    "bonds: {} parallel bonds and {} flat joints installed; broken: {} + {} parallel bonds, {} + {} flat-joint elements (tension + shear)",
                    b.parallel_bonds,
                    b.flat_joints,
                    b.parallel_bond_breaks.0,
                    b.parallel_bond_breaks.1,
                    b.flat_joint_element_breaks.0,
                    b.flat_joint_element_breaks.1
                );
                if b.contact_bonds > 0 {
                    println!(
                        "       {} contact bonds installed; broken: {} + {} (tension + shear)",
                        b.contact_bonds, b.contact_bond_breaks.0, b.contact_bond_breaks.1
                    );
                }
            }
            for w in &s.walls {
                match w.target_stress_pa {
                    Some(t) => {
                        println!(
                        "  {:>8}: stress {:.4e} Pa (target {:.4e} Pa, {:+.2} %), position {:.6e} m",
                        w.name,
                        w.stress_pa,
                        t,
                        if t > 0.0 { 100.0 * (w.stress_pa - t) / t } else { 0.0 },
                        w.position_m
                    )
                    }
                    None => println!(
                        "  {:>8}: stress {:.4e} Pa, position {:.6e} m",
                        w.name, w.stress_pa, w.position_m
                    ),
                }
            }
            println!("wrote {}", out.display());
            Ok(())
        }
        Job::Case {
            action:
                CaseAction::Run {
                    file,
                    out,
                    cache,
                    no_cache,
                    threads,
                },
        } => {
            anyhow::ensure!(threads >= 1, "--threads must be at least 1 (got {threads})");
            let cache = (!no_cache).then_some(cache);
            let r =
                gtm_studies::batch::run_job_file(&file, out.as_deref(), cache.as_deref(), threads)?;
            match &r.error {
                None => println!(
                    "{}: finished in {:.1} s; wrote {}",
                    r.label,
                    r.run_time_s,
                    r.run_file.display()
                ),
                Some(e) => anyhow::bail!(
                    "{}: the case failed after {:.1} s: {e}; the failure is recorded in {} \
                     (collected like a finished case)",
                    r.label,
                    r.run_time_s,
                    r.run_file.display()
                ),
            }
            Ok(())
        }
        Job::Specimen { shape, common } => lab::specimen(&common, shape),
        Job::Ucs {
            stress_area,
            common,
            loading,
        } => lab::ucs(&common, &loading, stress_area),
        Job::Triaxial {
            confining_mpa,
            confinement,
            common,
            loading,
        } => lab::triaxial(&common, &loading, &confining_mpa, confinement),
        Job::Tension {
            grip_mm,
            stress_area,
            common,
            loading,
        } => lab::tension(&common, &loading, grip_mm, stress_area),
        Job::Brazilian { common, loading } => lab::brazilian(&common, &loading),
        Job::Envelope {
            confining_mpa,
            confinement,
            common,
            loading,
        } => lab::envelope(&common, &loading, &confining_mpa, confinement),
        Job::Check { scene } => {
            let c = gtm_jobs::check_scene_file(&scene)?;
            println!(
                "{}: ok, {} particles (radius {:.4e} to {:.4e} m), walls [{}], dt {:.3e} s (critical {:.3e} s){}",
                c.scene,
                c.particles,
                c.radius_range_m.0,
                c.radius_range_m.1,
                c.walls.join(", "),
                c.dt_s,
                c.dt_critical_s,
                c.solid_fraction
                    .map(|f| format!(", solid fraction {f:.4}"))
                    .unwrap_or_default()
            );
            if c.bonds != (0, 0) {
                println!(
                    "  bonds: {} parallel bonds, {} flat joints",
                    c.bonds.0, c.bonds.1
                );
            }
            Ok(())
        }
    }
}
