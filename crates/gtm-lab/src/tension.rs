//! Direct tension protocol (physics.md §5; Zhao Fig. 7) as a state machine over a [`Simulation`].
//!
//! * The particles whose centres lie within `grip_thickness_m` of either end face (z) are the grips
//!   (Zhao: 2.5 mm discs). They get prescribed motion: a linear velocity ramp over `ramp_steps`,
//!   then `grip_speed_m_s` each, pulling apart along z; their spin is held at zero.
//! * Tensile stress (tension-positive) `σ_t = ½(−F_top,z + F_bottom,z) / A0`, with `F` the
//!   resultant contact force the specimen exerts on each grip (the grip reaction) and `A0 = π R0²`
//!   the initial cross-section (the section barely changes before a brittle tensile failure).
//! * Axial strain, extension-positive: `ε = (ΔL_grips)/L0`, `L0` the initial distance between the
//!   inner faces of the grips.
//! * Stops once at least one bond broke and the post-peak stress fell below `stop_fraction` of
//!   the peak, or at `max_steps`. The peak is the tensile strength.

use crate::analysis::{post_peak_below, quasi_static, QuasiStatic, DEFAULT_QUASI_STATIC_LIMIT};
use crate::extent::{ramped_speed, CylinderExtent};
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
    /// Initial cross-section `π R0²` used for the stress \[m²\].
    pub area_m2: Real,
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
pub fn run_direct_tension(
    sim: &mut Simulation,
    s: &TensionSettings,
    mut progress: impl FnMut(u64, Real),
) -> Result<TensionResult> {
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
    let area = std::f64::consts::PI * rho_max * rho_max;
    for &i in bottom.iter().chain(top.iter()) {
        sim.particles.motion[i] = Motion::Prescribed;
        sim.particles.vel[i] = Vec3::ZERO;
        sim.particles.omega[i] = Vec3::ZERO;
    }
    let breaks0 = sim.breaks.total();
    let (mut strain, mut stress, mut cracks, mut means) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut times, mut sample_step) = (Vec::new(), Vec::new());
    let mut opening = 0.0;
    let mut stop = StopReason::MaxSteps;
    let mut steps = 0u64;
    while steps < s.max_steps {
        let v = ramped_speed(steps, s.ramp_steps, s.grip_speed_m_s);
        for &i in &bottom {
            sim.particles.vel[i] = Vec3::new(0.0, 0.0, -v);
        }
        for &i in &top {
            sim.particles.vel[i] = Vec3::new(0.0, 0.0, v);
        }
        sim.step()?;
        opening += 2.0 * v * sim.dt;
        steps += 1;
        if steps % s.sample_interval_steps != 0 {
            continue;
        }
        let pp = &sim.particles;
        let f_bottom: Real = bottom.iter().map(|&i| pp.force[i].z).sum();
        let f_top: Real = top.iter().map(|&i| pp.force[i].z).sum();
        let sigma = 0.5 * (f_bottom - f_top) / area;
        strain.push(opening / l0);
        stress.push(sigma);
        cracks.push(sim.breaks.total() - breaks0);
        times.push(sim.time);
        sample_step.push(sim.step);
        means.push(sim.force_means());
        progress(steps, sigma);
        if cracks.last().is_some_and(|&c| c > 0) && post_peak_below(&stress, s.stop_fraction) {
            stop = StopReason::PostPeak;
            break;
        }
    }
    let (fu, fc): (Vec<Real>, Vec<Real>) = means.iter().copied().unzip();
    let qs = quasi_static(&fu, &fc, DEFAULT_QUASI_STATIC_LIMIT)?;
    let ts = stress.iter().copied().fold(0.0, Real::max);
    Ok(TensionResult {
        strain,
        stress_pa: stress,
        crack_count: cracks,
        time_s: times,
        force_means: means,
        sample_step,
        area_m2: area,
        free_length_m: l0,
        tensile_strength_pa: ts,
        quasi_static: qs,
        steps,
        stop,
        grip_particles: (bottom.len(), top.len()),
    })
}
