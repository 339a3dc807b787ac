//! One lab case of a study: build (or load from the cache) a textured specimen, run laboratory
//! tests on copies of it, and reduce each test to its report and a few health checks.
//!
//! All the code that drives `gtm_lab` for the studies lives here, so that it can be switched to
//! other job functions in one place. It uses
//! * [`gtm_jobs::lab::specimen_cached`]: the specimen cache (`<results>/cache/specimens/`, keyed
//!   by [`gtm_texture::cache_key`]), shared by every study, so cases that differ only in the
//!   protocol (the convergence study, the confining stresses of one seed) generate it once;
//! * the one test driver of `gtm_lab` ([`gtm_lab::run_test`] over [`RunningTest`], the protocol
//!   state every lab job drives), called directly rather than through
//!   [`gtm_jobs::lab::run_test_in_dir`]: a study keeps the numbers, the curve and the state checks of
//!   a test (energy balance, finiteness, displacements), not its full run directory;
//! * [`LabResult::report`] for the analysis, so a test in a study reports exactly what
//!   `gtm ucs`/`gtm tension`/`gtm triaxial` write into `summary.json`.

use anyhow::{Context, Result};
use gtm_core::GtmError;
use gtm_jobs::lab::{class_names, specimen_cached, CacheOutcome, Protocol};
pub use gtm_jobs::size::SpecimenSize;
use gtm_lab::{
    LabResult, ReportContext, ReportOptions, RunningTest, StressArea, StressStrain,
    TensionSettings, TestKind, TestReport, TriaxialSettings, UniaxialSettings,
};
use gtm_sim::{EnergyLedger, Simulation};
use gtm_texture::{Rock, Specimen, SpecimenSpec};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

const MM: f64 = 1e-3;

/// The shipped Lac du Bonnet rock (SI).
pub fn lac_du_bonnet() -> Rock {
    Rock::from_ron_str(
        gtm_texture::rock::LAC_DU_BONNET_RON,
        "data/rocks/lac_du_bonnet.ron",
    )
    .expect("the shipped rock file is valid")
}

/// What specimen to test: the rock (SI, every override applied) and the spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpecimenInputs {
    /// The rock, resolved.
    pub rock: Rock,
    /// Vessel, grain-shape overrides, seed.
    pub spec: SpecimenSpec,
}

impl SpecimenInputs {
    /// A specimen of `size` from `rock` with aspect ratio `ar`, dip angle `dip_deg` (dip
    /// direction 0) and `seed`.
    pub fn new(rock: &Rock, size: SpecimenSize, ar: f64, dip_deg: f64, seed: u64) -> Self {
        SpecimenInputs {
            rock: size.rock(rock.clone()),
            spec: SpecimenSpec {
                vessel: size.vessel(),
                aspect_ratio: Some(ar),
                dip_direction_rad: Some(0.0),
                dip_angle_rad: Some(dip_deg.to_radians()),
                seed,
            },
        }
    }
}

/// Simulation settings applied to the specimen before each test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SimOverrides {
    /// `SimSettings::timestep_factor`.
    pub timestep_factor: f64,
    /// `SimSettings::fixed_timestep_s`, as a multiple of the specimen's critical time step.
    pub fixed_timestep_of_critical: Option<f64>,
    /// `SimSettings::allow_above_stable_limit`.
    pub allow_above_stable_limit: bool,
    /// `SimSettings::local_damping`.
    pub local_damping: f64,
    /// `SimSettings::density_scaling`.
    pub density_scaling: bool,
    /// `SimSettings::track_energy` (the energy-balance check).
    pub track_energy: bool,
    /// The Verlet skin as a multiple of the specimen's mean radius (`None`: the specimen's own,
    /// 10 % of the mean radius). Left out of the RON text when `None`, so the cases made before
    /// the field keep their keys.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub skin_of_mean_radius: Option<f64>,
}

impl Default for SimOverrides {
    /// The specimen's own settings: factor 0.5, local damping 0.7, no density scaling; energy
    /// tracked (a few flops per contact) so that every test reports its balance.
    fn default() -> Self {
        SimOverrides {
            timestep_factor: 0.5,
            fixed_timestep_of_critical: None,
            allow_above_stable_limit: false,
            local_damping: 0.7,
            density_scaling: false,
            track_energy: true,
            skin_of_mean_radius: None,
        }
    }
}

/// The test protocols of the studies on a specimen of `size` (see the module docs of each
/// protocol): faster than the `gtm_lab` defaults, which are meant for the 25 × 50 mm specimen;
/// the convergence study measures what this costs in accuracy.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Protocols {
    /// Uniaxial compression.
    pub uniaxial: UniaxialSettings,
    /// Direct tension.
    pub tension: TensionSettings,
    /// Triaxial compression (σ3 set per case).
    pub triaxial: TriaxialSettings,
}

impl Protocols {
    /// Platens 0.05 m/s each, grips 0.01 m/s each, 1000-step ramps, a sample every 50 steps,
    /// grips `min(2.5 mm, H/5)` thick.
    pub fn study(size: SpecimenSize) -> Self {
        let (_, h) = size.dimensions_m();
        Protocols {
            uniaxial: UniaxialSettings {
                platen_speed_m_s: 0.05,
                ramp_steps: 1000,
                max_steps: 1_000_000,
                sample_interval_steps: 50,
                ..Default::default()
            },
            tension: TensionSettings {
                grip_thickness_m: (2.5 * MM).min(h / 5.0),
                grip_speed_m_s: 0.01,
                ramp_steps: 1000,
                max_steps: 1_000_000,
                sample_interval_steps: 25,
                ..Default::default()
            },
            triaxial: TriaxialSettings {
                platen_speed_m_s: 0.05,
                ramp_steps: 1000,
                max_steps: 1_000_000,
                sample_interval_steps: 50,
                ..Default::default()
            },
        }
    }
}

/// One case: a specimen, the settings, the tests.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabCase {
    /// Label for tables and progress lines.
    pub label: String,
    /// [`gtm_texture::ALGORITHM_VERSION`] when the case was made (a new genesis gives new keys).
    pub algorithm_version: u32,
    /// The specimen.
    pub specimen: SpecimenInputs,
    /// Simulation settings of the tests.
    pub sim: SimOverrides,
    /// The tests, each on a fresh copy of the specimen.
    pub tests: Vec<Protocol>,
}

impl crate::executor::StudyCase for LabCase {
    fn label(&self) -> String {
        self.label.clone()
    }
}

/// Mineral and contact-class shares and other statistics of the specimen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpecimenSummary {
    /// Particles.
    pub particles: usize,
    /// Parallel bonds (grain boundaries).
    pub parallel_bonds: usize,
    /// Flat joints (inside grains).
    pub flat_joints: usize,
    /// Mineral abbreviation and achieved volume share \[%\].
    pub mineral_percent: Vec<(String, f64)>,
    /// Contact-class name and share of the bonded contacts \[%\].
    pub class_percent: Vec<(String, f64)>,
    /// Share of grain-boundary (inter-grain) contacts \[%\].
    #[serde(with = "crate::output::nan_as_null")]
    pub inter_grain_percent: f64,
    /// Mean aspect ratio of the grains.
    #[serde(with = "crate::output::nan_as_null")]
    pub mean_aspect_ratio: f64,
    /// Mean dip angle of the grains' long axes \[deg\].
    #[serde(with = "crate::output::nan_as_null")]
    pub mean_dip_angle_deg: f64,
    /// Porosity.
    #[serde(with = "crate::output::nan_as_null")]
    pub porosity: f64,
    /// Whether the genesis reached its criteria.
    pub genesis_converged: bool,
    /// Genesis + texture time of the generation \[s\] (the original generation's when the
    /// specimen was loaded from the cache).
    #[serde(with = "crate::output::nan_as_null")]
    pub generation_time_s: f64,
    /// Loaded from the specimen cache.
    pub from_cache: bool,
    /// Critical time step of the bonded specimen \[s\].
    #[serde(with = "crate::output::nan_as_null")]
    pub dt_critical_s: f64,
}

impl SpecimenSummary {
    /// The summary of a specimen made from `rock`.
    pub fn of(s: &Specimen, rock: &Rock, from_cache: bool) -> Self {
        let st = &s.stats;
        SpecimenSummary {
            particles: st.particles,
            parallel_bonds: s.sim.parallel_bonds().len(),
            flat_joints: s.sim.flat_joints().len(),
            mineral_percent: st
                .minerals
                .iter()
                .zip(&rock.minerals)
                .map(|(m, r)| (r.abbreviation.clone(), m.achieved_percent))
                .collect(),
            class_percent: st
                .classes
                .iter()
                .map(|c| (c.name.clone(), c.percent))
                .collect(),
            inter_grain_percent: st.inter_grain_percent,
            mean_aspect_ratio: st.mean_aspect_ratio,
            mean_dip_angle_deg: st.mean_dip_angle_deg,
            porosity: st.porosity,
            genesis_converged: st.genesis_converged,
            generation_time_s: st.genesis_time_s + st.texture_time_s,
            from_cache,
            dt_critical_s: s.sim.dt_critical,
        }
    }
}

/// A sampled curve, thinned to at most [`CURVE_POINTS`] points: compression tests hold ε_a,
/// ε_l, ε_v and σ1 (MPa); direct tension holds the strain in `axial_strain` and the tensile
/// stress in `stress_mpa` (ε_l, ε_v empty).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// Axial strain (contraction-positive; extension-positive in tension).
    #[serde(with = "crate::output::vec_nan_as_null")]
    pub axial_strain: Vec<f64>,
    /// Lateral strain (contraction-positive).
    #[serde(with = "crate::output::vec_nan_as_null")]
    pub lateral_strain: Vec<f64>,
    /// Volumetric strain.
    #[serde(with = "crate::output::vec_nan_as_null")]
    pub volumetric_strain: Vec<f64>,
    /// Axial (or tensile) stress \[MPa\].
    #[serde(with = "crate::output::vec_nan_as_null")]
    pub stress_mpa: Vec<f64>,
}

impl Curve {
    /// The thinned curve of a test's stress-strain curve, stresses in MPa.
    fn of(c: &StressStrain) -> Self {
        Curve {
            axial_strain: thin(&c.axial_strain),
            lateral_strain: thin(&c.lateral_strain),
            volumetric_strain: thin(&c.volumetric_strain),
            stress_mpa: thin(&c.stress_pa).iter().map(|s| s / 1e6).collect(),
        }
    }
}

/// Most points kept of a curve.
pub const CURVE_POINTS: usize = 200;

fn thin(v: &[f64]) -> Vec<f64> {
    if v.len() <= CURVE_POINTS {
        return v.to_vec();
    }
    let n = v.len();
    (0..CURVE_POINTS)
        .map(|k| v[k * (n - 1) / (CURVE_POINTS - 1)])
        .collect()
}

/// The state of a simulation after a test (or at the error that stopped it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Health {
    /// Every position, velocity, spin, force and torque is finite.
    pub finite: bool,
    /// Energy balance error `H − H0 + D − W` \[J\] (`None` without energy tracking).
    pub balance_error_j: Option<f64>,
    /// The energy scale it is compared with: `max(|W|, D, |H − H0|)` \[J\].
    pub energy_scale_j: Option<f64>,
    /// Largest particle displacement over the test, relative to the specimen height.
    #[serde(with = "crate::output::nan_as_null")]
    pub max_displacement_rel: f64,
    /// Largest displacement over the test of a particle that still has an active contact at the
    /// end, relative to the specimen height (`None` in run files written before it was kept).
    #[serde(default)]
    pub max_displacement_in_contact_rel: Option<f64>,
    /// Particles that moved more than one specimen height and have no active contact at the end:
    /// fragments thrown off the specimen (`0` in run files written before it was kept).
    #[serde(default)]
    pub ejected: u32,
    /// The largest kinetic energy `m v²/2 + I ω²/2` \[J\] of an ejected particle at the end (0
    /// with none).
    #[serde(default)]
    pub ejected_max_kinetic_j: f64,
    /// Largest particle speed at the end \[m/s\].
    #[serde(with = "crate::output::nan_as_null")]
    pub max_speed_m_s: f64,
    /// Steps of the simulation during the test.
    pub steps: u64,
    /// Time step \[s\] and critical time step \[s\] at the end.
    #[serde(with = "crate::output::nan_as_null")]
    pub dt_s: f64,
    /// Critical time step \[s\] at the end.
    #[serde(with = "crate::output::nan_as_null")]
    pub dt_critical_s: f64,
}

impl Health {
    /// `|balance error| / energy scale` (`None` without energy tracking or with no energy).
    pub fn relative_balance_error(&self) -> Option<f64> {
        match (self.balance_error_j, self.energy_scale_j) {
            (Some(e), Some(s)) if s > 0.0 => Some(e.abs() / s),
            (Some(e), Some(_)) => Some(if e == 0.0 { 0.0 } else { f64::INFINITY }),
            _ => None,
        }
    }

    fn of(sim: &Simulation, initial: &[gtm_core::Vec3], height: f64, steps: u64) -> Self {
        let p = &sim.particles;
        let finite = p.pos.iter().all(|x| x.is_finite())
            && p.vel.iter().all(|x| x.is_finite())
            && p.omega.iter().all(|x| x.is_finite())
            && p.force.iter().all(|x| x.is_finite())
            && p.torque.iter().all(|x| x.is_finite());
        let fold_max = |m: f64, d: f64| {
            if d.is_finite() {
                m.max(d)
            } else {
                f64::INFINITY
            }
        };
        let disp: Vec<f64> = p
            .pos
            .iter()
            .zip(initial)
            .map(|(a, b)| (*a - *b).length())
            .collect();
        let max_disp = disp.iter().copied().fold(0.0, fold_max);
        let contacts = sim.contact_counts();
        let max_disp_in_contact = disp
            .iter()
            .zip(&contacts)
            .filter(|(_, &c)| c > 0)
            .map(|(&d, _)| d)
            .fold(0.0, fold_max);
        let (mut ejected, mut ejected_max_kinetic_j) = (0u32, 0.0f64);
        for (i, (&d, &c)) in disp.iter().zip(&contacts).enumerate() {
            if c == 0 && d > height {
                ejected += 1;
                let k = 0.5 * p.mass[i] * p.vel[i].length_squared()
                    + 0.5 * p.inertia[i] * p.omega[i].length_squared();
                ejected_max_kinetic_j = fold_max(ejected_max_kinetic_j, k);
            }
        }
        let max_speed = p.vel.iter().map(|v| v.length()).fold(0.0, |m: f64, v| {
            if v.is_finite() {
                m.max(v)
            } else {
                f64::INFINITY
            }
        });
        let e: &EnergyLedger = &sim.energy;
        let tracked = sim.settings.track_energy && e.reference.is_some();
        let scale = e
            .external_work()
            .abs()
            .max(e.dissipated().abs())
            .max((e.mechanical() - e.reference.unwrap_or(0.0)).abs());
        Health {
            finite,
            balance_error_j: tracked.then(|| e.balance_error()),
            energy_scale_j: tracked.then_some(scale),
            max_displacement_rel: max_disp / height,
            max_displacement_in_contact_rel: Some(max_disp_in_contact / height),
            ejected,
            ejected_max_kinetic_j,
            max_speed_m_s: max_speed,
            steps,
            dt_s: sim.dt,
            dt_critical_s: sim.dt_critical,
        }
    }
}

/// What one test produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestOutcome {
    /// `uniaxial`, `direct_tension`, `triaxial`.
    pub test: String,
    /// The report (as `summary.json` of the CLI).
    pub report: TestReport,
    /// The curve.
    pub curve: Curve,
    /// The state checks.
    pub health: Health,
}

/// A test that ran, or stopped with an error.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestAttempt {
    /// `uniaxial`, `direct_tension`, `triaxial`.
    pub test: String,
    /// The outcome, or the error message that stopped the test.
    pub result: std::result::Result<TestOutcome, String>,
    /// The state of the simulation at the end or at the error (`None` when the error came
    /// before the first step).
    pub health: Option<Health>,
    /// Wall-clock time \[s\].
    pub run_time_s: f64,
}

/// What a case produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LabOutcome {
    /// The specimen.
    pub specimen: SpecimenSummary,
    /// The tests, in the order of [`LabCase::tests`].
    pub tests: Vec<TestOutcome>,
}

impl LabOutcome {
    /// The first test of this kind (`uniaxial`, `direct_tension`, `triaxial`).
    pub fn test(&self, name: &str) -> Option<&TestOutcome> {
        self.tests.iter().find(|t| t.test == name)
    }
}

/// Where the specimen cache lives under a results directory.
pub fn specimen_cache_dir(results: &Path) -> PathBuf {
    results.join("cache").join("specimens")
}

/// The specimen of `inputs`, from the cache when it holds it.
///
/// # Errors
/// Those of the generation and of the cache.
pub fn specimen(inputs: &SpecimenInputs, cache: Option<&Path>) -> Result<(Specimen, bool)> {
    let (s, c) = specimen_cached(&inputs.rock, &inputs.spec, cache, &mut |_, _| {})
        .map_err(|e| anyhow::anyhow!("{e}"))
        .context("specimen generation")?;
    Ok((s, matches!(c, CacheOutcome::Hit(_))))
}

/// Apply `o` to a copy of the specimen's simulation, ready for a test: crack log on, energy
/// ledger restarted, everything derived rebuilt at the first step.
///
/// # Errors
/// [`GtmError::InvalidInput`] naming the setting when the settings are invalid (a time-step
/// factor above 1 without `allow_above_stable_limit`, ...).
pub fn prepared(
    specimen: &Simulation,
    o: &SimOverrides,
) -> std::result::Result<Simulation, GtmError> {
    let mut sim = specimen.clone();
    let s = &mut sim.settings;
    s.timestep_factor = o.timestep_factor;
    s.fixed_timestep_s = o
        .fixed_timestep_of_critical
        .map(|f| f * specimen.dt_critical);
    s.allow_above_stable_limit = o.allow_above_stable_limit;
    s.local_damping = o.local_damping;
    s.density_scaling = o.density_scaling;
    s.track_energy = o.track_energy;
    s.record_cracks = true;
    s.validate("sim")?;
    if let Some(f) = o.skin_of_mean_radius {
        let r = &sim.particles.radius;
        let mean = r.iter().sum::<f64>() / r.len().max(1) as f64;
        gtm_core::error::require_positive("sim.skin_of_mean_radius", f)?;
        sim.set_skin(f * mean)?;
    }
    sim.energy = EnergyLedger::default();
    sim.invalidate();
    Ok(sim)
}

/// Run one test on a prepared simulation (see [`prepared`]) and report it. Never panics on a
/// failing simulation: the error and the state at the error are returned in the attempt.
pub fn run_test(sim: &mut Simulation, class_names: &[String], protocol: &Protocol) -> TestAttempt {
    let test = protocol.name().to_string();
    let clock = Instant::now();
    let initial = sim.particles.pos.clone();
    let height = gtm_lab::platens::CylinderExtent::of(&sim.particles).height();
    let step0 = sim.step;
    let t0 = sim.time;
    let cracks0 = sim.cracks.len();
    let contacts = sim.parallel_bonds().len() + sim.flat_joints().len();
    let options = ReportOptions::default();
    let result = (|| -> std::result::Result<(TestReport, Curve), GtmError> {
        if protocol.kind() == TestKind::Brazilian {
            return Err(GtmError::invalid(
                "test",
                "brazilian",
                "the studies run uniaxial, triaxial and direct tension tests",
            ));
        }
        let r = gtm_lab::run_test::<RunningTest>(sim, protocol, StressArea::Auto, |_, _| {})?;
        let ctx = Ctx {
            cracks0,
            contacts,
            t0,
            run_time_s: clock.elapsed().as_secs_f64(),
        };
        // Every test left has a stress-strain curve (the Brazilian test is refused above).
        let curve = r.stress_strain().map(|c| Curve::of(&c)).unwrap_or_default();
        Ok((r.report(&ctx.of(sim, class_names), &options), curve))
    })();
    let health = Health::of(sim, &initial, height, sim.step - step0);
    let run_time_s = clock.elapsed().as_secs_f64();
    TestAttempt {
        test: test.clone(),
        result: result
            .map(|(report, curve)| TestOutcome {
                test,
                report,
                curve,
                health,
            })
            .map_err(|e| e.to_string()),
        health: Some(health),
        run_time_s,
    }
}

/// What a [`ReportContext`] needs besides the simulation.
struct Ctx {
    cracks0: usize,
    contacts: usize,
    t0: f64,
    run_time_s: f64,
}

impl Ctx {
    fn of<'a>(&self, sim: &'a Simulation, class_names: &'a [String]) -> ReportContext<'a> {
        ReportContext {
            cracks: &sim.cracks[self.cracks0..],
            class_names,
            particles: sim.particles.len(),
            contacts: self.contacts,
            run_time_s: self.run_time_s,
            simulated_time_s: sim.time - self.t0,
            dt_s: sim.dt,
        }
    }
}

/// Run a case: the specimen (cached under `cache`), then each test on a fresh copy.
///
/// # Errors
/// The first error of the generation, of the settings or of a test (with the test named).
pub fn run_lab_case(case: &LabCase, cache: Option<&Path>) -> Result<LabOutcome> {
    let (specimen, from_cache) = specimen(&case.specimen, cache)?;
    let names = class_names(&specimen.classes);
    let summary = SpecimenSummary::of(&specimen, &case.specimen.rock, from_cache);
    let mut tests = Vec::new();
    for p in &case.tests {
        let mut sim = prepared(&specimen.sim, &case.sim)
            .map_err(|e| anyhow::anyhow!("{e}"))
            .context("simulation settings")?;
        let a = run_test(&mut sim, &names, p);
        match a.result {
            Ok(t) => tests.push(t),
            Err(e) => anyhow::bail!("{} test: {e}", a.test),
        }
    }
    Ok(LabOutcome {
        specimen: summary,
        tests,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thinning_keeps_the_ends() {
        let v: Vec<f64> = (0..1000).map(|i| i as f64).collect();
        let t = thin(&v);
        assert_eq!(t.len(), CURVE_POINTS);
        assert_eq!(t[0], 0.0);
        assert_eq!(*t.last().unwrap(), 999.0);
        assert_eq!(thin(&v[..10]), v[..10].to_vec());
    }

    #[test]
    fn sizes_and_protocols_are_valid() {
        let rock = lac_du_bonnet();
        for s in [SpecimenSize::Tiny, SpecimenSize::Small, SpecimenSize::Paper] {
            let i = SpecimenInputs::new(&rock, s, 2.0, 30.0, 1);
            i.rock.validate().unwrap();
            i.spec.vessel.validate().unwrap();
            let p = Protocols::study(s);
            p.uniaxial.validate().unwrap();
            assert!(2.0 * p.tension.grip_thickness_m < s.dimensions_m().1);
        }
        assert_eq!(
            SpecimenSize::Tiny.rock(rock.clone()).packing.radius_min,
            0.3e-3
        );
        assert_eq!(
            SpecimenSize::Small.rock(rock.clone()).packing.radius_min,
            rock.packing.radius_min
        );
    }

    #[test]
    fn settings_above_the_limit_are_refused_unless_allowed() {
        let sim = crate::test_util::bonded_block();
        let o = SimOverrides {
            timestep_factor: 1.5,
            ..Default::default()
        };
        let e = prepared(&sim, &o).unwrap_err().to_string();
        assert!(e.contains("timestep_factor"), "{e}");
        let ok = prepared(
            &sim,
            &SimOverrides {
                allow_above_stable_limit: true,
                ..o
            },
        )
        .unwrap();
        assert_eq!(ok.settings.timestep_factor, 1.5);
        assert!(ok.settings.record_cracks && ok.settings.track_energy);
    }

    /// The skin override: a multiple of the mean radius, refused by name when not positive,
    /// and absent from the RON text (the key) when not set.
    #[test]
    fn the_skin_is_a_multiple_of_the_mean_radius() {
        let sim = crate::test_util::bonded_block();
        let r = &sim.particles.radius;
        let mean = r.iter().sum::<f64>() / r.len() as f64;
        let o = SimOverrides {
            skin_of_mean_radius: Some(0.3),
            ..Default::default()
        };
        let s = prepared(&sim, &o).unwrap();
        assert!((s.skin() - 0.3 * mean).abs() < 1e-18, "{}", s.skin());
        let e = prepared(
            &sim,
            &SimOverrides {
                skin_of_mean_radius: Some(-1.0),
                ..o
            },
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("sim.skin_of_mean_radius"), "{e}");
        let text = ron::to_string(&SimOverrides::default()).unwrap();
        assert!(!text.contains("skin"), "{text}");
        assert!(ron::to_string(&o)
            .unwrap()
            .contains("skin_of_mean_radius:Some(0.3)"));
    }

    /// A whole case on a 6 × 8 mm specimen with `R_min` 0.45 mm (about 150 particles): generation, uniaxial and
    /// direct tension, the numbers a sweep extracts.
    #[test]
    fn a_lab_case_runs_both_tests() {
        let rock = lac_du_bonnet();
        let mut specimen = SpecimenInputs::new(&rock, SpecimenSize::Tiny, 2.0, 30.0, 3);
        specimen.rock.packing.radius_min = 0.45e-3;
        specimen.spec.vessel = gtm_texture::Vessel::Cylinder {
            diameter_m: 6e-3,
            height_m: 8e-3,
        };
        let p = Protocols::study(SpecimenSize::Tiny);
        let case = LabCase {
            label: "mini".into(),
            algorithm_version: gtm_texture::ALGORITHM_VERSION,
            specimen,
            sim: SimOverrides::default(),
            tests: vec![
                Protocol::Uniaxial(p.uniaxial),
                Protocol::DirectTension(p.tension),
            ],
        };
        let o = run_lab_case(&case, None).unwrap();
        assert!(o.specimen.particles > 30, "{}", o.specimen.particles);
        assert_eq!(o.specimen.mineral_percent.len(), 4);
        let shares: f64 = o.specimen.class_percent.iter().map(|c| c.1).sum();
        assert!((shares - 100.0).abs() < 1e-6, "{shares}");
        let u = o.test("uniaxial").unwrap();
        let t = o.test("direct_tension").unwrap();
        assert!(u.report.peak_stress_mpa > t.report.tensile_strength_mpa.unwrap());
        assert!(t.report.tensile_strength_mpa.unwrap() > 0.0);
        assert!(u.health.finite && t.health.finite);
        assert!(!u.curve.axial_strain.is_empty() && u.curve.axial_strain.len() <= CURVE_POINTS);
        // The outcome survives the JSON round trip of the run files.
        let back: LabOutcome = serde_json::from_str(&serde_json::to_string(&o).unwrap()).unwrap();
        assert_eq!(back.tests.len(), 2);
    }
}
