//! Lab jobs: generate (or load from the cache) a textured specimen, run a virtual laboratory test
//! on it and write one directory per test run. These are the jobs behind `gtm specimen`,
//! `gtm ucs`, `gtm triaxial`, `gtm tension`, `gtm brazilian` and `gtm envelope`; `xtask` calls
//! them too.
//!
//! # A test run directory
//!
//! Written into a hidden staging directory next to it and renamed into place when complete, so
//! a run directory is never half-written; a previous run directory (one holding `run.ron`) of
//! the same name is replaced.
//!
//! | file | content |
//! |---|---|
//! | `summary.json` | the [`TestReport`]: peak, moduli, σci (every method, a named headline), σcd, tensile strength, crack counts per category and contact class, particles, contacts, steps, run time, quasi-static ratio and warnings |
//! | `history.csv` | one row per sample: `time_s`, `step`, the strains and stresses of the test (MPa), and the cumulative crack counts `cracks_total` and per category since the start of the test, `unbalanced_ratio` |
//! | `cracks.csv` | one row per break, see [`CRACKS_CSV_HEADER`] |
//! | `cracks.pvd`, `cracks_NNNN.vtu` | crack discs (centre, `normal`, `radius`, step, time, mode, category, law, class tag) accumulated up to frames along the run; the last frame holds every crack |
//! | `particles.pvd`, `particles_initial.vtu`, `particles_final.vtu` | the particles at the start and the end: `radius`, `mineral`, `grain`, `displacement`, `cracks` (breaks touching the particle) |
//! | `stress_strain.png` | axial, lateral and volumetric strain against the stress (force and nominal stress against displacement for a Brazilian disc) |
//! | `cracks.png` | crack counts per category against the axial strain (displacement) |
//! | `run.ron` | the [`RunRecord`]: gtm version, rock (resolved, SI), specimen spec and seed, cache key, protocol settings, simulation settings, analysis options, threads |
//!
//! A test also writes a checkpoint, `<run dir>.checkpoint.bin` beside the run directory, every
//! [`Checkpointing::interval_s`] of wall time, and removes it once the run directory is in
//! place; [`Checkpointing::resume`] goes on from it (`gtm ucs --resume`) with the result of an
//! uninterrupted run, also after a SIGKILL at any moment (`tests/faults.rs` of `gtm-cli`: while
//! a checkpoint is written, between the renames that put the run directory in place). What a
//! stopped process left beside the run directory is cleared by the next run: its staging
//! directory, the temporary file of a checkpoint write, and a previous run it had moved aside
//! (moved back first).
//!
//! Every job holds [`crate::lock::RunLock`] on its output directory (and each test on its run
//! directory): a second process on the same `--out` is refused while the first runs.
//!
//! A specimen directory ([`run_specimen_job`]) holds `specimen_stats.json`, `specimen.vtu`
//! (particles with mineral and grain), `contacts.vtu` (bonded contacts at their contact points
//! with class tag and law), `cross_section.png` (particles cut by the two mid planes, coloured by
//! mineral), `grain_sizes.png` (histogram of the grains' equivalent diameters per mineral against
//! the requested seed ranges; textured specimens) and `run.ron`. An envelope directory ([`run_envelope_job`]) holds one test run
//! directory per test, `envelope.json` ([`EnvelopeReport`]), `envelope.png` and `run.ron`.
//!
//! # Specimens
//!
//! [`specimen_cached`] stores every generated specimen in the cache directory under its
//! [`gtm_texture::cache_key`] and loads it next time. A test runs on a copy of the bonded
//! specimen with the crack log switched on. The Brazilian disc is generated as a short cylinder
//! about z, so the Brazilian job loads it along x ([`DiscAxis::Z`]).

mod cache;
mod checkpoint;
mod files;
mod particles;
mod plots;

pub use particles::{
    bounding_cylinder, check_round, min_reach, mineral_index, particle_file_specimen, ParticleFile,
    SECTORS,
};

pub use checkpoint::{checkpoint_path, Checkpointing};

pub use cache::{
    cache_file, load_cached, specimen_cached, store_cached, CacheOutcome, CACHE_FORMAT,
};
pub use files::{CRACKS_CSV_HEADER, HISTORY_CRACK_COLUMNS};

use std::path::{Path, PathBuf};
use std::time::Instant;

use gtm_core::{GtmError, Real, Result};
pub use gtm_lab::Protocol;
use gtm_lab::{
    BrazilianSettings, DiscAxis, EnvelopePoint, EnvelopeReport, LabResult, LabTest, ReportContext,
    ReportOptions, StressArea, TensionSettings, TestKind, TestReport, TriaxialSettings,
    UniaxialSettings,
};
use gtm_sim::{SimSettings, Simulation};
use gtm_texture::{
    cache_key, fnv1a64, ContactClass, Rock, Specimen, SpecimenSpec, SpecimenStats, Vessel,
};
use serde::{Deserialize, Serialize};

use crate::lock::RunLock;
use gtm_io::atomic::{write_json_atomic, write_ron_atomic};

/// Progress of a lab job, for progress bars.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LabProgress<'a> {
    /// Specimen generation: a stage name of [`gtm_texture::generate`] and its fraction.
    Genesis {
        /// Stage name.
        stage: &'a str,
        /// Fraction of the stage done (0..1).
        fraction: f64,
    },
    /// The specimen is ready (loaded from the cache, or generated).
    SpecimenReady {
        /// Particles.
        particles: usize,
        /// Whether it came from the cache.
        from_cache: bool,
    },
    /// A test started.
    TestStarted {
        /// Label of the test (`uniaxial`, `triaxial 10 MPa`, ...).
        label: &'a str,
        /// Step budget of the loading stage.
        max_steps: u64,
    },
    /// A sample of the running test.
    Sample {
        /// Steps of the loading stage so far.
        step: u64,
        /// Current stress \[MPa\] (q for a triaxial test; force in kN for a Brazilian test).
        value: f64,
        /// Largest value so far.
        peak: f64,
    },
    /// The outputs of a test are being written.
    Writing {
        /// The run directory.
        dir: &'a Path,
    },
}

/// A progress callback of the lab jobs.
pub type ProgressFn<'a> = dyn FnMut(LabProgress<'_>) + 'a;

/// Inputs shared by every lab job.
#[derive(Debug, Clone)]
pub struct LabJob {
    /// The rock (SI, validated).
    pub rock: Rock,
    /// Where the rock came from (a path, or `builtin:lac_du_bonnet`), for `run.ron`.
    pub rock_source: String,
    /// The specimen to test (vessel, grain-shape overrides, seed).
    pub spec: SpecimenSpec,
    /// Output directory: the run directory of a single test, the parent of the run directories
    /// of a set.
    pub out_dir: PathBuf,
    /// Specimen cache directory (`None`: always generate).
    pub cache_dir: Option<PathBuf>,
    /// Worker threads in use (recorded only; the caller sets up the pool).
    pub threads: Option<usize>,
    /// Analysis choices.
    pub options: ReportOptions,
    /// Crack-disc frames written along the run (at least 1: the final one).
    pub crack_frames: usize,
    /// Checkpoints of the tests ([`Checkpointing`]; `None`: never).
    pub checkpointing: Option<Checkpointing>,
    /// Test the particles of this file instead of a generated specimen ([`ParticleFile`]; the
    /// spec's vessel, grain shape and seed are then not used, nor the cache).
    pub particles: Option<ParticleFile>,
    /// Stress area of the uniaxial and direct tension tests ([`StressArea`]; default
    /// [`StressArea::Auto`]).
    pub stress_area: StressArea,
}

impl LabJob {
    /// A job with the default analysis, the cache off, 10 crack frames and checkpoints of the
    /// tests every 10 minutes (no resume).
    pub fn new(
        rock: Rock,
        rock_source: impl Into<String>,
        spec: SpecimenSpec,
        out_dir: &Path,
    ) -> Self {
        LabJob {
            rock,
            rock_source: rock_source.into(),
            spec,
            out_dir: out_dir.to_path_buf(),
            cache_dir: None,
            threads: None,
            options: ReportOptions::default(),
            crack_frames: 10,
            checkpointing: Some(Checkpointing::default()),
            particles: None,
            stress_area: StressArea::Auto,
        }
    }

    /// The nominal radius of the specimen \[m\], for [`StressArea::Nominal`]: half the
    /// diameter of the generated cylinder, or of a particle file's `diameter_m`.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] naming `stress_area` for a particle file without a nominal
    /// diameter, or a generated box.
    pub fn nominal_radius(&self) -> Result<Real> {
        if let Some(pf) = &self.particles {
            return pf.diameter_m.map(|d| 0.5 * d).ok_or_else(|| {
                GtmError::invalid(
                    "stress_area",
                    "nominal",
                    format!(
                        "the nominal size of the particles of {} is not known; give it with \
                         `particles.diameter_m` (or choose auto, or an area in mm^2)",
                        pf.path.display()
                    ),
                )
            });
        }
        match self.spec.vessel {
            Vessel::Cylinder { diameter_m, .. } => Ok(0.5 * diameter_m),
            Vessel::Box { .. } => Err(GtmError::invalid(
                "stress_area",
                "nominal",
                "a box specimen has no nominal radius; give the area in mm^2",
            )),
        }
    }

    /// Before a test of `protocol` on the particle file of this job: an automatic stress area
    /// needs a cylinder about z ([`check_round`]). Generated specimens are cylinders.
    fn check_area(&self, protocol: &Protocol, specimen: &Specimen) -> Result<()> {
        let Some(pf) = &self.particles else {
            return Ok(());
        };
        let (field, advice) = if protocol.kind() == TestKind::Triaxial {
            (
                "particles.path",
                "the triaxial test takes sigma1 over the section of the confining cylinder about \
                 z, which needs a cylinder of particles",
            )
        } else if !self.stress_area.is_auto() {
            return Ok(());
        } else {
            (
                "stress_area",
                "give the area (`stress_area` <mm2>), or `stress_area` nominal with \
                 `particles.diameter_m`",
            )
        };
        check_round(&specimen.sim.particles, &pf.path, field, advice)
    }

    /// The specimen of this job ([`specimen_cached`]).
    ///
    /// # Errors
    /// As [`specimen_cached`].
    pub fn specimen(&self, progress: &mut ProgressFn) -> Result<(Specimen, CacheOutcome)> {
        if let Some(pf) = &self.particles {
            let s = particle_file_specimen(&self.rock, pf, &mut |stage, fraction| {
                progress(LabProgress::Genesis { stage, fraction })
            })?;
            progress(LabProgress::SpecimenReady {
                particles: s.sim.particles.len(),
                from_cache: false,
            });
            return Ok((s, CacheOutcome::ParticleFile(pf.path.clone())));
        }
        let (s, c) = specimen_cached(
            &self.rock,
            &self.spec,
            self.cache_dir.as_deref(),
            &mut |stage, fraction| progress(LabProgress::Genesis { stage, fraction }),
        )?;
        progress(LabProgress::SpecimenReady {
            particles: s.sim.particles.len(),
            from_cache: matches!(c, CacheOutcome::Hit(_)),
        });
        Ok((s, c))
    }

    fn record(&self, protocol: Option<Protocol>, sim: Option<&Simulation>) -> RunRecord {
        let mut spec = self.spec;
        let mut key = format!("{:016x}", cache_key(&self.rock, &self.spec));
        if let Some(pf) = &self.particles {
            if let Some(sim) = sim {
                let (d, h) = bounding_cylinder(&sim.particles.pos, &sim.particles.radius);
                spec.vessel = Vessel::Cylinder {
                    diameter_m: pf.diameter_m.unwrap_or(d),
                    height_m: pf.height_m.unwrap_or(h),
                };
            }
            // The particle file's content stands for the specimen (there is no cache entry).
            key = std::fs::read(&pf.path).map_or_else(
                |_| "particles:unreadable".to_string(),
                |b| format!("particles:{:016x}", fnv1a64(&b)),
            );
        }
        RunRecord {
            gtm_version: env!("CARGO_PKG_VERSION").to_string(),
            job: protocol.map_or("specimen", |p| p.name()).to_string(),
            rock_source: self.rock_source.clone(),
            seed: self.spec.seed,
            specimen_cache_key: key,
            specimen: spec,
            particles: self.particles.clone(),
            stress_area: self.stress_area,
            protocol,
            report_options: self.options,
            sim_settings: sim.map(|s| s.settings.clone()),
            threads: self.threads,
            rock: self.rock.clone(),
        }
    }
}

/// Every resolved input of a run (`run.ron`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// gtm version that wrote the run.
    pub gtm_version: String,
    /// `specimen`, `uniaxial`, `triaxial`, `direct_tension`, `brazilian` or `envelope`.
    pub job: String,
    /// Where the rock came from.
    pub rock_source: String,
    /// Seed of the specimen.
    pub seed: u64,
    /// [`gtm_texture::cache_key`] of the specimen, 16 hex digits (`particles:` and the FNV-1a
    /// hash of the file for a particle file).
    pub specimen_cache_key: String,
    /// The specimen spec (for a particle file: its cylinder, nominal or bounding).
    pub specimen: SpecimenSpec,
    /// The particle file tested instead of a generated specimen.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub particles: Option<ParticleFile>,
    /// Stress area of the uniaxial and direct tension tests (left out when automatic).
    #[serde(default, skip_serializing_if = "StressArea::is_auto")]
    pub stress_area: StressArea,
    /// The protocol and its settings (`None` for a specimen job).
    pub protocol: Option<Protocol>,
    /// Analysis choices.
    pub report_options: ReportOptions,
    /// Simulation settings of the test.
    pub sim_settings: Option<SimSettings>,
    /// Worker threads (results do not depend on them).
    pub threads: Option<usize>,
    /// The rock, resolved (SI units).
    pub rock: Rock,
}

/// What a test job produced.
#[derive(Debug, Clone)]
pub struct TestRun {
    /// Its run directory.
    pub dir: PathBuf,
    /// Its report (the content of `summary.json`).
    pub report: TestReport,
    /// Where the specimen came from.
    pub specimen: CacheOutcome,
}

/// Contact-class names indexed by tag.
pub fn class_names(classes: &[ContactClass]) -> Vec<String> {
    let n = classes
        .iter()
        .map(|c| c.tag as usize + 1)
        .max()
        .unwrap_or(0);
    let mut v: Vec<String> = (0..n).map(|t| format!("class_{t}")).collect();
    for c in classes {
        v[c.tag as usize] = c.name.clone();
    }
    v
}

/// Run one test on (a copy of) `sim` and write its run directory `dir` (see the module docs).
/// `class_names` are indexed by class tag; `record` is written as `run.ron` (its
/// `sim_settings` are filled in). This is the core of the test jobs, usable with any bonded
/// specimen (for example one built by hand in a test).
///
/// The test is checkpointed as `checkpointing` says ([`Checkpointing`]; `None`: never) to
/// [`checkpoint_path`]`(dir)`, and resumed from there when asked.
///
/// # Errors
/// Those of the protocol (invalid settings name the field), [`GtmError::InvalidInput`] naming
/// `out_dir` when `dir` exists and is not a run directory, [`GtmError::Io`] naming the path when a
/// file cannot be written, and those of [`Checkpointing::resume`] (a checkpoint written for
/// other inputs names `checkpointing.resume`).
#[allow(clippy::too_many_arguments)]
pub fn run_test_in_dir(
    sim: &Simulation,
    class_names: &[String],
    protocol: &Protocol,
    label: &str,
    record: &RunRecord,
    options: &ReportOptions,
    crack_frames: usize,
    dir: &Path,
    checkpointing: Option<Checkpointing>,
    progress: &mut ProgressFn,
) -> Result<TestReport> {
    let _lock = RunLock::acquire(dir)?;
    gtm_io::fault::point("run-locked", &dir.display().to_string());
    let stage = files::Staging::begin(dir)?;
    let mut record = record.clone();
    record.protocol = Some(*protocol);
    record.sim_settings = Some({
        let mut st = sim.settings.clone();
        st.record_cracks = true;
        st
    });
    let ck_path = checkpoint_path(dir);
    let inputs = checkpoint::inputs_of(&record)?;
    let mut sim = sim.clone();
    sim.settings.record_cracks = true;
    let mut cracks0 = sim.cracks.len();
    let mut initial = sim.particles.pos.clone();
    let mut t_start = sim.time;
    let mut contacts = sim.parallel_bonds().len() + sim.flat_joints().len();
    let mut elapsed_before = 0.0;
    let mut resumed_run = None;
    if let Some(c) = checkpointing {
        if c.resume && ck_path.is_file() {
            let (ck, restored) = checkpoint::read(&ck_path, &inputs)?;
            sim = restored;
            cracks0 = ck.cracks0;
            initial = ck.initial;
            t_start = ck.t_start;
            contacts = ck.contacts;
            elapsed_before = ck.elapsed_s;
            resumed_run = Some(ck.run);
        }
    }
    progress(LabProgress::TestStarted {
        label,
        max_steps: protocol.max_steps(),
    });
    let clock = Instant::now();
    let mut saver = checkpoint::Saver {
        path: ck_path.clone(),
        inputs,
        interval_s: checkpointing.map_or(Real::INFINITY, |c| c.interval_s),
        last: Instant::now(),
        cracks0,
        initial: initial.clone(),
        t_start,
        contacts,
        elapsed_before,
        clock,
    };
    let scale = protocol.kind().sample_value_scale();
    let mut peak = Real::NEG_INFINITY;
    let mut on_sample = |step: u64, value: Real| {
        let v = value / scale;
        peak = peak.max(v);
        progress(LabProgress::Sample {
            step,
            value: v,
            peak,
        });
    };
    // Steps between two looks at the checkpoint clock.
    const CHUNK: u64 = 1000;
    let mut run = match resumed_run {
        Some(run) => run,
        None => protocol.start(&mut sim, record.stress_area)?,
    };
    while !run.advance(&mut sim, CHUNK, &mut on_sample)? {
        saver.maybe_save(&sim, || run.clone())?;
    }
    let outcome = run.finish(&mut sim)?;
    let run_time_s = elapsed_before + clock.elapsed().as_secs_f64();
    progress(LabProgress::Writing { dir });
    let cracks = &sim.cracks[cracks0..];
    let ctx = ReportContext {
        cracks,
        class_names,
        particles: sim.particles.len(),
        contacts,
        run_time_s,
        simulated_time_s: sim.time - t_start,
        dt_s: sim.dt,
    };
    let report = outcome.report(&ctx, options);
    let tmp = stage.path();
    write_json_atomic(&tmp.join("summary.json"), &report)?;
    files::write_history(&tmp.join("history.csv"), &outcome, cracks)?;
    files::write_cracks_csv(&tmp.join("cracks.csv"), cracks, class_names)?;
    files::write_crack_frames(tmp, &outcome, cracks, crack_frames, sim.time)?;
    files::write_particle_frames(tmp, &sim, &initial, t_start, cracks)?;
    plots::test_plots(tmp, &outcome, cracks, &report)?;
    write_ron_atomic(&tmp.join("run.ron"), &record)?;
    stage.commit()?;
    if ck_path.is_file() {
        std::fs::remove_file(&ck_path).map_err(|e| GtmError::Io {
            path: ck_path.display().to_string(),
            message: format!("cannot remove the finished test's checkpoint: {e}"),
        })?;
    }
    Ok(report)
}

fn run_one(
    job: &LabJob,
    protocol: Protocol,
    label: &str,
    dir: &Path,
    progress: &mut ProgressFn,
) -> Result<TestRun> {
    let _lock = RunLock::acquire(dir)?;
    let (specimen, cache) = job.specimen(progress)?;
    job.check_area(&protocol, &specimen)?;
    let names = class_names(&specimen.classes);
    let record = job.record(Some(protocol), Some(&specimen.sim));
    let report = run_test_in_dir(
        &specimen.sim,
        &names,
        &protocol,
        label,
        &record,
        &job.options,
        job.crack_frames,
        dir,
        job.checkpointing,
        progress,
    )?;
    Ok(TestRun {
        dir: dir.to_path_buf(),
        report,
        specimen: cache,
    })
}

/// `gtm ucs`: a uniaxial compression test on the job's specimen, written to `job.out_dir`.
///
/// # Errors
/// As [`run_test_in_dir`] and [`specimen_cached`].
pub fn run_ucs_job(
    job: &LabJob,
    settings: &UniaxialSettings,
    progress: &mut ProgressFn,
) -> Result<TestRun> {
    run_one(
        job,
        Protocol::Uniaxial(*settings),
        "uniaxial",
        &job.out_dir,
        progress,
    )
}

/// `gtm tension`: a direct tension test, written to `job.out_dir`.
///
/// # Errors
/// As [`run_ucs_job`].
pub fn run_tension_job(
    job: &LabJob,
    settings: &TensionSettings,
    progress: &mut ProgressFn,
) -> Result<TestRun> {
    run_one(
        job,
        Protocol::DirectTension(*settings),
        "direct tension",
        &job.out_dir,
        progress,
    )
}

/// `gtm brazilian`: a Brazilian test on the job's disc, written to `job.out_dir`. A generated
/// cylinder has its axis along z, so `disc_axis` is set to [`DiscAxis::Z`] (loaded along x) for a
/// cylinder vessel.
///
/// # Errors
/// As [`run_ucs_job`].
pub fn run_brazilian_job(
    job: &LabJob,
    settings: &BrazilianSettings,
    progress: &mut ProgressFn,
) -> Result<TestRun> {
    if let Some(pf) = &job.particles {
        return Err(GtmError::invalid(
            "particles.path",
            pf.path.display(),
            "the Brazilian test runs on generated discs only (the disc axis and thickness of a \
             particle file are not inferred); test particle files with ucs, triaxial or tension",
        ));
    }
    let mut s = *settings;
    if matches!(job.spec.vessel, gtm_texture::Vessel::Cylinder { .. }) {
        s.disc_axis = DiscAxis::Z;
    }
    run_one(
        job,
        Protocol::Brazilian(s),
        "brazilian",
        &job.out_dir,
        progress,
    )
}

/// Name of the run directory of a triaxial test at `confining_mpa`: `triaxial_10mpa`,
/// `triaxial_2.5mpa`.
pub fn triaxial_dir_name(confining_mpa: f64) -> String {
    format!("triaxial_{}mpa", fmt_mpa(confining_mpa))
}

fn fmt_mpa(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    s.to_string()
}

fn check_confinements(confining_stresses_mpa: &[f64]) -> Result<()> {
    if confining_stresses_mpa.is_empty() {
        return Err(GtmError::invalid(
            "confining_stresses_mpa",
            "(none)",
            "give at least one confining stress, e.g. 5,10,20,40",
        ));
    }
    for &c in confining_stresses_mpa {
        if !(c.is_finite() && c >= 0.0) {
            return Err(GtmError::invalid(
                "confining_stresses_mpa",
                c,
                "confining stresses are MPa, finite and >= 0",
            ));
        }
    }
    Ok(())
}

/// Triaxial tests at each confining stress in `confining_stresses_mpa` \[MPa\] (the other settings from
/// `settings`) on one specimen, each written to `<out_dir>/<triaxial_dir_name>`; their reports
/// are also collected in `<out_dir>/triaxial_set.json`.
///
/// # Errors
/// [`GtmError::InvalidInput`] naming `confining_stresses_mpa` for an empty list or a negative value;
/// otherwise as [`run_ucs_job`].
pub fn run_triaxial_job(
    job: &LabJob,
    settings: &TriaxialSettings,
    confining_stresses_mpa: &[f64],
    progress: &mut ProgressFn,
) -> Result<Vec<TestRun>> {
    check_confinements(confining_stresses_mpa)?;
    if let Some(&c) = confining_stresses_mpa.iter().find(|&&c| c == 0.0) {
        return Err(GtmError::invalid(
            "confining_stresses_mpa",
            c,
            "a triaxial test needs a confining stress above 0; run the uniaxial test (gtm ucs) for 0",
        ));
    }
    let _lock = RunLock::acquire(&job.out_dir)?;
    let (specimen, cache) = job.specimen(progress)?;
    let runs = triaxial_set(
        job,
        &specimen,
        &cache,
        settings,
        confining_stresses_mpa,
        progress,
    )?;
    let reports: Vec<&TestReport> = runs.iter().map(|r| &r.report).collect();
    write_json_atomic(&job.out_dir.join("triaxial_set.json"), &reports)?;
    Ok(runs)
}

fn triaxial_set(
    job: &LabJob,
    specimen: &Specimen,
    cache: &CacheOutcome,
    settings: &TriaxialSettings,
    confining_stresses_mpa: &[f64],
    progress: &mut ProgressFn,
) -> Result<Vec<TestRun>> {
    let names = class_names(&specimen.classes);
    let mut runs = Vec::new();
    for &c in confining_stresses_mpa {
        let p = Protocol::Triaxial(TriaxialSettings {
            confining_stress_pa: c * 1e6,
            ..*settings
        });
        job.check_area(&p, specimen)?;
        let dir = job.out_dir.join(triaxial_dir_name(c));
        let record = job.record(Some(p), Some(&specimen.sim));
        let label = format!("triaxial {} MPa", fmt_mpa(c));
        let report = run_test_in_dir(
            &specimen.sim,
            &names,
            &p,
            &label,
            &record,
            &job.options,
            job.crack_frames,
            &dir,
            job.checkpointing,
            progress,
        )?;
        runs.push(TestRun {
            dir,
            report,
            specimen: cache.clone(),
        });
    }
    Ok(runs)
}

/// What an envelope job produced.
#[derive(Debug, Clone)]
pub struct EnvelopeRun {
    /// The uniaxial test and the triaxial tests, in that order.
    pub runs: Vec<TestRun>,
    /// The fits.
    pub envelope: EnvelopeReport,
}

/// `gtm envelope`: a uniaxial test (`<out_dir>/ucs`) and triaxial tests at `confining_stresses_mpa`
/// (`<out_dir>/triaxial_<σ3>mpa`) on one specimen, then Hoek-Brown fits of the peak, crack-damage
/// and crack-initiation stresses (s = 1, s free with σc = the uniaxial peak) and a linear fit
/// ([`EnvelopeReport::fit`]), written to `<out_dir>/envelope.json` and `<out_dir>/envelope.png`.
/// A σ3 of 0 in the list is skipped (the uniaxial test is that point).
///
/// # Errors
/// As [`run_triaxial_job`].
pub fn run_envelope_job(
    job: &LabJob,
    uniaxial: &UniaxialSettings,
    triaxial: &TriaxialSettings,
    confining_stresses_mpa: &[f64],
    progress: &mut ProgressFn,
) -> Result<EnvelopeRun> {
    check_confinements(confining_stresses_mpa)?;
    let confined: Vec<f64> = confining_stresses_mpa
        .iter()
        .copied()
        .filter(|&c| c > 0.0)
        .collect();
    let _lock = RunLock::acquire(&job.out_dir)?;
    let (specimen, cache) = job.specimen(progress)?;
    let names = class_names(&specimen.classes);
    // The triaxial tests need a cylinder of particles whatever the stress area; checked first so
    // that a particle file that is not one is refused before the uniaxial test, with the
    // triaxial test's reason (the envelope job has no stress-area choice to offer).
    if !confined.is_empty() {
        job.check_area(&Protocol::Triaxial(*triaxial), &specimen)?;
    }
    let p = Protocol::Uniaxial(*uniaxial);
    job.check_area(&p, &specimen)?;
    let dir = job.out_dir.join("ucs");
    let record = job.record(Some(p), Some(&specimen.sim));
    let report = run_test_in_dir(
        &specimen.sim,
        &names,
        &p,
        "uniaxial",
        &record,
        &job.options,
        job.crack_frames,
        &dir,
        job.checkpointing,
        progress,
    )?;
    let mut runs = vec![TestRun {
        dir,
        report,
        specimen: cache.clone(),
    }];
    runs.extend(triaxial_set(
        job, &specimen, &cache, triaxial, &confined, progress,
    )?);
    let points: Vec<EnvelopePoint> = runs.iter().map(|r| EnvelopePoint::of(&r.report)).collect();
    let envelope = EnvelopeReport::fit(&points);
    write_json_atomic(&job.out_dir.join("envelope.json"), &envelope)?;
    plots::envelope_plot(&job.out_dir.join("envelope.png"), &envelope)?;
    let mut record = job.record(Some(p), Some(&specimen.sim));
    record.job = "envelope".to_string();
    #[derive(Serialize)]
    struct EnvelopeInputs<'a> {
        run: &'a RunRecord,
        triaxial: &'a TriaxialSettings,
        confining_mpa: &'a [f64],
    }
    write_ron_atomic(
        &job.out_dir.join("run.ron"),
        &EnvelopeInputs {
            run: &record,
            triaxial,
            confining_mpa: &confined,
        },
    )?;
    Ok(EnvelopeRun { runs, envelope })
}

/// What a specimen job produced.
#[derive(Debug, Clone)]
pub struct SpecimenRun {
    /// The specimen directory.
    pub dir: PathBuf,
    /// The statistics (the content of `specimen_stats.json`).
    pub stats: SpecimenStats,
    /// Bonded contacts (parallel bonds, flat joints).
    pub bonds: (usize, usize),
    /// Where the specimen came from.
    pub specimen: CacheOutcome,
}

/// `gtm specimen`: generate (or load) the job's specimen and write its directory
/// `job.out_dir` (statistics, VTU of particles and contacts, cross-section PNG, `run.ron`).
///
/// # Errors
/// As [`specimen_cached`]; [`GtmError::Io`] naming the path when a file cannot be written.
pub fn run_specimen_job(job: &LabJob, progress: &mut ProgressFn) -> Result<SpecimenRun> {
    let _lock = RunLock::acquire(&job.out_dir)?;
    let stage = files::Staging::begin(&job.out_dir)?;
    let (specimen, cache) = job.specimen(progress)?;
    progress(LabProgress::Writing { dir: &job.out_dir });
    let tmp = stage.path();
    let bonds = (
        specimen.sim.parallel_bonds().len(),
        specimen.sim.flat_joints().len(),
    );
    #[derive(Serialize)]
    struct StatsFile<'a> {
        specimen_cache_key: String,
        parallel_bonds: usize,
        flat_joints: usize,
        #[serde(flatten)]
        stats: &'a SpecimenStats,
    }
    write_json_atomic(
        &tmp.join("specimen_stats.json"),
        &StatsFile {
            specimen_cache_key: format!("{:016x}", cache_key(&job.rock, &job.spec)),
            parallel_bonds: bonds.0,
            flat_joints: bonds.1,
            stats: &specimen.stats,
        },
    )?;
    files::write_specimen_vtu(tmp, &specimen.sim)?;
    // The particles of a particle file are all one mineral of the rock, stored as mineral 0 of
    // the single-mineral rock they were bonded with: colour and name them as that mineral.
    let shown = match &job.particles {
        Some(pf) => job.rock.single_mineral(pf.mineral)?,
        None => job.rock.clone(),
    };
    plots::cross_section(&tmp.join("cross_section.png"), &specimen.sim, &shown)?;
    if !specimen.stats.grains.is_empty() {
        plots::grain_size_histogram(&tmp.join("grain_sizes.png"), &specimen.stats)?;
    }
    write_ron_atomic(&tmp.join("run.ron"), &job.record(None, Some(&specimen.sim)))?;
    stage.commit()?;
    Ok(SpecimenRun {
        dir: job.out_dir.clone(),
        stats: specimen.stats,
        bonds,
        specimen: cache,
    })
}
