//! `cargo xtask stability`: the stability matrix on small, fast specimens.
//!
//! Every case is one test on a tiny textured specimen (6 × 12 mm, `R_min` 0.3 mm, about 800
//! particles, seconds; see [`SpecimenSize::Tiny`]) with one thing pushed to an extreme:
//!
//! | case | what |
//! |---|---|
//! | `baseline` | Lac du Bonnet, AR 1, uniaxial, time-step factor 0.5 |
//! | `baseline-tension` | the same specimen in direct tension |
//! | `stiffness-contrast-1e3` | biotite's contact and bond moduli divided by 1000 (58 GPa quartz against 58 MPa biotite) |
//! | `radius-ratio-5` | `R_max/R_min` = 5 (`R_min` 0.15 mm) |
//! | `aspect-ratio-5` | grains of aspect ratio 5, dip 0 |
//! | `aspect-ratio-5-dip-90` | aspect ratio 5, long axes along the loading axis |
//! | `confining-200mpa` | a short triaxial test at σ3 = 200 MPa (4× the UCS of this model) |
//! | `friction-1e-6`, `friction-100` | contact friction μ of every mineral |
//! | `friction-angle-0.5`, `friction-angle-85` | bond friction angle φ_b of every mineral \[deg\] |
//! | `timestep-1.0` | time-step factor 1 (the estimated stable limit) |
//! | `timestep-1.2-allowed`, `timestep-2.0-allowed` | above the limit with `allow_above_stable_limit` |
//! | `timestep-1.5-refused` | factor 1.5 without the permission: must be refused |
//! | `fixed-timestep-2x-refused` | a fixed time step of twice the critical one: must be refused |
//!
//! Each test runs with the energy ledger on. The verdict ([`classify`]):
//! * **stable**: the test ran to its end, every position/velocity/force is finite, the energy
//!   balance closed (`|H − H0 + D − W| ≤` [`ENERGY_TOLERANCE`] `· max(|W|, D, |H − H0|)`, 1e-4;
//!   `friction-100`: [`HIGH_FRICTION_ENERGY_TOLERANCE`]; see the constants for why), no
//!   particle still in contact moved more than a specimen height (one with no contact left is a
//!   fragment thrown off at failure, reported, and allowed when its kinetic energy is within the
//!   work), the peak stress is finite and positive, and
//!   (time-step cases) the peak is within [`REFERENCE_TOLERANCE`] of the factor-0.5 baseline;
//! * **error**: the run stopped with an error (printed);
//! * **FAILED**: a NaN, an open energy balance, a blow-up or an implausible result.
//!
//! Written to `<results>/stability/`: `matrix.md`, `matrix.csv`, and the run files.

use crate::cases::{
    lac_du_bonnet, prepared, run_test, specimen, specimen_cache_dir, LabCase, Protocols,
    SimOverrides, SpecimenInputs, SpecimenSize, SpecimenSummary, TestAttempt,
};
use crate::executor::{Study, StudyCase};
use crate::output::{num, sci, write_csv, write_text, Table};
use anyhow::Result;
use gtm_jobs::lab::{class_names, Protocol};
use gtm_texture::Rock;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Version of this study's code (part of every key).
pub const VERSION: u32 = 2;
/// Largest relative energy-balance error of a stable run.
///
/// Since a break books its exact energy drop (docs/energy.md, "A break") the ledger
/// closes through fracture to about 2e-5 of the work on these specimens (measured, tiny size:
/// 1.5e-5 to 3.7e-5 over the cases at time-step factor 0.5, 5.2e-5 at 1.0, 6.9e-5 at 1.2; small
/// baseline 2.2e-5), where it was 1–4e-2 by the post-peak stop when a break booked the broken
/// bond's whole strain energy. A real instability puts the error at the order of the work itself
/// (0.74 at a time-step factor of 2, stopped by the engine's energy watch). One case has its own
/// tolerance: [`HIGH_FRICTION_ENERGY_TOLERANCE`].
pub const ENERGY_TOLERANCE: f64 = 1e-4;
/// The energy tolerance of the `friction-100` case (μ = 100 on every contact and flat joint).
///
/// Its residue (measured 1.5e-3, negative: energy leaving the ledger unbooked) does not come from
/// the breaks, whose booking is exact, but from contacts that separate: a frictional contact or an
/// unbonded flat-joint element that opens within a step drops its shear force to zero, and the
/// energy of that shear spring, `|F_s|²/(2 k_s)` with `|F_s|` up to `μ F_n`, leaves without
/// being booked (the opening/closing integration error of docs/energy.md). At μ = 100 that
/// shear energy is `(μ/0.6)² ≈ 3·10⁴` times what it can be at the rock's friction, so this case
/// alone cannot meet [`ENERGY_TOLERANCE`]; 5e-3 keeps it three times above the measurement and
/// a hundred times below an instability.
pub const HIGH_FRICTION_ENERGY_TOLERANCE: f64 = 5e-3;

/// The energy tolerance of the case named `case`: [`HIGH_FRICTION_ENERGY_TOLERANCE`] for
/// `friction-100`, [`ENERGY_TOLERANCE`] for every other.
pub fn energy_tolerance(case: &str) -> f64 {
    if case == "friction-100" {
        HIGH_FRICTION_ENERGY_TOLERANCE
    } else {
        ENERGY_TOLERANCE
    }
}
/// Largest relative deviation of a time-step case's peak from the baseline's.
pub const REFERENCE_TOLERANCE: f64 = 0.1;

/// What a case is expected to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Expect {
    /// Run stably.
    Stable,
    /// Stop with a clear error.
    Error,
    /// Either (both are acceptable; only FAILED is not).
    StableOrError,
}

impl Expect {
    fn name(self) -> &'static str {
        match self {
            Expect::Stable => "stable",
            Expect::Error => "error",
            Expect::StableOrError => "stable or error",
        }
    }
}

/// One case of the matrix.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilityCase {
    /// Short name (`timestep-1.2-allowed`).
    pub name: String,
    /// What is extreme about it.
    pub description: String,
    /// The expectation.
    pub expect: Expect,
    /// Compare the peak with this case's (time-step cases: the baseline).
    pub reference: Option<String>,
    /// Specimen, settings, and one test.
    pub lab: LabCase,
}

impl StudyCase for StabilityCase {
    fn label(&self) -> String {
        self.name.clone()
    }
}

/// What a case produced: the specimen (unless its generation failed) and the test attempt, or
/// the error that came before the test.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilityOutcome {
    /// The specimen.
    pub specimen: Option<SpecimenSummary>,
    /// The error before the test started (generation, settings).
    pub setup_error: Option<String>,
    /// The test.
    pub attempt: Option<TestAttempt>,
}

/// The verdict of a case.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Verdict {
    /// Ran stably.
    Stable,
    /// Stopped with a clear error.
    Error,
    /// NaN, blow-up, open energy balance or implausible output.
    Failed,
}

impl Verdict {
    /// `stable`, `error`, `FAILED`.
    pub fn name(self) -> &'static str {
        match self {
            Verdict::Stable => "stable",
            Verdict::Error => "error",
            Verdict::Failed => "FAILED",
        }
    }

    fn meets(self, e: Expect) -> bool {
        match (self, e) {
            (Verdict::Failed, _) => false,
            (Verdict::Stable, Expect::Stable | Expect::StableOrError) => true,
            (Verdict::Error, Expect::Error | Expect::StableOrError) => true,
            _ => false,
        }
    }
}

/// The verdict of an outcome and why; `reference_peak_mpa` is the peak of the case's reference,
/// `energy_tol` the largest relative energy-balance error of a stable run ([`energy_tolerance`]).
pub fn classify(
    o: &StabilityOutcome,
    reference_peak_mpa: Option<f64>,
    energy_tol: f64,
) -> (Verdict, String) {
    if let Some(e) = &o.setup_error {
        return if e.trim().is_empty() {
            (Verdict::Failed, "an error without a message".into())
        } else {
            (Verdict::Error, e.clone())
        };
    }
    let Some(a) = &o.attempt else {
        return (Verdict::Failed, "no test ran".into());
    };
    let h = a.health;
    if let Some(h) = h {
        if !h.finite {
            let what = match &a.result {
                Err(e) => format!(" (the run stopped with: {e})"),
                Ok(_) => String::new(),
            };
            // A non-finite state reported by the engine's own error is a clear stop; one
            // that the test carried to its end is a failure.
            return match &a.result {
                Err(e) if e.contains("instability") || e.contains("finite") => (
                    Verdict::Error,
                    format!("non-finite state caught by the engine: {e}"),
                ),
                _ => (
                    Verdict::Failed,
                    format!("non-finite positions or forces{what}"),
                ),
            };
        }
    }
    let out = match &a.result {
        Err(e) => return (Verdict::Error, e.clone()),
        Ok(t) => t,
    };
    let h = out.health;
    let rep = &out.report;
    if let Some(r) = h.relative_balance_error() {
        if r.is_nan() || r > energy_tol {
            return (
                Verdict::Failed,
                format!("energy balance open: relative error {r:.2e} > {energy_tol:.0e}"),
            );
        }
    }
    // A particle still in contact that moved more than the specimen is a blow-up; one that moved
    // as far with no contact left is a fragment thrown off by the release of strain energy at
    // failure, physical when its kinetic energy is paid for by the work (the balance closed above).
    let in_contact = h
        .max_displacement_in_contact_rel
        .unwrap_or(h.max_displacement_rel);
    if in_contact.is_nan() || in_contact > 1.0 {
        return (
            Verdict::Failed,
            format!("blow-up: a particle in contact moved {in_contact:.2} specimen heights"),
        );
    }
    let thrown_off = if h.ejected > 0 {
        let paid = match h.energy_scale_j {
            Some(s) if h.ejected_max_kinetic_j.is_finite() => h.ejected_max_kinetic_j <= s,
            _ => false,
        };
        if !paid {
            return (
                Verdict::Failed,
                format!(
                    "blow-up: {} particle(s) without contacts moved up to {:.2} specimen heights \
                     with a kinetic energy of {:.3e} J that the work does not pay for",
                    h.ejected, h.max_displacement_rel, h.ejected_max_kinetic_j
                ),
            );
        }
        format!(
            ", {} particle(s) thrown off (up to {:.2} specimen heights, no contact left, kinetic \
             energy at most {:.1e} of the work)",
            h.ejected,
            h.max_displacement_rel,
            h.ejected_max_kinetic_j / h.energy_scale_j.unwrap_or(f64::NAN)
        )
    } else {
        String::new()
    };
    let peak = rep.peak_stress_mpa;
    if !(peak.is_finite() && peak > 0.0) {
        return (
            Verdict::Failed,
            format!("implausible peak stress {peak} MPa"),
        );
    }
    if let Some(e) = rep.young_modulus_gpa {
        if !(e.is_finite() && e > 0.0) {
            return (
                Verdict::Failed,
                format!("implausible Young's modulus {e} GPa"),
            );
        }
    }
    if let Some(r) = reference_peak_mpa {
        let d = (peak - r).abs() / r;
        if d.is_nan() || d > REFERENCE_TOLERANCE {
            return (
                Verdict::Failed,
                format!(
                    "silently wrong: peak {peak:.1} MPa differs from the reference {r:.1} MPa by {:.0} %",
                    100.0 * d
                ),
            );
        }
    }
    let mut why = format!("{} ({} steps)", rep.stop_reason.replace('_', "-"), h.steps);
    if let Some(r) = h.relative_balance_error() {
        why.push_str(&format!(", energy balance {r:.1e}"));
    }
    why.push_str(&thrown_off);
    (Verdict::Stable, why)
}

/// The matrix of cases on specimens of `size` (see the module docs).
pub fn cases(size: SpecimenSize) -> Vec<StabilityCase> {
    let base_rock = lac_du_bonnet();
    let protocols = Protocols::study(size);
    let uniaxial = Protocol::Uniaxial(protocols.uniaxial);
    let mk = |name: &str,
              description: &str,
              expect: Expect,
              rock: Rock,
              ar: f64,
              dip: f64,
              sim: SimOverrides,
              test: Protocol| StabilityCase {
        name: name.to_string(),
        description: description.to_string(),
        expect,
        reference: None,
        lab: LabCase {
            label: name.to_string(),
            algorithm_version: gtm_texture::ALGORITHM_VERSION,
            specimen: SpecimenInputs::new(&rock, size, ar, dip, 1),
            sim,
            tests: vec![test],
        },
    };
    let d = SimOverrides::default();
    let with_minerals = |f: &dyn Fn(&mut gtm_texture::rock::Mineral)| {
        let mut r = base_rock.clone();
        r.minerals.iter_mut().for_each(f);
        r
    };
    let mut soft = base_rock.clone();
    for m in soft.minerals.iter_mut().filter(|m| m.abbreviation == "Bt") {
        let qz = 58e9;
        m.micro.contact_modulus = qz / 1e3;
        m.micro.bond_modulus = qz / 1e3;
    }
    let mut wide = base_rock.clone();
    wide.packing.radius_ratio = 5.0;
    let triaxial = Protocol::Triaxial(gtm_lab::TriaxialSettings {
        confining_stress_pa: 200e6,
        hydrostatic_max_steps: 100_000,
        max_steps: 20_000,
        ..protocols.triaxial
    });
    let dt = |f: f64, allow: bool| SimOverrides {
        timestep_factor: f,
        allow_above_stable_limit: allow,
        ..d
    };
    let mut v = vec![
        mk(
            "baseline",
            "Lac du Bonnet, AR 1, uniaxial, time-step factor 0.5",
            Expect::Stable,
            base_rock.clone(),
            1.0,
            0.0,
            d,
            uniaxial,
        ),
        mk(
            "baseline-tension",
            "the baseline specimen in direct tension",
            Expect::Stable,
            base_rock.clone(),
            1.0,
            0.0,
            d,
            Protocol::DirectTension(protocols.tension),
        ),
        mk(
            "stiffness-contrast-1e3",
            "biotite moduli 58 MPa against 58 GPa quartz (contrast 1e3)",
            Expect::Stable,
            soft,
            1.0,
            0.0,
            d,
            uniaxial,
        ),
        mk(
            "radius-ratio-5",
            "Rmax/Rmin = 5 (Rmin 0.15 mm)",
            Expect::Stable,
            wide,
            1.0,
            0.0,
            d,
            uniaxial,
        ),
        mk(
            "aspect-ratio-5",
            "grain aspect ratio 5, dip 0",
            Expect::Stable,
            base_rock.clone(),
            5.0,
            0.0,
            d,
            uniaxial,
        ),
        mk(
            "aspect-ratio-5-dip-90",
            "grain aspect ratio 5, dip 90 (long axes along the load)",
            Expect::Stable,
            base_rock.clone(),
            5.0,
            90.0,
            d,
            uniaxial,
        ),
        mk(
            "confining-200mpa",
            "short triaxial at sigma3 = 200 MPa (20k axial steps)",
            Expect::Stable,
            base_rock.clone(),
            1.0,
            0.0,
            d,
            triaxial,
        ),
        mk(
            "friction-1e-6",
            "contact friction 1e-6 for every mineral",
            Expect::Stable,
            with_minerals(&|m| m.micro.friction = 1e-6),
            1.0,
            0.0,
            d,
            uniaxial,
        ),
        mk(
            "friction-100",
            "contact friction 100 for every mineral",
            Expect::Stable,
            with_minerals(&|m| m.micro.friction = 100.0),
            1.0,
            0.0,
            d,
            uniaxial,
        ),
        mk(
            "friction-angle-0.5",
            "bond friction angle 0.5 deg for every mineral",
            Expect::Stable,
            with_minerals(&|m| m.micro.friction_angle = 0.5f64.to_radians()),
            1.0,
            0.0,
            d,
            uniaxial,
        ),
        mk(
            "friction-angle-85",
            "bond friction angle 85 deg for every mineral",
            Expect::Stable,
            with_minerals(&|m| m.micro.friction_angle = 85f64.to_radians()),
            1.0,
            0.0,
            d,
            uniaxial,
        ),
        mk(
            "timestep-1.0",
            "time-step factor 1.0 (the estimated stable limit)",
            Expect::StableOrError,
            base_rock.clone(),
            1.0,
            0.0,
            dt(1.0, false),
            uniaxial,
        ),
        mk(
            "timestep-1.2-allowed",
            "factor 1.2 with allow_above_stable_limit",
            Expect::StableOrError,
            base_rock.clone(),
            1.0,
            0.0,
            dt(1.2, true),
            uniaxial,
        ),
        mk(
            "timestep-2.0-allowed",
            "factor 2.0 with allow_above_stable_limit",
            Expect::StableOrError,
            base_rock.clone(),
            1.0,
            0.0,
            dt(2.0, true),
            uniaxial,
        ),
        mk(
            "timestep-1.5-refused",
            "factor 1.5 without allow_above_stable_limit",
            Expect::Error,
            base_rock.clone(),
            1.0,
            0.0,
            dt(1.5, false),
            uniaxial,
        ),
        mk(
            "fixed-timestep-2x-refused",
            "fixed time step 2 x critical, not allowed",
            Expect::Error,
            base_rock.clone(),
            1.0,
            0.0,
            SimOverrides {
                fixed_timestep_of_critical: Some(2.0),
                ..d
            },
            uniaxial,
        ),
    ];
    // R_min after the size's override: 0.15 mm, so that R_max stays 0.75 mm.
    for c in v.iter_mut().filter(|c| c.name == "radius-ratio-5") {
        c.lab.specimen.rock.packing.radius_min = 0.15e-3;
    }
    for c in v.iter_mut().filter(|c| c.name.starts_with("timestep-")) {
        c.reference = Some("baseline".into());
    }
    v
}

/// Run one case (never an `Err`: every error is part of the outcome).
pub fn run_case(c: &StabilityCase, cache: Option<&Path>) -> StabilityOutcome {
    let (sp, from_cache) = match specimen(&c.lab.specimen, cache) {
        Ok(s) => s,
        Err(e) => {
            return StabilityOutcome {
                specimen: None,
                setup_error: Some(format!("{e:#}")),
                attempt: None,
            }
        }
    };
    let summary = SpecimenSummary::of(&sp, &c.lab.specimen.rock, from_cache);
    let mut sim = match prepared(&sp.sim, &c.lab.sim) {
        Ok(s) => s,
        Err(e) => {
            return StabilityOutcome {
                specimen: Some(summary),
                setup_error: Some(e.to_string()),
                attempt: None,
            }
        }
    };
    let names = class_names(&sp.classes);
    let attempt = run_test(&mut sim, &names, &c.lab.tests[0]);
    StabilityOutcome {
        specimen: Some(summary),
        setup_error: None,
        attempt: Some(attempt),
    }
}

/// One row of the matrix.
#[derive(Debug, Clone)]
pub struct MatrixRow {
    /// The case.
    pub case: StabilityCase,
    /// Its verdict and the reason.
    pub verdict: (Verdict, String),
    /// The outcome (`None` if the executor recorded a failure of the case function).
    pub outcome: Option<StabilityOutcome>,
}

/// Run the matrix (`only`: the cases whose name contains this text) and write
/// `<results>/stability/matrix.{md,csv}`; returns the rows.
///
/// # Errors
/// When the executor or the writing fails.
pub fn run(study: &Study, size: SpecimenSize, only: Option<&str>) -> Result<Vec<MatrixRow>> {
    let mut cs = cases(size);
    if let Some(f) = only {
        cs.retain(|c| c.name.contains(f));
    }
    let cache = specimen_cache_dir(&study.results_dir);
    let runs = study.run(&cs, |c| Ok(run_case(c, Some(&cache))))?;
    let outcomes: Vec<Option<StabilityOutcome>> = runs
        .iter()
        .map(|r| r.as_ref().and_then(|r| r.file.outcome.finished().cloned()))
        .collect();
    let peak_of = |name: &str| -> Option<f64> {
        cs.iter()
            .zip(&outcomes)
            .find(|(c, _)| c.name == name)
            .and_then(|(_, o)| {
                o.as_ref()?
                    .attempt
                    .as_ref()?
                    .result
                    .as_ref()
                    .ok()
                    .map(|t| t.report.peak_stress_mpa)
            })
    };
    let mut rows = Vec::new();
    for ((c, o), r) in cs.iter().zip(&outcomes).zip(&runs) {
        let verdict = match o {
            Some(o) => classify(
                o,
                c.reference.as_deref().and_then(peak_of),
                energy_tolerance(&c.name),
            ),
            None => (
                Verdict::Failed,
                r.as_ref()
                    .and_then(|r| r.file.outcome.error().map(str::to_string))
                    .unwrap_or_else(|| "not run".into()),
            ),
        };
        rows.push(MatrixRow {
            case: c.clone(),
            verdict,
            outcome: o.clone(),
        });
    }
    write_matrix(&study.dir(), size, &rows)?;
    Ok(rows)
}

fn matrix_table(rows: &[MatrixRow]) -> Table {
    let mut t = Table::new(&[
        "case",
        "what",
        "expected",
        "verdict",
        "as expected",
        "particles",
        "peak (MPa)",
        "breaks",
        "steps",
        "dt/dt_crit",
        "energy balance (rel.)",
        "max displacement / H",
        "run time (s)",
        "message",
    ]);
    for r in rows {
        let o = r.outcome.as_ref();
        let a = o.and_then(|o| o.attempt.as_ref());
        let h = a.and_then(|a| a.health);
        let ok = a.and_then(|a| a.result.as_ref().ok());
        let peak = ok.map(|t| t.report.peak_stress_mpa);
        t.push(vec![
            r.case.name.clone(),
            r.case.description.clone(),
            r.case.expect.name().into(),
            r.verdict.0.name().into(),
            if r.verdict.0.meets(r.case.expect) {
                "yes"
            } else {
                "NO"
            }
            .into(),
            o.and_then(|o| o.specimen.as_ref())
                .map(|s| s.particles.to_string())
                .unwrap_or_default(),
            num(peak, 1),
            ok.map(|t| t.report.cracks.total.to_string())
                .unwrap_or_default(),
            h.map(|h| h.steps.to_string()).unwrap_or_default(),
            num(h.map(|h| h.dt_s / h.dt_critical_s), 2),
            sci(h.and_then(|h| h.relative_balance_error()), 1),
            num(h.map(|h| h.max_displacement_rel), 3),
            num(a.map(|a| a.run_time_s), 1),
            r.verdict.1.clone(),
        ]);
    }
    t
}

fn write_matrix(dir: &Path, size: SpecimenSize, rows: &[MatrixRow]) -> Result<()> {
    let t = matrix_table(rows);
    write_csv(&dir.join("matrix.csv"), &t)?;
    let n_ok = rows
        .iter()
        .filter(|r| r.verdict.0.meets(r.case.expect))
        .count();
    let n_failed = rows
        .iter()
        .filter(|r| r.verdict.0 == Verdict::Failed)
        .count();
    let (d, h) = size.dimensions_m();
    let mut md = format!(
        "# Stability matrix\n\n\
         `cargo xtask stability`: one test per case on a {:.0} x {:.0} mm Lac du Bonnet specimen \
         ({} size), energy ledger on. A case is **stable** when it ran to its end with every \
         state finite, the energy balance closed to {ENERGY_TOLERANCE:.0e} of the work and \
         dissipation ({HIGH_FRICTION_ENERGY_TOLERANCE:.0e} for `friction-100`: contacts that \
         separate drop a shear energy of up to (μ F_n)²/2k_s unbooked), no particle still in contact moving more than a specimen height (a fragment \
         thrown off with no contact left is reported, and allowed when its kinetic energy is \
         within the work) and a finite positive \
         peak (time-step cases: within {:.0} % of the baseline's peak); **error** when it \
         stopped with an error (the message is shown); **FAILED** otherwise.\n\n\
         {n_ok} of {} cases as expected, {n_failed} FAILED.\n\n",
        d * 1e3,
        h * 1e3,
        size.name(),
        100.0 * REFERENCE_TOLERANCE,
        rows.len()
    );
    md.push_str(&t.to_markdown());
    write_text(&dir.join("matrix.md"), &md)?;
    Ok(())
}

/// Print the matrix compactly to stdout.
pub fn print(rows: &[MatrixRow]) {
    println!(
        "{:<28} {:<16} {:<8} {:>9}  message",
        "case", "expected", "verdict", "peak MPa"
    );
    for r in rows {
        let peak = r
            .outcome
            .as_ref()
            .and_then(|o| o.attempt.as_ref())
            .and_then(|a| a.result.as_ref().ok())
            .map(|t| t.report.peak_stress_mpa);
        println!(
            "{:<28} {:<16} {:<8} {:>9}  {}",
            r.case.name,
            r.case.expect.name(),
            r.verdict.0.name(),
            num(peak, 1),
            r.verdict.1
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cases::{Curve, Health, TestOutcome};

    /// A case of the matrix on a 6 × 8 mm specimen with `R_min` 0.45 mm (about 150 particles; the grain seeds of
    /// the rock must fit in its 6 mm),
    /// so that the test runs in about a second.
    fn mini(name: &str) -> StabilityCase {
        let mut c = cases(SpecimenSize::Tiny)
            .into_iter()
            .find(|c| c.name == name)
            .unwrap();
        c.lab.specimen.rock.packing.radius_min = 0.45e-3;
        c.lab.specimen.spec.vessel = gtm_texture::Vessel::Cylinder {
            diameter_m: 6e-3,
            height_m: 8e-3,
        };
        c
    }

    /// Every case but `friction-100` is held to 1e-4 of the work; that one case (a case of the
    /// matrix) has its own, wider tolerance.
    #[test]
    fn energy_tolerances() {
        let names: Vec<String> = cases(SpecimenSize::Tiny)
            .into_iter()
            .map(|c| c.name)
            .collect();
        assert!(names.iter().any(|n| n == "friction-100"));
        for n in &names {
            let t = energy_tolerance(n);
            if n == "friction-100" {
                assert_eq!(t, HIGH_FRICTION_ENERGY_TOLERANCE);
            } else {
                assert_eq!(t, 1e-4, "{n}");
            }
        }
    }

    #[test]
    fn the_matrix_covers_the_issue() {
        let names: Vec<String> = cases(SpecimenSize::Tiny)
            .into_iter()
            .map(|c| c.name)
            .collect();
        for n in [
            "stiffness-contrast-1e3",
            "radius-ratio-5",
            "aspect-ratio-5",
            "aspect-ratio-5-dip-90",
            "confining-200mpa",
            "friction-1e-6",
            "friction-100",
            "timestep-1.0",
            "timestep-1.2-allowed",
            "timestep-1.5-refused",
        ] {
            assert!(names.iter().any(|m| m == n), "{n} missing");
        }
        let c = cases(SpecimenSize::Tiny);
        let soft = c
            .iter()
            .find(|c| c.name == "stiffness-contrast-1e3")
            .unwrap();
        let m = &soft.lab.specimen.rock.minerals;
        let (lo, hi) = m.iter().fold((f64::INFINITY, 0.0f64), |(a, b), m| {
            (a.min(m.micro.bond_modulus), b.max(m.micro.bond_modulus))
        });
        assert!((hi / lo - 1e3).abs() < 1e-6, "{}", hi / lo);
        let wide = c.iter().find(|c| c.name == "radius-ratio-5").unwrap();
        assert_eq!(wide.lab.specimen.rock.packing.radius_ratio, 5.0);
        assert_eq!(wide.lab.specimen.rock.packing.radius_min, 0.15e-3);
    }

    /// A stable case runs stably (finite, energy closed, a peak); the above-limit cases
    /// without permission stop with a clear error naming the setting or the limit.
    #[test]
    fn stable_and_above_limit_cases() {
        let o = run_case(&mini("baseline"), None);
        let (v, why) = classify(&o, None, ENERGY_TOLERANCE);
        assert_eq!(v, Verdict::Stable, "{why}");
        let t = o.attempt.as_ref().unwrap().result.as_ref().unwrap();
        assert!(
            t.report.peak_stress_mpa > 1.0,
            "{}",
            t.report.peak_stress_mpa
        );
        assert!(t.health.finite);
        assert!(t.health.relative_balance_error().unwrap() < ENERGY_TOLERANCE);
        let peak = t.report.peak_stress_mpa;

        let o = run_case(&mini("timestep-1.5-refused"), None);
        let (v, why) = classify(&o, Some(peak), ENERGY_TOLERANCE);
        assert_eq!(v, Verdict::Error, "{why}");
        assert!(
            why.contains("timestep_factor") && why.contains("allow_above_stable_limit"),
            "{why}"
        );

        let o = run_case(&mini("fixed-timestep-2x-refused"), None);
        let (v, why) = classify(&o, Some(peak), ENERGY_TOLERANCE);
        assert_eq!(v, Verdict::Error, "{why}");
        assert!(why.contains("above the stable limit"), "{why}");
        assert!(v.meets(Expect::Error) && !v.meets(Expect::Stable));
    }

    fn outcome(health: Health, peak: f64) -> StabilityOutcome {
        let report: gtm_lab::TestReport = serde_json::from_value(serde_json::json!({
            "test": "uniaxial", "confining_stress_mpa": 0.0, "peak_stress_mpa": 0.0,
            "peak_deviatoric_stress_mpa": null, "axial_strain_at_peak": null,
            "young_modulus_gpa": 20.0, "young_modulus_secant_gpa": null, "poisson_ratio": null,
            "crack_initiation_stress_mpa": null, "crack_initiation_method": null,
            "crack_initiation": [], "crack_damage_stress_mpa": null, "crack_damage_method": null,
            "tensile_strength_mpa": null, "peak_force_kn": null, "disc_size_mm": null,
            "cracks": gtm_lab::CrackReport::default(), "particles": 10, "contacts": 10,
            "steps": 100, "hydrostatic_steps": null, "hydrostatic_breaks": null, "samples": 2,
            "stop_reason": "post_peak", "run_time_s": 1.0, "simulated_time_s": 1e-4,
            "dt_s": 1e-8, "quasi_static_ratio_max": 0.0, "quasi_static_ratio_mean": 0.0,
            "quasi_static_limit": 0.1, "quasi_static_warning": null,
            "confinement_max_error": null, "warnings": []
        }))
        .unwrap();
        let report = gtm_lab::TestReport {
            peak_stress_mpa: peak,
            ..report
        };
        StabilityOutcome {
            specimen: None,
            setup_error: None,
            attempt: Some(TestAttempt {
                test: "uniaxial".into(),
                result: Ok(TestOutcome {
                    test: "uniaxial".into(),
                    report,
                    curve: Curve::default(),
                    health,
                }),
                health: Some(health),
                run_time_s: 1.0,
            }),
        }
    }

    /// NaN, an open energy balance, a blow-up and a result far from the reference are FAILED.
    #[test]
    fn silent_failures_are_flagged() {
        let good = Health {
            finite: true,
            balance_error_j: Some(1e-6),
            energy_scale_j: Some(1.0),
            max_displacement_rel: 0.01,
            max_displacement_in_contact_rel: Some(0.01),
            ejected: 0,
            ejected_max_kinetic_j: 0.0,
            max_speed_m_s: 0.1,
            steps: 100,
            dt_s: 1e-8,
            dt_critical_s: 2e-8,
        };
        assert_eq!(
            classify(&outcome(good, 50.0), Some(52.0), ENERGY_TOLERANCE).0,
            Verdict::Stable
        );
        let cases = [
            (
                Health {
                    finite: false,
                    ..good
                },
                50.0,
                None,
                "non-finite",
            ),
            (
                Health {
                    balance_error_j: Some(0.5),
                    ..good
                },
                50.0,
                None,
                "energy",
            ),
            (
                Health {
                    max_displacement_rel: 3.0,
                    max_displacement_in_contact_rel: Some(3.0),
                    ..good
                },
                50.0,
                None,
                "blow-up",
            ),
            (
                Health {
                    max_displacement_rel: 3.0,
                    max_displacement_in_contact_rel: None,
                    ..good
                },
                50.0,
                None,
                "blow-up",
            ),
            (
                Health {
                    max_displacement_rel: 3.0,
                    ejected: 1,
                    ejected_max_kinetic_j: 2.0,
                    ..good
                },
                50.0,
                None,
                "does not pay",
            ),
            (good, f64::NAN, None, "implausible"),
            (good, 20.0, Some(50.0), "silently wrong"),
        ];
        for (h, peak, reference, what) in cases {
            let (v, why) = classify(&outcome(h, peak), reference, ENERGY_TOLERANCE);
            assert_eq!(v, Verdict::Failed, "{what}: {why}");
            assert!(why.contains(what), "{what}: {why}");
        }
    }

    /// A fragment thrown off with no contact left, its kinetic energy paid for by the work, is not
    /// a blow-up; the verdict says it was thrown off.
    #[test]
    fn a_fragment_thrown_off_is_stable_and_reported() {
        let h = Health {
            finite: true,
            balance_error_j: Some(1e-6),
            energy_scale_j: Some(1.0),
            max_displacement_rel: 1.3,
            max_displacement_in_contact_rel: Some(0.2),
            ejected: 1,
            ejected_max_kinetic_j: 1e-3,
            max_speed_m_s: 5.0,
            steps: 100,
            dt_s: 1e-8,
            dt_critical_s: 2e-8,
        };
        let (v, why) = classify(&outcome(h, 50.0), None, ENERGY_TOLERANCE);
        assert_eq!(v, Verdict::Stable, "{why}");
        assert!(why.contains("1 particle(s) thrown off"), "{why}");
        assert!(why.contains("1.30 specimen heights"), "{why}");
    }
}
