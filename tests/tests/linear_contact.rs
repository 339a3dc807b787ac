//! Verification of the linear contact and the integrator against closed-form answers.

mod common;

use approx::assert_relative_eq;
use gtm_core::particles::ParticleStore;
use gtm_core::Vec3;
use gtm_sim::{SimSettings, Simulation};
use std::f64::consts::PI;

/// Two equal spheres meeting head-on without damping: the contact lasts `π √(m*/kn)` and they
/// rebound with the approach speed.
#[test]
fn head_on_collision_duration_and_rebound() {
    let r = 1e-3;
    let mat = common::material(1e9, 1.0, 0.0);
    let mut p = ParticleStore::new();
    p.push(Vec3::new(-(r + 5e-8), 0.0, 0.0), r, 2650.0, 0)
        .unwrap();
    p.push(Vec3::new(r + 5e-8, 0.0, 0.0), r, 2650.0, 0).unwrap();
    let v0 = 0.05;
    p.vel[0] = Vec3::new(v0, 0.0, 0.0);
    p.vel[1] = Vec3::new(-v0, 0.0, 0.0);
    let m = p.mass[0];
    let kn = PI * r * r * 1e9 / (2.0 * r);
    let duration = PI * (0.5 * m / kn).sqrt();
    let settings = SimSettings {
        fixed_timestep_s: Some(duration / 20_000.0),
        ..Default::default()
    };
    let mut sim = Simulation::new(p, vec![mat], vec![], settings).unwrap();
    let mut steps_in_contact = 0u64;
    let mut separated_after_contact = false;
    for _ in 0..200_000 {
        sim.step().unwrap();
        let (a, _) = sim.active_contacts();
        if a > 0 {
            steps_in_contact += 1;
        } else if steps_in_contact > 0 {
            separated_after_contact = true;
            break;
        }
    }
    assert!(separated_after_contact);
    let measured = steps_in_contact as f64 * sim.dt;
    assert_relative_eq!(measured, duration, max_relative = 5e-3);
    let v1 = sim.particles.vel[0].x;
    assert_relative_eq!(-v1, v0, max_relative = 1e-6);
    assert_relative_eq!(sim.particles.vel[1].x, v0, max_relative = 1e-6);
}
