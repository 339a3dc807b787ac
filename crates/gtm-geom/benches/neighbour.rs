//! Neighbour-search benchmark: 36,500 spheres, radii uniform in [0.35, 0.58] mm (Pcg64Mcg,
//! seed 42), in a 25 x 25 x 50 mm box, densified by Jacobi overlap-relaxation sweeps
//! (docs/dependencies.md §4.1). Skin 0.05 mm.
//!
//! Groups: `neighbour/rebuild/parry_bvh`, `neighbour/rebuild/cell_grid` (a full rebuild of the
//! Verlet list), `neighbour/filter` (the per-step exact filter of the candidate list, margin 0).
//! Benchmark ids carry the particle count (`neighbour/rebuild/parry_bvh/36500`, ...). Throughput
//! is the number of candidate pairs. Set `GTM_BENCH_MORTON=1` to reorder the particles along a
//! Morton curve before benchmarking (default: random generation order).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use gtm_core::{Real, Vec3};
use gtm_geom::reference_packings::relaxed_box_packing;
use gtm_geom::{space_filling_order, BroadPhaseKind, NeighbourList};
use std::hint::black_box;
use std::time::{Duration, Instant};

const N: usize = 36_500;
const MM: Real = 1e-3;
const SKIN: Real = 0.05 * MM;
const SWEEPS: usize = 150;

/// The reference packing (`gtm_geom::reference_packings::relaxed_box_packing`, seed 42, `SWEEPS` sweeps).
fn packing() -> (Vec<Vec3>, Vec<Real>) {
    let t0 = Instant::now();
    let size = Vec3::new(25.0, 25.0, 50.0) * MM;
    let (pos, radius) = relaxed_box_packing(N, size, 0.35 * MM, 0.58 * MM, 42, SWEEPS);
    let solid: Real = radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let mut nl = NeighbourList::new(BroadPhaseKind::CellGrid, 0.0);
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
