//! Direct tension protocol (physics.md §5; Zhao Fig. 7) as a state machine over a [`Simulation`].
//!
//! * The particles whose centres lie within `grip_thickness_m` of either end face (z) are the grips
//!   (Zhao: 2.5 mm discs). They get prescribed motion: a linear velocity ramp over `ramp_steps`,
//!   then `grip_speed_m_s` each, pulling apart along z; their spin is held at zero.
//! * Tensile stress (tension-positive) `σ_t = ½(−F_top,z + F_bottom,z) / A0`, with `F` the
//!   resultant contact force the specimen exerts on each grip (the grip reaction) and `A0 = π R0²`
//!   the initial cross-section, `R0 = max(ρ + r)` (the section barely changes before a brittle
//!   tensile failure); or the nominal section, or a fixed area ([`StressArea`],
//!   [`TensionRun::start_with_area`]).
//! * Axial strain, extension-positive: `ε = (ΔL_grips)/L0`, `L0` the initial distance between the
//!   inner faces of the grips.
//! * Stops once at least one bond broke and the post-peak stress fell below `stop_fraction` of
//!   the peak, or at `max_steps`. The peak is the tensile strength.

use crate::analysis::QuasiStatic;
use crate::area::{StressArea, StressAreaUsed};
use crate::extent::{ramped_speed, CylinderExtent};
use crate::samples::SampleLog;
use crate::uniaxial::StopReason;
use gtm_core::error::{require_positive, require_range};
use gtm_core::particles::Motion;
use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_sim::Simulation;
use serde::{Deserialize, Serialize};

/// Settings of the direct tension test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TensionSettings {
    /// Thickness of each grip layer \[m\] (Zhao: 2.5 mm).
    pub grip_thickness_m: Real,
    /// Speed of each grip once the ramp is over \[m/s\].
    pub grip_speed_m_s: Real,
    /// Steps of the linear velocity ramp.
    pub ramp_steps: u64,
    /// Post-peak stop fraction \[-\].
    pub stop_fraction: Real,
    /// Upper bound on the steps.
    pub max_steps: u64,
    /// Steps between samples.
    pub sample_interval_steps: u64,
}

impl Default for TensionSettings {
    fn default() -> Self {
        TensionSettings {
            grip_thickness_m: 2.5e-3,
            grip_speed_m_s: 0.01,
            ramp_steps: 2000,
            stop_fraction: 0.8,
            max_steps: 2_000_000,
            sample_interval_steps: 50,
        }
    }
}

/// What a direct tension test produced.
#[derive(Debug, Clone)]
pub struct TensionResult {
    /// Axial strain per sample (extension-positive).
    pub strain: Vec<Real>,
    /// Tensile stress per sample (tension-positive) \[Pa\].
    pub stress_pa: Vec<Real>,
    /// Breaks since the start of the test, per sample.
    pub crack_count: Vec<u64>,
    /// Simulated time of each sample \[s\].
    pub time_s: Vec<Real>,
    /// Mean unbalanced and mean contact force per sample \[N\].
    pub force_means: Vec<(Real, Real)>,
    /// The simulation's step counter at each sample (a break logged at step `k` is counted in
    /// the samples with `sample_step > k`).
    pub sample_step: Vec<u64>,
    /// Cross-section used for the stress (`π R0²` by default) \[m²\].
    pub area_m2: Real,
    /// The stress area: its rule and its value.
    pub stress_area: StressAreaUsed,
    /// Initial free length between the grips \[m\].
    pub free_length_m: Real,
    /// Tensile strength: the peak stress \[Pa\].
    pub tensile_strength_pa: Real,
    /// How quasi-static the test stayed.
    pub quasi_static: QuasiStatic,
    /// Steps of the test.
    pub steps: u64,
    /// Why it ended.
    pub stop: StopReason,
    /// Particles in each grip (bottom, top).
    pub grip_particles: (usize, usize),
}

/// Run a direct tension test along z on the specimen in `sim` (a cylinder about the z axis).
/// `progress(step, stress_pa)` is called at every sample.
/// The same as [`TensionRun::start`], [`TensionRun::advance`] to the end and
/// [`TensionRun::finish`].
pub fn run_direct_tension(
    sim: &mut Simulation,
    s: &TensionSettings,
    mut progress: impl FnMut(u64, Real),
) -> Result<TensionResult> {
    let mut run = TensionRun::start(sim, s)?;
    while !run.advance(sim, u64::MAX, &mut progress)? {}
    run.finish()
}

/// A direct tension test in progress: everything the protocol keeps between two steps,
/// serialisable so that a test can be checkpointed with its [`Simulation`] and resumed with the
/// result of an uninterrupted one.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TensionRun {
    settings: TensionSettings,
    bottom: Vec<usize>,
    top: Vec<usize>,
    l0: Real,
    area: Real,
    area_used: StressAreaUsed,
    strain: Vec<Real>,
    stress: Vec<Real>,
    log: SampleLog,
    opening: Real,
    steps: u64,
    stop: Option<StopReason>,
}

impl TensionRun {
    /// Check a run restored from a checkpoint against its simulation `sim` (as
    /// [`crate::UniaxialRun::check_resumable`]): grips on particles of `sim`, positive length
    /// and area, per-sample series of one length.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] naming the field.
    pub fn check_resumable(&self, sim: &Simulation) -> Result<()> {
        use crate::samples::check;
        if self.settings.sample_interval_steps == 0 {
            return Err(GtmError::invalid(
                "tension.sample_interval_steps",
                0,
                "must be at least 1",
            ));
        }
        check::particles("tension.bottom", self.bottom.iter().copied(), sim)?;
        check::particles("tension.top", self.top.iter().copied(), sim)?;
        check::positive("tension.l0", self.l0)?;
        check::positive("tension.area", self.area)?;
        let n = self.log.check("tension.log", sim)?;
        check::lengths(
            "tension.strain/stress/log",
            &[self.strain.len(), self.stress.len(), n],
        )
    }
}

impl TensionRun {
    /// Check the settings and take hold of the grip layers (see [`run_direct_tension`]).
    ///
    /// # Errors
    /// Invalid settings (named), grips that leave no free length.
    pub fn start(sim: &mut Simulation, s: &TensionSettings) -> Result<Self> {
        Self::start_with_area(sim, s, StressArea::Auto)
    }

    /// [`TensionRun::start`] with the stress area `stress_area` (constant during the test).
    ///
    /// # Errors
    /// Those of [`TensionRun::start`]; an area that cannot be determined or is not positive
    /// ([`StressArea::resolve`], naming `tension.stress_area`).
    pub fn start_with_area(
        sim: &mut Simulation,
        s: &TensionSettings,
        stress_area: StressArea,
    ) -> Result<Self> {
        require_positive("tension.grip_thickness_m", s.grip_thickness_m)?;
        require_positive("tension.grip_speed_m_s", s.grip_speed_m_s)?;
        require_range("tension.stop_fraction", s.stop_fraction, 0.0, 1.0)?;
        if s.sample_interval_steps == 0 {
            return Err(GtmError::invalid(
                "tension.sample_interval_steps",
                0,
                "must be at least 1",
            ));
        }
        let p = &sim.particles;
        let n = p.len();
        let ext = CylinderExtent::of(p);
        let (zmin, zmax, rho_max) = (ext.z_min, ext.z_max, ext.radius);
        if 2.0 * s.grip_thickness_m >= zmax - zmin {
            return Err(GtmError::invalid(
                "tension.grip_thickness_m",
                s.grip_thickness_m,
                format!(
                    "two grips must leave a free length: the specimen is {:e} m long",
                    zmax - zmin
                ),
            ));
        }
        let bottom: Vec<usize> = (0..n)
            .filter(|&i| p.pos[i].z < zmin + s.grip_thickness_m)
            .collect();
        let top: Vec<usize> = (0..n)
            .filter(|&i| p.pos[i].z > zmax - s.grip_thickness_m)
            .collect();
        let l0 = (zmax - s.grip_thickness_m) - (zmin + s.grip_thickness_m);
        let rule = stress_area.resolve(rho_max, "tension.stress_area")?;
        let area = rule.area(std::f64::consts::PI * rho_max * rho_max);
        let area_used = stress_area.used(&rule, rho_max, false);
        for &i in bottom.iter().chain(top.iter()) {
            sim.particles.motion[i] = Motion::Prescribed;
            sim.particles.vel[i] = Vec3::ZERO;
            sim.particles.omega[i] = Vec3::ZERO;
        }
        Ok(TensionRun {
            settings: *s,
            bottom,
            top,
            l0,
            area,
            area_used,
            strain: Vec::new(),
            stress: Vec::new(),
            log: SampleLog::new(sim),
            opening: 0.0,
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
        let mut done = 0u64;
        while self.stop.is_none() && done < budget {
            if self.steps >= s.max_steps {
                self.stop = Some(StopReason::MaxSteps);
                break;
            }
            let v = ramped_speed(self.steps, s.ramp_steps, s.grip_speed_m_s);
            for &i in &self.bottom {
                sim.particles.vel[i] = Vec3::new(0.0, 0.0, -v);
            }
            for &i in &self.top {
                sim.particles.vel[i] = Vec3::new(0.0, 0.0, v);
            }
            sim.step()?;
            self.opening += 2.0 * v * sim.dt;
            self.steps += 1;
            done += 1;
            if self.steps % s.sample_interval_steps != 0 {
                continue;
            }
            let pp = &sim.particles;
            let f_bottom: Real = self.bottom.iter().map(|&i| pp.force[i].z).sum();
            let f_top: Real = self.top.iter().map(|&i| pp.force[i].z).sum();
            let sigma = 0.5 * (f_bottom - f_top) / self.area;
            self.strain.push(self.opening / self.l0);
            self.stress.push(sigma);
            self.log.record(sim);
            progress(self.steps, sigma);
            if self.log.past_peak(&self.stress, s.stop_fraction) {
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
    pub fn finish(self) -> Result<TensionResult> {
        let qs = self.log.quasi_static()?;
        let ts = self.stress.iter().copied().fold(0.0, Real::max);
        let log = self.log;
        Ok(TensionResult {
            grip_particles: (self.bottom.len(), self.top.len()),
            strain: self.strain,
            stress_pa: self.stress,
            crack_count: log.cracks,
            time_s: log.times,
            force_means: log.means,
            sample_step: log.sample_step,
            area_m2: self.area,
            stress_area: self.area_used,
            free_length_m: self.l0,
            tensile_strength_pa: ts,
            quasi_static: qs,
            steps: self.steps,
            stop: self.stop.unwrap_or(StopReason::MaxSteps),
        })
    }
}
