//! Energy conservation and the energy balance (docs/physics.md §4; docs/energy.md).

mod common;

use gtm_core::material::ContactMaterial;
use gtm_core::rng::rng_from_seed;
use gtm_core::Vec3;
use gtm_geom::walls::WallShape;
use gtm_integrate::wall::WallMotion;
use gtm_sim::{SimSettings, Simulation, Wall};
use rand::RngExt;

fn box_walls(l: f64, friction: f64, speed: f64) -> Vec<Wall> {
    let wm = ContactMaterial {
        effective_modulus: 1e9,
        stiffness_ratio: 1.5,
        friction,
        normal_damping_ratio: 0.0,
        shear_damping_ratio: 0.0,
    };
    let mut walls = Vec::new();
    for k in 0..3 {
        let mut n = Vec3::ZERO;
        n[k] = 1.0;
        let motion = |dir: Vec3| {
            if speed > 0.0 {
                WallMotion::Velocity {
                    velocity_m_s: dir * speed,
                }
            } else {
                WallMotion::Fixed
            }
        };
        walls.push(Wall::new(
            format!("lo{k}"),
            WallShape::Plane {
                point: Vec3::ZERO,
                normal: n,
            },
            motion(n),
            wm,
        ));
        walls.push(Wall::new(
            format!("hi{k}"),
            WallShape::Plane {
                point: Vec3::splat(l),
                normal: -n,
            },
            motion(-n),
            wm,
        ));
    }
    walls
}

/// A dense packing of 300 spheres in a box of fixed walls, settled with local damping 0.7 until
/// the unbalanced-force ratio is small; then damping is switched off (or set to `damping`), the
/// walls are given `wall_speed` toward the particles, and the energy ledger is restarted.
fn settled_packing(friction: f64, damping: f64, wall_speed: f64, kick: f64) -> Simulation {
    let l = 3.9e-3;
    let p = common::cloud(300, l, 0.25e-3, 0.35e-3, 11);
    let settings = SimSettings {
        timestep_factor: 0.3,
        local_damping: 0.7,
        track_energy: true,
        ..Default::default()
    };
    let mat = common::material(1e9, 1.5, friction);
    let mut sim = Simulation::new(p, vec![mat], box_walls(l, friction, 0.0), settings).unwrap();
    for _ in 0..40 {
        sim.run(1000).unwrap();
        if sim.unbalanced_force_ratio() < 1e-4 {
            break;
        }
    }
    assert!(
        sim.unbalanced_force_ratio() < 1e-4,
        "settled: {}",
        sim.unbalanced_force_ratio()
    );
    sim.settings.local_damping = damping;
    for w in sim.walls.iter_mut() {
        if wall_speed > 0.0 {
            let n = w.inward_normal().unwrap();
            w.motion = WallMotion::Velocity {
                velocity_m_s: n * wall_speed,
            };
            w.velocity = n * wall_speed;
        }
    }
    let mut rng = rng_from_seed(5);
    for v in sim.particles.vel.iter_mut() {
        *v = Vec3::new(
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
            rng.random_range(-1.0..1.0),
        ) * kick;
    }
    sim.energy = Default::default();
    sim
}

/// Without friction and damping the energy of the scheme, `KE + U − ½Δt ΣF·v`, stays constant.
#[test]
fn frictionless_packing_conserves_energy() {
    // A kick of 0.1 m/s: the kinetic energy is ~1e-4 of the stored strain energy, enough to make
    // contacts open and close (at 0.3 m/s the drift is ~1e-6, at 0.01 m/s ~5e-11).
    let mut sim = settled_packing(0.0, 0.0, 0.0, 0.1);
    sim.step().unwrap();
    let h0 = sim.energy.mechanical();
    let (contacts, _) = sim.active_contacts();
    assert!(contacts > 300, "dense: {contacts} contacts");
    assert!(sim.energy.kinetic > 1e-5 * h0, "the packing vibrates");
    let mut worst: f64 = 0.0;
    for _ in 0..20_000 {
        sim.step().unwrap();
        worst = worst.max((sim.energy.mechanical() - h0).abs() / h0);
    }
    eprintln!("frictionless packing: worst relative drift of H over 20,000 steps {worst:e}");
    assert!(worst < 1e-6, "worst relative energy drift {worst:e}");
}

/// With friction, local damping and walls doing work, `H − H0 + D − W` stays within 1e-6 of the
/// work done.
#[test]
fn energy_balance_closes_with_friction_damping_and_moving_walls() {
    let mut sim = settled_packing(0.5, 0.3, 1e-3, 2e-3);
    for _ in 0..20_000 {
        sim.step().unwrap();
    }
    let e = sim.energy;
    assert!(e.wall_work > 0.0, "walls compress: {e:?}");
    assert!(e.slip > 0.0 && e.damping > 0.0, "{e:?}");
    let scale = e.external_work().abs() + e.dissipated();
    let rel = e.balance_error().abs() / scale;
    eprintln!(
        "friction + damping + walls: balance error {:e} J of {scale:e} J ({rel:e})",
        e.balance_error()
    );
    assert!(
        rel < 1e-6,
        "balance error {:e} J of {scale:e} J ({rel:e}); {e:?}",
        e.balance_error()
    );
}
