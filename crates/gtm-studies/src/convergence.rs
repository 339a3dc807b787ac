//! `cargo xtask convergence`: the bias of the study protocol's numerical settings against run
//! time, over several seeds.
//!
//! One factor at a time around the study protocol ([`Protocols::study`]: platens 0.05 m/s,
//! grips 0.01 m/s, time-step factor 0.5, local damping 0.7, no density scaling, the default
//! skin, the size's `R_min`), each factor with its own reference level, the slowest, finest or
//! most conservative of its levels:
//!
//! | factor | levels | reference | tests |
//! |---|---|---|---|
//! | `platen-speed` | 0.2, 0.1, 0.05, 0.02, 0.01 m/s (each platen; `gtm ucs` uses 0.02) | 0.01 | uniaxial |
//! | `grip-speed` | 0.1, 0.05, 0.02, 0.01, 0.005 m/s (each grip) | 0.005 | direct tension |
//! | `timestep-factor` | 0.9, 0.7, 0.5, 0.35, 0.25 | 0.25 | both |
//! | `damping` | local damping 0.3, 0.5, 0.7, 0.9 | 0.7 (the calibrated value: damping is part of the model) | both |
//! | `density-scaling` | off, on | off | both |
//! | `neighbour-skin` | Verlet skin 0.05, 0.1 (default), 0.2, 0.4 × the mean radius | 0.4 | both |
//! | `resolution` | `R_min` × 1.43, 1.2, 1 (other specimens: a model change, not a numerical error) | × 1 | both |
//!
//! Every test is one executor case (a specimen, the settings, one test), so a test shared by
//! several factors (the study protocol's uniaxial and tension tests of each seed) runs once.
//! Each level runs on seeds `1..=N`; **seed `s` is the same specimen at every level** (the
//! resolution levels are other packings of the same seed), so a level is compared with its
//! reference seed by seed ([`crate::stats`]).
//!
//! For every level and quantity (UCS, E, ν, TS, σci, σcd, the crack counts of the uniaxial
//! and the tension test): the mean over the seeds, the mean paired relative difference from
//! the reference `d̄`, its standard error, and the verdict: bias below [`TOLERANCE`] with 95 %
//! confidence (`|d̄| + t(0.975, N − 1)·SE < 1 %`), above it, or unresolved with the seeds
//! that would resolve it. The run time of a level is the mean over the seeds of the wall-clock
//! time of its tests (not the generation). The recommendation per factor is the fastest level
//! whose every quantity is below the tolerance (the reference when none is).
//!
//! Written to `<results>/convergence[-<size>]/`: `table.csv` (every number), `convergence.md`
//! (the table, the verdicts and the recommendation) and `error_vs_time.png` (per factor, the
//! mean paired difference with its 95 % interval against the run time).

use crate::cases::{
    lac_du_bonnet, run_lab_case, specimen_cache_dir, LabCase, LabOutcome, Protocols, SimOverrides,
    SpecimenInputs, SpecimenSize,
};
use crate::executor::Study;
use crate::output::{num, write_csv, write_text, Stat, Table};
use crate::stats::{Paired, Verdict};
use anyhow::{anyhow, bail, Result};
use gtm_jobs::lab::Protocol;
use gtm_plot::{colour, Legend, LinePlot, Panels, Series, SeriesStyle};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Version of this study's code (part of every key). 2: one test per case, seeds, absolute
/// speeds, the skin.
pub const VERSION: u32 = 2;
/// The bias every quantity must stay under for a level to be recommended.
pub const TOLERANCE: f64 = 0.01;

/// Which tests a factor's levels run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Tests {
    /// The uniaxial test only.
    Uniaxial,
    /// The direct tension test only.
    Tension,
    /// Both.
    Both,
}

/// A factor of the study.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Factor {
    /// Name (`platen-speed`, ...).
    pub name: &'static str,
    /// The levels.
    pub levels: &'static [f64],
    /// The reference level.
    pub reference: f64,
    /// The tests its levels run.
    pub tests: Tests,
}

/// The factors.
pub const FACTORS: &[Factor] = &[
    Factor {
        name: "platen-speed",
        levels: &[0.2, 0.1, 0.05, 0.02, 0.01],
        reference: 0.01,
        tests: Tests::Uniaxial,
    },
    Factor {
        name: "grip-speed",
        levels: &[0.1, 0.05, 0.02, 0.01, 0.005],
        reference: 0.005,
        tests: Tests::Tension,
    },
    Factor {
        name: "timestep-factor",
        levels: &[0.9, 0.7, 0.5, 0.35, 0.25],
        reference: 0.25,
        tests: Tests::Both,
    },
    Factor {
        name: "damping",
        levels: &[0.3, 0.5, 0.7, 0.9],
        reference: 0.7,
        tests: Tests::Both,
    },
    Factor {
        name: "density-scaling",
        levels: &[0.0, 1.0],
        reference: 0.0,
        tests: Tests::Both,
    },
    Factor {
        name: "neighbour-skin",
        levels: &[0.05, 0.1, 0.2, 0.4],
        reference: 0.4,
        tests: Tests::Both,
    },
    Factor {
        name: "resolution",
        levels: &[1.43, 1.2, 1.0],
        reference: 1.0,
        tests: Tests::Both,
    },
];

/// The skin the specimens have by default, as a multiple of the mean radius.
const DEFAULT_SKIN: f64 = 0.1;

/// What to run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ConvergenceOptions {
    /// Specimen size.
    pub size: SpecimenSize,
    /// Seeds per level (`1..=seeds`).
    pub seeds: u64,
    /// Names of the factors to run (empty: all of [`FACTORS`]).
    pub factors: Vec<String>,
}

impl ConvergenceOptions {
    /// Every factor on `seeds` seeds.
    pub fn new(size: SpecimenSize, seeds: u64) -> Self {
        ConvergenceOptions {
            size,
            seeds,
            factors: Vec::new(),
        }
    }

    /// The factors selected, in the order of [`FACTORS`].
    ///
    /// # Errors
    /// Naming `seeds` when it is 0 and `factors` with the unknown name and the known ones.
    pub fn selected(&self) -> Result<Vec<&'static Factor>> {
        if self.seeds == 0 {
            bail!("invalid value for `seeds`: 0 (at least 1)");
        }
        for f in &self.factors {
            if !FACTORS.iter().any(|k| k.name == f) {
                bail!(
                    "invalid value for `factors`: {f} (known: {})",
                    FACTORS
                        .iter()
                        .map(|k| k.name)
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
        }
        Ok(FACTORS
            .iter()
            .filter(|k| self.factors.is_empty() || self.factors.iter().any(|f| f == k.name))
            .collect())
    }
}

/// One level of one factor.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// Factor name.
    pub factor: &'static str,
    /// The level's value (speed in m/s, factor, damping, 0/1, skin / mean radius, `R_min`
    /// multiplier).
    pub value: f64,
    /// What the value means, for tables.
    pub shown: String,
    /// The factor's reference level.
    pub reference: bool,
    /// The study protocol's level.
    pub baseline: bool,
    /// Per seed (seed `k + 1` at index `k`), the indices of its cases (one per test) in the
    /// deduplicated case list.
    pub cases: Vec<Vec<usize>>,
}

/// The study name: `convergence`, with `-<size>` unless the size is `small`.
pub fn study_name(size: SpecimenSize) -> String {
    match size {
        SpecimenSize::Small => "convergence".into(),
        s => format!("convergence-{}", s.name()),
    }
}

/// The settings of one level: protocols, simulation settings, `R_min` multiplier, shown text.
fn level_settings(
    f: &Factor,
    v: f64,
    base: Protocols,
    r_min: f64,
) -> (Protocols, SimOverrides, f64, String) {
    let mut p = base;
    let mut sim = SimOverrides::default();
    let mut r = 1.0;
    let shown = match f.name {
        "platen-speed" => {
            p.uniaxial.platen_speed_m_s = v;
            format!("platens {v} m/s")
        }
        "grip-speed" => {
            p.tension.grip_speed_m_s = v;
            format!("grips {v} m/s")
        }
        "timestep-factor" => {
            sim.timestep_factor = v;
            format!("{v}")
        }
        "damping" => {
            sim.local_damping = v;
            format!("{v}")
        }
        "density-scaling" => {
            sim.density_scaling = v > 0.0;
            (if v > 0.0 { "on" } else { "off" }).to_string()
        }
        "neighbour-skin" => {
            sim.skin_of_mean_radius = (v != DEFAULT_SKIN).then_some(v);
            format!("skin {v} x mean radius")
        }
        _ => {
            r = v;
            format!("R_min {:.3} mm", r_min * v * 1e3)
        }
    };
    (p, sim, r, shown)
}

/// The cases (one test each, deduplicated: the study protocol's tests are shared by every
/// factor) and the levels of the selected factors.
///
/// # Errors
/// As [`ConvergenceOptions::selected`].
pub fn cases(o: &ConvergenceOptions) -> Result<(Vec<LabCase>, Vec<Level>)> {
    let rock = lac_du_bonnet();
    let base_p = Protocols::study(o.size);
    let mut list: Vec<LabCase> = Vec::new();
    let mut levels = Vec::new();
    for f in o.selected()? {
        for &v in f.levels {
            let (p, sim, r, shown) = level_settings(f, v, base_p, {
                SpecimenInputs::new(&rock, o.size, 1.0, 0.0, 1)
                    .rock
                    .packing
                    .radius_min
            });
            let baseline = p == base_p && sim == SimOverrides::default() && r == 1.0;
            let tests = match f.tests {
                Tests::Uniaxial => vec![Protocol::Uniaxial(p.uniaxial)],
                Tests::Tension => vec![Protocol::DirectTension(p.tension)],
                Tests::Both => vec![
                    Protocol::Uniaxial(p.uniaxial),
                    Protocol::DirectTension(p.tension),
                ],
            };
            let mut per_seed = Vec::new();
            for seed in 1..=o.seeds {
                let mut specimen = SpecimenInputs::new(&rock, o.size, 1.0, 0.0, seed);
                specimen.rock.packing.radius_min *= r;
                let mut idx = Vec::new();
                for t in &tests {
                    let base_test = match t {
                        Protocol::Uniaxial(_) => Protocol::Uniaxial(base_p.uniaxial),
                        _ => Protocol::DirectTension(base_p.tension),
                    };
                    let shared = *t == base_test && sim == SimOverrides::default() && r == 1.0;
                    let case = LabCase {
                        label: if shared {
                            format!("baseline {}, seed {seed}", t.name())
                        } else {
                            format!("{} {v} {}, seed {seed}", f.name, t.name())
                        },
                        algorithm_version: gtm_texture::ALGORITHM_VERSION,
                        specimen: specimen.clone(),
                        sim,
                        tests: vec![*t],
                    };
                    idx.push(match list.iter().position(|c| *c == case) {
                        Some(k) => k,
                        None => {
                            list.push(case);
                            list.len() - 1
                        }
                    });
                }
                per_seed.push(idx);
            }
            levels.push(Level {
                factor: f.name,
                value: v,
                shown,
                reference: v == f.reference,
                baseline,
                cases: per_seed,
            });
        }
    }
    Ok((list, levels))
}

/// The compared quantities: key, column header, decimals.
pub const QUANTITIES: [(&str, &str, usize); 8] = [
    ("ucs", "UCS (MPa)", 2),
    ("e", "E (GPa)", 2),
    ("nu", "nu", 3),
    ("ts", "TS (MPa)", 3),
    ("ci", "sigma_ci (MPa)", 2),
    ("cd", "sigma_cd (MPa)", 2),
    ("cracks", "cracks (uniaxial)", 0),
    ("ts_cracks", "cracks (tension)", 0),
];

/// The numbers of one case: its quantities, in the order of [`QUANTITIES`] (`None` where its
/// test does not measure it or the value was not determined), and the run time of its test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaseNumbers {
    /// The quantities.
    pub q: [Option<f64>; 8],
    /// Wall-clock time of the test \[s\].
    pub run_time_s: f64,
}

impl CaseNumbers {
    /// The numbers of a case's outcome.
    pub fn of(o: &LabOutcome) -> Self {
        let u = o.test("uniaxial").map(|t| &t.report);
        let t = o.test("direct_tension").map(|t| &t.report);
        CaseNumbers {
            q: [
                u.map(|r| r.peak_stress_mpa),
                u.and_then(|r| r.young_modulus_gpa),
                u.and_then(|r| r.poisson_ratio),
                t.and_then(|r| r.tensile_strength_mpa),
                u.and_then(|r| r.crack_initiation_stress_mpa),
                u.and_then(|r| r.crack_damage_stress_mpa),
                u.map(|r| r.cracks.total as f64),
                t.map(|r| r.cracks.total as f64),
            ],
            run_time_s: o.tests.iter().map(|t| t.report.run_time_s).sum(),
        }
    }
}

/// The statistics of one level.
#[derive(Debug, Clone, PartialEq)]
pub struct LevelStats {
    /// The level.
    pub level: Level,
    /// Seeds whose every test finished.
    pub seeds: u64,
    /// Run time of the level's tests over the seeds \[s\].
    pub run_time: Stat,
    /// Per quantity: the values over the seeds.
    pub values: [Stat; 8],
    /// Per quantity: the paired relative differences from the reference.
    pub diffs: [Paired; 8],
    /// Per quantity: the verdict.
    pub verdicts: [Verdict; 8],
    /// The level's verdict over its quantities ([`Verdict::all`]).
    pub verdict: Verdict,
}

/// The quantities and the run time of one seed of a level (`None`: a case failed or missing).
type SeedValues = Option<([Option<f64>; 8], f64)>;

/// Per seed, the quantities of a level, each from the first of its cases that measures it, and
/// the run time of its tests (`None` for a seed with a failed or missing case).
fn seed_values(level: &Level, cases: &[Option<CaseNumbers>]) -> Vec<SeedValues> {
    level
        .cases
        .iter()
        .map(|idx| {
            let ns: Option<Vec<CaseNumbers>> = idx.iter().map(|&k| cases[k]).collect();
            ns.map(|ns| {
                let q = std::array::from_fn(|k| ns.iter().find_map(|n| n.q[k]));
                (q, ns.iter().map(|n| n.run_time_s).sum())
            })
        })
        .collect()
}

/// The statistics of every level against its factor's reference; `cases` are the numbers of
/// the cases (`None` for a failed case).
pub fn level_stats(levels: &[Level], cases: &[Option<CaseNumbers>]) -> Vec<LevelStats> {
    levels
        .iter()
        .map(|l| {
            let mine = seed_values(l, cases);
            let reference = levels
                .iter()
                .find(|r| r.factor == l.factor && r.reference)
                .map(|r| seed_values(r, cases))
                .unwrap_or_default();
            let col = |v: &[SeedValues], k: usize| -> Vec<Option<f64>> {
                v.iter().map(|s| s.and_then(|q| q.0[k])).collect()
            };
            let values: [Stat; 8] = std::array::from_fn(|k| Stat::of(col(&mine, k)));
            let diffs: [Paired; 8] =
                std::array::from_fn(|k| Paired::of(&col(&mine, k), &col(&reference, k)));
            let verdicts: [Verdict; 8] = std::array::from_fn(|k| {
                if l.reference && diffs[k].n > 0 {
                    Verdict::Reference
                } else {
                    diffs[k].verdict(TOLERANCE)
                }
            });
            LevelStats {
                level: l.clone(),
                seeds: mine.iter().filter(|s| s.is_some()).count() as u64,
                run_time: Stat::of(mine.iter().map(|s| s.map(|s| s.1))),
                values,
                diffs,
                verdicts,
                verdict: Verdict::all(verdicts),
            }
        })
        .collect()
}

/// The recommended level of each factor: the fastest one (mean run time) whose every quantity
/// is below [`TOLERANCE`] with 95 % confidence, else the reference.
pub fn recommend(rows: &[LevelStats]) -> Vec<&LevelStats> {
    recommend_by(rows, |r| r.verdict)
}

/// Per factor and quantity: the fastest level whose bias in that quantity alone is below
/// [`TOLERANCE`] (the reference when none is).
pub fn recommend_per_quantity(
    rows: &[LevelStats],
) -> Vec<(&'static str, [Option<&LevelStats>; 8])> {
    let factors = factors_of(rows);
    factors
        .iter()
        .map(|f| {
            let best: [Option<&LevelStats>; 8] = std::array::from_fn(|k| {
                recommend_by(rows, |r| r.verdicts[k])
                    .into_iter()
                    .find(|r| r.level.factor == *f)
            });
            (*f, best)
        })
        .collect()
}

/// The factors of `rows`, in order.
fn factors_of(rows: &[LevelStats]) -> Vec<&'static str> {
    let mut v: Vec<&'static str> = Vec::new();
    for r in rows {
        if !v.contains(&r.level.factor) {
            v.push(r.level.factor);
        }
    }
    v
}

fn recommend_by(rows: &[LevelStats], verdict: impl Fn(&LevelStats) -> Verdict) -> Vec<&LevelStats> {
    factors_of(rows)
        .into_iter()
        .filter_map(|f| {
            rows.iter()
                .filter(|r| r.level.factor == f && r.run_time.mean.is_some())
                .filter(|r| r.level.reference || verdict(r) == Verdict::Below)
                .min_by(|a, b| {
                    a.run_time
                        .mean
                        .unwrap()
                        .total_cmp(&b.run_time.mean.unwrap())
                })
        })
        .collect()
}

/// Run the study and write its outputs; returns the rows.
///
/// # Errors
/// When the options are invalid, or the executor or the writing fails.
pub fn run(study: &Study, o: &ConvergenceOptions) -> Result<Vec<LevelStats>> {
    let (cs, levels) = cases(o)?;
    let cache = specimen_cache_dir(&study.results_dir);
    let runs = study.run(&cs, |c| run_lab_case(c, Some(&cache)))?;
    let numbers: Vec<Option<CaseNumbers>> = runs
        .iter()
        .map(|r| {
            r.as_ref()
                .and_then(|r| r.file.outcome.finished().map(CaseNumbers::of))
        })
        .collect();
    let failures: Vec<(String, String)> = runs
        .iter()
        .flatten()
        .filter_map(|r| {
            r.file
                .outcome
                .error()
                .map(|e| (r.file.label.clone(), e.to_string()))
        })
        .collect();
    let rows = level_stats(&levels, &numbers);
    write_outputs(&study.dir(), o, &rows, &failures)?;
    Ok(rows)
}

fn pct(e: Option<f64>, digits: usize) -> String {
    num(e.map(|e| 100.0 * e), digits)
}

/// `table.csv`: per level, the run time, and per quantity the mean, the mean paired relative
/// difference (%), its standard error (%) and the 95 % half-width (%); the verdict and the
/// seeds needed.
pub fn table(rows: &[LevelStats]) -> Table {
    let mut h: Vec<String> = [
        "factor",
        "level",
        "setting",
        "reference",
        "seeds",
        "run time mean (s)",
        "run time std (s)",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    for (_, name, _) in QUANTITIES {
        h.push(format!("{name} mean"));
        h.push(format!("{name} diff (%)"));
        h.push(format!("{name} SE (%)"));
        h.push(format!("{name} 95% half-width (%)"));
        h.push(format!("{name} verdict"));
    }
    h.push("verdict".into());
    h.push("seeds needed".into());
    let mut t = Table::new(&h);
    for r in rows {
        let mut v = vec![
            r.level.factor.to_string(),
            format!("{}", r.level.value),
            r.level.shown.clone(),
            if r.level.reference { "yes" } else { "" }.to_string(),
            r.seeds.to_string(),
            num(r.run_time.mean, 2),
            num(r.run_time.std, 2),
        ];
        for (k, (_, _, d)) in QUANTITIES.iter().enumerate() {
            v.push(num(r.values[k].mean, *d + 1));
            v.push(pct(r.diffs[k].mean, 3));
            v.push(pct(r.diffs[k].se(), 3));
            v.push(pct(r.diffs[k].half_width_95(), 3));
            v.push(r.verdicts[k].show(TOLERANCE));
        }
        v.push(r.verdict.show(TOLERANCE));
        v.push(match r.verdict {
            Verdict::Unresolved {
                seeds_needed: Some(n),
            } => n.to_string(),
            _ => String::new(),
        });
        t.push(v);
    }
    t
}

/// The Markdown table: per level the run time and, per quantity, `d̄ ± t·SE` in %.
fn markdown_table(rows: &[LevelStats]) -> Table {
    let mut h = vec![
        "factor".to_string(),
        "setting".into(),
        "seeds".into(),
        "run time (s)".into(),
    ];
    h.extend(QUANTITIES.iter().map(|q| q.1.to_string()));
    h.push("verdict".into());
    let mut t = Table::new(&h);
    for r in rows {
        let mut v = vec![
            r.level.factor.to_string(),
            format!(
                "{}{}",
                r.level.shown,
                if r.level.reference { " (ref)" } else { "" }
            ),
            r.seeds.to_string(),
            num(r.run_time.mean, 1),
        ];
        for (k, (_, _, d)) in QUANTITIES.iter().enumerate() {
            let mean = num(r.values[k].mean, *d);
            v.push(match (r.level.reference, r.diffs[k].mean) {
                (_, None) => mean,
                (true, Some(_)) => mean,
                (false, Some(m)) => {
                    let hw = r.diffs[k]
                        .half_width_95()
                        .map(|h| format!(" ± {:.2}", 100.0 * h))
                        .unwrap_or_default();
                    format!("{mean} ({:+.2}{hw} %)", 100.0 * m)
                }
            });
        }
        v.push(r.verdict.show(TOLERANCE));
        t.push(v);
    }
    t
}

fn write_outputs(
    dir: &Path,
    o: &ConvergenceOptions,
    rows: &[LevelStats],
    failures: &[(String, String)],
) -> Result<()> {
    write_csv(&dir.join("table.csv"), &table(rows))?;
    let factors = factors_of(rows);
    let mut panels = Panels::new(3);
    for f in &factors {
        let fr: Vec<&LevelStats> = rows.iter().filter(|r| r.level.factor == *f).collect();
        let mut p = LinePlot::new(
            format!("{f}: bias vs run time"),
            "run time of the tests (s, mean over seeds)",
            "paired difference from the reference (%)",
        )
        .legend(Legend::TopRight);
        for (k, (key, _, _)) in QUANTITIES.iter().enumerate() {
            let mut pts: Vec<(f64, f64, f64)> = fr
                .iter()
                .filter_map(|r| {
                    let d = r.diffs[k];
                    Some((
                        r.run_time.mean?,
                        100.0 * d.mean?,
                        100.0 * d.half_width_95().unwrap_or(0.0),
                    ))
                })
                .collect();
            if pts.is_empty() {
                continue;
            }
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let name = match *key {
                "ucs" => "UCS",
                "e" => "E",
                "nu" => "ν",
                "ts" => "TS",
                "ci" => "σci",
                "cd" => "σcd",
                "cracks" => "cracks (UCS)",
                _ => "cracks (TS)",
            };
            p = p.with(
                Series::new(
                    name,
                    pts.iter().map(|q| (q.0, q.1)).collect(),
                    colour(k),
                    SeriesStyle::LineAndMarkers,
                )
                .with_y_errors(pts.iter().map(|q| q.2).collect()),
            );
        }
        let tmax = fr
            .iter()
            .filter_map(|r| r.run_time.mean)
            .fold(0.0, f64::max);
        for s in [1.0, -1.0] {
            p = p.with(Series::new(
                if s > 0.0 { "±1 %" } else { "" },
                vec![(0.0, s * 100.0 * TOLERANCE), (tmax, s * 100.0 * TOLERANCE)],
                colour(9),
                SeriesStyle::Line,
            ));
        }
        panels = panels.push(p);
    }
    panels
        .write_png(&dir.join("error_vs_time.png"), 520, 380)
        .map_err(|e| anyhow!("{e}"))?;
    let (d, h) = o.size.dimensions_m();
    let factor_flag = if o.factors.is_empty() {
        String::new()
    } else {
        format!(" --factors {}", o.factors.join(","))
    };
    let mut md = format!(
        "# Bias against run time\n\n`cargo xtask convergence --size {} --seeds {}{factor_flag}`: \
         uniaxial and direct tension tests on {:.0} x {:.0} mm Lac du Bonnet cylinders (seeds 1 to \
         {}), one factor at a time around the study protocol (platens 0.05 m/s, grips 0.01 m/s, \
         time-step factor 0.5, local damping 0.7, no density scaling, skin 0.1 x the mean \
         radius). Each factor's reference is its slowest, finest or most conservative level \
         (damping: 0.7). Seed s is the same specimen at every level, so each level is compared \
         with its reference seed by seed: a cell is the mean over the seeds, then in brackets \
         the mean paired relative difference from the reference and the half-width of its 95 % \
         interval, t(0.975, N - 1) x SE. The verdict is `< 1 %` when every quantity's \
         |difference| + half-width is below 1 %, `> 1 %` when one quantity's |difference| - \
         half-width is above, else unresolved, with the seeds that the paired scatter says \
         would resolve it (none with one seed). Run times are the wall-clock seconds of a \
         level's tests (mean over the seeds), measured with other cases running beside them \
         (one thread each).\n\n",
        o.size.name(),
        o.seeds,
        d * 1e3,
        h * 1e3,
        o.seeds
    );
    md.push_str(&markdown_table(rows).to_markdown());
    md.push_str(&format!(
        "\n## Recommendation (every quantity's bias < {:.0} % with 95 % confidence)\n\n",
        100.0 * TOLERANCE
    ));
    let mut rt = Table::new(&["factor", "recommended", "run time (s)", "note"]);
    for r in recommend(rows) {
        let base = rows
            .iter()
            .find(|b| b.level.factor == r.level.factor && b.level.baseline);
        let others: Vec<String> = rows
            .iter()
            .filter(|x| x.level.factor == r.level.factor && !x.level.reference)
            .map(|x| format!("{}: {}", x.level.shown, x.verdict.show(TOLERANCE)))
            .collect();
        let note = if r.level.reference {
            format!(
                "no faster level resolved below the tolerance ({})",
                others.join("; ")
            )
        } else if r.level.baseline {
            "the study protocol's value".to_string()
        } else {
            format!(
                "the study protocol uses {}",
                base.map(|b| b.level.shown.clone()).unwrap_or_default()
            )
        };
        rt.push(vec![
            r.level.factor.to_string(),
            r.level.shown.clone(),
            num(r.run_time.mean, 1),
            note,
        ]);
    }
    md.push_str(&rt.to_markdown());
    md.push_str(&format!(
        "\n### Per quantity (the fastest level with that bias alone < {:.0} %)\n\n",
        100.0 * TOLERANCE
    ));
    let mut hq = vec!["factor".to_string()];
    hq.extend(QUANTITIES.iter().map(|q| q.1.to_string()));
    let mut qt = Table::new(&hq);
    for (factor, best) in recommend_per_quantity(rows) {
        let mut v = vec![factor.to_string()];
        v.extend(best.iter().map(|b| match b {
            Some(r) if r.level.reference => format!("{} (reference)", r.level.value),
            Some(r) => format!("{}", r.level.value),
            None => String::new(),
        }));
        qt.push(v);
    }
    md.push_str(&qt.to_markdown());
    md.push_str(
        "\nThe resolution levels are other packings of the same seeds: their difference is a \
         change of the model (more particles per grain), not a numerical error that vanishes, \
         and a rock calibrated at one resolution is calibrated for it only. A quantity of \
         brittle failure (UCS, the crack counts) responds to any perturbation of the loading \
         history: its paired scatter over the seeds, not the setting, is what limits the \
         verdict, and the seeds needed say how many specimens would resolve 1 %.\n",
    );
    if !failures.is_empty() {
        md.push_str("\n## Failed cases\n\n");
        for (l, e) in failures {
            md.push_str(&format!("* {l}: {e}\n"));
        }
    }
    md.push_str("\n![error_vs_time.png](error_vs_time.png)\n");
    write_text(&dir.join("convergence.md"), &md)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tests_are_shared_and_every_factor_has_one_reference() {
        let o = ConvergenceOptions::new(SpecimenSize::Small, 2);
        let (cs, levels) = cases(&o).unwrap();
        let n_levels: usize = FACTORS.iter().map(|f| f.levels.len()).sum();
        assert_eq!(levels.len(), n_levels);
        // Per seed: the speed factors one test per level, the others two, minus the shared
        // baseline tests (uniaxial: in platen-speed and the 5 two-test factors; tension: in
        // grip-speed and the 5).
        let tests: usize = FACTORS
            .iter()
            .map(|f| f.levels.len() * if f.tests == Tests::Both { 2 } else { 1 })
            .sum();
        assert_eq!(cs.len(), 2 * (tests - 2 * (FACTORS.len() - 2)));
        let base_u = levels
            .iter()
            .find(|l| l.factor == "platen-speed" && l.value == 0.05)
            .unwrap();
        assert!(base_u.baseline);
        let damping = levels
            .iter()
            .find(|l| l.factor == "damping" && l.value == 0.7)
            .unwrap();
        assert_eq!(damping.cases[1][0], base_u.cases[1][0]);
        assert_eq!(cs[damping.cases[1][0]].label, "baseline uniaxial, seed 2");
        assert_eq!(cs[damping.cases[1][0]].specimen.spec.seed, 2);
        let skin = levels
            .iter()
            .find(|l| l.factor == "neighbour-skin" && l.value == 0.1)
            .unwrap();
        assert_eq!(skin.cases, damping.cases);
        let fast = levels
            .iter()
            .find(|l| l.factor == "platen-speed" && l.value == 0.2)
            .unwrap();
        match cs[fast.cases[0][0]].tests[..] {
            [Protocol::Uniaxial(u)] => assert_eq!(u.platen_speed_m_s, 0.2),
            _ => panic!("one uniaxial test expected"),
        }
        for f in FACTORS {
            assert_eq!(
                levels
                    .iter()
                    .filter(|l| l.factor == f.name && l.reference)
                    .count(),
                1
            );
        }
        let some = ConvergenceOptions {
            factors: vec!["damping".into()],
            ..o.clone()
        };
        assert_eq!(cases(&some).unwrap().1.len(), 4);
        let bad = ConvergenceOptions {
            factors: vec!["speed".into()],
            ..o.clone()
        };
        let e = cases(&bad).unwrap_err().to_string();
        assert!(
            e.contains("`factors`: speed") && e.contains("platen-speed"),
            "{e}"
        );
        let e = cases(&ConvergenceOptions { seeds: 0, ..o })
            .unwrap_err()
            .to_string();
        assert!(e.contains("`seeds`"), "{e}");
    }

    fn stats(value: f64, reference: bool, t: f64, verdict: Verdict) -> LevelStats {
        let none = Paired {
            n: 0,
            mean: None,
            sd: None,
        };
        LevelStats {
            level: Level {
                factor: "platen-speed",
                value,
                shown: String::new(),
                reference,
                baseline: false,
                cases: Vec::new(),
            },
            seeds: 3,
            run_time: Stat::of([Some(t)]),
            values: [Stat::of([None]); 8],
            diffs: [none; 8],
            verdicts: [verdict; 8],
            verdict,
        }
    }

    #[test]
    fn recommendation_takes_the_fastest_level_resolved_below() {
        let un = Verdict::Unresolved {
            seeds_needed: Some(9),
        };
        let rows = vec![
            stats(0.2, false, 1.0, un),
            stats(0.1, false, 2.0, Verdict::Below),
            stats(0.05, false, 3.0, Verdict::Below),
            stats(0.01, true, 8.0, Verdict::Reference),
        ];
        let r = recommend(&rows);
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].level.value, 0.1);
        let rows = vec![
            stats(0.2, false, 1.0, un),
            stats(0.01, true, 8.0, Verdict::Reference),
        ];
        assert_eq!(recommend(&rows)[0].level.value, 0.01);
    }

    /// Level statistics from hand-made case numbers: the paired differences per seed, the
    /// run time and the verdict of every quantity.
    #[test]
    fn level_statistics_pair_the_seeds() {
        let (cs, levels) = cases(&ConvergenceOptions {
            size: SpecimenSize::Tiny,
            seeds: 2,
            factors: vec!["platen-speed".into()],
        })
        .unwrap();
        // Every case is one uniaxial test; UCS of level v at seed s: 100 s (1 + v), E 20 at
        // every level, no TS; run time 1 / v.
        let numbers = |c: &LabCase| -> CaseNumbers {
            let v = match c.tests[..] {
                [Protocol::Uniaxial(u)] => u.platen_speed_m_s,
                _ => unreachable!(),
            };
            let s = c.specimen.spec.seed as f64;
            let mut q = [None; 8];
            q[0] = Some(100.0 * s * (1.0 + v));
            q[1] = Some(20.0);
            CaseNumbers {
                q,
                run_time_s: 1.0 / v,
            }
        };
        let outcomes: Vec<Option<CaseNumbers>> = cs.iter().map(|c| Some(numbers(c))).collect();
        let rows = level_stats(&levels, &outcomes);
        let fast = rows.iter().find(|r| r.level.value == 0.2).unwrap();
        // d_s = (1.2 − 1.01) / 1.01 at both seeds: mean 0.19/1.01, sd 0.
        let d = fast.diffs[0];
        assert_eq!(d.n, 2);
        assert!((d.mean.unwrap() - 0.19 / 1.01).abs() < 1e-12);
        assert!(d.sd.unwrap() < 1e-12);
        assert_eq!(fast.verdicts[0], Verdict::Above);
        assert_eq!(fast.run_time.mean, Some(5.0));
        assert!((fast.values[0].mean.unwrap() - 150.0 * 1.2).abs() < 1e-9);
        // TS was not measured at any platen speed; E is the same at every level.
        assert_eq!(fast.verdicts[3], Verdict::Missing);
        assert_eq!(fast.verdicts[1], Verdict::Below);
        assert_eq!(fast.verdict, Verdict::Above);
        let r = rows.iter().find(|r| r.level.reference).unwrap();
        assert_eq!(r.verdicts[0], Verdict::Reference);
        // The slowest non-reference level: (1.02 − 1.01) / 1.01 ≈ 0.99 % with no scatter: below.
        let slow = rows.iter().find(|r| r.level.value == 0.02).unwrap();
        assert_eq!(slow.verdicts[0], Verdict::Below);
        assert_eq!(recommend(&rows)[0].level.value, 0.02);
        let t = table(&rows);
        assert_eq!(t.rows.len(), 5);
        assert_eq!(t.header.len(), 7 + 5 * 8 + 2);
    }
}
