//! The critical time step: estimate against the measured instability threshold of a spring chain,
//! and refusal of steps above the stable limit.

mod common;

use gtm_core::particles::{Motion, ParticleStore};
use gtm_core::rng::rng_from_seed;
use gtm_core::{GtmError, Vec3};
use gtm_sim::{SimSettings, Simulation};
use rand::RngExt;

const N: usize = 20;
const R: f64 = 1e-3;

/// A straight chain of `N` touching spheres along x, each pair overlapping by 1 µm, the two end
/// spheres held fixed; the interior spheres get small random axial velocities.
fn chain(settings: SimSettings) -> Result<Simulation, GtmError> {
    let mut p = ParticleStore::new();
    let spacing = 2.0 * R - 1e-6;
    for i in 0..N {
        p.push(Vec3::new(i as f64 * spacing, 0.0, 0.0), R, 2650.0, 0)?;
    }
    p.motion[0] = Motion::Prescribed;
    p.motion[N - 1] = Motion::Prescribed;
    let mut rng = rng_from_seed(3);
    for i in 1..N - 1 {
        p.vel[i] = Vec3::new(rng.random_range(-1e-3..1e-3), 0.0, 0.0);
    }
    // kratio 4: the normal springs set the translational limit, rotations are not excited.
    Simulation::new(p, vec![common::material(1e9, 4.0, 0.5)], vec![], settings)
}

/// True when the chain stays bounded over 4000 steps at `factor` times the estimate.
fn stable_at(factor: f64) -> bool {
    let base = chain(SimSettings::default()).unwrap();
    let dt = factor * base.dt_critical;
    let settings = SimSettings {
        fixed_timestep_s: Some(dt),
        allow_above_stable_limit: true,
        track_energy: true,
        ..Default::default()
    };
    let mut sim = chain(settings).unwrap();
    sim.step().unwrap();
    let e0 = sim.energy.kinetic + sim.energy.strain;
    for _ in 0..4000 {
        if sim.step().is_err() {
            return false;
        }
    }
    let e = sim.energy.kinetic + sim.energy.strain;
    e.is_finite() && e < 100.0 * e0
}

#[test]
fn estimate_is_within_ten_percent_of_the_chain_threshold() {
    let sim = chain(SimSettings::default()).unwrap();
    // The estimate for an interior sphere with two springs: √(2m/2kn) = √(m/kn).
    let m = sim.particles.mass[1];
    let kn = std::f64::consts::PI * R * R * 1e9 / (2.0 * R);
    approx::assert_relative_eq!(sim.dt_critical, (m / kn).sqrt(), max_relative = 1e-12);
    // Bisection on the factor between a stable and an unstable one.
    let (mut lo, mut hi) = (0.5, 2.0);
    assert!(stable_at(lo) && !stable_at(hi));
    for _ in 0..12 {
        let mid = 0.5 * (lo + hi);
        if stable_at(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let threshold = 0.5 * (lo + hi);
    eprintln!("chain instability threshold: {threshold:.4} x estimate");
    // Closed form for a fixed-end chain of 18 free masses: dt = √(m/k) / sin(18π/38) = 1.0034 √(m/k).
    assert!(
        (threshold - 1.0).abs() < 0.1,
        "measured threshold at {threshold} x estimate"
    );
}

#[test]
fn a_step_above_the_stable_limit_is_refused() {
    let sim = chain(SimSettings::default()).unwrap();
    let dtc = sim.dt_critical;
    let err = chain(SimSettings {
        fixed_timestep_s: Some(1.5 * dtc),
        ..Default::default()
    })
    .unwrap_err();
    assert!(matches!(err, GtmError::TimestepTooLarge { .. }), "{err}");
    assert!(err.to_string().contains("stable limit"), "{err}");
    let err = chain(SimSettings {
        timestep_factor: 1.2,
        ..Default::default()
    })
    .unwrap_err();
    assert!(err.to_string().contains("run.timestep_factor"), "{err}");
}

#[test]
fn a_run_far_above_the_limit_stops_with_an_error_not_nan() {
    let sim = chain(SimSettings::default()).unwrap();
    let mut sim2 = chain(SimSettings {
        fixed_timestep_s: Some(3.0 * sim.dt_critical),
        allow_above_stable_limit: true,
        ..Default::default()
    })
    .unwrap();
    let mut failed = None;
    for _ in 0..100_000 {
        if let Err(e) = sim2.step() {
            failed = Some(e);
            break;
        }
    }
    let e = failed.expect("the unstable run must stop with an error");
    match e {
        GtmError::Unstable { particle, step, .. } => {
            assert!(particle < N && step > 0);
        }
        other => panic!("unexpected error {other}"),
    }
    assert!(sim2.particles.pos.iter().all(|x| x.is_finite()));
}

/// Above the stable limit (allowed), a damped run stops with `Unstable` before any NaN, and the
/// energy ledger, strain energy included, is kept although `track_energy` is off (the energy
/// watch of `Simulation::step`; the chain diverges within 60 steps, so here the displacement
/// guard fires first — the lab case at twice the limit, where the energy balance opens slowly,
/// is in `cargo xtask stability`).
#[test]
fn a_damped_run_above_the_limit_is_an_error_and_keeps_the_ledger() {
    let sim = chain(SimSettings::default()).unwrap();
    let mut s = chain(SimSettings {
        fixed_timestep_s: Some(1.2 * sim.dt_critical),
        allow_above_stable_limit: true,
        local_damping: 0.3,
        ..Default::default()
    })
    .unwrap();
    assert!(!s.settings.track_energy);
    let mut failed = None;
    for _ in 0..100_000 {
        if let Err(e) = s.step() {
            failed = Some(e);
            break;
        }
    }
    let e = failed.expect("the run must stop with an error");
    assert!(matches!(e, GtmError::Unstable { .. }), "{e}");
    assert!(s.particles.pos.iter().all(|x| x.is_finite()));
    assert!(
        s.energy.reference.is_some(),
        "the ledger is kept above the limit"
    );
    // ... with the strain energy of the contacts (the force pass sums it above the limit too:
    // without it the energy watch would see the work done on the springs as a leak).
    assert!(s.energy.strain > 0.0, "strain {}", s.energy.strain);
}
