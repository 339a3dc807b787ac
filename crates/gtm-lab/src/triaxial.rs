//! Triaxial compression protocol (physics.md §5) as a state machine over a [`Simulation`].
//!
//! The confining stress σ3 reaches the lateral surface in one of two ways ([`Confinement`]):
//! - **Wall** (default): a frictionless cylindrical wall (inside of a cylinder about the
//!   specimen's z axis) whose radius is a stress servo at σ3 (`v = G (σ_target − σ)`, physics.md
//!   §5); lateral strain from the wall radius `ε_l = −(R_w − R_w0)/R_w0`; σ1 over `π R_w²`.
//! - **Membrane**: σ3 as a uniform traction on the outermost particles ([`crate::membrane`]), the
//!   laboratory jacket; lateral strain from the lateral strain gauge on the specimen (the
//!   instrument of the uniaxial test); σ1 over `π R²` with `R` the membrane's specimen radius.
//!   A rigid wall moves every particle it touches by one radius; the jacket does not, and only it
//!   gives the uniaxial test's elastic constants back at low confinement (issue 5, must-show 1:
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

use crate::analysis::{post_peak_below, quasi_static, QuasiStatic, DEFAULT_QUASI_STATIC_LIMIT};
use crate::curve::TestCurve;
use crate::extent::{add_platens, frictionless_wall, ramped_speed, CylinderExtent};
use crate::gauge::StrainGauges;
use crate::membrane::Membrane;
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
enum Lateral {
    /// Index of the servo wall.
    Wall(usize),
    /// The draped membrane.
    Membrane(Membrane),
}

/// Run a triaxial test along z (see the module docs). `progress(step, q_pa)` at every sample.
pub fn run_triaxial(
    sim: &mut Simulation,
    s: &TriaxialSettings,
    mut progress: impl FnMut(u64, Real),
) -> Result<TriaxialResult> {
    require_non_negative("triaxial.confining_stress_pa", s.confining_stress_pa)?;
    require_positive("triaxial.platen_speed_m_s", s.platen_speed_m_s)?;
    require_positive("triaxial.servo_max_speed_m_s", s.servo_max_speed_m_s)?;
    require_range("triaxial.stop_fraction", s.stop_fraction, 0.0, 1.0)?;
    require_positive("triaxial.hydrostatic_tolerance", s.hydrostatic_tolerance)?;
    if s.sample_interval_steps == 0 {
        return Err(GtmError::invalid(
            "triaxial.sample_interval_steps",
            0,
            "must be at least 1",
        ));
    }
    let ext = CylinderExtent::of(&sim.particles);
    let (centre, zmin, zmax, rho_max) = (ext.centre, ext.z_min, ext.z_max, ext.radius);
    let mut gauges = StrainGauges::new(&sim.particles, &ext, 0.5, "triaxial.gauge")?;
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
    let r = run_stages(sim, s, &lateral, &mut gauges, (bottom, top), &mut progress);
    // The membrane's forces go, whatever the outcome.
    if let Lateral::Membrane(m) = &lateral {
        m.release(&mut sim.particles);
    }
    r
}

/// The hydrostatic and axial stages of [`run_triaxial`] on the walls it set up.
fn run_stages(
    sim: &mut Simulation,
    s: &TriaxialSettings,
    lateral: &Lateral,
    gauges: &mut StrainGauges,
    (bottom, top): (usize, usize),
    progress: &mut impl FnMut(u64, Real),
) -> Result<TriaxialResult> {
    let plane_z = |w: &Wall| match w.shape {
        WallShape::Plane { point, .. } => point.z,
        _ => 0.0,
    };
    // Apply σ3 (membrane) and return the confining stress on the lateral surface.
    let confine = |sim: &mut Simulation, lateral: &Lateral| -> Result<Real> {
        match lateral {
            Lateral::Wall(w) => Ok(sim.walls[*w].stress()),
            Lateral::Membrane(m) => {
                let (zb, zt) = (plane_z(&sim.walls[bottom]), plane_z(&sim.walls[top]));
                let applied = m.apply(&mut sim.particles, zb, zt, s.confining_stress_pa)?;
                // No cylinder to take the platen area from: π R_m².
                let r = m.radius(&sim.particles);
                for w in [bottom, top] {
                    sim.walls[w].area = WallArea::Fixed(std::f64::consts::PI * r * r);
                }
                Ok(applied)
            }
        }
    };
    // Hydrostatic stage.
    let s3 = s.confining_stress_pa;
    let breaks_start = sim.breaks.total();
    let mut hydro = 0u64;
    confine(sim, lateral)?;
    loop {
        sim.step()?;
        hydro += 1;
        if hydro % s.sample_interval_steps == 0 {
            let sl = confine(sim, lateral)?;
            let ok = [sl, sim.walls[bottom].stress(), sim.walls[top].stress()]
                .iter()
                .all(|&st| (st - s3).abs() <= s.hydrostatic_tolerance * s3.max(1.0));
            if ok && sim.unbalanced_force_ratio() < 1e-3 {
                break;
            }
        }
        if hydro >= s.hydrostatic_max_steps {
            let sl = confine(sim, lateral)?;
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
    sim.walls[bottom].motion = WallMotion::Velocity {
        velocity_m_s: Vec3::ZERO,
    };
    sim.walls[top].motion = WallMotion::Velocity {
        velocity_m_s: Vec3::ZERO,
    };
    // Radius that carries σ1, and the lateral strain.
    let radius_of = |sim: &Simulation, lateral: &Lateral| match lateral {
        Lateral::Wall(w) => match sim.walls[*w].shape {
            WallShape::CylinderInside { radius, .. } => radius,
            _ => 0.0,
        },
        Lateral::Membrane(m) => m.radius(&sim.particles),
    };
    let h0 = plane_z(&sim.walls[top]) - plane_z(&sim.walls[bottom]);
    let rw0 = radius_of(sim, lateral);
    gauges.zero(&sim.particles);
    let (mut gauge_ea, mut gauge_el) = (Vec::new(), Vec::new());
    let breaks0 = sim.breaks.total();
    let (mut ea, mut el, mut s1, mut cc, mut conf, mut means) = (
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
        Vec::new(),
    );
    let mut q = Vec::new();
    let (mut times, mut sample_step) = (Vec::new(), Vec::new());
    let mut stop = StopReason::MaxSteps;
    let mut steps = 0u64;
    while steps < s.max_steps {
        let v = ramped_speed(steps, s.ramp_steps, s.platen_speed_m_s);
        sim.walls[bottom].velocity = Vec3::new(0.0, 0.0, v);
        sim.walls[top].velocity = Vec3::new(0.0, 0.0, -v);
        sim.step()?;
        steps += 1;
        if steps % s.sample_interval_steps != 0 {
            continue;
        }
        let h = plane_z(&sim.walls[top]) - plane_z(&sim.walls[bottom]);
        let rw = radius_of(sim, lateral);
        let area = std::f64::consts::PI * rw * rw;
        let f = 0.5 * (sim.walls[bottom].force.z.abs() + sim.walls[top].force.z.abs());
        let sigma1 = f / area;
        ea.push((h0 - h) / h0);
        let (ga, gl) = gauges.read(&sim.particles);
        el.push(match lateral {
            Lateral::Wall(_) => -(rw - rw0) / rw0,
            Lateral::Membrane(_) => gl,
        });
        gauge_ea.push(ga);
        gauge_el.push(gl);
        s1.push(sigma1);
        q.push(sigma1 - s3);
        cc.push(sim.breaks.total() - breaks0);
        conf.push(confine(sim, lateral)?);
        times.push(sim.time);
        sample_step.push(sim.step);
        means.push(sim.force_means());
        progress(steps, sigma1 - s3);
        if cc.last().is_some_and(|&c| c > 0) && post_peak_below(&q, s.stop_fraction) {
            stop = StopReason::PostPeak;
            break;
        }
    }
    let err = conf
        .iter()
        .map(|c| (c - s3).abs() / s3.max(1.0))
        .fold(0.0, Real::max);
    let gauge_curve = TestCurve::new(gauge_ea, gauge_el, s1.clone(), s3, cc.clone())?;
    let curve = TestCurve::new(ea, el, s1, s3, cc)?;
    let (fu, fc): (Vec<Real>, Vec<Real>) = means.iter().copied().unzip();
    let qs = quasi_static(&fu, &fc, DEFAULT_QUASI_STATIC_LIMIT)?;
    Ok(TriaxialResult {
        curve,
        gauge_curve,
        confinement_pa: conf,
        time_s: times,
        force_means: means,
        sample_step,
        confinement_max_error: err,
        confinement: s.confinement,
        hydrostatic_steps: hydro,
        hydrostatic_breaks: breaks0 - breaks_start,
        steps,
        quasi_static: qs,
        stop,
    })
}
