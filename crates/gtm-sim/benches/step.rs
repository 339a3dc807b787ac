//! Contact-kernel and full-step benchmarks on the 36,500-sphere packing (radii uniform in
//! 0.35–0.58 mm, 25 × 25 × 50 mm box, `gtm_sim::reference_packings::relaxed_box_packing`, seed 42).
//!
//! * `kernel/{linear,parallel_bond,flat_joint_1x3}`: [`Simulation::compute_forces`] (every
//!   bucket's force pass and the gather, nothing moves) with all overlapping pairs frictional,
//!   parallel-bonded or flat-jointed (1 × 3). Throughput: contacts of that law.
//! * `step/{linear,flat_joint_1x3}/threads=N`: one full [`Simulation::step`] on N threads, each
//!   measured on a fresh copy of the same state. Throughput: contacts.
//!
//! `cargo xtask bench` prints the throughput in contacts per second. The particles are in
//! Morton order of 1.21 mm cells unless `GTM_BENCH_RANDOM_ORDER=1`.

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion, Throughput};
use gtm_contact::{BondStrength, FlatJointParams, ParallelBondParams};
use gtm_core::particles::ParticleStore;
use gtm_core::Vec3;
use gtm_sim::reference::{benchmark_granite, benchmark_settings};
use gtm_sim::reference_packings::relaxed_box_packing;
use gtm_sim::{BondCandidate, BondChoice, Simulation};
use std::time::Duration;

const MM: f64 = 1e-3;

fn base() -> Simulation {
    let (pos, rad) = relaxed_box_packing(
        36_500,
        Vec3::new(25.0, 25.0, 50.0) * MM,
        0.35 * MM,
        0.58 * MM,
        42,
        150,
    );
    let mut p = ParticleStore::new();
    for (x, r) in pos.iter().zip(&rad) {
        p.push(*x, *r, 2650.0, 0).unwrap();
    }
    // Specimens are stored in space-filling-curve order (cache locality of the contact loop);
    // set GTM_BENCH_RANDOM_ORDER=1 to measure the generation order instead.
    if std::env::var_os("GTM_BENCH_RANDOM_ORDER").is_none() {
        let perm = gtm_geom::space_filling_order(&p.pos, 1.21 * MM);
        p.permute(&perm);
    }
    let mat = benchmark_granite();
    let settings = benchmark_settings();
    Simulation::new(p, vec![mat], vec![], settings).unwrap()
}

fn strength() -> BondStrength {
    BondStrength::new(50e6, 174e6, 50f64.to_radians()).unwrap()
}

fn bonded(with_fj: bool) -> Simulation {
    let mut sim = base();
    let p = sim.particles.clone();
    sim.install_bonds(0.0, |c: &BondCandidate| {
        let (r1, r2) = (p.radius[c.i], p.radius[c.j]);
        let choice = if with_fj {
            BondChoice::FlatJoint(
                FlatJointParams::ball_ball(
                    &gtm_sim::reference::benchmark_flat_joint(strength(), 3),
                    r1,
                    r2,
                )
                .unwrap(),
            )
        } else {
            BondChoice::ParallelBond(
                ParallelBondParams::ball_ball(
                    c.linear,
                    &gtm_sim::reference::benchmark_parallel_bond(strength()),
                    r1,
                    r2,
                )
                .unwrap(),
            )
        };
        Ok(Some((choice, 0)))
    })
    .unwrap();
    sim
}

fn bench(c: &mut Criterion) {
    let lin = base();
    let pb = bonded(false);
    let fj = bonded(true);
    let n_lin = {
        let mut s = lin.clone();
        s.compute_forces().unwrap();
        s.active_contacts().0
    };
    let n_pb = pb.parallel_bonds().len();
    let n_fj = fj.flat_joints().len();
    eprintln!(
        "36,500 spheres: {n_lin} active frictional contacts ({} candidates), {n_pb} parallel bonds, {n_fj} flat joints",
        lin.linear_contacts().len()
    );
    let mut g = c.benchmark_group("kernel");
    g.sample_size(20).measurement_time(Duration::from_secs(4));
    for (name, sim, n) in [
        ("linear", &lin, n_lin),
        ("parallel_bond", &pb, n_pb),
        ("flat_joint_1x3", &fj, n_fj),
    ] {
        g.throughput(Throughput::Elements(n as u64));
        let mut s = sim.clone();
        g.bench_function(name, |b| b.iter(|| s.compute_forces().unwrap()));
    }
    g.finish();
    let mut g = c.benchmark_group("step");
    g.sample_size(10).measurement_time(Duration::from_secs(5));
    for (name, sim, n) in [("linear", &lin, n_lin), ("flat_joint_1x3", &fj, n_fj)] {
        g.throughput(Throughput::Elements(n as u64));
        for threads in [1usize, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            g.bench_with_input(
                BenchmarkId::new(name, format!("threads={threads}")),
                &threads,
                |b, _| {
                    b.iter_batched_ref(
                        || sim.clone(),
                        |s| pool.install(|| s.step().unwrap()),
                        BatchSize::LargeInput,
                    )
                },
            );
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
