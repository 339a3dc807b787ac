//! Running a scene into an output directory (the `gtm run` job).
//!
//! [`run_scene`] writes, into the output directory ([`RunOutputs`] has the paths):
//!
//! | file | when | content |
//! |---|---|---|
//! | `run.ron` | first, atomically | the resolved scene (box walls expanded, CSV path absolute), loadable with [`load_scene`] |
//! | `history.csv` | every `run.history_interval_steps`, and at the end | `time_s, step, dt_s, kinetic_energy_j, contacts, unbalanced_force_ratio`, per wall `{name}_force_x_n, {name}_force_y_n, {name}_force_z_n, {name}_position_m, {name}_stress_pa`, and with `track_energy` `strain_energy_j, slip_energy_j, dashpot_energy_j, damping_energy_j, wall_work_j, energy_balance_error_j` |
//! | `particles_{step:08}.vtu` | at step 0, every `run.vtk_interval_steps`, at the end | point data `radius_m`, `velocity_m_s`, `displacement_m` (from the start of the run), `contact_count` |
//! | `particles.pvd` | after each `.vtu` | the ParaView time series of the frames |
//! | `checkpoint.bin` | every `run.checkpoint_interval_steps` and at the end of a run that did not fail, atomically | exact state ([`Simulation::checkpoint`]) |
//! | `particles.csv` | at the end, atomically | `x,y,z,r` of the final state, for other DEM codes |
//! | `summary.json` | at the end, atomically | [`RunSummary`] |
//!
//! Wall positions (`{name}_position_m`, `position_m`) are measured along the wall's inward
//! normal, `point · normal` (a cylinder: its radius), so the far wall of a box (normal −x) reads
//! −x. Stresses are compression-positive.
//!
//! `history.csv` is written row by row (flushed after each row), the others atomically. A run that
//! fails (a [`GtmError`] from the simulation or an output) still leaves `history.csv` up to the
//! failure and a `summary.json` with `"status": "failed"` and the error message, and returns the
//! error.
//!
//! **Resume.** With `resume` and an existing `checkpoint.bin`, the run continues from the
//! checkpoint up to `run.steps` total steps: `history.csv` keeps its regular rows up to the
//! checkpoint's step and is appended to, the `.pvd` index keeps its frames up to that step. The
//! physics settings are the checkpoint's (the scene's `run.settings` are not re-applied); the wall
//! names must match the scene's. The result is bit-identical to an uninterrupted run. Without a
//! checkpoint, `resume` starts from scratch.
//!
//! **One process per directory.** The run holds [`crate::lock::RunLock`] on its output
//! directory (`<out>.lock` beside it): a second `gtm run` (or lab command) on the same
//! directory is refused, naming `out_dir` and the pid of the running process; the lock of a
//! process that was killed is taken over.

use std::path::{Path, PathBuf};
use std::time::Instant;

use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_geom::walls::WallShape;
use gtm_integrate::wall::WallMotion;
use gtm_sim::{Sample, Simulation};
use serde::{Deserialize, Serialize};

use gtm_io::atomic::{io_err, write_atomic, write_json_atomic};
use gtm_io::history::{read_csv_table, HistoryWriter};
use gtm_io::particles_csv::write_particles_csv;
use gtm_io::scene::{build_simulation, load_scene, Scene};
use gtm_io::vtk::{write_points_vtu, PointData, PvdIndex};

/// The paths of the files of one run directory.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunOutputs {
    /// The output directory.
    pub dir: PathBuf,
    /// `run.ron`: the resolved scene.
    pub run_ron: PathBuf,
    /// `history.csv`.
    pub history_csv: PathBuf,
    /// `particles.pvd`: the ParaView index of the `.vtu` frames.
    pub pvd: PathBuf,
    /// `checkpoint.bin`.
    pub checkpoint: PathBuf,
    /// `particles.csv`: the final spheres.
    pub particles_csv: PathBuf,
    /// `summary.json`.
    pub summary_json: PathBuf,
}

impl RunOutputs {
    /// The paths inside `dir`.
    pub fn new(dir: &Path) -> Self {
        RunOutputs {
            dir: dir.to_path_buf(),
            run_ron: dir.join("run.ron"),
            history_csv: dir.join("history.csv"),
            pvd: dir.join("particles.pvd"),
            checkpoint: dir.join("checkpoint.bin"),
            particles_csv: dir.join("particles.csv"),
            summary_json: dir.join("summary.json"),
        }
    }

    /// File name of the `.vtu` frame of `step` (relative to the directory).
    pub fn vtu_name(step: u64) -> String {
        format!("particles_{step:08}.vtu")
    }
}

/// Why a `gtm run` ended (`stop_reason` of `summary.json`). Not the stop reason of a lab test
/// (`gtm_lab::uniaxial::StopReason`: post-peak or step budget).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RunStopReason {
    /// `run.steps` steps were taken.
    MaxSteps,
    /// The simulated time reached `run.end_time_s`.
    EndTime,
    /// The unbalanced-force ratio (and, if requested, the servo stresses) met the stop rule.
    Equilibrium,
    /// An error ended the run.
    Failed,
}

/// Final state of one wall.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct WallSummary {
    /// Wall name.
    pub name: String,
    /// Normal stress, compression-positive \[Pa\].
    pub stress_pa: Real,
    /// Servo target \[Pa\] (servo walls only).
    pub target_stress_pa: Option<Real>,
    /// Position along the inward normal (plane) or radius (cylinder) \[m\].
    pub position_m: Real,
    /// Rigid displacement since the start \[m\].
    pub displacement_m: Vec3,
    /// Force of the particles on the wall \[N\].
    pub force_n: Vec3,
    /// Active contacts.
    pub contacts: usize,
}

/// The energy ledger at the end of the run \[J\] (when `track_energy` is on).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnergySummary {
    /// Kinetic energy.
    pub kinetic_j: Real,
    /// Elastic strain energy in the contacts.
    pub strain_j: Real,
    /// Cumulative frictional slip dissipation.
    pub slip_j: Real,
    /// Cumulative dashpot dissipation.
    pub dashpot_j: Real,
    /// Cumulative local-damping dissipation.
    pub damping_j: Real,
    /// Cumulative work of the walls on the particles.
    pub wall_work_j: Real,
    /// Cumulative work of gravity.
    pub gravity_work_j: Real,
    /// Cumulative work of prescribed particles.
    pub prescribed_work_j: Real,
    /// Energy balance error `H − H0 + D − W`.
    pub balance_error_j: Real,
}

/// `summary.json`: the headline numbers of a run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    /// `"completed"` or `"failed"`.
    pub status: String,
    /// The error message of a failed run.
    pub error: Option<String>,
    /// Version of gtm that ran it.
    pub gtm_version: String,
    /// Scene name.
    pub scene: String,
    /// Scene seed.
    pub seed: u64,
    /// Number of particles.
    pub particles: usize,
    /// Steps taken in total (including those before a resume).
    pub steps: u64,
    /// `run.steps` of the scene.
    pub max_steps: u64,
    /// Step of the checkpoint this run resumed from.
    pub resumed_from_step: Option<u64>,
    /// Simulated time \[s\].
    pub simulated_time_s: Real,
    /// Time step \[s\].
    pub dt_s: Real,
    /// Critical time step estimate \[s\].
    pub dt_critical_s: Real,
    /// Wall-clock time of this invocation, setup and output included \[s\].
    pub run_time_s: Real,
    /// Steps of this invocation per wall-clock second.
    pub steps_per_second: Real,
    /// Why the run ended.
    pub stop_reason: RunStopReason,
    /// Final unbalanced-force ratio \[-\].
    pub unbalanced_force_ratio: Real,
    /// Active ball–ball contacts at the end.
    pub active_ball_contacts: usize,
    /// Active ball–wall contacts at the end.
    pub active_wall_contacts: usize,
    /// Neighbour-list builds in total.
    pub neighbour_rebuilds: u64,
    /// Volume enclosed by axis-aligned opposing plane walls on all three axes \[m³\].
    pub box_volume_m3: Option<Real>,
    /// Sphere volume over `box_volume_m3` \[-\].
    pub solid_fraction: Option<Real>,
    /// Final state of each wall.
    pub walls: Vec<WallSummary>,
    /// Final energy ledger (when tracked).
    pub energy: Option<EnergySummary>,
    /// Bonds of a scene with a `bonds` section: installed, and broken by the end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bonds: Option<BondSummary>,
}

/// The bonds of a run (scenes with a `bonds` section).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BondSummary {
    /// Parallel bonds installed.
    pub parallel_bonds: usize,
    /// Flat joints installed.
    pub flat_joints: usize,
    /// Parallel bonds broken in tension, in shear.
    pub parallel_bond_breaks: (u64, u64),
    /// Flat-joint elements broken in tension, in shear.
    pub flat_joint_element_breaks: (u64, u64),
    /// Linear contact bonds installed (left out of `summary.json` when there are none).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub contact_bonds: usize,
    /// Contact bonds broken in tension, in shear (left out when there are no contact bonds).
    #[serde(default, skip_serializing_if = "no_breaks")]
    pub contact_bond_breaks: (u64, u64),
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

fn no_breaks(b: &(u64, u64)) -> bool {
    *b == (0, 0)
}

impl BondSummary {
    /// The bonds of `sim`.
    pub fn of(sim: &Simulation) -> Self {
        let b = &sim.breaks;
        BondSummary {
            parallel_bonds: sim.parallel_bonds().len(),
            flat_joints: sim.flat_joints().len(),
            parallel_bond_breaks: (b.parallel_bond_tension, b.parallel_bond_shear),
            flat_joint_element_breaks: (b.flat_joint_tension, b.flat_joint_shear),
            contact_bonds: sim.contact_bonds().len(),
            contact_bond_breaks: (b.contact_bond_tension, b.contact_bond_shear),
        }
    }
}

/// What `gtm check` reports about a scene.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneCheck {
    /// Scene name.
    pub scene: String,
    /// Number of particles built.
    pub particles: usize,
    /// Smallest and largest radius \[m\].
    pub radius_range_m: (Real, Real),
    /// Wall names.
    pub walls: Vec<String>,
    /// Time step \[s\].
    pub dt_s: Real,
    /// Critical time step \[s\].
    pub dt_critical_s: Real,
    /// Solid fraction inside the box walls \[-\], if there is a box.
    pub solid_fraction: Option<Real>,
    /// Parallel bonds and flat joints the scene's `bonds` installed.
    pub bonds: (usize, usize),
}

/// Load a scene file and build its simulation without running it.
///
/// # Errors
/// As [`load_scene`] and [`build_simulation`].
pub fn check_scene_file(path: &Path) -> Result<SceneCheck> {
    let scene = load_scene(path)?;
    let sim = build_simulation(&scene, &scene_dir_of(path))?;
    let r = &sim.particles.radius;
    Ok(SceneCheck {
        scene: scene.name.clone(),
        particles: sim.particles.len(),
        radius_range_m: (
            r.iter().copied().fold(Real::INFINITY, Real::min),
            r.iter().copied().fold(0.0, Real::max),
        ),
        walls: sim.walls.iter().map(|w| w.name.clone()).collect(),
        dt_s: sim.dt,
        dt_critical_s: sim.dt_critical,
        solid_fraction: box_volume(&sim).map(|v| sim.particles.solid_volume() / v),
        bonds: (sim.parallel_bonds().len(), sim.flat_joints().len()),
    })
}

fn scene_dir_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Load the scene at `path` and [`run_scene`] it (relative paths start at the scene's directory).
///
/// # Errors
/// As [`load_scene`] and [`run_scene`].
pub fn run_scene_file(
    path: &Path,
    out_dir: &Path,
    progress: &mut dyn FnMut(u64, u64),
    resume: bool,
) -> Result<RunSummary> {
    let scene = load_scene(path)?;
    run_scene(&scene, &scene_dir_of(path), out_dir, progress, resume)
}

/// The `history.csv` columns of a simulation.
pub fn history_columns(sim: &Simulation) -> Vec<String> {
    let mut c: Vec<String> = [
        "time_s",
        "step",
        "dt_s",
        "kinetic_energy_j",
        "contacts",
        "unbalanced_force_ratio",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for w in &sim.walls {
        for s in [
            "force_x_n",
            "force_y_n",
            "force_z_n",
            "position_m",
            "stress_pa",
        ] {
            c.push(format!("{}_{s}", w.name));
        }
    }
    if sim.settings.track_energy {
        for s in [
            "strain_energy_j",
            "slip_energy_j",
            "dashpot_energy_j",
            "damping_energy_j",
            "wall_work_j",
            "energy_balance_error_j",
        ] {
            c.push(s.to_string());
        }
    }
    c
}

fn history_row(sim: &Simulation, s: &Sample) -> Vec<Real> {
    let mut row = vec![
        s.time,
        s.step as Real,
        s.dt,
        s.kinetic_energy,
        s.contacts as Real,
        s.unbalanced_force_ratio,
    ];
    for w in &s.walls {
        let f = w.force_n;
        row.extend_from_slice(&[f.x, f.y, f.z, w.position_m, w.stress_pa]);
    }
    if sim.settings.track_energy {
        let e = &sim.energy;
        row.extend_from_slice(&[
            e.strain,
            e.slip,
            e.dashpot,
            e.damping,
            e.wall_work,
            e.balance_error(),
        ]);
    }
    row
}

/// Volume enclosed by axis-aligned opposing plane walls on all three axes \[m³\].
fn box_volume(sim: &Simulation) -> Option<Real> {
    let mut lo: [Option<Real>; 3] = [None; 3];
    let mut hi: [Option<Real>; 3] = [None; 3];
    for w in &sim.walls {
        if let WallShape::Plane { point, normal } = w.shape {
            for k in 0..3 {
                if normal[k] > 1.0 - 1e-9 {
                    lo[k] = Some(point[k]);
                } else if normal[k] < -1.0 + 1e-9 {
                    hi[k] = Some(point[k]);
                }
            }
        }
    }
    let mut v = 1.0;
    for k in 0..3 {
        v *= hi[k]? - lo[k]?;
    }
    (v > 0.0).then_some(v)
}

/// Whether the stop rule of `scene.run` is met by `sample` (taken from `sim`).
pub fn equilibrium_reached(scene: &Scene, sim: &Simulation, sample: &Sample) -> bool {
    let Some(limit) = scene.run.stop_when_unbalanced_below else {
        return false;
    };
    // Written so that a NaN ratio never counts as balanced.
    let balanced = sample.unbalanced_force_ratio < limit;
    if sample.contacts == 0 || !balanced {
        return false;
    }
    match scene.run.stop_requires_servo_within {
        None => true,
        Some(tol) => sim.walls.iter().all(|w| match w.motion {
            WallMotion::Servo {
                target_stress_pa, ..
            } => (w.stress() - target_stress_pa).abs() <= tol * target_stress_pa,
            _ => true,
        }),
    }
}

fn write_vtu(sim: &Simulation, out: &RunOutputs, pvd: &mut PvdIndex) -> Result<()> {
    let p = &sim.particles;
    let disp: Vec<Vec3> = p.pos.iter().zip(&p.pos0).map(|(a, b)| *a - *b).collect();
    let counts: Vec<i64> = sim.contact_counts().into_iter().map(i64::from).collect();
    let name = RunOutputs::vtu_name(sim.step);
    write_points_vtu(
        &out.dir.join(&name),
        &p.pos,
        &[
            PointData::Scalar("radius_m", &p.radius),
            PointData::Vector("velocity_m_s", &p.vel),
            PointData::Vector("displacement_m", &disp),
            PointData::Int("contact_count", &counts),
        ],
    )?;
    pvd.push_and_write(sim.time, name, &out.pvd)
}

fn write_checkpoint(sim: &Simulation, out: &RunOutputs) -> Result<()> {
    write_atomic(&out.checkpoint, &sim.checkpoint()?)
}

/// Step number of a frame file `particles_{step}.vtu`.
fn frame_step(file: &str) -> Option<u64> {
    file.strip_prefix("particles_")?
        .strip_suffix(".vtu")?
        .parse()
        .ok()
}

fn summary_of(
    scene: &Scene,
    sim: &Simulation,
    stop: RunStopReason,
    error: Option<String>,
    resumed_from: Option<u64>,
    started: Instant,
    first_step: u64,
) -> RunSummary {
    let run_time = started.elapsed().as_secs_f64();
    let (ball, wall) = sim.active_contacts();
    let vbox = box_volume(sim);
    let e = &sim.energy;
    RunSummary {
        status: if error.is_some() {
            "failed".into()
        } else {
            "completed".into()
        },
        error,
        gtm_version: env!("CARGO_PKG_VERSION").into(),
        scene: scene.name.clone(),
        seed: scene.seed,
        particles: sim.particles.len(),
        steps: sim.step,
        max_steps: scene.run.steps,
        resumed_from_step: resumed_from,
        simulated_time_s: sim.time,
        dt_s: sim.dt,
        dt_critical_s: sim.dt_critical,
        run_time_s: run_time,
        steps_per_second: if run_time > 0.0 {
            (sim.step - first_step) as Real / run_time
        } else {
            0.0
        },
        stop_reason: stop,
        unbalanced_force_ratio: sim.unbalanced_force_ratio(),
        active_ball_contacts: ball,
        active_wall_contacts: wall,
        neighbour_rebuilds: sim.rebuilds,
        box_volume_m3: vbox,
        solid_fraction: vbox.map(|v| sim.particles.solid_volume() / v),
        walls: sim
            .walls
            .iter()
            .map(|w| WallSummary {
                name: w.name.clone(),
                stress_pa: w.stress(),
                target_stress_pa: match w.motion {
                    WallMotion::Servo {
                        target_stress_pa, ..
                    } => Some(target_stress_pa),
                    _ => None,
                },
                position_m: w.position_coordinate(),
                displacement_m: w.displacement,
                force_n: w.force,
                contacts: w.contacts,
            })
            .collect(),
        bonds: (!scene.bonds.is_empty()).then(|| BondSummary::of(sim)),
        energy: sim.settings.track_energy.then(|| EnergySummary {
            kinetic_j: e.kinetic,
            strain_j: e.strain,
            slip_j: e.slip,
            dashpot_j: e.dashpot,
            damping_j: e.damping,
            wall_work_j: e.wall_work,
            gravity_work_j: e.gravity_work,
            prescribed_work_j: e.prescribed_work,
            balance_error_j: e.balance_error(),
        }),
    }
}

/// `summary.json` of a run that failed before its simulation existed.
#[derive(Serialize)]
struct EarlyFailure<'a> {
    status: &'a str,
    error: String,
    gtm_version: &'a str,
    scene: &'a str,
    seed: u64,
    stop_reason: RunStopReason,
    run_time_s: Real,
}

fn write_early_failure(scene: &Scene, out: &RunOutputs, e: &GtmError, started: Instant) {
    let _ = write_json_atomic(
        &out.summary_json,
        &EarlyFailure {
            status: "failed",
            error: e.to_string(),
            gtm_version: env!("CARGO_PKG_VERSION"),
            scene: &scene.name,
            seed: scene.seed,
            stop_reason: RunStopReason::Failed,
            run_time_s: started.elapsed().as_secs_f64(),
        },
    );
}

/// Restore the simulation from `checkpoint.bin` and check it belongs to this scene.
fn restore(scene: &Scene, out: &RunOutputs) -> Result<Simulation> {
    let bytes =
        std::fs::read(&out.checkpoint).map_err(|e| io_err(&out.checkpoint, "cannot read", e))?;
    let sim = Simulation::from_checkpoint(&bytes).map_err(|e| match e {
        GtmError::Parse { line, message, .. } => GtmError::Parse {
            file: out.checkpoint.display().to_string(),
            line,
            message,
        },
        e => e,
    })?;
    let want: Vec<String> = scene.wall_specs().into_iter().map(|w| w.name).collect();
    let have: Vec<String> = sim.walls.iter().map(|w| w.name.clone()).collect();
    if want != have {
        return Err(GtmError::invalid(
            "walls",
            format!("{want:?}"),
            format!(
                "{} was written by a scene with the walls {have:?}; remove it or run without `resume`",
                out.checkpoint.display()
            ),
        ));
    }
    Ok(sim)
}

/// Open `history.csv` for a resumed run: keep the regular rows up to `step`, then append.
/// Also says whether a row of `step` itself was kept.
fn reopen_history(
    out: &RunOutputs,
    columns: &[String],
    step: u64,
    interval: u64,
) -> Result<(HistoryWriter, bool)> {
    let rows: Vec<Vec<Real>> = if out.history_csv.exists() {
        let (cols, rows) = read_csv_table(&out.history_csv)?;
        if cols != columns {
            return Err(GtmError::Parse {
                file: out.history_csv.display().to_string(),
                line: 1,
                message: format!(
                    "the columns differ from this run's ({}); move the file away to resume",
                    columns.join(",")
                ),
            });
        }
        rows.into_iter()
            .filter(|r| {
                let s = r[1] as u64;
                s <= step && s % interval == 0
            })
            .collect()
    } else {
        Vec::new()
    };
    let has_step = rows.last().is_some_and(|r| r[1] as u64 == step);
    let mut w = HistoryWriter::create(&out.history_csv, columns)?;
    w.push_rows(&rows)?;
    Ok((w, has_step))
}

/// Run a scene into `out_dir` (see the [module documentation](self) for the files).
///
/// `scene_dir` is where relative paths in the scene start. `progress(step, max_steps)` is called
/// after every step. With `resume` and an existing `checkpoint.bin` in `out_dir`, the run
/// continues from it.
///
/// # Errors
/// The scene's validation errors (nothing is written then); any error while building,
/// stepping or writing (then `summary.json` says `"status": "failed"` with the message).
pub fn run_scene(
    scene: &Scene,
    scene_dir: &Path,
    out_dir: &Path,
    progress: &mut dyn FnMut(u64, u64),
    resume: bool,
) -> Result<RunSummary> {
    scene.validate()?;
    let _lock = crate::lock::RunLock::acquire(out_dir)?;
    gtm_io::fault::point("run-locked", &out_dir.display().to_string());
    let started = Instant::now();
    let out = RunOutputs::new(out_dir);
    std::fs::create_dir_all(out_dir)
        .map_err(|e| io_err(out_dir, "cannot create the output directory", e))?;
    let resolved = scene.resolved(scene_dir);
    let mut text = format!(
        "// gtm {}: the resolved scene of this run (rerun with `gtm run run.ron --out DIR`).\n",
        env!("CARGO_PKG_VERSION")
    );
    text.push_str(
        &ron::ser::to_string_pretty(&resolved, ron::ser::PrettyConfig::default())
            .map_err(|e| io_err(&out.run_ron, "cannot serialise to RON", e))?,
    );
    text.push('\n');
    write_atomic(&out.run_ron, text.as_bytes())?;

    let resuming = resume && out.checkpoint.exists();
    let built = if resuming {
        restore(scene, &out)
    } else {
        build_simulation(scene, scene_dir)
    };
    let mut sim = match built {
        Ok(s) => s,
        Err(e) => {
            write_early_failure(scene, &out, &e, started);
            return Err(e);
        }
    };
    let first_step = sim.step;
    let resumed_from = resuming.then_some(first_step);
    let run = &scene.run;
    let columns = history_columns(&sim);
    let opened = if resuming {
        reopen_history(&out, &columns, first_step, run.history_interval_steps)
    } else {
        HistoryWriter::create(&out.history_csv, &columns).map(|h| (h, false))
    };
    let (mut history, have_row) = match opened {
        Ok(h) => h,
        Err(e) => {
            write_early_failure(scene, &out, &e, started);
            return Err(e);
        }
    };

    let mut pvd = PvdIndex::new();
    let mut last_history = have_row.then_some(first_step);
    let mut last_vtu = None;
    let mut last_ckpt = None;
    let mut body = || -> Result<RunStopReason> {
        if resuming {
            if out.pvd.exists() {
                let text = std::fs::read_to_string(&out.pvd)
                    .map_err(|e| io_err(&out.pvd, "cannot read", e))?;
                pvd = PvdIndex::parse(&text, &out.pvd.display().to_string())?;
                let vtk = run.vtk_interval_steps;
                pvd.retain(|_, f| {
                    frame_step(f)
                        .is_some_and(|s| s <= first_step && (s == 0 || (vtk > 0 && s % vtk == 0)))
                });
                pvd.write(&out.pvd)?;
                if pvd
                    .entries()
                    .last()
                    .is_some_and(|(_, f)| frame_step(f) == Some(first_step))
                {
                    last_vtu = Some(first_step);
                }
            }
            last_ckpt = Some(first_step);
        } else {
            write_vtu(&sim, &out, &mut pvd)?;
            last_vtu = Some(0);
        }
        progress(sim.step, run.steps);
        loop {
            if sim.step >= run.steps {
                return Ok(RunStopReason::MaxSteps);
            }
            if run.end_time_s.is_some_and(|t| sim.time >= t) {
                return Ok(RunStopReason::EndTime);
            }
            sim.step()?;
            let s = sim.step;
            let mut stop = false;
            if s % run.history_interval_steps == 0 {
                let sample = sim.sample();
                history.push_row(&history_row(&sim, &sample))?;
                last_history = Some(s);
                stop = equilibrium_reached(scene, &sim, &sample);
            }
            if run.vtk_interval_steps > 0 && s % run.vtk_interval_steps == 0 {
                write_vtu(&sim, &out, &mut pvd)?;
                last_vtu = Some(s);
            }
            if run.checkpoint_interval_steps > 0 && s % run.checkpoint_interval_steps == 0 {
                write_checkpoint(&sim, &out)?;
                last_ckpt = Some(s);
            }
            progress(s, run.steps);
            if stop {
                return Ok(RunStopReason::Equilibrium);
            }
        }
    };
    let result = body().and_then(|stop| {
        if last_history != Some(sim.step) {
            history.push_row(&history_row(&sim, &sim.sample()))?;
        }
        if last_vtu != Some(sim.step) {
            write_vtu(&sim, &out, &mut pvd)?;
        }
        if last_ckpt != Some(sim.step) {
            write_checkpoint(&sim, &out)?;
        }
        write_particles_csv(
            &out.particles_csv,
            &sim.particles.pos,
            &sim.particles.radius,
        )?;
        Ok(stop)
    });
    match result {
        Ok(stop) => {
            history.finish()?;
            let summary = summary_of(scene, &sim, stop, None, resumed_from, started, first_step);
            write_json_atomic(&out.summary_json, &summary)?;
            Ok(summary)
        }
        Err(e) => {
            // Best effort: the state at the failure (it may hold NaN, written as such).
            if last_history != Some(sim.step) {
                let _ = history.push_row(&history_row(&sim, &sim.sample()));
            }
            let _ = history.finish();
            let summary = summary_of(
                scene,
                &sim,
                RunStopReason::Failed,
                Some(e.to_string()),
                resumed_from,
                started,
                first_step,
            );
            let _ = write_json_atomic(&out.summary_json, &summary);
            Err(e)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gtm_io::scene::parse_scene;
    use gtm_io::test_util::TempDir;

    /// 50 spheres in a 4 mm box of servo walls; `{RUN}` is replaced by the run block.
    const TINY: &str = r#"Scene(
    name: "tiny",
    seed: 5,
    materials: [(name: "m", density_kg_m3: 2650.0, effective_modulus_pa: 1.0e8, stiffness_ratio: 1.5, friction: 0.3)],
    particles: Generate(region: Box(min_m: (0, 0, 0), max_m: (0.004, 0.004, 0.004)),
        count: 50, radius_min_m: 2.5e-4, radius_max_m: 4.0e-4, initial_solid_fraction: 0.3),
    box_walls: BoxWalls(min_m: (0, 0, 0), max_m: (0.004, 0.004, 0.004), effective_modulus_pa: 1.0e8,
        stiffness_ratio: 1.5, friction: 0.0,
        motion: Servo(target_stress_pa: 1.0e4, relaxation: 0.5, max_speed_m_s: 0.5)),
    run: {RUN},
)
"#;

    fn tiny(run: &str) -> Scene {
        parse_scene(&TINY.replace("{RUN}", run), "tiny.ron").unwrap()
    }

    fn run_steps(steps: u64) -> String {
        format!(
            "(steps: {steps}, settings: (local_damping: 0.7, track_energy: true), \
             history_interval_steps: 20, vtk_interval_steps: 50, checkpoint_interval_steps: 100)"
        )
    }

    fn go(scene: &Scene, dir: &Path, resume: bool) -> Result<RunSummary> {
        let mut calls = 0u64;
        let r = run_scene(scene, Path::new("."), dir, &mut |_, _| calls += 1, resume);
        if r.is_ok() {
            assert!(calls > 0);
        }
        r
    }

    #[test]
    fn tiny_run_writes_every_file() {
        let t = TempDir::new("run_tiny");
        let dir = t.path().join("out");
        let scene = tiny(&run_steps(200));
        let s = go(&scene, &dir, false).unwrap();
        assert_eq!(s.steps, 200);
        assert_eq!(s.stop_reason, RunStopReason::MaxSteps);
        let out = RunOutputs::new(&dir);
        for p in [
            &out.run_ron,
            &out.history_csv,
            &out.pvd,
            &out.checkpoint,
            &out.particles_csv,
            &out.summary_json,
        ] {
            assert!(p.is_file(), "missing {}", p.display());
        }
        for step in [0, 50, 100, 150, 200] {
            assert!(
                dir.join(RunOutputs::vtu_name(step)).is_file(),
                "frame {step}"
            );
        }
        // summary.json parses, with serde_json both as a value and as a RunSummary.
        let text = std::fs::read_to_string(&out.summary_json).unwrap();
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        assert_eq!(v["status"], "completed");
        assert_eq!(v["steps"], 200);
        assert_eq!(v["stop_reason"], "max_steps");
        assert_eq!(v["walls"].as_array().unwrap().len(), 6);
        let back: RunSummary = serde_json::from_str(&text).unwrap();
        assert_eq!(back.particles, 50);
        assert!(back.energy.is_some());
        assert!(back.solid_fraction.unwrap() > 0.0);
        // history.csv: one row per 20 steps, the documented columns.
        let (cols, rows) = read_csv_table(&out.history_csv).unwrap();
        assert_eq!(rows.len(), 10);
        assert_eq!(
            &cols[..6],
            &[
                "time_s",
                "step",
                "dt_s",
                "kinetic_energy_j",
                "contacts",
                "unbalanced_force_ratio"
            ]
        );
        for c in [
            "x_min_force_x_n",
            "z_max_position_m",
            "y_max_stress_pa",
            "energy_balance_error_j",
            "wall_work_j",
        ] {
            assert!(cols.iter().any(|k| k == c), "no column {c}");
        }
        assert_eq!(rows[9][1], 200.0);
        // particles.pvd lists the frames.
        let pvd = PvdIndex::parse(&std::fs::read_to_string(&out.pvd).unwrap(), "pvd").unwrap();
        assert_eq!(pvd.len(), 5);
        // run.ron is a loadable scene that builds the same specimen.
        let r = load_scene(&out.run_ron).unwrap();
        assert!(r.box_walls.is_none());
        assert_eq!(r.walls.len(), 6);
        assert_eq!(r.run, scene.run);
        let a = build_simulation(&r, Path::new(".")).unwrap();
        let b = build_simulation(&scene, Path::new(".")).unwrap();
        assert_eq!(a.particles.pos, b.particles.pos);
        // The final particles.csv reads back.
        let p = gtm_io::read_particles_csv(&out.particles_csv).unwrap();
        assert_eq!(p.len(), 50);
        // The VTU has the documented arrays.
        let vtu = std::fs::read_to_string(dir.join(RunOutputs::vtu_name(200))).unwrap();
        for a in [
            "radius_m",
            "velocity_m_s",
            "displacement_m",
            "contact_count",
        ] {
            assert!(vtu.contains(&format!("Name=\"{a}\"")), "no array {a}");
        }
    }

    #[test]
    fn resume_gives_the_uninterrupted_result() {
        let t = TempDir::new("run_resume");
        let whole = t.path().join("whole");
        let split = t.path().join("split");
        go(&tiny(&run_steps(300)), &whole, false).unwrap();
        // First part stops at 130 (not a multiple of the vtk interval), then resumes to 300.
        let first = go(&tiny(&run_steps(130)), &split, false).unwrap();
        assert_eq!(first.steps, 130);
        let second = go(&tiny(&run_steps(300)), &split, true).unwrap();
        assert_eq!(second.resumed_from_step, Some(130));
        assert_eq!(second.steps, 300);
        for f in [
            "particles.csv",
            "history.csv",
            "particles.pvd",
            "particles_00000300.vtu",
        ] {
            let a = std::fs::read(whole.join(f)).unwrap();
            let b = std::fs::read(split.join(f)).unwrap();
            assert!(a == b, "{f} differs after resume");
        }
        // Resuming a finished run continues from its last checkpoint and stops at once.
        let again = go(&tiny(&run_steps(300)), &split, true).unwrap();
        assert_eq!(again.resumed_from_step, Some(300));
        assert_eq!(again.steps, 300);
        for f in ["particles.csv", "history.csv", "particles.pvd"] {
            let a = std::fs::read(whole.join(f)).unwrap();
            let b = std::fs::read(split.join(f)).unwrap();
            assert!(a == b, "{f} differs after resuming a finished run");
        }
    }

    #[test]
    fn resume_without_checkpoint_starts_fresh_and_mismatch_is_an_error() {
        let t = TempDir::new("run_resume_fresh");
        let dir = t.path().join("o");
        let s = go(&tiny(&run_steps(40)), &dir, true).unwrap();
        assert_eq!(s.resumed_from_step, None);
        // A scene with other walls cannot resume this checkpoint.
        let mut other = tiny(&run_steps(80));
        other.walls = other.wall_specs();
        other.box_walls = None;
        other.walls[0].name = "left".into();
        let m = go(&other, &dir, true).unwrap_err().to_string();
        assert!(m.contains("checkpoint.bin") && m.contains("left"), "{m}");
    }

    #[test]
    fn equilibrium_stops_early() {
        let t = TempDir::new("run_eq");
        std::fs::write(
            t.path().join("pair.csv"),
            "x,y,z,r\n0,0,0,1e-3\n1.9e-3,0,0,1e-3\n",
        )
        .unwrap();
        let text = r#"Scene(name: "pair", seed: 0,
            materials: [(name: "m", density_kg_m3: 2650.0, effective_modulus_pa: 1.0e8, stiffness_ratio: 1.5, friction: 0.3)],
            particles: Csv(path: "pair.csv"),
            run: (steps: 1000, stop_when_unbalanced_below: 1.0e3, history_interval_steps: 2))"#;
        let scene = parse_scene(text, "pair.ron").unwrap();
        let s = run_scene(&scene, t.path(), &t.path().join("o"), &mut |_, _| {}, false).unwrap();
        assert_eq!(s.stop_reason, RunStopReason::Equilibrium);
        assert_eq!(s.steps, 2);
        // end_time_s stops by time.
        let text = text.replace("stop_when_unbalanced_below: 1.0e3", "end_time_s: 1.0e-6");
        let scene = parse_scene(&text, "pair.ron").unwrap();
        let s = run_scene(
            &scene,
            t.path(),
            &t.path().join("o2"),
            &mut |_, _| {},
            false,
        )
        .unwrap();
        assert_eq!(s.stop_reason, RunStopReason::EndTime);
        assert!(s.simulated_time_s >= 1.0e-6 && s.simulated_time_s < 1.0e-6 + 2.0 * s.dt_s);
    }

    #[test]
    fn a_failed_run_leaves_history_and_a_failed_summary() {
        let t = TempDir::new("run_fail");
        std::fs::write(
            t.path().join("pair.csv"),
            "x,y,z,r\n0,0,0,1e-3\n1.5e-3,0,0,1e-3\n",
        )
        .unwrap();
        // A time step far above the stable limit: the pair explodes.
        let text = r#"Scene(name: "boom", seed: 0,
            materials: [(name: "m", density_kg_m3: 2650.0, effective_modulus_pa: 1.0e9, stiffness_ratio: 1.5, friction: 0.3)],
            particles: Csv(path: "pair.csv"),
            walls: [(name: "floor", shape: Plane(point_m: (0, 0, -2e-3), inward_normal: (0, 0, 1)),
                     effective_modulus_pa: 1e9, stiffness_ratio: 1.5, friction: 0.0)],
            run: (steps: 100000, settings: (fixed_timestep_s: 1.0e-3, allow_above_stable_limit: true),
                  history_interval_steps: 1))"#;
        let scene = parse_scene(text, "boom.ron").unwrap();
        let out = RunOutputs::new(&t.path().join("o"));
        let e = run_scene(&scene, t.path(), &out.dir, &mut |_, _| {}, false).unwrap_err();
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&out.summary_json).unwrap()).unwrap();
        assert_eq!(v["status"], "failed");
        assert_eq!(v["stop_reason"], "failed");
        assert_eq!(v["error"], e.to_string());
        let (_, rows) = read_csv_table(&out.history_csv).unwrap();
        assert!(!rows.is_empty());
        assert!(out.run_ron.is_file());
    }

    #[test]
    fn a_failed_build_leaves_a_failed_summary() {
        let t = TempDir::new("run_fail_build");
        let text = r#"Scene(name: "nofile", seed: 0,
            materials: [(name: "m", density_kg_m3: 2650.0, effective_modulus_pa: 1.0e8, stiffness_ratio: 1.5, friction: 0.3)],
            particles: Csv(path: "absent.csv"),
            run: (steps: 10))"#;
        let scene = parse_scene(text, "s.ron").unwrap();
        let out = RunOutputs::new(&t.path().join("o"));
        let e = run_scene(&scene, t.path(), &out.dir, &mut |_, _| {}, false).unwrap_err();
        assert!(e.to_string().contains("absent.csv"), "{e}");
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&out.summary_json).unwrap()).unwrap();
        assert_eq!(v["status"], "failed");
        assert!(v["error"].as_str().unwrap().contains("absent.csv"));
    }
}
