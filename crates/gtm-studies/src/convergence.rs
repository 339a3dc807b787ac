//! `cargo xtask convergence`: error against run time for the uniaxial and direct-tension tests.
//!
//! One factor at a time around the study protocol ([`Protocols::study`], time-step factor 0.5,
//! local damping 0.7, no density scaling, the size's `R_min`), each factor with its own
//! reference, the slowest or finest of its levels:
//!
//! | factor | levels | reference |
//! |---|---|---|
//! | `loading-rate` | platen and grip speeds × 4, 2, 1, 0.5, 0.25 | × 0.25 (slowest) |
//! | `timestep-factor` | 0.9, 0.7, 0.5, 0.35, 0.25 | 0.25 (smallest step) |
//! | `damping` | local damping 0.3, 0.5, 0.7, 0.9 | 0.7 (the calibrated value: damping has no converged limit, it is part of the model) |
//! | `density-scaling` | off, on | off |
//! | `resolution` | `R_min` × 1.43, 1.2, 1 | × 1 (finest) |
//!
//! Every case is a uniaxial and a direct tension test on the same specimen (seed 1; the
//! resolution levels are other specimens). The run time of a case is the wall-clock time of its
//! two tests (not the generation). For every level: the relative errors of UCS, E, ν, TS and the
//! crack count of the uniaxial test against the factor's reference, and the largest of them.
//! The recommendation per factor is the fastest level whose every error is below
//! [`TOLERANCE`] (the reference itself if no other level is).
//!
//! Written to `<results>/convergence[-<size>]/`: `table.csv`, `convergence.md` and
//! `error_vs_time.png`.

use crate::cases::{
    lac_du_bonnet, run_lab_case, specimen_cache_dir, LabCase, LabOutcome, Protocols, SimOverrides,
    SpecimenInputs, SpecimenSize,
};
use crate::executor::Study;
use crate::output::{num, write_csv, write_text, Table};
use anyhow::{anyhow, Result};
use gtm_jobs::lab::Protocol;
use gtm_plot::{colour, Legend, LinePlot, Panels, Series, SeriesStyle};
use std::path::Path;

/// Version of this study's code (part of every key).
pub const VERSION: u32 = 1;
/// The error every quantity must stay under for a level to be recommended.
pub const TOLERANCE: f64 = 0.01;

/// One level of one factor.
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// Factor name.
    pub factor: &'static str,
    /// The level's value (speed multiplier, factor, damping, 0/1, `R_min` multiplier).
    pub value: f64,
    /// What the value means, for tables.
    pub shown: String,
    /// The factor's reference level.
    pub reference: bool,
    /// The study protocol's level (the shared baseline case).
    pub baseline: bool,
    /// Index of its case in the deduplicated case list.
    pub case: usize,
}

/// The factors: name, levels, reference level.
pub const FACTORS: &[(&str, &[f64], f64)] = &[
    ("loading-rate", &[4.0, 2.0, 1.0, 0.5, 0.25], 0.25),
    ("timestep-factor", &[0.9, 0.7, 0.5, 0.35, 0.25], 0.25),
    ("damping", &[0.3, 0.5, 0.7, 0.9], 0.7),
    ("density-scaling", &[0.0, 1.0], 0.0),
    ("resolution", &[1.43, 1.2, 1.0], 1.0),
];

/// The study name: `convergence`, with `-<size>` unless the size is `small`.
pub fn study_name(size: SpecimenSize) -> String {
    match size {
        SpecimenSize::Small => "convergence".into(),
        s => format!("convergence-{}", s.name()),
    }
}

/// The cases (deduplicated: the baseline is shared by every factor) and the levels.
pub fn cases(size: SpecimenSize) -> (Vec<LabCase>, Vec<Level>) {
    let rock = lac_du_bonnet();
    let base_p = Protocols::study(size);
    let base_specimen = SpecimenInputs::new(&rock, size, 1.0, 0.0, 1);
    let r_min = base_specimen.rock.packing.radius_min;
    let mut list: Vec<LabCase> = Vec::new();
    let mut levels = Vec::new();
    for &(factor, values, reference) in FACTORS {
        for &v in values {
            let mut p = base_p;
            let mut sim = SimOverrides::default();
            let mut specimen = base_specimen.clone();
            let shown = match factor {
                "loading-rate" => {
                    p.uniaxial.platen_speed_m_s *= v;
                    p.tension.grip_speed_m_s *= v;
                    format!(
                        "platens {:.4} m/s, grips {:.4} m/s",
                        p.uniaxial.platen_speed_m_s, p.tension.grip_speed_m_s
                    )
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
                _ => {
                    specimen.rock.packing.radius_min = r_min * v;
                    format!("R_min {:.3} mm", r_min * v * 1e3)
                }
            };
            let baseline =
                p == base_p && sim == SimOverrides::default() && specimen == base_specimen;
            let case = LabCase {
                label: if baseline {
                    "baseline".to_string()
                } else {
                    format!("{factor} {v}")
                },
                algorithm_version: gtm_texture::ALGORITHM_VERSION,
                specimen,
                sim,
                tests: vec![
                    Protocol::Uniaxial(p.uniaxial),
                    Protocol::DirectTension(p.tension),
                ],
            };
            let k = match list.iter().position(|c| *c == case) {
                Some(k) => k,
                None => {
                    list.push(case);
                    list.len() - 1
                }
            };
            levels.push(Level {
                factor,
                value: v,
                shown,
                reference: v == reference,
                baseline,
                case: k,
            });
        }
    }
    (list, levels)
}

/// The compared quantities: name, value of an outcome.
pub fn quantities(o: &LabOutcome) -> [(&'static str, Option<f64>); 5] {
    let u = o.test("uniaxial").map(|t| &t.report);
    let t = o.test("direct_tension").map(|t| &t.report);
    [
        ("UCS", u.map(|r| r.peak_stress_mpa)),
        ("E", u.and_then(|r| r.young_modulus_gpa)),
        ("nu", u.and_then(|r| r.poisson_ratio)),
        ("TS", t.and_then(|r| r.tensile_strength_mpa)),
        ("cracks", u.map(|r| r.cracks.total as f64)),
    ]
}

/// Run time of the tests of an outcome \[s\].
pub fn test_time(o: &LabOutcome) -> f64 {
    o.tests.iter().map(|t| t.report.run_time_s).sum()
}

/// One row of the table.
#[derive(Debug, Clone, PartialEq)]
pub struct ErrorRow {
    /// The level.
    pub level: Level,
    /// Run time of the two tests \[s\].
    pub run_time_s: Option<f64>,
    /// Values of the quantities.
    pub values: [(&'static str, Option<f64>); 5],
    /// Relative errors against the factor's reference.
    pub errors: [Option<f64>; 5],
    /// The largest error (`None` if one is missing).
    pub max_error: Option<f64>,
}

/// Errors of every level against its factor's reference.
pub fn error_rows(levels: &[Level], outcomes: &[Option<LabOutcome>]) -> Vec<ErrorRow> {
    levels
        .iter()
        .map(|l| {
            let o = outcomes[l.case].as_ref();
            let values = o.map(quantities).unwrap_or([
                ("UCS", None),
                ("E", None),
                ("nu", None),
                ("TS", None),
                ("cracks", None),
            ]);
            let reference = levels
                .iter()
                .find(|r| r.factor == l.factor && r.reference)
                .and_then(|r| outcomes[r.case].as_ref())
                .map(quantities);
            let mut errors = [None; 5];
            if let Some(rf) = reference {
                for k in 0..5 {
                    errors[k] = match (values[k].1, rf[k].1) {
                        (Some(v), Some(r)) if r != 0.0 => Some((v - r).abs() / r.abs()),
                        (Some(v), Some(_)) => Some(if v == 0.0 { 0.0 } else { f64::INFINITY }),
                        _ => None,
                    };
                }
            }
            let max_error = errors.iter().try_fold(0.0f64, |m, e| e.map(|e| m.max(e)));
            ErrorRow {
                level: l.clone(),
                run_time_s: o.map(test_time),
                values,
                errors,
                max_error,
            }
        })
        .collect()
}

/// The recommended level of each factor: the fastest one with every error under
/// [`TOLERANCE`] (the reference when none is faster).
pub fn recommend(rows: &[ErrorRow]) -> Vec<&ErrorRow> {
    let mut out = Vec::new();
    for &(factor, _, _) in FACTORS {
        let ok = rows
            .iter()
            .filter(|r| r.level.factor == factor)
            .filter(|r| r.level.reference || r.max_error.is_some_and(|e| e < TOLERANCE))
            .filter(|r| r.run_time_s.is_some())
            .min_by(|a, b| a.run_time_s.unwrap().total_cmp(&b.run_time_s.unwrap()));
        if let Some(r) = ok {
            out.push(r);
        }
    }
    out
}

/// Names of the compared quantities, in the order of [`quantities`].
pub const QUANTITY_NAMES: [&str; 5] = ["UCS", "E", "nu", "TS", "cracks"];

/// Per factor and quantity: the fastest level whose error in that quantity alone is under
/// [`TOLERANCE`] (the reference when none is faster).
pub fn recommend_per_quantity(rows: &[ErrorRow]) -> Vec<(&'static str, [Option<&ErrorRow>; 5])> {
    FACTORS
        .iter()
        .map(|&(factor, _, _)| {
            let mut best: [Option<&ErrorRow>; 5] = [None; 5];
            for (k, b) in best.iter_mut().enumerate() {
                *b = rows
                    .iter()
                    .filter(|r| r.level.factor == factor && r.run_time_s.is_some())
                    .filter(|r| r.level.reference || r.errors[k].is_some_and(|e| e < TOLERANCE))
                    .min_by(|a, b| a.run_time_s.unwrap().total_cmp(&b.run_time_s.unwrap()));
            }
            (factor, best)
        })
        .collect()
}

/// Run the study and write its outputs; returns the rows.
///
/// # Errors
/// When the executor or the writing fails.
pub fn run(study: &Study, size: SpecimenSize) -> Result<Vec<ErrorRow>> {
    let (cs, levels) = cases(size);
    let cache = specimen_cache_dir(&study.results_dir);
    let runs = study.run(&cs, |c| run_lab_case(c, Some(&cache)))?;
    let outcomes: Vec<Option<LabOutcome>> = runs
        .iter()
        .map(|r| r.as_ref().and_then(|r| r.file.outcome.finished().cloned()))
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
    let rows = error_rows(&levels, &outcomes);
    write_outputs(&study.dir(), size, &rows, &failures)?;
    Ok(rows)
}

fn pct(e: Option<f64>) -> String {
    num(e.map(|e| 100.0 * e), 2)
}

/// The table (CSV and Markdown share it).
pub fn table(rows: &[ErrorRow]) -> Table {
    let mut t = Table::new(&[
        "factor",
        "level",
        "setting",
        "reference",
        "run time (s)",
        "UCS (MPa)",
        "E (GPa)",
        "nu",
        "TS (MPa)",
        "cracks",
        "err UCS (%)",
        "err E (%)",
        "err nu (%)",
        "err TS (%)",
        "err cracks (%)",
        "max err (%)",
    ]);
    for r in rows {
        let mut v = vec![
            r.level.factor.to_string(),
            format!("{}", r.level.value),
            r.level.shown.clone(),
            if r.level.reference { "yes" } else { "" }.to_string(),
            num(r.run_time_s, 1),
        ];
        for (k, d) in [2usize, 2, 3, 3, 0].iter().enumerate() {
            v.push(num(r.values[k].1, *d));
        }
        for e in r.errors {
            v.push(pct(e));
        }
        v.push(pct(r.max_error));
        t.push(v);
    }
    t
}

fn write_outputs(
    dir: &Path,
    size: SpecimenSize,
    rows: &[ErrorRow],
    failures: &[(String, String)],
) -> Result<()> {
    let t = table(rows);
    write_csv(&dir.join("table.csv"), &t)?;
    // Plot: max error (and each quantity's error) against run time, one panel per factor.
    let mut panels = Panels::new(3);
    for &(factor, _, _) in FACTORS {
        let fr: Vec<&ErrorRow> = rows
            .iter()
            .filter(|r| r.level.factor == factor && !r.level.reference)
            .collect();
        let mut p = LinePlot::new(
            format!("{factor}: error vs run time"),
            "run time of UCS + TS (s)",
            "error against the reference (%)",
        )
        .legend(Legend::TopRight);
        for (k, q) in QUANTITY_NAMES.iter().enumerate() {
            let mut pts: Vec<(f64, f64)> = fr
                .iter()
                .filter_map(|r| Some((r.run_time_s?, 100.0 * r.errors[k]?)))
                .collect();
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let name = if *q == "nu" { "ν" } else { q };
            p = p.with(Series::new(
                name,
                pts,
                colour(k),
                SeriesStyle::LineAndMarkers,
            ));
        }
        let tmax = fr.iter().filter_map(|r| r.run_time_s).fold(0.0, f64::max);
        p = p.with(Series::new(
            "1 %",
            vec![(0.0, 100.0 * TOLERANCE), (tmax, 100.0 * TOLERANCE)],
            colour(7),
            SeriesStyle::Line,
        ));
        panels = panels.push(p);
    }
    panels
        .write_png(&dir.join("error_vs_time.png"), 520, 380)
        .map_err(|e| anyhow!("{e}"))?;
    let rec = recommend(rows);
    let (d, h) = size.dimensions_m();
    let mut md = format!(
        "# Error against run time\n\n`cargo xtask convergence --size {}`: uniaxial and direct tension on a \
         {:.0} x {:.0} mm Lac du Bonnet cylinder (seed 1), one factor at a time around the study \
         protocol (platens 0.05 m/s, grips 0.01 m/s, time-step factor 0.5, local damping 0.7, no \
         density scaling). Each factor's reference is its slowest or finest level (damping: 0.7). \
         Errors are relative to the reference; run times are wall-clock seconds of the two tests, \
         measured with other cases running beside them (one thread each).\n\n",
        size.name(),
        d * 1e3,
        h * 1e3
    );
    md.push_str(&t.to_markdown());
    md.push_str(&format!(
        "\n## Recommendation (every error < {:.0} %)\n\n",
        100.0 * TOLERANCE
    ));
    let mut rt = Table::new(&[
        "factor",
        "recommended",
        "run time (s)",
        "max err (%)",
        "note",
    ]);
    for r in &rec {
        let base = rows
            .iter()
            .find(|b| b.level.factor == r.level.factor && b.level.baseline);
        let note = if r.level.reference {
            "no faster level stays under the tolerance: keep the reference".to_string()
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
            num(r.run_time_s, 1),
            pct(r.max_error),
            note,
        ]);
    }
    md.push_str(&rt.to_markdown());
    md.push_str(&format!(
        "\n### Per quantity (the fastest level with that error alone < {:.0} %)\n\n",
        100.0 * TOLERANCE
    ));
    let mut h = vec!["factor".to_string()];
    h.extend(QUANTITY_NAMES.iter().map(|q| q.to_string()));
    let mut qt = Table::new(&h);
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
        "\nA quantity whose error jumps about without a trend as the setting approaches the \
         reference (UCS and the crack count on small specimens) is limited by the sensitivity of \
         brittle failure to any perturbation, not by the setting: a different time step or \
         speed changes which bond breaks first. Its noise floor is the scatter of the levels \
         nearest the reference; several seeds per level would measure it.\n",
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
    fn the_baseline_is_shared_and_every_factor_has_one_reference() {
        let (cs, levels) = cases(SpecimenSize::Small);
        let n_levels: usize = FACTORS.iter().map(|f| f.1.len()).sum();
        assert_eq!(levels.len(), n_levels);
        // The baseline appears once per factor but is one case.
        assert_eq!(cs.len(), n_levels - (FACTORS.len() - 1));
        assert_eq!(
            cs[levels
                .iter()
                .find(|l| l.factor == "damping" && l.value == 0.7)
                .unwrap()
                .case]
                .label,
            "baseline"
        );
        for f in FACTORS {
            assert_eq!(
                levels
                    .iter()
                    .filter(|l| l.factor == f.0 && l.reference)
                    .count(),
                1
            );
        }
    }

    #[test]
    fn recommendation_takes_the_fastest_level_under_the_tolerance() {
        let mk = |value: f64, reference: bool, t: f64, e: f64| ErrorRow {
            level: Level {
                factor: "loading-rate",
                value,
                shown: String::new(),
                reference,
                baseline: false,
                case: 0,
            },
            run_time_s: Some(t),
            values: [
                ("UCS", None),
                ("E", None),
                ("nu", None),
                ("TS", None),
                ("cracks", None),
            ],
            errors: [Some(e); 5],
            max_error: Some(e),
        };
        let rows = vec![
            mk(4.0, false, 1.0, 0.05),
            mk(2.0, false, 2.0, 0.005),
            mk(0.25, true, 8.0, 0.0),
        ];
        let r = recommend(&rows);
        assert_eq!(r.len(), 1);
        assert_eq!(r[0].level.value, 2.0);
    }
}
