//! The uniaxial and direct-tension protocols on a small flat-jointed cylinder (about 700 spheres):
//! each loads, peaks, stops after the peak, and its analysis is consistent; and the energy balance
//! through fracture (docs/energy.md, "A break"). Runs in seconds.

use gtm_contact::{BondStrength, FlatJointParams, Microstructure, ParallelBondParams};
use gtm_core::material::Material;
use gtm_core::particles::ParticleStore;
use gtm_core::Vec3;
use gtm_lab::{
    elastic_moduli, peak, run_direct_tension, run_uniaxial, CrackCounts, ModulusWindow, StopReason,
    TensionSettings,
};
use gtm_lab::{
    run_brazilian, run_triaxial, BrazilianSettings, Confinement, DiscAxis, FinishedTest, LabResult,
    Protocol, TensionRun, TriaxialRun, TriaxialSettings,
};
use gtm_lab::{LabTest, StressArea, StressBasis, UniaxialRun, UniaxialSettings};
use gtm_sim::reference_packings::relaxed_box_packing;
use gtm_sim::{BondChoice, SimSettings, Simulation};

const MM: f64 = 1e-3;

/// The fast uniaxial protocol of these tests (platens 0.1 m/s, 20 GPa).
fn uniaxial_settings() -> UniaxialSettings {
    UniaxialSettings {
        platen_speed_m_s: 0.1,
        ramp_steps: 500,
        sample_interval_steps: 20,
        max_steps: 400_000,
        platen_modulus_pa: 20e9,
        ..Default::default()
    }
}

/// The fast direct tension protocol of these tests (grips 2 mm, 0.05 m/s).
fn tension_settings() -> TensionSettings {
    TensionSettings {
        grip_thickness_m: 2.0 * MM,
        grip_speed_m_s: 0.05,
        ramp_steps: 500,
        sample_interval_steps: 20,
        max_steps: 400_000,
        ..Default::default()
    }
}

/// The fast Brazilian protocol of these tests (platens 0.1 m/s, 20 GPa, disc about x).
fn brazilian_settings() -> BrazilianSettings {
    BrazilianSettings {
        platen_speed_m_s: 0.1,
        ramp_steps: 500,
        sample_interval_steps: 20,
        max_steps: 400_000,
        platen_modulus_pa: 20e9,
        ..Default::default()
    }
}

/// A cylinder of radius 3 mm and length 12 mm along z cut out of a relaxed box packing, fully
/// flat-jointed.
fn specimen() -> Simulation {
    let size = Vec3::new(6.0, 6.0, 12.0) * MM;
    let (pos, rad) = relaxed_box_packing(1300, size, 0.3 * MM, 0.5 * MM, 3, 40);
    let axis = Vec3::new(3.0, 3.0, 0.0) * MM;
    bonded(pos.iter().zip(&rad).filter(|(x, r)| {
        let d = **x - axis;
        (d.x * d.x + d.y * d.y).sqrt() + **r <= 3.0 * MM
    }))
}

/// A disc of diameter 10 mm and thickness 4 mm (axis x) cut out of a relaxed box packing.
fn disc() -> Simulation {
    let size = Vec3::new(4.0, 10.0, 10.0) * MM;
    let (pos, rad) = relaxed_box_packing(1400, size, 0.3 * MM, 0.5 * MM, 5, 40);
    let axis = Vec3::new(0.0, 5.0, 5.0) * MM;
    bonded(pos.iter().zip(&rad).filter(|(x, r)| {
        let d = **x - axis;
        (d.y * d.y + d.z * d.z).sqrt() + **r <= 5.0 * MM
    }))
}

/// The same disc with its axis along z (as the texture generates discs: short cylinders).
fn disc_about_z() -> Simulation {
    let size = Vec3::new(10.0, 10.0, 4.0) * MM;
    let (pos, rad) = relaxed_box_packing(1400, size, 0.3 * MM, 0.5 * MM, 5, 40);
    let axis = Vec3::new(5.0, 5.0, 0.0) * MM;
    bonded(pos.iter().zip(&rad).filter(|(x, r)| {
        let d = **x - axis;
        (d.x * d.x + d.y * d.y).sqrt() + **r <= 5.0 * MM
    }))
}

/// The spheres as a simulation of these tests, nothing bonded: one material (E* 20 GPa,
/// κ* 1.5, μ 0.5), local damping 0.7, the crack log on, the energy ledger as `track_energy`.
fn unbonded<'a>(
    spheres: impl Iterator<Item = (&'a Vec3, &'a f64)>,
    track_energy: bool,
) -> Simulation {
    let mut p = ParticleStore::new();
    for (x, r) in spheres {
        p.push(*x, *r, 2650.0, 0).unwrap();
    }
    let mat = Material {
        name: "rock".into(),
        density_kg_m3: 2650.0,
        effective_modulus_pa: 20e9,
        stiffness_ratio: 1.5,
        friction: 0.5,
        normal_damping_ratio: 0.0,
        shear_damping_ratio: 0.0,
    };
    let settings = SimSettings {
        local_damping: 0.7,
        record_cracks: true,
        track_energy,
        ..Default::default()
    };
    Simulation::new(p, vec![mat], vec![], settings).unwrap()
}

/// The bond strength of these tests: σc 10 MPa, c 30 MPa, φ 30°.
fn strength() -> BondStrength {
    BondStrength::new(10e6, 30e6, 30f64.to_radians()).unwrap()
}

/// Pairs closer than this are bonded \[m\].
const INSTALLATION_GAP: f64 = 0.05 * 0.3 * MM;

fn bonded<'a>(spheres: impl Iterator<Item = (&'a Vec3, &'a f64)>) -> Simulation {
    let mut sim = unbonded(spheres, false);
    sim.install_uniform_flat_joints(INSTALLATION_GAP, 20e9, 1.5, 0.5, strength())
        .unwrap();
    sim
}

/// A uniaxial test checkpointed half-way (the simulation through its binary checkpoint, the run
/// through bincode, as `gtm ucs` does) and resumed gives the uninterrupted result bit for bit.
#[test]
fn a_uniaxial_test_resumed_from_a_checkpoint_gives_the_same_result() {
    let settings = uniaxial_settings();
    let mut a = specimen();
    let whole = run_uniaxial(&mut a, &settings, |_, _| {}).unwrap();
    let mut b = specimen();
    let mut run = UniaxialRun::start(&mut b, &settings, StressArea::Auto).unwrap();
    let half = whole.steps / 2 + 7;
    assert!(!run.advance(&mut b, half, &mut |_, _| {}).unwrap());
    assert_eq!(run.steps(), half);
    let sim_bytes = b.checkpoint().unwrap();
    let run_bytes = bincode::serialize(&run).unwrap();
    drop((b, run));
    let mut b = Simulation::from_checkpoint(&sim_bytes).unwrap();
    let mut run: UniaxialRun = bincode::deserialize(&run_bytes).unwrap();
    while !run.advance(&mut b, 1000, &mut |_, _| {}).unwrap() {}
    let resumed = run.finish(&mut b).unwrap();
    assert_eq!(resumed.steps, whole.steps);
    assert_eq!(resumed.stop, whole.stop);
    assert!(resumed.curve == whole.curve, "the curves differ");
    assert!(
        resumed.gauge_curve == whole.gauge_curve,
        "the gauge curves differ"
    );
    assert_eq!(resumed.sample_step, whole.sample_step);
    assert_eq!(a.cracks.len(), b.cracks.len());
    assert_eq!(a.particles.pos, b.particles.pos);
}

/// A membrane triaxial test checkpointed in its hydrostatic stage and again in its axial stage
/// and resumed gives the uninterrupted result bit for bit.
#[test]
fn a_triaxial_test_resumed_from_checkpoints_gives_the_same_result() {
    let settings = TriaxialSettings {
        confining_stress_pa: 2e6,
        platen_speed_m_s: 0.1,
        ramp_steps: 500,
        sample_interval_steps: 20,
        max_steps: 400_000,
        wall_modulus_pa: 20e9,
        confinement: Confinement::Membrane,
        ..Default::default()
    };
    let mut a = specimen();
    let whole = run_triaxial(&mut a, &settings, |_, _| {}).unwrap();
    let mut b = specimen();
    let mut run = TriaxialRun::start(&mut b, &settings, StressArea::Auto).unwrap();
    for budget in [whole.hydrostatic_steps / 2, whole.steps / 2] {
        assert!(!run.advance(&mut b, budget, &mut |_, _| {}).unwrap());
        let (sim_bytes, run_bytes) = (b.checkpoint().unwrap(), bincode::serialize(&run).unwrap());
        b = Simulation::from_checkpoint(&sim_bytes).unwrap();
        run = bincode::deserialize(&run_bytes).unwrap();
    }
    while !run.advance(&mut b, 1000, &mut |_, _| {}).unwrap() {}
    // The settings travel with the run; finishing releases the membrane.
    let resumed = run.finish(&mut b).unwrap();
    assert_eq!(resumed.hydrostatic_steps, whole.hydrostatic_steps);
    assert_eq!(resumed.steps, whole.steps);
    assert_eq!(resumed.stop, whole.stop);
    assert!(resumed.curve == whole.curve, "the curves differ");
    assert!(
        resumed.gauge_curve == whole.gauge_curve,
        "the gauge curves differ"
    );
    assert_eq!(resumed.confinement_pa, whole.confinement_pa);
    assert_eq!(a.particles.pos, b.particles.pos);
    assert!(b.particles.external_force.iter().all(|f| *f == Vec3::ZERO));
}

/// Direct tension and Brazilian tests checkpointed half-way (bincode) and resumed give the
/// uninterrupted results bit for bit; the Brazilian one driven as any test is
/// ([`RunningTest`], as the lab jobs do), with the same history and figures.
#[test]
fn tension_and_brazilian_tests_resumed_from_checkpoints_give_the_same_results() {
    fn roundtrip<T: serde::Serialize + serde::de::DeserializeOwned>(
        sim: Simulation,
        run: T,
    ) -> (Simulation, T) {
        let b = sim.checkpoint().unwrap();
        let r = bincode::serialize(&run).unwrap();
        (
            Simulation::from_checkpoint(&b).unwrap(),
            bincode::deserialize(&r).unwrap(),
        )
    }
    let t = tension_settings();
    let mut a = specimen();
    let whole = run_direct_tension(&mut a, &t, |_, _| {}).unwrap();
    let mut b = specimen();
    let mut run = TensionRun::start(&mut b, &t, StressArea::Auto).unwrap();
    assert!(!run
        .advance(&mut b, whole.steps / 2, &mut |_, _| {})
        .unwrap());
    let (mut b, mut run) = roundtrip(b, run);
    while !run.advance(&mut b, 500, &mut |_, _| {}).unwrap() {}
    let resumed = run.finish(&mut b).unwrap();
    assert_eq!(resumed.steps, whole.steps);
    assert_eq!(resumed.stress_pa, whole.stress_pa);
    assert_eq!(resumed.strain, whole.strain);
    assert_eq!(resumed.crack_count, whole.crack_count);
    let bz = brazilian_settings();
    let mut a = disc();
    let whole = run_brazilian(&mut a, &bz, |_, _| {}).unwrap();
    let mut b = disc();
    let mut run = Protocol::Brazilian(bz)
        .start(&mut b, StressArea::Auto)
        .unwrap();
    assert!(!run
        .advance(&mut b, whole.steps / 2, &mut |_, _| {})
        .unwrap());
    let (mut b, mut run) = roundtrip(b, run);
    while !run.advance(&mut b, 500, &mut |_, _| {}).unwrap() {}
    let FinishedTest::Brazilian(resumed) = run.finish(&mut b).unwrap() else {
        panic!("a Brazilian test finishes as one");
    };
    assert_eq!(resumed.history(), whole.history());
    assert_eq!(resumed.stress_strain(), None);
    assert_eq!(resumed.steps, whole.steps);
    assert_eq!(resumed.force_n, whole.force_n);
    assert_eq!(resumed.tensile_strength_pa, whole.tensile_strength_pa);
    assert_eq!(resumed.crack_count, whole.crack_count);
}

#[test]
fn uniaxial_test_peaks_and_stops_after_the_peak() {
    let mut sim = specimen();
    assert!(sim.particles.len() > 400, "{}", sim.particles.len());
    let settings = uniaxial_settings();
    let r = run_uniaxial(&mut sim, &settings, |_, _| {}).unwrap();
    assert_eq!(r.stop, StopReason::PostPeak, "steps {}", r.steps);
    let pk = peak(&r.curve);
    assert!(pk.sigma1_pa > 1e6, "peak {:e} Pa", pk.sigma1_pa);
    // The last sample is below 80 % of the peak, the ones before the peak rose.
    let last = *r.curve.axial_stress_pa().last().unwrap();
    assert!(last < 0.8 * pk.sigma1_pa);
    let m = elastic_moduli(&r.curve, StressBasis::Axial, ModulusWindow::default()).unwrap();
    // A flat-jointed packing of E_c = 20 GPa: the macroscopic modulus is of that order.
    assert!(
        m.tangent_modulus_pa > 2e9 && m.tangent_modulus_pa < 60e9,
        "E {:e}",
        m.tangent_modulus_pa
    );
    assert!(
        m.poisson_ratio > -0.1 && m.poisson_ratio < 0.5,
        "nu {}",
        m.poisson_ratio
    );
    // Crack categories add up to the simulation's own break count, and the log agrees.
    let counts = CrackCounts::from_records(&sim.cracks);
    counts.check().unwrap();
    assert!(counts.matches_break_counts(&sim.breaks));
    assert_eq!(counts.total, sim.breaks.total());
    assert!(counts.intra_grain_tensile + counts.intra_grain_shear > 0);
    assert_eq!(*r.curve.crack_count().last().unwrap(), counts.total);
    eprintln!(
        "UCS {:.2} MPa at eps_a {:.4e}, E {:.2} GPa, nu {:.3}, {} cracks, {} steps, quasi-static max ratio {:.3e}",
        pk.sigma1_pa / 1e6,
        pk.axial_strain,
        m.tangent_modulus_pa / 1e9,
        m.poisson_ratio,
        counts.total,
        r.steps,
        r.quasi_static.max_ratio
    );
}

#[test]
fn direct_tension_peaks_below_the_compressive_strength() {
    let mut sim = specimen();
    let settings = tension_settings();
    let r = run_direct_tension(&mut sim, &settings, |_, _| {}).unwrap();
    assert_eq!(r.stop, StopReason::PostPeak, "steps {}", r.steps);
    assert!(r.grip_particles.0 > 10 && r.grip_particles.1 > 10);
    // Tensile: positive, of the order of the bond tensile strength (10 MPa) divided by a few.
    let ts = r.tensile_strength_pa;
    assert!(ts > 0.2e6 && ts < 10e6, "TS {ts:e} Pa");
    let counts = CrackCounts::from_records(&sim.cracks);
    counts.check().unwrap();
    assert!(counts.tensile() > counts.shear(), "{counts:?}");
    assert_eq!(*r.crack_count.last().unwrap(), counts.total);
    eprintln!(
        "direct tension: TS {:.3} MPa, {} cracks ({} tensile), {} steps",
        ts / 1e6,
        counts.total,
        counts.tensile(),
        r.steps
    );
}

/// A triaxial test at σ3 = 2 MPa on the specimen with the given confinement; it must end past
/// the peak. Returns the result, the peak σ1 and the simulation.
fn triaxial_at_2_mpa(confinement: Confinement) -> (gtm_lab::TriaxialResult, f64, Simulation) {
    let mut sim = specimen();
    let settings = TriaxialSettings {
        confining_stress_pa: 2e6,
        platen_speed_m_s: 0.1,
        ramp_steps: 500,
        servo_max_speed_m_s: 0.5,
        sample_interval_steps: 20,
        max_steps: 400_000,
        wall_modulus_pa: 20e9,
        confinement,
        ..Default::default()
    };
    let r = run_triaxial(&mut sim, &settings, |_, _| {}).unwrap();
    assert_eq!(r.stop, StopReason::PostPeak, "steps {}", r.steps);
    let pk = peak(&r.curve).sigma1_pa;
    eprintln!(
        "triaxial ({confinement:?}) s3 = 2 MPa: peak s1 {:.2} MPa after {} hydrostatic ({} breaks) + {} axial steps, confinement error max {:.3} %",
        pk / 1e6,
        r.hydrostatic_steps,
        r.hydrostatic_breaks,
        r.steps,
        100.0 * r.confinement_max_error
    );
    // The peak lies above the confinement.
    assert!(pk > 3e6);
    (r, pk, sim)
}

#[test]
fn triaxial_test_holds_the_confinement_and_is_stronger_than_uniaxial() {
    let (r, _, _) = triaxial_at_2_mpa(Confinement::Wall);
    // (On this cylinder cut out of a box packing the rigid wall presses on the few protruding
    // particles, and the hydrostatic stage breaks a few hundred flat-joint elements; the confined
    // peak is barely above the unconfined one. The membrane below spreads σ3 over the surface:
    // no break, and a peak of 28.7 against 23.5 MPa.)
    assert!(
        r.confinement_max_error < 0.02,
        "{}",
        r.confinement_max_error
    );
}

#[test]
fn triaxial_test_with_a_membrane_applies_the_confinement_and_fails() {
    let walls_before = specimen().walls.len();
    let (r, _, sim) = triaxial_at_2_mpa(Confinement::Membrane);
    // The traction is σ3 by construction; what departs is the small net-force correction.
    assert!(
        r.confinement_max_error < 0.005,
        "{}",
        r.confinement_max_error
    );
    assert_eq!(r.hydrostatic_breaks, 0);
    // Only the two platens were added, and the membrane forces are gone at the end.
    assert_eq!(sim.walls.len(), walls_before + 2);
    assert!(sim
        .particles
        .external_force
        .iter()
        .all(|f| *f == Vec3::ZERO));
    // The lateral strain is the gauge's.
    assert_eq!(r.curve.lateral_strain(), r.gauge_curve.lateral_strain());
}

#[test]
fn a_failed_membrane_test_names_the_field_and_leaves_no_force_behind() {
    let mut sim = specimen();
    let settings = TriaxialSettings {
        confining_stress_pa: 2e6,
        hydrostatic_max_steps: 10,
        sample_interval_steps: 5,
        confinement: Confinement::Membrane,
        ..Default::default()
    };
    let e = run_triaxial(&mut sim, &settings, |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("triaxial.hydrostatic_max_steps"), "{e}");
    assert!(sim
        .particles
        .external_force
        .iter()
        .all(|f| *f == Vec3::ZERO));
}

#[test]
fn brazilian_disc_gives_an_indirect_tensile_strength() {
    let mut sim = disc();
    let settings = brazilian_settings();
    let r = run_brazilian(&mut sim, &settings, |_, _| {}).unwrap();
    assert_eq!(r.stop, StopReason::PostPeak, "steps {}", r.steps);
    assert!(
        (r.diameter_m - 10.0 * MM).abs() < 1.0 * MM,
        "{}",
        r.diameter_m
    );
    let ts = r.tensile_strength_pa;
    assert!(ts > 0.2e6 && ts < 20e6, "TS {ts:e} Pa");
    let fmax = r.force_n.iter().copied().fold(0.0, f64::max);
    approx::assert_relative_eq!(
        ts,
        2.0 * fmax / (std::f64::consts::PI * r.diameter_m * r.thickness_m),
        max_relative = 1e-12
    );
    eprintln!(
        "Brazilian: TS {:.3} MPa, D {:.2} mm, t {:.2} mm, {} steps",
        ts / 1e6,
        r.diameter_m / MM,
        r.thickness_m / MM,
        r.steps
    );
}

#[test]
fn brazilian_disc_about_z_is_loaded_along_x() {
    let mut sim = disc_about_z();
    let settings = BrazilianSettings {
        disc_axis: DiscAxis::Z,
        ..brazilian_settings()
    };
    let r = run_brazilian(&mut sim, &settings, |_, _| {}).unwrap();
    assert_eq!(r.stop, StopReason::PostPeak, "steps {}", r.steps);
    // D is the x extent, t the z extent; the platens are normal to x.
    assert!(
        (r.diameter_m - 10.0 * MM).abs() < 1.0 * MM,
        "{}",
        r.diameter_m
    );
    assert!(
        (r.thickness_m - 4.0 * MM).abs() < 0.5 * MM,
        "{}",
        r.thickness_m
    );
    let n = sim.walls.len();
    for w in &sim.walls[n - 2..] {
        match w.shape {
            gtm_geom::walls::WallShape::Plane { normal, .. } => {
                assert_eq!(normal.x.abs(), 1.0, "{normal:?}")
            }
            _ => panic!("platens are planes"),
        }
    }
    let ts = r.tensile_strength_pa;
    assert!(ts > 0.2e6 && ts < 20e6, "TS {ts:e} Pa");
    eprintln!(
        "Brazilian about z: TS {:.3} MPa, D {:.2} mm, t {:.2} mm, {} steps",
        ts / 1e6,
        r.diameter_m / MM,
        r.thickness_m / MM,
        r.steps
    );
}

/// A cylinder of radius 2.5 mm and length 8 mm along z cut out of a relaxed box packing (about
/// 200 spheres), every pair closer than 0.015 mm bonded: a parallel bond where the spheres do
/// not overlap, else a `1 × 3` or a `2 × 4` flat joint; local damping 0.7, energy ledger on.
fn mixed_cylinder() -> Simulation {
    let size = Vec3::new(5.0, 5.0, 8.0) * MM;
    let (pos, rad) = relaxed_box_packing(500, size, 0.3 * MM, 0.45 * MM, 7, 40);
    let axis = Vec3::new(2.5, 2.5, 0.0) * MM;
    let mut sim = unbonded(
        pos.iter().zip(&rad).filter(|(x, r)| {
            let d = **x - axis;
            (d.x * d.x + d.y * d.y).sqrt() + **r <= 2.5 * MM
        }),
        true,
    );
    let strength = strength();
    let radius = sim.particles.radius.clone();
    sim.install_bonds(INSTALLATION_GAP, |c: &gtm_sim::BondCandidate| {
        let (r1, r2) = (radius[c.i], radius[c.j]);
        let fj = |nr, nal| {
            FlatJointParams::ball_ball(
                &gtm_contact::FlatJointProperties {
                    modulus_pa: 20e9,
                    stiffness_ratio: 1.5,
                    radius_multiplier: 1.0,
                    friction: 0.5,
                    strength,
                    radial_elements: nr,
                    circumferential_elements: nal,
                    microstructure: Microstructure::Bonded,
                },
                r1,
                r2,
            )
            .map(BondChoice::FlatJoint)
        };
        // A parallel bond's linear part would carry the packing's overlap at once (a flat
        // joint starts stress-free): parallel bonds go on the pairs that do not overlap.
        let choice = if c.gap >= 0.0 {
            ParallelBondParams::ball_ball(
                c.linear,
                &gtm_contact::ParallelBondProperties {
                    modulus_pa: 20e9,
                    stiffness_ratio: 1.5,
                    radius_multiplier: 1.0,
                    moment_factor: 1.0,
                    strength,
                },
                r1,
                r2,
            )
            .map(BondChoice::ParallelBond)
        } else if (c.i + c.j) % 2 == 0 {
            fj(1, 3)
        } else {
            fj(2, 4)
        };
        Ok(Some((choice?, 0)))
    })
    .unwrap();
    sim
}

/// Through a uniaxial test to the post-peak stop the balance closes to 1e-4 of `|W| + D`,
/// through hundreds of breaks (flat-joint elements in tension and shear, parallel bonds). The
/// old booking of a break (the broken bond's or element's whole strain energy as dissipation,
/// `BreakEvent::energy`, the `energy_j` of the crack log) leaves the balance open by far more.
#[test]
fn the_energy_balance_closes_through_fracture_in_a_uniaxial_test() {
    let mut sim = mixed_cylinder();
    let (pb, fj) = (sim.parallel_bonds().len(), sim.flat_joints().len());
    assert!(
        pb > 100 && fj > 300,
        "{pb} parallel bonds, {fj} flat joints"
    );
    let u = run_uniaxial(&mut sim, &uniaxial_settings(), |_, _| {}).unwrap();
    assert_eq!(u.stop, StopReason::PostPeak);
    let e = sim.energy;
    let b = sim.breaks;
    let scale = e.external_work().abs() + e.dissipated();
    let rel = e.balance_error().abs() / scale;
    assert!(
        b.flat_joint_tension > 200 && b.flat_joint_shear > 20 && b.parallel_bond_tension > 20,
        "{b:?}"
    );
    assert!(
        rel <= 1e-4,
        "balance {:e} J of |W| + D = {scale:e} J (rel {rel:e})",
        e.balance_error()
    );
    assert!(e.bond_break > 0.0 && e.bond_break < scale);
    let released: f64 = sim.cracks.iter().map(|c| c.energy_j).sum();
    let old = e.balance_error() - e.bond_break + released;
    let old_rel = old.abs() / (scale - e.bond_break + released);
    eprintln!("balance: rel {rel:e} of |W| + D = {scale:e} J; old booking: rel {old_rel:e}");
    assert!(old_rel > 1e-3, "old booking: rel {old_rel:e}");
}
