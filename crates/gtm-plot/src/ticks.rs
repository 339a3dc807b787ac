//! Axis ticks: "nice" linear steps (1, 2 or 5 × 10^k), decades on logarithmic axes, and the
//! labels written at them, chosen once per axis so that all labels of an axis agree.

/// Axis ticks: the axis range and the tick values inside it, `step` apart.
#[derive(Clone, Debug, PartialEq)]
pub struct Ticks {
    /// Lower end of the axis.
    pub lo: f64,
    /// Upper end of the axis (always above `lo`).
    pub hi: f64,
    /// Distance between ticks: 1, 2 or 5 × 10^k.
    pub step: f64,
    /// Tick positions, ascending, integer multiples of `step` (exactly 0 where one is zero).
    pub values: Vec<f64>,
}

/// The smallest step of the form 1, 2 or 5 × 10^k not below `span / target`, so that `span`
/// takes at most about `target` ticks (1.0 when `span` is not finite and positive).
pub fn nice_step(span: f64, target: usize) -> f64 {
    let raw = span / target.max(1) as f64;
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let f = [1.0, 2.0, 5.0]
        .into_iter()
        .find(|&f| norm <= f * (1.0 + 1e-9));
    f.unwrap_or(10.0) * mag
}

/// Order the ends, replace non-finite ones, and widen an empty interval.
fn sanitize(lo: f64, hi: f64) -> (f64, f64) {
    let (lo, hi) = match (lo.is_finite(), hi.is_finite()) {
        (true, true) => (lo.min(hi).max(-1e300), hi.max(lo).min(1e300)),
        (true, false) => (lo, lo),
        (false, true) => (hi, hi),
        (false, false) => (0.0, 1.0),
    };
    if hi > lo {
        (lo, hi)
    } else {
        let d = if lo.abs() < 1e-290 {
            1.0
        } else {
            lo.abs() * 0.1
        };
        (lo - d, hi + d)
    }
}

/// `x` rounded to an integer when it is within 1e-9 of one, else `f(x)`.
fn snap(x: f64, f: fn(f64) -> f64) -> f64 {
    if (x - x.round()).abs() < 1e-9 {
        x.round()
    } else {
        f(x)
    }
}

/// Ticks of an axis; `expand` widens the range to whole steps, otherwise it is kept.
fn make_ticks(lo: f64, hi: f64, target: usize, expand: bool) -> Ticks {
    let (lo, hi) = sanitize(lo, hi);
    let step = nice_step(hi - lo, target);
    let (k0, k1) = (snap(lo / step, f64::ceil), snap(hi / step, f64::floor));
    if !(step > 0.0 && step.is_finite() && k0.is_finite() && k1.is_finite() && k1 - k0 < 1e3) {
        return Ticks {
            lo,
            hi,
            step: hi - lo,
            values: vec![lo, hi],
        };
    }
    let (k0, lo, hi) = if expand {
        let k0 = snap(lo / step, f64::floor);
        (k0, k0 * step, snap(hi / step, f64::ceil) * step)
    } else {
        (k0, lo, hi)
    };
    let values = (0..)
        .map(|i| (k0 + f64::from(i)) * step)
        .take_while(|&v| v <= hi + step * 1e-9)
        .map(|v| if v.abs() < step * 1e-9 { 0.0 } else { v })
        .collect();
    Ticks {
        lo,
        hi,
        step,
        values,
    }
}

/// Automatic ticks for data spanning `lo..hi`: the range widened to whole multiples of a
/// [`nice_step`] giving about `target` intervals. Reversed ends are swapped, a non-finite end is
/// replaced by the other, and an empty range is widened (by ±10 %, or ±1 around zero).
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Ticks {
    make_ticks(lo, hi, target, true)
}

/// Ticks for a fixed axis range `lo..hi` (kept as given after the same sanitising as
/// [`nice_ticks`]): the multiples of a [`nice_step`] that lie inside it.
pub fn ticks_within(lo: f64, hi: f64, target: usize) -> Ticks {
    make_ticks(lo, hi, target, false)
}

/// How tick values of one axis are written: fixed decimals, or scientific with a mantissa
/// precision, chosen once per axis so that all labels agree.
pub(crate) enum TickFormat {
    Fixed(usize),
    Sci(usize),
}

impl TickFormat {
    pub(crate) fn new(t: &Ticks) -> Self {
        let m = t.lo.abs().max(t.hi.abs());
        let s = (t.step.log10() + 1e-9).floor();
        if m >= 1e5 || (m > 0.0 && m < 1e-3) {
            TickFormat::Sci(((m.log10() + 1e-9).floor() - s).clamp(0.0, 12.0) as usize)
        } else {
            TickFormat::Fixed((-s).clamp(0.0, 12.0) as usize)
        }
    }

    pub(crate) fn label(&self, v: f64) -> String {
        match *self {
            _ if v == 0.0 => "0".to_string(),
            TickFormat::Fixed(d) => format!("{v:.d$}"),
            TickFormat::Sci(d) => format!("{v:.d$e}"),
        }
    }
}

/// `m` × 10^`k` as the nearest `f64` (exact for the decimal literal, unlike `powi`).
fn decimal(m: u32, k: i32) -> f64 {
    format!("{m}e{k}").parse().unwrap_or(f64::NAN)
}

/// The positive finite ends of a logarithmic range in order; a missing end is replaced by the
/// other, none at all gives 1..10, and an empty range is widened by a factor of 2 each way.
fn sanitize_log(lo: f64, hi: f64) -> (f64, f64) {
    let ok = |v: f64| v.is_finite() && v > 0.0;
    let (lo, hi) = match (ok(lo), ok(hi)) {
        (true, true) => (lo.min(hi), hi.max(lo)),
        (true, false) => (lo, lo),
        (false, true) => (hi, hi),
        (false, false) => (1.0, 10.0),
    };
    let (lo, hi) = (lo.max(1e-300), hi.min(1e300));
    if hi > lo {
        (lo, hi)
    } else {
        (lo / 2.0, hi * 2.0)
    }
}

/// Ticks of a logarithmic axis; `expand` widens the range to whole decades.
fn make_log_ticks(lo: f64, hi: f64, target: usize, expand: bool) -> Ticks {
    let (lo, hi) = sanitize_log(lo, hi);
    let (d0, d1) = (snap(lo.log10(), f64::floor), snap(hi.log10(), f64::ceil));
    let (lo, hi) = if expand {
        (decimal(1, d0 as i32), decimal(1, d1 as i32))
    } else {
        (lo, hi)
    };
    let inside = |v: &f64| *v >= lo * (1.0 - 1e-9) && *v <= hi * (1.0 + 1e-9);
    let step = nice_step(d1 - d0, target).ceil().max(1.0);
    let mut values: Vec<f64> = (d0 as i32..=d1 as i32)
        .filter(|k| f64::from(*k).rem_euclid(step) == 0.0)
        .map(|k| decimal(1, k))
        .filter(inside)
        .collect();
    if step == 1.0 && (d1 - d0) * 3.0 <= target as f64 || values.len() < 2 {
        values = (d0 as i32..=d1 as i32)
            .flat_map(|k| [1, 2, 5].map(|m| decimal(m, k)))
            .filter(inside)
            .collect();
    }
    if values.len() < 2 {
        values = vec![lo, hi];
    }
    Ticks {
        lo,
        hi,
        step,
        values,
    }
}

/// Automatic ticks of a logarithmic axis for positive data spanning `lo..hi`: the range widened
/// to whole decades, a tick every `step` decades (1, 2, 5 × 10^k of them, about `target` ticks),
/// and the 2 and 5 multiples as well where few decades leave room. Non-positive or non-finite
/// ends are replaced as in [`nice_ticks`] (1..10 when neither is usable). `step` of the result
/// counts decades.
pub fn log_ticks(lo: f64, hi: f64, target: usize) -> Ticks {
    make_log_ticks(lo, hi, target, true)
}

/// Ticks of a logarithmic axis with the fixed range `lo..hi` (kept as given after the
/// sanitising of [`log_ticks`]): the decades, or 1, 2, 5 multiples, that lie inside it; the two
/// ends when not even two of those do.
pub fn log_ticks_within(lo: f64, hi: f64, target: usize) -> Ticks {
    make_log_ticks(lo, hi, target, false)
}

/// The label of a tick on a logarithmic axis: plain decimals from 0.001 to 99999 (`"0.002"`,
/// `"500"`), `"2e-5"` or `"1e6"` beyond.
pub(crate) fn log_label(v: f64) -> String {
    if !(v.is_finite() && v > 0.0) {
        return format!("{v}");
    }
    let e = (v.log10() + 1e-9).floor() as i32;
    let m = v / decimal(1, e);
    let whole = (m - m.round()).abs() < 1e-6;
    if (-3..=4).contains(&e) {
        let d = (-e).max(0) as usize + usize::from(!whole);
        format!("{v:.d$}")
    } else if whole {
        format!("{}e{e}", m.round())
    } else {
        format!("{m:.1}e{e}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_ticks_for_typical_ranges() {
        for target in [4, 5, 6, 8] {
            let t = nice_ticks(0.0, 0.0037, target);
            assert!([0.0005, 0.001].contains(&t.step), "{t:?}");
            assert_eq!(t.lo, 0.0);
            assert!(t.hi >= 0.0037 && t.hi <= 0.0037 + t.step);
        }
        let t = nice_ticks(0.0, 228.0, 5);
        assert_eq!(t.step, 50.0);
        assert_eq!(t.values, vec![0.0, 50.0, 100.0, 150.0, 200.0, 250.0]);
        let t = nice_ticks(-37.0, -2.0, 6);
        assert_eq!((t.step, t.lo, t.hi), (10.0, -40.0, 0.0));
        assert_eq!(t.values.last(), Some(&0.0));
        let t = nice_ticks(-1.2e8, 3.4e8, 5);
        assert_eq!((t.step, t.lo, t.hi), (1e8, -2e8, 4e8));
        assert!(t.values.contains(&0.0));
        // Steps are 1, 2 or 5 × 10^k and the values are whole multiples of them.
        for (lo, hi) in [
            (0.1, 0.7),
            (3.0, 3.3),
            (-5e-7, 1e-6),
            (1e3, 9.9e3),
            (0.0, 1.0),
        ] {
            let t = nice_ticks(lo, hi, 6);
            let m = t.step / 10f64.powf(t.step.log10().floor());
            assert!(
                [1.0, 2.0, 5.0].iter().any(|f| (m - f).abs() < 1e-9),
                "{t:?}"
            );
            assert!(t.lo <= lo && t.hi >= hi && t.values.len() >= 3, "{t:?}");
            for v in &t.values {
                assert!(((v / t.step) - (v / t.step).round()).abs() < 1e-6, "{t:?}");
            }
        }
        // Reversed, empty and non-finite ranges give a usable axis.
        assert_eq!(nice_ticks(228.0, 0.0, 5), nice_ticks(0.0, 228.0, 5));
        for (lo, hi) in [
            (5.0, 5.0),
            (0.0, 0.0),
            (f64::NAN, f64::NAN),
            (f64::INFINITY, 2.0),
        ] {
            let t = nice_ticks(lo, hi, 5);
            assert!(
                t.hi > t.lo && t.step > 0.0 && !t.values.is_empty(),
                "{lo} {hi}: {t:?}"
            );
        }
        let t = nice_ticks(-1e308, 1e308, 5);
        assert!(t.lo.is_finite() && t.hi.is_finite() && t.hi > t.lo, "{t:?}");
        // A fixed range keeps its ends; the ticks lie inside.
        let t = ticks_within(0.0001, 0.0037, 5);
        assert_eq!((t.lo, t.hi, t.step), (0.0001, 0.0037, 0.001));
        assert_eq!(t.values.len(), 3);
        assert!(t.values.iter().all(|v| *v >= t.lo && *v <= t.hi));
    }

    #[test]
    fn tick_labels_are_consistent_per_axis() {
        let lab = |t: Ticks| {
            let f = TickFormat::new(&t);
            t.values.iter().map(|&v| f.label(v)).collect::<Vec<_>>()
        };
        assert_eq!(
            lab(nice_ticks(0.0, 0.0037, 8))[..3],
            ["0", "0.0005", "0.0010"]
        );
        assert_eq!(lab(nice_ticks(0.0, 228.0, 5))[..2], ["0", "50"]);
        assert_eq!(
            lab(nice_ticks(-1.0, 1.0, 4)),
            ["-1.0", "-0.5", "0", "0.5", "1.0"]
        );
        assert_eq!(
            lab(nice_ticks(0.0, 1.6e8, 4))[1..],
            ["5.0e7", "1.0e8", "1.5e8", "2.0e8"]
        );
        assert_eq!(lab(nice_ticks(0.0, 4e-4, 4))[1], "1e-4");
    }

    #[test]
    fn log_ticks_are_decades_or_1_2_5_multiples() {
        // Six decades: every decade, widened to whole decades.
        let t = log_ticks(3e-4, 20.0, 8);
        assert_eq!((t.lo, t.hi, t.step), (1e-4, 100.0, 1.0));
        assert_eq!(t.values, vec![1e-4, 1e-3, 1e-2, 0.1, 1.0, 10.0, 100.0]);
        // Twelve decades and few ticks: every second decade.
        let t = log_ticks(1e-6, 1e6, 6);
        assert_eq!(t.step, 2.0);
        assert_eq!(t.values, vec![1e-6, 1e-4, 1e-2, 1.0, 100.0, 1e4, 1e6]);
        // One decade: the 2 and 5 multiples too.
        let t = log_ticks(1.5, 8.0, 6);
        assert_eq!((t.lo, t.hi), (1.0, 10.0));
        assert_eq!(t.values, vec![1.0, 2.0, 5.0, 10.0]);
        // A fixed range keeps its ends, ticks inside; within one 1-2-5 gap the ends are used.
        let t = log_ticks_within(0.03, 70.0, 6);
        assert_eq!((t.lo, t.hi), (0.03, 70.0));
        assert!(t.values.iter().all(|v| (0.03..=70.0).contains(v)), "{t:?}");
        assert_eq!(log_ticks_within(2.5, 4.0, 6).values, vec![2.5, 4.0]);
        // Unusable ends: zero, negative, NaN, infinite, reversed, empty.
        assert_eq!(
            log_ticks(0.0, 100.0, 6).values,
            log_ticks(100.0, 100.0, 6).values
        );
        assert_eq!(log_ticks(100.0, 1.0, 6), log_ticks(1.0, 100.0, 6));
        for (lo, hi) in [
            (0.0, 0.0),
            (-5.0, -1.0),
            (f64::NAN, f64::INFINITY),
            (1e-320, 1e308),
        ] {
            let t = log_ticks(lo, hi, 6);
            assert!(t.lo > 0.0 && t.hi > t.lo && t.hi.is_finite(), "{t:?}");
            assert!(t.values.len() >= 2, "{t:?}");
        }
    }

    #[test]
    fn log_labels_are_plain_in_the_middle_and_scientific_outside() {
        let l: Vec<String> = [1e-4, 0.002, 0.5, 1.0, 20.0, 5e4, 1e6, 2.5]
            .map(log_label)
            .to_vec();
        assert_eq!(
            l,
            ["1e-4", "0.002", "0.5", "1", "20", "50000", "1e6", "2.5"]
        );
        assert_eq!(log_label(0.0), "0");
    }
}
