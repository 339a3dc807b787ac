//! Servo-controlled compaction to equilibrium, determinism across thread counts and across a
//! checkpoint/restore.

mod common;

use gtm_core::material::ContactMaterial;
use gtm_core::Vec3;
use gtm_geom::walls::WallShape;
use gtm_integrate::wall::WallMotion;
use gtm_sim::{SimSettings, Simulation, Wall};

const TARGET: f64 = 2e5;

fn servo_box(l: f64) -> Vec<Wall> {
    let wm = ContactMaterial {
        effective_modulus: 1e9,
        stiffness_ratio: 1.5,
        friction: 0.0,
        normal_damping_ratio: 0.0,
        shear_damping_ratio: 0.0,
    };
    let motion = WallMotion::Servo {
        target_stress_pa: TARGET,
        relaxation: 0.5,
        max_speed_m_s: 0.5,
    };
    let mut walls = Vec::new();
    for k in 0..3 {
        let mut n = Vec3::ZERO;
        n[k] = 1.0;
        let lo = Vec3::splat(-0.2 * l);
        let hi = Vec3::splat(1.2 * l);
        walls.push(Wall::new(
            format!("lo{k}"),
            WallShape::Plane {
                point: lo,
                normal: n,
            },
            motion,
            wm,
        ));
        walls.push(Wall::new(
            format!("hi{k}"),
            WallShape::Plane {
                point: hi,
                normal: -n,
            },
            motion,
            wm,
        ));
    }
    walls
}

fn packing(threads_seed: u64) -> Simulation {
    let l = 4.5e-3;
    let p = common::cloud(300, l, 0.25e-3, 0.35e-3, threads_seed);
    let settings = SimSettings {
        timestep_factor: 0.5,
        local_damping: 0.7,
        ..Default::default()
    };
    let mat = common::material(1e9, 1.5, 0.3);
    Simulation::new(p, vec![mat], servo_box(l), settings).unwrap()
}

#[test]
fn servo_compaction_reaches_equilibrium_at_the_target_stress() {
    let mut sim = packing(21);
    let mut done = false;
    for _ in 0..300 {
        sim.run(500).unwrap();
        let ok_stress = sim
            .walls
            .iter()
            .all(|w| (w.stress() - TARGET).abs() <= 0.01 * TARGET);
        if ok_stress && sim.unbalanced_force_ratio() < 1e-5 {
            done = true;
            break;
        }
    }
    let stresses: Vec<f64> = sim.walls.iter().map(|w| w.stress()).collect();
    assert!(
        done,
        "after {} steps: ratio {:e}, stresses {stresses:?}",
        sim.step,
        sim.unbalanced_force_ratio()
    );
    eprintln!(
        "servo equilibrium after {} steps: ratio {:e}, stresses {stresses:?}",
        sim.step,
        sim.unbalanced_force_ratio()
    );
}

fn state_bits(sim: &Simulation) -> Vec<u64> {
    let p = &sim.particles;
    let mut v = Vec::new();
    for i in 0..p.len() {
        for x in [p.pos[i], p.vel[i], p.omega[i], p.force[i]] {
            v.extend(x.to_array().map(f64::to_bits));
        }
    }
    for w in &sim.walls {
        v.extend(w.force.to_array().map(f64::to_bits));
        v.push(w.position_coordinate().to_bits());
    }
    v
}

/// 5832 spheres (6 particle chunks, ~17 contact chunks of the parallel loops) in a servo box.
fn big_packing() -> Simulation {
    let r = 0.3e-3;
    let n = 18;
    let p = common::lattice(n, r, 8);
    let l = n as f64 * 1.9 * r + 0.2 * r;
    let settings = SimSettings {
        timestep_factor: 0.5,
        local_damping: 0.7,
        ..Default::default()
    };
    let mat = common::material(1e9, 1.5, 0.3);
    let mut walls = servo_box(l / 1.4);
    // servo_box puts its planes at -0.2 l' and 1.2 l' with l' = l/1.4: a box of side l around [−0.2 l', ...].
    for w in walls.iter_mut() {
        w.shape.translate(Vec3::splat(0.2 * l / 1.4 - 0.05 * r));
    }
    Simulation::new(p, vec![mat], walls, settings).unwrap()
}

fn run_with_threads(threads: usize, steps: u64) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut sim = big_packing();
        assert!(sim.linear_contacts().len() > 4 * gtm_integrate::CHUNK);
        sim.run(steps).unwrap();
        state_bits(&sim)
    })
}

#[test]
fn bit_identical_for_one_and_two_threads() {
    let a = run_with_threads(1, 1000);
    let b = run_with_threads(2, 1000);
    assert!(a == b, "results differ between 1 and 2 threads");
}

#[test]
fn bit_identical_after_checkpoint_and_restore() {
    let mut straight = big_packing();
    straight.run(1000).unwrap();
    let mut first = big_packing();
    first.run(500).unwrap();
    let bytes = first.checkpoint().unwrap();
    drop(first);
    let mut restored = Simulation::from_checkpoint(&bytes).unwrap();
    restored.run(500).unwrap();
    assert_eq!(restored.step, straight.step);
    assert!(
        state_bits(&restored) == state_bits(&straight),
        "restored run differs"
    );
    // A corrupt checkpoint is an error, not a panic.
    assert!(Simulation::from_checkpoint(&bytes[..bytes.len() / 2]).is_err());
}
