//! Uniaxial compression (UCS) protocol (docs/physics.md §5) as a state machine over a [`Simulation`].
//!
//! * Two frictionless platens (plane walls normal to z) are put on the specimen's end faces and
//!   approach at equal and opposite speeds: a linear velocity ramp over `ramp_steps`, then the
//!   constant `platen_speed_m_s` each.
//! * Axial stress `σ_a = ½(|F_top,z| + |F_bottom,z|) / A`, over the **current** cross-section
//!   `A = π (R0 (1 − ε_l))²` of a cylinder of initial radius `R0 = max(ρ + r)` by default, or of
//!   the nominal radius, or a fixed area ([`StressArea`], the `stress_area` of [`LabTest::start`]).
//! * Axial strain `ε_a = (H0 − H)/H0` from the platen gap `H`.
//! * Lateral strain, contraction-positive: `ε_l = −⟨(ρ − ρ0)/ρ0⟩` over the **surface particles of
//!   the mid-height band** (centres within `band_fraction · H0/2` of mid-height and within
//!   `2 R_max` of the initial lateral surface; `ρ` the radial distance from the axis). The band
//!   and the surface layer are fixed at the start ([`StrainGauges`]).
//! * Also the axial strain gauge over the middle half ([`StrainGauges`]):
//!   [`UniaxialResult::gauge_curve`].
//! * Cracks: the simulation's break counter (the crack log when the scene records it).
//! * Quasi-static measure: mean unbalanced over mean contact force at every sample.
//! * Stops when, after the peak, the stress falls below `stop_fraction` of the peak (Zhao: 0.8) —
//!   checked only once at least one bond has broken, so that fluctuations of the first samples
//!   are not taken for a peak — or at `max_steps`.

use crate::analysis::QuasiStatic;
use crate::area::{AreaRule, StressArea, StressAreaUsed};
use crate::curve::TestCurve;
use crate::gauge::StrainGauges;
use crate::outputs::{
    compression_figures, compression_history, compression_stress_strain, SampleTable, StressStrain,
    TestFigures,
};
use crate::platens::{add_platens, frictionless_wall, ramped_speed, CylinderExtent};
use crate::protocol::{LabResult, LabTest};
use crate::report::{ReportContext, ReportOptions, TestKind, TestReport};
use crate::sample_log::SampleLog;
use gtm_core::error::{require_positive, require_range};
use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_geom::walls::WallShape;
use gtm_integrate::wall::WallMotion;
use gtm_sim::Simulation;
use serde::{Deserialize, Serialize};

/// Settings of the uniaxial test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct UniaxialSettings {
    /// Speed of each platen once the ramp is over \[m/s\].
    pub platen_speed_m_s: Real,
    /// Steps of the linear velocity ramp from rest.
    pub ramp_steps: u64,
    /// The test stops when the post-peak stress falls below this fraction of the peak \[-\].
    pub stop_fraction: Real,
    /// Upper bound on the steps of the test.
    pub max_steps: u64,
    /// Steps between two samples of the curve.
    pub sample_interval_steps: u64,
    /// Height fraction of the mid-height band used for the lateral strain \[-\].
    pub band_fraction: Real,
    /// Effective modulus of the platen contacts \[Pa\].
    pub platen_modulus_pa: Real,
}

impl Default for UniaxialSettings {
    fn default() -> Self {
        UniaxialSettings {
            platen_speed_m_s: 0.02,
            ramp_steps: 2000,
            stop_fraction: 0.8,
            max_steps: 2_000_000,
            sample_interval_steps: 50,
            band_fraction: 0.5,
            platen_modulus_pa: 60e9,
        }
    }
}

impl UniaxialSettings {
    /// Check the settings; errors name `uniaxial.field`.
    pub fn validate(&self) -> Result<()> {
        require_positive("uniaxial.platen_speed_m_s", self.platen_speed_m_s)?;
        require_range("uniaxial.stop_fraction", self.stop_fraction, 0.0, 1.0)?;
        require_range("uniaxial.band_fraction", self.band_fraction, 1e-3, 1.0)?;
        require_positive("uniaxial.platen_modulus_pa", self.platen_modulus_pa)?;
        if self.sample_interval_steps == 0 {
            return Err(GtmError::invalid(
                "uniaxial.sample_interval_steps",
                0,
                "must be at least 1",
            ));
        }
        Ok(())
    }
}

/// Why the test ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StopReason {
    /// The post-peak stress fell below the stop fraction of the peak.
    PostPeak,
    /// The step budget ran out.
    MaxSteps,
}

/// What a uniaxial test produced.
#[derive(Debug, Clone)]
pub struct UniaxialResult {
    /// The sampled curve (ε_a, ε_l, σ_a, crack count).
    pub curve: TestCurve,
    /// The same samples with the axial strain of the axial strain gauge over the middle half
    /// ([`StrainGauges`]): moduli free of the platen-contact and end-layer compliance.
    pub gauge_curve: TestCurve,
    /// Simulated time of each sample \[s\].
    pub time_s: Vec<Real>,
    /// The simulation's step counter at each sample (a break logged at step `k` is counted in
    /// the samples with `sample_step > k`).
    pub sample_step: Vec<u64>,
    /// Mean unbalanced and mean contact force per sample \[N\].
    pub force_means: Vec<(Real, Real)>,
    /// How quasi-static the test stayed.
    pub quasi_static: QuasiStatic,
    /// Steps of the test.
    pub steps: u64,
    /// Why it ended.
    pub stop: StopReason,
    /// Initial specimen height (platen gap) \[m\] and radius \[m\].
    pub initial_height_m: Real,
    /// Initial radius of the cylinder \[m\].
    pub initial_radius_m: Real,
    /// The stress area: its rule and its value at the start.
    pub stress_area: StressAreaUsed,
}

/// Run a uniaxial compression test along z on the specimen in `sim` (a cylinder about the z axis
/// through the centroid of the particles). Platens are added as two new walls; other walls are
/// left as they are (remove the vessel before calling). `progress(step, stress_pa)` is called at
/// every sample. The same as [`LabTest::start`] with [`StressArea::Auto`], [`LabTest::advance`]
/// to the end and [`LabTest::finish`] ([`crate::run_test`]).
pub fn run_uniaxial(
    sim: &mut Simulation,
    s: &UniaxialSettings,
    progress: impl FnMut(u64, Real),
) -> Result<UniaxialResult> {
    crate::protocol::run_test::<UniaxialRun>(sim, s, StressArea::Auto, progress)
}

/// A uniaxial test in progress: everything the protocol keeps between two steps. It is
/// serialisable, so that a long test can be checkpointed together with its [`Simulation`] and
/// resumed; a resumed test gives the result of an uninterrupted one, bit for bit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct UniaxialRun {
    settings: UniaxialSettings,
    bottom: usize,
    top: usize,
    z_min: Real,
    z_max: Real,
    h0: Real,
    r0: Real,
    gauges: StrainGauges,
    area: StressArea,
    area_rule: AreaRule,
    ea: Vec<Real>,
    el: Vec<Real>,
    sa: Vec<Real>,
    gauge_ea: Vec<Real>,
    log: SampleLog,
    peak: Real,
    steps: u64,
    stop: Option<StopReason>,
}

impl LabTest for UniaxialRun {
    type Settings = UniaxialSettings;
    type Result = UniaxialResult;

    /// Check a run restored from a checkpoint against its simulation `sim` before it goes on:
    /// valid settings, platens that are walls of `sim`, gauges on its particles, per-sample
    /// series of one length. Errors name the field (`uniaxial.top`, `gauges.lower[3]`).
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] naming the field.
    fn check_resumable(&self, sim: &Simulation) -> Result<()> {
        use crate::sample_log::check;
        self.settings.validate()?;
        check::wall("uniaxial.bottom", self.bottom, sim)?;
        check::wall("uniaxial.top", self.top, sim)?;
        check::positive("uniaxial.h0", self.h0)?;
        check::positive("uniaxial.r0", self.r0)?;
        self.area_rule.check("uniaxial.area_rule")?;
        self.gauges.check_resumable("uniaxial.gauges", sim)?;
        let n = self.log.check("uniaxial.log", sim)?;
        check::lengths(
            "uniaxial.ea/el/sa/gauge_ea/log",
            &[
                self.ea.len(),
                self.el.len(),
                self.sa.len(),
                self.gauge_ea.len(),
                n,
            ],
        )
    }

    /// Check the settings, place the platens and the gauges (see [`run_uniaxial`]); σ_a is
    /// taken over the stress area `area`.
    ///
    /// # Errors
    /// Invalid settings (named), a specimen of fewer than two particles, gauges with no
    /// particle; an area that cannot be determined or is not positive ([`StressArea::resolve`],
    /// naming `uniaxial.stress_area`).
    fn start(sim: &mut Simulation, s: &UniaxialSettings, area: StressArea) -> Result<Self> {
        s.validate()?;
        let p = &sim.particles;
        if p.len() < 2 {
            return Err(GtmError::invalid(
                "specimen.particles",
                p.len(),
                "a uniaxial test needs a specimen",
            ));
        }
        let ext = CylinderExtent::of(p);
        let (centre, z_min, z_max) = (ext.centre, ext.z_min, ext.z_max);
        let gauges = StrainGauges::new(p, &ext, s.band_fraction, "uniaxial.band_fraction")?;
        let area_rule = area.resolve(ext.radius, "uniaxial.stress_area")?;
        let platen = frictionless_wall(s.platen_modulus_pa);
        let (bottom, top) = add_platens(sim, centre, z_min, z_max, WallMotion::Fixed, platen);
        sim.invalidate();
        Ok(UniaxialRun {
            settings: *s,
            bottom,
            top,
            z_min,
            z_max,
            h0: z_max - z_min,
            r0: ext.radius,
            gauges,
            area,
            area_rule,
            ea: Vec::new(),
            el: Vec::new(),
            sa: Vec::new(),
            gauge_ea: Vec::new(),
            log: SampleLog::new(sim),
            peak: 0.0,
            steps: 0,
            stop: None,
        })
    }

    /// Steps done so far.
    fn steps(&self) -> u64 {
        self.steps
    }

    /// Run at most `budget` more steps; returns whether the test has ended (post-peak stop or
    /// `max_steps`). `sim` must be the simulation the run was started on (or restored from the
    /// same checkpoint).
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
        let (bottom, top) = (self.bottom, self.top);
        let mut done = 0u64;
        while self.stop.is_none() && done < budget {
            if self.steps >= s.max_steps {
                self.stop = Some(StopReason::MaxSteps);
                break;
            }
            let v = ramped_speed(self.steps, s.ramp_steps, s.platen_speed_m_s);
            sim.walls[bottom].velocity = Vec3::new(0.0, 0.0, v);
            sim.walls[top].velocity = Vec3::new(0.0, 0.0, -v);
            sim.step()?;
            self.steps += 1;
            done += 1;
            if self.steps % s.sample_interval_steps != 0 {
                continue;
            }
            let zb = match sim.walls[bottom].shape {
                WallShape::Plane { point, .. } => point.z,
                _ => self.z_min,
            };
            let zt = match sim.walls[top].shape {
                WallShape::Plane { point, .. } => point.z,
                _ => self.z_max,
            };
            let axial = (self.h0 - (zt - zb)) / self.h0;
            let (gauge_axial, lateral) = self.gauges.read(&sim.particles);
            self.gauge_ea.push(gauge_axial);
            let radius = self.r0 * (1.0 - lateral);
            let area = self.area_rule.area(std::f64::consts::PI * radius * radius);
            let f = 0.5 * (sim.walls[bottom].force.z.abs() + sim.walls[top].force.z.abs());
            let stress = f / area;
            self.ea.push(axial);
            self.el.push(lateral);
            self.sa.push(stress);
            self.log.record(sim);
            self.peak = self.peak.max(stress);
            progress(self.steps, stress);
            // Post-peak only once the specimen has cracked (early-loading fluctuations are not a
            // peak).
            if self.peak > 0.0 && self.log.past_peak(&self.sa, s.stop_fraction) {
                self.stop = Some(StopReason::PostPeak);
            }
        }
        if self.stop.is_none() && self.steps >= s.max_steps {
            self.stop = Some(StopReason::MaxSteps);
        }
        Ok(self.stop.is_some())
    }

    /// The result of the test (of the steps run so far, if it has not ended: stop reason
    /// `max_steps`).
    ///
    /// # Errors
    /// A curve that cannot be formed (no sample yet).
    fn finish(self, _sim: &mut Simulation) -> Result<UniaxialResult> {
        let qs = self.log.quasi_static()?;
        let log = self.log;
        let curve = TestCurve::new(self.ea, self.el, self.sa, 0.0, log.cracks)?;
        let gauge_curve = TestCurve::new(
            self.gauge_ea,
            curve.lateral_strain().to_vec(),
            curve.axial_stress_pa().to_vec(),
            0.0,
            curve.crack_count().to_vec(),
        )?;
        Ok(UniaxialResult {
            curve,
            gauge_curve,
            time_s: log.times,
            sample_step: log.sample_step,
            force_means: log.means,
            quasi_static: qs,
            steps: self.steps,
            stop: self.stop.unwrap_or(StopReason::MaxSteps),
            initial_height_m: self.h0,
            initial_radius_m: self.r0,
            stress_area: self.area.used(&self.area_rule, self.r0, true),
        })
    }
}

impl LabResult for UniaxialResult {
    fn kind(&self) -> TestKind {
        TestKind::Uniaxial
    }

    crate::protocol::sample_series!();

    fn report(&self, ctx: &ReportContext, options: &ReportOptions) -> TestReport {
        TestReport::from_uniaxial(self, ctx, options)
    }

    /// The columns of a compression test, with a confining stress of 0.
    fn history(&self) -> SampleTable {
        compression_history(&self.curve, &self.gauge_curve, &vec![0.0; self.curve.len()])
    }

    fn figures(&self, report: &TestReport) -> TestFigures {
        compression_figures(&self.curve, "uniaxial", report)
    }

    fn stress_strain(&self) -> Option<StressStrain> {
        Some(compression_stress_strain(&self.curve))
    }
}
