//! Side-by-side timing of one full step of the 36,500-sphere linear-only packing (no bonds), used to
//! compare two versions of the engine. `cargo run --release -p gtm-sim --example linear_step_compare`.
use gtm_core::material::ContactMaterial;
use gtm_core::particles::ParticleStore;
use gtm_core::Vec3;
use gtm_geom::walls::WallShape;
use gtm_integrate::wall::WallMotion;
use gtm_sim::{SimSettings, Simulation, Wall};
use std::time::Instant;

fn main() {
    let mm = 1e-3;
    let n = 36_500;
    let size = Vec3::new(25.0, 25.0, 50.0) * mm;
    let (pos, radius) =
        gtm_geom::reference_packings::relaxed_box_packing(n, size, 0.35 * mm, 0.58 * mm, 42, 150);
    let mut p = ParticleStore::new();
    for (x, r) in pos.iter().zip(&radius) {
        p.push(*x, *r, 2650.0, 0).unwrap();
    }
    let perm = gtm_geom::space_filling_order(&p.pos, 1.21 * mm);
    p.permute(&perm);
    let mat = gtm_sim::reference::benchmark_granite();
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
