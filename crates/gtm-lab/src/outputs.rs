//! What a finished test shows, described for the writers of its run directory (no I/O here):
//! its own columns of `history.csv` ([`SampleTable`]), its two figures ([`TestFigures`]: the
//! stress-strain chart and what the crack-count chart is drawn against) and its stress-strain
//! curve ([`StressStrain`]). Each test builds them from its result ([`crate::LabResult`]).

use crate::curve::TestCurve;
use crate::report::TestReport;
use gtm_core::Real;

/// Columns of a table with one row per sample.
#[derive(Debug, Clone, PartialEq)]
pub struct SampleTable {
    /// Column names (`axial_strain`, `axial_stress_mpa`, ...).
    pub columns: Vec<&'static str>,
    /// One row per sample, one value per column.
    pub rows: Vec<Vec<Real>>,
}

/// Where a chart's legend goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegendPlace {
    /// No legend.
    None,
    /// Top-left corner.
    TopLeft,
    /// Bottom-left corner.
    BottomLeft,
}

/// One line of a chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Line {
    /// Legend entry.
    pub name: String,
    /// The points `(x, y)`, drawn in order.
    pub points: Vec<(Real, Real)>,
    /// Index into the plot palette.
    pub colour: usize,
    /// Drawn against the right-hand axis.
    pub right_axis: bool,
}

impl Line {
    /// A line through `(x[i], y[i])` against the left-hand axis.
    pub fn through(name: impl Into<String>, x: &[Real], y: &[Real], colour: usize) -> Self {
        Line {
            name: name.into(),
            points: x.iter().copied().zip(y.iter().copied()).collect(),
            colour,
            right_axis: false,
        }
    }

    /// A horizontal line at `y` across `[x0, x1]`.
    pub fn level(name: String, y: Real, x0: Real, x1: Real, colour: usize) -> Self {
        Line {
            name,
            points: vec![(x0, y), (x1, y)],
            colour,
            right_axis: false,
        }
    }

    /// The same line against the right-hand axis.
    pub fn on_right_axis(mut self) -> Self {
        self.right_axis = true;
        self
    }
}

/// A line chart.
#[derive(Debug, Clone, PartialEq)]
pub struct Chart {
    /// Title above the chart.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the left-hand y axis.
    pub y_label: String,
    /// Label of the right-hand y axis, if a line uses it.
    pub y2_label: Option<String>,
    /// Where the legend goes.
    pub legend: LegendPlace,
    /// The lines, drawn in order.
    pub lines: Vec<Line>,
}

/// The two figures of a test run: `stress_strain.png`, and `cracks.png` (the cumulative crack
/// counts per category, which the writer takes from the crack log at each sample, against the
/// test's own x axis, with lines of the test drawn over them).
#[derive(Debug, Clone, PartialEq)]
pub struct TestFigures {
    /// `stress_strain.png`.
    pub stress_strain: Chart,
    /// Title of `cracks.png`.
    pub cracks_title: String,
    /// Label of the x axis of `cracks.png`.
    pub cracks_x_label: String,
    /// The x value of each sample in `cracks.png`.
    pub cracks_x: Vec<Real>,
    /// Lines drawn over the crack counts (against the right-hand axis).
    pub cracks_overlay: Vec<Line>,
    /// Label of the right-hand axis of `cracks.png`, if an overlay uses it.
    pub cracks_y2_label: Option<String>,
}

/// A stress-strain curve per sample: compression tests give the axial, lateral and volumetric
/// strains (contraction-positive) and σ1; direct tension the axial strain (extension-positive)
/// and the tensile stress, with no lateral and volumetric strain (empty).
#[derive(Debug, Clone, PartialEq)]
pub struct StressStrain {
    /// Axial strain.
    pub axial_strain: Vec<Real>,
    /// Lateral strain (empty in direct tension).
    pub lateral_strain: Vec<Real>,
    /// Volumetric strain (empty in direct tension).
    pub volumetric_strain: Vec<Real>,
    /// Axial (or tensile) stress \[Pa\].
    pub stress_pa: Vec<Real>,
}

/// The smallest and largest finite value of `v` (`(∞, −∞)` when there is none).
pub(crate) fn finite_range(v: &[Real]) -> (Real, Real) {
    v.iter()
        .filter(|x| x.is_finite())
        .fold((Real::INFINITY, Real::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        })
}

/// `history.csv` columns of a compression test: `axial_strain, lateral_strain,
/// volumetric_strain` (contraction-positive), `axial_stress_mpa`, `confining_stress_mpa` (the
/// stress the lateral confinement measures, `confinement_pa` per sample; 0 in a uniaxial test),
/// `deviatoric_stress_mpa` (σ1 − the target σ3), `gauge_axial_strain, gauge_lateral_strain` (the
/// strain gauges on the specimen, [`crate::gauge`]).
pub(crate) fn compression_history(
    c: &TestCurve,
    gauge: &TestCurve,
    confinement_pa: &[Real],
) -> SampleTable {
    let ev = c.volumetric_strain();
    let q = c.deviatoric_stress_pa();
    let rows = (0..c.len())
        .map(|i| {
            vec![
                c.axial_strain()[i],
                c.lateral_strain()[i],
                ev[i],
                c.axial_stress_pa()[i] / 1e6,
                confinement_pa[i] / 1e6,
                q[i] / 1e6,
                gauge.axial_strain()[i],
                gauge.lateral_strain()[i],
            ]
        })
        .collect();
    SampleTable {
        columns: vec![
            "axial_strain",
            "lateral_strain",
            "volumetric_strain",
            "axial_stress_mpa",
            "confining_stress_mpa",
            "deviatoric_stress_mpa",
            "gauge_axial_strain",
            "gauge_lateral_strain",
        ],
        rows,
    }
}

/// The figures of a compression test titled `title`: axial, lateral and volumetric strain
/// (percent) against σ1 with σci and σcd of `rep` as levels; the crack counts against the axial
/// strain with σ1 over them.
pub(crate) fn compression_figures(c: &TestCurve, title: &str, rep: &TestReport) -> TestFigures {
    let pct = |v: &[Real]| -> Vec<Real> { v.iter().map(|e| 100.0 * e).collect() };
    let ea = pct(c.axial_strain());
    let el = pct(c.lateral_strain());
    let ev = pct(&c.volumetric_strain());
    let s: Vec<Real> = c.axial_stress_pa().iter().map(|s| s / 1e6).collect();
    let (lo, _) = finite_range(&el);
    let (lo2, _) = finite_range(&ev);
    let (_, hi) = finite_range(&ea);
    let (x0, x1) = (lo.min(lo2).min(0.0), hi.max(0.0));
    let mut lines = vec![
        Line::through("axial", &ea, &s, 0),
        Line::through("lateral", &el, &s, 1),
        Line::through("volumetric", &ev, &s, 2),
    ];
    if let (Some(ci), Some(m)) = (
        rep.crack_initiation_stress_mpa,
        rep.crack_initiation_method.as_deref(),
    ) {
        lines.push(Line::level(
            format!("σci {ci:.1} MPa ({})", m.replace('_', " ")),
            ci,
            x0,
            x1,
            3,
        ));
    }
    if let Some(cd) = rep.crack_damage_stress_mpa {
        lines.push(Line::level(format!("σcd {cd:.1} MPa"), cd, x0, x1, 4));
    }
    TestFigures {
        stress_strain: Chart {
            title: format!("{title}: peak {:.1} MPa", rep.peak_stress_mpa),
            x_label: "strain (%, contraction positive)".into(),
            y_label: "axial stress σ1 (MPa)".into(),
            y2_label: None,
            legend: LegendPlace::BottomLeft,
            lines,
        },
        cracks_title: format!("{title}: cracks"),
        cracks_x_label: "axial strain (%)".into(),
        cracks_overlay: vec![Line::through("axial stress", &ea, &s, 5).on_right_axis()],
        cracks_x: ea,
        cracks_y2_label: Some("axial stress (MPa)".into()),
    }
}

/// The stress-strain curve of a compression test.
pub(crate) fn compression_stress_strain(c: &TestCurve) -> StressStrain {
    StressStrain {
        axial_strain: c.axial_strain().to_vec(),
        lateral_strain: c.lateral_strain().to_vec(),
        volumetric_strain: c.volumetric_strain(),
        stress_pa: c.axial_stress_pa().to_vec(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_pair_their_coordinates_and_levels_span_the_range() {
        let l = Line::through("a", &[1.0, 2.0, 3.0], &[4.0, 5.0, 6.0], 2);
        assert_eq!(l.points, vec![(1.0, 4.0), (2.0, 5.0), (3.0, 6.0)]);
        assert!(!l.right_axis && l.on_right_axis().right_axis);
        let h = Line::level("h".into(), 7.0, -1.0, 2.0, 3);
        assert_eq!(h.points, vec![(-1.0, 7.0), (2.0, 7.0)]);
        assert_eq!(finite_range(&[3.0, Real::NAN, -2.0, 1.0]), (-2.0, 3.0));
        assert_eq!(finite_range(&[]), (Real::INFINITY, Real::NEG_INFINITY));
    }
}
