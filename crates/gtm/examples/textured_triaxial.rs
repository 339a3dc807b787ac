//! Build a textured granite specimen in code and run a triaxial test on it into a run directory.
//!
//! ```text
//! cargo run --release --example textured_triaxial [-- OUT_DIR]
//! ```
//!
//! The rock is the shipped Lac du Bonnet granite (four minerals, the paper's Table 4
//! micro-parameters), shrunk in code so that the example runs in a minute or two: particles of
//! `R_min` 0.2 mm and grain seeds of 1.0–1.6 mm in a 4 × 8 mm cylinder (about 600 particles;
//! the paper's specimen is 25 × 50 mm). The grains are elongated (aspect ratio 2) and dip at
//! 45°. The specimen is generated once into a cache (`OUT_DIR/cache`), its texture statistics
//! printed, and a triaxial test at a confining stress of 10 MPa (a servo-controlled cylindrical
//! wall) writes `OUT_DIR/triaxial_10mpa/` (default `OUT_DIR` `runs/example-textured-triaxial`):
//! `summary.json`, `history.csv`, `cracks.csv`, VTU frames with `.pvd` indexes for ParaView,
//! `stress_strain.png`, `cracks.png` and `run.ron`.

use std::path::PathBuf;

use gtm::jobs::lab::{run_triaxial_job, specimen_cached, LabJob, LabProgress};
use gtm::prelude::*;
use gtm::texture::rock::LAC_DU_BONNET_RON;

fn main() -> gtm::Result<()> {
    let out_dir = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "runs/example-textured-triaxial".into()),
    );

    // 1. The rock: start from the shipped rock file and change what the study needs (SI units).
    let mut rock = Rock::from_ron_str(LAC_DU_BONNET_RON, "lac_du_bonnet.ron")?;
    rock.packing.radius_min = 0.2e-3;
    for m in &mut rock.minerals {
        m.seed_diameter_min = 1.0e-3;
        m.seed_diameter_max = 1.6e-3;
    }
    rock.validate()?;

    // 2. The specimen: vessel, grain shape for every mineral, seed of the random numbers.
    let mut spec = SpecimenSpec::new(
        Vessel::Cylinder {
            diameter_m: 4e-3,
            height_m: 8e-3,
        },
        1,
    );
    spec.aspect_ratio = Some(2.0);
    spec.dip_angle_rad = Some(45f64.to_radians());

    let cache = out_dir.join("cache");
    let (specimen, _) = specimen_cached(&rock, &spec, Some(&cache), &mut |_, _| {})?;
    let s = &specimen.stats;
    println!(
        "{} particles, porosity {:.3}, {} grains, inter-grain share of bonds {:.1} %, \
         mean aspect ratio {:.2}, mean dip {:.0} deg",
        s.particles,
        s.porosity,
        s.grains.len(),
        s.inter_grain_percent,
        s.mean_aspect_ratio,
        s.mean_dip_angle_deg
    );
    for m in &s.minerals {
        println!(
            "  {:<16} {:>5.1} % of the volume (asked {:>4.1} %), {:>3} grains, mean diameter {:.2} mm",
            m.name,
            m.achieved_percent,
            m.target_percent,
            m.grains,
            m.grain_diameter_mean_m * 1e3
        );
    }

    // 3. The test, through the job runner: it takes the specimen from the cache and writes one
    // run directory per confining stress (checkpoints, atomic files).
    let mut job = LabJob::new(rock, "lac_du_bonnet (shrunk in code)", spec, &out_dir);
    job.cache_dir = Some(cache);
    let settings = TriaxialSettings {
        platen_speed_m_s: 0.05,
        ..Default::default()
    };
    let runs = run_triaxial_job(&job, &settings, &[10.0], &mut |p| {
        if let LabProgress::TestStarted { label, .. } = p {
            println!("{label} ...");
        }
    })?;
    for run in &runs {
        let r = &run.report;
        println!(
            "sigma3 {:.0} MPa: peak sigma1 {:.1} MPa, E {:.1} GPa, nu {:.3}, sigma_cd {:.1} MPa, \
             {} cracks ({} intra-grain, {} grain boundary), {} steps -> {}",
            r.confining_stress_mpa,
            r.peak_stress_mpa,
            r.young_modulus_gpa.unwrap_or(f64::NAN),
            r.poisson_ratio.unwrap_or(f64::NAN),
            r.crack_damage_stress_mpa.unwrap_or(f64::NAN),
            r.cracks.total,
            r.cracks.intra_grain,
            r.cracks.grain_boundary,
            r.steps,
            run.dir.display()
        );
    }
    Ok(())
}
