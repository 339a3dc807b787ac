//! Elastic consistency of the uniaxial and triaxial protocols (issue 5, must-show 1) on the
//! unbreakable 6 × 12 mm cylinder of `tests/elastic.rs`, for any seed, installation gap and set
//! of confining stresses, with both confinements:
//!
//! ```text
//! SEEDS=1,2,3,5 GAP_RMIN=0 S3_MPA=1 cargo run --release -p gtm-lab --example elastic_consistency
//! ```
//!
//! `GAP_RMIN`: installation gap as a fraction of the smallest radius (0.1 bonds every neighbour:
//! a linear specimen). Prints E and ν (platen strain with the test's lateral strain, and strain
//! gauges) of each test and their departures from the uniaxial values.
use gtm_contact::BondStrength;
use gtm_core::material::Material;
use gtm_core::particles::ParticleStore;
use gtm_lab::{elastic_moduli, run_triaxial, run_uniaxial, ElasticModuli, ModulusWindow};
use gtm_lab::{Confinement, StressBasis, TriaxialSettings, UniaxialSettings};
use gtm_sim::{SimSettings, Simulation};
use gtm_texture::rock::LAC_DU_BONNET_RON;
use gtm_texture::{pack, Rock, Vessel};

const MM: f64 = 1e-3;
const R_MIN: f64 = 0.3 * MM;
const STEPS: u64 = 12_000;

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

fn cylinder(seed: u64, gap_m: f64) -> Simulation {
    let mut rock = Rock::from_ron_str(LAC_DU_BONNET_RON, "lac_du_bonnet.ron").unwrap();
    rock.packing.radius_min = R_MIN;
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
        ..Default::default()
    };
    let mut sim = Simulation::new(p, vec![mat], vec![], settings).unwrap();
    let strength = BondStrength::new(1e12, 1e12, 30f64.to_radians()).unwrap();
    sim.install_uniform_flat_joints(gap_m, 20e9, 1.5, 0.5, strength)
        .unwrap();
    sim
}

fn row(
    name: &str,
    m: &ElasticModuli,
    g: &ElasticModuli,
    base: Option<(&ElasticModuli, &ElasticModuli)>,
) {
    let d = |x: f64, y: f64| format!("{:+.2} %", 100.0 * (x / y - 1.0));
    let (de, dn, dge, dgn) = match base {
        Some((bm, bg)) => (
            d(m.tangent_modulus_pa, bm.tangent_modulus_pa),
            d(m.poisson_ratio, bm.poisson_ratio),
            d(g.tangent_modulus_pa, bg.tangent_modulus_pa),
            d(g.poisson_ratio, bg.poisson_ratio),
        ),
        None => Default::default(),
    };
    println!(
        "  {name:<22} E {:.4} GPa {de:>9}  nu {:.4} {dn:>9} | gauges E {:.4} GPa {dge:>9}  nu {:.4} {dgn:>9}",
        m.tangent_modulus_pa / 1e9,
        m.poisson_ratio,
        g.tangent_modulus_pa / 1e9,
        g.poisson_ratio
    );
}

fn main() {
    let gap = list("GAP_RMIN", "0")[0] * R_MIN;
    let w = ModulusWindow::default();
    for seed in list("SEEDS", "5") {
        let sim = cylinder(seed as u64, gap);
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
        let mu = elastic_moduli(&u.curve, StressBasis::Axial, w).unwrap();
        let gu = elastic_moduli(&u.gauge_curve, StressBasis::Axial, w).unwrap();
        println!(
            "seed {seed}, installation gap {gap:e} m, {} flat joints",
            sim.flat_joints().len()
        );
        row("uniaxial", &mu, &gu, None);
        for s3 in list("S3_MPA", "1") {
            for confinement in [Confinement::Membrane, Confinement::Wall] {
                let mut b = sim.clone();
                let t = run_triaxial(
                    &mut b,
                    &TriaxialSettings {
                        confining_stress_pa: s3 * 1e6,
                        platen_speed_m_s: 0.05,
                        ramp_steps: 1000,
                        sample_interval_steps: 50,
                        max_steps: STEPS,
                        wall_modulus_pa: 20e9,
                        confinement,
                        ..Default::default()
                    },
                    |_, _| {},
                )
                .unwrap();
                let mt = elastic_moduli(&t.curve, StressBasis::Deviatoric, w).unwrap();
                let gt = elastic_moduli(&t.gauge_curve, StressBasis::Deviatoric, w).unwrap();
                row(
                    &format!("{s3} MPa {confinement:?}"),
                    &mt,
                    &gt,
                    Some((&mu, &gu)),
                );
            }
        }
    }
}
