//! Times the force phase and the full step of the 36,500-sphere benchmark packing (a quick check
//! outside criterion; `cargo run --release -p gtm-sim --example profile_step`).
use gtm_core::particles::ParticleStore;
use gtm_core::Vec3;
use gtm_sim::reference::{benchmark_granite, benchmark_settings};
use gtm_sim::samples::relaxed_box_packing;
use gtm_sim::Simulation;
use std::time::Instant;

fn main() {
    let mm = 1e-3;
    let t = Instant::now();
    let np: usize = std::env::var("NP")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(36_500);
    let scale = (np as f64 / 36_500.0).cbrt();
    let (pos, rad) = relaxed_box_packing(
        np,
        Vec3::new(25.0, 25.0, 50.0) * mm * scale,
        0.35 * mm,
        0.58 * mm,
        42,
        150,
    );
    eprintln!("packing {:.2} s", t.elapsed().as_secs_f64());
    let mut p = ParticleStore::new();
    for (x, r) in pos.iter().zip(&rad) {
        p.push(*x, *r, 2650.0, 0).unwrap();
    }
    if std::env::var_os("RANDOM_ORDER").is_none() {
        let perm = gtm_geom::space_filling_order(&p.pos, 1.2 * mm);
        p.permute(&perm);
        eprintln!("morton order");
    }
    let mat = benchmark_granite();
    let settings = benchmark_settings();
    let t = Instant::now();
    let mut sim = Simulation::new(p, vec![mat], vec![], settings).unwrap();
    eprintln!(
        "new {:.3} s, {} candidates",
        t.elapsed().as_secs_f64(),
        sim.linear_contacts().len()
    );
    let n: usize = std::env::var("N")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(50);
    let t = Instant::now();
    for _ in 0..n {
        sim.compute_forces().unwrap();
    }
    eprintln!(
        "compute_forces {:.3} ms",
        t.elapsed().as_secs_f64() * 1e3 / n as f64
    );
    let steps: usize = std::env::var("STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(n);
    let t = Instant::now();
    for _ in 0..steps {
        sim.step().unwrap();
    }
    eprintln!(
        "step {:.3} ms, rebuilds {}",
        t.elapsed().as_secs_f64() * 1e3 / n as f64,
        sim.rebuilds
    );
}
