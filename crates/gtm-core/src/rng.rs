//! Seeded, portable random numbers.
//!
//! `rand`'s `StdRng`/`SmallRng` are documented as non-portable across versions and platforms, so gtm
//! uses PCG (`Pcg64Mcg`) everywhere: the same seed gives the same specimen on every machine.

use rand::SeedableRng;

/// The generator used by gtm.
pub type GtmRng = rand_pcg::Pcg64Mcg;

/// A generator from a seed (the seed stored in scene and rock files).
pub fn rng_from_seed(seed: u64) -> GtmRng {
    GtmRng::seed_from_u64(seed)
}

/// Derive an independent stream for a sub-task (for example, per mineral) from a base seed.
/// Uses SplitMix64 mixing so that nearby `(seed, stream)` pairs give unrelated generators.
pub fn rng_stream(seed: u64, stream: u64) -> GtmRng {
    let mut z = seed ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    GtmRng::seed_from_u64(z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn same_seed_same_numbers() {
        let mut a = rng_from_seed(7);
        let mut b = rng_from_seed(7);
        for _ in 0..100 {
            assert_eq!(a.random::<u64>(), b.random::<u64>());
        }
        let mut c = rng_stream(7, 1);
        let mut d = rng_stream(7, 2);
        assert_ne!(c.random::<u64>(), d.random::<u64>());
    }
}
