//! Loose random packings of spheres, the starting cloud that servo walls then compact.
//!
//! [`random_box_packing`] draws `count` radii uniformly in `[radius_min, radius_max]` and places the
//! spheres one by one at uniformly random positions inside an axis-aligned box, rejecting any
//! position where the new sphere would overlap a sphere already placed or stick out of the box
//! (random sequential insertion). Overlaps are tested against the spheres in the 27 surrounding
//! cells of a uniform grid (cell edge ≥ the largest diameter), so a packing costs O(N) tests.
//!
//! **Radius scaling.** Random sequential insertion jams near a solid fraction of about 0.38, so a
//! dense assembly cannot be built this way. When the requested spheres would fill more than
//! `solid_fraction` of the box, every radius is multiplied by
//! `s = (solid_fraction · V_box / V_spheres)^(1/3)` (< 1) before insertion, which gives a loose cloud
//! of exactly that solid fraction; the returned radii are the scaled ones. The size *distribution*
//! is kept (same ratio `radius_max / radius_min`), not the absolute sizes. The caller (a scene with
//! servo walls) then compacts the cloud to the target stress; the radii are not grown back.
//! When the spheres fill less than `solid_fraction` of the box, they are kept at their drawn size.
//!
//! Deterministic: the same arguments give the same packing bit for bit, on every machine
//! ([`gtm_core::rng::rng_from_seed`], the portable PCG generator; no threads). Error messages name the scene fields that
//! feed the arguments (`particles.count`, `particles.radius_min_m`, `particles.radius_max_m`,
//! `particles.region.min_m` / `max_m`, `particles.initial_solid_fraction`).

use gtm_core::error::{require_finite, require_positive};
use gtm_core::rng::rng_from_seed;
use gtm_core::{GtmError, Real, Result, Vec3};
use rand::RngExt;
use std::f64::consts::PI;

/// Largest number of random positions tried for one sphere before giving up.
pub const MAX_ATTEMPTS_PER_SPHERE: u32 = 200_000;

/// Largest number of grid cells (the cell edge grows beyond the largest diameter when needed).
const MAX_CELLS: f64 = 4.0e6;

/// A loose random packing of `count` spheres in the box `[min, max]` (metres).
///
/// Returns `(centre, radius)` pairs in the order the radii were drawn. Every sphere lies inside
/// the box (`min + r ≤ x ≤ max − r` per axis) and no two spheres overlap. See the
/// [module documentation](self) for the radius scaling to `solid_fraction`.
///
/// # Errors
/// [`GtmError::InvalidInput`] naming the scene field: `particles.count` = 0,
/// a radius that is not a finite number > 0 or `radius_min > radius_max`, a box corner that is
/// not finite or a box with a non-positive extent, a `solid_fraction` outside `(0, 0.6]`, a box
/// narrower than the largest (scaled) sphere, or a sphere that could not be placed after
/// [`MAX_ATTEMPTS_PER_SPHERE`] tries (the message names the solid fraction and suggests a lower
/// one).
pub fn random_box_packing(
    min: Vec3,
    max: Vec3,
    count: usize,
    radius_min: Real,
    radius_max: Real,
    solid_fraction: Real,
    seed: u64,
) -> Result<Vec<(Vec3, Real)>> {
    if count == 0 {
        return Err(GtmError::invalid(
            "particles.count",
            count,
            "must be at least 1",
        ));
    }
    require_positive("particles.radius_min_m", radius_min)?;
    require_positive("particles.radius_max_m", radius_max)?;
    if radius_min > radius_max {
        return Err(GtmError::invalid(
            "particles.radius_min_m",
            radius_min,
            format!("must not exceed particles.radius_max_m ({radius_max})"),
        ));
    }
    for (c, (a, b)) in ["x", "y", "z"]
        .iter()
        .zip(min.to_array().into_iter().zip(max.to_array()))
    {
        require_finite(&format!("particles.region.min_m.{c}"), a)?;
        require_finite(&format!("particles.region.max_m.{c}"), b)?;
        if b <= a {
            return Err(GtmError::invalid(
                format!("particles.region.max_m.{c}"),
                b,
                format!("must be greater than particles.region.min_m.{c} ({a}): the box needs a positive extent"),
            ));
        }
    }
    if !(solid_fraction.is_finite() && solid_fraction > 0.0 && solid_fraction <= 0.6) {
        return Err(GtmError::invalid(
            "particles.initial_solid_fraction",
            solid_fraction,
            "must lie in (0, 0.6]; random insertion cannot build denser clouds (0.3-0.35 is typical), the walls compact it afterwards",
        ));
    }

    let mut rng = rng_from_seed(seed);
    let mut radii: Vec<Real> = (0..count)
        .map(|_| rng.random_range(radius_min..=radius_max))
        .collect();

    // Scale to the requested solid fraction when the spheres would be denser than that.
    let extent = max - min;
    let v_box = extent.x * extent.y * extent.z;
    let v_spheres: Real = radii.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum();
    let s = (solid_fraction * v_box / v_spheres).cbrt();
    if !(v_box.is_finite() && v_spheres.is_finite() && s.is_finite() && s > 0.0) {
        return Err(GtmError::invalid(
            "particles.radius_max_m",
            radius_max,
            format!(
                "the radii and the box (volume {v_box:e} m³) give no finite volume of spheres \
                 ({v_spheres:e} m³) to scale to the solid fraction: use sizes of a physical \
                 specimen"
            ),
        ));
    }
    if s < 1.0 {
        for r in &mut radii {
            *r *= s;
        }
    }
    let r_max = radii.iter().copied().fold(0.0, Real::max);
    let r_min = radii.iter().copied().fold(Real::INFINITY, Real::min);
    if !(r_min.is_normal() && r_max.is_finite()) {
        return Err(GtmError::invalid(
            "particles.radius_min_m",
            radius_min,
            format!(
                "the radii scaled to the solid fraction span {r_min:e} to {r_max:e} m: too \
                 small to be represented; use sizes of a physical specimen"
            ),
        ));
    }
    for (c, e) in ["x", "y", "z"].iter().zip(extent.to_array()) {
        if 2.0 * r_max >= e {
            return Err(GtmError::invalid(
                format!("particles.region.max_m.{c}"),
                e,
                format!(
                    "the box extent along {c} ({e} m) must exceed the largest sphere diameter ({} m)",
                    2.0 * r_max
                ),
            ));
        }
    }

    // Insert the largest spheres first (ties in index order): fewer rejections near the end.
    let mut order: Vec<usize> = (0..count).collect();
    order.sort_by(|&a, &b| radii[b].total_cmp(&radii[a]).then(a.cmp(&b)));
    let pos = insert_without_overlap(&radii, &order, min, max, MAX_ATTEMPTS_PER_SPHERE, |r| {
        let lo = min + Vec3::splat(r);
        let hi = max - Vec3::splat(r);
        Vec3::new(
            rng.random_range(lo.x..=hi.x),
            rng.random_range(lo.y..=hi.y),
            rng.random_range(lo.z..=hi.z),
        )
    })
    .map_err(|k| {
        let r = radii[order[k]];
        let frac = radii
            .iter()
            .map(|r| 4.0 / 3.0 * PI * r.powi(3))
            .sum::<Real>()
            / v_box;
        GtmError::invalid(
            "particles.initial_solid_fraction",
            solid_fraction,
            format!(
                "could not place sphere {} of {count} (radius {r:e} m) without overlap after {MAX_ATTEMPTS_PER_SPHERE} random tries: \
                 the cloud is too dense for random insertion (its spheres fill {frac:.3} of the box); lower the solid fraction (0.3 is safe) or the count",
                k + 1
            ),
        )
    })?;
    Ok(pos.into_iter().zip(radii).collect())
}

/// Random sequential insertion: the spheres of radii `radii`, taken in the order `order`, each
/// at the first of up to `max_attempts` positions drawn by `sample(r)` where it overlaps no
/// sphere placed before (`|x − x_j| < r + r_j` rejects). Returns the centres, indexed like
/// `radii`, or the position in `order` of the first sphere that could not be placed.
///
/// Overlaps are tested against the spheres in the 27 cells around the candidate of a uniform
/// grid over the box `[lo, hi]` (cell edge the largest diameter, grown by 1.5× until the grid
/// has at most 4·10⁶ cells): every sample must lie in the box. The grid decides nothing (every
/// sphere that can overlap lies in those cells), so the result depends only on the radii, the
/// order and the samples: the random numbers are drawn by `sample` alone, in insertion order.
/// Used by [`random_box_packing`] and by the specimen genesis (`gtm-texture`).
pub fn insert_without_overlap(
    radii: &[Real],
    order: &[usize],
    lo: Vec3,
    hi: Vec3,
    max_attempts: u32,
    mut sample: impl FnMut(Real) -> Vec3,
) -> std::result::Result<Vec<Vec3>, usize> {
    let r_max = radii.iter().copied().fold(0.0, Real::max);
    let extent = hi - lo;
    let mut cell = 2.0 * r_max;
    let dims = |cell: Real| {
        extent
            .to_array()
            .map(|e| ((e / cell).ceil() as usize).max(1))
    };
    let ncells = |d: [usize; 3]| d.iter().map(|&k| k as f64).product::<f64>();
    while ncells(dims(cell)) > MAX_CELLS {
        cell *= 1.5;
    }
    let d = dims(cell);
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); d[0] * d[1] * d[2]];
    let cell_of = |x: Vec3| -> [usize; 3] {
        let q = (x - lo) / cell;
        [0, 1, 2].map(|k| (q[k].max(0.0) as usize).min(d[k] - 1))
    };
    let mut pos = vec![Vec3::ZERO; radii.len()];
    for (k, &i) in order.iter().enumerate() {
        let r = radii[i];
        let mut done = false;
        for _ in 0..max_attempts {
            let x = sample(r);
            let c = cell_of(x);
            let mut free = true;
            'cells: for cx in c[0].saturating_sub(1)..=(c[0] + 1).min(d[0] - 1) {
                for cy in c[1].saturating_sub(1)..=(c[1] + 1).min(d[1] - 1) {
                    for cz in c[2].saturating_sub(1)..=(c[2] + 1).min(d[2] - 1) {
                        for &j in &grid[(cx * d[1] + cy) * d[2] + cz] {
                            let j = j as usize;
                            let rr = r + radii[j];
                            if (x - pos[j]).length_squared() < rr * rr {
                                free = false;
                                break 'cells;
                            }
                        }
                    }
                }
            }
            if free {
                pos[i] = x;
                grid[(c[0] * d[1] + c[1]) * d[2] + c[2]].push(i as u32);
                done = true;
                break;
            }
        }
        if !done {
            return Err(k);
        }
    }
    Ok(pos)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pack(count: usize, frac: Real, seed: u64) -> Vec<(Vec3, Real)> {
        random_box_packing(
            Vec3::ZERO,
            Vec3::new(0.01, 0.008, 0.012),
            count,
            2.5e-4,
            4.0e-4,
            frac,
            seed,
        )
        .unwrap()
    }

    #[test]
    fn no_overlap_inside_box_and_count() {
        let max = Vec3::new(0.01, 0.008, 0.012);
        let p = pack(3000, 0.35, 7);
        assert_eq!(p.len(), 3000);
        for (i, &(x, r)) in p.iter().enumerate() {
            assert!(r > 0.0);
            for k in 0..3 {
                assert!(
                    x[k] - r >= 0.0 && x[k] + r <= max[k],
                    "sphere {i} sticks out"
                );
            }
            for &(y, s) in &p[i + 1..] {
                assert!((x - y).length() >= r + s, "overlap at {i}");
            }
        }
        // Scaled to the requested solid fraction (the drawn spheres would fill ~0.47).
        let v: Real = p.iter().map(|(_, r)| 4.0 / 3.0 * PI * r.powi(3)).sum();
        let frac = v / (max.x * max.y * max.z);
        assert!((frac - 0.35).abs() < 1e-9, "{frac}");
        // Size ratio kept.
        let rmin = p.iter().map(|q| q.1).fold(Real::INFINITY, Real::min);
        let rmax = p.iter().map(|q| q.1).fold(0.0, Real::max);
        assert!(rmax / rmin <= 4.0 / 2.5 + 1e-12);
    }

    #[test]
    fn small_counts_keep_their_size() {
        let p = pack(10, 0.35, 1);
        assert!(p.iter().all(|&(_, r)| (2.5e-4..=4.0e-4).contains(&r)));
    }

    #[test]
    fn deterministic() {
        assert_eq!(pack(300, 0.3, 42), pack(300, 0.3, 42));
        assert_ne!(pack(300, 0.3, 42), pack(300, 0.3, 43));
    }

    #[test]
    fn bad_input_names_the_field() {
        let z = Vec3::ZERO;
        let one = Vec3::splat(0.01);
        let e = |r: Result<Vec<(Vec3, Real)>>| r.unwrap_err().to_string();
        assert!(e(random_box_packing(z, one, 0, 1e-4, 2e-4, 0.3, 0)).contains("particles.count"));
        let m = e(random_box_packing(z, one, 5, 3e-4, 2e-4, 0.3, 0));
        assert!(m.contains("particles.radius_min_m"), "{m}");
        let m = e(random_box_packing(z, one, 5, -1e-4, 2e-4, 0.3, 0));
        assert!(
            m.contains("particles.radius_min_m") && m.contains("-0.0001"),
            "{m}"
        );
        let m = e(random_box_packing(
            z,
            Vec3::new(0.01, 0.0, 0.01),
            5,
            1e-4,
            2e-4,
            0.3,
            0,
        ));
        assert!(m.contains("particles.region.max_m.y"), "{m}");
        let m = e(random_box_packing(z, one, 5, 1e-4, 2e-4, 0.9, 0));
        assert!(m.contains("particles.initial_solid_fraction"), "{m}");
        let m = e(random_box_packing(z, one, 5, 1e-4, f64::NAN, 0.3, 0));
        assert!(m.contains("particles.radius_max_m"), "{m}");
        // Sphere thicker than the box.
        let thin = Vec3::new(0.01, 0.01, 0.001);
        let m = e(random_box_packing(z, thin, 1, 1e-3, 1e-3, 0.3, 0));
        assert!(m.contains("diameter"), "{m}");
    }

    #[test]
    fn too_dense_is_an_error_naming_the_solid_fraction() {
        // Monodisperse spheres scaled to 0.55: far beyond the jamming limit of random insertion.
        let r = random_box_packing(Vec3::ZERO, Vec3::splat(0.004), 2000, 2e-4, 2e-4, 0.55, 3);
        let m = r.unwrap_err().to_string();
        assert!(
            m.contains("particles.initial_solid_fraction") && m.contains("0.55"),
            "{m}"
        );
    }
}
