//! A bond rule of one's own, then a direct tension test.
//!
//! ```text
//! cargo run --release --example custom_bond_rule [-- PACKING.csv]
//! ```
//!
//! [`MixedBonds`] implements [`BondRule`]: `Simulation::install_bonds` offers it every contact
//! with a gap up to the installation gap, with both radii, materials, minerals, the gap and the
//! contact's linear parameters, and the rule answers with a bond and a class tag, with `None`
//! (leave the contact frictional) or with an error (stop: nothing is installed). This rule
//!
//! * bonds pairs of small particles (both radii below the median) with PFC's linear contact
//!   bond: springs at the contact point, no moment, strengths as forces — here a stress times
//!   the area `π min(R1, R2)²`, so that small contacts are weaker;
//! * bonds every other pair with a flat joint (`N_r = 1`, `N_α = 3`);
//! * refuses pairs whose radius ratio exceeds 4 (a packing it was not made for), naming them.
//!
//! The direct tension test pulls the specimen apart by grips glued to its end layers; the
//! cracks are reported per class tag (0: contact bond, 1: flat joint).

use std::path::PathBuf;
use std::time::Instant;

use gtm::prelude::*;

/// Contact bonds between small particles, flat joints elsewhere.
struct MixedBonds {
    /// Radii below this are small \[m\].
    small_radius_m: Real,
    /// Tensile and shear strength of a contact bond per unit area \[Pa\].
    contact_bond_strength_pa: (Real, Real),
    /// Flat joints for the other pairs.
    joint: FlatJointProperties,
}

impl BondRule for MixedBonds {
    fn choose(&mut self, c: &BondCandidate) -> gtm::Result<Option<(BondChoice, u32)>> {
        let [r1, r2] = c.radius;
        if r1.max(r2) > 4.0 * r1.min(r2) {
            return Err(GtmError::invalid(
                "radius ratio",
                format!(
                    "{:.2} (particles {} and {})",
                    r1.max(r2) / r1.min(r2),
                    c.i,
                    c.j
                ),
                "this rule bonds radius ratios up to 4",
            ));
        }
        if r1 < self.small_radius_m && r2 < self.small_radius_m {
            let area = std::f64::consts::PI * r1.min(r2).powi(2);
            let (tensile, shear) = self.contact_bond_strength_pa;
            let bond =
                ContactBondParams::ball_ball(c.linear, r1, r2, tensile * area, shear * area)?;
            Ok(Some((BondChoice::ContactBond(bond), 0)))
        } else {
            let joint = FlatJointParams::ball_ball(&self.joint, r1, r2)?;
            Ok(Some((BondChoice::FlatJoint(joint), 1)))
        }
    }
}

fn main() -> gtm::Result<()> {
    let packing = PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "data/packings/cylinder_5x13mm.csv".into()),
    );
    let material = Material {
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
        particles.push(centre, radius, material.density_kg_m3, 0)?;
    }
    let mut radii = particles.radius.clone();
    radii.sort_by(Real::total_cmp);
    let median = radii[radii.len() / 2];
    let settings = SimSettings {
        local_damping: 0.7,
        record_cracks: true,
        ..Default::default()
    };
    let mut sim = Simulation::new(particles, vec![material], Vec::new(), settings)?;

    let rule = MixedBonds {
        small_radius_m: median,
        contact_bond_strength_pa: (8e6, 16e6),
        joint: FlatJointProperties {
            modulus_pa: 25e9,
            stiffness_ratio: 2.0,
            radius_multiplier: 1.0,
            friction: 0.5,
            strength: BondStrength::new(10e6, 50e6, 30f64.to_radians())?,
            radial_elements: 1,
            circumferential_elements: 3,
            microstructure: Microstructure::Bonded,
        },
    };
    let bonds = sim.install_bonds(0.0, rule)?;
    println!(
        "{} particles: {} contact bonds, {} flat joints",
        sim.particles.len(),
        bonds.get(BondLaw::ContactBond),
        bonds.get(BondLaw::FlatJoint)
    );

    // The default protocol: grips 2.5 mm thick pulled apart at 0.01 m/s each.
    let tension = TensionSettings::default();
    let (t0, cracks0, clock) = (sim.time, sim.cracks.len(), Instant::now());
    let contacts = bonds.get(BondLaw::ContactBond) + bonds.get(BondLaw::FlatJoint);
    let mut test = TensionRun::start(&mut sim, &tension, StressArea::Auto)?;
    while !test.advance(&mut sim, u64::MAX, &mut |_, _| {})? {}
    let result = test.finish(&mut sim)?;
    let names = vec!["contact bond".to_string(), "flat joint".to_string()];
    let report = result.report(
        &ReportContext {
            cracks: &sim.cracks[cracks0..],
            class_names: &names,
            particles: sim.particles.len(),
            contacts,
            run_time_s: clock.elapsed().as_secs_f64(),
            simulated_time_s: sim.time - t0,
            dt_s: sim.dt,
        },
        &ReportOptions::default(),
    );
    println!(
        "tensile strength {:.2} MPa after {} steps ({:.1} s); {} cracks:",
        report.tensile_strength_mpa.unwrap_or(f64::NAN),
        report.steps,
        report.run_time_s,
        report.cracks.total
    );
    for class in &report.cracks.by_class {
        println!(
            "  {:<13} {:>5} ({} tensile, {} shear)",
            class.name, class.total, class.tensile, class.shear
        );
    }
    Ok(())
}
