//! Analysis of one sampled compression curve: peak, elastic moduli, crack-initiation (σci) and
//! crack-damage (σcd) thresholds, the post-peak stop rule and a quasi-static check.
//!
//! Conventions are those of [`crate::curve`]: compression-positive stress in Pa,
//! contraction-positive strain, `ε_v = ε_a + 2 ε_l`, deviatoric stress `q = σ1 − σ3`.
//! Thresholds are reported at a sample (no interpolation), so their resolution is the sampling
//! interval; they carry σ1 (the rock-mechanics value, e.g. σci = 71.1 MPa + 1.1 σ3) *and* q.
//! Only the pre-peak part (samples `0..=peak index`) is searched for moduli and thresholds.

use crate::curve::{invalid, TestCurve};
use gtm_core::Result;
use serde::{Deserialize, Serialize};

/// Default post-peak stop fraction: a test stops once the stress after the peak falls below
/// `0.8 × peak` (Zhao et al. 2021 stop at 80 % of UCS).
pub const DEFAULT_STOP_FRACTION: f64 = 0.8;

/// Default warning limit of the quasi-static ratio `mean unbalanced force / mean contact force`:
/// `1e-2`. Above it the loading is treated as not quasi-static. This is a choice (\[C\] in
/// docs/physics.md terms): PFC's static-equilibrium criterion is far stricter, ~1e-5, but applies to a
/// settled, unloaded assembly.
pub const DEFAULT_QUASI_STATIC_LIMIT: f64 = 1.0e-2;

/// Default tolerance of the crack-volumetric-strain method: `|ε_v,crack| > 1e-5` (0.001 % strain).
pub const DEFAULT_CVS_TOLERANCE: f64 = 1.0e-5;

/// Default relative tolerance of the secant-stiffness method: `|ΔE − ΔE_ref| > 0.01 ΔE_ref`.
pub const DEFAULT_SECANT_TOLERANCE: f64 = 0.01;

/// Index of the first maximum of `v` (NaN never wins). `v` must be non-empty.
fn argmax_first(v: &[f64]) -> usize {
    let mut best = 0;
    for (i, &x) in v.iter().enumerate() {
        if x > v[best] || v[best].is_nan() {
            best = i;
        }
    }
    best
}

/// Ordinary least-squares slope of y on x, with centred sums:
/// `b = Σ(x − x̄)(y − ȳ) / Σ(x − x̄)²`. `None` if fewer than 2 points or all x equal.
pub(crate) fn ls_slope(x: &[f64], y: &[f64]) -> Option<f64> {
    let n = x.len();
    if n < 2 || y.len() != n {
        return None;
    }
    let xm = x.iter().sum::<f64>() / n as f64;
    let ym = y.iter().sum::<f64>() / n as f64;
    let mut sxy = 0.0;
    let mut sxx = 0.0;
    for (xi, yi) in x.iter().zip(y) {
        sxy += (xi - xm) * (yi - ym);
        sxx += (xi - xm) * (xi - xm);
    }
    if sxx > 0.0 {
        Some(sxy / sxx)
    } else {
        None
    }
}

// ---------------------------------------------------------------------------------------------
// Peak

/// The peak of a curve: the first sample where σ1 is largest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Peak {
    /// Sample index of the peak.
    pub index: usize,
    /// Peak major principal stress σ1,pk \[Pa\] (the UCS when σ3 = 0).
    pub sigma1_pa: f64,
    /// Peak deviatoric stress `q_pk = σ1,pk − σ3` \[Pa\].
    pub deviatoric_pa: f64,
    /// Axial strain at the peak.
    pub axial_strain: f64,
}

/// Peak strength: `i_pk = argmax σ1` (first occurrence), reporting σ1,pk and `σ1,pk − σ3`.
pub fn peak(curve: &TestCurve) -> Peak {
    let s = curve.axial_stress_pa();
    let index = argmax_first(s);
    Peak {
        index,
        sigma1_pa: s[index],
        deviatoric_pa: s[index] - curve.confining_stress_pa(),
        axial_strain: curve.axial_strain()[index],
    }
}

// ---------------------------------------------------------------------------------------------
// Elastic moduli

/// Which stress the moduli window is placed on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StressBasis {
    /// σ1 itself: the window is at fractions of σ1,pk.
    Axial,
    /// `q = σ1 − σ3`: the window is at fractions of q_pk (the ISRM choice for triaxial tests;
    /// identical to `Axial` in a UCS test).
    Deviatoric,
}

impl StressBasis {
    fn series(self, curve: &TestCurve) -> Vec<f64> {
        match self {
            StressBasis::Axial => curve.axial_stress_pa().to_vec(),
            StressBasis::Deviatoric => curve.deviatoric_stress_pa(),
        }
    }
}

/// Where the moduli are measured, as fractions of the peak stress (of the chosen basis).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModulusWindow {
    /// Lower end of the tangent window, fraction of peak (default 0.4).
    pub lower_fraction: f64,
    /// Upper end of the tangent window, fraction of peak (default 0.6).
    pub upper_fraction: f64,
    /// Stress level of the secant modulus, fraction of peak (default 0.5).
    pub secant_fraction: f64,
}

impl Default for ModulusWindow {
    /// Tangent over 40–60 % of peak, secant at 50 % of peak.
    fn default() -> Self {
        ModulusWindow {
            lower_fraction: 0.4,
            upper_fraction: 0.6,
            secant_fraction: 0.5,
        }
    }
}

/// Elastic constants measured on a curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ElasticModuli {
    /// Tangent Young's modulus: least-squares slope `E_t = dσ/dε_a` over the window \[Pa\].
    pub tangent_modulus_pa: f64,
    /// Secant Young's modulus `E_s = (σ_f − σ_0)/(ε_a(σ_f) − ε_a,0)`, with σ_f = f·σ_pk and
    /// ε_a(σ_f) linearly interpolated at the first crossing \[Pa\].
    pub secant_modulus_pa: f64,
    /// Poisson's ratio `ν = −dε_l/dε_a`, least-squares slope over the same window.
    pub poisson_ratio: f64,
    /// Number of samples in the tangent window.
    pub window_points: usize,
    /// Stress basis used.
    pub basis: StressBasis,
}

/// Young's modulus (tangent and secant) and Poisson's ratio of a curve.
///
/// - Window: the pre-peak samples with `lower·σ_pk ≤ σ_i ≤ upper·σ_pk`, σ of the chosen basis.
/// - `E_t` = least-squares slope of σ on ε_a there; `ν = −(least-squares slope of ε_l on ε_a)`.
/// - `E_s = (σ_f − σ_0)/(ε_f − ε_0)` from the first sample to the first crossing of
///   `σ_f = secant·σ_pk` (ε_f interpolated linearly between the two samples around it).
///
/// Errors if the fractions are not `0 < lower < upper ≤ 1`, `0 < secant ≤ 1`, if the peak stress
/// is not positive, if fewer than two samples with distinct strain fall in the window, or if the
/// secant level is reached at the first sample.
pub fn elastic_moduli(
    curve: &TestCurve,
    basis: StressBasis,
    window: ModulusWindow,
) -> Result<ElasticModuli> {
    let ModulusWindow {
        lower_fraction: lo,
        upper_fraction: hi,
        secant_fraction: sf,
    } = window;
    if !(lo > 0.0 && lo < hi && hi <= 1.0) {
        return Err(invalid(
            "window.lower_fraction/upper_fraction",
            format!("{lo}/{hi}"),
            "need 0 < lower < upper ≤ 1",
        ));
    }
    if !(sf > 0.0 && sf <= 1.0) {
        return Err(invalid("window.secant_fraction", sf, "need 0 < f ≤ 1"));
    }
    let s = basis.series(curve);
    let ea = curve.axial_strain();
    let el = curve.lateral_strain();
    let ipk = peak(curve).index;
    let spk = s[ipk];
    if spk <= 0.0 {
        return Err(invalid(
            "curve.axial_stress_pa",
            spk,
            "the peak stress of the basis must be positive",
        ));
    }
    let (mut x, mut ys, mut yl) = (Vec::new(), Vec::new(), Vec::new());
    for i in 0..=ipk {
        if s[i] >= lo * spk && s[i] <= hi * spk {
            x.push(ea[i]);
            ys.push(s[i]);
            yl.push(el[i]);
        }
    }
    let (Some(et), Some(dl)) = (ls_slope(&x, &ys), ls_slope(&x, &yl)) else {
        return Err(invalid(
            "window",
            format!("{lo}–{hi} of peak"),
            format!(
                "holds {} pre-peak sample(s) with distinct strain; at least 2 are needed",
                x.len()
            ),
        ));
    };
    let target = sf * spk;
    let i = (0..=ipk).find(|&i| s[i] >= target).unwrap_or(ipk);
    if i == 0 {
        return Err(invalid(
            "window.secant_fraction",
            sf,
            "the secant level is reached at the first sample; no secant can be formed",
        ));
    }
    let t = (target - s[i - 1]) / (s[i] - s[i - 1]);
    let ef = ea[i - 1] + t * (ea[i] - ea[i - 1]);
    if ef == ea[0] {
        return Err(invalid(
            "curve.axial_strain",
            ef,
            "no strain between the first sample and the secant level",
        ));
    }
    Ok(ElasticModuli {
        tangent_modulus_pa: et,
        secant_modulus_pa: (target - s[0]) / (ef - ea[0]),
        poisson_ratio: -dl,
        window_points: x.len(),
        basis,
    })
}

// ---------------------------------------------------------------------------------------------
// Thresholds

/// The criterion that produced a [`Threshold`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ThresholdMethod {
    /// σci: onset of sustained crack growth in the crack count (bonded-particle practice).
    SustainedCracking,
    /// σci: crack volumetric strain leaves zero (Martin & Chandler 1994).
    CrackVolumetricStrain,
    /// σci: lateral strain response, largest departure from the chord (Nicksiar & Martin 2012).
    LateralStrainResponse,
    /// σci: secant axial stiffness ΔE (Zhao Eq. 9) leaves its initial plateau.
    SecantStiffness,
    /// σcd: volumetric-strain reversal (maximum compaction).
    VolumetricReversal,
}

impl ThresholdMethod {
    /// Name used in outputs.
    pub fn name(self) -> &'static str {
        match self {
            ThresholdMethod::SustainedCracking => "sustained_cracking",
            ThresholdMethod::CrackVolumetricStrain => "crack_volumetric_strain",
            ThresholdMethod::LateralStrainResponse => "lateral_strain_response",
            ThresholdMethod::SecantStiffness => "secant_stiffness",
            ThresholdMethod::VolumetricReversal => "volumetric_reversal",
        }
    }
}

/// A characteristic stress picked on a curve, at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Threshold {
    /// Criterion used.
    pub method: ThresholdMethod,
    /// Sample index.
    pub index: usize,
    /// Major principal stress σ1 at the sample \[Pa\].
    pub stress_pa: f64,
    /// Deviatoric stress `σ1 − σ3` at the sample \[Pa\].
    pub deviatoric_pa: f64,
    /// Axial strain at the sample.
    pub axial_strain: f64,
}

impl Threshold {
    fn at(curve: &TestCurve, index: usize, method: ThresholdMethod) -> Self {
        let s = curve.axial_stress_pa()[index];
        Threshold {
            method,
            index,
            stress_pa: s,
            deviatoric_pa: s - curve.confining_stress_pa(),
            axial_strain: curve.axial_strain()[index],
        }
    }
}

/// How many new cracks make a window "growing".
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum CrackIncrement {
    /// `N = max(1, ⌈f · n_pk⌉)`, `n_pk = c_pk − c_0` the cracks gained from the first sample
    /// to the peak.
    FractionOfPeak(f64),
    /// A fixed `N ≥ 1`.
    Count(u64),
}

/// Width of the strain window of the sustained-cracking method.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum StrainWindow {
    /// `Δε = f · (ε_a,pk − ε_a,0)`.
    FractionOfPeakStrain(f64),
    /// A fixed axial-strain width Δε.
    Absolute(f64),
}

/// Parameters of the sustained-cracking σci method.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SustainedCracking {
    /// Cracks a window must gain (default 1 % of the cracks at the peak).
    pub increment: CrackIncrement,
    /// Window width (default 5 % of the peak axial strain).
    pub window: StrainWindow,
}

impl Default for SustainedCracking {
    /// `N = max(1, ⌈0.01 n_pk⌉)` new cracks per window of `Δε = 0.05 (ε_a,pk − ε_a,0)`.
    fn default() -> Self {
        SustainedCracking {
            increment: CrackIncrement::FractionOfPeak(0.01),
            window: StrainWindow::FractionOfPeakStrain(0.05),
        }
    }
}

/// σci by the onset of sustained cracking.
///
/// For a window start j let w(j) be the first sample with `ε_a,w ≥ ε_a,j + Δε` (a "full"
/// window; none near the end of the data). Window j grows if `c_w − c_{j−1} ≥ N` (cracks that
/// appeared in samples j..=w). σci is at the first pre-peak sample j ≥ 1 where
/// (i) a crack appears (`c_j > c_{j−1}`), (ii) its window is full, and (iii) every full window
/// starting at j..=i_pk grows. Isolated early breaks therefore do not count.
///
/// Returns `Ok(None)` if there are no cracks at the peak or no such sample. Errors on a
/// non-positive/non-finite fraction, count or window. Axial strain is assumed non-decreasing.
pub fn ci_sustained_cracking(
    curve: &TestCurve,
    params: SustainedCracking,
) -> Result<Option<Threshold>> {
    let ipk = peak(curve).index;
    let c = curve.crack_count();
    let ea = curve.axial_strain();
    let npk = c[ipk] - c[0];
    let need = match params.increment {
        CrackIncrement::FractionOfPeak(f) => {
            if !(f > 0.0 && f <= 1.0) {
                return Err(invalid("increment.fraction", f, "need 0 < f ≤ 1"));
            }
            ((f * npk as f64).ceil() as u64).max(1)
        }
        CrackIncrement::Count(n) => {
            if n == 0 {
                return Err(invalid("increment.count", n, "need N ≥ 1"));
            }
            n
        }
    };
    let width = match params.window {
        StrainWindow::FractionOfPeakStrain(f) => f * (ea[ipk] - ea[0]),
        StrainWindow::Absolute(w) => w,
    };
    if !(width.is_finite() && width > 0.0) {
        return Err(invalid(
            "window",
            width,
            "the strain window must be finite and positive",
        ));
    }
    if npk == 0 {
        return Ok(None);
    }
    let n = curve.len();
    // window end per start, and whether a full window grows
    let mut end = vec![None; ipk + 1];
    let mut p = 0;
    for (j, e) in end.iter_mut().enumerate() {
        p = p.max(j);
        while p < n && ea[p] < ea[j] + width {
            p += 1;
        }
        *e = (p < n).then_some(p);
    }
    let grows = |j: usize| match end[j] {
        None => true,
        Some(w) => c[w] - c[j.saturating_sub(1)] >= need,
    };
    let mut suffix_ok = vec![true; ipk + 2];
    for j in (0..=ipk).rev() {
        suffix_ok[j] = grows(j) && suffix_ok[j + 1];
    }
    Ok((1..=ipk)
        .find(|&j| c[j] > c[j - 1] && end[j].is_some() && suffix_ok[j])
        .map(|j| Threshold::at(curve, j, ThresholdMethod::SustainedCracking)))
}

/// Crack volumetric strain per sample (Martin & Chandler 1994), relative to the first sample:
/// `ε_v,crack,i = (ε_v,i − ε_v,0) − (1 − 2ν)(q_i − q_0)/E`, i.e. the measured volumetric strain
/// minus the elastic one (`(1−2ν)σ/E` in a UCS test; deviatoric increments under confinement).
/// Negative values are crack dilation in the contraction-positive convention.
pub fn crack_volumetric_strain(curve: &TestCurve, young_pa: f64, poisson: f64) -> Vec<f64> {
    let ev = curve.volumetric_strain();
    let q = curve.deviatoric_stress_pa();
    let k = (1.0 - 2.0 * poisson) / young_pa;
    ev.iter()
        .zip(&q)
        .map(|(e, qi)| (e - ev[0]) - k * (qi - q[0]))
        .collect()
}

/// Parameters of the crack-volumetric-strain σci method.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CrackVolumetricStrain {
    /// Young's modulus E of the elastic reference \[Pa\] (take it below σci).
    pub young_modulus_pa: f64,
    /// Poisson's ratio ν of the elastic reference.
    pub poisson_ratio: f64,
    /// Tolerance on ε_v,crack (strain; default [`DEFAULT_CVS_TOLERANCE`]).
    pub tolerance: f64,
}

impl CrackVolumetricStrain {
    /// Parameters with the default tolerance `1e-5`.
    pub fn new(young_modulus_pa: f64, poisson_ratio: f64) -> Self {
        CrackVolumetricStrain {
            young_modulus_pa,
            poisson_ratio,
            tolerance: DEFAULT_CVS_TOLERANCE,
        }
    }
}

/// σci by crack volumetric strain: the first pre-peak sample from which
/// `ε_v,crack < −tolerance` holds at every sample up to the peak (a sustained dilatant
/// departure from zero; crack closure, ε_v,crack > 0, is not initiation).
///
/// The result depends on E and ν: take them from a window below σci
/// (e.g. [`elastic_moduli`] with a 5–30 % window). `Ok(None)` if ε_v,crack at the peak is
/// within the tolerance. Errors unless `E > 0`, `−1 < ν < 0.5`, `tolerance > 0` (all finite).
pub fn ci_crack_volumetric_strain(
    curve: &TestCurve,
    params: CrackVolumetricStrain,
) -> Result<Option<Threshold>> {
    let CrackVolumetricStrain {
        young_modulus_pa: e,
        poisson_ratio: nu,
        tolerance: tol,
    } = params;
    if !(e.is_finite() && e > 0.0) {
        return Err(invalid(
            "young_modulus_pa",
            e,
            "must be finite and positive",
        ));
    }
    if !(nu > -1.0 && nu < 0.5) {
        return Err(invalid("poisson_ratio", nu, "need −1 < ν < 0.5"));
    }
    if !(tol.is_finite() && tol > 0.0) {
        return Err(invalid("tolerance", tol, "must be finite and positive"));
    }
    let ipk = peak(curve).index;
    let evc = crack_volumetric_strain(curve, e, nu);
    if evc[ipk] >= -tol {
        return Ok(None);
    }
    let mut i = ipk;
    while i > 0 && evc[i - 1] < -tol {
        i -= 1;
    }
    Ok(Some(Threshold::at(
        curve,
        i,
        ThresholdMethod::CrackVolumetricStrain,
    )))
}

/// Lateral strain response ΔLSR per pre-peak sample (Nicksiar & Martin 2012):
/// `ΔLSR_i = ε_l,i − [ε_l,0 + (ε_l,pk − ε_l,0)(q_i − q_0)/(q_pk − q_0)]`, the lateral strain
/// minus the chord joining the first sample and the peak in the (q, ε_l) plane. Lateral strain
/// is contraction-positive, so a curve that bends towards expansion lies above the chord
/// (ΔLSR > 0). Length `i_pk + 1`; all zeros if `q_pk ≤ q_0`.
pub fn lateral_strain_response(curve: &TestCurve) -> Vec<f64> {
    let ipk = peak(curve).index;
    let q = curve.deviatoric_stress_pa();
    let el = curve.lateral_strain();
    let dq = q[ipk] - q[0];
    if dq <= 0.0 {
        return vec![0.0; ipk + 1];
    }
    (0..=ipk)
        .map(|i| el[i] - (el[0] + (el[ipk] - el[0]) * (q[i] - q[0]) / dq))
        .collect()
}

/// σci by the LSR method: the pre-peak sample where [`lateral_strain_response`] is largest
/// (first one on ties). `None` if that maximum does not exceed the rounding floor
/// `1e-9 · |ε_l,pk − ε_l,0|` (a straight lateral curve, or one bending the other way) or there
/// are fewer than three pre-peak samples.
pub fn ci_lateral_strain_response(curve: &TestCurve) -> Option<Threshold> {
    let d = lateral_strain_response(curve);
    if d.len() < 3 {
        return None;
    }
    let el = curve.lateral_strain();
    let floor = 1e-9 * (el[d.len() - 1] - el[0]).abs();
    let i = argmax_first(&d);
    (d[i] > floor).then(|| Threshold::at(curve, i, ThresholdMethod::LateralStrainResponse))
}

/// Secant axial stiffness per sample (Zhao Eq. 9): `ΔE_i = (σ_a,i − σ_0)/(ε_a,i − ε_0)` from
/// the first sample (σ_0, ε_0) \[Pa\]; NaN where `ε_a,i = ε_0`.
pub fn secant_stiffness(curve: &TestCurve) -> Vec<f64> {
    let s = curve.axial_stress_pa();
    let ea = curve.axial_strain();
    s.iter()
        .zip(ea)
        .map(|(si, ei)| {
            if *ei == ea[0] {
                f64::NAN
            } else {
                (si - s[0]) / (ei - ea[0])
            }
        })
        .collect()
}

/// Parameters of the secant-stiffness σci method.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SecantStiffness {
    /// Band of the initial plateau, fractions `(lo, hi)` of the peak deviatoric stress
    /// (default 0.05–0.15).
    pub reference_band: (f64, f64),
    /// Relative tolerance on the departure from the plateau (default 0.01 = 1 %).
    pub tolerance: f64,
    /// Consecutive departing samples required (default 1: the first departure).
    pub consecutive: usize,
}

impl Default for SecantStiffness {
    /// Plateau over 5–15 % of q_pk, tolerance 1 %, first departure.
    fn default() -> Self {
        SecantStiffness {
            reference_band: (0.05, 0.15),
            tolerance: DEFAULT_SECANT_TOLERANCE,
            consecutive: 1,
        }
    }
}

/// σci by the secant-stiffness criterion (Zhao et al. 2021, Eq. 9).
///
/// `ΔE_ref` = mean of [`secant_stiffness`] over the pre-peak samples with
/// `lo·q_pk ≤ q_i ≤ hi·q_pk`. σci is the first sample of the first run of `consecutive`
/// pre-peak samples above the band (`q_i > hi·q_pk`) with `|ΔE_i − ΔE_ref| > tolerance·ΔE_ref`.
/// A departure below the band cannot be detected. The detection lags the knee by the stress
/// needed to shift the (integrated) secant by the tolerance.
///
/// `Ok(None)` if no departure before the peak. Errors on `!(0 < lo < hi < 1)`, a non-positive
/// tolerance, `consecutive == 0`, a non-positive q_pk, or an empty band.
pub fn ci_secant_stiffness(
    curve: &TestCurve,
    params: SecantStiffness,
) -> Result<Option<Threshold>> {
    let (lo, hi) = params.reference_band;
    if !(lo > 0.0 && lo < hi && hi < 1.0) {
        return Err(invalid(
            "reference_band",
            format!("({lo}, {hi})"),
            "need 0 < lo < hi < 1",
        ));
    }
    if !(params.tolerance.is_finite() && params.tolerance > 0.0) {
        return Err(invalid(
            "tolerance",
            params.tolerance,
            "must be finite and positive",
        ));
    }
    if params.consecutive == 0 {
        return Err(invalid("consecutive", 0, "need at least 1"));
    }
    let ipk = peak(curve).index;
    let q = curve.deviatoric_stress_pa();
    let qpk = q[ipk];
    if qpk <= 0.0 {
        return Err(invalid(
            "curve.axial_stress_pa",
            qpk,
            "the peak deviatoric stress must be positive",
        ));
    }
    let de = secant_stiffness(curve);
    let band: Vec<f64> = (0..=ipk)
        .filter(|&i| q[i] >= lo * qpk && q[i] <= hi * qpk && de[i].is_finite())
        .map(|i| de[i])
        .collect();
    if band.is_empty() {
        return Err(invalid(
            "reference_band",
            format!("({lo}, {hi})"),
            "holds no pre-peak sample with a defined secant stiffness",
        ));
    }
    let eref = band.iter().sum::<f64>() / band.len() as f64;
    let mut run = 0;
    for i in 0..=ipk {
        if q[i] <= hi * qpk {
            continue;
        }
        if (de[i] - eref).abs() > params.tolerance * eref.abs() {
            run += 1;
            if run == params.consecutive {
                let start = i + 1 - params.consecutive;
                return Ok(Some(Threshold::at(
                    curve,
                    start,
                    ThresholdMethod::SecantStiffness,
                )));
            }
        } else {
            run = 0;
        }
    }
    Ok(None)
}

/// σcd by the volumetric-strain reversal: the pre-peak sample of maximum compaction,
/// `argmax ε_v` over `0..=i_pk` (first on ties), with `ε_v = ε_a + 2ε_l` contraction-positive.
/// `None` if that maximum is at the peak itself (no reversal before the peak).
pub fn cd_volumetric_reversal(curve: &TestCurve) -> Option<Threshold> {
    let ipk = peak(curve).index;
    let ev = curve.volumetric_strain();
    let i = argmax_first(&ev[..=ipk]);
    (i < ipk).then(|| Threshold::at(curve, i, ThresholdMethod::VolumetricReversal))
}

// ---------------------------------------------------------------------------------------------
// Stop rule, quasi-static check

/// Post-peak stop rule: `true` once some sample after the (first) maximum of `stress` is below
/// `fraction × max` (Zhao: fraction 0.8, [`DEFAULT_STOP_FRACTION`]). `false` for an empty
/// series, a non-positive peak, or no post-peak sample below the limit.
pub fn post_peak_below(stress: &[f64], fraction: f64) -> bool {
    if stress.is_empty() {
        return false;
    }
    let i = argmax_first(stress);
    let pk = stress[i];
    pk > 0.0 && stress[i + 1..].iter().any(|&s| s < fraction * pk)
}

/// Quasi-static measure of a loading run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct QuasiStatic {
    /// `max_i r_i` with `r_i = F̄_unbal,i / F̄_contact,i`.
    pub max_ratio: f64,
    /// `(1/n) Σ r_i` over the samples used.
    pub mean_ratio: f64,
    /// Sample index of the maximum ratio.
    pub max_index: usize,
    /// Samples used (those with a positive mean contact force).
    pub samples_used: usize,
    /// Limit applied.
    pub limit: f64,
    /// `max_ratio > limit`: the loading was not quasi-static somewhere.
    pub warn: bool,
}

/// Ratio `r_i = mean unbalanced force / mean contact force` per sample, its max and mean, and
/// `warn = max r > limit` (default limit [`DEFAULT_QUASI_STATIC_LIMIT`] = 1e-2). Samples with
/// zero mean contact force (no contacts) are skipped.
///
/// Errors on different lengths, no samples, negative or non-finite forces, a non-positive
/// limit, or no sample with a positive contact force.
pub fn quasi_static(
    mean_unbalanced_n: &[f64],
    mean_contact_n: &[f64],
    limit: f64,
) -> Result<QuasiStatic> {
    if mean_unbalanced_n.len() != mean_contact_n.len() {
        return Err(invalid(
            "mean_contact_n",
            format!("length {}", mean_contact_n.len()),
            format!(
                "must match mean_unbalanced_n (length {})",
                mean_unbalanced_n.len()
            ),
        ));
    }
    if !(limit.is_finite() && limit > 0.0) {
        return Err(invalid("limit", limit, "must be finite and positive"));
    }
    for (name, v) in [
        ("mean_unbalanced_n", mean_unbalanced_n),
        ("mean_contact_n", mean_contact_n),
    ] {
        if let Some(i) = v.iter().position(|x| !(x.is_finite() && *x >= 0.0)) {
            return Err(invalid(
                &format!("{name}[{i}]"),
                v[i],
                "must be finite and ≥ 0",
            ));
        }
    }
    let mut max_ratio = f64::NEG_INFINITY;
    let mut max_index = 0;
    let mut sum = 0.0;
    let mut used = 0;
    for (i, (u, c)) in mean_unbalanced_n.iter().zip(mean_contact_n).enumerate() {
        if *c > 0.0 {
            let r = u / c;
            if r > max_ratio {
                max_ratio = r;
                max_index = i;
            }
            sum += r;
            used += 1;
        }
    }
    if used == 0 {
        return Err(invalid(
            "mean_contact_n",
            format!("{} samples", mean_contact_n.len()),
            "no sample has a positive mean contact force",
        ));
    }
    Ok(QuasiStatic {
        max_ratio,
        mean_ratio: sum / used as f64,
        max_index,
        samples_used: used,
        limit,
        warn: max_ratio > limit,
    })
}

#[cfg(test)]
pub(crate) mod synthetic {
    //! Synthetic curves with known elastic constants and knees.
    use crate::curve::TestCurve;

    pub const E: f64 = 70.0e9;
    pub const NU: f64 = 0.25;
    pub const SCI: f64 = 70.0e6;
    pub const SCD: f64 = 164.0e6;
    pub const SPK: f64 = 206.8e6;
    /// Stress step of the pre-peak grid (Pa): 70, 164 and 206.8 MPa are grid points.
    pub const DS: f64 = 0.4e6;
    /// Axial compliance jump at σci (kink) and quadratic term.
    pub const A: f64 = 0.1 / E;
    pub const B: f64 = 1.0e-20;
    /// Lateral compliance jump at σci (kink).
    pub const C: f64 = 0.25 / E;

    /// Lateral quadratic term that puts the volumetric reversal at σcd:
    /// dε_v/dσ = (1−2ν)/E + (A − 2C) + 2(B − 2D)(σ − σci) = 0 at σcd.
    pub fn d() -> f64 {
        let lin = (1.0 - 2.0 * NU) / E + A - 2.0 * C;
        (B + lin / (2.0 * (SCD - SCI))) / 2.0
    }

    /// ε_a(σ) and ε_l(σ) of the pre-peak branch (σ = deviatoric stress).
    pub fn strains(s: f64) -> (f64, f64) {
        let x = (s - SCI).max(0.0);
        (s / E + A * x + B * x * x, -NU * s / E - C * x - d() * x * x)
    }

    /// UCS-like curve (shifted by σ3 for a triaxial): linear elastic (E, ν) up to σci = 70 MPa,
    /// kinked above, volumetric reversal at 164 MPa, peak 206.8 MPa at sample 517, then ten
    /// post-peak samples down to 0.75 σpk. Cracks: one isolated break from 30 MPa, then three
    /// per sample from 70.4 MPa (sample 176), twenty per post-peak sample.
    pub fn knee_curve(sigma3: f64) -> TestCurve {
        let npk = (SPK / DS).round() as usize; // 517
        let (mut ea, mut el, mut s, mut c) = (vec![], vec![], vec![], vec![]);
        for k in 0..=npk {
            let sig = k as f64 * DS;
            let (a, l) = strains(sig);
            ea.push(a);
            el.push(l);
            s.push(sigma3 + sig);
            c.push(match k {
                0..75 => 0,
                75..=175 => 1,
                _ => 1 + 3 * (k as u64 - 175),
            });
        }
        let (apk, lpk, cpk) = (ea[npk], el[npk], c[npk]);
        for m in 1..=10u64 {
            ea.push(apk + m as f64 * 1e-5);
            el.push(lpk - m as f64 * 2e-5);
            s.push(sigma3 + SPK * (1.0 - 0.025 * m as f64));
            c.push(cpk + 20 * m);
        }
        TestCurve::new(ea, el, s, sigma3, c).unwrap()
    }

    /// Linear elastic curve σ1 = σ3 + E ε_a, ε_l = −ν ε_a up to q = 200 MPa, then a drop.
    pub fn linear_curve(sigma3: f64) -> TestCurve {
        let (mut ea, mut el, mut s) = (vec![], vec![], vec![]);
        for k in 0..=400 {
            let q = k as f64 * 0.5e6;
            ea.push(q / E);
            el.push(-NU * q / E);
            s.push(sigma3 + q);
        }
        for m in 1..=5 {
            ea.push(200.0e6 / E + m as f64 * 1e-5);
            el.push(-NU * 200.0e6 / E - m as f64 * 1e-5);
            s.push(sigma3 + 200.0e6 * (1.0 - 0.05 * m as f64));
        }
        let n = ea.len();
        TestCurve::new(ea, el, s, sigma3, vec![0; n]).unwrap()
    }
}

#[cfg(test)]
mod tests {
    use super::synthetic::*;
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    #[test]
    fn synthetic_curve_is_built_as_stated() {
        // guard the fixture itself: reversal slope zero at σcd, LSR chord condition
        let (a0, l0) = strains(SCD - 1e3);
        let (a1, l1) = strains(SCD + 1e3);
        let dv = ((a1 + 2.0 * l1) - (a0 + 2.0 * l0)) / 2e3;
        assert!(dv.abs() < 1e-20, "{dv}");
        let c = knee_curve(0.0);
        assert_eq!(peak(&c).index, 517);
        assert_eq!(c.axial_stress_pa()[175], SCI);
        assert_eq!(c.axial_stress_pa()[410], SCD);
    }

    #[test]
    fn peak_reports_sigma1_and_deviatoric() {
        let c = knee_curve(20e6);
        let p = peak(&c);
        assert_eq!(p.index, 517);
        assert!(rel(p.sigma1_pa, 226.8e6) < 1e-12);
        assert!(rel(p.deviatoric_pa, SPK) < 1e-12);
        assert_eq!(p.axial_strain, c.axial_strain()[517]);
    }

    #[test]
    fn moduli_of_linear_elastic_ucs_curve() {
        let c = linear_curve(0.0);
        let m = elastic_moduli(&c, StressBasis::Axial, ModulusWindow::default()).unwrap();
        assert!(rel(m.tangent_modulus_pa, E) < 1e-9, "{m:?}");
        assert!(rel(m.secant_modulus_pa, E) < 1e-9, "{m:?}");
        assert!(rel(m.poisson_ratio, NU) < 1e-9, "{m:?}");
        assert_eq!(m.window_points, 81); // 80..=120 MPa in 0.5 MPa steps
    }

    #[test]
    fn moduli_of_linear_elastic_triaxial_curve_both_bases() {
        let c = linear_curve(20e6);
        for basis in [StressBasis::Deviatoric, StressBasis::Axial] {
            let m = elastic_moduli(&c, basis, ModulusWindow::default()).unwrap();
            assert!(rel(m.tangent_modulus_pa, E) < 1e-9, "{basis:?} {m:?}");
            assert!(rel(m.secant_modulus_pa, E) < 1e-9, "{basis:?} {m:?}");
            assert!(rel(m.poisson_ratio, NU) < 1e-9, "{basis:?} {m:?}");
        }
        // the window sits at different stresses: 80–120 MPa of q vs 88–132 MPa of σ1
        let d = elastic_moduli(&c, StressBasis::Deviatoric, ModulusWindow::default()).unwrap();
        let a = elastic_moduli(&c, StressBasis::Axial, ModulusWindow::default()).unwrap();
        assert_eq!(d.window_points, 81);
        assert_eq!(a.window_points, 89);
    }

    #[test]
    fn secant_interpolates_between_samples() {
        // a coarse bilinear curve: the 50 % level (50 MPa) falls between samples
        let c = TestCurve::new(
            vec![0.0, 0.5e-3, 1.0e-3, 2.0e-3],
            vec![0.0, -0.1e-3, -0.2e-3, -0.5e-3],
            vec![0.0, 40e6, 80e6, 100e6],
            0.0,
            vec![0; 4],
        )
        .unwrap();
        let w = ModulusWindow {
            lower_fraction: 0.3,
            upper_fraction: 0.9,
            secant_fraction: 0.5,
        };
        let m = elastic_moduli(&c, StressBasis::Axial, w).unwrap();
        // ε(50 MPa) = 0.5e-3 + (10/40)·0.5e-3 = 0.625e-3 → E_s = 80 GPa
        assert!(rel(m.secant_modulus_pa, 80e9) < 1e-12, "{m:?}");
        assert!(rel(m.tangent_modulus_pa, 80e9) < 1e-12, "{m:?}");
        assert!(rel(m.poisson_ratio, 0.2) < 1e-12, "{m:?}");
    }

    #[test]
    fn moduli_below_the_knee_recover_e_and_nu_but_not_above() {
        let c = knee_curve(0.0);
        let low = ModulusWindow {
            lower_fraction: 0.05,
            upper_fraction: 0.3,
            secant_fraction: 0.3,
        };
        let m = elastic_moduli(&c, StressBasis::Axial, low).unwrap();
        assert!(rel(m.tangent_modulus_pa, E) < 1e-9, "{m:?}");
        assert!(rel(m.secant_modulus_pa, E) < 1e-9, "{m:?}");
        assert!(rel(m.poisson_ratio, NU) < 1e-9, "{m:?}");
        let m = elastic_moduli(&c, StressBasis::Axial, ModulusWindow::default()).unwrap();
        assert!(m.tangent_modulus_pa < 0.95 * E, "{m:?}");
    }

    #[test]
    fn moduli_errors_name_the_input() {
        let c = linear_curve(0.0);
        let bad = ModulusWindow {
            lower_fraction: 0.6,
            upper_fraction: 0.4,
            secant_fraction: 0.5,
        };
        let e = elastic_moduli(&c, StressBasis::Axial, bad).unwrap_err();
        assert!(e.to_string().contains("lower_fraction"), "{e}");
        let narrow = ModulusWindow {
            lower_fraction: 0.5001,
            upper_fraction: 0.5002,
            secant_fraction: 0.5,
        };
        let e = elastic_moduli(&c, StressBasis::Axial, narrow).unwrap_err();
        assert!(e.to_string().contains("window"), "{e}");
    }

    #[test]
    fn sustained_cracking_finds_onset_and_ignores_isolated_break() {
        let c = knee_curve(0.0);
        let t = ci_sustained_cracking(&c, SustainedCracking::default())
            .unwrap()
            .unwrap();
        assert_eq!(t.method, ThresholdMethod::SustainedCracking);
        // first sustained crack appears at sample 176 = 70.4 MPa (one sample above the knee)
        assert_eq!(t.index, 176);
        assert!((t.stress_pa - SCI) <= DS && t.stress_pa > SCI, "{t:?}");
        // with N = 1 and a tiny window the isolated break at 30 MPa is still not "sustained"
        // because the windows after it see no new crack
        let p = SustainedCracking {
            increment: CrackIncrement::Count(1),
            window: StrainWindow::Absolute(1e-6),
        };
        let t = ci_sustained_cracking(&c, p).unwrap().unwrap();
        assert_eq!(t.index, 176);
        // a demand no window meets gives None
        let p = SustainedCracking {
            increment: CrackIncrement::Count(10_000),
            window: StrainWindow::FractionOfPeakStrain(0.05),
        };
        assert_eq!(ci_sustained_cracking(&c, p).unwrap(), None);
        // no cracks at all gives None; bad parameters error
        assert_eq!(
            ci_sustained_cracking(&linear_curve(0.0), SustainedCracking::default()).unwrap(),
            None
        );
        let p = SustainedCracking {
            increment: CrackIncrement::Count(0),
            ..Default::default()
        };
        assert!(ci_sustained_cracking(&c, p).is_err());
    }

    #[test]
    fn crack_volumetric_strain_matches_its_formula_and_finds_knee() {
        let c = knee_curve(0.0);
        let evc = crack_volumetric_strain(&c, E, NU);
        // exactly zero (to rounding) on the elastic branch
        assert!(evc[..=175].iter().all(|x| x.abs() < 1e-15));
        // above: (A − 2C)x + (B − 2D)x²
        let x = 100e6 - SCI;
        let expect = (A - 2.0 * C) * x + (B - 2.0 * d()) * x * x;
        assert!(rel(evc[250], expect) < 1e-9, "{} vs {expect}", evc[250]);
        // detection: first grid point where −ε_v,crack > tol
        let tol = DEFAULT_CVS_TOLERANCE;
        let (qa, qb) = (-(B - 2.0 * d()), -(A - 2.0 * C));
        let xstar = (-qb + (qb * qb + 4.0 * qa * tol).sqrt()) / (2.0 * qa);
        let t = ci_crack_volumetric_strain(&c, CrackVolumetricStrain::new(E, NU))
            .unwrap()
            .unwrap();
        assert_eq!(t.method, ThresholdMethod::CrackVolumetricStrain);
        assert!(
            t.stress_pa >= SCI + xstar && t.stress_pa < SCI + xstar + DS,
            "{t:?} {xstar}"
        );
        // a tight tolerance puts it on the first sample past the knee
        let p = CrackVolumetricStrain {
            tolerance: 1e-12,
            ..CrackVolumetricStrain::new(E, NU)
        };
        let t = ci_crack_volumetric_strain(&c, p).unwrap().unwrap();
        assert_eq!(t.index, 176);
        // a linear curve has no crack volumetric strain
        let p = CrackVolumetricStrain::new(E, NU);
        assert_eq!(
            ci_crack_volumetric_strain(&linear_curve(0.0), p).unwrap(),
            None
        );
        assert!(ci_crack_volumetric_strain(&c, CrackVolumetricStrain::new(E, 0.5)).is_err());
    }

    #[test]
    fn lsr_finds_the_kink_exactly_also_under_confinement() {
        for s3 in [0.0, 20e6] {
            let c = knee_curve(s3);
            let t = ci_lateral_strain_response(&c).unwrap();
            assert_eq!(t.method, ThresholdMethod::LateralStrainResponse);
            assert_eq!(t.index, 175, "σ3 = {s3}");
            assert!(rel(t.stress_pa, SCI + s3) < 1e-12);
            assert!(rel(t.deviatoric_pa, SCI) < 1e-12);
        }
        // ΔLSR at the kink = ε_l(σci) − chord(σci)
        let c = knee_curve(0.0);
        let d = lateral_strain_response(&c);
        let (_, lpk) = strains(SPK);
        let expect = -NU * SCI / E - lpk * SCI / SPK;
        assert!(rel(d[175], expect) < 1e-9);
        assert_eq!(ci_lateral_strain_response(&linear_curve(0.0)), None);
    }

    #[test]
    fn secant_stiffness_is_eq9_and_detects_departure_with_predicted_lag() {
        let c = knee_curve(0.0);
        let de = secant_stiffness(&c);
        assert!(de[0].is_nan());
        assert!(rel(de[100], E) < 1e-12);
        let (a, _) = strains(150e6);
        assert!(rel(de[375], 150e6 / a) < 1e-12);
        for tol in [DEFAULT_SECANT_TOLERANCE, 0.002] {
            let p = SecantStiffness {
                tolerance: tol,
                ..Default::default()
            };
            let t = ci_secant_stiffness(&c, p).unwrap().unwrap();
            assert_eq!(t.method, ThresholdMethod::SecantStiffness);
            // 1 − ΔE/E = tol with E·ε_a = σ + E(A x + B x²), σ = σci + x:
            // E B (1−tol) x² + (E A (1−tol) − tol) x − tol σci = 0
            let (qa, qb, qc) = (E * B * (1.0 - tol), E * A * (1.0 - tol) - tol, -tol * SCI);
            let x = (-qb + (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
            assert!(
                t.stress_pa >= SCI + x && t.stress_pa < SCI + x + DS,
                "tol {tol}: {t:?}, predicted {}",
                SCI + x
            );
        }
        // 0.2 % tolerance stays within 2 MPa of the knee
        let p = SecantStiffness {
            tolerance: 0.002,
            ..Default::default()
        };
        let t = ci_secant_stiffness(&c, p).unwrap().unwrap();
        assert!(t.stress_pa - SCI < 2e6, "{t:?}");
        assert_eq!(
            ci_secant_stiffness(&linear_curve(0.0), SecantStiffness::default()).unwrap(),
            None
        );
        let p = SecantStiffness {
            consecutive: 0,
            ..Default::default()
        };
        assert!(ci_secant_stiffness(&c, p).is_err());
    }

    #[test]
    fn secant_consecutive_skips_a_single_spike() {
        let mut data: crate::curve::TestCurveData = linear_curve(0.0).into();
        // one noisy sample at 100 MPa (index 200) with 5 % extra strain
        data.axial_strain[200] *= 1.05;
        let c = TestCurve::try_from(data).unwrap();
        let t = ci_secant_stiffness(&c, SecantStiffness::default())
            .unwrap()
            .unwrap();
        assert_eq!(t.index, 200);
        let p = SecantStiffness {
            consecutive: 2,
            ..Default::default()
        };
        assert_eq!(ci_secant_stiffness(&c, p).unwrap(), None);
    }

    #[test]
    fn volumetric_reversal_is_at_sigma_cd() {
        for s3 in [0.0, 20e6] {
            let t = cd_volumetric_reversal(&knee_curve(s3)).unwrap();
            assert_eq!(t.method, ThresholdMethod::VolumetricReversal);
            assert_eq!(t.index, 410);
            assert!(rel(t.deviatoric_pa, SCD) < 1e-12);
            assert!(rel(t.stress_pa, SCD + s3) < 1e-12);
        }
        // no reversal before the peak in a linear elastic curve (ν < 0.5 compacts throughout)
        assert_eq!(cd_volumetric_reversal(&linear_curve(0.0)), None);
    }

    #[test]
    fn all_ci_methods_bracket_the_knee() {
        let c = knee_curve(0.0);
        let found = [
            ci_sustained_cracking(&c, SustainedCracking::default()).unwrap(),
            ci_crack_volumetric_strain(&c, CrackVolumetricStrain::new(E, NU)).unwrap(),
            ci_lateral_strain_response(&c),
            ci_secant_stiffness(&c, SecantStiffness::default()).unwrap(),
        ];
        for t in found {
            let t = t.unwrap();
            // stated tolerance: at or above the knee, within 8 MPa (secant lag at 1 % ≈ 7.4 MPa)
            assert!(t.stress_pa >= SCI && t.stress_pa - SCI <= 8e6, "{t:?}");
        }
    }

    #[test]
    fn stop_rule() {
        let s = [0.0, 50.0, 100.0, 90.0, 81.0];
        assert!(!post_peak_below(&s, DEFAULT_STOP_FRACTION));
        let s = [0.0, 50.0, 100.0, 90.0, 79.9];
        assert!(post_peak_below(&s, DEFAULT_STOP_FRACTION));
        // pre-peak values below the limit do not count
        assert!(!post_peak_below(&[0.0, 10.0, 100.0], 0.8));
        assert!(!post_peak_below(&[], 0.8));
        assert!(!post_peak_below(&[0.0, 0.0], 0.8));
        assert!(post_peak_below(&[0.0, 100.0, 49.0], 0.5));
    }

    #[test]
    fn quasi_static_ratios() {
        let u = [0.0, 1.0, 4.0, 2.0];
        let c = [0.0, 100.0, 200.0, 400.0];
        let q = quasi_static(&u, &c, DEFAULT_QUASI_STATIC_LIMIT).unwrap();
        assert_eq!(q.samples_used, 3);
        assert!((q.max_ratio - 0.02).abs() < 1e-15);
        assert_eq!(q.max_index, 2);
        assert!((q.mean_ratio - (0.01 + 0.02 + 0.005) / 3.0).abs() < 1e-15);
        assert!(q.warn);
        assert!(!quasi_static(&u, &c, 0.05).unwrap().warn);
        assert!(quasi_static(&u, &c[..3], 0.01).is_err());
        assert!(quasi_static(&[1.0], &[0.0], 0.01).is_err());
        let e = quasi_static(&[-1.0], &[1.0], 0.01).unwrap_err();
        assert!(e.to_string().contains("mean_unbalanced_n[0]"), "{e}");
    }
}
