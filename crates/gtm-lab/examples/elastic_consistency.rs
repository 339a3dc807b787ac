//! Elastic consistency of the uniaxial and triaxial protocols on the
//! unbreakable 6 × 12 mm cylinder of `tests/elastic.rs`, for any seeds, installation gap and
//! confining stresses, with both confinements:
//!
//! ```text
//! SEEDS=1,2,3,5 GAP_RMIN=0 S3_MPA=1 cargo run --release -p gtm-lab --example elastic_consistency
//! ```
//!
//! `GAP_RMIN`: installation gap as a fraction of the smallest radius (0.1 bonds every neighbour:
//! a linear specimen). Prints E and ν (platen strain with the test's lateral strain, and strain
//! gauges) of each test and their departures from the uniaxial values.

#[path = "../tests/support/elastic_specimen.rs"]
mod support;

use gtm_lab::Confinement;
use support::*;

fn list(key: &str, default: &str) -> Vec<f64> {
    std::env::var(key)
        .unwrap_or_else(|_| default.into())
        .split(',')
        .map(|s| {
            s.trim()
                .parse()
                .unwrap_or_else(|_| panic!("{key}: '{s}' is not a number"))
        })
        .collect()
}

fn main() {
    let gap = list("GAP_RMIN", "0")[0] * R_MIN;
    for seed in list("SEEDS", "5") {
        let sim = unbreakable_cylinder(seed as u64, gap);
        println!(
            "seed {seed}, installation gap {gap:e} m, {} particles, {} flat joints",
            sim.particles.len(),
            sim.flat_joints().len()
        );
        let u = uniaxial_constants(&sim);
        println!("  {}", describe("uniaxial", &u, None));
        for s3 in list("S3_MPA", "1") {
            for confinement in [Confinement::Membrane, Confinement::Wall] {
                let t = triaxial_constants(&sim, confinement, s3 * 1e6);
                println!(
                    "  {}",
                    describe(&format!("{s3} MPa {confinement:?}"), &t, Some(&u))
                );
            }
        }
    }
}
