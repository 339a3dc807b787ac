//! Brazilian (diametral compression) protocol (physics.md §5) over a [`Simulation`].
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
use crate::extent::{frictionless_wall, ramped_speed};
use crate::samples::SampleLog;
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
/// [`BrazilianRun::start`], [`BrazilianRun::advance`] to the end and [`BrazilianRun::finish`].
pub fn run_brazilian(
    sim: &mut Simulation,
    s: &BrazilianSettings,
    mut progress: impl FnMut(u64, Real),
) -> Result<BrazilianResult> {
    let mut run = BrazilianRun::start(sim, s)?;
    while !run.advance(sim, u64::MAX, &mut progress)? {}
    run.finish()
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

impl BrazilianRun {
    /// Check a run restored from a checkpoint against its simulation `sim` (as
    /// [`crate::UniaxialRun::check_resumable`]): platens that are walls of `sim`, a positive
    /// disc size, per-sample series of one length.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] naming the field.
    pub fn check_resumable(&self, sim: &Simulation) -> Result<()> {
        use crate::samples::check;
        if self.settings.sample_interval_steps == 0 {
            return Err(GtmError::invalid(
                "brazilian.sample_interval_steps",
                0,
                "must be at least 1",
            ));
        }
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
}

impl BrazilianRun {
    /// Check the settings, measure the disc and place the platens (see [`run_brazilian`]).
    ///
    /// # Errors
    /// Invalid settings (named).
    pub fn start(sim: &mut Simulation, s: &BrazilianSettings) -> Result<Self> {
        require_positive("brazilian.platen_speed_m_s", s.platen_speed_m_s)?;
        require_range("brazilian.stop_fraction", s.stop_fraction, 0.0, 1.0)?;
        require_positive("brazilian.platen_modulus_pa", s.platen_modulus_pa)?;
        if s.sample_interval_steps == 0 {
            return Err(GtmError::invalid(
                "brazilian.sample_interval_steps",
                0,
                "must be at least 1",
            ));
        }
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

    /// Run at most `budget` more steps; returns whether the test has ended (post-peak stop or
    /// `max_steps`).
    ///
    /// # Errors
    /// Those of [`Simulation::step`].
    pub fn advance(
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
    pub fn finish(self) -> Result<BrazilianResult> {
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
