//! Objectivity of the stored shear force (docs/physics.md §0): a sheared pair turned rigidly keeps its
//! shear force, which turns with the pair; the Coulomb cap holds exactly while sliding.

mod common;

use approx::assert_relative_eq;
use gtm_core::particles::{Motion, ParticleStore};
use gtm_core::{Quat, Vec3};
use gtm_sim::{SimSettings, Simulation};

fn sheared_pair(friction: f64) -> Simulation {
    let r = 1e-3;
    let mut p = ParticleStore::new();
    // Overlap 20 µm along x (the polygonal rigid rotation below opens the pair by ~2.4 µm).
    p.push(Vec3::new(-(r - 1e-5), 0.0, 0.0), r, 2650.0, 0)
        .unwrap();
    p.push(Vec3::new(r - 1e-5, 0.0, 0.0), r, 2650.0, 0).unwrap();
    p.motion = vec![Motion::Prescribed; 2];
    let settings = SimSettings {
        fixed_timestep_s: Some(1e-8),
        ..Default::default()
    };
    Simulation::new(
        p,
        vec![common::material(1e9, 2.0, friction)],
        vec![],
        settings,
    )
    .unwrap()
}

fn shear_force(sim: &Simulation) -> Vec3 {
    // Force on piece 2 minus its normal part.
    let o = sim.contact_outputs()[0];
    let d = sim.particles.pos[1] - sim.particles.pos[0];
    let n = d.normalize();
    o.force - n * o.force.dot(n)
}

/// Apply a rigid rotation at rate `omega` about the pair centre for `steps` steps, resetting the
/// velocities each step to the rigid field `v = Ω × (x − c)`.
fn rotate(sim: &mut Simulation, omega: Vec3, steps: usize) {
    for _ in 0..steps {
        let c = 0.5 * (sim.particles.pos[0] + sim.particles.pos[1]);
        for i in 0..2 {
            sim.particles.vel[i] = omega.cross(sim.particles.pos[i] - c);
            sim.particles.omega[i] = omega;
        }
        sim.step().unwrap();
    }
}

fn build_shear(sim: &mut Simulation) -> Vec3 {
    // Slide piece 2 along y, piece 1 along −y, for 100 steps.
    sim.particles.vel[0] = Vec3::new(0.0, -1e-3, 0.0);
    sim.particles.vel[1] = Vec3::new(0.0, 1e-3, 0.0);
    sim.run(100).unwrap();
    sim.particles.vel = vec![Vec3::ZERO; 2];
    sim.step().unwrap();
    shear_force(sim)
}

#[test]
fn shear_force_turns_with_a_rigidly_rotated_pair() {
    let mut sim = sheared_pair(10.0);
    let fs0 = build_shear(&mut sim);
    assert!(fs0.length() > 0.0);
    assert!(
        fs0.y < 0.0,
        "restoring: piece 2 moved +y, force on it is −y"
    );
    let d0 = sim.particles.pos[1] - sim.particles.pos[0];
    let phi0 = d0.y.atan2(d0.x);
    // Turn 90° about z over 1000 steps.
    let steps = 1000;
    let rate = std::f64::consts::FRAC_PI_2 / (steps as f64 * sim.dt);
    rotate(&mut sim, Vec3::new(0.0, 0.0, rate), steps);
    sim.particles.vel = vec![Vec3::ZERO; 2];
    sim.particles.omega = vec![Vec3::ZERO; 2];
    sim.step().unwrap();
    let fs1 = shear_force(&sim);
    assert_relative_eq!(fs1.length(), fs0.length(), max_relative = 1e-9);
    // The pair turned by the angle its axis actually turned (polygonal steps): compare with it.
    let d = sim.particles.pos[1] - sim.particles.pos[0];
    let phi = d.y.atan2(d.x);
    let expected = Quat::from_rotation_z(phi - phi0) * fs0;
    assert!(
        (fs1 - expected).length() <= 1e-9 * fs0.length(),
        "{fs1:?} vs {expected:?}"
    );
    assert_relative_eq!(phi, std::f64::consts::FRAC_PI_2, max_relative = 1e-5);
}

#[test]
fn shear_force_twirls_with_spin_about_the_normal() {
    let mut sim = sheared_pair(10.0);
    let fs0 = build_shear(&mut sim);
    // Spin both pieces about the contact normal (x): the pair does not move, the force turns.
    let steps = 1000;
    let angle = 1.0;
    let rate = angle / (steps as f64 * sim.dt);
    rotate(&mut sim, Vec3::new(rate, 0.0, 0.0), steps);
    sim.particles.omega = vec![Vec3::ZERO; 2];
    sim.particles.vel = vec![Vec3::ZERO; 2];
    sim.step().unwrap();
    let fs1 = shear_force(&sim);
    let expected = Quat::from_rotation_x(angle) * fs0;
    assert!(
        (fs1 - expected).length() <= 1e-9 * fs0.length(),
        "{fs1:?} vs {expected:?}"
    );
}

#[test]
fn coulomb_cap_holds_exactly_while_sliding() {
    let mu = 0.3;
    let mut sim = sheared_pair(mu);
    sim.particles.vel[0] = Vec3::new(0.0, -1e-1, 0.0);
    sim.particles.vel[1] = Vec3::new(0.0, 1e-1, 0.0);
    sim.run(10_000).unwrap();
    // The law's own state, in the contact frame of the last force pass.
    let st = sim.linear_contacts().state[0];
    assert!(st.slipping);
    assert!(st.normal_force > 0.0);
    assert_relative_eq!(
        st.shear_force.length(),
        mu * st.normal_force,
        max_relative = 1e-14
    );
    // The force handed to the particles agrees (normal from the pre-step positions).
    let o = sim.contact_outputs()[0];
    assert_relative_eq!(
        o.force.length(),
        st.normal_force * (1.0 + mu * mu).sqrt(),
        max_relative = 1e-12
    );
}
