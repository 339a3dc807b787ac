//! Helpers shared by the cross-crate tests.
#![allow(dead_code)]

use gtm_core::material::Material;
use gtm_core::particles::ParticleStore;
use gtm_core::rng::rng_from_seed;
use gtm_core::{Real, Vec3};
use rand::RngExt;

/// A test material: E* [Pa], kratio, friction.
pub fn material(e: Real, kratio: Real, friction: Real) -> Material {
    Material {
        name: "test".into(),
        density_kg_m3: 2650.0,
        effective_modulus_pa: e,
        stiffness_ratio: kratio,
        friction,
        normal_damping_ratio: 0.0,
        shear_damping_ratio: 0.0,
    }
}

/// A random loose cloud of `n` spheres in a cube of side `l`, radii in [rmin, rmax], relaxed so
/// that overlaps are small (Jacobi sweeps), deterministic from `seed`.
pub fn cloud(n: usize, l: Real, rmin: Real, rmax: Real, seed: u64) -> ParticleStore {
    let mut rng = rng_from_seed(seed);
    let mut pos: Vec<Vec3> = (0..n)
        .map(|_| {
            Vec3::new(
                rng.random_range(0.0..l),
                rng.random_range(0.0..l),
                rng.random_range(0.0..l),
            )
        })
        .collect();
    let rad: Vec<Real> = (0..n).map(|_| rng.random_range(rmin..=rmax)).collect();
    for _ in 0..60 {
        let mut disp = vec![Vec3::ZERO; n];
        for i in 0..n {
            for j in i + 1..n {
                let d = pos[j] - pos[i];
                let dist = d.length();
                let ov = rad[i] + rad[j] - dist;
                if ov > 0.0 && dist > 0.0 {
                    let u = d / dist * (0.5 * ov);
                    disp[i] -= u;
                    disp[j] += u;
                }
            }
        }
        for i in 0..n {
            pos[i] = (pos[i] + disp[i]).clamp(Vec3::splat(rad[i]), Vec3::splat(l - rad[i]));
        }
    }
    let mut p = ParticleStore::new();
    for i in 0..n {
        p.push(pos[i], rad[i], 2650.0, 0).unwrap();
    }
    p
}

/// A jittered cubic lattice of `n³` spheres with radii in [0.85, 1] `r`, spacing `1.9 r`, so that
/// neighbours overlap a little; fast for large `n` (no pair search). Deterministic from `seed`.
pub fn lattice(n: usize, r: Real, seed: u64) -> ParticleStore {
    let mut rng = rng_from_seed(seed);
    let s = 1.9 * r;
    let mut p = ParticleStore::new();
    for i in 0..n {
        for j in 0..n {
            for k in 0..n {
                let jit = Vec3::new(
                    rng.random_range(-0.05..0.05),
                    rng.random_range(-0.05..0.05),
                    rng.random_range(-0.05..0.05),
                ) * r;
                let x = Vec3::new(i as Real, j as Real, k as Real) * s + Vec3::splat(r) + jit;
                let ri = rng.random_range(0.85..=1.0) * r;
                p.push(x, ri, 2650.0, 0).unwrap();
            }
        }
    }
    p
}
