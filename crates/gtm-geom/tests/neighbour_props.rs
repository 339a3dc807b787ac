//! Property tests: both broad phases equal the brute-force search, and the Verlet-skin rebuild
//! criterion keeps every contact in the candidate list.

use gtm_core::{Real, Vec3};
use gtm_geom::{brute_force_pairs, BroadPhaseKind, NeighbourList};
use proptest::prelude::*;
use rand::{RngExt, SeedableRng};

/// `n` spheres with radii uniform in `[rmin, ratio * rmin]` in a cube sized so that the spheres
/// would fill the fraction `fill` of it.
fn cloud(seed: u64, n: usize, rmin: Real, ratio: Real, fill: Real) -> (Vec<Vec3>, Vec<Real>) {
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed);
    let rmax = rmin * ratio;
    let radius: Vec<Real> = (0..n).map(|_| rng.random_range(rmin..=rmax)).collect();
    let vol: Real = radius
        .iter()
        .map(|r| 4.0 / 3.0 * std::f64::consts::PI * r.powi(3))
        .sum();
    let side = (vol / fill).cbrt().max(rmax);
    let pos = (0..n)
        .map(|_| {
            Vec3::new(
                rng.random_range(0.0..side),
                rng.random_range(0.0..side),
                rng.random_range(0.0..side),
            ) - Vec3::splat(0.3 * side) // also negative coordinates
        })
        .collect();
    (pos, radius)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 256, ..ProptestConfig::default() })]

    #[test]
    fn broad_phases_equal_brute_force(
        seed in any::<u64>(),
        n in 0usize..600,
        ratio in 1.0..5.0f64,
        rmin in 1e-4..1.0f64,
        fill in 0.02..0.7f64,
        skin_rel in 0.0..1.0f64,
        margin_rel in 0.0..1.0f64,
    ) {
        let (pos, radius) = cloud(seed, n, rmin, ratio, fill);
        let skin = skin_rel * rmin;
        let margin = margin_rel * skin;
        let expect = brute_force_pairs(&pos, &radius, skin);
        let expect_margin = brute_force_pairs(&pos, &radius, margin);
        for kind in [BroadPhaseKind::ParryBvh, BroadPhaseKind::CellGrid] {
            let mut nl = NeighbourList::new(kind, skin);
            prop_assert!(nl.update(&pos, &radius));
            prop_assert_eq!(nl.candidates(), expect.as_slice(), "{:?}", kind);
            let mut out = Vec::new();
            nl.filter_within(&pos, &radius, margin, &mut out);
            prop_assert_eq!(&out, &expect_margin, "{:?} filter", kind);
        }
    }

    #[test]
    fn skin_criterion_keeps_all_contacts(
        seed in any::<u64>(),
        n in 2usize..500,
        ratio in 1.0..5.0f64,
        frac in 0.0..0.999f64,
    ) {
        let rmin = 0.01;
        let skin = 0.2 * rmin;
        let (pos0, radius) = cloud(seed, n, rmin, ratio, 0.45);
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(seed ^ 0xdead_beef);
        // Every particle moves by `frac * skin / 2` in a random direction.
        let pos1: Vec<Vec3> = pos0
            .iter()
            .map(|&p| {
                let d = Vec3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                )
                .normalize_or(Vec3::Z);
                p + d * (frac * 0.5 * skin)
            })
            .collect();
        for kind in [BroadPhaseKind::ParryBvh, BroadPhaseKind::CellGrid] {
            let mut nl = NeighbourList::new(kind, skin);
            nl.update(&pos0, &radius);
            prop_assert!(!nl.needs_rebuild(&pos1));
            prop_assert!(!nl.update(&pos1, &radius));
            for i in 0..n {
                for j in i + 1..n {
                    let gap = (pos1[j] - pos1[i]).length() - radius[i] - radius[j];
                    if gap <= 0.0 {
                        prop_assert!(nl.candidates().binary_search(&[i as u32, j as u32]).is_ok());
                    }
                }
            }
            let mut now = Vec::new();
            nl.filter_within(&pos1, &radius, 0.0, &mut now);
            prop_assert_eq!(now, brute_force_pairs(&pos1, &radius, 0.0));
            // One particle moving further than skin/2 forces a rebuild.
            let mut pos2 = pos1.clone();
            let k = (seed as usize) % n;
            pos2[k] = pos0[k] + Vec3::new(0.0, 0.5001 * skin, 0.0);
            prop_assert!(nl.needs_rebuild(&pos2));
            prop_assert!(nl.update(&pos2, &radius));
            let expect2 = brute_force_pairs(&pos2, &radius, skin);
            prop_assert_eq!(nl.candidates(), expect2.as_slice());
        }
    }
}
