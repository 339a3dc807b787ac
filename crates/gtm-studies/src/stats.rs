//! Statistics of paired seeds for the convergence study: the paired relative difference of a
//! level from its reference over the seeds, its standard error, Student's t quantile for small
//! samples, the verdict "bias below the tolerance with 95 % confidence", and how many seeds would
//! resolve it.
//!
//! The seeds are **paired**: seed `s` is the same specimen at every level of a factor, so the
//! difference of one level from the reference is measured seed by seed,
//! `d_s = (x_s − r_s) / |r_s|`, and the scatter between specimens (often larger than the bias)
//! cancels. Over the `n` seeds where both values exist: mean `d̄`, sample standard deviation
//! `s_d` (`n − 1` in the denominator), standard error `SE = s_d / √n`. The bias is below the
//! tolerance `τ` with 95 % confidence (two-sided interval) when `|d̄| + t(0.975, n − 1)·SE < τ`,
//! above it when `|d̄| − t·SE > τ`, and unresolved otherwise. For an unresolved bias with
//! `|d̄| < τ`, [`seeds_needed`] is the smallest `n` for which the same `d̄` and `s_d` would
//! give `|d̄| + t(0.975, n − 1)·s_d/√n < τ` (a planning estimate: the next seeds change both).

/// Two-sided 95 % quantiles `t(0.975, ν)` of Student's t distribution for `ν = 1..=30`.
const T_975: [f64; 30] = [
    12.706_204_736,
    4.302_652_730,
    3.182_446_305,
    2.776_445_105,
    2.570_581_836,
    2.446_911_851,
    2.364_624_252,
    2.306_004_135,
    2.262_157_163,
    2.228_138_852,
    2.200_985_160,
    2.178_812_830,
    2.160_368_656,
    2.144_786_688,
    2.131_449_546,
    2.119_905_299,
    2.109_815_578,
    2.100_922_040,
    2.093_024_054,
    2.085_963_447,
    2.079_613_845,
    2.073_873_068,
    2.068_657_610,
    2.063_898_562,
    2.059_538_553,
    2.055_529_439,
    2.051_830_516,
    2.048_407_142,
    2.045_229_642,
    2.042_272_456,
];

/// `z(0.975)`, the normal quantile the t quantiles tend to.
const Z_975: f64 = 1.959_963_985;

/// Student's `t(0.975, ν)` for `ν ≥ 1` degrees of freedom: the table for `ν ≤ 30`, above it
/// the Cornish–Fisher expansion in `1/ν` to the third order (within 1e-5 of the exact value);
/// `None` for `ν = 0`.
pub fn t_975(dof: u64) -> Option<f64> {
    match dof {
        0 => None,
        1..=30 => Some(T_975[dof as usize - 1]),
        _ => {
            let (z, v) = (Z_975, dof as f64);
            let (z3, z5, z7) = (z.powi(3), z.powi(5), z.powi(7));
            Some(
                z + (z3 + z) / (4.0 * v)
                    + (5.0 * z5 + 16.0 * z3 + 3.0 * z) / (96.0 * v * v)
                    + (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / (384.0 * v * v * v),
            )
        }
    }
}

/// The paired relative differences of a level from its reference over the seeds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Paired {
    /// Seeds with both values (and a reference that is not zero).
    pub n: u64,
    /// Mean relative difference `d̄` (`None` without seeds).
    pub mean: Option<f64>,
    /// Sample standard deviation of the differences (`None` with fewer than two seeds).
    pub sd: Option<f64>,
}

impl Paired {
    /// The differences `(x_s − r_s) / |r_s|` of the seeds where both values are finite; a
    /// reference of zero counts only when the level is zero too (difference 0).
    pub fn of(level: &[Option<f64>], reference: &[Option<f64>]) -> Self {
        let d: Vec<f64> = level
            .iter()
            .zip(reference)
            .filter_map(|(x, r)| {
                let (x, r) = ((*x)?, (*r)?);
                if !(x.is_finite() && r.is_finite()) {
                    None
                } else if r != 0.0 {
                    Some((x - r) / r.abs())
                } else {
                    (x == 0.0).then_some(0.0)
                }
            })
            .collect();
        let n = d.len() as u64;
        let mean = (n > 0).then(|| d.iter().sum::<f64>() / n as f64);
        let sd = mean
            .filter(|_| n > 1)
            .map(|m| (d.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt());
        Paired { n, mean, sd }
    }

    /// Standard error of the mean, `s_d / √n`.
    pub fn se(&self) -> Option<f64> {
        self.sd.map(|s| s / (self.n as f64).sqrt())
    }

    /// Half-width of the two-sided 95 % confidence interval of the mean, `t(0.975, n − 1)·SE`.
    pub fn half_width_95(&self) -> Option<f64> {
        Some(t_975(self.n.checked_sub(1)?)? * self.se()?)
    }

    /// The verdict against the tolerance `tol` (a fraction: 0.01 for 1 %).
    pub fn verdict(&self, tol: f64) -> Verdict {
        let Some(m) = self.mean else {
            return Verdict::Missing;
        };
        let Some(h) = self.half_width_95() else {
            return Verdict::Unresolved { seeds_needed: None };
        };
        if m.abs() + h < tol {
            Verdict::Below
        } else if m.abs() - h > tol {
            Verdict::Above
        } else {
            Verdict::Unresolved {
                seeds_needed: self.sd.and_then(|s| seeds_needed(m, s, tol)),
            }
        }
    }
}

/// Largest seed count [`seeds_needed`] searches.
pub const MAX_SEEDS: u64 = 100_000;

/// The smallest `n ≥ 2` with `|mean| + t(0.975, n − 1)·sd/√n < tol`: the seeds that would
/// resolve a bias `mean` below `tol` if the paired scatter stayed `sd`. `None` when `|mean|`
/// itself is not below `tol` or no `n ≤` [`MAX_SEEDS`] does it.
pub fn seeds_needed(mean: f64, sd: f64, tol: f64) -> Option<u64> {
    if !(mean.abs() < tol && sd.is_finite()) {
        return None;
    }
    (2..=MAX_SEEDS)
        .find(|&n| t_975(n - 1).is_some_and(|t| mean.abs() + t * sd / (n as f64).sqrt() < tol))
}

/// Whether a level's bias is below the tolerance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// The reference level itself.
    Reference,
    /// Below with 95 % confidence.
    Below,
    /// Above with 95 % confidence.
    Above,
    /// Neither: too few seeds for the scatter; `seeds_needed` from the paired standard
    /// deviation (`None`: one seed only, or the mean difference itself is not below the
    /// tolerance).
    Unresolved {
        /// Seeds that would resolve it (see [`seeds_needed`]).
        seeds_needed: Option<u64>,
    },
    /// No seed with both values.
    Missing,
}

impl Verdict {
    /// The verdict of a level over several quantities: below when every one is, above when
    /// one is, missing when every one is, else unresolved with the largest seed count needed
    /// (unknown when one is unknown).
    pub fn all(verdicts: impl IntoIterator<Item = Verdict>) -> Verdict {
        let v: Vec<Verdict> = verdicts
            .into_iter()
            .filter(|v| *v != Verdict::Missing)
            .collect();
        if v.is_empty() {
            return Verdict::Missing;
        }
        if v.contains(&Verdict::Above) {
            return Verdict::Above;
        }
        if v.iter()
            .all(|v| matches!(v, Verdict::Below | Verdict::Reference))
        {
            return if v.iter().all(|v| *v == Verdict::Reference) {
                Verdict::Reference
            } else {
                Verdict::Below
            };
        }
        let mut need = Some(0u64);
        for x in &v {
            if let Verdict::Unresolved { seeds_needed } = x {
                need = need.zip(*seeds_needed).map(|(a, b)| a.max(b));
            }
        }
        Verdict::Unresolved { seeds_needed: need }
    }

    /// Short text for tables: `reference`, `< 1 %`, `> 1 %`, `unresolved (N seeds)`, ...
    pub fn show(&self, tol: f64) -> String {
        let p = 100.0 * tol;
        match self {
            Verdict::Reference => "reference".into(),
            Verdict::Below => format!("< {p} %"),
            Verdict::Above => format!("> {p} %"),
            Verdict::Unresolved {
                seeds_needed: Some(n),
            } => format!("unresolved: ~{n} seeds"),
            Verdict::Unresolved { seeds_needed: None } => "unresolved".into(),
            Verdict::Missing => "missing".into(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Values of scipy.stats.t.ppf(0.975, ν): a wrong table entry or expansion fails.
    #[test]
    fn t_quantiles_match_the_tables() {
        assert_eq!(t_975(0), None);
        let exact = [
            (1, 12.7062),
            (2, 4.3027),
            (3, 3.1824),
            (4, 2.7764),
            (9, 2.2622),
            (10, 2.2281),
            (30, 2.0423),
            (31, 2.0395),
            (40, 2.0211),
            (60, 2.0003),
            (120, 1.9799),
            (1000, 1.9623),
        ];
        for (dof, t) in exact {
            let got = t_975(dof).unwrap();
            assert!((got - t).abs() < 1e-4, "t({dof}) = {got}, expected {t}");
        }
    }

    /// Seeds 1–3: level 101, 99, 102 against reference 100, 100, 100 → differences 1 %, −1 %,
    /// 2 %; mean 2/3 %, sd √((1/9 + 25/9 + 16/9)/2) % = √(7/3) %, SE √(7/9) %, half-width
    /// 4.3027·√(7/9) % = 3.7946 %.
    #[test]
    fn paired_differences_by_hand() {
        let p = Paired::of(
            &[Some(101.0), Some(99.0), Some(102.0)],
            &[Some(100.0), Some(100.0), Some(100.0)],
        );
        assert_eq!(p.n, 3);
        assert!((p.mean.unwrap() - 0.02 / 3.0).abs() < 1e-15);
        assert!((p.sd.unwrap() - (7.0f64 / 3.0).sqrt() * 0.01).abs() < 1e-15);
        assert!((p.se().unwrap() - (7.0f64 / 9.0).sqrt() * 0.01).abs() < 1e-15);
        assert!((p.half_width_95().unwrap() - 0.037_946).abs() < 1e-5);
        // Paired, not pooled: the seeds scatter by 50 % but the differences by 0.1 %.
        let q = Paired::of(
            &[Some(50.1), Some(100.2), Some(150.0)],
            &[Some(50.0), Some(100.0), Some(150.0)],
        );
        assert!((q.mean.unwrap() - 0.002 / 3.0 * 2.0).abs() < 1e-12);
        assert_eq!(q.verdict(0.01), Verdict::Below);
        // Relative to |r|: a negative reference keeps the sign of x − r.
        let neg = Paired::of(&[Some(-0.9)], &[Some(-1.0)]);
        assert!((neg.mean.unwrap() - 0.1).abs() < 1e-12);
        // Missing values and zero references.
        let m = Paired::of(
            &[None, Some(0.0), Some(1.0)],
            &[Some(1.0), Some(0.0), Some(0.0)],
        );
        assert_eq!((m.n, m.mean, m.sd), (1, Some(0.0), None));
    }

    #[test]
    fn verdicts_and_seeds_needed() {
        let p = |mean: f64, sd: f64, n: u64| Paired {
            n,
            mean: Some(mean),
            sd: Some(sd),
        };
        // 0.2 % ± SE 0.1 % over 5 seeds: 0.002 + 2.7764·0.001 = 0.00478 < 0.01.
        assert_eq!(
            p(0.002, 0.001 * 5f64.sqrt(), 5).verdict(0.01),
            Verdict::Below
        );
        // 3 % ± 0.5 %: 0.03 − 2.7764·0.005 = 0.0161 > 0.01.
        assert_eq!(
            p(0.03, 0.005 * 5f64.sqrt(), 5).verdict(0.01),
            Verdict::Above
        );
        // 0.5 % with sd 2 % over 3 seeds: 0.005 + 4.3027·0.02/√3 = 0.0547: unresolved. Seeds
        // needed: 0.005 + t(n−1)·0.02/√n < 0.01 ⇔ t(n−1)/√n < 0.25: n = 64 gives
        // 1.9983/8 = 0.24979, n = 63 gives 1.9990/7.9373 = 0.25185.
        assert_eq!(
            p(0.005, 0.02, 3).verdict(0.01),
            Verdict::Unresolved {
                seeds_needed: Some(64)
            }
        );
        assert_eq!(seeds_needed(0.005, 0.02, 0.01), Some(64));
        assert_eq!(seeds_needed(-0.005, 0.02, 0.01), Some(64));
        assert_eq!(seeds_needed(0.012, 0.001, 0.01), None);
        // One seed: no scatter, nothing resolved.
        let one = Paired {
            n: 1,
            mean: Some(0.0001),
            sd: None,
        };
        assert_eq!(
            one.verdict(0.01),
            Verdict::Unresolved { seeds_needed: None }
        );
        let none = Paired {
            n: 0,
            mean: None,
            sd: None,
        };
        assert_eq!(none.verdict(0.01), Verdict::Missing);
        // Combined.
        let u = |n| Verdict::Unresolved {
            seeds_needed: Some(n),
        };
        assert_eq!(
            Verdict::all([Verdict::Below, Verdict::Missing]),
            Verdict::Below
        );
        assert_eq!(
            Verdict::all([Verdict::Below, Verdict::Above, u(3)]),
            Verdict::Above
        );
        assert_eq!(Verdict::all([Verdict::Below, u(3), u(12)]), u(12));
        assert_eq!(
            Verdict::all([u(3), Verdict::Unresolved { seeds_needed: None }]),
            Verdict::Unresolved { seeds_needed: None }
        );
        assert_eq!(Verdict::all([Verdict::Reference]), Verdict::Reference);
        assert_eq!(Verdict::all([Verdict::Missing]), Verdict::Missing);
        assert_eq!(u(64).show(0.01), "unresolved: ~64 seeds");
        assert_eq!(Verdict::Below.show(0.01), "< 1 %");
    }
}
