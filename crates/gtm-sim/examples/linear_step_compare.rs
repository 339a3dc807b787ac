//! Side-by-side timing of one full step of the 36,500-sphere linear-only packing (no bonds), used to
//! compare two versions of the engine. `cargo run --release -p gtm-sim --example linear_step_compare`.
use gtm_core::material::{ContactMaterial, Material};
use gtm_core::particles::ParticleStore;
use gtm_core::rng::rng_from_seed;
use gtm_core::Vec3;
use gtm_geom::neighbour::{BroadPhaseKind, NeighbourList};
use gtm_geom::walls::WallShape;
use gtm_integrate::wall::WallMotion;
use gtm_sim::{SimSettings, Simulation, Wall};
use rand::RngExt;
use std::time::Instant;

fn main() {
    let mm = 1e-3;
    let n = 36_500;
    let size = Vec3::new(25.0, 25.0, 50.0) * mm;
    let mut rng = rng_from_seed(42);
    let radius: Vec<f64> = (0..n)
        .map(|_| rng.random_range(0.35 * mm..=0.58 * mm))
        .collect();
    let mut pos: Vec<Vec3> = (0..n)
        .map(|_| {
            Vec3::new(
                rng.random_range(0.0..size.x),
                rng.random_range(0.0..size.y),
                rng.random_range(0.0..size.z),
            )
        })
        .collect();
    let mut nl = NeighbourList::new(BroadPhaseKind::CellGrid, 0.0);
    for _ in 0..150 {
        nl.rebuild(&pos, &radius);
        let mut disp = vec![Vec3::ZERO; n];
        for &[i, j] in nl.candidates() {
            let (i, j) = (i as usize, j as usize);
            let d = pos[j] - pos[i];
            let dist = d.length();
            let ov = radius[i] + radius[j] - dist;
            if ov > 0.0 && dist > 0.0 {
                let push = d * (0.5 * ov / dist);
                disp[i] -= push;
                disp[j] += push;
            }
        }
        for ((p, d), &r) in pos.iter_mut().zip(&disp).zip(&radius) {
            *p = (*p + *d).clamp(Vec3::splat(r), size - Vec3::splat(r));
        }
    }
    let mut p = ParticleStore::new();
    for (x, r) in pos.iter().zip(&radius) {
        p.push(*x, *r, 2650.0, 0).unwrap();
    }
    let perm = gtm_geom::space_filling_order(&p.pos, 1.21 * mm);
    p.permute(&perm);
    let mat = Material {
        name: "g".into(),
        density_kg_m3: 2650.0,
        effective_modulus_pa: 58e9,
        stiffness_ratio: 1.0,
        friction: 0.6,
        normal_damping_ratio: 0.0,
        shear_damping_ratio: 0.0,
    };
    let wm = ContactMaterial::of(&mat);
    let mut walls = Vec::new();
    for k in 0..3 {
        let mut nrm = Vec3::ZERO;
        nrm[k] = 1.0;
        walls.push(Wall::new(
            format!("lo{k}"),
            WallShape::Plane {
                point: Vec3::ZERO,
                normal: nrm,
            },
            WallMotion::Fixed,
            wm,
        ));
        walls.push(Wall::new(
            format!("hi{k}"),
            WallShape::Plane {
                point: size,
                normal: -nrm,
            },
            WallMotion::Fixed,
            wm,
        ));
    }
    let settings = SimSettings {
        local_damping: 0.7,
        skin_m: Some(0.05 * mm),
        ..Default::default()
    };
    let mut sim = Simulation::new(p, vec![mat], walls, settings).unwrap();
    sim.run(20).unwrap();
    let mut times = Vec::new();
    for _ in 0..200 {
        let t = Instant::now();
        sim.step().unwrap();
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(|a, b| a.partial_cmp(b).unwrap());
    println!(
        "median step {:.3} ms, p10 {:.3} ms, rebuilds {}",
        times[100], times[20], sim.rebuilds
    );
}
