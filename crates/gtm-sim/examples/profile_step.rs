//! Times the force phase and the full step of the 36,500-sphere benchmark packing (a quick check
//! outside criterion; `cargo run --release -p gtm-sim --example profile_step`).
use gtm_sim::reference::{
    benchmark_box_packing, benchmark_granite, benchmark_particles, benchmark_settings,
};
use gtm_sim::Simulation;
use std::time::Instant;

fn main() {
    let t = Instant::now();
    let np: usize = std::env::var("NP")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(36_500);
    let (pos, rad) = benchmark_box_packing(np);
    eprintln!("packing {:.2} s", t.elapsed().as_secs_f64());
    let morton = std::env::var_os("RANDOM_ORDER").is_none();
    let p = benchmark_particles(&pos, &rad, morton);
    if morton {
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
