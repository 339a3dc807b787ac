//! Brazilian (diametral compression) protocol (docs/physics.md §5) over a [`Simulation`].
//!
//! A disc lies between two frictionless platens that approach with a ramped constant speed. With
//! [`DiscAxis::X`] (the default) the disc axis is x and the platens are normal to z; with
//! [`DiscAxis::Z`] (a disc generated as a short cylinder about z, as `gtm-texture` makes it) the
//! platens are normal to x. The indirect tensile strength is `σ_t = 2 F / (π D t)` at the peak
//! platen force `F = ½(|F_top·l| + |F_bottom·l|)` (`l` the loading direction), with `D` the disc
//! diameter (its extent along `l`) and `t` its thickness (its extent along the disc axis). Stops
//! once at least one bond broke and the force fell below `stop_fraction` of its peak, or at
//! `max_steps`.

use crate::analysis::QuasiStatic;
use crate::area::StressArea;
use crate::outputs::{Chart, LegendPlace, Line, SampleTable, StressStrain, TestFigures};
use crate::platens::{frictionless_wall, ramped_speed};
use crate::protocol::{LabResult, LabTest};
use crate::report::{ReportContext, ReportOptions, TestKind, TestReport};
use crate::sample_log::SampleLog;
use crate::uniaxial::StopReason;
use gtm_core::error::{require_positive, require_range};
use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_geom::walls::WallShape;
use gtm_integrate::wall::WallMotion;
use gtm_sim::{Simulation, Wall};
use serde::{Deserialize, Serialize};

/// The axis of the disc in a Brazilian test (the loading direction is perpendicular to it).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum DiscAxis {
    /// Disc axis x, loaded along z.
    #[default]
    X,
    /// Disc axis z, loaded along x.
    Z,
}

impl DiscAxis {
    /// `(disc axis, loading direction)` as unit vectors.
    pub fn directions(self) -> (Vec3, Vec3) {
        match self {
            DiscAxis::X => (Vec3::X, Vec3::Z),
            DiscAxis::Z => (Vec3::Z, Vec3::X),
        }
    }
}

/// Settings of the Brazilian test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BrazilianSettings {
    /// Speed of each platen \[m/s\].
    pub platen_speed_m_s: Real,
    /// Steps of the velocity ramp.
    pub ramp_steps: u64,
    /// Post-peak stop fraction \[-\].
    pub stop_fraction: Real,
    /// Upper bound on the steps.
    pub max_steps: u64,
    /// Steps between samples.
    pub sample_interval_steps: u64,
    /// Effective modulus of the platen contacts \[Pa\].
    pub platen_modulus_pa: Real,
    /// Axis of the disc (default x, loaded along z).
    #[serde(default)]
    pub disc_axis: DiscAxis,
}

impl BrazilianSettings {
    /// Check the settings; errors name `brazilian.field`.
    pub fn validate(&self) -> Result<()> {
        require_positive("brazilian.platen_speed_m_s", self.platen_speed_m_s)?;
        require_range("brazilian.stop_fraction", self.stop_fraction, 0.0, 1.0)?;
        require_positive("brazilian.platen_modulus_pa", self.platen_modulus_pa)?;
        if self.sample_interval_steps == 0 {
            return Err(GtmError::invalid(
                "brazilian.sample_interval_steps",
                0,
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

impl Default for BrazilianSettings {
    fn default() -> Self {
        BrazilianSettings {
            platen_speed_m_s: 0.02,
            ramp_steps: 2000,
            stop_fraction: 0.8,
            max_steps: 2_000_000,
            sample_interval_steps: 50,
            platen_modulus_pa: 60e9,
            disc_axis: DiscAxis::X,
        }
    }
}

/// What a Brazilian test produced.
#[derive(Debug, Clone)]
pub struct BrazilianResult {
    /// Platen displacement (sum of both) per sample \[m\].
    pub displacement_m: Vec<Real>,
    /// Platen force per sample \[N\].
    pub force_n: Vec<Real>,
    /// Breaks since the start, per sample.
    pub crack_count: Vec<u64>,
    /// Simulated time of each sample \[s\].
    pub time_s: Vec<Real>,
    /// Mean unbalanced and mean contact force per sample \[N\].
    pub force_means: Vec<(Real, Real)>,
    /// The simulation's step counter at each sample (a break logged at step `k` is counted in
    /// the samples with `sample_step > k`).
    pub sample_step: Vec<u64>,
    /// Indirect tensile strength `2F/(πDt)` at the peak force \[Pa\].
    pub tensile_strength_pa: Real,
    /// Disc diameter and thickness \[m\].
    pub diameter_m: Real,
    /// Disc thickness \[m\].
    pub thickness_m: Real,
    /// How quasi-static the test stayed.
    pub quasi_static: QuasiStatic,
    /// Steps of the test.
    pub steps: u64,
    /// Why it ended.
    pub stop: StopReason,
}

/// Run a Brazilian test on the disc in `sim` (axis and loading direction from
/// `s.disc_axis`). `progress(step, force_n)` is called at every sample. The same as
/// [`LabTest::start`], [`LabTest::advance`] to the end and [`LabTest::finish`]
/// ([`crate::run_test`]).
pub fn run_brazilian(
    sim: &mut Simulation,
    s: &BrazilianSettings,
    progress: impl FnMut(u64, Real),
) -> Result<BrazilianResult> {
    crate::protocol::run_test::<BrazilianRun>(sim, s, StressArea::Auto, progress)
}

/// A Brazilian test in progress: everything the protocol keeps between two steps, serialisable
/// so that a test can be checkpointed with its [`Simulation`] and resumed with the result of an
/// uninterrupted one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BrazilianRun {
    settings: BrazilianSettings,
    bottom: usize,
    top: usize,
    load: Vec3,
    diameter: Real,
    thickness: Real,
    disp: Vec<Real>,
    force: Vec<Real>,
    log: SampleLog,
    travel: Real,
    steps: u64,
    stop: Option<StopReason>,
}

impl LabTest for BrazilianRun {
    type Settings = BrazilianSettings;
    type Result = BrazilianResult;

    /// Check a run restored from a checkpoint against its simulation `sim`: valid settings,
    /// platens that are walls of `sim`, a positive disc size, per-sample series of one length.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] naming the field.
    fn check_resumable(&self, sim: &Simulation) -> Result<()> {
        use crate::sample_log::check;
        self.settings.validate()?;
        check::wall("brazilian.bottom", self.bottom, sim)?;
        check::wall("brazilian.top", self.top, sim)?;
        check::positive("brazilian.diameter", self.diameter)?;
        check::positive("brazilian.thickness", self.thickness)?;
        if !self.load.is_finite() || self.load.length() == 0.0 {
            return Err(GtmError::invalid(
                "brazilian.load",
                self.load,
                "must be a finite non-zero direction",
            ));
        }
        let n = self.log.check("brazilian.log", sim)?;
        check::lengths(
            "brazilian.disp/force/log",
            &[self.disp.len(), self.force.len(), n],
        )
    }

    /// Check the settings, measure the disc and place the platens (see [`run_brazilian`]).
    /// The strength is `2F/(πDt)`: `stress_area` must be [`StressArea::Auto`].
    ///
    /// # Errors
    /// Invalid settings (named), another stress area (naming `stress_area`).
    fn start(sim: &mut Simulation, s: &BrazilianSettings, stress_area: StressArea) -> Result<Self> {
        s.validate()?;
        crate::protocol::own_stress_area("brazilian", stress_area)?;
        let p = &sim.particles;
        let n = p.len();
        let (mut lo, mut hi) = (Vec3::splat(Real::INFINITY), Vec3::splat(Real::NEG_INFINITY));
        for i in 0..n {
            lo = lo.min(p.pos[i] - Vec3::splat(p.radius[i]));
            hi = hi.max(p.pos[i] + Vec3::splat(p.radius[i]));
        }
        let (axis, load) = s.disc_axis.directions();
        let diameter = (hi - lo).dot(load);
        let thickness = (hi - lo).dot(axis);
        let c = 0.5 * (lo + hi);
        let pm = frictionless_wall(s.platen_modulus_pa);
        // Platens through the centre's projection on the two faces normal to the loading
        // direction: (c.x, c.y, lo.z) with normal +z and (c.x, c.y, hi.z) with normal −z for a
        // disc about x.
        let on_face = |face: Vec3| match s.disc_axis {
            DiscAxis::X => Vec3::new(c.x, c.y, face.z),
            DiscAxis::Z => Vec3::new(face.x, c.y, c.z),
        };
        let bottom = sim.walls.len();
        let top = bottom + 1;
        for (name, point, normal) in [
            ("platen_bottom", on_face(lo), load),
            ("platen_top", on_face(hi), -load),
        ] {
            sim.walls.push(Wall::new(
                name,
                WallShape::Plane { point, normal },
                WallMotion::Fixed,
                pm,
            ));
        }
        sim.invalidate();
        Ok(BrazilianRun {
            settings: *s,
            bottom,
            top,
            load,
            diameter,
            thickness,
            disp: Vec::new(),
            force: Vec::new(),
            log: SampleLog::new(sim),
            travel: 0.0,
            steps: 0,
            stop: None,
        })
    }

    /// Steps done so far.
    fn steps(&self) -> u64 {
        self.steps
    }

    /// Run at most `budget` more steps; returns whether the test has ended (post-peak stop or
    /// `max_steps`).
    ///
    /// # Errors
    /// Those of [`Simulation::step`].
    fn advance(
        &mut self,
        sim: &mut Simulation,
        budget: u64,
        progress: &mut impl FnMut(u64, Real),
    ) -> Result<bool> {
        let s = self.settings;
        let (bottom, top, load) = (self.bottom, self.top, self.load);
        let mut done = 0u64;
        while self.stop.is_none() && done < budget {
            if self.steps >= s.max_steps {
                self.stop = Some(StopReason::MaxSteps);
                break;
            }
            let v = ramped_speed(self.steps, s.ramp_steps, s.platen_speed_m_s);
            sim.walls[bottom].velocity = load * v;
            sim.walls[top].velocity = load * -v;
            sim.step()?;
            self.travel += 2.0 * v * sim.dt;
            self.steps += 1;
            done += 1;
            if self.steps % s.sample_interval_steps != 0 {
                continue;
            }
            let f = 0.5
                * (sim.walls[bottom].force.dot(load).abs() + sim.walls[top].force.dot(load).abs());
            self.disp.push(self.travel);
            self.force.push(f);
            self.log.record(sim);
            progress(self.steps, f);
            if self.log.past_peak(&self.force, s.stop_fraction) {
                self.stop = Some(StopReason::PostPeak);
            }
        }
        if self.stop.is_none() && self.steps >= s.max_steps {
            self.stop = Some(StopReason::MaxSteps);
        }
        Ok(self.stop.is_some())
    }

    /// The result of the test (of the steps run so far, if it has not ended).
    ///
    /// # Errors
    /// Those of [`crate::quasi_static`].
    fn finish(self, _sim: &mut Simulation) -> Result<BrazilianResult> {
        let fmax = self.force.iter().copied().fold(0.0, Real::max);
        let qs = self.log.quasi_static()?;
        let log = self.log;
        Ok(BrazilianResult {
            displacement_m: self.disp,
            force_n: self.force,
            crack_count: log.cracks,
            time_s: log.times,
            force_means: log.means,
            sample_step: log.sample_step,
            tensile_strength_pa: 2.0 * fmax
                / (std::f64::consts::PI * self.diameter * self.thickness),
            diameter_m: self.diameter,
            thickness_m: self.thickness,
            quasi_static: qs,
            steps: self.steps,
            stop: self.stop.unwrap_or(StopReason::MaxSteps),
        })
    }
}

impl BrazilianResult {
    /// `2/(πDt)`: the nominal tensile stress per newton of platen force \[1/m²\].
    fn stress_per_force(&self) -> Real {
        2.0 / (std::f64::consts::PI * self.diameter_m * self.thickness_m)
    }
}

impl LabResult for BrazilianResult {
    fn kind(&self) -> TestKind {
        TestKind::Brazilian
    }

    crate::protocol::sample_series!();

    /// The report of a Brazilian test (the analysis options do not apply).
    fn report(&self, ctx: &ReportContext, _options: &ReportOptions) -> TestReport {
        TestReport::from_brazilian(self, ctx)
    }

    /// `platen_displacement_mm`, `platen_force_kn`, `nominal_tensile_stress_mpa` (`2F/(πDt)`).
    fn history(&self) -> SampleTable {
        let k = self.stress_per_force();
        SampleTable {
            columns: vec![
                "platen_displacement_mm",
                "platen_force_kn",
                "nominal_tensile_stress_mpa",
            ],
            rows: (0..self.force_n.len())
                .map(|i| {
                    vec![
                        self.displacement_m[i] * 1e3,
                        self.force_n[i] / 1e3,
                        k * self.force_n[i] / 1e6,
                    ]
                })
                .collect(),
        }
    }

    /// The platen force and the nominal stress `2F/(πDt)` (right-hand axis), and the crack
    /// counts, against the platen displacement (mm).
    fn figures(&self, report: &TestReport) -> TestFigures {
        let x: Vec<Real> = self.displacement_m.iter().map(|d| 1e3 * d).collect();
        let f: Vec<Real> = self.force_n.iter().map(|f| f / 1e3).collect();
        let k = self.stress_per_force();
        let s: Vec<Real> = self.force_n.iter().map(|f| k * f / 1e6).collect();
        let x_label = "platen displacement (mm)";
        TestFigures {
            stress_strain: Chart {
                title: format!(
                    "Brazilian: tensile strength {:.2} MPa (2F/(pi D t))",
                    report.peak_stress_mpa
                ),
                x_label: x_label.into(),
                y_label: "platen force (kN)".into(),
                y2_label: Some("2F/(pi D t) (MPa)".into()),
                legend: LegendPlace::TopLeft,
                lines: vec![
                    Line::through("force", &x, &f, 0),
                    Line::through("nominal stress", &x, &s, 1).on_right_axis(),
                ],
            },
            cracks_title: "Brazilian: cracks".into(),
            cracks_x_label: x_label.into(),
            cracks_x: x,
            cracks_overlay: Vec::new(),
            cracks_y2_label: None,
        }
    }

    /// `None`: the Brazilian test measures a force against a displacement.
    fn stress_strain(&self) -> Option<StressStrain> {
        None
    }
}
