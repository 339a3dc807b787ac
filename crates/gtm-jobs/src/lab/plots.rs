//! PNG plots of the lab jobs, drawn with [`gtm_plot`].

use std::path::Path;

use gtm_core::{Real, Result};
use gtm_lab::{
    category_counts_at_steps, Chart, CrackCategory, EnvelopeFits, EnvelopeReport, HbFitReport,
    LabResult, LegendPlace, Line, TestReport,
};
use gtm_sim::{CrackRecord, Simulation};
use gtm_texture::Rock;

use gtm_plot::{colour, Canvas, Legend, LinePlot, Panels, Series, SeriesStyle, BLACK, WHITE};

const W: usize = 1000;
const H: usize = 700;

/// A horizontal line at `y` across `[x0, x1]`.
fn hline(name: String, y: Real, x0: Real, x1: Real, c: usize) -> Series {
    Series::new(name, vec![(x0, y), (x1, y)], colour(c), SeriesStyle::Line)
}

/// The crack plot: cumulative counts per category and in total against `x`.
fn crack_plot(
    title: &str,
    x_label: &str,
    x: &[Real],
    steps: &[u64],
    cracks: &[CrackRecord],
) -> LinePlot {
    let counts = category_counts_at_steps(cracks, steps);
    let mut p = LinePlot::new(title, x_label, "cracks").legend(Legend::TopLeft);
    let total: Vec<Real> = counts
        .iter()
        .map(|c| c.iter().sum::<u64>() as Real)
        .collect();
    p = p.with(Series::from_xy(
        "total",
        x,
        &total,
        BLACK,
        SeriesStyle::Line,
    ));
    for (k, cat) in CrackCategory::ALL.iter().enumerate() {
        let y: Vec<Real> = counts.iter().map(|c| c[k] as Real).collect();
        p = p.with(Series::from_xy(
            cat.name().replace('_', " "),
            x,
            &y,
            colour(k),
            SeriesStyle::Line,
        ));
    }
    p
}

/// A [`LinePlot`] of the chart `c`.
fn line_plot(c: &Chart) -> LinePlot {
    let legend = match c.legend {
        LegendPlace::None => Legend::None,
        LegendPlace::TopLeft => Legend::TopLeft,
        LegendPlace::BottomLeft => Legend::BottomLeft,
    };
    let mut p =
        LinePlot::new(c.title.as_str(), c.x_label.as_str(), c.y_label.as_str()).legend(legend);
    if let Some(l) = &c.y2_label {
        p = p.y2_label(l.as_str());
    }
    c.lines.iter().fold(p, |p, l| p.with(series(l)))
}

/// The [`Series`] of the line `l`.
fn series(l: &Line) -> Series {
    let s = Series::new(
        l.name.clone(),
        l.points.clone(),
        colour(l.colour),
        SeriesStyle::Line,
    );
    if l.right_axis {
        s.on_right_axis()
    } else {
        s
    }
}

/// `stress_strain.png` and `cracks.png` of a test run, as the test describes them
/// ([`LabResult::figures`]).
pub(crate) fn test_plots(
    dir: &Path,
    o: &impl LabResult,
    cracks: &[CrackRecord],
    rep: &TestReport,
) -> Result<()> {
    let f = o.figures(rep);
    line_plot(&f.stress_strain).write_png(&dir.join("stress_strain.png"), W, H)?;
    let mut p = crack_plot(
        &f.cracks_title,
        &f.cracks_x_label,
        &f.cracks_x,
        o.sample_step(),
        cracks,
    );
    for l in &f.cracks_overlay {
        p = p.with(series(l));
    }
    if let Some(l) = &f.cracks_y2_label {
        p = p.y2_label(l.as_str());
    }
    p.write_png(&dir.join("cracks.png"), W, H)
}

fn envelope_panel(name: &str, f: &EnvelopeFits, s3_max: Real) -> LinePlot {
    let title = match &f.hoek_brown_s_fixed {
        Some(h) => format!("{name}: σc {:.1} MPa, m {:.2} (s = 1)", h.sigma_c_mpa, h.m),
        None => name.to_string(),
    };
    let mut p = LinePlot::new(title, "σ3 (MPa)", "σ1 (MPa)").legend(Legend::TopLeft);
    p = p.with(Series::new(
        "tests",
        f.points_mpa.clone(),
        BLACK,
        SeriesStyle::Markers,
    ));
    let grid: Vec<Real> = (0..=60).map(|k| s3_max * k as Real / 60.0).collect();
    let curve = |h: &HbFitReport| -> Vec<(Real, Real)> {
        grid.iter()
            .filter_map(|&x| h.sigma1_mpa(x).map(|y| (x, y)))
            .collect()
    };
    if let Some(h) = &f.hoek_brown_s_fixed {
        p = p.with(Series::new(
            format!("HB s=1, R² {:.3}", h.r_squared),
            curve(h),
            colour(0),
            SeriesStyle::Line,
        ));
    }
    if let Some(h) = &f.hoek_brown_s_free {
        p = p.with(Series::new(
            format!("HB s={:.2}, m {:.1}", h.s, h.m),
            curve(h),
            colour(1),
            SeriesStyle::Line,
        ));
    }
    if let Some(l) = &f.linear {
        p = p.with(Series::new(
            format!(
                "{:.1} + {:.2} σ3, R² {:.3}",
                l.intercept_mpa, l.slope, l.r_squared
            ),
            vec![
                (0.0, l.intercept_mpa),
                (s3_max, l.intercept_mpa + l.slope * s3_max),
            ],
            colour(2),
            SeriesStyle::Line,
        ));
    }
    p
}

/// `envelope.png`: three panels (peak, crack damage, crack initiation), each with the test
/// points, the Hoek-Brown fits and the linear fit. The two Hoek-Brown curves coincide: both fits
/// determine the same `A = m σc` and `B = s σc²` (`gtm_lab::hoek_brown`), only the split into
/// σc, m and s differs, so the s-free curve covers the s = 1 one.
pub(crate) fn envelope_plot(path: &Path, e: &EnvelopeReport) -> Result<()> {
    let s3_max = e
        .points
        .iter()
        .map(|p| p.confining_stress_mpa)
        .fold(0.0, Real::max)
        .max(1.0)
        * 1.1;
    Panels::new(3)
        .push(envelope_panel("peak", &e.peak, s3_max))
        .push(envelope_panel("crack damage", &e.crack_damage, s3_max))
        .push(envelope_panel(
            "crack initiation",
            &e.crack_initiation,
            s3_max,
        ))
        .write_png(path, 720, 600)
}

/// `cross_section.png`: the particles cut by the vertical mid plane (y = centre, x across, z up)
/// and by the horizontal mid plane (z = centre, x across, y up), each drawn as the disc where
/// the plane cuts the sphere, coloured by mineral, with a legend of the minerals.
pub(crate) fn cross_section(path: &Path, sim: &Simulation, rock: &Rock) -> Result<()> {
    let p = &sim.particles;
    let n = p.len();
    let (mut lo, mut hi) = (
        gtm_core::Vec3::splat(Real::INFINITY),
        gtm_core::Vec3::splat(Real::NEG_INFINITY),
    );
    for i in 0..n {
        lo = lo.min(p.pos[i] - gtm_core::Vec3::splat(p.radius[i]));
        hi = hi.max(p.pos[i] + gtm_core::Vec3::splat(p.radius[i]));
    }
    if n == 0 {
        lo = gtm_core::Vec3::ZERO;
        hi = gtm_core::Vec3::splat(1e-3);
    }
    let c = 0.5 * (lo + hi);
    let size = hi - lo;
    let (margin, title_h, legend_h) = (40.0, 50.0, 40.0 + 24.0 * rock.minerals.len() as f64);
    let scale = 700.0 / size.z.max(size.y).max(1e-12); // px per metre
    let pw = size.x * scale;
    let title = "mid-plane sections coloured by mineral";
    let width = (3.0 * margin + 2.0 * pw).max((Canvas::text_width(title, 2)? + 80) as f64) as usize;
    let height = (title_h + margin + scale * size.z.max(size.y) + legend_h) as usize;
    let mut cv = Canvas::new(width, height, WHITE);
    cv.text(margin as i64, 8, title, BLACK, 2)?;
    let top = title_h;
    cv.text(margin as i64, 30, "y = centre: x across, z up", BLACK, 1)?;
    cv.text(
        (2.0 * margin + pw) as i64,
        30,
        "z = centre: x across, y up",
        BLACK,
        1,
    )?;
    // vertical section, plane y = c.y
    let ox = margin;
    for i in 0..n {
        let d = p.pos[i].y - c.y;
        if d.abs() < p.radius[i] {
            let r = (p.radius[i] * p.radius[i] - d * d).sqrt();
            cv.fill_circle(
                ox + (p.pos[i].x - lo.x) * scale,
                top + (hi.z - p.pos[i].z) * scale,
                r * scale,
                colour(p.mineral[i] as usize),
            )?;
        }
    }
    // horizontal section, plane z = c.z
    let ox2 = 2.0 * margin + pw;
    for i in 0..n {
        let d = p.pos[i].z - c.z;
        if d.abs() < p.radius[i] {
            let r = (p.radius[i] * p.radius[i] - d * d).sqrt();
            cv.fill_circle(
                ox2 + (p.pos[i].x - lo.x) * scale,
                top + (hi.y - p.pos[i].y) * scale,
                r * scale,
                colour(p.mineral[i] as usize),
            )?;
        }
    }
    let mut y = (top + scale * size.z.max(size.y) + 20.0) as i64;
    for (m, min) in rock.minerals.iter().enumerate() {
        cv.fill_rect(margin as i64, y, 16, 16, colour(m))?;
        cv.text(
            margin as i64 + 24,
            y + 1,
            &format!(
                "{} ({}), {:.0} %",
                min.name,
                min.abbreviation,
                100.0 * min.volume_fraction
            ),
            BLACK,
            2,
        )?;
        y += 24;
    }
    cv.write_png(path)
}

/// `grain_sizes.png`: per mineral, the histogram of the grains' equivalent diameters (step
/// outline, 0.25 mm bins, grains per bin) with its requested seed range as a horizontal bar
/// above the bars.
pub(crate) fn grain_size_histogram(path: &Path, stats: &gtm_texture::SpecimenStats) -> Result<()> {
    const BIN_MM: Real = 0.25;
    let d_mm: Vec<Real> = stats
        .grains
        .iter()
        .map(|g| 1e3 * g.equivalent_diameter_m)
        .collect();
    let seed_max = stats
        .minerals
        .iter()
        .map(|m| 1e3 * m.seed_diameter_max_m)
        .fold(0.0, Real::max);
    let top = d_mm.iter().copied().fold(seed_max, Real::max);
    let bins = ((top / BIN_MM).ceil() as usize + 1).max(1);
    let mut hist = vec![vec![0usize; bins]; stats.minerals.len()];
    for (g, d) in stats.grains.iter().zip(&d_mm) {
        let b = ((d / BIN_MM) as usize).min(bins - 1);
        hist[g.mineral as usize][b] += 1;
    }
    let hmax = hist.iter().flatten().copied().max().unwrap_or(0).max(1) as Real;
    let mut p = LinePlot::new(
        "grain equivalent diameters (bars: requested seed ranges)",
        "equivalent diameter D (mm)",
        "grains per 0.25 mm bin",
    )
    .x_range(0.0, bins as Real * BIN_MM)
    .y_range(0.0, 1.7 * hmax + 1.0)
    .legend(Legend::TopRight);
    for (m, (h, min)) in hist.iter().zip(&stats.minerals).enumerate() {
        let mut pts = vec![(0.0, 0.0)];
        for (b, &c) in h.iter().enumerate() {
            let (x0, x1) = (b as Real * BIN_MM, (b + 1) as Real * BIN_MM);
            pts.push((x0, c as Real));
            pts.push((x1, c as Real));
        }
        pts.push((bins as Real * BIN_MM, 0.0));
        p = p.with(Series::new(
            format!(
                "{} ({} grains, mean {:.2} mm)",
                min.name,
                h.iter().sum::<usize>(),
                1e3 * min.grain_diameter_mean_m
            ),
            pts,
            colour(m),
            SeriesStyle::Line,
        ));
        let y = hmax * (1.05 + 0.05 * m as Real);
        p = p.with(hline(
            String::new(),
            y,
            1e3 * min.seed_diameter_min_m,
            1e3 * min
                .seed_diameter_max_m
                .max(min.seed_diameter_min_m + 0.1e-3),
            m,
        ));
    }
    p.write_png(path, W, H)
}
