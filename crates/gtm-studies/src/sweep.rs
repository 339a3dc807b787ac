//! `cargo xtask sweep aspect-ratio | dip-angle | confining`: parameter studies of the textured
//! Lac du Bonnet specimen (Zhao et al. 2021, section 4), several seeds per case.
//!
//! | sweep | cases | tests per case |
//! |---|---|---|
//! | `aspect-ratio` | AR 1, 2, 3 at dip 0 | uniaxial, direct tension |
//! | `dip-angle` | dip 0, 15, …, 90 deg at AR 2 (dip direction 0) | uniaxial, direct tension |
//! | `confining` | σ3 = 0 (uniaxial) and `--confining-mpa` (default 5, 10, 20, 40) at AR 1 | uniaxial or triaxial |
//!
//! Each case × seed is one executor case ([`crate::executor`]): cached, parallel, resumable.
//! Extracted per case: UCS, TS, UCS/TS, E, ν, σci (the report's headline method, the paper's
//! secant-stiffness criterion), σcd, crack counts per category (intra-grain/grain-boundary ×
//! tensile/shear, of the compression test), mineral and contact-class shares of the specimen.
//! Over the seeds: mean and sample standard deviation.
//!
//! Written to `<results>/sweep-<name>[-<size>]/`: `cases.csv` (one row per case and seed),
//! `summary.csv` (mean and spread per parameter value), the figures (`fig14.png`, `fig15.png`,
//! `fig17.png`, `fig18.png`; `envelope.png` and `cracks.png` for `confining`) and `summary.md`
//! (the tables, the paper's numbers and the trend checks against the paper).

use crate::cases::{
    lac_du_bonnet, run_lab_case, specimen_cache_dir, LabCase, LabOutcome, Protocols, SimOverrides,
    SpecimenInputs, SpecimenSize,
};
use crate::executor::{partition, Failures, Study, StudyCase};
use crate::output::{num, slope, write_csv, write_text, Stat, Table};
use anyhow::{anyhow, Result};
use gtm_jobs::lab::Protocol;
use gtm_lab::{Confinement, EnvelopePoint, EnvelopeReport, TriaxialSettings};
use gtm_plot::{colour, Legend, LinePlot, Panels, Series, SeriesStyle};
use gtm_texture::Rock;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// Version of this study's code (part of every key).
pub const VERSION: u32 = 1;

/// Which sweep.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
pub enum SweepKind {
    /// Aspect ratio 1, 2, 3 at dip 0 (Figs. 14, 15, 18).
    AspectRatio,
    /// Dip angle 0–90 deg in 15 deg steps at AR 2 (Figs. 17, 18).
    DipAngle,
    /// Confining stresses for the strength envelope.
    Confining,
}

impl SweepKind {
    /// `aspect-ratio`, `dip-angle`, `confining`.
    pub fn name(self) -> &'static str {
        match self {
            SweepKind::AspectRatio => "aspect-ratio",
            SweepKind::DipAngle => "dip-angle",
            SweepKind::Confining => "confining",
        }
    }

    /// Label of the swept parameter, with its unit.
    fn x_label(self) -> &'static str {
        match self {
            SweepKind::AspectRatio => "aspect ratio",
            SweepKind::DipAngle => "dip angle (deg)",
            SweepKind::Confining => "sigma3 (MPa)",
        }
    }

    fn short(self) -> &'static str {
        match self {
            SweepKind::AspectRatio => "AR",
            SweepKind::DipAngle => "dip",
            SweepKind::Confining => "sigma3",
        }
    }
}

/// What to sweep (serialisable: the manifest of a batch run holds it, [`crate::batch`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepOptions {
    /// The sweep.
    pub kind: SweepKind,
    /// Seeds per case (1, 2, …).
    pub seeds: u64,
    /// Specimen size.
    pub size: SpecimenSize,
    /// Confining stresses of the `confining` sweep \[MPa\] (0 = the uniaxial test).
    pub confining_mpa: Vec<f64>,
    /// The rock (SI; the shipped Lac du Bonnet file unless `--rock` names another).
    pub rock: Rock,
    /// The rock file given with `--rock` (`None`: the shipped one).
    pub rock_file: Option<String>,
    /// Confinement of the triaxial tests of the `confining` sweep (`--membrane`: the flexible
    /// membrane; default the servo wall).
    pub confinement: Confinement,
}

impl SweepOptions {
    /// A sweep of the shipped Lac du Bonnet rock.
    pub fn new(kind: SweepKind, seeds: u64, size: SpecimenSize, confining_mpa: Vec<f64>) -> Self {
        SweepOptions {
            kind,
            seeds,
            size,
            confining_mpa,
            rock: lac_du_bonnet(),
            rock_file: None,
            confinement: Confinement::Wall,
        }
    }
}

/// One case of a sweep: the parameter value, the seed, the lab case.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepCase {
    /// Value of the swept parameter (AR, dip in deg, σ3 in MPa).
    pub x: f64,
    /// Seed of the specimen.
    pub seed: u64,
    /// The lab case.
    pub lab: LabCase,
}

impl StudyCase for SweepCase {
    fn label(&self) -> String {
        self.lab.label.clone()
    }
}

/// The study name: `sweep-<kind>`, with `-<size>` unless the size is `small`,
/// `-<rock file stem>` when a rock file other than the shipped one is swept, and `-membrane`
/// when the triaxial tests confine with the membrane.
pub fn study_name(
    kind: SweepKind,
    size: SpecimenSize,
    rock_file: Option<&str>,
    confinement: Confinement,
) -> String {
    let mut n = match size {
        SpecimenSize::Small => format!("sweep-{}", kind.name()),
        s => format!("sweep-{}-{}", kind.name(), s.name()),
    };
    if let Some(f) = rock_file {
        let stem = std::path::Path::new(f)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("rock");
        n.push('-');
        n.push_str(stem);
    }
    if confinement == Confinement::Membrane {
        n.push_str("-membrane");
    }
    n
}

/// The parameter values of a sweep.
pub fn values(o: &SweepOptions) -> Vec<f64> {
    match o.kind {
        SweepKind::AspectRatio => vec![1.0, 2.0, 3.0],
        SweepKind::DipAngle => (0..=6).map(|k| 15.0 * k as f64).collect(),
        SweepKind::Confining => {
            let mut v = vec![0.0];
            v.extend(o.confining_mpa.iter().copied().filter(|&c| c > 0.0));
            v
        }
    }
}

/// The cases of a sweep (value-major, then seed).
pub fn cases(o: &SweepOptions) -> Vec<SweepCase> {
    let rock = &o.rock;
    let p = Protocols::study(o.size);
    let mut v = Vec::new();
    for x in values(o) {
        for seed in 1..=o.seeds.max(1) {
            let (ar, dip) = match o.kind {
                SweepKind::AspectRatio => (x, 0.0),
                SweepKind::DipAngle => (2.0, x),
                SweepKind::Confining => (1.0, 0.0),
            };
            let tests = match o.kind {
                SweepKind::Confining if x > 0.0 => vec![Protocol::Triaxial(TriaxialSettings {
                    confining_stress_pa: x * 1e6,
                    confinement: o.confinement,
                    ..p.triaxial
                })],
                SweepKind::Confining => vec![Protocol::Uniaxial(p.uniaxial)],
                _ => vec![
                    Protocol::Uniaxial(p.uniaxial),
                    Protocol::DirectTension(p.tension),
                ],
            };
            v.push(SweepCase {
                x,
                seed,
                lab: LabCase {
                    label: format!("{} {}, seed {seed}", o.kind.short(), x),
                    algorithm_version: gtm_texture::ALGORITHM_VERSION,
                    specimen: SpecimenInputs::new(rock, o.size, ar, dip, seed),
                    sim: SimOverrides::default(),
                    tests,
                },
            });
        }
    }
    v
}

/// The numbers of one case.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Row {
    /// Parameter value.
    pub x: f64,
    /// Seed.
    pub seed: u64,
    /// Named quantities (see [`QUANTITIES`]; `None` when not determined).
    pub q: BTreeMap<&'static str, Option<f64>>,
    /// Mineral shares by abbreviation \[%\].
    pub minerals: Vec<(String, f64)>,
    /// Contact-class shares by class name \[%\].
    pub classes: Vec<(String, f64)>,
    /// Run time of the case \[s\].
    pub run_time_s: f64,
}

/// The column header of quantity `q` in a sweep (the peak of a confined test is σ1, not a UCS).
fn header(kind: SweepKind, q: &(&str, &str, usize)) -> String {
    if kind == SweepKind::Confining && q.0 == "ucs" {
        "peak sigma1 (MPa)".to_string()
    } else {
        q.1.to_string()
    }
}

/// The quantities of a row: key, column header, decimals.
pub const QUANTITIES: &[(&str, &str, usize)] = &[
    ("ucs", "UCS (MPa)", 2),
    ("ts", "TS (MPa)", 3),
    ("ratio", "UCS/TS", 2),
    ("e", "E (GPa)", 2),
    ("nu", "nu", 3),
    ("ci", "sigma_ci (MPa)", 2),
    ("cd", "sigma_cd (MPa)", 2),
    ("ci_strain", "eps_a at sigma_ci", 5),
    ("cracks", "cracks", 0),
    ("intra_t", "intra-grain tensile", 0),
    ("intra_s", "intra-grain shear", 0),
    ("bound_t", "grain-boundary tensile", 0),
    ("bound_s", "grain-boundary shear", 0),
    ("ts_cracks", "tension cracks", 0),
    ("inter_grain", "inter-grain contacts (%)", 2),
    ("particles", "particles", 0),
    ("steps", "compression steps", 0),
];

impl Row {
    /// The row of a finished case.
    pub fn of(case: &SweepCase, o: &LabOutcome, run_time_s: f64) -> Self {
        let mut q: BTreeMap<&'static str, Option<f64>> = BTreeMap::new();
        let comp = o.test("uniaxial").or_else(|| o.test("triaxial"));
        let ten = o.test("direct_tension");
        let r = comp.map(|t| &t.report);
        let ucs = r.map(|r| r.peak_stress_mpa);
        let ts = ten.and_then(|t| t.report.tensile_strength_mpa);
        q.insert("ucs", ucs);
        q.insert("ts", ts);
        q.insert(
            "ratio",
            ucs.zip(ts).and_then(|(u, t)| (t > 0.0).then(|| u / t)),
        );
        q.insert("e", r.and_then(|r| r.young_modulus_gpa));
        q.insert("nu", r.and_then(|r| r.poisson_ratio));
        q.insert("ci", r.and_then(|r| r.crack_initiation_stress_mpa));
        q.insert(
            "ci_strain",
            r.and_then(|r| {
                let m = r.crack_initiation_method.as_deref()?;
                r.crack_initiation
                    .iter()
                    .find(|t| t.method == m)
                    .and_then(|t| t.axial_strain)
            }),
        );
        q.insert("cd", r.and_then(|r| r.crack_damage_stress_mpa));
        let c = r.map(|r| &r.cracks);
        q.insert("cracks", c.map(|c| c.total as f64));
        q.insert("intra_t", c.map(|c| c.intra_grain_tensile as f64));
        q.insert("intra_s", c.map(|c| c.intra_grain_shear as f64));
        q.insert("bound_t", c.map(|c| c.grain_boundary_tensile as f64));
        q.insert("bound_s", c.map(|c| c.grain_boundary_shear as f64));
        q.insert("ts_cracks", ten.map(|t| t.report.cracks.total as f64));
        q.insert("inter_grain", Some(o.specimen.inter_grain_percent));
        q.insert("particles", Some(o.specimen.particles as f64));
        q.insert("steps", r.map(|r| r.steps as f64));
        Row {
            x: case.x,
            seed: case.seed,
            q,
            minerals: o.specimen.mineral_percent.clone(),
            classes: o.specimen.class_percent.clone(),
            run_time_s,
        }
    }

    /// A quantity.
    pub fn get(&self, key: &str) -> Option<f64> {
        self.q.get(key).copied().flatten()
    }

    /// Share of the intra-grain class of mineral `abbr` \[%\].
    pub fn intra_share(&self, abbr: &str) -> Option<f64> {
        let name = format!("intra:{abbr}");
        self.classes.iter().find(|c| c.0 == name).map(|c| c.1)
    }

    /// Share of mineral `abbr` \[%\].
    pub fn mineral_share(&self, abbr: &str) -> Option<f64> {
        self.minerals.iter().find(|c| c.0 == abbr).map(|c| c.1)
    }
}

/// Rows grouped by parameter value (in increasing order).
pub fn groups(rows: &[Row]) -> Vec<(f64, Vec<&Row>)> {
    let mut xs: Vec<f64> = rows.iter().map(|r| r.x).collect();
    xs.sort_by(f64::total_cmp);
    xs.dedup();
    xs.into_iter()
        .map(|x| (x, rows.iter().filter(|r| r.x == x).collect()))
        .collect()
}

/// Statistics of a quantity per group: `(x, stat)`.
pub fn stats_of(groups: &[(f64, Vec<&Row>)], f: impl Fn(&Row) -> Option<f64>) -> Vec<(f64, Stat)> {
    groups
        .iter()
        .map(|(x, rs)| (*x, Stat::of(rs.iter().map(|r| f(r)))))
        .collect()
}

/// Run a sweep and write its outputs; returns the rows and the failures `(label, message)`.
///
/// # Errors
/// When the executor or the writing fails.
pub fn run(study: &Study, o: &SweepOptions) -> Result<(Vec<Row>, Failures)> {
    let cs = cases(o);
    let cache = specimen_cache_dir(&study.results_dir);
    let runs = study.run(&cs, |c| run_lab_case(&c.lab, Some(&cache)))?;
    let (ok, failed) = partition(&runs);
    let rows: Vec<Row> = ok.iter().map(|(c, out, t)| Row::of(c, out, *t)).collect();
    let curves: Vec<(f64, crate::cases::Curve)> = ok
        .iter()
        .filter(|(c, _, _)| c.seed == 1)
        .filter_map(|(c, out, _)| {
            out.test("uniaxial")
                .or_else(|| out.test("triaxial"))
                .map(|t| (c.x, t.curve.clone()))
        })
        .collect();
    write_outputs(&study.dir(), o, &rows, &curves, &failed)?;
    Ok((rows, failed))
}

fn minerals_of(rows: &[Row]) -> Vec<String> {
    rows.first()
        .map(|r| r.minerals.iter().map(|m| m.0.clone()).collect())
        .unwrap_or_default()
}

/// `cases.csv`: one row per case and seed.
pub fn cases_table(rows: &[Row], kind: SweepKind) -> Table {
    let minerals = minerals_of(rows);
    let classes: Vec<String> = rows
        .first()
        .map(|r| r.classes.iter().map(|c| c.0.clone()).collect())
        .unwrap_or_default();
    let mut h: Vec<String> = vec![kind.x_label().into(), "seed".into()];
    h.extend(QUANTITIES.iter().map(|q| header(kind, q)));
    h.extend(minerals.iter().map(|m| format!("{m} (vol %)")));
    h.extend(classes.iter().map(|c| format!("{c} (% of contacts)")));
    h.push("run time (s)".into());
    let mut t = Table::new(&h);
    for r in rows {
        let mut v = vec![num(Some(r.x), 1), r.seed.to_string()];
        v.extend(QUANTITIES.iter().map(|q| num(r.get(q.0), q.2)));
        v.extend(minerals.iter().map(|m| num(r.mineral_share(m), 2)));
        v.extend(
            classes
                .iter()
                .map(|c| num(r.classes.iter().find(|k| &k.0 == c).map(|k| k.1), 2)),
        );
        v.push(num(Some(r.run_time_s), 1));
        t.push(v);
    }
    t
}

/// `summary.csv`: mean and standard deviation per parameter value.
pub fn summary_table(rows: &[Row], kind: SweepKind) -> Table {
    let g = groups(rows);
    let minerals = minerals_of(rows);
    let mut h: Vec<String> = vec![kind.x_label().into(), "seeds".into()];
    for q in QUANTITIES {
        h.push(format!("{} mean", header(kind, q)));
        h.push(format!("{} std", header(kind, q)));
    }
    for m in &minerals {
        h.push(format!("{m} (vol %) mean"));
        h.push(format!("intra:{m} (% of contacts) mean"));
    }
    let mut t = Table::new(&h);
    for (x, rs) in &g {
        let mut v = vec![num(Some(*x), 1), rs.len().to_string()];
        for q in QUANTITIES {
            let s = Stat::of(rs.iter().map(|r| r.get(q.0)));
            v.push(num(s.mean, q.2 + 1));
            v.push(num(s.std, q.2 + 1));
        }
        for m in &minerals {
            v.push(num(Stat::of(rs.iter().map(|r| r.mineral_share(m))).mean, 2));
            v.push(num(Stat::of(rs.iter().map(|r| r.intra_share(m))).mean, 2));
        }
        t.push(v);
    }
    t
}

/// The Markdown table of means ± spread (the columns that matter for the paper's figures).
fn markdown_summary(rows: &[Row], kind: SweepKind, keys: &[&str]) -> String {
    let g = groups(rows);
    let mut h = vec![kind.x_label().to_string(), "seeds".into()];
    h.extend(keys.iter().map(|k| {
        QUANTITIES
            .iter()
            .find(|q| q.0 == *k)
            .map(|q| header(kind, q))
            .unwrap_or_else(|| k.to_string())
    }));
    let mut t = Table::new(&h);
    for (x, rs) in &g {
        let mut v = vec![num(Some(*x), 0), rs.len().to_string()];
        for k in keys {
            let d = QUANTITIES.iter().find(|q| q.0 == *k).map_or(2, |q| q.2);
            v.push(Stat::of(rs.iter().map(|r| r.get(k))).show(d));
        }
        t.push(v);
    }
    t.to_markdown()
}

/// A trend check against the paper (the sign of a trend, or a range).
#[derive(Debug, Clone, PartialEq)]
pub struct Trend {
    /// What the paper says.
    pub claim: String,
    /// The model's numbers.
    pub model: String,
    /// `reproduced`, `differs`, `not resolved` (the change is within the seed spread), `n/a`.
    pub verdict: String,
}

/// Changes over the whole range smaller than this fraction of the mean are called flat: the
/// convergence study finds a scatter of a few per cent in the UCS of a small specimen from any
/// perturbation (time step, speed), so smaller changes say nothing about a trend.
pub const FLAT: f64 = 0.02;

/// Check that the mean of `key` changes with x in the direction `sign` (+1 rises, −1 falls):
/// the least-squares slope of the means has that sign; `not resolved` when the change from the
/// first to the last value is smaller than the largest seed spread, `flat` when it is under
/// [`FLAT`] of the mean.
pub fn trend(
    rows: &[Row],
    claim: &str,
    f: impl Fn(&Row) -> Option<f64>,
    sign: f64,
    digits: usize,
) -> Trend {
    let s = stats_of(&groups(rows), f);
    let pts: Vec<(f64, f64)> = s
        .iter()
        .filter_map(|(x, st)| st.mean.map(|m| (*x, m)))
        .collect();
    let model = pts
        .iter()
        .map(|(x, m)| format!("{x}: {m:.digits$}"))
        .collect::<Vec<_>>()
        .join(", ");
    let verdict = match (slope(&pts), pts.first(), pts.last()) {
        (Some(k), Some(a), Some(b)) => {
            let change = (b.1 - a.1).abs();
            let spread = s.iter().filter_map(|(_, st)| st.std).fold(0.0, f64::max);
            let one_seed = s.iter().all(|(_, st)| st.n < 2);
            let scale = pts.iter().map(|p| p.1.abs()).sum::<f64>() / pts.len() as f64;
            let v = if k * sign > 0.0 && spread > 0.0 && change < spread {
                "not resolved (within the seed spread)"
            } else if change <= FLAT * scale {
                "flat (the change over the range is under 2 %)"
            } else if k * sign > 0.0 {
                "reproduced"
            } else {
                "differs"
            };
            if one_seed {
                format!("{v} (1 seed: spread unknown)")
            } else {
                v.to_string()
            }
        }
        _ => "n/a".to_string(),
    };
    Trend {
        claim: claim.to_string(),
        model,
        verdict,
    }
}

/// The trend checks of a sweep.
pub fn trends(rows: &[Row], kind: SweepKind) -> Vec<Trend> {
    let g = |k: &'static str| move |r: &Row| r.get(k);
    match kind {
        SweepKind::AspectRatio => vec![
            trend(
                rows,
                "UCS falls as AR rises (206.8, 201.3, 198.4 MPa)",
                g("ucs"),
                -1.0,
                2,
            ),
            trend(
                rows,
                "TS falls as AR rises (9.8, 9.4, 9.1 MPa)",
                g("ts"),
                -1.0,
                3,
            ),
            trend(
                rows,
                "UCS/TS rises slightly (21.1, 21.4, 21.8)",
                g("ratio"),
                1.0,
                2,
            ),
            trend(
                rows,
                "inter-grain contact share rises (55 % to 60 %)",
                g("inter_grain"),
                1.0,
                1,
            ),
            trend(
                rows,
                "intra-grain tensile cracks rise with AR",
                g("intra_t"),
                1.0,
                0,
            ),
            trend(
                rows,
                "intra-grain shear cracks rise with AR",
                g("intra_s"),
                1.0,
                0,
            ),
            trend(
                rows,
                "grain-boundary tensile cracks rise with AR",
                g("bound_t"),
                1.0,
                0,
            ),
            trend(
                rows,
                "grain-boundary shear cracks rise with AR (the most sensitive type)",
                g("bound_s"),
                1.0,
                0,
            ),
        ],
        SweepKind::DipAngle => vec![
            trend(rows, "TS rises (strongly) with dip", g("ts"), 1.0, 3),
            trend(
                rows,
                "UCS/TS falls with dip (21 at 0 deg to 17 at 90 deg)",
                g("ratio"),
                -1.0,
                2,
            ),
            trend(
                rows,
                "UCS rises with dip (0 deg the weakest)",
                g("ucs"),
                1.0,
                2,
            ),
            trend(
                rows,
                "intra-grain cracks fall with dip",
                |r: &Row| r.get("intra_t").zip(r.get("intra_s")).map(|(a, b)| a + b),
                -1.0,
                0,
            ),
            trend(
                rows,
                "grain-boundary tensile cracks rise with dip",
                g("bound_t"),
                1.0,
                0,
            ),
        ],
        SweepKind::Confining => vec![
            trend(rows, "the peak stress rises with sigma3", g("ucs"), 1.0, 1),
            trend(
                rows,
                "sigma_ci rises with sigma3 (71.1 + 1.1 sigma3)",
                g("ci"),
                1.0,
                1,
            ),
            trend(
                rows,
                "shear cracks rise with sigma3",
                |r: &Row| r.get("intra_s").zip(r.get("bound_s")).map(|(a, b)| a + b),
                1.0,
                0,
            ),
        ],
    }
}

fn mean_series(name: &str, rows: &[Row], f: &dyn Fn(&Row) -> Option<f64>, k: usize) -> Vec<Series> {
    let g = groups(rows);
    let means: Vec<(f64, f64)> = stats_of(&g, f)
        .into_iter()
        .filter_map(|(x, s)| s.mean.map(|m| (x, m)))
        .collect();
    let mut v = vec![Series::new(
        name,
        means,
        colour(k),
        SeriesStyle::LineAndMarkers,
    )];
    let seeds: Vec<(f64, f64)> = rows.iter().filter_map(|r| f(r).map(|y| (r.x, y))).collect();
    if rows.iter().any(|r| r.seed > 1) {
        v.push(Series::new("", seeds, colour(k), SeriesStyle::Markers));
    }
    v
}

fn plot_of(title: &str, x: &str, y: &str, series: Vec<Series>) -> LinePlot {
    let mut p = LinePlot::new(title, x, y).legend(Legend::TopRight);
    p.series = series;
    p
}

/// The paper's numbers: (x, UCS, TS) for the aspect-ratio study (docs/validation.md §1.8).
const PAPER_AR: &[(f64, f64, f64)] = &[(1.0, 206.8, 9.8), (2.0, 201.3, 9.4), (3.0, 198.4, 9.1)];

fn normalised(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    match points.first() {
        Some(&(_, y0)) if y0 != 0.0 => points.iter().map(|&(x, y)| (x, y / y0)).collect(),
        _ => Vec::new(),
    }
}

fn means(rows: &[Row], key: &str) -> Vec<(f64, f64)> {
    stats_of(&groups(rows), |r| r.get(key))
        .into_iter()
        .filter_map(|(x, s)| s.mean.map(|m| (x, m)))
        .collect()
}

fn write_figures(
    dir: &Path,
    o: &SweepOptions,
    rows: &[Row],
    curves: &[(f64, crate::cases::Curve)],
) -> Result<Vec<String>> {
    let kind = o.kind;
    let xl = &kind.x_label().replace("sigma3", "σ3");
    let mut written = Vec::new();
    let png = |name: &str, p: &Panels, written: &mut Vec<String>| -> Result<()> {
        p.write_png(&dir.join(name), 560, 400)
            .map_err(|e| anyhow!("{e}"))?;
        written.push(name.to_string());
        Ok(())
    };
    // Stress-strain curves (seed 1), Fig. 14(a).
    let mut curve_plot = LinePlot::new(
        "(a) axial stress against axial (right), volumetric and lateral strain (left), seed 1",
        "strain (%, contraction positive)",
        "axial stress (MPa)",
    )
    .legend(Legend::TopLeft);
    for (k, (x, c)) in curves.iter().enumerate() {
        let pct = |v: &[f64]| v.iter().map(|e| 100.0 * e).collect::<Vec<_>>();
        curve_plot = curve_plot
            .with(Series::from_xy(
                format!("{} {x}", kind.short()),
                &pct(&c.axial_strain),
                &c.stress_mpa,
                colour(k),
                SeriesStyle::Line,
            ))
            .with(Series::from_xy(
                "",
                &pct(&c.volumetric_strain),
                &c.stress_mpa,
                colour(k),
                SeriesStyle::Line,
            ))
            .with(Series::from_xy(
                "",
                &pct(&c.lateral_strain),
                &c.stress_mpa,
                colour(k),
                SeriesStyle::Line,
            ));
    }
    let cracks = plot_of(
        "crack counts of the compression test (mean; dots: seeds)",
        xl,
        "cracks",
        [
            ("intra-grain tensile", "intra_t"),
            ("intra-grain shear", "intra_s"),
            ("grain-boundary tensile", "bound_t"),
            ("grain-boundary shear", "bound_s"),
            ("total", "cracks"),
        ]
        .iter()
        .enumerate()
        .flat_map(|(k, (n, key))| mean_series(n, rows, &|r| r.get(key), k))
        .collect(),
    );
    let strength = |key: &'static str, title: &str, y: &str, k: usize| {
        plot_of(
            title,
            xl,
            y,
            mean_series("model (mean; dots: seeds)", rows, &move |r| r.get(key), k),
        )
    };
    let minerals = minerals_of(rows);
    let mineral_plot = plot_of(
        "(a) mineral shares (vol %)",
        xl,
        "share (%)",
        minerals
            .iter()
            .enumerate()
            .flat_map(|(k, m)| mean_series(m, rows, &|r| r.mineral_share(m), k))
            .collect(),
    );
    let mut class_series: Vec<Series> = minerals
        .iter()
        .enumerate()
        .flat_map(|(k, m)| mean_series(&format!("intra:{m}"), rows, &|r| r.intra_share(m), k))
        .collect();
    class_series.extend(mean_series(
        "inter-grain",
        rows,
        &|r| r.get("inter_grain"),
        minerals.len(),
    ));
    let class_plot = plot_of(
        "(b) contact-class shares (% of bonded contacts)",
        xl,
        "share (%)",
        class_series,
    );
    let shares = Panels::new(2).push(mineral_plot).push(class_plot);
    match kind {
        SweepKind::AspectRatio | SweepKind::DipAngle => {
            let ucs = strength("ucs", "(b) UCS", "UCS (MPa)", 0);
            let ts = strength("ts", "(c) tensile strength (direct tension)", "TS (MPa)", 1);
            let ratio = strength("ratio", "(d) UCS/TS", "UCS/TS", 2);
            if kind == SweepKind::AspectRatio {
                let fig14 = Panels::new(2)
                    .push(curve_plot)
                    .push(ucs)
                    .push(ts)
                    .push(ratio);
                png("fig14.png", &fig14, &mut written)?;
                let u: Vec<(f64, f64)> = PAPER_AR.iter().map(|p| (p.0, p.1)).collect();
                let t: Vec<(f64, f64)> = PAPER_AR.iter().map(|p| (p.0, p.2)).collect();
                let rel = plot_of(
                    "(b) UCS and TS relative to AR 1: model and Zhao et al. 2021",
                    xl,
                    "relative to AR 1",
                    vec![
                        Series::new(
                            "UCS model",
                            normalised(&means(rows, "ucs")),
                            colour(0),
                            SeriesStyle::LineAndMarkers,
                        ),
                        Series::new("UCS paper", normalised(&u), colour(0), SeriesStyle::Markers),
                        Series::new(
                            "TS model",
                            normalised(&means(rows, "ts")),
                            colour(1),
                            SeriesStyle::LineAndMarkers,
                        ),
                        Series::new("TS paper", normalised(&t), colour(1), SeriesStyle::Markers),
                    ],
                );
                let fig15 = Panels::new(2).push(cracks).push(rel);
                png("fig15.png", &fig15, &mut written)?;
            } else {
                let paper_ratio = Series::new(
                    "paper",
                    vec![(0.0, 21.0), (90.0, 17.0)],
                    colour(5),
                    SeriesStyle::Markers,
                );
                let ratio = ratio.with(paper_ratio);
                let fig17 = Panels::new(2).push(cracks).push(ucs).push(ts).push(ratio);
                png("fig17.png", &fig17, &mut written)?;
                let curves = Panels::new(1).push(curve_plot);
                png("curves.png", &curves, &mut written)?;
            }
            png("fig18.png", &shares, &mut written)?;
        }
        SweepKind::Confining => {
            let env = envelope(rows);
            let mut p = plot_of(
                "strength envelope: peak, σcd, σci (mean; dots: seeds)",
                "σ3 (MPa)",
                "σ1 (MPa)",
                Vec::new(),
            )
            .legend(Legend::TopLeft);
            for (k, (n, key)) in [("peak", "ucs"), ("σcd", "cd"), ("σci", "ci")]
                .iter()
                .enumerate()
            {
                p.series.extend(mean_series(n, rows, &|r| r.get(key), k));
            }
            if let Some(hb) = &env.peak.hoek_brown_s_fixed {
                let hi = rows.iter().map(|r| r.x).fold(0.0, f64::max);
                let pts: Vec<(f64, f64)> = (0..=40)
                    .filter_map(|i| {
                        let s3 = hi * i as f64 / 40.0;
                        hb.sigma1_mpa(s3).map(|s1| (s3, s1))
                    })
                    .collect();
                p.series.push(Series::new(
                    format!("Hoek-Brown s = 1 (m = {:.1})", hb.m),
                    pts,
                    colour(4),
                    SeriesStyle::Line,
                ));
            }
            png(
                "envelope.png",
                &Panels::new(2).push(p).push(cracks),
                &mut written,
            )?;
            let curves = Panels::new(1).push(curve_plot);
            png("curves.png", &curves, &mut written)?;
        }
    }
    Ok(written)
}

/// The strength envelope of a `confining` sweep over the means per σ3.
pub fn envelope(rows: &[Row]) -> EnvelopeReport {
    let points: Vec<EnvelopePoint> = groups(rows)
        .iter()
        .filter_map(|(x, rs)| {
            Some(EnvelopePoint {
                confining_stress_mpa: *x,
                peak_stress_mpa: Stat::of(rs.iter().map(|r| r.get("ucs"))).mean?,
                crack_damage_stress_mpa: Stat::of(rs.iter().map(|r| r.get("cd"))).mean,
                crack_initiation_stress_mpa: Stat::of(rs.iter().map(|r| r.get("ci"))).mean,
            })
        })
        .collect();
    EnvelopeReport::fit(&points)
}

fn write_outputs(
    dir: &Path,
    o: &SweepOptions,
    rows: &[Row],
    curves: &[(f64, crate::cases::Curve)],
    failed: &[(String, String)],
) -> Result<()> {
    let kind = o.kind;
    write_csv(&dir.join("cases.csv"), &cases_table(rows, kind))?;
    write_csv(&dir.join("summary.csv"), &summary_table(rows, kind))?;
    let figures = if rows.is_empty() {
        Vec::new()
    } else {
        write_figures(dir, o, rows, curves)?
    };
    let (d, h) = o.size.dimensions_m();
    let mut md = format!(
        "# Sweep: {}\n\n`cargo xtask sweep {} --seeds {} --size {}{}{}`: {:.0} x {:.0} mm cylinders of \
         {}, {} case(s) finished, {} failed. Values are mean ± sample standard deviation over \
         the seeds; sigma_ci is the report's headline method (secant stiffness, Zhao Eq. 9); crack \
         counts are of the compression test.\n\n",
        kind.name(),
        kind.name(),
        o.seeds,
        o.size.name(),
        o.rock_file
            .as_ref()
            .map(|f| format!(" --rock {f}"))
            .unwrap_or_default(),
        if o.confinement == Confinement::Membrane {
            " --membrane"
        } else {
            ""
        },
        d * 1e3,
        h * 1e3,
        o.rock.name,
        rows.len(),
        failed.len()
    );
    let keys: &[&str] = match kind {
        SweepKind::Confining => &[
            "ucs", "e", "nu", "ci", "cd", "cracks", "intra_t", "intra_s", "bound_t", "bound_s",
        ],
        _ => &[
            "ucs",
            "ts",
            "ratio",
            "e",
            "nu",
            "ci",
            "cd",
            "cracks",
            "intra_t",
            "intra_s",
            "bound_t",
            "bound_s",
            "inter_grain",
        ],
    };
    md.push_str(&markdown_summary(rows, kind, keys));
    md.push_str("\n## Trends against the paper\n\n");
    let mut t = Table::new(&["paper", "model (means)", "verdict"]);
    for tr in trends(rows, kind) {
        t.push(vec![tr.claim, tr.model, tr.verdict]);
    }
    md.push_str(&t.to_markdown());
    if kind == SweepKind::Confining && !rows.is_empty() {
        let env = envelope(rows);
        md.push_str("\n## Envelope (means per sigma3)\n\n");
        let mut t = Table::new(&["threshold", "fit", "sigma_c (MPa)", "m", "s", "R^2"]);
        for (name, f) in [("peak", &env.peak), ("sigma_cd", &env.crack_damage)] {
            for hb in [&f.hoek_brown_s_fixed, &f.hoek_brown_s_free]
                .into_iter()
                .flatten()
            {
                t.push(vec![
                    name.into(),
                    format!("Hoek-Brown {}", hb.mode),
                    num(Some(hb.sigma_c_mpa), 1),
                    num(Some(hb.m), 2),
                    num(Some(hb.s), 3),
                    num(Some(hb.r_squared), 4),
                ]);
            }
        }
        if let Some(l) = &env.crack_initiation.linear {
            t.push(vec![
                "sigma_ci".into(),
                format!("linear {:.1} + {:.2} sigma3", l.intercept_mpa, l.slope),
                String::new(),
                String::new(),
                String::new(),
                num(Some(l.r_squared), 4),
            ]);
        }
        md.push_str(&t.to_markdown());
        md.push_str("\nPaper (Eq. 11): peak sigma_c 206 MPa, m 29, s 1; sigma_cd 206, 16, 0.6; sigma_ci = 71.1 + 1.1 sigma3.\n");
    }
    if !failed.is_empty() {
        md.push_str("\n## Failed cases\n\n");
        for (l, e) in failed {
            md.push_str(&format!("* {l}: {e}\n"));
        }
    }
    md.push_str("\n## Files\n\n`cases.csv` (every case and seed, with mineral and contact-class shares), `summary.csv` (mean and std per value)");
    for f in &figures {
        md.push_str(&format!(", `{f}`"));
    }
    md.push_str(".\n");
    for f in &figures {
        md.push_str(&format!("\n![{f}]({f})\n"));
    }
    write_text(&dir.join("summary.md"), &md)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(x: f64, seed: u64, ucs: f64) -> Row {
        let mut q = BTreeMap::new();
        q.insert("ucs", Some(ucs));
        Row {
            x,
            seed,
            q,
            ..Default::default()
        }
    }

    #[test]
    fn case_lists_follow_the_issue() {
        let o = SweepOptions::new(SweepKind::AspectRatio, 2, SpecimenSize::Small, vec![]);
        let c = cases(&o);
        assert_eq!(c.len(), 6);
        assert_eq!(c[0].lab.specimen.spec.aspect_ratio, Some(1.0));
        assert_eq!(c[5].lab.specimen.spec.aspect_ratio, Some(3.0));
        assert_eq!(c[5].seed, 2);
        assert_eq!(c[0].lab.tests.len(), 2);
        let dip = values(&SweepOptions {
            kind: SweepKind::DipAngle,
            ..o.clone()
        });
        assert_eq!(dip, vec![0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0]);
        let conf = cases(&SweepOptions {
            kind: SweepKind::Confining,
            seeds: 1,
            confining_mpa: vec![0.0, 10.0, 20.0],
            ..o.clone()
        });
        assert_eq!(conf.len(), 3);
        assert!(matches!(conf[0].lab.tests[0], Protocol::Uniaxial(_)));
        match conf[2].lab.tests[0] {
            Protocol::Triaxial(t) => {
                assert_eq!(t.confining_stress_pa, 20e6);
                assert_eq!(t.confinement, Confinement::Wall);
            }
            _ => panic!("triaxial expected"),
        }
        let membrane = cases(&SweepOptions {
            kind: SweepKind::Confining,
            seeds: 1,
            confining_mpa: vec![10.0],
            confinement: Confinement::Membrane,
            ..o.clone()
        });
        match membrane[1].lab.tests[0] {
            Protocol::Triaxial(t) => assert_eq!(t.confinement, Confinement::Membrane),
            _ => panic!("triaxial expected"),
        }
        assert_eq!(
            study_name(
                SweepKind::Confining,
                SpecimenSize::Tiny,
                None,
                Confinement::Membrane
            ),
            "sweep-confining-tiny-membrane"
        );
        assert_eq!(
            study_name(
                SweepKind::DipAngle,
                SpecimenSize::Small,
                None,
                Confinement::Wall
            ),
            "sweep-dip-angle"
        );
        assert_eq!(
            study_name(
                SweepKind::DipAngle,
                SpecimenSize::Tiny,
                None,
                Confinement::Wall
            ),
            "sweep-dip-angle-tiny"
        );
        assert_eq!(
            study_name(
                SweepKind::AspectRatio,
                SpecimenSize::Small,
                Some("x/ldb_calibrated.ron"),
                Confinement::Wall
            ),
            "sweep-aspect-ratio-ldb_calibrated"
        );
        // The shipped rock's cases keep their keys: the rock in them is the shipped one.
        assert_eq!(
            c[0].lab.specimen.rock,
            SpecimenSize::Small.rock(lac_du_bonnet())
        );
    }

    #[test]
    fn trends_and_spread() {
        let rows = vec![row(1.0, 1, 50.0), row(2.0, 1, 48.0), row(3.0, 1, 47.0)];
        assert_eq!(
            trend(&rows, "", |r| r.get("ucs"), -1.0, 1).verdict,
            "reproduced (1 seed: spread unknown)"
        );
        assert_eq!(
            trend(&rows, "", |r| r.get("ucs"), 1.0, 1).verdict,
            "differs (1 seed: spread unknown)"
        );
        let noisy = vec![
            row(1.0, 1, 50.0),
            row(1.0, 2, 40.0),
            row(3.0, 1, 46.0),
            row(3.0, 2, 42.0),
        ];
        let t = trend(&noisy, "", |r| r.get("ucs"), -1.0, 1);
        assert!(t.verdict.starts_with("not resolved"), "{t:?}");
        let flat = vec![row(1.0, 1, 50.0), row(2.0, 1, 50.5), row(3.0, 1, 49.8)];
        let t = trend(&flat, "", |r| r.get("ucs"), -1.0, 1);
        assert!(t.verdict.starts_with("flat"), "{t:?}");
        let g = groups(&noisy);
        assert_eq!(g.len(), 2);
        assert_eq!(g[0].1.len(), 2);
        let s = summary_table(&noisy, SweepKind::AspectRatio);
        assert_eq!(s.rows.len(), 2);
        assert_eq!(s.rows[0][2], "45.000");
    }
}
