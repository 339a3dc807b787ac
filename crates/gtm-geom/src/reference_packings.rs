//! Reference packings for benchmarks and tests.
//!
//! [`relaxed_box_packing`] is the benchmark packing of docs/dependencies.md §4.1: radii uniform in
//! `[r_min, r_max]`, uniform random centres in a box, then Jacobi overlap-relaxation sweeps (every
//! overlapping pair pushes both spheres apart by half the overlap along the centre line, all from
//! the same state, centres clamped into the box). It is dense (solid fraction ≈ 0.52 for 36,500
//! spheres of 0.35–0.58 mm in 25 × 25 × 50 mm) and keeps small residual overlaps, so that it has
//! ~2 contacts per sphere — a stand-in for a compacted specimen that builds in about a second.

use crate::neighbour::{BroadPhaseKind, NeighbourList};
use gtm_core::rng::rng_from_seed;
use gtm_core::{Real, Vec3};
use rand::RngExt;

/// `n` spheres relaxed by `sweeps` Jacobi sweeps in the box `[0, size]` (see the module docs).
/// Returns centres and radii. Deterministic from `seed`.
pub fn relaxed_box_packing(
    n: usize,
    size: Vec3,
    r_min: Real,
    r_max: Real,
    seed: u64,
    sweeps: usize,
) -> (Vec<Vec3>, Vec<Real>) {
    let mut rng = rng_from_seed(seed);
    let radius: Vec<Real> = (0..n).map(|_| rng.random_range(r_min..=r_max)).collect();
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
    let mut disp = vec![Vec3::ZERO; n];
    for _ in 0..sweeps {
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
    (pos, radius)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn relaxation_reduces_overlap_and_is_deterministic() {
        let size = Vec3::splat(5e-3);
        let (p0, r0) = relaxed_box_packing(400, size, 0.3e-3, 0.4e-3, 1, 0);
        let (p1, r1) = relaxed_box_packing(400, size, 0.3e-3, 0.4e-3, 1, 50);
        let worst = |p: &[Vec3], r: &[Real]| {
            let mut w: Real = 0.0;
            for i in 0..p.len() {
                for j in i + 1..p.len() {
                    w = w.max(r[i] + r[j] - (p[j] - p[i]).length());
                }
            }
            w
        };
        assert!(worst(&p1, &r1) < 0.5 * worst(&p0, &r0));
        let (p2, _) = relaxed_box_packing(400, size, 0.3e-3, 0.4e-3, 1, 50);
        assert_eq!(p1, p2);
        assert!(p1
            .iter()
            .all(|x| x.cmpge(Vec3::ZERO).all() && x.cmple(size).all()));
    }
}
