//! The unbreakable cylinder of the elastic-consistency checks and its two elastic tests, shared
//! by `tests/elastic.rs` and `examples/elastic_consistency.rs` (included by `#[path]`).

use gtm_contact::BondStrength;
use gtm_core::material::Material;
use gtm_core::particles::ParticleStore;
use gtm_lab::{elastic_moduli, run_triaxial, run_uniaxial, ElasticModuli, ModulusWindow};
use gtm_lab::{Confinement, StressBasis, TriaxialSettings, UniaxialSettings};
use gtm_sim::{SimSettings, Simulation};
use gtm_texture::rock::LAC_DU_BONNET_RON;
use gtm_texture::{pack, Rock, Vessel};

pub const MM: f64 = 1e-3;
/// Smallest particle radius of the specimen \[m\].
pub const R_MIN: f64 = 0.3 * MM;
/// Steps of the loading stage of each test (about 26 MPa of axial stress).
pub const STEPS: u64 = 12_000;

/// Tangent constants of one test: from the platen strain with the test's lateral strain, from
/// the strain gauges, and the largest departure of the confinement from σ3 (0 for uniaxial).
pub struct Constants {
    pub platen: ElasticModuli,
    pub gauges: ElasticModuli,
    pub confinement_error: f64,
}

/// A flat-jointed cylinder of diameter 6 mm and height 12 mm from the genesis of `gtm-texture`
/// (a packing in a cylindrical vessel, so that the confining wall meets a smooth surface:
/// a cylinder cut out of a box packing is touched by a handful of protruding particles only),
/// one material, strengths of 10¹² Pa; every pair closer than `installation_gap` \[m\] bonded.
pub fn unbreakable_cylinder(seed: u64, installation_gap: f64) -> Simulation {
    let mut rock = Rock::from_ron_str(LAC_DU_BONNET_RON, "lac_du_bonnet.ron").unwrap();
    rock.packing.radius_min = R_MIN;
    // Without floaters, as the genesis made it when these tests were measured: a floater kept
    // in the specimen (the default since ALGORITHM_VERSION 6) is an unbonded particle whose
    // contacts close under the hydrostatic stage of the triaxial test, a real confinement effect
    // (seed 5 kept: ν of the membrane triaxial −3.9 % from the uniaxial one) that this test of
    // the protocols' consistency keeps out.
    rock.packing.remove_floaters = true;
    let vessel = Vessel::Cylinder {
        diameter_m: 6.0 * MM,
        height_m: 12.0 * MM,
    };
    let packed = pack(&rock, &vessel, seed, &mut |_, _| {}).unwrap();
    let mut p = ParticleStore::new();
    for (x, r) in packed.particles.pos.iter().zip(&packed.particles.radius) {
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
        ..Default::default()
    };
    let mut sim = Simulation::new(p, vec![mat], vec![], settings).unwrap();
    let strength = BondStrength::new(1e12, 1e12, 30f64.to_radians()).unwrap();
    sim.install_uniform_flat_joints(installation_gap, 20e9, 1.5, 0.5, strength)
        .unwrap();
    sim
}

/// Uniaxial test on a copy of `sim` (platens 0.05 m/s, wall modulus 20 GPa); nothing may break.
pub fn uniaxial_constants(sim: &Simulation) -> Constants {
    let mut a = sim.clone();
    let u = run_uniaxial(
        &mut a,
        &UniaxialSettings {
            platen_speed_m_s: 0.05,
            ramp_steps: 1000,
            sample_interval_steps: 50,
            max_steps: STEPS,
            platen_modulus_pa: 20e9,
            ..Default::default()
        },
        |_, _| {},
    )
    .unwrap();
    assert_eq!(a.breaks.total(), 0, "nothing may break");
    let w = ModulusWindow::default();
    Constants {
        platen: elastic_moduli(&u.curve, StressBasis::Axial, w).unwrap(),
        gauges: elastic_moduli(&u.gauge_curve, StressBasis::Axial, w).unwrap(),
        confinement_error: 0.0,
    }
}

/// Triaxial test at `s3_pa` on a copy of `sim`, as [`uniaxial_constants`]; nothing may break
/// and the membrane forces must be gone at the end.
pub fn triaxial_constants(sim: &Simulation, confinement: Confinement, s3_pa: f64) -> Constants {
    let mut b = sim.clone();
    let t = run_triaxial(
        &mut b,
        &TriaxialSettings {
            confining_stress_pa: s3_pa,
            platen_speed_m_s: 0.05,
            ramp_steps: 1000,
            servo_max_speed_m_s: 0.5,
            sample_interval_steps: 50,
            max_steps: STEPS,
            wall_modulus_pa: 20e9,
            confinement,
            ..Default::default()
        },
        |_, _| {},
    )
    .unwrap();
    assert_eq!(b.breaks.total(), 0, "nothing may break");
    assert!(
        b.particles
            .external_force
            .iter()
            .all(|f| *f == gtm_core::Vec3::ZERO),
        "the membrane is released"
    );
    let w = ModulusWindow::default();
    Constants {
        platen: elastic_moduli(&t.curve, StressBasis::Deviatoric, w).unwrap(),
        gauges: elastic_moduli(&t.gauge_curve, StressBasis::Deviatoric, w).unwrap(),
        confinement_error: t.confinement_max_error,
    }
}

/// Relative departure `x/y − 1`.
pub fn departure(x: f64, y: f64) -> f64 {
    x / y - 1.0
}

/// One line: E and ν of `c`, and their departures from `base` when given.
pub fn describe(name: &str, c: &Constants, base: Option<&Constants>) -> String {
    let d = |x: f64, y: f64| format!("{:+.2} %", 100.0 * departure(x, y));
    let (de, dn, dge, dgn) = match base {
        Some(b) => (
            d(c.platen.tangent_modulus_pa, b.platen.tangent_modulus_pa),
            d(c.platen.poisson_ratio, b.platen.poisson_ratio),
            d(c.gauges.tangent_modulus_pa, b.gauges.tangent_modulus_pa),
            d(c.gauges.poisson_ratio, b.gauges.poisson_ratio),
        ),
        None => Default::default(),
    };
    format!(
        "{name:<18} E {:.4} GPa {de:>8}  nu {:.4} {dn:>8} | gauges E {:.4} GPa {dge:>8}  nu {:.4} {dgn:>8} | confinement error {:.3} %",
        c.platen.tangent_modulus_pa / 1e9,
        c.platen.poisson_ratio,
        c.gauges.tangent_modulus_pa / 1e9,
        c.gauges.poisson_ratio,
        100.0 * c.confinement_error
    )
}
