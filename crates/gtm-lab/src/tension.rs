//! Direct tension protocol (docs/physics.md §5; Zhao Fig. 7) as a state machine over a [`Simulation`].
//!
//! * The particles whose centres lie within `grip_thickness_m` of either end face (z) are the grips
//!   (Zhao: 2.5 mm discs). They get prescribed motion: a linear velocity ramp over `ramp_steps`,
//!   then `grip_speed_m_s` each, pulling apart along z; their spin is held at zero.
//! * Tensile stress (tension-positive) `σ_t = ½(−F_top,z + F_bottom,z) / A0`, with `F` the
//!   resultant contact force the specimen exerts on each grip (the grip reaction) and `A0 = π R0²`
//!   the initial cross-section, `R0 = max(ρ + r)` (the section barely changes before a brittle
//!   tensile failure); or the nominal section, or a fixed area ([`StressArea`],
//!   the `stress_area` of [`LabTest::start`]).
//! * Axial strain, extension-positive: `ε = (ΔL_grips)/L0`, `L0` the initial distance between the
//!   inner faces of the grips.
//! * Stops once at least one bond broke and the post-peak stress fell below `stop_fraction` of
//!   the peak, or at `max_steps`. The peak is the tensile strength.

use crate::analysis::QuasiStatic;
use crate::area::{StressArea, StressAreaUsed};
use crate::outputs::{Chart, LegendPlace, Line, SampleTable, StressStrain, TestFigures};
use crate::platens::{ramped_speed, CylinderExtent};
use crate::protocol::{LabResult, LabTest};
use crate::report::{ReportContext, ReportOptions, TestKind, TestReport};
use crate::sample_log::SampleLog;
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

impl TensionSettings {
    /// Check the settings; errors name `tension.field`.
    pub fn validate(&self) -> Result<()> {
        require_positive("tension.grip_thickness_m", self.grip_thickness_m)?;
        require_positive("tension.grip_speed_m_s", self.grip_speed_m_s)?;
        require_range("tension.stop_fraction", self.stop_fraction, 0.0, 1.0)?;
        if self.sample_interval_steps == 0 {
            return Err(GtmError::invalid(
                "tension.sample_interval_steps",
                0,
                "must be at least 1",
            ));
        }
        Ok(())
    }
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
/// The same as [`LabTest::start`] with [`StressArea::Auto`], [`LabTest::advance`] to the end
/// and [`LabTest::finish`] ([`crate::run_test`]).
pub fn run_direct_tension(
    sim: &mut Simulation,
    s: &TensionSettings,
    progress: impl FnMut(u64, Real),
) -> Result<TensionResult> {
    crate::protocol::run_test::<TensionRun>(sim, s, StressArea::Auto, progress)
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

impl LabTest for TensionRun {
    type Settings = TensionSettings;
    type Result = TensionResult;

    /// Check a run restored from a checkpoint against its simulation `sim`: valid settings,
    /// grips on particles of `sim`, positive length and area, per-sample series of one length.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] naming the field.
    fn check_resumable(&self, sim: &Simulation) -> Result<()> {
        use crate::sample_log::check;
        self.settings.validate()?;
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

    /// Check the settings and take hold of the grip layers (see [`run_direct_tension`]); the
    /// stress is taken over the stress area `stress_area` (constant during the test).
    ///
    /// # Errors
    /// Invalid settings (named), grips that leave no free length; an area that cannot be
    /// determined or is not positive ([`StressArea::resolve`], naming `tension.stress_area`).
    fn start(sim: &mut Simulation, s: &TensionSettings, stress_area: StressArea) -> Result<Self> {
        s.validate()?;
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
    fn finish(self, _sim: &mut Simulation) -> Result<TensionResult> {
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

impl LabResult for TensionResult {
    fn kind(&self) -> TestKind {
        TestKind::DirectTension
    }

    crate::protocol::sample_series!();

    /// The report of a direct tension test (the analysis options do not apply).
    fn report(&self, ctx: &ReportContext, _options: &ReportOptions) -> TestReport {
        TestReport::from_tension(self, ctx)
    }

    /// `axial_strain` (extension-positive), `tensile_stress_mpa`.
    fn history(&self) -> SampleTable {
        SampleTable {
            columns: vec!["axial_strain", "tensile_stress_mpa"],
            rows: (0..self.strain.len())
                .map(|i| vec![self.strain[i], self.stress_pa[i] / 1e6])
                .collect(),
        }
    }

    /// The tensile stress and the crack counts against the axial strain (percent).
    fn figures(&self, report: &TestReport) -> TestFigures {
        let x: Vec<Real> = self.strain.iter().map(|e| 100.0 * e).collect();
        let y: Vec<Real> = self.stress_pa.iter().map(|s| s / 1e6).collect();
        let x_label = "axial strain (%, extension)";
        TestFigures {
            stress_strain: Chart {
                title: format!(
                    "direct tension: tensile strength {:.2} MPa",
                    report.peak_stress_mpa
                ),
                x_label: x_label.into(),
                y_label: "tensile stress (MPa)".into(),
                y2_label: None,
                legend: LegendPlace::None,
                lines: vec![Line::through("stress", &x, &y, 0)],
            },
            cracks_title: "direct tension: cracks".into(),
            cracks_x_label: x_label.into(),
            cracks_x: x,
            cracks_overlay: Vec::new(),
            cracks_y2_label: None,
        }
    }

    fn stress_strain(&self) -> Option<StressStrain> {
        Some(StressStrain {
            axial_strain: self.strain.clone(),
            lateral_strain: Vec::new(),
            volumetric_strain: Vec::new(),
            stress_pa: self.stress_pa.clone(),
        })
    }
}
