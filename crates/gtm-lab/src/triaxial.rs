//! Triaxial compression protocol (docs/physics.md §5) as a state machine over a [`Simulation`].
//!
//! The confining stress σ3 reaches the lateral surface in one of two ways ([`Confinement`]):
//! - **Wall** (default): a frictionless cylindrical wall (inside of a cylinder about the
//!   specimen's z axis) whose radius is a stress servo at σ3 (`v = G (σ_target − σ)`, docs/physics.md
//!   §5); lateral strain from the wall radius `ε_l = −(R_w − R_w0)/R_w0`; σ1 over `π R_w²`.
//! - **Membrane**: σ3 as a uniform traction on the outermost particles ([`crate::membrane`]), the
//!   laboratory jacket; lateral strain from the lateral strain gauge on the specimen (the
//!   instrument of the uniaxial test); σ1 over `π R²` with `R` the membrane's specimen radius.
//!   A rigid wall moves every particle it touches by one radius; the jacket does not, and only it
//!   gives the uniaxial test's elastic constants back at low confinement (checked in
//!   `tests/elastic.rs`).
//!
//! 1. **Hydrostatic stage.** The lateral confinement and two platens, stress servos at σ3, load
//!    the specimen. The stage ends when the lateral and the two platen stresses are within
//!    `hydrostatic_tolerance` of σ3 and the unbalanced-force ratio is below 1e-3.
//! 2. **Axial stage.** The platens approach at a ramped constant speed while σ3 is held. Axial
//!    stress `σ1 = ½(|F_top,z| + |F_bottom,z|)/(π R²)` over the current radius; axial strain from
//!    the platen gap, lateral strain as above (contraction-positive), both counted from the start
//!    of the axial stage; the confining stress felt by the wall (applied by the membrane) is
//!    recorded at every sample. The strain gauges on the specimen ([`StrainGauges`]) give
//!    [`TriaxialResult::gauge_curve`].
//! 3. Stops when, after at least one break, the deviatoric stress `q = σ1 − σ3` falls below
//!    `stop_fraction` of its peak, or at `max_steps`.

use crate::analysis::QuasiStatic;
use crate::area::StressArea;
use crate::curve::TestCurve;
use crate::gauge::StrainGauges;
use crate::membrane::Membrane;
use crate::outputs::{
    compression_figures, compression_history, compression_stress_strain, SampleTable, StressStrain,
    TestFigures,
};
use crate::platens::{add_platens, frictionless_wall, ramped_speed, CylinderExtent};
use crate::protocol::{LabResult, LabTest};
use crate::report::{ReportContext, ReportOptions, TestKind, TestReport};
use crate::sample_log::SampleLog;
use crate::uniaxial::StopReason;
use gtm_core::error::{require_non_negative, require_positive, require_range};
use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_geom::walls::WallShape;
use gtm_integrate::wall::WallMotion;
use gtm_sim::{Simulation, Wall, WallArea};
use serde::{Deserialize, Serialize};

/// Settings of the triaxial test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TriaxialSettings {
    /// Confining stress σ3 \[Pa\].
    pub confining_stress_pa: Real,
    /// Speed of each platen in the axial stage \[m/s\].
    pub platen_speed_m_s: Real,
    /// Steps of the velocity ramp.
    pub ramp_steps: u64,
    /// Largest servo speed of the walls \[m/s\] (default 0.5: with 0.05 the wall lagged the
    /// dilation of the rupture and σ3 departed by up to 7-8 % after the peak at σ3 = 10 MPa).
    pub servo_max_speed_m_s: Real,
    /// Relative tolerance on σ3 that ends the hydrostatic stage \[-\].
    pub hydrostatic_tolerance: Real,
    /// Step budget of the hydrostatic stage.
    pub hydrostatic_max_steps: u64,
    /// Post-peak stop fraction on the deviatoric stress \[-\].
    pub stop_fraction: Real,
    /// Step budget of the axial stage.
    pub max_steps: u64,
    /// Steps between samples.
    pub sample_interval_steps: u64,
    /// Effective modulus of the wall contacts \[Pa\].
    pub wall_modulus_pa: Real,
    /// How σ3 reaches the lateral surface: the servo-controlled cylindrical wall (default) or a
    /// flexible membrane ([`Confinement`]).
    #[serde(default, skip_serializing_if = "Confinement::is_wall")]
    pub confinement: Confinement,
}

/// How the confining stress is applied to the lateral surface.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Confinement {
    /// A rigid, frictionless cylindrical wall whose radius is a stress servo at σ3 (PFC
    /// practice; lateral strain from the wall radius). It moves every surface particle it
    /// touches by one radius.
    #[default]
    Wall,
    /// A flexible membrane: σ3 as a uniform traction on the outermost particles
    /// ([`crate::membrane`]; lateral strain from the mid-height strain gauge), as a laboratory
    /// jacket.
    Membrane,
}

impl Confinement {
    /// Name in outputs: `wall` or `membrane`.
    pub fn name(self) -> &'static str {
        match self {
            Confinement::Wall => "wall",
            Confinement::Membrane => "membrane",
        }
    }

    /// Whether this is the default wall (kept out of serialised settings, so that the settings
    /// of a wall test read as they did before the membrane existed).
    pub fn is_wall(&self) -> bool {
        *self == Confinement::Wall
    }
}

impl TriaxialSettings {
    /// Check the settings; errors name `triaxial.field`.
    pub fn validate(&self) -> Result<()> {
        require_non_negative("triaxial.confining_stress_pa", self.confining_stress_pa)?;
        require_positive("triaxial.platen_speed_m_s", self.platen_speed_m_s)?;
        require_positive("triaxial.servo_max_speed_m_s", self.servo_max_speed_m_s)?;
        require_range("triaxial.stop_fraction", self.stop_fraction, 0.0, 1.0)?;
        require_positive("triaxial.hydrostatic_tolerance", self.hydrostatic_tolerance)?;
        if self.sample_interval_steps == 0 {
            return Err(GtmError::invalid(
                "triaxial.sample_interval_steps",
                0,
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

/// [`TriaxialSettings`] as a test checkpoint holds them: every field, the confinement
/// included. The settings' own form leaves a wall confinement out (so that `run.ron` and the
/// study inputs read as before the membrane existed), and a binary checkpoint cannot read a
/// left-out field back.
#[derive(Serialize, Deserialize)]
#[serde(remote = "TriaxialSettings")]
struct StoredSettings {
    confining_stress_pa: Real,
    platen_speed_m_s: Real,
    ramp_steps: u64,
    servo_max_speed_m_s: Real,
    hydrostatic_tolerance: Real,
    hydrostatic_max_steps: u64,
    stop_fraction: Real,
    max_steps: u64,
    sample_interval_steps: u64,
    wall_modulus_pa: Real,
    confinement: Confinement,
}

impl Default for TriaxialSettings {
    fn default() -> Self {
        TriaxialSettings {
            confining_stress_pa: 10e6,
            platen_speed_m_s: 0.02,
            ramp_steps: 2000,
            servo_max_speed_m_s: 0.5,
            hydrostatic_tolerance: 0.01,
            hydrostatic_max_steps: 200_000,
            stop_fraction: 0.8,
            max_steps: 2_000_000,
            sample_interval_steps: 50,
            wall_modulus_pa: 60e9,
            confinement: Confinement::Wall,
        }
    }
}

/// What a triaxial test produced.
#[derive(Debug, Clone)]
pub struct TriaxialResult {
    /// The sampled curve of the axial stage (σ1, ε_a, ε_l, cracks, σ3).
    pub curve: TestCurve,
    /// The same samples with the strains of the strain gauges on the specimen
    /// ([`StrainGauges`]: axial over the middle half, lateral on the mid-height surface band),
    /// zeroed at the start of the axial stage.
    pub gauge_curve: TestCurve,
    /// Confining stress felt by the cylinder wall (applied by the membrane) per sample \[Pa\].
    pub confinement_pa: Vec<Real>,
    /// Simulated time of each sample \[s\].
    pub time_s: Vec<Real>,
    /// Mean unbalanced and mean contact force per sample \[N\].
    pub force_means: Vec<(Real, Real)>,
    /// The simulation's step counter at each sample (a break logged at step `k` is counted in
    /// the samples with `sample_step > k`).
    pub sample_step: Vec<u64>,
    /// Largest relative deviation of the confinement from σ3 during the axial stage \[-\].
    pub confinement_max_error: Real,
    /// The stress area of σ1: `π R²` of the confining wall's (membrane's) current radius `R`.
    pub stress_area: crate::area::StressAreaUsed,
    /// How σ3 was applied.
    pub confinement: Confinement,
    /// Steps of the hydrostatic stage.
    pub hydrostatic_steps: u64,
    /// Breaks during the hydrostatic stage.
    pub hydrostatic_breaks: u64,
    /// Steps of the axial stage.
    pub steps: u64,
    /// How quasi-static the axial stage stayed.
    pub quasi_static: QuasiStatic,
    /// Why it ended.
    pub stop: StopReason,
}

/// The lateral confinement of a running test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
enum Lateral {
    /// Index of the servo wall.
    Wall(usize),
    /// The draped membrane.
    Membrane(Membrane),
}

/// Run a triaxial test along z (see the module docs). `progress(step, q_pa)` at every sample.
/// The same as [`LabTest::start`], [`LabTest::advance`] to the end and [`LabTest::finish`]
/// ([`crate::run_test`]); the membrane's forces are released whatever the outcome.
pub fn run_triaxial(
    sim: &mut Simulation,
    s: &TriaxialSettings,
    progress: impl FnMut(u64, Real),
) -> Result<TriaxialResult> {
    crate::protocol::run_test::<TriaxialRun>(sim, s, StressArea::Auto, progress)
}

/// The samples of the axial stage.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct AxialStage {
    h0: Real,
    rw0: Real,
    ea: Vec<Real>,
    el: Vec<Real>,
    s1: Vec<Real>,
    q: Vec<Real>,
    conf: Vec<Real>,
    log: SampleLog,
    gauge_ea: Vec<Real>,
    gauge_el: Vec<Real>,
    steps: u64,
}

/// A triaxial test in progress (hydrostatic or axial stage): its settings and everything the
/// protocol keeps between two steps, serialisable so that a long test can be checkpointed with
/// its [`Simulation`] and resumed with the result of an uninterrupted one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TriaxialRun {
    #[serde(with = "StoredSettings")]
    settings: TriaxialSettings,
    lateral: Lateral,
    gauges: StrainGauges,
    bottom: usize,
    top: usize,
    breaks_start: u64,
    hydro: u64,
    axial: Option<AxialStage>,
    stop: Option<StopReason>,
}

fn plane_z(w: &Wall) -> Real {
    match w.shape {
        WallShape::Plane { point, .. } => point.z,
        _ => 0.0,
    }
}

impl LabTest for TriaxialRun {
    type Settings = TriaxialSettings;
    type Result = TriaxialResult;

    /// Check a run restored from a checkpoint against its simulation `sim`: valid settings,
    /// the platens and the lateral wall are walls of `sim`, the membrane and the gauges lie on
    /// its particles, the axial stage's series have one length.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] naming the field.
    fn check_resumable(&self, sim: &Simulation) -> Result<()> {
        use crate::sample_log::check;
        self.settings.validate()?;
        check::wall("triaxial.bottom", self.bottom, sim)?;
        check::wall("triaxial.top", self.top, sim)?;
        match &self.lateral {
            Lateral::Wall(w) => check::wall("triaxial.lateral.Wall", *w, sim)?,
            Lateral::Membrane(m) => m.check_resumable("triaxial.lateral.Membrane", sim)?,
        }
        self.gauges.check_resumable("triaxial.gauges", sim)?;
        if let Some(a) = &self.axial {
            check::positive("triaxial.axial.h0", a.h0)?;
            check::positive("triaxial.axial.rw0", a.rw0)?;
            let n = a.log.check("triaxial.axial.log", sim)?;
            check::lengths(
                "triaxial.axial.ea/el/s1/q/conf/gauge_ea/gauge_el/log",
                &[
                    a.ea.len(),
                    a.el.len(),
                    a.s1.len(),
                    a.q.len(),
                    a.conf.len(),
                    a.gauge_ea.len(),
                    a.gauge_el.len(),
                    n,
                ],
            )?;
        }
        Ok(())
    }

    /// Check the settings, place the confinement, the platens and the gauges (module docs).
    /// σ1 is carried by the section of the confinement: `stress_area` must be
    /// [`StressArea::Auto`].
    ///
    /// # Errors
    /// Invalid settings (named), another stress area (naming `stress_area`), a specimen the
    /// gauges or the membrane cannot be put on.
    fn start(sim: &mut Simulation, s: &TriaxialSettings, stress_area: StressArea) -> Result<Self> {
        s.validate()?;
        crate::protocol::own_stress_area("triaxial", stress_area)?;
        let ext = CylinderExtent::of(&sim.particles);
        let (centre, zmin, zmax, rho_max) = (ext.centre, ext.z_min, ext.z_max, ext.radius);
        let gauges = StrainGauges::new(&sim.particles, &ext, 0.5, "triaxial.gauge")?;
        let wm = frictionless_wall(s.wall_modulus_pa);
        let servo = WallMotion::Servo {
            target_stress_pa: s.confining_stress_pa,
            relaxation: 0.5,
            max_speed_m_s: s.servo_max_speed_m_s,
        };
        let lateral = match s.confinement {
            Confinement::Wall => {
                sim.walls.push(Wall::new(
                    "confinement",
                    WallShape::CylinderInside {
                        base: Vec3::new(centre.x, centre.y, 0.0),
                        axis: Vec3::Z,
                        radius: rho_max,
                    },
                    servo,
                    wm,
                ));
                Lateral::Wall(sim.walls.len() - 1)
            }
            Confinement::Membrane => {
                Lateral::Membrane(Membrane::drape(&sim.particles, &ext, zmin, zmax)?)
            }
        };
        let (bottom, top) = add_platens(sim, centre, zmin, zmax, servo, wm);
        sim.invalidate();
        let run = TriaxialRun {
            settings: *s,
            lateral,
            gauges,
            bottom,
            top,
            breaks_start: sim.breaks.total(),
            hydro: 0,
            axial: None,
            stop: None,
        };
        run.confine(sim)?;
        Ok(run)
    }

    /// Steps done so far, hydrostatic and axial.
    fn steps(&self) -> u64 {
        self.hydro + self.axial.as_ref().map_or(0, |a| a.steps)
    }

    /// Zero the membrane's forces (a no-op with the wall).
    fn release(&self, sim: &mut Simulation) {
        if let Lateral::Membrane(m) = &self.lateral {
            m.release(&mut sim.particles);
        }
    }

    /// Run at most `budget` more steps; returns whether the test has ended (post-peak stop or
    /// `max_steps`).
    ///
    /// # Errors
    /// Those of [`Simulation::step`], and `triaxial.hydrostatic_max_steps` when the hydrostatic
    /// stage does not settle.
    fn advance(
        &mut self,
        sim: &mut Simulation,
        budget: u64,
        progress: &mut impl FnMut(u64, Real),
    ) -> Result<bool> {
        let s = self.settings;
        let (bottom, top) = (self.bottom, self.top);
        let s3 = s.confining_stress_pa;
        let mut done = 0u64;
        // Hydrostatic stage.
        while self.axial.is_none() && done < budget {
            sim.step()?;
            self.hydro += 1;
            done += 1;
            let mut settled = false;
            if self.hydro % s.sample_interval_steps == 0 {
                let sl = self.confine(sim)?;
                let ok = [sl, sim.walls[bottom].stress(), sim.walls[top].stress()]
                    .iter()
                    .all(|&st| (st - s3).abs() <= s.hydrostatic_tolerance * s3.max(1.0));
                settled = ok && sim.unbalanced_force_ratio() < 1e-3;
            }
            if settled {
                self.begin_axial(sim);
            } else if self.hydro >= s.hydrostatic_max_steps {
                let sl = self.confine(sim)?;
                return Err(GtmError::invalid(
                    "triaxial.hydrostatic_max_steps",
                    s.hydrostatic_max_steps,
                    format!(
                        "the hydrostatic stage did not reach {:e} Pa within this many steps (lateral, bottom and top stresses {:e}, {:e}, {:e} Pa)",
                        s3,
                        sl,
                        sim.walls[bottom].stress(),
                        sim.walls[top].stress()
                    ),
                ));
            }
        }
        // Axial stage.
        while self.stop.is_none() && done < budget {
            let Some(steps) = self.axial.as_ref().map(|a| a.steps) else {
                break;
            };
            if steps >= s.max_steps {
                self.stop = Some(StopReason::MaxSteps);
                break;
            }
            let v = ramped_speed(steps, s.ramp_steps, s.platen_speed_m_s);
            sim.walls[bottom].velocity = Vec3::new(0.0, 0.0, v);
            sim.walls[top].velocity = Vec3::new(0.0, 0.0, -v);
            sim.step()?;
            done += 1;
            let steps = steps + 1;
            if steps % s.sample_interval_steps != 0 {
                if let Some(a) = self.axial.as_mut() {
                    a.steps = steps;
                }
                continue;
            }
            let h = plane_z(&sim.walls[top]) - plane_z(&sim.walls[bottom]);
            let rw = self.radius(sim);
            let area = std::f64::consts::PI * rw * rw;
            let f = 0.5 * (sim.walls[bottom].force.z.abs() + sim.walls[top].force.z.abs());
            let sigma1 = f / area;
            let (ga, gl) = self.gauges.read(&sim.particles);
            let conf = self.confine(sim)?;
            let Some(a) = self.axial.as_mut() else {
                break;
            };
            a.steps = steps;
            a.ea.push((a.h0 - h) / a.h0);
            a.el.push(match self.lateral {
                Lateral::Wall(_) => -(rw - a.rw0) / a.rw0,
                Lateral::Membrane(_) => gl,
            });
            a.gauge_ea.push(ga);
            a.gauge_el.push(gl);
            a.s1.push(sigma1);
            a.q.push(sigma1 - s3);
            a.conf.push(conf);
            a.log.record(sim);
            progress(steps, sigma1 - s3);
            if a.log.past_peak(&a.q, s.stop_fraction) {
                self.stop = Some(StopReason::PostPeak);
            }
        }
        if let Some(a) = &self.axial {
            if self.stop.is_none() && a.steps >= s.max_steps {
                self.stop = Some(StopReason::MaxSteps);
            }
        }
        Ok(self.stop.is_some())
    }

    /// Release the membrane and return the result of the test.
    ///
    /// # Errors
    /// The axial stage has not started, or has no sample yet.
    fn finish(self, sim: &mut Simulation) -> Result<TriaxialResult> {
        self.release(sim);
        let s = &self.settings;
        let s3 = s.confining_stress_pa;
        let Some(a) = self.axial else {
            return Err(GtmError::invalid(
                "triaxial",
                self.hydro,
                "the test ended in its hydrostatic stage: there is no axial curve",
            ));
        };
        let err = a
            .conf
            .iter()
            .map(|c| (c - s3).abs() / s3.max(1.0))
            .fold(0.0, Real::max);
        let qs = a.log.quasi_static()?;
        let log = a.log;
        let gauge_curve =
            TestCurve::new(a.gauge_ea, a.gauge_el, a.s1.clone(), s3, log.cracks.clone())?;
        let curve = TestCurve::new(a.ea, a.el, a.s1, s3, log.cracks)?;
        let stress_area = crate::area::StressAreaUsed {
            initial_area_m2: std::f64::consts::PI * a.rw0 * a.rw0,
            rule: format!(
                "{}: pi R^2 of the current radius R of the {}, R = {:.4} mm at the start of the \
                 axial stage",
                s.confinement.name(),
                match s.confinement {
                    Confinement::Wall => "confining wall",
                    Confinement::Membrane => "membrane (its specimen radius)",
                },
                a.rw0 * 1e3
            ),
        };
        Ok(TriaxialResult {
            stress_area,
            curve,
            gauge_curve,
            confinement_pa: a.conf,
            time_s: log.times,
            force_means: log.means,
            sample_step: log.sample_step,
            confinement_max_error: err,
            confinement: s.confinement,
            hydrostatic_steps: self.hydro,
            hydrostatic_breaks: log.breaks0 - self.breaks_start,
            steps: a.steps,
            quasi_static: qs,
            stop: self.stop.unwrap_or(StopReason::MaxSteps),
        })
    }
}

impl TriaxialRun {
    /// Apply σ3 (membrane) and return the confining stress on the lateral surface.
    fn confine(&self, sim: &mut Simulation) -> Result<Real> {
        let s = &self.settings;
        match &self.lateral {
            Lateral::Wall(w) => Ok(sim.walls[*w].stress()),
            Lateral::Membrane(m) => {
                let (zb, zt) = (
                    plane_z(&sim.walls[self.bottom]),
                    plane_z(&sim.walls[self.top]),
                );
                let applied = m.apply(&mut sim.particles, zb, zt, s.confining_stress_pa)?;
                // No cylinder to take the platen area from: π R_m².
                let r = m.radius(&sim.particles);
                for w in [self.bottom, self.top] {
                    sim.walls[w].area = WallArea::Fixed(std::f64::consts::PI * r * r);
                }
                Ok(applied)
            }
        }
    }

    /// Radius that carries σ1.
    fn radius(&self, sim: &Simulation) -> Real {
        match &self.lateral {
            Lateral::Wall(w) => match sim.walls[*w].shape {
                WallShape::CylinderInside { radius, .. } => radius,
                _ => 0.0,
            },
            Lateral::Membrane(m) => m.radius(&sim.particles),
        }
    }

    /// The hydrostatic stage has settled: hold the platens and zero the axial-stage gauges.
    fn begin_axial(&mut self, sim: &mut Simulation) {
        for w in [self.bottom, self.top] {
            sim.walls[w].motion = WallMotion::Velocity {
                velocity_m_s: Vec3::ZERO,
            };
        }
        let h0 = plane_z(&sim.walls[self.top]) - plane_z(&sim.walls[self.bottom]);
        let rw0 = self.radius(sim);
        self.gauges.zero(&sim.particles);
        self.axial = Some(AxialStage {
            h0,
            rw0,
            ea: Vec::new(),
            el: Vec::new(),
            s1: Vec::new(),
            q: Vec::new(),
            conf: Vec::new(),
            log: SampleLog::new(sim),
            gauge_ea: Vec::new(),
            gauge_el: Vec::new(),
            steps: 0,
        });
    }
}

impl LabResult for TriaxialResult {
    fn kind(&self) -> TestKind {
        TestKind::Triaxial
    }

    crate::protocol::sample_series!();

    fn report(&self, ctx: &ReportContext, options: &ReportOptions) -> TestReport {
        TestReport::from_triaxial(self, ctx, options)
    }

    /// The columns of a compression test, with the confining stress the lateral confinement
    /// measured.
    fn history(&self) -> SampleTable {
        compression_history(&self.curve, &self.gauge_curve, &self.confinement_pa)
    }

    fn figures(&self, report: &TestReport) -> TestFigures {
        let title = format!("triaxial, σ3 = {} MPa", report.confining_stress_mpa);
        compression_figures(&self.curve, &title, report)
    }

    fn stress_strain(&self) -> Option<StressStrain> {
        Some(compression_stress_strain(&self.curve))
    }
}
