//! The lab subcommands (`gtm specimen`, `ucs`, `triaxial`, `tension`, `brazilian`, `envelope`):
//! their arguments, progress bars and printed tables. The jobs themselves are in
//! `gtm_jobs::lab`.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, Result};
use clap::{Args, ValueEnum};
use gtm_jobs::lab::{
    checkpoint_path, mineral_index, run_brazilian_job, run_envelope_job, run_specimen_job,
    run_tension_job, run_triaxial_job, run_ucs_job, Checkpointing, EnvelopeRun, LabJob,
    LabProgress, ParticleFile, SpecimenRun, TestRun,
};
use gtm_jobs::SpecimenSize;
use gtm_lab::{
    BrazilianSettings, Confinement, EnvelopeFits, StressArea, TensionSettings, TestReport,
    TriaxialSettings, UniaxialSettings,
};
use gtm_texture::rock::LAC_DU_BONNET_RON;
use gtm_texture::{Rock, SpecimenSpec, Vessel};
use indicatif::{ProgressBar, ProgressStyle};

/// The default rock file; the built-in copy is used when it is not found.
pub const DEFAULT_ROCK: &str = "data/rocks/lac_du_bonnet.ron";

/// The specimen size presets of the lab commands (`--size`): those of [`SpecimenSize`] that
/// have a Brazilian disc (the studies' tiny cylinder has none).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SizeArg {
    /// Cylinder 10 x 20 mm (Brazilian disc 12 x 6 mm): a few minutes on 2 cores.
    Small,
    /// Cylinder 25 x 50 mm as in Zhao et al. 2021 (Brazilian disc 25 x 12.5 mm).
    Paper,
}

impl From<SizeArg> for SpecimenSize {
    fn from(s: SizeArg) -> Self {
        match s {
            SizeArg::Small => SpecimenSize::Small,
            SizeArg::Paper => SpecimenSize::Paper,
        }
    }
}

/// How a triaxial test confines the specimen (`--confinement`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ValueEnum)]
pub enum ConfinementArg {
    /// A rigid, frictionless cylindrical wall, a stress servo at σ3 (PFC practice); lateral
    /// strain from its radius.
    #[default]
    Wall,
    /// A flexible membrane: σ3 as a uniform traction on the outermost particles, as a laboratory
    /// jacket; lateral strain from the strain gauge at mid-height.
    Membrane,
}

impl From<ConfinementArg> for Confinement {
    fn from(c: ConfinementArg) -> Self {
        match c {
            ConfinementArg::Wall => Confinement::Wall,
            ConfinementArg::Membrane => Confinement::Membrane,
        }
    }
}

/// Specimen shapes of `gtm specimen`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Shape {
    /// Circular cylinder about z (diameter x height).
    Cylinder,
    /// Brazilian disc: a short cylinder about z (diameter x thickness = --height-mm).
    Disc,
    /// Box: --diameter-mm in x and y, --height-mm in z.
    Box,
}

fn positive(s: &str) -> std::result::Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("must be a positive number (got {s})"))
    }
}

fn non_negative(s: &str) -> std::result::Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() && v >= 0.0 {
        Ok(v)
    } else {
        Err(format!("must be a number >= 0 (got {s})"))
    }
}

/// Parser of a positive number argument (for clap).
pub fn positive_arg(s: &str) -> std::result::Result<f64, String> {
    positive(s)
}

/// Parser of a non-negative number argument (for clap).
pub fn non_negative_arg(s: &str) -> std::result::Result<f64, String> {
    non_negative(s)
}

fn angle(s: &str) -> std::result::Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a number"))?;
    if v.is_finite() {
        Ok(v)
    } else {
        Err(format!("must be a finite angle in degrees (got {s})"))
    }
}

fn threads(s: &str) -> std::result::Result<usize, String> {
    match s.trim().parse::<usize>() {
        Ok(n) if n >= 1 => Ok(n),
        _ => Err(format!("must be a whole number of threads >= 1 (got {s})")),
    }
}

/// Options of every lab subcommand: the rock, the specimen and where results go.
#[derive(Debug, Clone, Args)]
pub struct Common {
    /// Rock file (RON) [default: data/rocks/lac_du_bonnet.ron, or the built-in copy of it]
    #[arg(long, value_name = "FILE")]
    pub rock: Option<PathBuf>,
    /// Specimen size preset
    #[arg(long, value_enum, default_value_t = SizeArg::Small)]
    pub size: SizeArg,
    /// Specimen diameter in mm (overrides --size)
    #[arg(long, value_name = "MM", value_parser = positive, allow_hyphen_values = true)]
    pub diameter_mm: Option<f64>,
    /// Specimen height in mm (disc: thickness; overrides --size)
    #[arg(long, value_name = "MM", value_parser = positive, allow_hyphen_values = true)]
    pub height_mm: Option<f64>,
    /// Grain aspect ratio for every mineral (overrides the rock file)
    #[arg(long, value_name = "AR", value_parser = positive, allow_hyphen_values = true)]
    pub aspect_ratio: Option<f64>,
    /// Grain dip angle in degrees for every mineral (overrides the rock file)
    #[arg(long, value_name = "DEG", value_parser = angle, allow_hyphen_values = true)]
    pub dip_deg: Option<f64>,
    /// Grain dip direction in degrees for every mineral (overrides the rock file)
    #[arg(long, value_name = "DEG", value_parser = angle, allow_hyphen_values = true)]
    pub dip_direction_deg: Option<f64>,
    /// Seed of the specimen (packing and texture)
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Number of worker threads (default: one per core); results do not depend on it
    #[arg(long, value_name = "N", value_parser = threads)]
    pub threads: Option<usize>,
    /// Output directory [default: runs/<command>]
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Specimen cache directory
    #[arg(long, value_name = "DIR", default_value = "runs/cache")]
    pub cache: PathBuf,
    /// Generate the specimen even if it is cached, and do not cache it
    #[arg(long)]
    pub no_cache: bool,
    /// Test the particles of this CSV file (x,y,z,r in metres, from any DEM code) instead of a generated specimen: every touching contact becomes a flat joint of --mineral (docs/bonded-packings.md); --diameter-mm and --height-mm then give its nominal size
    #[arg(long, value_name = "FILE", conflicts_with_all = ["size", "aspect_ratio", "dip_deg", "dip_direction_deg", "seed", "no_cache"])]
    pub particles: Option<PathBuf>,
    /// With --particles: the mineral of the rock file the particles and their bonds are made of (name, abbreviation or 0-based index; not needed for a rock of one mineral)
    #[arg(long, value_name = "MINERAL", requires = "particles")]
    pub mineral: Option<String>,
}

/// The stress area of `gtm ucs` and `gtm tension` (`--stress-area`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum StressAreaArg {
    /// `auto`: π max(ρ + r)² of the particles (the default).
    Auto,
    /// `nominal`: the section of the nominal cylinder.
    Nominal,
    /// An area in mm².
    Mm2(f64),
}

/// Parser of `--stress-area auto|nominal|<mm2>` (for clap).
pub fn stress_area_arg(s: &str) -> std::result::Result<StressAreaArg, String> {
    match s.trim().to_ascii_lowercase().as_str() {
        "auto" => Ok(StressAreaArg::Auto),
        "nominal" => Ok(StressAreaArg::Nominal),
        t => match t.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(StressAreaArg::Mm2(v)),
            _ => Err(format!(
                "expected auto, nominal or an area in mm^2 > 0 (got {s})"
            )),
        },
    }
}

impl StressAreaArg {
    /// Put the stress area into a job: `nominal` takes the job's nominal radius
    /// ([`LabJob::nominal_radius`]).
    fn configure(self, job: &mut LabJob) -> Result<()> {
        job.stress_area = match self {
            StressAreaArg::Auto => StressArea::Auto,
            StressAreaArg::Nominal => StressArea::Nominal {
                radius_m: job.nominal_radius()?,
            },
            StressAreaArg::Mm2(a) => StressArea::Fixed { area_m2: a * 1e-6 },
        };
        Ok(())
    }
}

/// Loading options of the test subcommands.
#[derive(Debug, Clone, Args)]
pub struct Loading {
    /// Speed of each platen (grip, in direct tension) once the ramp is over, in m/s
    #[arg(long, value_name = "M_PER_S", value_parser = positive, allow_hyphen_values = true)]
    pub platen_speed_m_s: Option<f64>,
    /// Step budget of the loading stage
    #[arg(long, value_name = "N")]
    pub max_steps: Option<u64>,
    /// Steps between two samples of the curves
    #[arg(long, value_name = "N")]
    pub sample_interval: Option<u64>,
    /// Crack-disc VTU frames along the run (the last one holds every crack)
    #[arg(long, value_name = "N", default_value_t = 10)]
    pub crack_frames: usize,
    /// Wall time between two checkpoints of a test, written to <run dir>.checkpoint.bin beside each run directory and removed when the test is done; 0 turns them off
    #[arg(long, value_name = "S", default_value_t = 600.0, value_parser = non_negative_arg, allow_hyphen_values = true)]
    pub checkpoint_interval_s: f64,
    /// Go on from the checkpoint of a test that was stopped (the inputs must be the same), with the result of an uninterrupted run
    #[arg(long)]
    pub resume: bool,
}

impl Common {
    fn rock(&self) -> Result<(Rock, String)> {
        let path = match &self.rock {
            Some(p) => p.clone(),
            None if Path::new(DEFAULT_ROCK).is_file() => PathBuf::from(DEFAULT_ROCK),
            None => {
                let r = Rock::from_ron_str(LAC_DU_BONNET_RON, "builtin:lac_du_bonnet.ron")?;
                return Ok((r, "builtin:lac_du_bonnet.ron".to_string()));
            }
        };
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("--rock {}: cannot read the rock file", path.display()))?;
        let name = path.display().to_string();
        let r = Rock::from_ron_str(&text, &name).with_context(|| format!("--rock {name}"))?;
        Ok((r, name))
    }

    /// The vessel of `shape` with the size preset and the overrides.
    fn vessel(&self, shape: Shape) -> Vessel {
        let size = SpecimenSize::from(self.size);
        let (d, h) = match shape {
            Shape::Disc => size
                .disc_dimensions_m()
                .unwrap_or_else(|| size.dimensions_m()),
            _ => size.dimensions_m(),
        };
        let d = self.diameter_mm.map_or(d, |v| v * 1e-3);
        let h = self.height_mm.map_or(h, |v| v * 1e-3);
        match shape {
            Shape::Box => Vessel::Box { size_m: [d, d, h] },
            _ => Vessel::Cylinder {
                diameter_m: d,
                height_m: h,
            },
        }
    }

    /// The job: rock, specimen spec, directories.
    pub fn job(&self, shape: Shape, command: &str) -> Result<LabJob> {
        let (rock, source) = self.rock()?;
        let mut spec = SpecimenSpec::new(self.vessel(shape), self.seed);
        spec.aspect_ratio = self.aspect_ratio;
        spec.dip_angle_rad = self.dip_deg.map(f64::to_radians);
        spec.dip_direction_rad = self.dip_direction_deg.map(f64::to_radians);
        let out = self
            .out
            .clone()
            .unwrap_or_else(|| Path::new("runs").join(command));
        if let Some(path) = &self.particles {
            let mineral = mineral_index(&rock, self.mineral.as_deref())?;
            let mut job = LabJob::new(rock, source, spec, &out);
            job.particles = Some(ParticleFile {
                path: path.clone(),
                mineral,
                diameter_m: self.diameter_mm.map(|d| d * 1e-3),
                height_m: self.height_mm.map(|h| h * 1e-3),
            });
            job.cache_dir = None;
            job.threads = self.threads;
            return Ok(job);
        }
        if let Some((_, m)) = gtm_texture::oversized_seeds(&rock, &spec.vessel) {
            let (d, h) = match spec.vessel {
                Vessel::Cylinder {
                    diameter_m,
                    height_m,
                } => (diameter_m, height_m),
                Vessel::Box { size_m } => (size_m[0], size_m[2]),
            };
            let (flag, v) = if h < d {
                ("--height-mm", h)
            } else {
                ("--diameter-mm", d)
            };
            anyhow::bail!(
                "invalid value '{}' for '{flag}': the {} grain seeds of {} reach {} mm and must fit in the specimen; give at least {} mm",
                v * 1e3,
                m.name,
                rock.name,
                m.seed_diameter_max * 1e3,
                m.seed_diameter_max * 1e3
            );
        }
        let mut job = LabJob::new(rock, source, spec, &out);
        job.cache_dir = (!self.no_cache).then(|| self.cache.clone());
        job.threads = self.threads;
        Ok(job)
    }
}

/// Set up the global thread pool.
pub fn set_threads(n: Option<usize>) -> Result<()> {
    if let Some(n) = n {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .context("cannot start the thread pool")?;
    }
    Ok(())
}

/// A spinner that follows a lab job's progress on stderr (hidden when stderr is not a terminal).
struct Progress {
    bar: ProgressBar,
    label: String,
    unit: &'static str,
}

impl Progress {
    fn new() -> Self {
        let bar = ProgressBar::new_spinner().with_style(
            ProgressStyle::with_template("{spinner} {elapsed_precise} {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        bar.enable_steady_tick(Duration::from_millis(200));
        Progress {
            bar,
            label: String::new(),
            unit: "MPa",
        }
    }

    fn update(&mut self, p: LabProgress) {
        match p {
            LabProgress::Genesis { stage, fraction } => self.bar.set_message(format!(
                "generating the specimen: {stage} ({:.0} %)",
                100.0 * fraction
            )),
            LabProgress::SpecimenReady {
                particles,
                from_cache,
            } => {
                let line = format!(
                    "specimen: {particles} particles{}",
                    if from_cache { " (from the cache)" } else { "" }
                );
                self.bar.suspend(|| eprintln!("{line}"));
            }
            LabProgress::TestStarted { label, .. } => {
                self.label = label.to_string();
                self.unit = if label.starts_with("brazilian") {
                    "kN"
                } else {
                    "MPa"
                };
                self.bar.set_message(format!("{label}: starting"));
            }
            LabProgress::Sample { step, value, peak } => self.bar.set_message(format!(
                "{}: step {step}, {value:.2} {u} (peak {peak:.2} {u})",
                self.label,
                u = self.unit
            )),
            LabProgress::Writing { dir } => {
                self.bar
                    .set_message(format!("{}: writing {}", self.label, dir.display()))
            }
        }
    }

    fn finish(self) {
        self.bar.finish_and_clear();
    }
}

fn with_progress<T>(
    f: impl FnOnce(&mut dyn FnMut(LabProgress)) -> gtm_core::Result<T>,
) -> Result<T> {
    let mut p = Progress::new();
    let r = f(&mut |e| p.update(e));
    p.finish();
    Ok(r?)
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("-".to_string(), |x| format!("{x:.digits$}"))
}

fn vessel_text(v: &Vessel) -> String {
    match *v {
        Vessel::Cylinder {
            diameter_m,
            height_m,
        } => format!("cylinder {} x {} mm", diameter_m * 1e3, height_m * 1e3),
        Vessel::Box { size_m } => format!(
            "box {} x {} x {} mm",
            size_m[0] * 1e3,
            size_m[1] * 1e3,
            size_m[2] * 1e3
        ),
    }
}

fn header(job: &LabJob, what: &str) {
    if let Some(pf) = &job.particles {
        let m = &job.rock.minerals[pf.mineral];
        println!(
            "{what}: the particles of {} bonded as {} of {} ({})",
            pf.path.display(),
            m.name,
            job.rock.name,
            job.rock_source
        );
        return;
    }
    println!(
        "{what}: {} ({}), {}, seed {}",
        job.rock.name,
        job.rock_source,
        vessel_text(&job.spec.vessel),
        job.spec.seed
    );
}

/// Print one test's report as a table.
fn print_report(r: &TestReport) {
    let row = |k: &str, v: String| println!("  {k:<22} {v}");
    row(
        "specimen",
        format!("{} particles, {} bonded contacts", r.particles, r.contacts),
    );
    if let (Some(a), Some(rule)) = (r.stress_area_mm2, &r.stress_area) {
        row("stress area", format!("{a:.4} mm^2 ({rule})"));
    }
    if r.confining_stress_mpa > 0.0 {
        row(
            "confining stress",
            format!("{:.2} MPa", r.confining_stress_mpa),
        );
    }
    match r.tensile_strength_mpa {
        Some(ts) => {
            row("tensile strength", format!("{ts:.3} MPa"));
            if let Some(f) = r.peak_force_kn {
                row("peak force", format!("{f:.4} kN"));
            }
        }
        None => {
            row(
                "peak stress",
                format!(
                    "{:.2} MPa (axial strain {} %)",
                    r.peak_stress_mpa,
                    opt(r.axial_strain_at_peak.map(|e| 100.0 * e), 4)
                ),
            );
            row(
                "Young's modulus",
                format!(
                    "{} GPa tangent at 50 %, {} GPa secant",
                    opt(r.young_modulus_gpa, 2),
                    opt(r.young_modulus_secant_gpa, 2)
                ),
            );
            row("Poisson's ratio", opt(r.poisson_ratio, 3));
            row(
                "  strain gauges",
                format!(
                    "E {} GPa tangent at 50 %, nu {}",
                    opt(r.young_modulus_gauge_gpa, 2),
                    opt(r.poisson_ratio_gauge, 3)
                ),
            );
            row(
                "crack initiation",
                format!(
                    "{} MPa ({})",
                    opt(r.crack_initiation_stress_mpa, 2),
                    r.crack_initiation_method.as_deref().unwrap_or("none")
                ),
            );
            for t in &r.crack_initiation {
                row(
                    &format!("  {}", t.method),
                    format!("{} MPa", opt(t.stress_mpa, 2)),
                );
            }
            row(
                "crack damage",
                format!(
                    "{} MPa ({})",
                    opt(r.crack_damage_stress_mpa, 2),
                    r.crack_damage_method.as_deref().unwrap_or("none")
                ),
            );
        }
    }
    let c = &r.cracks;
    row(
        "cracks",
        format!(
            "{} = intra-grain {} tensile + {} shear, grain-boundary {} tensile + {} shear",
            c.total,
            c.intra_grain_tensile,
            c.intra_grain_shear,
            c.grain_boundary_tensile,
            c.grain_boundary_shear
        ),
    );
    let classes: Vec<String> = c
        .by_class
        .iter()
        .map(|k| format!("{} {}", k.name, k.total))
        .collect();
    if !classes.is_empty() {
        row("  per class", classes.join(", "));
    }
    row(
        "steps",
        format!(
            "{} ({}), {:.4e} s simulated, {:.1} s wall time",
            r.steps, r.stop_reason, r.simulated_time_s, r.run_time_s
        ),
    );
    row(
        "quasi-static ratio",
        format!(
            "before the peak (from 10 % of it) mean {:.3e}, max {:.3e}; over the run max {:.3e} (limit on the pre-peak mean {:.0e})",
            r.quasi_static_ratio_mean_pre_peak.unwrap_or(f64::NAN),
            r.quasi_static_ratio_max_pre_peak.unwrap_or(f64::NAN),
            r.quasi_static_ratio_max,
            r.quasi_static_limit
        ),
    );
    for w in &r.warnings {
        println!("  warning: {}", crate::flags::with_flags(w));
    }
}

fn print_run(run: &TestRun) {
    print_report(&run.report);
    println!("  specimen {}", run.specimen.describe());
    println!("wrote {}", run.dir.display());
}

fn print_set(runs: &[TestRun]) {
    println!(
        "  {:>8} {:>9} {:>9} {:>7} {:>6} {:>9} {:>9} {:>7} {:>8} {:>8}",
        "s3 MPa",
        "s1pk MPa",
        "q MPa",
        "E GPa",
        "nu",
        "ci MPa",
        "cd MPa",
        "cracks",
        "steps",
        "time s"
    );
    for r in runs.iter().map(|r| &r.report) {
        println!(
            "  {:>8.2} {:>9.2} {:>9} {:>7} {:>6} {:>9} {:>9} {:>7} {:>8} {:>8.1}",
            r.confining_stress_mpa,
            r.peak_stress_mpa,
            opt(r.peak_deviatoric_stress_mpa, 2),
            opt(r.young_modulus_gpa, 2),
            opt(r.poisson_ratio, 3),
            opt(r.crack_initiation_stress_mpa, 2),
            opt(r.crack_damage_stress_mpa, 2),
            r.cracks.total,
            r.steps,
            r.run_time_s
        );
    }
    for run in runs {
        for w in &run.report.warnings {
            println!(
                "  warning (s3 = {} MPa): {}",
                run.report.confining_stress_mpa,
                crate::flags::with_flags(w)
            );
        }
    }
}

fn doubts(w: &[String]) -> String {
    if w.is_empty() {
        String::new()
    } else {
        format!(" ({})", w.join("; "))
    }
}

fn print_fits(name: &str, f: &EnvelopeFits) {
    if let Some(h) = &f.hoek_brown_s_fixed {
        println!(
            "  {name:<17} Hoek-Brown s = 1:  sigma_c {:.2} MPa, m {:.3}, R^2 {:.4}{}",
            h.sigma_c_mpa,
            h.m,
            h.r_squared,
            doubts(&h.warnings)
        );
    }
    if let Some(h) = &f.hoek_brown_s_free {
        println!(
            "  {name:<17} Hoek-Brown s free: sigma_c {:.2} MPa, m {:.3}, s {:.4}, R^2 {:.4}{}",
            h.sigma_c_mpa,
            h.m,
            h.s,
            h.r_squared,
            doubts(&h.warnings)
        );
    }
    if let Some(l) = &f.linear {
        println!(
            "  {name:<17} linear: {:.2} MPa + {:.3} sigma3, R^2 {:.4}",
            l.intercept_mpa, l.slope, l.r_squared
        );
    }
    for w in &f.warnings {
        println!("  {name:<17} {w}");
    }
}

impl Loading {
    /// Put the output and checkpoint options into a job.
    fn configure(&self, job: &mut LabJob) {
        job.crack_frames = self.crack_frames;
        job.checkpointing =
            (self.checkpoint_interval_s > 0.0 || self.resume).then_some(Checkpointing {
                interval_s: if self.checkpoint_interval_s > 0.0 {
                    self.checkpoint_interval_s
                } else {
                    f64::INFINITY
                },
                resume: self.resume,
            });
        let ck = checkpoint_path(&job.out_dir);
        if !self.resume && ck.is_file() {
            eprintln!(
                "note: {} holds the checkpoint of a stopped run; this run starts again (--resume goes on from it)",
                ck.display()
            );
        }
    }

    /// Put the loading options that were given into a protocol's settings: the platen (or
    /// grip) speed, the step budget and the sample interval.
    fn apply(&self, speed_m_s: &mut f64, max_steps: &mut u64, sample_interval_steps: &mut u64) {
        if let Some(v) = self.platen_speed_m_s {
            *speed_m_s = v;
        }
        if let Some(v) = self.max_steps {
            *max_steps = v;
        }
        if let Some(v) = self.sample_interval {
            *sample_interval_steps = v;
        }
    }
}

fn uniaxial_settings(l: &Loading) -> UniaxialSettings {
    let mut s = UniaxialSettings::default();
    l.apply(
        &mut s.platen_speed_m_s,
        &mut s.max_steps,
        &mut s.sample_interval_steps,
    );
    s
}

fn triaxial_settings(l: &Loading, confinement: ConfinementArg) -> TriaxialSettings {
    let mut s = TriaxialSettings {
        confinement: confinement.into(),
        ..Default::default()
    };
    l.apply(
        &mut s.platen_speed_m_s,
        &mut s.max_steps,
        &mut s.sample_interval_steps,
    );
    s
}

/// `gtm specimen`.
pub fn specimen(c: &Common, shape: Shape) -> Result<()> {
    set_threads(c.threads)?;
    let job = c.job(shape, "specimen")?;
    header(&job, "specimen");
    let run: SpecimenRun = with_progress(|p| run_specimen_job(&job, p))?;
    let s = &run.stats;
    let row = |k: &str, v: String| println!("  {k:<22} {v}");
    row(
        "particles",
        format!(
            "{} ({} parallel bonds, {} flat joints, coordination {:.2})",
            s.particles, run.bonds.0, run.bonds.1, s.coordination_number
        ),
    );
    row(
        "porosity",
        match (s.interior_porosity, s.interior_sphere_radius_m) {
            (Some(n), Some(r)) => format!(
                "{:.4} (vessel), {:.4} inside a {:.1} mm measurement sphere",
                s.porosity,
                n,
                2e3 * r
            ),
            _ => format!("{:.4} (vessel)", s.porosity),
        },
    );
    if !s.neighbours.is_empty() {
        row(
            "neighbours",
            s.neighbours
                .iter()
                .map(|c| format!("{:.2} at gap <= {} R", c.mean_neighbours, c.gap_ratio))
                .collect::<Vec<_>>()
                .join(", "),
        );
    }
    row(
        "isotropic stress",
        format!(
            "{:.4} MPa (target {:.4} MPa), converged: {}",
            s.isotropic_stress_pa / 1e6,
            s.target_stress_pa / 1e6,
            s.genesis_converged
        ),
    );
    row(
        "floaters",
        format!(
            "{} enlarged, {} removed, {} left",
            s.floaters_enlarged, s.floaters_removed, s.floaters_left
        ),
    );
    println!(
        "  {:<18} {:>8} {:>8} {:>7} {:>9} {:>6} {:>15} {:>21}",
        "mineral",
        "target %",
        "actual %",
        "grains",
        "particles",
        "AR",
        "seed D mm",
        "grain D mm mean (sd)"
    );
    for m in &s.minerals {
        println!(
            "  {:<18} {:>8.1} {:>8.1} {:>7} {:>9} {:>6.2} {:>15} {:>21}",
            m.name,
            m.target_percent,
            m.achieved_percent,
            m.grains,
            m.particles,
            m.mean_aspect_ratio,
            format!(
                "{:.1}-{:.1}",
                1e3 * m.seed_diameter_min_m,
                1e3 * m.seed_diameter_max_m
            ),
            format!(
                "{:.2} ({:.2})",
                1e3 * m.grain_diameter_mean_m,
                1e3 * m.grain_diameter_std_m
            )
        );
    }
    row(
        "grain boundaries",
        format!("{:.1} % of the bonded contacts", s.inter_grain_percent),
    );
    row(
        "seed packing",
        format!(
            "{}, scale {:.3}",
            s.seed_packing.describe(),
            s.seed_packing_scale
        ),
    );
    row(
        "time",
        format!(
            "genesis {:.1} s, texture {:.1} s",
            s.genesis_time_s, s.texture_time_s
        ),
    );
    println!("  specimen {}", run.specimen.describe());
    println!("wrote {}", run.dir.display());
    Ok(())
}

/// `gtm ucs`.
pub fn ucs(c: &Common, l: &Loading, area: StressAreaArg) -> Result<()> {
    set_threads(c.threads)?;
    let mut job = c.job(Shape::Cylinder, "ucs")?;
    area.configure(&mut job)?;
    l.configure(&mut job);
    header(&job, "uniaxial compression");
    let s = uniaxial_settings(l);
    let run = with_progress(|p| run_ucs_job(&job, &s, p))?;
    print_run(&run);
    Ok(())
}

/// `gtm tension`.
pub fn tension(c: &Common, l: &Loading, grip_mm: Option<f64>, area: StressAreaArg) -> Result<()> {
    set_threads(c.threads)?;
    let mut job = c.job(Shape::Cylinder, "tension")?;
    area.configure(&mut job)?;
    l.configure(&mut job);
    header(&job, "direct tension");
    let mut s = TensionSettings::default();
    l.apply(
        &mut s.grip_speed_m_s,
        &mut s.max_steps,
        &mut s.sample_interval_steps,
    );
    if let Some(g) = grip_mm {
        s.grip_thickness_m = g * 1e-3;
    }
    let run = with_progress(|p| run_tension_job(&job, &s, p))?;
    print_run(&run);
    Ok(())
}

/// `gtm brazilian`.
pub fn brazilian(c: &Common, l: &Loading) -> Result<()> {
    set_threads(c.threads)?;
    let mut job = c.job(Shape::Disc, "brazilian")?;
    l.configure(&mut job);
    header(&job, "Brazilian disc (disc axis z, loaded along x)");
    let mut s = BrazilianSettings::default();
    l.apply(
        &mut s.platen_speed_m_s,
        &mut s.max_steps,
        &mut s.sample_interval_steps,
    );
    let run = with_progress(|p| run_brazilian_job(&job, &s, p))?;
    print_run(&run);
    Ok(())
}

/// `gtm triaxial`.
pub fn triaxial(
    c: &Common,
    l: &Loading,
    confining_mpa: &[f64],
    confinement: ConfinementArg,
) -> Result<()> {
    set_threads(c.threads)?;
    let mut job = c.job(Shape::Cylinder, "triaxial")?;
    l.configure(&mut job);
    header(&job, "triaxial compression");
    let s = triaxial_settings(l, confinement);
    let runs = with_progress(|p| run_triaxial_job(&job, &s, confining_mpa, p))?;
    print_set(&runs);
    if let Some(r) = runs.first() {
        println!("  specimen {}", r.specimen.describe());
    }
    println!("wrote {}", job.out_dir.display());
    Ok(())
}

/// `gtm envelope`.
pub fn envelope(
    c: &Common,
    l: &Loading,
    confining_mpa: &[f64],
    confinement: ConfinementArg,
) -> Result<()> {
    set_threads(c.threads)?;
    let mut job = c.job(Shape::Cylinder, "envelope")?;
    l.configure(&mut job);
    header(&job, "strength envelope (uniaxial + triaxial)");
    let (u, t) = (uniaxial_settings(l), triaxial_settings(l, confinement));
    let run: EnvelopeRun = with_progress(|p| run_envelope_job(&job, &u, &t, confining_mpa, p))?;
    print_set(&run.runs);
    let e = &run.envelope;
    print_fits("peak", &e.peak);
    print_fits("crack damage", &e.crack_damage);
    print_fits("crack initiation", &e.crack_initiation);
    if let Some(r) = run.runs.first() {
        println!("  specimen {}", r.specimen.describe());
    }
    println!("wrote {}", job.out_dir.display());
    Ok(())
}
