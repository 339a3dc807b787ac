//! Neighbour-search benchmark: 36,500 spheres, radii uniform in [0.35, 0.58] mm (Pcg64Mcg,
//! seed 42), in a 25 x 25 x 50 mm box, densified by Jacobi overlap-relaxation sweeps
//! (docs/rust-deps.md §4.1). Skin 0.05 mm.
//!
//! Groups: `neighbour/rebuild/parry_bvh`, `neighbour/rebuild/cell_grid` (a full rebuild of the
//! Verlet list), `neighbour/filter` (the per-step exact filter of the candidate list, margin 0).
//! Benchmark ids carry the particle count (`neighbour/rebuild/parry_bvh/36500`, ...). Throughput
//! is the number of candidate pairs. Set `GTM_BENCH_MORTON=1` to reorder the particles along a
//! Morton curve before benchmarking (default: random generation order).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use gtm_core::{Real, Vec3};
use gtm_geom::{space_filling_order, BroadPhaseKind, NeighbourList};
use rand::{RngExt, SeedableRng};
use std::hint::black_box;
use std::time::{Duration, Instant};

const N: usize = 36_500;
const MM: Real = 1e-3;
const SKIN: Real = 0.05 * MM;
const SWEEPS: usize = 150;

/// Random positions, then `SWEEPS` Jacobi sweeps: every overlapping pair pushes both spheres
/// apart by half the overlap along the centre line (all displacements from the same state,
/// applied together), and centres are clamped into the box.
fn packing() -> (Vec<Vec3>, Vec<Real>) {
    let t0 = Instant::now();
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(42);
    let size = Vec3::new(25.0, 25.0, 50.0) * MM;
    let radius: Vec<Real> = (0..N)
        .map(|_| rng.random_range(0.35 * MM..=0.58 * MM))
        .collect();
    let mut pos: Vec<Vec3> = (0..N)
        .map(|_| {
            Vec3::new(
                rng.random_range(0.0..size.x),
                rng.random_range(0.0..size.y),
                rng.random_range(0.0..size.z),
            )
        })
        .collect();
    let mut nl = NeighbourList::new(BroadPhaseKind::CellGrid, 0.0);
    let mut disp = vec![Vec3::ZERO; N];
    for _ in 0..SWEEPS {
        nl.rebuild(&pos, &radius);
        disp.iter_mut().for_each(|d| *d = Vec3::ZERO);
        for &[i, j] in nl.candidates() {
            let (i, j) = (i as usize, j as usize);
            let d = pos[j] - pos[i];
            let dist = d.length();
            let overlap = radius[i] + radius[j] - dist;
            if overlap > 0.0 && dist > 0.0 {
                let push = d * (0.5 * overlap / dist);
                disp[i] -= push;
                disp[j] += push;
            }
        }
        for ((p, d), &r) in pos.iter_mut().zip(&disp).zip(&radius) {
            *p = (*p + *d).clamp(Vec3::splat(r), size - Vec3::splat(r));
        }
    }
    let solid: Real = radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    nl.rebuild(&pos, &radius);
    eprintln!(
        "setup: {N} spheres, solid fraction {:.3}, {} overlapping pairs after {SWEEPS} sweeps, {:.2} s",
        solid / (size.x * size.y * size.z),
        nl.candidates().len(),
        t0.elapsed().as_secs_f64()
    );
    (pos, radius)
}

fn bench(c: &mut Criterion) {
    let (mut pos, mut radius) = packing();
    // Optional: GTM_BENCH_MORTON=1 reorders the particles along a Morton curve of grid cells first
    // (what the engine does before rebuilds); the default keeps the random generation order.
    if std::env::var_os("GTM_BENCH_MORTON").is_some_and(|v| v == "1") {
        let perm = space_filling_order(&pos, 2.0 * 0.58 * MM + SKIN);
        pos = perm.iter().map(|&i| pos[i as usize]).collect();
        radius = perm.iter().map(|&i| radius[i as usize]).collect();
        eprintln!("particles reordered along a Morton curve");
    }
    let mut reference = NeighbourList::new(BroadPhaseKind::CellGrid, SKIN);
    reference.rebuild(&pos, &radius);
    let pairs = reference.candidates().len() as u64;
    let mut out = Vec::new();
    reference.filter_within(&pos, &radius, 0.0, &mut out);
    eprintln!(
        "pairs: {pairs} candidate pairs within skin {} mm ({:.2} per particle), {} in contact (margin 0)",
        SKIN / MM,
        pairs as Real / N as Real,
        out.len()
    );

    for (name, kind) in [
        ("neighbour/rebuild/parry_bvh", BroadPhaseKind::ParryBvh),
        ("neighbour/rebuild/cell_grid", BroadPhaseKind::CellGrid),
    ] {
        let mut nl = NeighbourList::new(kind, SKIN);
        nl.rebuild(&pos, &radius);
        assert_eq!(
            nl.candidates(),
            reference.candidates(),
            "{name}: pair lists differ"
        );
        let mut g = c.benchmark_group(name);
        g.sample_size(10)
            .warm_up_time(Duration::from_millis(500))
            .measurement_time(Duration::from_secs(3))
            .throughput(Throughput::Elements(pairs));
        g.bench_function(BenchmarkId::from_parameter(N), |b| {
            b.iter(|| {
                nl.rebuild(black_box(&pos), black_box(&radius));
                black_box(nl.candidates().len())
            })
        });
        g.finish();
    }

    let mut g = c.benchmark_group("neighbour/filter");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(3))
        .throughput(Throughput::Elements(pairs));
    g.bench_function(BenchmarkId::from_parameter(N), |b| {
        b.iter(|| {
            reference.filter_within(black_box(&pos), black_box(&radius), 0.0, &mut out);
            black_box(out.len())
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
