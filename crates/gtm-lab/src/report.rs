//! Reports: the headline numbers of one test ([`TestReport`], written as `summary.json`) and of a
//! strength envelope ([`EnvelopeReport`]), built from a protocol's result and its crack log.
//!
//! Units at this boundary carry their name: stresses in MPa (`_mpa`), moduli in GPa (`_gpa`),
//! forces in kN (`_kn`), lengths in mm (`_mm`), times in s; strains are dimensionless.
//! Compression is positive for the compression tests, tension is positive for the tensile
//! strengths (`tensile_strength_mpa` is a positive number).
//!
//! What a compression report (uniaxial, triaxial) holds, from the axial-stage curve:
//! * the peak ([`peak`]): σ1 and `q = σ1 − σ3` at the largest σ1;
//! * Young's modulus ([`elastic_moduli`] on the deviatoric stress): **tangent** = least-squares
//!   slope over 40–60 % of the peak (the tangent at 50 %), **secant** from the first sample to 50 %
//!   of the peak, and Poisson's ratio `ν = −dε_l/dε_a` over the same window;
//! * crack initiation σci by every method of [`crate::analysis`], each reported by name (`None`
//!   where the method finds nothing), and one **headline** value
//!   ([`ReportOptions::headline_ci`], default the paper's secant-stiffness criterion, Zhao Eq. 9);
//!   if the headline method finds nothing the first method that does, in the order
//!   sustained cracking, lateral strain response, crack volumetric strain, secant stiffness, is
//!   used instead and a warning says so. The crack-volumetric-strain method takes E and ν from
//!   a low window (5–30 % of the peak, [`ReportOptions::cvs_window`]);
//! * crack damage σcd at the volumetric-strain reversal ([`cd_volumetric_reversal`]);
//! * crack counts per category and per contact class ([`CrackReport`]) from the crack log;
//! * the quasi-static measure: the largest and the mean ratio of the mean unbalanced force to
//!   the mean contact force over all samples (as the protocol measured it), and the largest and
//!   the mean ratio over the **loaded pre-peak** samples (from the first sample at 10 % of the
//!   peak up to the peak, [`PRE_PEAK_FROM_FRACTION`]). The warning is given when the pre-peak
//!   **mean** exceeds the limit. The first samples of a test see contact forces near zero (a
//!   ratio of small numbers, often above 0.1 at any speed), the post-peak failure is dynamic by
//!   nature, and every bond break releases a short local transient: on the small Lac du Bonnet
//!   cylinder in direct tension, slowing the grips fivefold (0.01 → 0.002 m/s) changed the
//!   tensile strength by 0.8 % and the pre-peak mean ratio from 6.5e-3 to 1.4e-3, but the
//!   pre-peak largest ratio only from 3.4e-2 to 2.4e-2 (spikes at breaks). A loading that is too
//!   fast raises the ratio persistently, which the mean shows.

use crate::analysis::{
    cd_volumetric_reversal, ci_crack_volumetric_strain, ci_lateral_strain_response,
    ci_secant_stiffness, ci_sustained_cracking, elastic_moduli, peak, CrackVolumetricStrain,
    ModulusWindow, QuasiStatic, SecantStiffness, StressBasis, SustainedCracking, Threshold,
    ThresholdMethod,
};
use crate::brazilian::BrazilianResult;
use crate::cracks::{CrackCategory, CrackCounts};
use crate::curve::TestCurve;
use crate::hoek_brown::{
    fit_hoek_brown, fit_linear_threshold, HbFitMode, HbWarning, HoekBrownFit, LinearFit,
};
use crate::tension::TensionResult;
use crate::triaxial::TriaxialResult;
use crate::uniaxial::{StopReason, UniaxialResult};
use crate::units::{pa_to_gpa, pa_to_mpa};
use gtm_sim::CrackRecord;
use serde::{Deserialize, Serialize};

/// The loaded pre-peak part of a test starts at the first sample at this fraction of the peak.
pub const PRE_PEAK_FROM_FRACTION: f64 = 0.1;

/// Largest and mean ratio `F̄_unbal / F̄_contact` over the samples from the first with
/// `stress ≥ 0.1 · peak` up to the (first) peak of `stress`; `None` without such a sample or
/// with a non-positive peak. Samples without contact force are skipped.
pub fn pre_peak_quasi_static_ratio(
    stress: &[f64],
    force_means: &[(f64, f64)],
) -> Option<(f64, f64)> {
    let (ipk, pk) = stress
        .iter()
        .copied()
        .enumerate()
        .fold(
            (0, f64::NEG_INFINITY),
            |b, (i, x)| if x > b.1 { (i, x) } else { b },
        );
    if pk.is_nan() || pk <= 0.0 {
        return None;
    }
    let i0 = stress
        .iter()
        .position(|&x| x >= PRE_PEAK_FROM_FRACTION * pk)?;
    let r: Vec<f64> = force_means
        .get(i0..=ipk.min(force_means.len().saturating_sub(1)))?
        .iter()
        .filter(|m| m.1 > 0.0)
        .map(|m| m.0 / m.1)
        .collect();
    if r.is_empty() {
        return None;
    }
    let max = r.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    Some((max, r.iter().sum::<f64>() / r.len() as f64))
}

/// Which test a report is of.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TestKind {
    /// Uniaxial compression (UCS).
    Uniaxial,
    /// Triaxial compression.
    Triaxial,
    /// Direct tension with end grips.
    DirectTension,
    /// Brazilian disc (indirect tension).
    Brazilian,
}

impl TestKind {
    /// Name used in outputs: `uniaxial`, `triaxial`, `direct_tension`, `brazilian`.
    pub fn name(self) -> &'static str {
        match self {
            TestKind::Uniaxial => "uniaxial",
            TestKind::Triaxial => "triaxial",
            TestKind::DirectTension => "direct_tension",
            TestKind::Brazilian => "brazilian",
        }
    }

    /// The value a test passes to the progress callback of [`crate::LabTest::advance`] is a
    /// stress in Pa (σ_a; `q = σ1 − σ3` in a triaxial test; σ_t in direct tension), or the
    /// platen force in N in a Brazilian test: this divisor gives it in MPa, or kN.
    pub fn sample_value_scale(self) -> f64 {
        match self {
            TestKind::Brazilian => 1e3,
            _ => 1e6,
        }
    }
}

/// Choices of the analysis behind a report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ReportOptions {
    /// The σci method reported as `crack_initiation_stress_mpa` (default
    /// [`ThresholdMethod::SecantStiffness`], the paper's criterion).
    pub headline_ci: ThresholdMethod,
    /// Window of the tangent/secant modulus and ν (default 40–60 %, secant at 50 % of peak).
    pub modulus_window: ModulusWindow,
    /// Window of the elastic reference of the crack-volumetric-strain method (default 5–30 % of
    /// peak, below the usual σci).
    pub cvs_window: ModulusWindow,
    /// Relative error of the triaxial confinement above which a warning is given (default 0.02).
    pub confinement_tolerance: f64,
}

impl Default for ReportOptions {
    fn default() -> Self {
        ReportOptions {
            headline_ci: ThresholdMethod::SecantStiffness,
            modulus_window: ModulusWindow::default(),
            cvs_window: ModulusWindow {
                lower_fraction: 0.05,
                upper_fraction: 0.3,
                secant_fraction: 0.3,
            },
            confinement_tolerance: 0.02,
        }
    }
}

/// What a report needs besides the protocol result.
#[derive(Debug, Clone, Copy)]
pub struct ReportContext<'a> {
    /// The breaks of this test (the crack log from the start of the test; the simulation must
    /// record cracks).
    pub cracks: &'a [CrackRecord],
    /// Contact-class names, indexed by class tag (e.g. `intra:Qz`, `boundary:Pl-Kfs`).
    pub class_names: &'a [String],
    /// Particles in the specimen.
    pub particles: usize,
    /// Ball–ball contacts at the start of the test (bonded and frictional).
    pub contacts: usize,
    /// Wall-clock time of the test \[s\].
    pub run_time_s: f64,
    /// Simulated time of the test \[s\].
    pub simulated_time_s: f64,
    /// Time step at the end of the test \[s\].
    pub dt_s: f64,
}

/// One characteristic stress found by a named method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ThresholdReport {
    /// Method name ([`ThresholdMethod::name`]).
    pub method: String,
    /// σ1 at the threshold \[MPa\]; `None` when the method found none.
    pub stress_mpa: Option<f64>,
    /// `σ1 − σ3` at the threshold \[MPa\].
    pub deviatoric_stress_mpa: Option<f64>,
    /// Axial strain at the threshold.
    pub axial_strain: Option<f64>,
    /// Ratio of the threshold σ1 to the peak σ1.
    pub fraction_of_peak: Option<f64>,
}

impl ThresholdReport {
    fn of(method: ThresholdMethod, t: Option<Threshold>, peak_pa: f64) -> Self {
        ThresholdReport {
            method: method.name().to_string(),
            stress_mpa: t.map(|t| pa_to_mpa(t.stress_pa)),
            deviatoric_stress_mpa: t.map(|t| pa_to_mpa(t.deviatoric_pa)),
            axial_strain: t.map(|t| t.axial_strain),
            fraction_of_peak: t.and_then(|t| (peak_pa > 0.0).then(|| t.stress_pa / peak_pa)),
        }
    }
}

/// Crack counts of one contact class.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ClassCracks {
    /// Class tag.
    pub tag: u32,
    /// Class name (`class_<tag>` when the context has no name for it).
    pub name: String,
    /// Breaks in tension.
    pub tensile: u64,
    /// Breaks in shear.
    pub shear: u64,
    /// `tensile + shear`.
    pub total: u64,
}

/// Crack counts of a test: the four categories, their sums, and per contact class.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct CrackReport {
    /// All breaks (= rows of `cracks.csv`).
    pub total: u64,
    /// Flat-joint elements broken in tension.
    pub intra_grain_tensile: u64,
    /// Flat-joint elements broken in shear.
    pub intra_grain_shear: u64,
    /// Parallel bonds broken in tension.
    pub grain_boundary_tensile: u64,
    /// Parallel bonds broken in shear.
    pub grain_boundary_shear: u64,
    /// Intra-grain cracks (tensile + shear).
    pub intra_grain: u64,
    /// Grain-boundary cracks (tensile + shear).
    pub grain_boundary: u64,
    /// Tensile cracks of both kinds.
    pub tensile: u64,
    /// Shear cracks of both kinds.
    pub shear: u64,
    /// Per contact class with at least one break, in tag order.
    pub by_class: Vec<ClassCracks>,
}

impl CrackReport {
    /// Counts of `records`, class names from `class_names` (index = tag).
    pub fn from_records(records: &[CrackRecord], class_names: &[String]) -> Self {
        let c = CrackCounts::from_records(records);
        CrackReport {
            total: c.total,
            intra_grain_tensile: c.intra_grain_tensile,
            intra_grain_shear: c.intra_grain_shear,
            grain_boundary_tensile: c.grain_boundary_tensile,
            grain_boundary_shear: c.grain_boundary_shear,
            intra_grain: c.intra_grain(),
            grain_boundary: c.grain_boundary(),
            tensile: c.tensile(),
            shear: c.shear(),
            by_class: c
                .by_tag
                .iter()
                .map(|(&tag, m)| ClassCracks {
                    tag,
                    name: class_name(class_names, tag),
                    tensile: m.tensile,
                    shear: m.shear,
                    total: m.total(),
                })
                .collect(),
        }
    }

    /// Count of one category.
    pub fn category(&self, c: CrackCategory) -> u64 {
        match c {
            CrackCategory::IntraGrainTensile => self.intra_grain_tensile,
            CrackCategory::IntraGrainShear => self.intra_grain_shear,
            CrackCategory::GrainBoundaryTensile => self.grain_boundary_tensile,
            CrackCategory::GrainBoundaryShear => self.grain_boundary_shear,
        }
    }
}

/// Name of class `tag`: `class_names[tag]`, or `class_<tag>` if there is none.
pub fn class_name(class_names: &[String], tag: u32) -> String {
    class_names
        .get(tag as usize)
        .cloned()
        .unwrap_or_else(|| format!("class_{tag}"))
}

/// Cumulative crack counts per category at each sample: entry `i` counts the records with
/// `step < sample_step[i]` (the simulation logs a break at the step counter before it is
/// incremented, so these are the breaks a sample taken at `sample_step[i]` has seen), in the
/// order of [`CrackCategory::ALL`]. Records need not be sorted; `O((n + m) log n)`.
pub fn category_counts_at_steps(records: &[CrackRecord], sample_step: &[u64]) -> Vec<[u64; 4]> {
    let mut by_cat: [Vec<u64>; 4] = Default::default();
    for r in records {
        let k = CrackCategory::ALL
            .iter()
            .position(|&c| c == CrackCategory::of_record(r))
            .expect("ALL holds every category");
        by_cat[k].push(r.step);
    }
    for v in by_cat.iter_mut() {
        v.sort_unstable();
    }
    sample_step
        .iter()
        .map(|&s| {
            let mut out = [0u64; 4];
            for (o, v) in out.iter_mut().zip(&by_cat) {
                *o = v.partition_point(|&x| x < s) as u64;
            }
            out
        })
        .collect()
}

/// The headline numbers of one test (`summary.json`). Fields that do not apply to a test, or
/// that its analysis could not determine, are `null` (a warning says why when it is unexpected).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TestReport {
    /// Which test.
    pub test: TestKind,
    /// Confining stress σ3 \[MPa\] (0 except in a triaxial test).
    pub confining_stress_mpa: f64,
    /// Peak stress \[MPa\]: σ1 at the peak in compression; the tensile strength (tension-positive)
    /// in direct tension and in the Brazilian test (`2F/(πDt)`).
    pub peak_stress_mpa: f64,
    /// Peak deviatoric stress `σ1 − σ3` \[MPa\] (compression tests).
    pub peak_deviatoric_stress_mpa: Option<f64>,
    /// Axial strain at the peak (contraction-positive in compression, extension-positive in
    /// direct tension).
    pub axial_strain_at_peak: Option<f64>,
    /// Young's modulus, tangent at 50 % of the peak (least-squares slope over 40–60 %) \[GPa\].
    pub young_modulus_gpa: Option<f64>,
    /// Young's modulus, secant from the start to 50 % of the peak \[GPa\].
    pub young_modulus_secant_gpa: Option<f64>,
    /// Poisson's ratio over the tangent window.
    pub poisson_ratio: Option<f64>,
    /// Young's modulus from the strain gauges on the specimen (axial gauge over the middle half,
    /// away from the platens; `gtm_lab::gauge`), tangent at 50 % of the peak \[GPa\].
    pub young_modulus_gauge_gpa: Option<f64>,
    /// Poisson's ratio from the strain gauges (lateral gauge on the mid-height surface band).
    pub poisson_ratio_gauge: Option<f64>,
    /// Headline crack-initiation stress σci (σ1) \[MPa\].
    pub crack_initiation_stress_mpa: Option<f64>,
    /// Method of the headline σci ([`ThresholdMethod::name`]).
    pub crack_initiation_method: Option<String>,
    /// σci by every method, in the order sustained cracking, crack volumetric strain, lateral
    /// strain response, secant stiffness.
    pub crack_initiation: Vec<ThresholdReport>,
    /// Crack-damage stress σcd (σ1, volumetric reversal) \[MPa\].
    pub crack_damage_stress_mpa: Option<f64>,
    /// Method of σcd.
    pub crack_damage_method: Option<String>,
    /// Tensile strength (tension-positive) \[MPa\]: direct tension and Brazilian tests.
    pub tensile_strength_mpa: Option<f64>,
    /// Peak platen force of the Brazilian test \[kN\].
    pub peak_force_kn: Option<f64>,
    /// Disc diameter and thickness of the Brazilian test \[mm\].
    pub disc_size_mm: Option<(f64, f64)>,
    /// Area the platen (grip) force is divided by, at the start of the loading \[mm²\]
    /// (uniaxial, triaxial and direct tension tests).
    #[serde(default)]
    pub stress_area_mm2: Option<f64>,
    /// How that area was chosen (`auto: ...`, `nominal: ...`, `fixed: ...`, or the confining
    /// wall's radius in a triaxial test; [`crate::StressArea`]).
    #[serde(default)]
    pub stress_area: Option<String>,
    /// Crack counts over the whole test.
    pub cracks: CrackReport,
    /// Particles.
    pub particles: usize,
    /// Ball–ball contacts at the start of the test.
    pub contacts: usize,
    /// Steps of the loading stage.
    pub steps: u64,
    /// Steps of the hydrostatic stage (triaxial).
    pub hydrostatic_steps: Option<u64>,
    /// Breaks during the hydrostatic stage (triaxial; included in `cracks`).
    pub hydrostatic_breaks: Option<u64>,
    /// Samples of the curve.
    pub samples: usize,
    /// Why the test ended: `post_peak` or `max_steps`.
    pub stop_reason: String,
    /// Wall-clock time of the test \[s\].
    pub run_time_s: f64,
    /// Simulated time of the test \[s\].
    pub simulated_time_s: f64,
    /// Time step \[s\].
    pub dt_s: f64,
    /// Largest ratio of mean unbalanced to mean contact force over the samples.
    pub quasi_static_ratio_max: f64,
    /// Mean of that ratio.
    pub quasi_static_ratio_mean: f64,
    /// Largest ratio over the loaded pre-peak samples (from 10 % of the peak to the peak).
    pub quasi_static_ratio_max_pre_peak: Option<f64>,
    /// Mean ratio over the loaded pre-peak samples; the warning is based on it.
    pub quasi_static_ratio_mean_pre_peak: Option<f64>,
    /// Limit above which the test counts as not quasi-static.
    pub quasi_static_limit: f64,
    /// Set when the test was not quasi-static.
    pub quasi_static_warning: Option<String>,
    /// Largest relative deviation of the confinement from σ3 in the axial stage (triaxial).
    pub confinement_max_error: Option<f64>,
    /// How σ3 was applied (triaxial): `wall` (servo wall; lateral strain from its radius) or
    /// `membrane` (uniform traction; lateral strain from the mid-height gauge).
    pub confinement: Option<String>,
    /// Everything doubtful about the test or its analysis.
    pub warnings: Vec<String>,
}

fn stop_name(s: StopReason) -> String {
    match s {
        StopReason::PostPeak => "post_peak",
        StopReason::MaxSteps => "max_steps",
    }
    .to_string()
}

fn quasi_static_warning(pre_peak: Option<(f64, f64)>, limit: f64) -> Option<String> {
    pre_peak.filter(|r| r.1 > limit).map(|(max, mean)| {
        format!(
            "not quasi-static: before the peak the ratio of mean unbalanced to mean contact force \
             averaged {mean:.3e} (largest {max:.3e}, limit {limit:.1e}); lower the loading speed \
             (`platen_speed_m_s`)"
        )
    })
}

/// A report with the fields common to every test, the rest empty.
fn base(
    test: TestKind,
    ctx: &ReportContext,
    steps: u64,
    samples: usize,
    stop: StopReason,
    qs: &QuasiStatic,
    stress: &[f64],
    force_means: &[(f64, f64)],
) -> TestReport {
    let mut warnings = Vec::new();
    if stop == StopReason::MaxSteps {
        warnings.push(
            "the test reached its step budget (max_steps) before the post-peak drop".to_string(),
        );
    }
    let pre_peak = pre_peak_quasi_static_ratio(stress, force_means);
    let qw = quasi_static_warning(pre_peak, qs.limit);
    if let Some(w) = &qw {
        warnings.push(w.clone());
    }
    TestReport {
        test,
        confining_stress_mpa: 0.0,
        peak_stress_mpa: 0.0,
        peak_deviatoric_stress_mpa: None,
        axial_strain_at_peak: None,
        young_modulus_gpa: None,
        young_modulus_secant_gpa: None,
        poisson_ratio: None,
        young_modulus_gauge_gpa: None,
        poisson_ratio_gauge: None,
        crack_initiation_stress_mpa: None,
        crack_initiation_method: None,
        crack_initiation: Vec::new(),
        crack_damage_stress_mpa: None,
        crack_damage_method: None,
        tensile_strength_mpa: None,
        peak_force_kn: None,
        disc_size_mm: None,
        stress_area_mm2: None,
        stress_area: None,
        cracks: CrackReport::from_records(ctx.cracks, ctx.class_names),
        particles: ctx.particles,
        contacts: ctx.contacts,
        steps,
        hydrostatic_steps: None,
        hydrostatic_breaks: None,
        samples,
        stop_reason: stop_name(stop),
        run_time_s: ctx.run_time_s,
        simulated_time_s: ctx.simulated_time_s,
        dt_s: ctx.dt_s,
        quasi_static_ratio_max: qs.max_ratio,
        quasi_static_ratio_mean: qs.mean_ratio,
        quasi_static_ratio_max_pre_peak: pre_peak.map(|r| r.0),
        quasi_static_ratio_mean_pre_peak: pre_peak.map(|r| r.1),
        quasi_static_limit: qs.limit,
        quasi_static_warning: qw,
        confinement_max_error: None,
        confinement: None,
        warnings,
    }
}

/// Fill the curve analysis of a compression test into `r` (see the module docs).
fn analyse_curve(r: &mut TestReport, curve: &TestCurve, opt: &ReportOptions) {
    let pk = peak(curve);
    r.confining_stress_mpa = pa_to_mpa(curve.confining_stress_pa());
    r.peak_stress_mpa = pa_to_mpa(pk.sigma1_pa);
    r.peak_deviatoric_stress_mpa = Some(pa_to_mpa(pk.deviatoric_pa));
    r.axial_strain_at_peak = Some(pk.axial_strain);
    let moduli = match elastic_moduli(curve, StressBasis::Deviatoric, opt.modulus_window) {
        Ok(m) => {
            r.young_modulus_gpa = Some(pa_to_gpa(m.tangent_modulus_pa));
            r.young_modulus_secant_gpa = Some(pa_to_gpa(m.secant_modulus_pa));
            r.poisson_ratio = Some(m.poisson_ratio);
            Some(m)
        }
        Err(e) => {
            r.warnings.push(format!(
                "no elastic moduli: {e} (too few samples before the peak?)"
            ));
            None
        }
    };
    let mut note = |what: &str, e: gtm_core::GtmError| {
        r.warnings.push(format!("{what}: {e}"));
        None
    };
    let sustained = ci_sustained_cracking(curve, SustainedCracking::default())
        .unwrap_or_else(|e| note("sustained_cracking", e));
    // E and ν of the elastic reference below σci; the main window when the low one fails.
    let low = elastic_moduli(curve, StressBasis::Deviatoric, opt.cvs_window)
        .ok()
        .or(moduli)
        .filter(|m| m.tangent_modulus_pa > 0.0 && m.poisson_ratio > -1.0 && m.poisson_ratio < 0.5);
    let cvs = match low {
        Some(m) => ci_crack_volumetric_strain(
            curve,
            CrackVolumetricStrain::new(m.tangent_modulus_pa, m.poisson_ratio),
        )
        .unwrap_or_else(|e| note("crack_volumetric_strain", e)),
        None => note(
            "crack_volumetric_strain",
            gtm_core::GtmError::invalid(
                "elastic reference",
                "none",
                "needs E > 0 and -1 < nu < 0.5 below the peak",
            ),
        ),
    };
    let lsr = ci_lateral_strain_response(curve);
    let secant = ci_secant_stiffness(curve, SecantStiffness::default())
        .unwrap_or_else(|e| note("secant_stiffness", e));
    let found = [
        (ThresholdMethod::SustainedCracking, sustained),
        (ThresholdMethod::CrackVolumetricStrain, cvs),
        (ThresholdMethod::LateralStrainResponse, lsr),
        (ThresholdMethod::SecantStiffness, secant),
    ];
    r.crack_initiation = found
        .iter()
        .map(|&(m, t)| ThresholdReport::of(m, t, pk.sigma1_pa))
        .collect();
    let fallback = [
        opt.headline_ci,
        ThresholdMethod::SustainedCracking,
        ThresholdMethod::LateralStrainResponse,
        ThresholdMethod::CrackVolumetricStrain,
        ThresholdMethod::SecantStiffness,
    ];
    let head = fallback
        .iter()
        .find_map(|&m| found.iter().find(|f| f.0 == m).and_then(|f| f.1));
    if let Some(t) = head {
        r.crack_initiation_stress_mpa = Some(pa_to_mpa(t.stress_pa));
        r.crack_initiation_method = Some(t.method.name().to_string());
        if t.method != opt.headline_ci {
            r.warnings.push(format!(
                "the {} criterion found no crack initiation; the headline value is by {}",
                opt.headline_ci.name(),
                t.method.name()
            ));
        }
    } else {
        r.warnings
            .push("no method found a crack-initiation stress before the peak".to_string());
    }
    match cd_volumetric_reversal(curve) {
        Some(t) => {
            r.crack_damage_stress_mpa = Some(pa_to_mpa(t.stress_pa));
            r.crack_damage_method = Some(t.method.name().to_string());
        }
        None => r.warnings.push(
            "no volumetric-strain reversal before the peak: no crack-damage stress".to_string(),
        ),
    }
}

/// Fill the moduli of the strain-gauge curve into `r`.
fn gauge_moduli(r: &mut TestReport, gauge: &TestCurve, opt: &ReportOptions) {
    match elastic_moduli(gauge, StressBasis::Deviatoric, opt.modulus_window) {
        Ok(m) => {
            r.young_modulus_gauge_gpa = Some(pa_to_gpa(m.tangent_modulus_pa));
            r.poisson_ratio_gauge = Some(m.poisson_ratio);
        }
        Err(e) => r.warnings.push(format!("no strain-gauge moduli: {e}")),
    }
}

impl TestReport {
    fn set_stress_area(&mut self, a: &crate::StressAreaUsed) {
        self.stress_area_mm2 = Some(a.initial_area_m2 * 1e6);
        self.stress_area = Some(a.rule.clone());
    }

    /// Report of a uniaxial test.
    pub(crate) fn from_uniaxial(
        r: &UniaxialResult,
        ctx: &ReportContext,
        opt: &ReportOptions,
    ) -> Self {
        let mut rep = base(
            TestKind::Uniaxial,
            ctx,
            r.steps,
            r.curve.len(),
            r.stop,
            &r.quasi_static,
            r.curve.axial_stress_pa(),
            &r.force_means,
        );
        analyse_curve(&mut rep, &r.curve, opt);
        gauge_moduli(&mut rep, &r.gauge_curve, opt);
        rep.set_stress_area(&r.stress_area);
        rep
    }

    /// Report of a triaxial test (the analysis is of the axial stage; the cracks include the
    /// hydrostatic stage, whose count is given separately).
    pub(crate) fn from_triaxial(
        r: &TriaxialResult,
        ctx: &ReportContext,
        opt: &ReportOptions,
    ) -> Self {
        let mut rep = base(
            TestKind::Triaxial,
            ctx,
            r.steps,
            r.curve.len(),
            r.stop,
            &r.quasi_static,
            &r.curve.deviatoric_stress_pa(),
            &r.force_means,
        );
        analyse_curve(&mut rep, &r.curve, opt);
        gauge_moduli(&mut rep, &r.gauge_curve, opt);
        rep.set_stress_area(&r.stress_area);
        rep.hydrostatic_steps = Some(r.hydrostatic_steps);
        rep.hydrostatic_breaks = Some(r.hydrostatic_breaks);
        rep.confinement_max_error = Some(r.confinement_max_error);
        rep.confinement = Some(r.confinement.name().to_string());
        if r.confinement_max_error > opt.confinement_tolerance {
            rep.warnings.push(format!(
                "the confinement departed from sigma3 by up to {:.2} % (tolerance {:.1} %)",
                100.0 * r.confinement_max_error,
                100.0 * opt.confinement_tolerance
            ));
        }
        rep
    }

    /// Report of a direct tension test: the peak is the tensile strength.
    pub(crate) fn from_tension(r: &TensionResult, ctx: &ReportContext) -> Self {
        let mut rep = base(
            TestKind::DirectTension,
            ctx,
            r.steps,
            r.stress_pa.len(),
            r.stop,
            &r.quasi_static,
            &r.stress_pa,
            &r.force_means,
        );
        let ts = pa_to_mpa(r.tensile_strength_pa);
        rep.peak_stress_mpa = ts;
        rep.tensile_strength_mpa = Some(ts);
        rep.set_stress_area(&r.stress_area);
        rep.axial_strain_at_peak = r
            .stress_pa
            .iter()
            .position(|&s| s == r.tensile_strength_pa)
            .map(|i| r.strain[i]);
        rep
    }

    /// Report of a Brazilian test: the peak is the indirect tensile strength `2F/(πDt)`.
    pub(crate) fn from_brazilian(r: &BrazilianResult, ctx: &ReportContext) -> Self {
        let mut rep = base(
            TestKind::Brazilian,
            ctx,
            r.steps,
            r.force_n.len(),
            r.stop,
            &r.quasi_static,
            &r.force_n,
            &r.force_means,
        );
        let ts = pa_to_mpa(r.tensile_strength_pa);
        rep.peak_stress_mpa = ts;
        rep.tensile_strength_mpa = Some(ts);
        rep.peak_force_kn = Some(r.force_n.iter().copied().fold(0.0, f64::max) / 1e3);
        rep.disc_size_mm = Some((r.diameter_m * 1e3, r.thickness_m * 1e3));
        rep
    }
}

// ---------------------------------------------------------------------------------------------
// Envelopes

/// One test of an envelope: its confinement and characteristic stresses (σ1) \[MPa\].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EnvelopePoint {
    /// σ3 \[MPa\].
    pub confining_stress_mpa: f64,
    /// σ1 at the peak \[MPa\].
    pub peak_stress_mpa: f64,
    /// σcd \[MPa\].
    pub crack_damage_stress_mpa: Option<f64>,
    /// σci (headline method) \[MPa\].
    pub crack_initiation_stress_mpa: Option<f64>,
}

impl EnvelopePoint {
    /// The point of a compression report.
    pub fn of(r: &TestReport) -> Self {
        EnvelopePoint {
            confining_stress_mpa: r.confining_stress_mpa,
            peak_stress_mpa: r.peak_stress_mpa,
            crack_damage_stress_mpa: r.crack_damage_stress_mpa,
            crack_initiation_stress_mpa: r.crack_initiation_stress_mpa,
        }
    }
}

/// A Hoek-Brown fit in report units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HbFitReport {
    /// `s_fixed` (s = 1) or `s_free` (σc given, m and s fitted).
    pub mode: String,
    /// σc \[MPa\].
    pub sigma_c_mpa: f64,
    /// m.
    pub m: f64,
    /// s.
    pub s: f64,
    /// R² of the σ1 predictions.
    pub r_squared: f64,
    /// RMS error of σ1 \[MPa\].
    pub rms_error_mpa: f64,
    /// Points fitted.
    pub n_points: usize,
    /// Tensile strength of the envelope, tension-positive \[MPa\].
    pub tensile_strength_mpa: f64,
    /// Doubts about the fit.
    pub warnings: Vec<String>,
}

impl HbFitReport {
    fn of(f: &HoekBrownFit, mode: &str) -> Self {
        HbFitReport {
            mode: mode.to_string(),
            sigma_c_mpa: pa_to_mpa(f.envelope.sigma_c_pa),
            m: f.envelope.m,
            s: f.envelope.s,
            r_squared: f.r_squared,
            rms_error_mpa: pa_to_mpa(f.rms_error_pa),
            n_points: f.n_points,
            tensile_strength_mpa: -pa_to_mpa(f.envelope.tensile_strength_pa()),
            warnings: f.warnings.iter().map(hb_warning).collect(),
        }
    }

    /// σ1 of the envelope at σ3 \[MPa\] (`None` beyond its tensile limit).
    pub fn sigma1_mpa(&self, sigma3_mpa: f64) -> Option<f64> {
        let u = self.m * sigma3_mpa / self.sigma_c_mpa + self.s;
        (u >= 0.0).then(|| sigma3_mpa + self.sigma_c_mpa * u.sqrt())
    }
}

fn hb_warning(w: &HbWarning) -> String {
    match w {
        HbWarning::NegativeM(m) => format!("m = {m:.4} < 0"),
        HbWarning::NegativeS(s) => format!("s = {s:.4} < 0"),
        HbWarning::SAboveOne(s) => format!("s = {s:.4} > 1"),
        HbWarning::EnvelopeUndefined(x) => {
            format!(
                "the envelope is undefined at sigma3 = {:.3} MPa",
                pa_to_mpa(*x)
            )
        }
        HbWarning::RefinementFailed => {
            "Gauss-Newton refinement failed; the linearised fit is kept".to_string()
        }
    }
}

/// A linear fit `σ = a + b σ3` in report units.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinearFitReport {
    /// Intercept a \[MPa\].
    pub intercept_mpa: f64,
    /// Slope b.
    pub slope: f64,
    /// R².
    pub r_squared: f64,
    /// RMS error \[MPa\].
    pub rms_error_mpa: f64,
    /// Points fitted.
    pub n_points: usize,
}

impl LinearFitReport {
    fn of(f: &LinearFit) -> Self {
        LinearFitReport {
            intercept_mpa: pa_to_mpa(f.intercept_pa),
            slope: f.slope,
            r_squared: f.r_squared,
            rms_error_mpa: pa_to_mpa(f.rms_error_pa),
            n_points: f.n_points,
        }
    }
}

/// The fits of one characteristic stress.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct EnvelopeFits {
    /// Points `(σ3, σ1)` used \[MPa\].
    pub points_mpa: Vec<(f64, f64)>,
    /// Hoek-Brown with s = 1 (σc and m fitted; ≥ 2 points).
    pub hoek_brown_s_fixed: Option<HbFitReport>,
    /// Hoek-Brown with s free, σc = the mean uniaxial peak (m and s fitted; ≥ 3 points).
    pub hoek_brown_s_free: Option<HbFitReport>,
    /// Straight line `σ = a + b σ3` (Zhao Eq. 11/13 for σci; ≥ 2 points).
    pub linear: Option<LinearFitReport>,
    /// Why a fit is missing or doubtful.
    pub warnings: Vec<String>,
}

/// The strength envelopes of a set of compression tests (`envelope.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EnvelopeReport {
    /// The tests, in the order given.
    pub points: Vec<EnvelopePoint>,
    /// Mean uniaxial peak σc used by the s-free fits \[MPa\] (`None` without a σ3 = 0 test).
    pub sigma_c_mpa: Option<f64>,
    /// Fits of the peak strength.
    pub peak: EnvelopeFits,
    /// Fits of the crack-damage stress.
    pub crack_damage: EnvelopeFits,
    /// Fits of the crack-initiation stress.
    pub crack_initiation: EnvelopeFits,
}

fn fits(points_mpa: Vec<(f64, f64)>, sigma_c_mpa: Option<f64>) -> EnvelopeFits {
    let mut f = EnvelopeFits {
        points_mpa,
        ..Default::default()
    };
    let pa: Vec<(f64, f64)> = f
        .points_mpa
        .iter()
        .map(|&(a, b)| (a * 1e6, b * 1e6))
        .collect();
    match fit_hoek_brown(&pa, HbFitMode::FixedS(1.0), true) {
        Ok(h) => f.hoek_brown_s_fixed = Some(HbFitReport::of(&h, "s_fixed")),
        Err(e) => f.warnings.push(format!("Hoek-Brown, s = 1: {e}")),
    }
    match sigma_c_mpa {
        Some(sc) => match fit_hoek_brown(&pa, HbFitMode::FreeSWithSigmaC(sc * 1e6), true) {
            Ok(h) => f.hoek_brown_s_free = Some(HbFitReport::of(&h, "s_free")),
            Err(e) => f.warnings.push(format!("Hoek-Brown, s free: {e}")),
        },
        None => f
            .warnings
            .push("Hoek-Brown, s free: needs a uniaxial (sigma3 = 0) test for sigma_c".to_string()),
    }
    match fit_linear_threshold(&pa) {
        Ok(l) => f.linear = Some(LinearFitReport::of(&l)),
        Err(e) => f.warnings.push(format!("linear fit: {e}")),
    }
    f
}

impl EnvelopeReport {
    /// Fit the envelopes of `points`: for the peak, σcd and σci each, Hoek-Brown with s = 1 and
    /// with s free (σc = mean peak of the σ3 = 0 points), and a straight line. Points without a
    /// σcd or σci are left out of those fits. A fit that cannot be made (too few points, one σ3
    /// only) is `None` with a warning.
    pub fn fit(points: &[EnvelopePoint]) -> Self {
        let ucs: Vec<f64> = points
            .iter()
            .filter(|p| p.confining_stress_mpa == 0.0)
            .map(|p| p.peak_stress_mpa)
            .collect();
        let sigma_c = (!ucs.is_empty()).then(|| ucs.iter().sum::<f64>() / ucs.len() as f64);
        let pick = |g: &dyn Fn(&EnvelopePoint) -> Option<f64>| -> Vec<(f64, f64)> {
            points
                .iter()
                .filter_map(|p| g(p).map(|s| (p.confining_stress_mpa, s)))
                .collect()
        };
        EnvelopeReport {
            points: points.to_vec(),
            sigma_c_mpa: sigma_c,
            peak: fits(pick(&|p| Some(p.peak_stress_mpa)), sigma_c),
            crack_damage: fits(pick(&|p| p.crack_damage_stress_mpa), sigma_c),
            crack_initiation: fits(pick(&|p| p.crack_initiation_stress_mpa), sigma_c),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::quasi_static;
    use crate::analysis::synthetic::{knee_curve, linear_curve, E, NU, SCD, SPK};
    use crate::cracks::tests::rec;
    use crate::hoek_brown::HoekBrown;
    use gtm_core::contact::BreakMode;
    use gtm_sim::BondLaw;

    fn records() -> Vec<CrackRecord> {
        use BondLaw::*;
        use BreakMode::*;
        vec![
            rec(30, ParallelBond, Shear, 5),
            rec(10, FlatJoint, Tension, 0),
            rec(20, FlatJoint, Shear, 2),
            rec(20, ParallelBond, Tension, 5),
            rec(40, FlatJoint, Tension, 0),
            rec(99, ParallelBond, Tension, 17),
        ]
    }

    fn names() -> Vec<String> {
        (0..14).map(|t| format!("c{t}")).collect()
    }

    fn ctx<'a>(cracks: &'a [CrackRecord], names: &'a [String]) -> ReportContext<'a> {
        ReportContext {
            cracks,
            class_names: names,
            particles: 100,
            contacts: 400,
            run_time_s: 1.5,
            simulated_time_s: 1e-3,
            dt_s: 1e-8,
        }
    }

    fn quiet(n: usize) -> QuasiStatic {
        quasi_static(&vec![1e-4; n], &vec![1.0; n], 1e-2).unwrap()
    }

    fn uniaxial(curve: TestCurve) -> UniaxialResult {
        let n = curve.len();
        UniaxialResult {
            gauge_curve: curve.clone(),
            curve,
            time_s: (0..n).map(|i| i as f64 * 1e-6).collect(),
            sample_step: (1..=n as u64).map(|i| 10 * i).collect(),
            force_means: vec![(1e-4, 1.0); n],
            quasi_static: quiet(n),
            steps: 10 * n as u64,
            stop: StopReason::PostPeak,
            initial_height_m: 0.02,
            initial_radius_m: 0.005,
            stress_area: crate::StressAreaUsed {
                initial_area_m2: 7.85e-5,
                rule: "auto".into(),
            },
        }
    }

    #[test]
    fn crack_report_adds_up_and_names_classes() {
        let r = CrackReport::from_records(&records(), &names());
        assert_eq!(r.total, 6);
        assert_eq!(
            (
                r.intra_grain_tensile,
                r.intra_grain_shear,
                r.grain_boundary_tensile,
                r.grain_boundary_shear
            ),
            (2, 1, 2, 1)
        );
        let cats: u64 = CrackCategory::ALL.iter().map(|&c| r.category(c)).sum();
        assert_eq!(cats, r.total);
        assert_eq!(r.intra_grain + r.grain_boundary, r.total);
        assert_eq!(r.tensile + r.shear, r.total);
        let tags: Vec<_> = r
            .by_class
            .iter()
            .map(|c| (c.tag, c.name.as_str()))
            .collect();
        assert_eq!(tags, [(0, "c0"), (2, "c2"), (5, "c5"), (17, "class_17")]);
        assert_eq!(r.by_class.iter().map(|c| c.total).sum::<u64>(), r.total);
        assert_eq!(r.by_class[2].tensile, 1);
        assert_eq!(r.by_class[2].shear, 1);
    }

    #[test]
    fn counts_at_steps_are_strictly_before_the_sample() {
        let c = category_counts_at_steps(&records(), &[10, 11, 21, 41, 100]);
        assert_eq!(c[0], [0, 0, 0, 0]); // the break at step 10 is seen by samples after step 10
        assert_eq!(c[1], [1, 0, 0, 0]);
        assert_eq!(c[2], [1, 1, 1, 0]);
        assert_eq!(c[3], [2, 1, 1, 1]);
        assert_eq!(c[4], [2, 1, 2, 1]);
        assert_eq!(c[4].iter().sum::<u64>(), records().len() as u64);
    }

    #[test]
    fn uniaxial_report_of_the_knee_curve() {
        let cracks = records();
        let names = names();
        let rep = TestReport::from_uniaxial(
            &uniaxial(knee_curve(0.0)),
            &ctx(&cracks, &names),
            &ReportOptions::default(),
        );
        assert_eq!(rep.test, TestKind::Uniaxial);
        assert!((rep.peak_stress_mpa - SPK / 1e6).abs() < 1e-9);
        assert_eq!(rep.confining_stress_mpa, 0.0);
        // Knee at 70 MPa: the 40–60 % window (83–124 MPa) lies above it, with an axial compliance
        // of 1.1/E plus a small quadratic term; the secant from 0 is stiffer than that tangent.
        let e = rep.young_modulus_gpa.unwrap();
        let es = rep.young_modulus_secant_gpa.unwrap();
        assert!(e > 0.8 * E / 1e9 && e < E / 1e9, "{e}");
        assert!(es > e && es < E / 1e9, "{es} vs {e}");
        assert!(rep.poisson_ratio.unwrap() > NU);
        assert_eq!(rep.young_modulus_gauge_gpa, rep.young_modulus_gpa);
        assert_eq!(rep.poisson_ratio_gauge, rep.poisson_ratio);
        // Every method is reported by name, the headline is the secant-stiffness criterion.
        let m: Vec<_> = rep
            .crack_initiation
            .iter()
            .map(|t| t.method.as_str())
            .collect();
        assert_eq!(
            m,
            [
                "sustained_cracking",
                "crack_volumetric_strain",
                "lateral_strain_response",
                "secant_stiffness"
            ]
        );
        assert!(rep.crack_initiation.iter().all(|t| t.stress_mpa.is_some()));
        assert_eq!(
            rep.crack_initiation_method.as_deref(),
            Some("secant_stiffness")
        );
        let ci = rep.crack_initiation_stress_mpa.unwrap();
        assert!(ci > 70.0 && ci < 110.0, "{ci}");
        let sustained = rep.crack_initiation[0].stress_mpa.unwrap();
        assert!((sustained - 70.4).abs() < 1e-9, "{sustained}");
        assert!((rep.crack_damage_stress_mpa.unwrap() - SCD / 1e6).abs() < 1e-9);
        assert_eq!(
            rep.crack_damage_method.as_deref(),
            Some("volumetric_reversal")
        );
        assert_eq!(rep.tensile_strength_mpa, None);
        assert_eq!(rep.cracks.total, 6);
        assert_eq!((rep.particles, rep.contacts, rep.steps), (100, 400, 5280));
        assert_eq!(rep.stop_reason, "post_peak");
        assert!(rep.quasi_static_warning.is_none());
        assert!(rep.warnings.is_empty(), "{:?}", rep.warnings);
        // serialises with the summary.json field names
        let v = serde_json::to_value(&rep).unwrap();
        for k in [
            "peak_stress_mpa",
            "young_modulus_gpa",
            "young_modulus_secant_gpa",
            "poisson_ratio",
            "crack_initiation_stress_mpa",
            "crack_initiation_method",
            "crack_damage_stress_mpa",
            "tensile_strength_mpa",
            "particles",
            "contacts",
            "steps",
            "run_time_s",
            "quasi_static_ratio_max",
        ] {
            assert!(v.get(k).is_some(), "{k}");
        }
        assert_eq!(v["test"], "uniaxial");
        assert_eq!(v["cracks"]["intra_grain_tensile"], 2);
        let back: TestReport = serde_json::from_value(v).unwrap();
        assert_eq!(back, rep);
    }

    #[test]
    fn linear_curve_falls_back_and_warns() {
        // No cracks, no knee: nothing initiates, there is no reversal, the moduli are exact.
        let rep = TestReport::from_uniaxial(
            &uniaxial(linear_curve(0.0)),
            &ctx(&[], &[]),
            &ReportOptions::default(),
        );
        assert!((rep.young_modulus_gpa.unwrap() - E / 1e9).abs() < 1e-6);
        assert!((rep.young_modulus_secant_gpa.unwrap() - E / 1e9).abs() < 1e-6);
        assert!((rep.poisson_ratio.unwrap() - NU).abs() < 1e-9);
        assert_eq!(rep.crack_initiation_stress_mpa, None);
        assert_eq!(rep.crack_damage_stress_mpa, None);
        assert!(rep.warnings.iter().any(|w| w.contains("crack-initiation")));
        assert!(rep.warnings.iter().any(|w| w.contains("reversal")));
        assert_eq!(rep.cracks, CrackReport::default());
        // The headline falls back to another method when the chosen one finds nothing.
        let opt = ReportOptions {
            headline_ci: ThresholdMethod::VolumetricReversal,
            ..Default::default()
        };
        let cracks = records();
        let rep = TestReport::from_uniaxial(&uniaxial(knee_curve(0.0)), &ctx(&cracks, &[]), &opt);
        assert_eq!(
            rep.crack_initiation_method.as_deref(),
            Some("sustained_cracking")
        );
        assert!(rep.warnings.iter().any(|w| w.contains("headline")));
    }

    #[test]
    fn not_quasi_static_and_max_steps_are_warned() {
        let mut u = uniaxial(knee_curve(0.0));
        let n = u.curve.len();
        // A start transient (sample 1, below 10 % of the peak) does not count, nor does one
        // spike before the peak (a break); a persistently high ratio does.
        let mut fu = vec![1e-4; n];
        fu[1] = 0.5;
        fu[300] = 0.05;
        u.force_means = fu.iter().map(|&f| (f, 1.0)).collect();
        u.quasi_static = quasi_static(&fu, &vec![1.0; n], 1e-2).unwrap();
        let rep = TestReport::from_uniaxial(&u, &ctx(&[], &[]), &ReportOptions::default());
        assert_eq!(rep.quasi_static_ratio_max, 0.5);
        assert_eq!(rep.quasi_static_ratio_max_pre_peak, Some(0.05));
        assert!(rep.quasi_static_ratio_mean_pre_peak.unwrap() < 1e-3);
        assert!(rep.quasi_static_warning.is_none());
        for (i, f) in fu.iter_mut().enumerate().take(518).skip(60) {
            if i != 300 {
                *f = 0.02;
            }
        }
        u.force_means = fu.iter().map(|&f| (f, 1.0)).collect();
        u.stop = StopReason::MaxSteps;
        let rep = TestReport::from_uniaxial(&u, &ctx(&[], &[]), &ReportOptions::default());
        let mean = rep.quasi_static_ratio_mean_pre_peak.unwrap();
        assert!(mean > 1e-2, "{mean}");
        let w = rep.quasi_static_warning.as_deref().unwrap();
        assert!(
            w.contains("not quasi-static") && w.contains("5.000e-2"),
            "{w}"
        );
        assert!(rep.warnings.iter().any(|w| w.contains("max_steps")));
        assert_eq!(rep.stop_reason, "max_steps");
    }

    #[test]
    fn triaxial_report_uses_the_deviatoric_stress() {
        let c = knee_curve(20e6);
        let n = c.len();
        let t = TriaxialResult {
            gauge_curve: c.clone(),
            curve: c,
            confinement_pa: vec![20e6; n],
            time_s: vec![0.0; n],
            sample_step: (1..=n as u64).collect(),
            force_means: vec![(1e-4, 1.0); n],
            confinement_max_error: 0.03,
            confinement: crate::Confinement::Membrane,
            stress_area: crate::StressAreaUsed {
                initial_area_m2: 7.85e-5,
                rule: "membrane".into(),
            },
            hydrostatic_steps: 500,
            hydrostatic_breaks: 2,
            steps: n as u64,
            quasi_static: quiet(n),
            stop: StopReason::PostPeak,
        };
        let rep = TestReport::from_triaxial(&t, &ctx(&[], &[]), &ReportOptions::default());
        assert_eq!(rep.confining_stress_mpa, 20.0);
        assert!((rep.peak_stress_mpa - 226.8).abs() < 1e-9);
        assert!((rep.peak_deviatoric_stress_mpa.unwrap() - 206.8).abs() < 1e-9);
        assert!((rep.crack_damage_stress_mpa.unwrap() - 184.0).abs() < 1e-9);
        assert_eq!(rep.hydrostatic_breaks, Some(2));
        assert_eq!(rep.confinement.as_deref(), Some("membrane"));
        assert!(rep.warnings.iter().any(|w| w.contains("confinement")));
        // Same moduli as the unconfined curve (deviatoric basis).
        let u = TestReport::from_uniaxial(
            &uniaxial(knee_curve(0.0)),
            &ctx(&[], &[]),
            &ReportOptions::default(),
        );
        assert!((rep.young_modulus_gpa.unwrap() - u.young_modulus_gpa.unwrap()).abs() < 1e-6);
    }

    #[test]
    fn tension_and_brazilian_reports_give_the_tensile_strength() {
        let n = 5;
        let t = TensionResult {
            strain: vec![0.0, 1e-5, 2e-5, 3e-5, 4e-5],
            stress_pa: vec![0.0, 5e6, 9e6, 6e6, 1e6],
            crack_count: vec![0, 0, 1, 5, 9],
            time_s: vec![0.0; n],
            sample_step: (1..=n as u64).collect(),
            force_means: vec![(1e-4, 1.0); n],
            area_m2: 1e-4,
            stress_area: crate::StressAreaUsed {
                initial_area_m2: 1e-4,
                rule: "fixed: 100.0000 mm^2".into(),
            },
            free_length_m: 0.015,
            tensile_strength_pa: 9e6,
            quasi_static: quiet(n),
            steps: 250,
            stop: StopReason::PostPeak,
            grip_particles: (50, 50),
        };
        let rep = TestReport::from_tension(&t, &ctx(&[], &[]));
        assert_eq!(rep.test, TestKind::DirectTension);
        assert_eq!(rep.tensile_strength_mpa, Some(9.0));
        assert_eq!(rep.peak_stress_mpa, 9.0);
        assert_eq!(rep.axial_strain_at_peak, Some(2e-5));
        assert_eq!(rep.young_modulus_gpa, None);
        let b = BrazilianResult {
            displacement_m: vec![0.0, 1e-6, 2e-6],
            force_n: vec![0.0, 2000.0, 1000.0],
            crack_count: vec![0, 1, 3],
            time_s: vec![0.0; 3],
            sample_step: vec![1, 2, 3],
            force_means: vec![(1e-4, 1.0); 3],
            tensile_strength_pa: 2.0 * 2000.0 / (std::f64::consts::PI * 0.025 * 0.0125),
            diameter_m: 0.025,
            thickness_m: 0.0125,
            quasi_static: quiet(3),
            steps: 150,
            stop: StopReason::PostPeak,
        };
        let rep = TestReport::from_brazilian(&b, &ctx(&[], &[]));
        assert!((rep.tensile_strength_mpa.unwrap() - 4.074).abs() < 1e-3);
        assert_eq!(rep.peak_force_kn, Some(2.0));
        let (d, th) = rep.disc_size_mm.unwrap();
        assert!((d - 25.0).abs() < 1e-9 && (th - 12.5).abs() < 1e-9);
    }

    #[test]
    fn envelope_recovers_synthetic_hoek_brown_and_linear_laws() {
        let peak = HoekBrown {
            sigma_c_pa: 206e6,
            m: 29.0,
            s: 1.0,
        };
        let cd = HoekBrown {
            sigma_c_pa: 206e6,
            m: 16.0,
            s: 0.6,
        };
        let pts: Vec<EnvelopePoint> = [0.0, 5.0, 10.0, 20.0, 40.0]
            .iter()
            .map(|&s3: &f64| EnvelopePoint {
                confining_stress_mpa: s3,
                peak_stress_mpa: peak.sigma1_pa(s3 * 1e6).unwrap() / 1e6,
                crack_damage_stress_mpa: Some(cd.sigma1_pa(s3 * 1e6).unwrap() / 1e6),
                crack_initiation_stress_mpa: (s3 > 0.0).then_some(71.1 + 1.1 * s3),
            })
            .collect();
        let e = EnvelopeReport::fit(&pts);
        assert_eq!(e.sigma_c_mpa, Some(peak.sigma1_pa(0.0).unwrap() / 1e6));
        let f = e.peak.hoek_brown_s_fixed.as_ref().unwrap();
        assert!((f.sigma_c_mpa - 206.0).abs() < 1e-6 && (f.m - 29.0).abs() < 1e-6);
        assert!((f.r_squared - 1.0).abs() < 1e-12);
        let f = e.crack_damage.hoek_brown_s_free.as_ref().unwrap();
        // s free with σc = the uniaxial peak (206 MPa): m and s of the σcd law come back.
        assert!(
            (f.m - 16.0).abs() < 1e-6 && (f.s - 0.6).abs() < 1e-9,
            "{f:?}"
        );
        assert!((f.sigma1_mpa(10.0).unwrap() - cd.sigma1_pa(10e6).unwrap() / 1e6).abs() < 1e-6);
        let l = e.crack_initiation.linear.unwrap();
        assert!((l.intercept_mpa - 71.1).abs() < 1e-9 && (l.slope - 1.1).abs() < 1e-12);
        assert_eq!(e.crack_initiation.points_mpa.len(), 4);
        // Two points: s free is not identifiable, the fit is missing with a reason.
        let e = EnvelopeReport::fit(&pts[..2]);
        assert!(e.peak.hoek_brown_s_fixed.is_some());
        assert!(e.peak.hoek_brown_s_free.is_none());
        assert!(e.peak.warnings.iter().any(|w| w.contains("s free")));
        assert!(e.crack_initiation.linear.is_none());
    }
}
