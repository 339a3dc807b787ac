//! `cargo xtask calibrate`: the two-stage calibration of docs/grain-texture.md.
//!
//! * **Stage 1**, per mineral, on the single-mineral model ([`gtm_texture::single_mineral_specimen`]:
//!   the rock's packing with every contact a flat joint of that mineral): the flat-joint
//!   parameters `E_b` (with `E_c` in its file ratio to `E_b`), `σ_t,b`, `C_b` and `φ_b` are
//!   tuned to the mineral's E, TS, UCS and Hoek-Brown m (Table 3).
//! * **Stage 2**, on the textured specimen with the stage-1 minerals: the attenuation
//!   coefficients `α_E`, `α_k`, `α_t`, `α_C`, `α_φ` (Eq. 7–8) are tuned to the rock's E, ν, TS,
//!   UCS and m (laboratory values).
//!
//! One *evaluation* of a parameter set is three tests on fresh copies of one specimen: uniaxial
//! compression (E, ν, UCS), direct tension (TS) and triaxial compression at the targets file's
//! confining stress σ3. E and ν are those of the strain gauges (axial over the middle half,
//! lateral on the mid-height band, as a laboratory measures them): the platen gap also holds the
//! compliance of the platen contacts (modulus 60 GPa by default), which grows with the
//! specimen's stiffness. On the tiny quartz model with `E_b` = 174 GPa the platen-based E was
//! 17 % below the gauges' (76.4 against 92.2 GPa), at `E_b` = 58 GPa 7 %.
//! m is the s = 1 Hoek-Brown envelope through the two peaks:
//! `m = (σc/σ3) (((σ1 − σ3)/σc)² − 1)`.
//!
//! **Solver.** The known monotone relations (E ∝ E_b exactly; TS rises with σ_t,b; UCS with
//! C_b; m with φ_b; ν with the stiffness ratio) are written as a prior Jacobian of
//! `ln(result)` against `ln(parameter)` ([`stage1_prior`], [`stage2_prior`]). Each iteration
//! takes the Newton step `J Δx = ln(target mid) − ln(result)`, clipped to a factor of 3 per
//! parameter and to the parameter bounds, and after each evaluation J gets Broyden's update
//! `J += (Δy − J Δx) Δxᵀ / (Δxᵀ Δx)`; a diagonal term that the update would push below a
//! quarter (or above four times) of its prior is clamped there, so that noise in a brittle result
//! never reverses a known relation. An evaluation worse than the best so far ([`merit`]) is not
//! built on: the next step starts from the best point with half the trust radius. A problem stops when every result is inside its range or
//! after `max_evaluations`.
//!
//! Every evaluation's tests are cases of the [`Study`] executor: cached by their inputs, run in
//! parallel (the four minerals of stage 1 together), and an interrupted calibration resumes
//! where it stopped (the iterations are deterministic given the results, so a rerun walks the
//! same path through the cache).
//!
//! Outputs in `<results>/calibrate-<size>/`: `runs.csv` (every evaluation: parameters, results,
//! error per target, run time), `calibration.md`, `error_vs_runs.png` (the normalised error
//! `|result − mid| / half-width` per target against the evaluation number; ≤ 1 is inside) and
//! the calibrated rock file `<rock>_calibrated.ron`.

#![allow(clippy::needless_range_loop)] // small dense linear algebra reads better with indices

use crate::cases::{
    prepared, run_test, Protocols, SimOverrides, SpecimenSize, SpecimenSummary, TestOutcome,
};
use crate::executor::{partition, Study, StudyCase};
use crate::output::{num, write_text, Table};
use anyhow::{anyhow, bail, Context, Result};
use gtm_jobs::lab::{class_names, Protocol};
use gtm_plot::{colour, Legend, LinePlot, Panels, Series, SeriesStyle};
use gtm_texture::{
    apply_texture, pack, single_mineral_specimen, PackedSpecimen, Rock, SpecimenSpec,
};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Version of the calibration cases (part of every key).
pub const VERSION: u32 = 1;

/// A target range `(low, high)` in the unit of its field.
pub type Range = (f64, f64);

/// Targets of one mineral (stage 1).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MineralTargets {
    /// Abbreviation of the mineral in the rock file.
    pub abbreviation: String,
    /// Young's modulus \[GPa\].
    pub young_modulus_gpa: Range,
    /// Uniaxial compressive strength \[MPa\].
    pub ucs_mpa: Range,
    /// Direct tensile strength \[MPa\].
    pub tensile_strength_mpa: Range,
    /// Hoek-Brown m \[-\].
    pub hoek_brown_m: Range,
}

/// Targets of the rock (stage 2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RockTargets {
    /// Young's modulus \[GPa\].
    pub young_modulus_gpa: Range,
    /// Poisson's ratio \[-\].
    pub poisson_ratio: Range,
    /// Uniaxial compressive strength \[MPa\].
    pub ucs_mpa: Range,
    /// Direct tensile strength \[MPa\].
    pub tensile_strength_mpa: Range,
    /// Hoek-Brown m \[-\].
    pub hoek_brown_m: Range,
}

/// The targets file (`data/targets/lac_du_bonnet.ron`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationTargets {
    /// The rock file to start from, relative to the workspace root.
    pub rock_file: String,
    /// Confining stress of the triaxial test that gives m \[MPa\].
    pub hoek_brown_confining_mpa: f64,
    /// Stage-1 targets per mineral.
    pub minerals: Vec<MineralTargets>,
    /// Stage-2 targets.
    pub rock: RockTargets,
}

impl CalibrationTargets {
    /// Parse and check a targets file; errors name the file, line or field.
    ///
    /// # Errors
    /// A syntax error (with the line) or a range that is not `0 < low ≤ high`.
    pub fn from_ron_str(text: &str, source: &str) -> Result<Self> {
        let t: CalibrationTargets = ron::Options::default().from_str(text).map_err(|e| {
            anyhow!(
                "{source}:{}: column {}: {}",
                e.span.start.line,
                e.span.start.col,
                e.code
            )
        })?;
        let check = |field: String, r: Range| -> Result<()> {
            if !(r.0.is_finite() && r.1.is_finite() && r.0 > 0.0 && r.0 <= r.1) {
                bail!(
                    "{source}: {field} = ({}, {}): a range must have 0 < low <= high",
                    r.0,
                    r.1
                );
            }
            Ok(())
        };
        if !(t.hoek_brown_confining_mpa.is_finite() && t.hoek_brown_confining_mpa > 0.0) {
            bail!(
                "{source}: hoek_brown_confining_mpa = {}: must be > 0 MPa",
                t.hoek_brown_confining_mpa
            );
        }
        for (k, m) in t.minerals.iter().enumerate() {
            for (q, r) in mineral_quantities().iter().zip(m.ranges()) {
                check(format!("minerals[{k}].{}", q.field), r)?;
            }
        }
        for (q, r) in rock_quantities().iter().zip(t.rock.ranges()) {
            check(format!("rock.{}", q.field), r)?;
        }
        Ok(t)
    }
}

impl MineralTargets {
    /// Ranges in the order of [`mineral_quantities`].
    pub fn ranges(&self) -> Vec<Range> {
        vec![
            self.young_modulus_gpa,
            self.tensile_strength_mpa,
            self.ucs_mpa,
            self.hoek_brown_m,
        ]
    }
}

impl RockTargets {
    /// Ranges in the order of [`rock_quantities`].
    pub fn ranges(&self) -> Vec<Range> {
        vec![
            self.young_modulus_gpa,
            self.poisson_ratio,
            self.tensile_strength_mpa,
            self.ucs_mpa,
            self.hoek_brown_m,
        ]
    }
}

/// A calibrated quantity.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// Young's modulus, GPa (uniaxial test, tangent at 50 % of the peak, strain gauges).
    E,
    /// Poisson's ratio (uniaxial test, strain gauges).
    Nu,
    /// Direct tensile strength, MPa.
    Ts,
    /// Uniaxial compressive strength, MPa.
    Ucs,
    /// Hoek-Brown m from the UCS and the triaxial peak.
    M,
}

/// A quantity with its names.
#[derive(Debug, Clone, Copy)]
pub struct QuantityName {
    /// The quantity.
    pub q: Quantity,
    /// Short name in tables.
    pub short: &'static str,
    /// Field of the targets file.
    pub field: &'static str,
}

impl Quantity {
    /// The quantity with its table name and targets-file field.
    pub const fn named(self) -> QuantityName {
        let (short, field) = match self {
            Quantity::E => ("E (GPa)", "young_modulus_gpa"),
            Quantity::Nu => ("nu", "poisson_ratio"),
            Quantity::Ts => ("TS (MPa)", "tensile_strength_mpa"),
            Quantity::Ucs => ("UCS (MPa)", "ucs_mpa"),
            Quantity::M => ("m", "hoek_brown_m"),
        };
        QuantityName {
            q: self,
            short,
            field,
        }
    }
}

/// Stage-1 quantities, in the order of the parameters that own them.
pub fn mineral_quantities() -> [QuantityName; 4] {
    [Quantity::E, Quantity::Ts, Quantity::Ucs, Quantity::M].map(Quantity::named)
}

/// Stage-2 quantities, in the order of the parameters that own them.
pub fn rock_quantities() -> [QuantityName; 5] {
    [
        Quantity::E,
        Quantity::Nu,
        Quantity::Ts,
        Quantity::Ucs,
        Quantity::M,
    ]
    .map(Quantity::named)
}

/// Names of the stage-1 parameters (log-space variables `ln E_b`, `ln σ_t,b`, `ln C_b`,
/// `ln tan φ_b`).
pub const STAGE1_PARAMS: [&str; 4] = ["E_b (GPa)", "sigma_t,b (MPa)", "C_b (MPa)", "phi_b (deg)"];
/// Names of the stage-2 parameters (log-space variables `ln α`).
pub const STAGE2_PARAMS: [&str; 5] = ["alpha_E", "alpha_k", "alpha_t", "alpha_C", "alpha_phi"];

/// Prior Jacobian of stage 1, `∂ ln(E, TS, UCS, m) / ∂ ln(E_b, σ_t,b, C_b, tan φ_b)`: E is
/// proportional to the moduli and independent of the strengths; TS follows σ_t,b; UCS mostly
/// C_b, partly σ_t,b and φ_b; m rises with φ_b and with C_b/σ_t,b.
pub fn stage1_prior() -> Vec<Vec<f64>> {
    vec![
        vec![1.0, 0.0, 0.0, 0.0],
        vec![0.0, 0.9, 0.1, 0.0],
        vec![0.0, 0.3, 0.6, 0.3],
        vec![0.0, -0.3, 0.3, 0.8],
    ]
}

/// Prior Jacobian of stage 2, `∂ ln(E, ν, TS, UCS, m) / ∂ ln(α_E, α_k, α_t, α_C, α_φ)`: the
/// boundaries hold about 30 % of the bonds, so the moduli and UCS respond weakly; TS is set by
/// the boundaries (direct tension breaks them first).
pub fn stage2_prior() -> Vec<Vec<f64>> {
    vec![
        vec![0.3, -0.03, 0.0, 0.0, 0.0],
        vec![0.0, 0.15, 0.0, 0.0, 0.0],
        vec![0.0, 0.0, 0.8, 0.05, 0.0],
        vec![0.0, 0.0, 0.3, 0.3, 0.1],
        vec![0.0, 0.0, -0.3, 0.2, 0.4],
    ]
}

/// Largest parameter change per iteration, as a factor.
pub const MAX_STEP_FACTOR: f64 = 3.0;
/// Smallest change of the log-parameters (Euclidean) that updates the Jacobian.
pub const MIN_UPDATE_STEP: f64 = 1e-3;
/// Bounds of a diagonal Jacobian term, as factors of its prior.
pub const DIAGONAL_BOUNDS: (f64, f64) = (0.25, 4.0);
/// Largest friction angle the solver sets \[deg\].
pub const MAX_FRICTION_ANGLE_DEG: f64 = 85.0;

/// A damped Newton–Broyden solver in log space (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct Solver {
    /// Current log-parameters (the next point to evaluate).
    pub x: Vec<f64>,
    /// Jacobian `∂y/∂x` (rows: quantities).
    pub jac: Vec<Vec<f64>>,
    /// The prior.
    pub prior: Vec<Vec<f64>>,
    /// Lower and upper bounds of the log-parameters.
    pub bounds: Vec<(f64, f64)>,
    /// The point the last step started from, `(x, y)`.
    pub last: Option<(Vec<f64>, Vec<f64>)>,
    /// The best evaluation so far, `(merit, x, y)` (lower merit is better).
    pub best: Option<(f64, Vec<f64>, Vec<f64>)>,
    /// Largest change of a log-parameter in the next step: `ln` [`MAX_STEP_FACTOR`], halved
    /// after each evaluation worse than the best, restored after a better one.
    pub trust: f64,
}

impl Solver {
    /// A solver at `x0` with the prior Jacobian and bounds.
    pub fn new(x0: Vec<f64>, prior: Vec<Vec<f64>>, bounds: Vec<(f64, f64)>) -> Self {
        Solver {
            x: x0,
            jac: prior.clone(),
            prior,
            bounds,
            last: None,
            best: None,
            trust: MAX_STEP_FACTOR.ln(),
        }
    }

    /// Take the evaluation `y = ln(results)` at the current `x`, with its `merit` (how far the
    /// results are from their ranges; lower is better), and set `x` to the next point:
    ///
    /// 1. Broyden's update of the Jacobian with the step that led here (diagonal clamped);
    /// 2. when `merit` beats the best so far, the Newton step from here with the full trust
    ///    radius; otherwise the Newton step from the best point with half the last radius
    ///    (a failed step is not built on);
    /// 3. the step clipped to the trust radius and the bounds.
    ///
    /// Returns the step taken from the base point.
    pub fn step(&mut self, y: &[f64], target: &[f64], merit: f64) -> Vec<f64> {
        let n = self.x.len();
        if let Some((x0, y0)) = &self.last {
            let dx: Vec<f64> = (0..n).map(|i| self.x[i] - x0[i]).collect();
            let dd: f64 = dx.iter().map(|d| d * d).sum();
            if dd.sqrt() > MIN_UPDATE_STEP {
                for r in 0..n {
                    let pred: f64 = (0..n).map(|c| self.jac[r][c] * dx[c]).sum();
                    let miss = (y[r] - y0[r]) - pred;
                    for c in 0..n {
                        self.jac[r][c] += miss * dx[c] / dd;
                    }
                }
                for i in 0..n {
                    let p = self.prior[i][i];
                    let (lo, hi) = (DIAGONAL_BOUNDS.0 * p, DIAGONAL_BOUNDS.1 * p);
                    self.jac[i][i] = self.jac[i][i].clamp(lo.min(hi), lo.max(hi));
                }
            }
        }
        let improved = self.best.as_ref().is_none_or(|b| merit < b.0);
        if improved {
            self.best = Some((merit, self.x.clone(), y.to_vec()));
            self.trust = MAX_STEP_FACTOR.ln();
        } else {
            self.trust *= 0.5;
        }
        let (_, bx, by) = self.best.clone().expect("set above");
        let r: Vec<f64> = (0..n).map(|i| target[i] - by[i]).collect();
        let mut dx = solve(&self.jac, &r)
            .unwrap_or_else(|| (0..n).map(|i| r[i] / self.prior[i][i]).collect());
        for d in dx.iter_mut() {
            *d = d.clamp(-self.trust, self.trust);
        }
        for i in 0..n {
            let (lo, hi) = self.bounds[i];
            let new = (bx[i] + dx[i]).clamp(lo, hi);
            dx[i] = new - bx[i];
            self.x[i] = new;
        }
        self.last = Some((bx, by));
        dx
    }
}

/// Merit of an evaluation: `Σ max(|e| − 1, 0)²` over the normalised errors `e` (0 when every
/// result is inside its range; a missing result counts 10⁶).
pub fn merit(errors: &[Option<f64>]) -> f64 {
    errors
        .iter()
        .map(|e| e.map_or(1e6, |x| (x.abs() - 1.0).max(0.0).powi(2)))
        .sum()
}

/// Solve `a x = b` by Gaussian elimination with partial pivoting (`None` when singular).
pub fn solve(a: &[Vec<f64>], b: &[f64]) -> Option<Vec<f64>> {
    let n = b.len();
    let mut m: Vec<Vec<f64>> = a
        .iter()
        .zip(b)
        .map(|(row, &bi)| {
            let mut r = row.clone();
            r.push(bi);
            r
        })
        .collect();
    for c in 0..n {
        let p = (c..n).max_by(|&i, &j| m[i][c].abs().total_cmp(&m[j][c].abs()))?;
        if m[p][c].abs() < 1e-12 {
            return None;
        }
        m.swap(c, p);
        for r in 0..n {
            if r != c {
                let f = m[r][c] / m[c][c];
                for k in c..=n {
                    m[r][k] -= f * m[c][k];
                }
            }
        }
    }
    Some((0..n).map(|i| m[i][n] / m[i][i]).collect())
}

/// Hoek-Brown m of the s = 1 envelope through `(0, σc)` and `(σ3, σ1)`:
/// `m = (σc/σ3) (((σ1 − σ3)/σc)² − 1)`.
pub fn hoek_brown_m(sigma_c: f64, sigma3: f64, sigma1: f64) -> f64 {
    let q = (sigma1 - sigma3) / sigma_c;
    sigma_c / sigma3 * (q * q - 1.0)
}

/// The stage-1 log-parameters of mineral `m` of `rock`.
pub fn stage1_x(rock: &Rock, m: usize) -> Vec<f64> {
    let p = &rock.minerals[m].micro;
    vec![
        p.bond_modulus.ln(),
        p.tensile_strength.ln(),
        p.cohesion.ln(),
        p.friction_angle.tan().ln(),
    ]
}

/// `rock` with mineral `m` set from the stage-1 log-parameters `x`; `E_c` keeps its ratio to
/// `E_b` of `base`.
pub fn stage1_apply(base: &Rock, m: usize, x: &[f64]) -> Rock {
    let mut r = base.clone();
    let b = &base.minerals[m].micro;
    let p = &mut r.minerals[m].micro;
    p.bond_modulus = x[0].exp();
    p.contact_modulus = x[0].exp() * b.contact_modulus / b.bond_modulus;
    p.tensile_strength = x[1].exp();
    p.cohesion = x[2].exp();
    p.friction_angle = x[3].exp().atan();
    r
}

/// Bounds of the stage-1 log-parameters: moduli 1 GPa–1 TPa, strengths 0.1 MPa–10 GPa,
/// φ_b 1°–[`MAX_FRICTION_ANGLE_DEG`].
pub fn stage1_bounds() -> Vec<(f64, f64)> {
    vec![
        (1e9f64.ln(), 1e12f64.ln()),
        (1e5f64.ln(), 1e10f64.ln()),
        (1e5f64.ln(), 1e10f64.ln()),
        (
            1f64.to_radians().tan().ln(),
            MAX_FRICTION_ANGLE_DEG.to_radians().tan().ln(),
        ),
    ]
}

/// The stage-2 log-parameters of `rock`.
pub fn stage2_x(rock: &Rock) -> Vec<f64> {
    let a = &rock.attenuation;
    vec![
        a.alpha_e.ln(),
        a.alpha_k.ln(),
        a.alpha_t.ln(),
        a.alpha_c.ln(),
        a.alpha_phi.ln(),
    ]
}

/// `rock` with the attenuation coefficients set from the stage-2 log-parameters.
pub fn stage2_apply(base: &Rock, x: &[f64]) -> Rock {
    let mut r = base.clone();
    let a = &mut r.attenuation;
    a.alpha_e = x[0].exp();
    a.alpha_k = x[1].exp();
    a.alpha_t = x[2].exp();
    a.alpha_c = x[3].exp();
    a.alpha_phi = x[4].exp();
    r
}

/// Bounds of the stage-2 log-parameters: each α in [0.01, 100], and α_φ no larger than keeps
/// every boundary friction angle (the mean of two minerals' φ_b times α_φ) ≤
/// [`MAX_FRICTION_ANGLE_DEG`].
pub fn stage2_bounds(rock: &Rock) -> Vec<(f64, f64)> {
    let phi_max = rock
        .minerals
        .iter()
        .map(|m| m.micro.friction_angle)
        .fold(0.0, f64::max);
    let a = (0.01f64.ln(), 100f64.ln());
    let phi_cap = (MAX_FRICTION_ANGLE_DEG.to_radians() / phi_max.max(1e-6)).ln();
    vec![a, a, a, a, (a.0, phi_cap.min(a.1))]
}

/// One test of one evaluation.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationCase {
    /// `stage 1 Pl #2 uniaxial`.
    pub label: String,
    /// [`gtm_texture::ALGORITHM_VERSION`].
    pub algorithm_version: u32,
    /// The rock (SI, with the size's `R_min`).
    pub rock: Rock,
    /// `Some(m)`: the single-mineral model of mineral `m`; `None`: the textured specimen.
    pub mineral: Option<usize>,
    /// Vessel and seed.
    pub spec: SpecimenSpec,
    /// Simulation settings.
    pub sim: SimOverrides,
    /// The test.
    pub test: Protocol,
}

impl StudyCase for CalibrationCase {
    fn label(&self) -> String {
        self.label.clone()
    }
}

/// What one case produced.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseOutput {
    /// The specimen.
    pub specimen: SpecimenSummary,
    /// The test.
    pub outcome: TestOutcome,
}

/// Run one case on the packing `packed` (the one of `case.rock.packing`, vessel and seed).
///
/// # Errors
/// The texture's, the settings' or the test's.
pub fn run_case(case: &CalibrationCase, packed: &PackedSpecimen) -> Result<CaseOutput> {
    let (sp, rock) = match case.mineral {
        Some(m) => (
            single_mineral_specimen(&case.rock, packed, m, &mut |_, _| {})?,
            case.rock.single_mineral(m)?,
        ),
        None => (
            apply_texture(&case.rock, packed, &case.spec, &mut |_, _| {})?,
            case.rock.clone(),
        ),
    };
    let names = class_names(&sp.classes);
    let specimen = SpecimenSummary::of(&sp, &rock, false);
    let mut sim = prepared(&sp.sim, &case.sim).map_err(|e| anyhow!("{e}"))?;
    let a = run_test(&mut sim, &names, &case.test);
    let outcome = a.result.map_err(|e| anyhow!("{} test: {e}", a.test))?;
    Ok(CaseOutput { specimen, outcome })
}

/// The three tests of an evaluation.
pub fn protocols(size: SpecimenSize, sigma3_mpa: f64) -> [Protocol; 3] {
    let mut p = Protocols::study(size);
    // Only the peak matters here: stop once the stress is 10 % below it.
    p.uniaxial.stop_fraction = 0.9;
    p.triaxial.stop_fraction = 0.9;
    p.triaxial.confining_stress_pa = sigma3_mpa * 1e6;
    [
        Protocol::Uniaxial(p.uniaxial),
        Protocol::DirectTension(p.tension),
        Protocol::Triaxial(p.triaxial),
    ]
}

/// The results of an evaluation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measured {
    /// E \[GPa\] (uniaxial, tangent at 50 % of the peak, from the strain gauges on the middle
    /// half of the specimen; the platen value when the gauges give none).
    pub e_gpa: Option<f64>,
    /// ν (strain gauges; the platen-based value when the gauges give none).
    pub nu: Option<f64>,
    /// TS \[MPa\].
    pub ts_mpa: Option<f64>,
    /// UCS \[MPa\].
    pub ucs_mpa: Option<f64>,
    /// Triaxial peak σ1 \[MPa\].
    pub sigma1_mpa: Option<f64>,
    /// Hoek-Brown m.
    pub m: Option<f64>,
    /// Wall time of the three tests (the sum) \[s\].
    pub run_time_s: f64,
}

impl Measured {
    /// The results of one specimen's uniaxial (`u`), tension (`ts`) and triaxial (`tri`)
    /// reports; `run_time_s` is their summed wall time.
    pub fn of(
        u: &gtm_lab::TestReport,
        ts: &gtm_lab::TestReport,
        tri: &gtm_lab::TestReport,
        sigma3_mpa: f64,
        run_time_s: f64,
    ) -> Self {
        let ucs = Some(u.peak_stress_mpa).filter(|v| v.is_finite() && *v > 0.0);
        let s1 = Some(tri.peak_stress_mpa).filter(|v| v.is_finite() && *v > 0.0);
        Measured {
            e_gpa: u.young_modulus_gauge_gpa.or(u.young_modulus_gpa),
            nu: u.poisson_ratio_gauge.or(u.poisson_ratio),
            ts_mpa: ts.tensile_strength_mpa,
            ucs_mpa: ucs,
            sigma1_mpa: s1,
            m: match (ucs, s1) {
                (Some(c), Some(s)) => Some(hoek_brown_m(c, sigma3_mpa, s)),
                _ => None,
            },
            run_time_s,
        }
    }

    /// The mean over specimens: E, ν, TS, UCS and σ1 averaged (`None` if any specimen lacks
    /// the value), m from the mean UCS and σ1, run times summed.
    pub fn mean(all: &[Measured], sigma3_mpa: f64) -> Self {
        let avg = |f: fn(&Measured) -> Option<f64>| -> Option<f64> {
            let v: Option<Vec<f64>> = all.iter().map(f).collect();
            v.filter(|v| !v.is_empty())
                .map(|v| v.iter().sum::<f64>() / v.len() as f64)
        };
        let ucs = avg(|m| m.ucs_mpa);
        let s1 = avg(|m| m.sigma1_mpa);
        Measured {
            e_gpa: avg(|m| m.e_gpa),
            nu: avg(|m| m.nu),
            ts_mpa: avg(|m| m.ts_mpa),
            ucs_mpa: ucs,
            sigma1_mpa: s1,
            m: match (ucs, s1) {
                (Some(c), Some(s)) => Some(hoek_brown_m(c, sigma3_mpa, s)),
                _ => None,
            },
            run_time_s: all.iter().map(|m| m.run_time_s).sum(),
        }
    }

    /// The value of a quantity.
    pub fn get(&self, q: Quantity) -> Option<f64> {
        match q {
            Quantity::E => self.e_gpa,
            Quantity::Nu => self.nu,
            Quantity::Ts => self.ts_mpa,
            Quantity::Ucs => self.ucs_mpa,
            Quantity::M => self.m,
        }
    }
}

/// Normalised error `(value − mid) / half-width` (|·| ≤ 1 inside the range).
pub fn normalised_error(v: f64, r: Range) -> f64 {
    let mid = 0.5 * (r.0 + r.1);
    let half = (0.5 * (r.1 - r.0)).max(1e-12 * mid);
    (v - mid) / half
}

/// `ln` of the middle of a range.
pub fn ln_mid(r: Range) -> f64 {
    (0.5 * (r.0 + r.1)).ln()
}

/// One evaluation, for the tables.
#[derive(Debug, Clone, PartialEq)]
pub struct Evaluation {
    /// `Pl`, `Kfs`, … or `rock`.
    pub problem: String,
    /// 1 or 2.
    pub stage: u8,
    /// 1-based within the problem.
    pub iteration: usize,
    /// Parameter values in their display units.
    pub params: Vec<(String, f64)>,
    /// Results.
    pub measured: Measured,
    /// `(quantity name, range, value, normalised error)`.
    pub errors: Vec<(String, Range, Option<f64>, Option<f64>)>,
    /// Every target inside its range.
    pub inside: bool,
}

/// The options of a calibration (`cargo xtask calibrate` sets them from its arguments).
#[derive(Debug, Clone)]
pub struct CalibrateOptions {
    /// Targets file (RON; the shipped one is `data/targets/lac_du_bonnet.ron`).
    pub targets_path: PathBuf,
    /// Specimen size of the calibration models (small: the paper's 10 x 20 mm model).
    pub size: SpecimenSize,
    /// Seed of the (first) specimen.
    pub seed: u64,
    /// Specimens per evaluation (seeds `seed`, `seed + 1`, …; at least 1): each result is the
    /// mean over them, so that the calibration fits the rock rather than one packing.
    pub seeds: u64,
    /// Evaluations (3 tests each) per mineral and for the rock, at most (at least 1).
    pub max_evaluations: u64,
    /// Skip stage 1 (keep the rock file's mineral parameters).
    pub skip_stage1: bool,
    /// Run stage 1 only.
    pub stage1_only: bool,
    /// Also write the calibrated rock file here.
    pub write_rock: Option<PathBuf>,
}

/// The options a calibration can run with: at least one seed and one evaluation, and not
/// both stages skipped.
fn check_options(o: &CalibrateOptions) -> Result<()> {
    if o.seeds == 0 {
        bail!("invalid value for `seeds`: 0 (at least one specimen per evaluation)");
    }
    if o.max_evaluations == 0 {
        bail!("invalid value for `max_evaluations`: 0 (at least one evaluation)");
    }
    if o.skip_stage1 && o.stage1_only {
        bail!("`skip_stage1` and `stage1_only` exclude each other: nothing would be calibrated");
    }
    Ok(())
}

/// A problem being solved: a mineral (stage 1) or the rock (stage 2).
struct Problem {
    name: String,
    stage: u8,
    mineral: Option<usize>,
    ranges: Vec<Range>,
    quantities: Vec<QuantityName>,
    solver: Solver,
    done: bool,
    history: Vec<Evaluation>,
    /// The best evaluation so far `(sum of squared normalised errors beyond 1, x)`.
    best: Option<(f64, Vec<f64>)>,
}

impl Problem {
    fn new(
        name: String,
        stage: u8,
        mineral: Option<usize>,
        ranges: Vec<Range>,
        quantities: Vec<QuantityName>,
        solver: Solver,
    ) -> Self {
        Problem {
            name,
            stage,
            mineral,
            ranges,
            quantities,
            solver,
            done: false,
            history: Vec::new(),
            best: None,
        }
    }
}

/// What every evaluation of a calibration shares.
struct Bench<'a> {
    study: &'a Study,
    max_evaluations: u64,
    /// The specimens of an evaluation, first seed first.
    specimens: &'a [(SpecimenSpec, PackedSpecimen)],
    tests: [Protocol; 3],
    sigma3_mpa: f64,
}

fn display_params(stage: u8, x: &[f64]) -> Vec<(String, f64)> {
    if stage == 1 {
        vec![
            (STAGE1_PARAMS[0].into(), x[0].exp() / 1e9),
            (STAGE1_PARAMS[1].into(), x[1].exp() / 1e6),
            (STAGE1_PARAMS[2].into(), x[2].exp() / 1e6),
            (STAGE1_PARAMS[3].into(), x[3].exp().atan().to_degrees()),
        ]
    } else {
        STAGE2_PARAMS
            .iter()
            .zip(x)
            .map(|(n, v)| (n.to_string(), v.exp()))
            .collect()
    }
}

/// Run the calibration (module docs). Returns the calibrated rock and every evaluation.
///
/// # Errors
/// Options out of range (`seeds` or `max_evaluations` 0, both `skip_stage1` and
/// `stage1_only`), a bad targets or rock file, a packing failure, a test that fails, or an
/// output that cannot be written.
pub fn run(study: &Study, o: &CalibrateOptions, root: &Path) -> Result<(Rock, Vec<Evaluation>)> {
    check_options(o)?;
    let clock = Instant::now();
    let text = std::fs::read_to_string(&o.targets_path)
        .with_context(|| format!("reading the targets file {}", o.targets_path.display()))?;
    let targets = CalibrationTargets::from_ron_str(&text, &o.targets_path.display().to_string())?;
    let rock_path = root.join(&targets.rock_file);
    let rock_text = std::fs::read_to_string(&rock_path)
        .with_context(|| format!("reading the rock file {}", rock_path.display()))?;
    let rock0 = o
        .size
        .rock(Rock::from_ron_str(&rock_text, &targets.rock_file).map_err(|e| anyhow!("{e}"))?);
    let mut specimens = Vec::new();
    for seed in o.seed..o.seed + o.seeds {
        let spec = SpecimenSpec::new(o.size.vessel(), seed);
        eprintln!(
            "[calibrate] packing the {} specimen ({:.0} x {:.0} mm, seed {seed})",
            o.size.name(),
            o.size.dimensions_m().0 * 1e3,
            o.size.dimensions_m().1 * 1e3,
        );
        let packed =
            pack(&rock0, &spec.vessel, spec.seed, &mut |_, _| {}).map_err(|e| anyhow!("{e}"))?;
        eprintln!(
            "[calibrate] {} particles; sigma3 of the m test {} MPa",
            packed.particles.len(),
            targets.hoek_brown_confining_mpa
        );
        specimens.push((spec, packed));
    }
    let bench = Bench {
        study,
        max_evaluations: o.max_evaluations,
        specimens: &specimens,
        tests: protocols(o.size, targets.hoek_brown_confining_mpa),
        sigma3_mpa: targets.hoek_brown_confining_mpa,
    };

    let mut rock = rock0.clone();
    let mut all: Vec<Evaluation> = Vec::new();
    // Stage 1.
    if !o.skip_stage1 {
        let mut problems = Vec::new();
        for t in &targets.minerals {
            let Some(m) = rock
                .minerals
                .iter()
                .position(|x| x.abbreviation == t.abbreviation)
            else {
                bail!(
                    "{}: minerals: no mineral '{}' in {} (it has {})",
                    o.targets_path.display(),
                    t.abbreviation,
                    targets.rock_file,
                    rock.minerals
                        .iter()
                        .map(|x| x.abbreviation.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            };
            problems.push(Problem::new(
                t.abbreviation.clone(),
                1,
                Some(m),
                t.ranges(),
                mineral_quantities().to_vec(),
                Solver::new(stage1_x(&rock, m), stage1_prior(), stage1_bounds()),
            ));
        }
        solve_problems(&bench, &rock, &mut problems)?;
        for p in &problems {
            let m = p.mineral.expect("stage 1 problems are minerals");
            let x = best_x(p);
            rock = stage1_apply(&rock, m, &x);
            all.extend(p.history.iter().cloned());
        }
    }
    // Stage 2.
    if !o.stage1_only {
        let mut problems = vec![Problem::new(
            "rock".into(),
            2,
            None,
            targets.rock.ranges(),
            rock_quantities().to_vec(),
            Solver::new(stage2_x(&rock), stage2_prior(), stage2_bounds(&rock)),
        )];
        solve_problems(&bench, &rock, &mut problems)?;
        rock = stage2_apply(&rock, &best_x(&problems[0]));
        all.extend(problems[0].history.iter().cloned());
    }
    let total_s = clock.elapsed().as_secs_f64();
    write_outputs(study, o, &targets, &rock, &rock_text, &all, total_s)?;
    Ok((rock, all))
}

fn best_x(p: &Problem) -> Vec<f64> {
    p.best
        .as_ref()
        .map(|b| b.1.clone())
        .unwrap_or_else(|| p.solver.x.clone())
}

/// The rock an evaluation of problem `p` at `x` runs.
fn rock_of(p: &Problem, base: &Rock, x: &[f64]) -> Rock {
    match p.mineral {
        Some(m) if p.stage == 1 => stage1_apply(base, m, x),
        _ => stage2_apply(base, x),
    }
}

fn solve_problems(b: &Bench, base: &Rock, problems: &mut [Problem]) -> Result<()> {
    let sigma3 = b.sigma3_mpa;
    for it in 1..=b.max_evaluations as usize {
        let active: Vec<usize> = (0..problems.len()).filter(|&k| !problems[k].done).collect();
        if active.is_empty() {
            break;
        }
        let mut cases = Vec::new();
        for &k in &active {
            let p = &problems[k];
            let rock = rock_of(p, base, &p.solver.x);
            for (si, (spec, _)) in b.specimens.iter().enumerate() {
                // The first seed's label (part of the key) is the one of a one-seed run, so
                // that a run with more seeds reuses it.
                let seed = if si == 0 {
                    String::new()
                } else {
                    format!(" seed {}", spec.seed)
                };
                for t in &b.tests {
                    cases.push(CalibrationCase {
                        label: format!("stage {} {} #{it} {}{seed}", p.stage, p.name, t.name()),
                        algorithm_version: gtm_texture::ALGORITHM_VERSION,
                        rock: rock.clone(),
                        mineral: if p.stage == 1 { p.mineral } else { None },
                        spec: *spec,
                        sim: SimOverrides::default(),
                        test: *t,
                    });
                }
            }
        }
        let packed_of = |c: &CalibrationCase| {
            b.specimens
                .iter()
                .find(|(sp, _)| sp.seed == c.spec.seed)
                .map(|x| &x.1)
                .ok_or_else(|| anyhow!("no packing for seed {}", c.spec.seed))
        };
        let runs = b.study.run(&cases, |c| run_case(c, packed_of(c)?))?;
        let (_, failed) = partition(&runs);
        if let Some((l, e)) = failed.first() {
            bail!("{l} failed: {e}");
        }
        let per_problem = 3 * b.specimens.len();
        for (j, &k) in active.iter().enumerate() {
            let mut per_seed = Vec::new();
            for si in 0..b.specimens.len() {
                let outs: Vec<(&CaseOutput, f64)> = (0..3)
                    .map(|t| {
                        let r = runs[per_problem * j + 3 * si + t]
                            .as_ref()
                            .ok_or_else(|| anyhow!("case skipped"))?;
                        let out = r
                            .file
                            .outcome
                            .finished()
                            .ok_or_else(|| anyhow!("{} did not finish", r.file.label))?;
                        Ok((out, r.file.run_time_s))
                    })
                    .collect::<Result<_>>()?;
                per_seed.push(Measured::of(
                    &outs[0].0.outcome.report,
                    &outs[1].0.outcome.report,
                    &outs[2].0.outcome.report,
                    sigma3,
                    outs.iter().map(|x| x.1).sum(),
                ));
            }
            let meas = Measured::mean(&per_seed, sigma3);
            let p = &mut problems[k];
            let errors: Vec<(String, Range, Option<f64>, Option<f64>)> = p
                .quantities
                .iter()
                .zip(&p.ranges)
                .map(|(q, r)| {
                    let v = meas.get(q.q);
                    (
                        q.short.to_string(),
                        *r,
                        v,
                        v.map(|v| normalised_error(v, *r)),
                    )
                })
                .collect();
            let inside = errors.iter().all(|e| e.3.is_some_and(|x| x.abs() <= 1.0));
            let miss = merit(&errors.iter().map(|e| e.3).collect::<Vec<_>>());
            if p.best.as_ref().is_none_or(|b| miss < b.0) {
                p.best = Some((miss, p.solver.x.clone()));
            }
            let ev = Evaluation {
                problem: p.name.clone(),
                stage: p.stage,
                iteration: it,
                params: display_params(p.stage, &p.solver.x),
                measured: meas,
                errors,
                inside,
            };
            eprintln!("[calibrate] {}", evaluation_line(&ev));
            p.history.push(ev);
            if inside {
                p.done = true;
                continue;
            }
            let y: Option<Vec<f64>> = p
                .quantities
                .iter()
                .map(|q| meas.get(q.q).filter(|v| *v > 0.0).map(f64::ln))
                .collect();
            let Some(y) = y else {
                bail!(
                    "{} evaluation {it}: a result is missing or not positive ({:?}); the \
                     calibration cannot go on",
                    p.name,
                    meas
                );
            };
            let target: Vec<f64> = p.ranges.iter().map(|r| ln_mid(*r)).collect();
            p.solver.step(&y, &target, miss);
        }
    }
    Ok(())
}

fn evaluation_line(e: &Evaluation) -> String {
    let params: Vec<String> = e
        .params
        .iter()
        .map(|(n, v)| format!("{n} {}", num(Some(*v), 3)))
        .collect();
    let res: Vec<String> = e
        .errors
        .iter()
        .map(|(n, r, v, _)| format!("{n} {} [{}-{}]", num(*v, 3), r.0, r.1))
        .collect();
    format!(
        "stage {} {} #{}: {} -> {}{}",
        e.stage,
        e.problem,
        e.iteration,
        params.join(", "),
        res.join(", "),
        if e.inside { "  (all inside)" } else { "" }
    )
}

/// `runs.csv`: every evaluation.
pub fn runs_table(all: &[Evaluation]) -> Table {
    let mut header: Vec<String> = vec!["stage".into(), "problem".into(), "evaluation".into()];
    for k in 0..5 {
        header.push(format!("param {}", k + 1));
        header.push(format!("value {}", k + 1));
    }
    for k in 0..5 {
        header.push(format!("quantity {}", k + 1));
        header.push(format!("target {}", k + 1));
        header.push(format!("result {}", k + 1));
        header.push(format!("norm error {}", k + 1));
    }
    header.extend([
        "triaxial sigma1 (MPa)".into(),
        "all inside".into(),
        "run time (s)".into(),
    ]);
    let mut t = Table::new(&header);
    for e in all {
        let mut row = vec![
            e.stage.to_string(),
            e.problem.clone(),
            e.iteration.to_string(),
        ];
        for k in 0..5 {
            match e.params.get(k) {
                Some((n, v)) => {
                    row.push(n.clone());
                    row.push(num(Some(*v), 4));
                }
                None => row.extend([String::new(), String::new()]),
            }
        }
        for k in 0..5 {
            match e.errors.get(k) {
                Some((n, r, v, err)) => {
                    row.push(n.clone());
                    row.push(format!("{}-{}", r.0, r.1));
                    row.push(num(*v, 4));
                    row.push(num(*err, 3));
                }
                None => row.extend([String::new(), String::new(), String::new(), String::new()]),
            }
        }
        row.push(num(e.measured.sigma1_mpa, 2));
        row.push(if e.inside { "yes" } else { "no" }.into());
        row.push(num(Some(e.measured.run_time_s), 1));
        t.push(row);
    }
    t
}

fn write_outputs(
    study: &Study,
    o: &CalibrateOptions,
    targets: &CalibrationTargets,
    rock: &Rock,
    rock_text: &str,
    all: &[Evaluation],
    total_s: f64,
) -> Result<()> {
    let dir = study.dir();
    std::fs::create_dir_all(&dir)?;
    crate::output::write_csv(&dir.join("runs.csv"), &runs_table(all))?;
    // The error plot: one panel per problem.
    let mut panels = Panels::new(3);
    let mut problems: Vec<String> = Vec::new();
    for e in all {
        if !problems.contains(&e.problem) {
            problems.push(e.problem.clone());
        }
    }
    for name in &problems {
        let evs: Vec<&Evaluation> = all.iter().filter(|e| &e.problem == name).collect();
        let mut p = LinePlot::new(
            format!("{name}: |error| / tolerance"),
            "evaluation (3 tests each)",
            "|result - mid| / half-width",
        )
        .legend(Legend::TopRight);
        let nq = evs.first().map_or(0, |e| e.errors.len());
        for k in 0..nq {
            let pts: Vec<(f64, f64)> = evs
                .iter()
                .map(|e| (e.iteration as f64, e.errors[k].3.map_or(f64::NAN, f64::abs)))
                .collect();
            p = p.with(Series::new(
                evs[0].errors[k].0.replace("nu", "ν"),
                pts,
                colour(k),
                SeriesStyle::LineAndMarkers,
            ));
        }
        let n = evs.len().max(2) as f64;
        p = p.with(Series::new(
            "inside",
            vec![(1.0, 1.0), (n, 1.0)],
            colour(7),
            SeriesStyle::Line,
        ));
        panels = panels.push(p);
    }
    if !problems.is_empty() {
        panels
            .write_png(&dir.join("error_vs_runs.png"), 480, 360)
            .map_err(|e| anyhow!("{e}"))?;
    }
    // The calibrated rock file.
    let stem = Path::new(&targets.rock_file)
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("rock")
        .to_string();
    let status = |stage: u8| -> String {
        let evs: Vec<&Evaluation> = all.iter().filter(|e| e.stage == stage).collect();
        let mut names: Vec<String> = Vec::new();
        for e in &evs {
            if !names.contains(&e.problem) {
                names.push(e.problem.clone());
            }
        }
        if names.is_empty() {
            return "not run".into();
        }
        names
            .iter()
            .map(|n| {
                let inside = evs.iter().any(|e| &e.problem == n && e.inside);
                let k = evs.iter().filter(|e| &e.problem == n).count();
                format!(
                    "{n} {} after {k}",
                    if inside { "inside" } else { "NOT inside" }
                )
            })
            .collect::<Vec<_>>()
            .join("; ")
    };
    // Wall-clock time of every test of the path, whether run now or reused from the cache.
    let test_time_s: f64 = all.iter().map(|e| e.measured.run_time_s).sum();
    let targets_shown = crate::workspace_relative(&o.targets_path);
    let seeds_arg = if o.seeds > 1 {
        format!(" --seeds {}", o.seeds)
    } else {
        String::new()
    };
    let header = vec![
        format!(
            "Calibrated by `cargo xtask calibrate --size {} --seed {}{}` from {} with {}.",
            o.size.name(),
            o.seed,
            seeds_arg,
            targets.rock_file,
            targets_shown
        ),
        format!(
            "Stage 1 (minerals): {}. Stage 2 (rock): {}. {} evaluations of 3 tests, {:.0} s of \
             test time.",
            status(1),
            status(2),
            all.len(),
            test_time_s
        ),
        format!(
            "The calibration ran on the {} model ({:.0} x {:.0} mm cylinder, R_min {:.3} mm); the \
             micro-parameters were fitted at that size only. The packing below is the \
             original file's.",
            o.size.name(),
            o.size.dimensions_m().0 * 1e3,
            o.size.dimensions_m().1 * 1e3,
            rock.packing.radius_min * 1e3
        ),
    ];
    let mut out_rock = rock.clone();
    out_rock.name = format!("{} (calibrated)", rock.name);
    out_rock.packing = Rock::from_ron_str(rock_text, &targets.rock_file)
        .map_err(|e| anyhow!("{e}"))?
        .packing;
    let ron_text = out_rock.to_ron_string(&header);
    Rock::from_ron_str(&ron_text, "calibrated rock").map_err(|e| anyhow!("{e}"))?;
    let rock_path = dir.join(format!("{stem}_calibrated.ron"));
    write_text(&rock_path, &ron_text)?;
    if let Some(p) = &o.write_rock {
        write_text(p, &ron_text)?;
    }
    // Markdown summary.
    let mut md = String::new();
    md.push_str("# Calibration\n\n");
    md.push_str(&format!(
        "`cargo xtask calibrate --size {} --seed {}{}`: targets {}, start {}; {} evaluations \
         (3 tests per specimen each: uniaxial, direct tension, triaxial at {} MPa). The tests took {:.0} s \
         (wall clock of each, summed; cases run {} at a time, so about {:.0} s of waiting); \
         this invocation took {:.0} s (tests reused from `runs/` cost nothing).\n\n",
        o.size.name(),
        o.seed,
        seeds_arg,
        targets_shown,
        targets.rock_file,
        all.len(),
        targets.hoek_brown_confining_mpa,
        test_time_s,
        study.jobs,
        test_time_s / study.jobs.max(1) as f64,
        total_s,
    ));
    md.push_str(&format!(
        "- Stage 1: {}\n- Stage 2: {}\n\n",
        status(1),
        status(2)
    ));
    for name in &problems {
        let evs: Vec<&Evaluation> = all.iter().filter(|e| &e.problem == name).collect();
        md.push_str(&format!("## {name}\n\n"));
        let mut h: Vec<String> = vec!["#".into()];
        h.extend(evs[0].params.iter().map(|p| p.0.clone()));
        h.extend(
            evs[0]
                .errors
                .iter()
                .map(|e| format!("{} [{}-{}]", e.0, e.1 .0, e.1 .1)),
        );
        h.extend(["inside".into(), "time (s)".into()]);
        let mut t = Table::new(&h);
        for e in &evs {
            let mut row = vec![e.iteration.to_string()];
            row.extend(e.params.iter().map(|p| num(Some(p.1), 3)));
            row.extend(e.errors.iter().map(|x| num(x.2, 3)));
            row.push(if e.inside { "yes" } else { "no" }.into());
            row.push(num(Some(e.measured.run_time_s), 0));
            t.push(row);
        }
        md.push_str(&t.to_markdown());
        md.push('\n');
    }
    md.push_str(&format!(
        "Calibrated rock file: `{}`.\n\n![error_vs_runs.png](error_vs_runs.png)\n",
        rock_path.file_name().and_then(|s| s.to_str()).unwrap_or("")
    ));
    write_text(&dir.join("calibration.md"), &md)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_out_of_range_are_refused_naming_the_field() {
        let good = CalibrateOptions {
            targets_path: PathBuf::from("targets.ron"),
            size: SpecimenSize::Tiny,
            seed: 1,
            seeds: 1,
            max_evaluations: 8,
            skip_stage1: false,
            stage1_only: false,
            write_rock: None,
        };
        assert!(check_options(&good).is_ok());
        let e = check_options(&CalibrateOptions {
            seeds: 0,
            ..good.clone()
        })
        .unwrap_err();
        assert!(e.to_string().contains("`seeds`"), "{e}");
        let e = check_options(&CalibrateOptions {
            max_evaluations: 0,
            ..good.clone()
        })
        .unwrap_err();
        assert!(e.to_string().contains("`max_evaluations`"), "{e}");
        let e = check_options(&CalibrateOptions {
            skip_stage1: true,
            stage1_only: true,
            ..good
        })
        .unwrap_err();
        assert!(e.to_string().contains("`stage1_only`"), "{e}");
    }

    #[test]
    fn hoek_brown_m_inverts_the_envelope() {
        // sigma1 = sigma3 + sigma_c sqrt(m sigma3 / sigma_c + 1).
        let (c, m, s3) = (210.0, 28.9, 20.0);
        let s1 = s3 + c * (m * s3 / c + 1.0f64).sqrt();
        assert!((hoek_brown_m(c, s3, s1) - m).abs() < 1e-10);
    }

    #[test]
    fn gaussian_elimination_solves_a_pivoting_system() {
        let a = vec![
            vec![0.0, 2.0, 1.0],
            vec![1.0, 0.0, 0.0],
            vec![3.0, 1.0, 4.0],
        ];
        let x = [1.0, -2.0, 0.5];
        let b: Vec<f64> = a
            .iter()
            .map(|r| r.iter().zip(&x).map(|(p, q)| p * q).sum())
            .collect();
        let got = solve(&a, &b).unwrap();
        for (g, w) in got.iter().zip(&x) {
            assert!((g - w).abs() < 1e-12);
        }
        assert!(solve(&[vec![1.0, 2.0], vec![2.0, 4.0]], &[1.0, 2.0]).is_none());
    }

    /// A model `y = A x + c` with a Jacobian unlike the prior: Broyden's update and the damped
    /// steps reach the target in a handful of evaluations.
    #[test]
    fn solver_reaches_a_linear_model_with_a_wrong_prior() {
        let a = [
            [1.0, 0.0, 0.0, 0.0],
            [0.0, 0.6, 0.3, 0.0],
            [0.0, 0.5, 0.4, 0.2],
            [0.0, -0.6, 0.5, 1.5],
        ];
        let c = [0.3, -0.2, 0.1, 0.4];
        let model = |x: &[f64]| -> Vec<f64> {
            (0..4)
                .map(|r| c[r] + (0..4).map(|k| a[r][k] * x[k]).sum::<f64>())
                .collect()
        };
        let target = [1.5, 0.8, 1.2, 2.0];
        let wide = vec![(-10.0, 10.0); 4];
        let mut s = Solver::new(vec![0.0; 4], stage1_prior(), wide);
        let mut evals = 0;
        loop {
            let y = model(&s.x);
            evals += 1;
            let err = (0..4).map(|i| (y[i] - target[i]).abs()).fold(0.0, f64::max);
            if err < 1e-3 {
                break;
            }
            assert!(evals < 15, "not converged after {evals} evaluations: {y:?}");
            let m: f64 = (0..4).map(|i| (y[i] - target[i]).powi(2)).sum();
            s.step(&y, &target, m);
        }
        assert!(evals <= 10, "{evals}");
    }

    #[test]
    fn steps_are_clipped_to_a_factor_of_three_and_to_the_bounds() {
        let mut s = Solver::new(
            vec![0.0, 0.0],
            vec![vec![1.0, 0.0], vec![0.0, 1.0]],
            vec![(-5.0, 5.0), (-5.0, 0.1)],
        );
        let dx = s.step(&[0.0, 0.0], &[3.0, 3.0], 1.0);
        assert!((dx[0] - 3f64.ln()).abs() < 1e-12);
        assert!((dx[1] - 0.1).abs() < 1e-12);
    }

    #[test]
    fn noise_cannot_reverse_a_known_relation() {
        // The second evaluation reports a drop where the prior says a rise: the diagonal term is
        // clamped at a quarter of the prior, so the next step still goes the right way.
        let mut s = Solver::new(vec![0.0], vec![vec![1.0]], vec![(-5.0, 5.0)]);
        s.step(&[0.0], &[0.5], 0.25);
        let x1 = s.x[0];
        s.step(&[-0.1], &[0.5], 0.2);
        assert!((s.jac[0][0] - 0.25).abs() < 1e-12, "{}", s.jac[0][0]);
        assert!(s.x[0] > x1);
    }

    #[test]
    fn a_worse_evaluation_restarts_from_the_best_point_with_half_the_step() {
        let mut s = Solver::new(vec![0.0], vec![vec![1.0]], vec![(-5.0, 5.0)]);
        // At x = 0, y = 0, target 0.5: a full step to 0.5.
        s.step(&[0.0], &[0.5], 1.0);
        assert!((s.x[0] - 0.5).abs() < 1e-12);
        // At x = 0.5 the result is worse (merit 2 > 1): the Jacobian learns the secant
        // (y 0.6 over 0.5 -> 1.2), and the next step starts again from x = 0 with the trust
        // radius halved: 0.5 / 1.2 = 0.4167 < ln(3)/2.
        s.step(&[0.6], &[0.5], 2.0);
        assert!((s.jac[0][0] - 1.2).abs() < 1e-12, "{}", s.jac[0][0]);
        assert!((s.trust - 0.5 * 3f64.ln()).abs() < 1e-12);
        assert!((s.x[0] - 0.5 / 1.2).abs() < 1e-12, "{}", s.x[0]);
        assert_eq!(s.best.as_ref().unwrap().1, vec![0.0]);
        // A better point restores the full radius.
        s.step(&[0.5], &[0.5], 0.0);
        assert!((s.trust - 3f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn merit_is_zero_inside_and_grows_outside() {
        assert_eq!(merit(&[Some(0.5), Some(-1.0)]), 0.0);
        assert!((merit(&[Some(3.0), Some(-2.0)]) - 5.0).abs() < 1e-12);
        assert_eq!(merit(&[None]), 1e6);
    }

    #[test]
    fn stage_parameters_map_to_the_rock_and_back() {
        let rock = crate::cases::lac_du_bonnet();
        let x = stage1_x(&rock, 2);
        let mut y = x.clone();
        y[0] += 2f64.ln();
        y[3] = 70f64.to_radians().tan().ln();
        let r = stage1_apply(&rock, 2, &y);
        let (a, b) = (&rock.minerals[2].micro, &r.minerals[2].micro);
        assert!((b.bond_modulus / a.bond_modulus - 2.0).abs() < 1e-12);
        assert!((b.contact_modulus / a.contact_modulus - 2.0).abs() < 1e-12);
        assert!((b.friction_angle.to_degrees() - 70.0).abs() < 1e-9);
        assert!((b.tensile_strength / a.tensile_strength - 1.0).abs() < 1e-12);
        assert_eq!(rock.minerals[0], r.minerals[0]);
        let z = stage2_x(&rock);
        let r2 = stage2_apply(&rock, &z);
        assert!((r2.attenuation.alpha_t - rock.attenuation.alpha_t).abs() < 1e-15);
        // alpha_phi is capped so that no boundary friction angle exceeds 85 degrees (quartz
        // phi_b = 60 degrees).
        let cap = stage2_bounds(&rock)[4].1.exp();
        assert!((cap - 85.0 / 60.0).abs() < 1e-12, "{cap}");
    }

    #[test]
    fn shipped_targets_file_parses_and_bad_ranges_name_the_field() {
        let text = include_str!("../../../data/targets/lac_du_bonnet.ron");
        let t = CalibrationTargets::from_ron_str(text, "lac_du_bonnet.ron").unwrap();
        assert_eq!(t.minerals.len(), 4);
        assert_eq!(t.rock.young_modulus_gpa, (69.0, 71.0));
        assert_eq!(t.rock.ucs_mpa, (200.0, 228.0));
        let rock = crate::cases::lac_du_bonnet();
        for m in &t.minerals {
            assert!(rock
                .minerals
                .iter()
                .any(|x| x.abbreviation == m.abbreviation));
        }
        let bad = text.replace("hoek_brown_m: (28.0, 34.0)", "hoek_brown_m: (34.0, 28.0)");
        let e = CalibrationTargets::from_ron_str(&bad, "t.ron")
            .unwrap_err()
            .to_string();
        assert!(e.contains("rock.hoek_brown_m") && e.contains("34"), "{e}");
        let e = CalibrationTargets::from_ron_str("CalibrationTargets(", "t.ron")
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.ron:1"), "{e}");
    }

    /// The case function on a 4 x 8 mm single-mineral quartz model: every bond a flat joint,
    /// and a direct tensile strength below the flat joints' own tensile strength (58 MPa).
    #[test]
    fn a_single_mineral_case_runs_on_flat_joints_only() {
        let rock = SpecimenSize::Tiny.rock(crate::cases::lac_du_bonnet());
        let spec = SpecimenSpec::new(
            gtm_texture::Vessel::Cylinder {
                diameter_m: 4e-3,
                height_m: 8e-3,
            },
            3,
        );
        let packed = pack(&rock, &spec.vessel, spec.seed, &mut |_, _| {}).unwrap();
        let case = CalibrationCase {
            label: "test".into(),
            algorithm_version: gtm_texture::ALGORITHM_VERSION,
            rock: rock.clone(),
            mineral: Some(2),
            spec,
            sim: SimOverrides::default(),
            test: protocols(SpecimenSize::Tiny, 20.0)[1],
        };
        let out = run_case(&case, &packed).unwrap();
        assert_eq!(out.specimen.parallel_bonds, 0);
        assert!(
            out.specimen.flat_joints > 100,
            "{}",
            out.specimen.flat_joints
        );
        assert_eq!(out.specimen.mineral_percent.len(), 1);
        assert_eq!(out.specimen.mineral_percent[0].0, "Qz");
        let ts = out.outcome.report.tensile_strength_mpa.unwrap();
        assert!(ts > 2.0 && ts < 58.0, "{ts}");
        assert!(out.outcome.report.cracks.total > 0);
    }

    #[test]
    fn the_mean_over_specimens_averages_the_peaks_before_m() {
        let one = |e: f64, ucs: f64, s1: f64| Measured {
            e_gpa: Some(e),
            nu: Some(0.25),
            ts_mpa: Some(10.0),
            ucs_mpa: Some(ucs),
            sigma1_mpa: Some(s1),
            m: Some(hoek_brown_m(ucs, 20.0, s1)),
            run_time_s: 5.0,
        };
        let m = Measured::mean(&[one(70.0, 200.0, 400.0), one(72.0, 220.0, 420.0)], 20.0);
        assert_eq!(m.e_gpa, Some(71.0));
        assert_eq!(m.ucs_mpa, Some(210.0));
        assert_eq!(m.m, Some(hoek_brown_m(210.0, 20.0, 410.0)));
        assert_eq!(m.run_time_s, 10.0);
        let mut gap = one(70.0, 200.0, 400.0);
        gap.ts_mpa = None;
        assert_eq!(
            Measured::mean(&[gap, one(70.0, 200.0, 400.0)], 20.0).ts_mpa,
            None
        );
    }

    #[test]
    fn normalised_error_is_one_at_the_range_ends() {
        assert!((normalised_error(71.0, (69.0, 71.0)) - 1.0).abs() < 1e-12);
        assert!((normalised_error(69.0, (69.0, 71.0)) + 1.0).abs() < 1e-12);
        assert!(normalised_error(70.0, (69.0, 71.0)).abs() < 1e-12);
    }

    /// The targets reader through the fuzzer of `gtm_io::fuzz`, seeded with the shipped file:
    /// every input ends in targets or in an error naming the file (and the line or field).
    fn fuzz_targets(inputs: usize) {
        use gtm_io::fuzz::{fuzz, Check};
        let seed = include_bytes!("../../../data/targets/lac_du_bonnet.ron").to_vec();
        let check: std::sync::Arc<Check> = std::sync::Arc::new(|b: &[u8]| {
            let name = "fuzz_targets.ron";
            let text = std::str::from_utf8(b).map_err(|e| gtm_core::GtmError::Io {
                path: name.into(),
                message: e.to_string(),
            })?;
            match CalibrationTargets::from_ron_str(text, name) {
                Ok(t) => {
                    for r in t
                        .minerals
                        .iter()
                        .flat_map(|m| m.ranges())
                        .chain(t.rock.ranges())
                    {
                        assert!(r.0.is_finite() && r.1.is_finite() && 0.0 < r.0 && r.0 <= r.1);
                    }
                    Ok(())
                }
                // An error that does not name the file is reported by the fuzzer as unclear.
                Err(e) => Err(gtm_core::GtmError::Parse {
                    file: if e.to_string().starts_with(name) {
                        name.into()
                    } else {
                        String::new()
                    },
                    line: 0,
                    message: e.to_string(),
                }),
            }
        });
        let s = fuzz(
            &[seed],
            inputs,
            3000,
            std::time::Duration::from_secs(20),
            check,
        )
        .unwrap_or_else(|f| panic!("fuzzing the targets reader: {f}"));
        eprintln!(
            "targets RON {} inputs: {} accepted, {} refused, slowest {:.3} s",
            s.inputs, s.accepted, s.refused, s.slowest_s
        );
        assert_eq!(s.inputs, inputs);
        assert!(s.accepted > 0 && s.refused > 0);
    }

    #[test]
    fn targets_reader_survives_mutated_inputs() {
        fuzz_targets(300);
    }

    /// `cargo test --release -p gtm-studies targets_reader -- --ignored --nocapture`
    #[test]
    #[ignore = "long: 10,000 inputs (GTM_FUZZ_INPUTS)"]
    fn targets_reader_survives_mutated_inputs_long() {
        fuzz_targets(
            std::env::var("GTM_FUZZ_INPUTS")
                .ok()
                .and_then(|v| v.parse().ok())
                .unwrap_or(10_000),
        );
    }
}
