//! Strength envelopes: the Hoek-Brown criterion for intact rock (Zhao Eq. 10) and its
//! least-squares fits, the linear σci law (Zhao Eq. 11/13), and the HB tensile strength.
//!
//! Stresses are compression-positive, in Pa; a point is `(σ3, σ1)`.
//!
//! # Identifiability
//!
//! `σ1 = σ3 + σc (m σ3/σc + s)^0.5 = σ3 + √(A σ3 + B)` with `A = m σc`, `B = s σc²`. The data
//! determine only A and B, so every fit here is a two-parameter fit in (A, B):
//! - **s fixed** (s = 1 for intact rock): `σc = √(B/s)`, `m = A/σc`;
//! - **s free**: σc must come from elsewhere, either given (e.g. the peak UCS, as Zhao's σcd
//!   envelope 206 MPa / 16 / 0.6 uses the σpk value of σc) or the mean σ1 of the σ3 = 0 points;
//!   then `m = A/σc`, `s = B/σc²`. σc, m and s cannot all be fitted from (σ3, σ1) points.
//!
//! The start is the linearisation `y = (σ1 − σ3)² = A σ3 + B` (ordinary least squares, see
//! docs/validation.md §5); optionally Gauss-Newton then minimises the original residuals
//! `Σ [σ1,i − σ3,i − √(A σ3,i + B)]²`, which weights points differently (the two do not agree on
//! noisy data).

use crate::analysis::ls_slope;
use crate::curve::invalid;
use gtm_core::Result;
use serde::{Deserialize, Serialize};

/// A Hoek-Brown envelope for intact rock (exponent a = 0.5).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HoekBrown {
    /// Uniaxial compressive strength parameter σc \[Pa\].
    pub sigma_c_pa: f64,
    /// Material constant m.
    pub m: f64,
    /// Constant s (1 for intact rock).
    pub s: f64,
}

impl HoekBrown {
    /// `σ1 = σ3 + σc (m σ3/σc + s)^0.5` (Zhao Eq. 10) \[Pa\]; `None` where `m σ3/σc + s < 0`
    /// (σ3 beyond the tensile limit, no real root).
    pub fn sigma1_pa(&self, sigma3_pa: f64) -> Option<f64> {
        let u = self.m * sigma3_pa / self.sigma_c_pa + self.s;
        (u >= 0.0).then(|| sigma3_pa + self.sigma_c_pa * u.sqrt())
    }

    /// Uniaxial tensile strength of the envelope, [`tensile_strength_from_hb`] (negative:
    /// tension in the compression-positive convention) \[Pa\].
    pub fn tensile_strength_pa(&self) -> f64 {
        tensile_strength_from_hb(self.sigma_c_pa, self.m, self.s)
    }
}

/// Uniaxial tensile strength implied by a Hoek-Brown envelope (σ1 = 0):
/// `σt = (σc/2)(m − √(m² + 4s))`, negative in the compression-positive convention
/// (Martin's 210 MPa, 28.9, 1 → −7.26 MPa). Same unit as σc.
pub fn tensile_strength_from_hb(sigma_c: f64, m: f64, s: f64) -> f64 {
    0.5 * sigma_c * (m - (m * m + 4.0 * s).sqrt())
}

/// Which Hoek-Brown parameters are fitted (see the module docs on identifiability).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum HbFitMode {
    /// s fixed at the given value (1 for intact rock); σc and m fitted. Needs ≥ 2 points.
    FixedS(f64),
    /// s free with σc given \[Pa\]; m and s fitted. Needs ≥ 3 points.
    FreeSWithSigmaC(f64),
    /// s free with σc = mean σ1 of the points at σ3 = 0; m and s fitted. Needs ≥ 3 points,
    /// at least one of them at σ3 = 0.
    FreeSWithUcsMean,
}

/// How the final parameters were obtained.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum HbFitMethod {
    /// Linear least squares on `(σ1 − σ3)² = A σ3 + B`.
    Linearised,
    /// Gauss-Newton on the σ1 residuals, started from the linearised fit.
    GaussNewton,
}

/// Something non-physical or doubtful about a fit, reported rather than hidden.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum HbWarning {
    /// m < 0 (the envelope's slope falls with σ3).
    NegativeM(f64),
    /// s < 0 (the envelope has no real value at σ3 = 0).
    NegativeS(f64),
    /// s > 1 (stronger than intact rock by definition).
    SAboveOne(f64),
    /// `A σ3 + B < 0` at this σ3 \[Pa\]: no real σ1; the prediction was taken as σ3.
    EnvelopeUndefined(f64),
    /// Gauss-Newton left the envelope's domain or did not converge; the linearised fit is kept.
    RefinementFailed,
}

/// Result of a Hoek-Brown fit.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct HoekBrownFit {
    /// Fitted envelope.
    pub envelope: HoekBrown,
    /// The linearised fit (the Gauss-Newton start; equal to `envelope` without refinement).
    pub linearised: HoekBrown,
    /// Mode used.
    pub mode: HbFitMode,
    /// Method of `envelope`.
    pub method: HbFitMethod,
    /// `R² = 1 − Σ(σ1,i − σ̂1,i)² / Σ(σ1,i − σ̄1)²` of the σ1 predictions
    /// (NaN if all σ1 are equal).
    pub r_squared: f64,
    /// `RMS = √(Σ(σ1,i − σ̂1,i)²/n)` \[Pa\].
    pub rms_error_pa: f64,
    /// Number of points.
    pub n_points: usize,
    /// Gauss-Newton iterations taken (0 without refinement).
    pub iterations: usize,
    /// Non-physical parameters and other doubts.
    pub warnings: Vec<HbWarning>,
}

fn check_points(points: &[(f64, f64)], need: usize, what: &str) -> Result<()> {
    if points.len() < need {
        return Err(invalid(
            "points",
            format!("{} point(s)", points.len()),
            format!("{what} needs at least {need} (σ3, σ1) points"),
        ));
    }
    for (i, &(s3, s1)) in points.iter().enumerate() {
        if !(s3.is_finite() && s1.is_finite()) {
            return Err(invalid(
                &format!("points[{i}]"),
                format!("({s3}, {s1})"),
                "must be finite",
            ));
        }
        if s1 < s3 {
            return Err(invalid(
                &format!("points[{i}]"),
                format!("({s3}, {s1})"),
                "σ1 must be ≥ σ3 (compression-positive, σ1 major)",
            ));
        }
    }
    let x0 = points[0].0;
    if points.iter().all(|p| p.0 == x0) {
        return Err(invalid(
            "points",
            format!("all σ3 = {x0}"),
            "need at least two distinct confining stresses",
        ));
    }
    Ok(())
}

/// Prediction `σ3 + √(A σ3 + B)` in normalised units; `None` outside the domain.
fn predict(a: f64, b: f64, x: f64) -> Option<f64> {
    let u = a * x + b;
    (u >= 0.0).then(|| x + u.sqrt())
}

fn ssr(a: f64, b: f64, pts: &[(f64, f64)]) -> Option<f64> {
    pts.iter()
        .map(|&(x, y)| predict(a, b, x).map(|f| (y - f) * (y - f)))
        .sum()
}

/// Gauss-Newton with step halving on (A, B), normalised units. Returns (A, B, iterations) or
/// `None` if it leaves the domain (A σ3 + B must stay > 0 at every point).
fn gauss_newton(a0: f64, b0: f64, pts: &[(f64, f64)]) -> Option<(f64, f64, usize)> {
    let (mut a, mut b) = (a0, b0);
    if pts.iter().any(|&(x, _)| a * x + b <= 0.0) {
        return None;
    }
    let mut cur = ssr(a, b, pts)?;
    for it in 1..=100 {
        let (mut jaa, mut jab, mut jbb, mut ga, mut gb) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for &(x, y) in pts {
            let g = (a * x + b).sqrt();
            let r = y - x - g;
            let (da, db) = (x / (2.0 * g), 1.0 / (2.0 * g));
            jaa += da * da;
            jab += da * db;
            jbb += db * db;
            ga += da * r;
            gb += db * r;
        }
        let det = jaa * jbb - jab * jab;
        if !(det.is_finite() && det > 0.0) {
            return None;
        }
        let sa = (jbb * ga - jab * gb) / det;
        let sb = (jaa * gb - jab * ga) / det;
        let mut t = 1.0;
        let mut accepted = false;
        for _ in 0..40 {
            let (na, nb) = (a + t * sa, b + t * sb);
            if pts.iter().all(|&(x, _)| na * x + nb > 0.0) {
                if let Some(n) = ssr(na, nb, pts) {
                    if n <= cur {
                        let small = (t * sa).abs() <= 1e-14 * a.abs().max(1e-300)
                            && (t * sb).abs() <= 1e-14 * b.abs().max(1e-300);
                        a = na;
                        b = nb;
                        cur = n;
                        accepted = true;
                        if small {
                            return Some((a, b, it));
                        }
                        break;
                    }
                }
            }
            t *= 0.5;
        }
        if !accepted {
            // no descent along the GN direction: at the minimum to rounding
            return Some((a, b, it));
        }
    }
    Some((a, b, 100))
}

/// Least-squares Hoek-Brown fit to `(σ3, σ1)` points \[Pa\].
///
/// Linearised start: OLS of `y = (σ1 − σ3)²` on `x = σ3` gives `A = Σ(x−x̄)(y−ȳ)/Σ(x−x̄)²`,
/// `B = ȳ − A x̄`; the mode splits (A, B) into (σc, m, s) as in the module docs. With `refine`,
/// Gauss-Newton then minimises `Σ[σ1 − σ3 − √(Aσ3 + B)]²` over (A, B). R² and RMS are of the
/// σ1 predictions of the final envelope.
///
/// Errors (naming the input) on too few points (2 for s fixed, 3 for s free), non-finite
/// points, σ1 < σ3, a single σ3 value, a non-positive fixed s or given σc, no σ3 = 0 point for
/// [`HbFitMode::FreeSWithUcsMean`], or `B ≤ 0` with s fixed (no real σc). Negative m or s and
/// s > 1 are returned with a warning.
pub fn fit_hoek_brown(
    points: &[(f64, f64)],
    mode: HbFitMode,
    refine: bool,
) -> Result<HoekBrownFit> {
    let need = match mode {
        HbFitMode::FixedS(_) => 2,
        _ => 3,
    };
    check_points(points, need, "a Hoek-Brown fit in this mode")?;
    let sigma_c_given = match mode {
        HbFitMode::FixedS(s) => {
            if !(s.is_finite() && s > 0.0) {
                return Err(invalid(
                    "mode.s",
                    s,
                    "the fixed s must be finite and positive",
                ));
            }
            None
        }
        HbFitMode::FreeSWithSigmaC(sc) => {
            if !(sc.is_finite() && sc > 0.0) {
                return Err(invalid("mode.sigma_c", sc, "must be finite and positive"));
            }
            Some(sc)
        }
        HbFitMode::FreeSWithUcsMean => {
            let u: Vec<f64> = points.iter().filter(|p| p.0 == 0.0).map(|p| p.1).collect();
            if u.is_empty() {
                return Err(invalid(
                    "points",
                    "no σ3 = 0 point",
                    "FreeSWithUcsMean takes σc from the uniaxial (σ3 = 0) points",
                ));
            }
            Some(u.iter().sum::<f64>() / u.len() as f64)
        }
    };
    // normalise by the largest σ1 so that A, B and the Jacobian are O(1)
    let scale = points.iter().map(|p| p.1.abs()).fold(0.0, f64::max);
    let scale = if scale > 0.0 { scale } else { 1.0 };
    let pts: Vec<(f64, f64)> = points
        .iter()
        .map(|&(x, y)| (x / scale, y / scale))
        .collect();
    let x: Vec<f64> = pts.iter().map(|p| p.0).collect();
    let y: Vec<f64> = pts.iter().map(|p| (p.1 - p.0) * (p.1 - p.0)).collect();
    let a_lin = ls_slope(&x, &y).expect("checked: two distinct σ3");
    let n = pts.len() as f64;
    let b_lin = y.iter().sum::<f64>() / n - a_lin * x.iter().sum::<f64>() / n;

    let split = |a: f64, b: f64| -> Result<HoekBrown> {
        let (aa, bb) = (a * scale, b * scale * scale);
        match (mode, sigma_c_given) {
            (HbFitMode::FixedS(s), _) => {
                if bb <= 0.0 {
                    return Err(invalid(
                        "points",
                        format!("intercept B = s σc² = {bb:.6e} Pa²"),
                        "the fitted intercept is not positive: no real σc with s fixed",
                    ));
                }
                let sc = (bb / s).sqrt();
                Ok(HoekBrown {
                    sigma_c_pa: sc,
                    m: aa / sc,
                    s,
                })
            }
            (_, Some(sc)) => Ok(HoekBrown {
                sigma_c_pa: sc,
                m: aa / sc,
                s: bb / (sc * sc),
            }),
            (_, None) => unreachable!("σc is set for the s-free modes"),
        }
    };
    let linearised = split(a_lin, b_lin)?;
    let mut warnings = Vec::new();
    let (mut a, mut b, mut method, mut iterations) = (a_lin, b_lin, HbFitMethod::Linearised, 0);
    if refine {
        match gauss_newton(a_lin, b_lin, &pts) {
            Some((ga, gb, it)) => {
                a = ga;
                b = gb;
                method = HbFitMethod::GaussNewton;
                iterations = it;
            }
            None => warnings.push(HbWarning::RefinementFailed),
        }
    }
    let envelope = match split(a, b) {
        Ok(e) => e,
        Err(_) => {
            // GN drove B non-positive with s fixed: keep the linearised fit
            warnings.push(HbWarning::RefinementFailed);
            a = a_lin;
            b = b_lin;
            method = HbFitMethod::Linearised;
            iterations = 0;
            linearised
        }
    };
    if envelope.m < 0.0 {
        warnings.push(HbWarning::NegativeM(envelope.m));
    }
    if envelope.s < 0.0 {
        warnings.push(HbWarning::NegativeS(envelope.s));
    }
    if envelope.s > 1.0 {
        warnings.push(HbWarning::SAboveOne(envelope.s));
    }
    let mut ss_res = 0.0;
    for &(x, y) in points {
        let f = match predict(a * scale, b * scale * scale, x) {
            Some(f) => f,
            None => {
                warnings.push(HbWarning::EnvelopeUndefined(x));
                x
            }
        };
        ss_res += (y - f) * (y - f);
    }
    let (r_squared, rms_error_pa) = goodness(points, ss_res);
    Ok(HoekBrownFit {
        envelope,
        linearised,
        mode,
        method,
        r_squared,
        rms_error_pa,
        n_points: points.len(),
        iterations,
        warnings,
    })
}

/// `(R², RMS)` from the residual sum of squares of the y values of `points`.
fn goodness(points: &[(f64, f64)], ss_res: f64) -> (f64, f64) {
    let n = points.len() as f64;
    let ym = points.iter().map(|p| p.1).sum::<f64>() / n;
    let ss_tot: f64 = points.iter().map(|p| (p.1 - ym) * (p.1 - ym)).sum();
    let r2 = if ss_tot > 0.0 {
        1.0 - ss_res / ss_tot
    } else {
        f64::NAN
    };
    (r2, (ss_res / n).sqrt())
}

/// A straight line `σ = a + b σ3`, e.g. Zhao's σci law (Eq. 11: 71.1 MPa + 1.1 σ3; Eq. 13:
/// 0.34 σc + 1.1 σ3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LinearFit {
    /// Intercept a \[Pa\].
    pub intercept_pa: f64,
    /// Slope b (dimensionless).
    pub slope: f64,
    /// `R² = 1 − Σ(σ_i − σ̂_i)²/Σ(σ_i − σ̄)²` (NaN if all σ are equal).
    pub r_squared: f64,
    /// `RMS = √(Σ(σ_i − σ̂_i)²/n)` \[Pa\].
    pub rms_error_pa: f64,
    /// Number of points.
    pub n_points: usize,
}

impl LinearFit {
    /// `a + b σ3` \[Pa\].
    pub fn predict_pa(&self, sigma3_pa: f64) -> f64 {
        self.intercept_pa + self.slope * sigma3_pa
    }
}

/// Ordinary least-squares line `σ = a + b σ3` through `(σ3, σ)` points \[Pa\]:
/// `b = Σ(x−x̄)(y−ȳ)/Σ(x−x̄)²`, `a = ȳ − b x̄`. Errors on fewer than 2 points, non-finite
/// values, or a single σ3 value.
pub fn fit_linear_threshold(points: &[(f64, f64)]) -> Result<LinearFit> {
    if points.len() < 2 {
        return Err(invalid(
            "points",
            format!("{} point(s)", points.len()),
            "a linear fit needs at least 2 (σ3, σ) points",
        ));
    }
    if let Some(i) = points
        .iter()
        .position(|p| !(p.0.is_finite() && p.1.is_finite()))
    {
        return Err(invalid(
            &format!("points[{i}]"),
            format!("({}, {})", points[i].0, points[i].1),
            "must be finite",
        ));
    }
    let x: Vec<f64> = points.iter().map(|p| p.0).collect();
    let y: Vec<f64> = points.iter().map(|p| p.1).collect();
    let Some(b) = ls_slope(&x, &y) else {
        return Err(invalid(
            "points",
            format!("all σ3 = {}", x[0]),
            "need at least two distinct confining stresses",
        ));
    };
    let n = x.len() as f64;
    let a = y.iter().sum::<f64>() / n - b * x.iter().sum::<f64>() / n;
    let ss_res: f64 = points
        .iter()
        .map(|&(xi, yi)| (yi - a - b * xi) * (yi - a - b * xi))
        .sum();
    let (r_squared, rms_error_pa) = goodness(points, ss_res);
    Ok(LinearFit {
        intercept_pa: a,
        slope: b,
        r_squared,
        rms_error_pa,
        n_points: points.len(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const MPA: f64 = 1e6;
    const S3: [f64; 6] = [0.0, 5.0, 10.0, 20.0, 40.0, 60.0];

    fn rel(a: f64, b: f64) -> f64 {
        ((a - b) / b).abs()
    }

    fn points(hb: HoekBrown) -> Vec<(f64, f64)> {
        S3.iter()
            .map(|&s| (s * MPA, hb.sigma1_pa(s * MPA).unwrap()))
            .collect()
    }

    const PEAK: HoekBrown = HoekBrown {
        sigma_c_pa: 206.0 * MPA,
        m: 29.0,
        s: 1.0,
    };
    const DAMAGE: HoekBrown = HoekBrown {
        sigma_c_pa: 206.0 * MPA,
        m: 16.0,
        s: 0.6,
    };
    const MARTIN: HoekBrown = HoekBrown {
        sigma_c_pa: 210.0 * MPA,
        m: 28.9,
        s: 1.0,
    };

    #[test]
    fn envelope_matches_validation_table() {
        // docs/validation.md §1.7 derived table (0.1 MPa rounding)
        let rows = [
            (MARTIN, [210.0, 277.8, 333.7, 426.8, 575.6, 698.9]),
            (PEAK, [206.0, 273.9, 329.6, 422.4, 570.5, 693.1]),
            (DAMAGE, [159.6, 209.8, 251.7, 322.3, 436.6, 532.5]),
        ];
        for (hb, want) in rows {
            for (s3, w) in S3.iter().zip(want) {
                let s1 = hb.sigma1_pa(s3 * MPA).unwrap() / MPA;
                assert!((s1 - w).abs() < 0.051, "{hb:?} σ3 {s3}: {s1} vs {w}");
            }
        }
        assert_eq!(MARTIN.sigma1_pa(-100.0 * MPA), None);
    }

    #[test]
    fn tensile_strength_martin() {
        let t = tensile_strength_from_hb(210.0, 28.9, 1.0);
        assert!((t - (-7.26)).abs() < 0.005, "{t}");
        // σt is the root of the envelope: σ1(σt) = 0
        let st = MARTIN.tensile_strength_pa();
        let s1 = MARTIN.sigma1_pa(st).unwrap();
        assert!(s1.abs() < 1e-3, "{st} → {s1}"); // 1e-10 of σt: rounding only
        assert!(rel(st, -7.26 * MPA) < 1e-3);
    }

    #[test]
    fn fixed_s_fit_recovers_peak_envelope_exactly() {
        for refine in [false, true] {
            let f = fit_hoek_brown(&points(PEAK), HbFitMode::FixedS(1.0), refine).unwrap();
            let e = f.envelope;
            assert!(rel(e.sigma_c_pa, 206.0 * MPA) < 1e-9, "{f:?}");
            assert!(rel(e.m, 29.0) < 1e-9, "{f:?}");
            assert_eq!(e.s, 1.0);
            assert!((f.r_squared - 1.0).abs() < 1e-12, "{f:?}");
            assert!(f.rms_error_pa < 1e-6, "{f:?}");
            assert!(f.warnings.is_empty(), "{f:?}");
            assert_eq!(f.n_points, 6);
            let want = if refine {
                HbFitMethod::GaussNewton
            } else {
                HbFitMethod::Linearised
            };
            assert_eq!(f.method, want);
        }
        // two points suffice with s fixed
        let two = &points(PEAK)[..2];
        let f = fit_hoek_brown(two, HbFitMode::FixedS(1.0), true).unwrap();
        assert!(rel(f.envelope.m, 29.0) < 1e-9);
    }

    #[test]
    fn free_s_fit_recovers_damage_envelope_exactly() {
        for refine in [false, true] {
            let f = fit_hoek_brown(
                &points(DAMAGE),
                HbFitMode::FreeSWithSigmaC(206.0 * MPA),
                refine,
            )
            .unwrap();
            let e = f.envelope;
            assert_eq!(e.sigma_c_pa, 206.0 * MPA);
            assert!(rel(e.m, 16.0) < 1e-9, "{f:?}");
            assert!(rel(e.s, 0.6) < 1e-9, "{f:?}");
            assert!((f.r_squared - 1.0).abs() < 1e-12, "{f:?}");
            assert!(f.warnings.is_empty(), "{f:?}");
        }
        // the peak envelope is also recovered with s free (s comes out 1)
        let f = fit_hoek_brown(&points(PEAK), HbFitMode::FreeSWithUcsMean, true).unwrap();
        assert!(rel(f.envelope.sigma_c_pa, 206.0 * MPA) < 1e-9, "{f:?}");
        assert!(rel(f.envelope.m, 29.0) < 1e-9, "{f:?}");
        assert!(rel(f.envelope.s, 1.0) < 1e-9, "{f:?}");
    }

    #[test]
    fn only_products_are_identifiable() {
        // (206, 16, 0.6) is the same curve as (206√0.6, 16·206/(206√0.6), 1)
        let pts = points(DAMAGE);
        let sc1 = 206.0 * MPA * 0.6f64.sqrt();
        let f = fit_hoek_brown(&pts, HbFitMode::FixedS(1.0), false).unwrap();
        assert!(rel(f.envelope.sigma_c_pa, sc1) < 1e-9, "{f:?}");
        assert!(rel(f.envelope.m, 16.0 * 206.0 * MPA / sc1) < 1e-9, "{f:?}");
        assert!((f.r_squared - 1.0).abs() < 1e-12);
        let g = fit_hoek_brown(&pts, HbFitMode::FreeSWithUcsMean, false).unwrap();
        assert!(rel(g.envelope.sigma_c_pa, sc1) < 1e-9);
        assert!(rel(g.envelope.s, 1.0) < 1e-9);
    }

    #[test]
    fn noisy_fit_r2_below_one_and_gauss_newton_lowers_sigma1_residuals() {
        let noise = [3.0, -2.5, 4.0, -3.5, 2.0, -1.0];
        let pts: Vec<(f64, f64)> = points(PEAK)
            .iter()
            .zip(noise)
            .map(|(&(x, y), e)| (x, y + e * MPA))
            .collect();
        let lin = fit_hoek_brown(&pts, HbFitMode::FixedS(1.0), false).unwrap();
        let gn = fit_hoek_brown(&pts, HbFitMode::FixedS(1.0), true).unwrap();
        assert!(lin.r_squared < 1.0 && lin.r_squared > 0.99, "{lin:?}");
        assert!(
            gn.r_squared < 1.0 && gn.r_squared >= lin.r_squared,
            "{gn:?}"
        );
        assert!(gn.rms_error_pa <= lin.rms_error_pa);
        assert_eq!(gn.linearised, lin.envelope);
        assert!(gn.iterations >= 1);
        // GN stationarity: Σ r ∂f/∂A = Σ r ∂f/∂B = 0 with A = mσc, B = sσc²
        let e = gn.envelope;
        let (a, b) = (e.m * e.sigma_c_pa, e.s * e.sigma_c_pa * e.sigma_c_pa);
        let (mut ga, mut gb, mut na, mut nb) = (0.0, 0.0, 0.0, 0.0);
        for &(x, y) in &pts {
            let g = (a * x + b).sqrt();
            let r = y - x - g;
            ga += r * x / (2.0 * g);
            gb += r / (2.0 * g);
            na += (r * x / (2.0 * g)).abs();
            nb += (r / (2.0 * g)).abs();
        }
        assert!(ga.abs() < 1e-6 * na && gb.abs() < 1e-6 * nb, "{ga} {gb}");
        // still close to the truth
        assert!(rel(gn.envelope.sigma_c_pa, 206.0 * MPA) < 0.02);
        assert!(rel(gn.envelope.m, 29.0) < 0.05);
    }

    #[test]
    fn non_physical_fits_are_reported() {
        // σ1 − σ3 falling with σ3 → A < 0 → m < 0
        let pts = [
            (0.0, 200.0 * MPA),
            (10.0 * MPA, 190.0 * MPA),
            (20.0 * MPA, 180.0 * MPA),
        ];
        let f = fit_hoek_brown(&pts, HbFitMode::FixedS(1.0), false).unwrap();
        assert!(f.envelope.m < 0.0);
        assert!(f
            .warnings
            .iter()
            .any(|w| matches!(w, HbWarning::NegativeM(_))));
        // σc given far above the data → s < 1; far below → s > 1
        let f = fit_hoek_brown(
            &points(PEAK),
            HbFitMode::FreeSWithSigmaC(100.0 * MPA),
            false,
        )
        .unwrap();
        assert!(
            f.warnings
                .iter()
                .any(|w| matches!(w, HbWarning::SAboveOne(_))),
            "{f:?}"
        );
        // B < 0: linear y through negative intercept
        let pts = [
            (10.0 * MPA, 10.0 * MPA),
            (20.0 * MPA, 120.0 * MPA),
            (30.0 * MPA, 190.0 * MPA),
        ];
        let f = fit_hoek_brown(&pts, HbFitMode::FreeSWithSigmaC(200.0 * MPA), false).unwrap();
        assert!(f.envelope.s < 0.0);
        assert!(
            f.warnings
                .iter()
                .any(|w| matches!(w, HbWarning::NegativeS(_))),
            "{f:?}"
        );
        let e = fit_hoek_brown(&pts, HbFitMode::FixedS(1.0), false).unwrap_err();
        assert!(e.to_string().contains("intercept"), "{e}");
    }

    #[test]
    fn fit_input_errors_name_the_input() {
        let pts = points(PEAK);
        let e = fit_hoek_brown(&pts[..1], HbFitMode::FixedS(1.0), false).unwrap_err();
        assert!(
            e.to_string().contains("points") && e.to_string().contains("2"),
            "{e}"
        );
        let e = fit_hoek_brown(&pts[..2], HbFitMode::FreeSWithSigmaC(2e8), false).unwrap_err();
        assert!(e.to_string().contains("at least 3"), "{e}");
        let e = fit_hoek_brown(&pts[1..4], HbFitMode::FreeSWithUcsMean, false).unwrap_err();
        assert!(e.to_string().contains("σ3 = 0"), "{e}");
        let same = [(5.0 * MPA, 250.0 * MPA), (5.0 * MPA, 260.0 * MPA)];
        let e = fit_hoek_brown(&same, HbFitMode::FixedS(1.0), false).unwrap_err();
        assert!(e.to_string().contains("distinct"), "{e}");
        let bad = [(0.0, 200.0 * MPA), (10.0 * MPA, 5.0 * MPA)];
        let e = fit_hoek_brown(&bad, HbFitMode::FixedS(1.0), false).unwrap_err();
        assert!(e.to_string().contains("points[1]"), "{e}");
        let e = fit_hoek_brown(&pts, HbFitMode::FixedS(0.0), false).unwrap_err();
        assert!(e.to_string().contains("mode.s"), "{e}");
    }

    #[test]
    fn linear_threshold_fit() {
        // Zhao Eq. 11: σci = 71.1 MPa + 1.1 σ3
        let pts: Vec<(f64, f64)> = S3
            .iter()
            .map(|&s| (s * MPA, 71.1 * MPA + 1.1 * s * MPA))
            .collect();
        let f = fit_linear_threshold(&pts).unwrap();
        assert!(rel(f.intercept_pa, 71.1 * MPA) < 1e-12, "{f:?}");
        assert!(rel(f.slope, 1.1) < 1e-12, "{f:?}");
        assert!((f.r_squared - 1.0).abs() < 1e-12);
        assert!(rel(f.predict_pa(20.0 * MPA), 93.1 * MPA) < 1e-12);
        let noisy: Vec<(f64, f64)> = pts
            .iter()
            .enumerate()
            .map(|(i, &(x, y))| (x, y + if i % 2 == 0 { 1.0 } else { -1.0 } * MPA))
            .collect();
        let g = fit_linear_threshold(&noisy).unwrap();
        assert!(g.r_squared < 1.0 && g.rms_error_pa > 0.0);
        assert!(fit_linear_threshold(&pts[..1]).is_err());
        assert!(fit_linear_threshold(&[(1.0, 2.0), (1.0, 3.0)]).is_err());
    }
}
