//! Full-step benchmarks of the scenes the lab tests run, at 1 and 2 threads.
//!
//! * `lab_step/textured_paper/threads=N`: 100 steps of the uniaxial protocol
//!   ([`gtm_lab::LabTest::advance`] of [`UniaxialRun`]: platens, sampling, crack log, post-peak
//!   check) on the paper-size (25 × 50 mm) Lac du Bonnet specimen, seed 1, default settings:
//!   flat joints `1 × 3` inside grains, parallel bonds on grain boundaries, frictional
//!   candidates, two platens. The run is started and ramped for 2,500 steps once, then every
//!   sample continues from a copy of that loaded state. The specimen comes from the specimen cache (`GTM_BENCH_CACHE`, default
//!   `runs/cache` at the workspace root, the same cache as `gtm ucs --size paper`); it is generated
//!   there on the first run (minutes). `GTM_BENCH_SIZE=small` uses the 10 × 20 mm specimen.
//! * `lab_step/csv_fj1x1/threads=N`: 100 [`Simulation::step`]s of a 36,500-sphere box packing
//!   written to and read back from a particle CSV (`x,y,z,r`), every pair with a gap below
//!   0.02 × the mean radius bonded by a `1 × 1` flat joint (the bond rule of the YADE
//!   comparison, docs/performance.md).
//!
//! Throughput: contact updates per step (every contact of every bucket the force pass visits:
//! bonds, frictional candidates, wall contacts) × 100 steps. `cargo xtask bench lab_step` prints
//! contacts per second.

use criterion::{criterion_group, criterion_main, BatchSize, BenchmarkId, Criterion, Throughput};
use gtm_contact::{BondStrength, FlatJointParams};
use gtm_core::particles::ParticleStore;
use gtm_core::Vec3;
use gtm_io::particles_csv::{read_particles_csv, write_particles_csv};
use gtm_jobs::lab::specimen_cached;
use gtm_lab::{LabTest, StressArea, UniaxialRun, UniaxialSettings};
use gtm_sim::reference::{benchmark_granite, benchmark_settings};
use gtm_sim::reference_packings::relaxed_box_packing;
use gtm_sim::{BondChoice, Simulation};
use gtm_texture::rock::LAC_DU_BONNET_RON;
use gtm_texture::{Rock, SpecimenSpec, Vessel};
use std::path::PathBuf;
use std::time::Duration;

const STEPS: u64 = 100;

fn workspace_root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Every contact the force pass visits in one step.
fn contact_updates(sim: &Simulation) -> u64 {
    (sim.linear_contacts().len()
        + sim.wall_contacts().len()
        + sim.parallel_bonds().len()
        + sim.flat_joints().len()) as u64
}

/// The paper-size (or small) textured specimen with a started, ramped uniaxial run.
fn textured() -> (Simulation, UniaxialRun) {
    let cache = std::env::var_os("GTM_BENCH_CACHE")
        .map(PathBuf::from)
        .unwrap_or_else(|| workspace_root().join("runs/cache"));
    let small = std::env::var("GTM_BENCH_SIZE").is_ok_and(|s| s == "small");
    let (d, h) = if small {
        (10e-3, 20e-3)
    } else {
        (25e-3, 50e-3)
    };
    let rock = Rock::from_ron_str(LAC_DU_BONNET_RON, "builtin:lac_du_bonnet.ron").unwrap();
    let spec = SpecimenSpec::new(
        Vessel::Cylinder {
            diameter_m: d,
            height_m: h,
        },
        1,
    );
    let (specimen, outcome) = specimen_cached(&rock, &spec, Some(&cache), &mut |_, _| {}).unwrap();
    eprintln!("specimen: {}", outcome.describe());
    let mut sim = specimen.sim;
    sim.settings.record_cracks = true;
    let settings = UniaxialSettings::default();
    let mut run = UniaxialRun::start(&mut sim, &settings, StressArea::Auto).unwrap();
    run.advance(&mut sim, settings.ramp_steps + 500, &mut |_, _| {})
        .unwrap();
    (sim, run)
}

/// The 36,500-sphere box packing through a particle CSV, bonded by `1 × 1` flat joints at every
/// gap below 0.02 mean radii.
fn csv_bonded() -> Simulation {
    let mm = 1e-3;
    let (pos, rad) = relaxed_box_packing(
        36_500,
        Vec3::new(25.0, 25.0, 50.0) * mm,
        0.35 * mm,
        0.58 * mm,
        42,
        150,
    );
    let dir = workspace_root().join("target/bench-data");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("box_36500.csv");
    write_particles_csv(&path, &pos, &rad).unwrap();
    let read = read_particles_csv(&path).unwrap();
    let mut p = ParticleStore::new();
    for (x, r) in &read {
        p.push(*x, *r, 2650.0, 0).unwrap();
    }
    let perm = gtm_geom::space_filling_order(&p.pos, 1.2 * mm);
    p.permute(&perm);
    let mean_r = p.radius.iter().sum::<f64>() / p.len() as f64;
    let mat = benchmark_granite();
    let settings = benchmark_settings();
    let mut sim = Simulation::new(p, vec![mat], vec![], settings).unwrap();
    let strength = BondStrength::new(50e6, 174e6, 50f64.to_radians()).unwrap();
    let radius = sim.particles.radius.clone();
    sim.install_bonds(0.02 * mean_r, |c: &gtm_sim::BondCandidate| {
        let fj = FlatJointParams::ball_ball(
            &gtm_sim::reference::benchmark_flat_joint(strength, 1),
            radius[c.i],
            radius[c.j],
        )?;
        Ok(Some((BondChoice::FlatJoint(fj), 0)))
    })
    .unwrap();
    sim
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("lab_step");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    let (sim, run) = textured();
    let textured_name = if sim.particles.len() > 10_000 {
        "textured_paper"
    } else {
        "textured_small"
    };
    eprintln!(
        "textured: {} particles, {} flat joints, {} parallel bonds, {} frictional candidates, {} wall contacts",
        sim.particles.len(),
        sim.flat_joints().len(),
        sim.parallel_bonds().len(),
        sim.linear_contacts().len(),
        sim.wall_contacts().len()
    );
    let csv = csv_bonded();
    eprintln!(
        "csv: {} particles, {} flat joints, {} frictional candidates",
        csv.particles.len(),
        csv.flat_joints().len(),
        csv.linear_contacts().len()
    );
    for threads in [1usize, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        g.throughput(Throughput::Elements(contact_updates(&sim) * STEPS));
        g.bench_with_input(
            BenchmarkId::new(textured_name, format!("threads={threads}")),
            &threads,
            |b, _| {
                b.iter_batched_ref(
                    || (sim.clone(), run.clone()),
                    |(s, r)| pool.install(|| r.advance(s, STEPS, &mut |_, _| {}).unwrap()),
                    BatchSize::LargeInput,
                )
            },
        );
        g.throughput(Throughput::Elements(contact_updates(&csv) * STEPS));
        g.bench_with_input(
            BenchmarkId::new("csv_fj1x1", format!("threads={threads}")),
            &threads,
            |b, _| {
                b.iter_batched_ref(
                    || csv.clone(),
                    |s| pool.install(|| s.run(STEPS).unwrap()),
                    BatchSize::LargeInput,
                )
            },
        );
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
