//! Bond a packing read from a particle CSV and run a uniaxial compression test on it.
//!
//! ```text
//! cargo run --release --example bond_packing_ucs [-- PACKING.csv [OUT_DIR]]
//! ```
//!
//! The packing defaults to `data/packings/cylinder_5x13mm.csv` (1,865 spheres, a 5 × 13 mm
//! cylinder); any `x,y,z,r` file in metres from another DEM code works. Every touching or
//! overlapping pair gets a flat joint (`N_r = 1`, `N_α = 3`) with the micro-parameters below;
//! contacts that form later are frictional with the material's linear law. The test loads the
//! particles along z between two platens on their lowest and highest surfaces.
//!
//! Written to `OUT_DIR` (default `runs/example-bond-packing-ucs`): `summary.json` (the test
//! report: peak stress, moduli, σci, σcd, crack counts), `history.csv` (one row per sample),
//! `particles_final.vtu` (for ParaView).

use std::path::PathBuf;
use std::time::Instant;

use gtm::prelude::*;

fn main() -> gtm::Result<()> {
    let mut args = std::env::args().skip(1);
    let packing = PathBuf::from(
        args.next()
            .unwrap_or_else(|| "data/packings/cylinder_5x13mm.csv".into()),
    );
    let out_dir = PathBuf::from(
        args.next()
            .unwrap_or_else(|| "runs/example-bond-packing-ucs".into()),
    );

    // 1. The particles: positions and radii from the file, one material (SI units).
    let rock = Material {
        name: "granite".into(),
        density_kg_m3: 2650.0,
        effective_modulus_pa: 25e9,
        stiffness_ratio: 2.0,
        friction: 0.5,
        normal_damping_ratio: 0.0,
        shear_damping_ratio: 0.0,
    };
    let mut particles = ParticleStore::new();
    for (centre, radius) in read_packing_csv(&packing)? {
        particles.push(centre, radius, rock.density_kg_m3, 0)?;
    }
    let settings = SimSettings {
        local_damping: 0.7,
        record_cracks: true,
        ..Default::default()
    };
    let mut sim = Simulation::new(particles, vec![rock], Vec::new(), settings)?;
    // Neighbours in space become neighbours in memory (about 1.5x faster steps); before bonding.
    let mean_radius = sim.particles.radius.iter().sum::<Real>() / sim.particles.len() as Real;
    sim.reorder_along_morton_curve(4.0 * mean_radius)?;

    // 2. The bonds: a flat joint at every contact with a gap of at most 0 (touching or
    // overlapping). The rule sees both radii, the materials and the gap of each candidate.
    let joint = FlatJointProperties {
        modulus_pa: 25e9,
        stiffness_ratio: 2.0,
        radius_multiplier: 1.0,
        friction: 0.5,
        strength: BondStrength::new(10e6, 50e6, 30f64.to_radians())?,
        radial_elements: 1,
        circumferential_elements: 3,
        microstructure: Microstructure::Bonded,
    };
    let installed = sim.install_bonds(0.0, |c: &BondCandidate| {
        let fj = FlatJointParams::ball_ball(&joint, c.radius[0], c.radius[1])?;
        Ok(Some((BondChoice::FlatJoint(fj), 0)))
    })?;
    println!(
        "{} particles, {} flat joints from {}",
        sim.particles.len(),
        installed.get(BondLaw::FlatJoint),
        packing.display()
    );

    // 3. The test: any of the four protocols has the same start / advance / finish shape.
    let ucs = UniaxialSettings {
        platen_speed_m_s: 0.05,
        ..Default::default()
    };
    let contacts = sim.flat_joints().len();
    let (t0, cracks0, clock) = (sim.time, sim.cracks.len(), Instant::now());
    let mut test = UniaxialRun::start(&mut sim, &ucs, StressArea::Auto)?;
    let mut last_print = Instant::now();
    while !test.advance(&mut sim, 2_000, &mut |_, _| {})? {
        if last_print.elapsed().as_secs_f64() > 5.0 {
            println!("  step {:>7}", test.steps());
            last_print = Instant::now();
        }
    }
    let result = test.finish(&mut sim)?;

    // 4. The report (peak, moduli, thresholds, cracks) and the files.
    let class_names = vec!["flat joint".to_string()];
    let ctx = ReportContext {
        cracks: &sim.cracks[cracks0..],
        class_names: &class_names,
        particles: sim.particles.len(),
        contacts,
        run_time_s: clock.elapsed().as_secs_f64(),
        simulated_time_s: sim.time - t0,
        dt_s: sim.dt,
    };
    let report = result.report(&ctx, &ReportOptions::default());
    println!(
        "UCS {:.1} MPa, E {:.1} GPa, nu {:.3}, sigma_ci {:.1} MPa, {} cracks, {} steps, {:.1} s",
        report.peak_stress_mpa,
        report.young_modulus_gpa.unwrap_or(f64::NAN),
        report.poisson_ratio.unwrap_or(f64::NAN),
        report.crack_initiation_stress_mpa.unwrap_or(f64::NAN),
        report.cracks.total,
        report.steps,
        report.run_time_s
    );

    std::fs::create_dir_all(&out_dir)
        .map_err(|e| GtmError::invalid("out_dir", out_dir.display(), e.to_string()))?;
    write_json_atomic(&out_dir.join("summary.json"), &report)?;
    let table = result.history();
    let mut history = HistoryWriter::create(&out_dir.join("history.csv"), &table.columns)?;
    history.push_rows(&table.rows)?;
    let p = &sim.particles;
    write_points_vtu(
        &out_dir.join("particles_final.vtu"),
        &p.pos,
        &[
            gtm::io::PointData::Scalar("radius_m", &p.radius),
            gtm::io::PointData::Vector("velocity_m_s", &p.vel),
        ],
    )?;
    println!("wrote {}", out_dir.display());
    Ok(())
}
