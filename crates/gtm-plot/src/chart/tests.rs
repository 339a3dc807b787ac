//! Tests of the charts: PNG structure, where series, text, legends and axes land, and that
//! bad data never panic.

use super::*;
use crate::{colour, PALETTE};
use gtm_core::GtmError;

/// Count the pixels of about `colour` (each channel within 24: lines are drawn with some
/// anti-aliasing) inside `[x, y, w, h]`.
fn count(c: &Canvas, r: [i64; 4], colour: Rgb) -> usize {
    count_if(c, r, |p| (0..3).all(|i| p[i].abs_diff(colour[i]) <= 24))
}

/// Count the pixels inside `[x, y, w, h]` for which `f` holds.
fn count_if(c: &Canvas, r: [i64; 4], f: impl Fn(Rgb) -> bool) -> usize {
    let mut n = 0;
    for y in r[1].max(0)..(r[1] + r[3]).min(c.height() as i64) {
        for x in r[0].max(0)..(r[0] + r[2]).min(c.width() as i64) {
            n += usize::from(c.get(x as usize, y as usize).is_some_and(&f));
        }
    }
    n
}

/// Pixels that are not the white background (text is anti-aliased: any shade counts).
fn inked(c: &Canvas, r: [i64; 4]) -> usize {
    count_if(c, r, |p| p != WHITE)
}

/// Render `plot` at `w` × `h`, returning the canvas and the frame of the plot area.
fn drawn(plot: &LinePlot, w: usize, h: usize) -> (Canvas, Frame) {
    let mut c = Canvas::new(w, h, WHITE);
    let f = c.with_area(|a| plot.draw(a)).unwrap();
    (c, f)
}

/// Check the PNG signature and IHDR, decode the image and compare it with `c`.
fn assert_png_of(png: &[u8], c: &Canvas) {
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&png[12..16], b"IHDR");
    assert_eq!(&png[16..20], &(c.width() as u32).to_be_bytes());
    assert_eq!(&png[20..24], &(c.height() as u32).to_be_bytes());
    assert_eq!(&png[24..26], &[8, 2], "8-bit RGB");
    let img = image::load_from_memory_with_format(png, image::ImageFormat::Png)
        .unwrap()
        .to_rgb8();
    assert_eq!(
        (img.width() as usize, img.height() as usize),
        (c.width(), c.height())
    );
    for (x, y, p) in img.enumerate_pixels() {
        assert_eq!(Some(p.0), c.get(x as usize, y as usize), "pixel {x} {y}");
    }
}

fn stress_plot() -> LinePlot {
    let pts: Vec<(f64, f64)> = (0..=50)
        .map(|i| (i as f64 * 1e-4, i as f64 * 4.0))
        .collect();
    LinePlot::new("UCS test", "axial strain ε", "σ1 (MPa)").with(Series::new(
        "stress",
        pts,
        PALETTE[3],
        SeriesStyle::Line,
    ))
}

#[test]
fn rendered_plot_shows_series_in_area_text_and_legend() {
    let plot = stress_plot();
    let (c, f) = drawn(&plot, 640, 480);
    let [px, py, pw, ph] = f.area;
    assert!(
        px > 20 && py > 10 && px + pw < 640 && py + ph < 470,
        "{f:?}"
    );
    assert_eq!(
        c.get(px as usize - 1, py as usize - 1),
        Some(BLACK),
        "frame corner"
    );
    assert_eq!(
        c.get((px + pw) as usize, (py + ph) as usize),
        Some(BLACK),
        "frame corner"
    );
    let red = PALETTE[3];
    let total = count(&c, [0, 0, 640, 480], red);
    assert!(total > 300, "{total}");
    // The data run from (0, 0) to (0.005, 200) on ticks 0..0.005 × 0..200: the middle point
    // (0.0025, 100) is in the middle of the area, the ends at two corners.
    let (cx, cy) = (px + pw / 2, py + ph / 2);
    assert!(
        count(&c, [cx - 3, cy - 3, 7, 7], red) > 0,
        "series at the centre"
    );
    assert!(
        count(&c, [px, py + ph - 6, 6, 6], red) > 0,
        "series at (0, 0)"
    );
    assert!(
        count(&c, [px + pw - 6, py, 6, 6], red) > 0,
        "series at the top right"
    );
    // Only the line may be red, and only in the area (give or take its width) and the legend
    // sample (top right).
    assert_eq!(count(&c, [px - 2, py - 2, pw + 4, ph + 4], red), total);
    // Text: tick labels left of and under the area, the y label, the title above.
    assert!(
        inked(&c, [0, py, px - 8, ph]) > 150,
        "y tick labels and label"
    );
    assert!(inked(&c, [0, 0, 20, 480]) > 30, "vertical y label");
    assert!(
        inked(&c, [px, py + ph + 6, pw, 480]) > 200,
        "x tick labels and label"
    );
    assert!(inked(&c, [0, 0, 640, py - 1]) > 60, "title");
    // The legend box in the top-right corner: black text and border, a red sample.
    let corner = [px + pw / 2, py + 1, pw / 2 - 1, ph / 4];
    assert!(count(&c, corner, BLACK) > 60, "legend text and border");
    assert!(count(&c, corner, red) > 10, "legend sample");
    // Without a name, or with Legend::None, there is no legend.
    let bare = |p: LinePlot| {
        let (c, _) = drawn(&p, 640, 480);
        count(&c, corner, BLACK)
    };
    assert_eq!(bare(plot.clone().legend(Legend::None)), 0);
    let mut unnamed = plot.clone().legend(Legend::TopRight);
    unnamed.series[0].name.clear();
    assert_eq!(bare(unnamed), 0);
    // Legend corners.
    let (c, _) = drawn(&plot.clone().legend(Legend::BottomLeft), 640, 480);
    let bl = [px + 1, py + ph * 3 / 4, pw / 2, ph / 4 - 1];
    assert!(count(&c, bl, BLACK) > 60 && count(&c, corner, BLACK) == 0);
}

#[test]
fn png_decodes_with_the_size_asked_and_the_pixels_drawn() {
    let c = stress_plot().render(320, 240).unwrap();
    assert_png_of(&c.encode_png().unwrap(), &c);
    let mut small = Canvas::new(7, 5, [1, 2, 3]);
    small.fill_rect(6, 4, 1, 1, [255, 0, 128]).unwrap();
    assert_eq!(small.get(6, 4), Some([255, 0, 128]));
    assert_png_of(&small.encode_png().unwrap(), &small);
    // Flat images compress well.
    let png = Canvas::new(800, 600, WHITE).encode_png().unwrap();
    assert!(png.len() < 800 * 600 * 3 / 100, "{} bytes", png.len());
}

#[test]
fn greek_labels_render_with_their_own_glyphs() {
    // A glyph the font lacks is drawn as the same "missing" box for every such character: σ,
    // ν and ε must each differ from it and from one another.
    let draw = |s: &str| {
        let mut c = Canvas::new(40, 40, WHITE);
        c.text(5, 5, s, BLACK, 2).unwrap();
        assert!(inked(&c, [0, 0, 40, 40]) > 20, "{s:?} is drawn");
        (0..40 * 40)
            .map(|i| c.get(i % 40, i / 40))
            .collect::<Vec<_>>()
    };
    let missing = draw("\u{E000}");
    assert_eq!(missing, draw("\u{E001}"), "the missing-glyph box");
    let greek: Vec<_> = ["σ", "ν", "ε", "φ"].iter().map(|s| draw(s)).collect();
    for (i, g) in greek.iter().enumerate() {
        assert_ne!(*g, missing, "glyph {i}");
        for h in &greek[..i] {
            assert_ne!(g, h);
        }
    }
    // And in a chart: a Greek axis label inks the label strip.
    let (c, f) = drawn(&LinePlot::new("", "ε", "σ"), 400, 300);
    let [px, py, _, ph] = f.area;
    assert!(inked(&c, [0, py, px / 2, ph]) > 10, "σ drawn vertically");
}

#[test]
fn text_is_antialiased_and_measured() {
    let mut c = Canvas::new(120, 40, WHITE);
    c.text(3, 4, "Hg σ", BLACK, 2).unwrap();
    let grey = count_if(&c, [0, 0, 120, 40], |p| p != WHITE && p != BLACK);
    assert!(
        grey > 10 && count(&c, [0, 0, 120, 40], BLACK) > 10,
        "{grey}"
    );
    let (w, h) = Canvas::text_size("Hg σ", 2).unwrap();
    assert!(w > 30 && w < 80 && h > 12 && h < 30, "{w} {h}");
    assert_eq!(Canvas::text_width("", 2).unwrap(), 0);
    assert!(Canvas::text_width("ab", 2).unwrap() < Canvas::text_width("abab", 2).unwrap());
    // The ink lies in the box [x, x + w] × [y, y + h + descent], bottom-to-top when vertical.
    let ink_x = (0..120).filter(|&x| inked(&c, [x, 0, 1, 40]) > 0);
    let (x0, x1) = (ink_x.clone().min().unwrap(), ink_x.max().unwrap());
    assert!((3..8).contains(&x0) && x1 <= 3 + w + 2, "{x0} {x1} {w}");
    let mut v = Canvas::new(40, 120, WHITE);
    v.text_vertical(4, 3, "Hg σ", BLACK, 2).unwrap();
    let ink_y = (0..120).filter(|&y| inked(&v, [0, y, 40, 1]) > 0);
    let (y0, y1) = (ink_y.clone().min().unwrap(), ink_y.max().unwrap());
    assert!(y0 >= 1 && y1 <= 3 + w + 2, "{y0} {y1} {w}");
    assert_eq!(inked(&v, [20, 0, 20, 120]), 0, "the text is height wide");
}

#[test]
fn non_finite_points_are_skipped_in_every_style() {
    let nan = f64::NAN;
    let pts = vec![
        (0.0, 0.0),
        (nan, 1.0),
        (1.0, f64::INFINITY),
        (2.0, 2.0),
        (3.0, nan),
        (4.0, 1.0),
    ];
    for style in [
        SeriesStyle::Line,
        SeriesStyle::Markers,
        SeriesStyle::LineAndMarkers,
    ] {
        let plot =
            LinePlot::new("", "x", "y").with(Series::new("s", pts.clone(), PALETTE[2], style));
        let c = plot.render(400, 300).unwrap();
        assert!(count(&c, [0, 0, 400, 300], PALETTE[2]) > 20, "{style:?}");
        // The axes come from the finite points only.
        assert_eq!(plot.x_axis(5).ticks.hi, 4.0);
        assert_eq!(plot.y_axis(YAxis::Left, 5).ticks.hi, 2.0);
    }
}

#[test]
fn degenerate_empty_and_extreme_plots_do_not_panic() {
    let red = PALETTE[3];
    let cases = [
        vec![(1.0, 0.0), (1.0, 5.0), (1.0, 2.0)],
        vec![(2.0, 3.0)],
        vec![(2.0, 3.0), (2.0, 3.0)],
        vec![(f64::NAN, f64::NAN)],
        vec![(0.0, 1e300), (1e-300, -1e300)],
        vec![(-f64::MAX, f64::MAX), (f64::MAX, -f64::MAX)],
        vec![],
    ];
    for (i, pts) in cases.into_iter().enumerate() {
        let finite = pts.iter().any(|p| p.0.is_finite() && p.1.is_finite());
        for style in [SeriesStyle::Line, SeriesStyle::Markers] {
            let plot = LinePlot::new("t", "x", "y").with(Series::new("s", pts.clone(), red, style));
            let (c, f) = drawn(&plot, 500, 400);
            let [px, py, pw, ph] = f.area;
            assert_eq!(
                c.get(px as usize - 1, (py + ph) as usize),
                Some(BLACK),
                "case {i}"
            );
            if finite {
                assert!(count(&c, [px, py, pw, ph], red) > 0, "case {i} {style:?}");
            }
            for (w, h) in [(1, 1), (12, 9), (40, 30), (usize::MAX, 3)] {
                let c = plot.render(w, h).unwrap();
                assert!(c.width() <= MAX_SIDE && c.height() >= 1);
            }
            for scale in [Scale::Linear, Scale::Log] {
                let mut p = plot.clone();
                (p.x_scale, p.y_scale) = (scale, scale);
                p.render(200, 150).unwrap();
            }
        }
    }
    // Fixed ranges that exclude the data, are reversed or empty: nothing red is drawn but the
    // legend sample.
    let plot = stress_plot()
        .x_range(1.0, 2.0)
        .y_range(5.0, 5.0)
        .y2_range(f64::NAN, 1.0);
    let (c, f) = drawn(&plot, 400, 300);
    let [px, py, pw, ph] = f.area;
    assert_eq!(count(&c, [px, py + ph / 2, pw, ph / 2], PALETTE[3]), 0);
    assert!(count(&c, [px + pw / 2, py, pw / 2, ph / 4], PALETTE[3]) > 0);
}

#[test]
fn lines_leaving_a_fixed_range_are_clipped_at_its_edge() {
    // y = x on x in 0..10, shown on 0..5 × 0..5: the line ends at the top-right corner.
    let plot = LinePlot::new("", "", "")
        .with(Series::new(
            "",
            vec![(0.0, 0.0), (10.0, 10.0)],
            PALETTE[0],
            SeriesStyle::Line,
        ))
        .x_range(0.0, 5.0)
        .y_range(0.0, 5.0);
    let (c, f) = drawn(&plot, 400, 300);
    let [px, py, pw, ph] = f.area;
    // A one-pixel line is anti-aliased: count the blue-ish pixels.
    let blue = |r: [i64; 4]| count_if(&c, r, |p| p[2] > p[0].saturating_add(20));
    let total = blue([0, 0, 400, 300]);
    assert!(total > 200, "{total}");
    assert_eq!(blue([px, py, pw, ph]), total, "nothing outside");
    assert!(blue([px + pw - 5, py, 5, 5]) > 0);
    let runs = clipped_runs(
        &[(0.0, 0.0), (2.0, 2.0), (9.0, 9.0), (9.0, 1.0), (1.0, 1.0)],
        (0.0, 0.0, 5.0, 5.0),
    );
    assert_eq!(
        runs,
        vec![
            vec![(0.0, 0.0), (2.0, 2.0), (5.0, 5.0)],
            vec![(5.0, 1.0), (1.0, 1.0)]
        ]
    );
    assert_eq!(
        clip_segment((0.0, 0.0), (f64::NAN, 1.0), (0.0, 0.0, 1.0, 1.0)),
        None
    );
}

/// An error bar spans `y ± e` at its point's x, with caps, is clipped at a fixed range, and
/// widens the automatic y range to its ends.
#[test]
fn error_bars_span_their_half_width_and_widen_the_range() {
    // One marker at (1, 5) with half-width 3 on 0..2 × 0..10: the bar from y = 2 to y = 8.
    let bar = |e: Vec<f64>, y_max: f64| {
        LinePlot::new("", "", "")
            .with(
                Series::new("", vec![(1.0, 5.0)], PALETTE[0], SeriesStyle::Markers)
                    .with_y_errors(e),
            )
            .x_range(0.0, 2.0)
            .y_range(0.0, y_max)
    };
    let (c, f) = drawn(&bar(vec![3.0], 10.0), 400, 300);
    let [px, py, pw, ph] = f.area;
    let blue = |c: &Canvas, r: [i64; 4]| count_if(c, r, |p| p[2] > p[0].saturating_add(20));
    // Pixel row of a y value, pixel column of x = 1.
    let row = |y: f64| py + ((10.0 - y) / 10.0 * ph as f64).round() as i64;
    let col = px + pw / 2;
    // Inside the bar, away from the marker: coloured pixels on every row from y 2.3 to 4.
    for y in [2.3, 3.0, 4.0, 6.0, 7.7] {
        assert!(
            blue(&c, [col - 3, row(y), 7, 1]) > 0,
            "bar missing at y = {y}"
        );
    }
    // Beyond its ends: nothing (above y 8.3 and below 1.7).
    assert_eq!(blue(&c, [px, py, pw, row(8.3) - py]), 0, "above the bar");
    assert_eq!(
        blue(&c, [px, row(1.7), pw, py + ph - row(1.7)]),
        0,
        "below the bar"
    );
    // The caps are wider than the bar.
    assert!(blue(&c, [col - 12, row(8.0) - 1, 24, 3]) > blue(&c, [col - 12, row(7.0) - 1, 24, 3]));
    // Without errors only the marker is drawn.
    let (plain, _) = drawn(&bar(vec![], 10.0), 400, 300);
    assert_eq!(blue(&plain, [col - 3, row(3.0), 7, 1]), 0);
    assert_eq!(blue(&plain, [col - 3, row(7.0), 7, 1]), 0);
    // Clipped at a fixed range ending at 6: up to the top edge, no cap there.
    let (clipped, f2) = drawn(&bar(vec![3.0], 6.0), 400, 300);
    let [qx, qy, qw, _] = f2.area;
    assert!(blue(&clipped, [qx + qw / 2 - 3, qy, 7, 2]) > 0);
    assert_eq!(
        blue(&clipped, [qx, 0, qw, qy - 1]),
        0,
        "nothing above the area"
    );
    // The automatic range includes the bar's ends.
    let auto = LinePlot::new("", "", "").with(
        Series::new(
            "",
            vec![(1.0, 5.0), (2.0, 5.5)],
            PALETTE[0],
            SeriesStyle::Markers,
        )
        .with_y_errors(vec![3.0, f64::NAN]),
    );
    let y = auto.y_axis(YAxis::Left, 5);
    assert!(y.ticks.lo <= 2.0 && y.ticks.hi >= 8.0, "{:?}", y.ticks);
    let none = LinePlot::new("", "", "").with(Series::new(
        "",
        vec![(1.0, 5.0), (2.0, 5.5)],
        PALETTE[0],
        SeriesStyle::Markers,
    ));
    let y = none.y_axis(YAxis::Left, 5);
    assert!(y.ticks.lo > 2.0 && y.ticks.hi < 8.0, "{:?}", y.ticks);
}

#[test]
fn secondary_axis_scales_its_series_and_draws_labels() {
    let cracks: Vec<(f64, f64)> = (0..=50)
        .map(|i| (i as f64 * 1e-4, (i * i) as f64))
        .collect();
    let both = stress_plot()
        .with(Series::new("cracks", cracks, PALETTE[0], SeriesStyle::Markers).on_right_axis())
        .y2_label("crack count")
        .x_range(0.0, 0.005)
        .legend(Legend::BottomRight);
    let right = both.y_axis(YAxis::Right, 6).ticks;
    assert_eq!((right.lo, right.hi), (0.0, 2500.0));
    assert_eq!(both.y_axis(YAxis::Left, 6).ticks.hi, 200.0);
    let (c1, f1) = drawn(&stress_plot(), 640, 480);
    let (c2, f2) = drawn(&both, 640, 480);
    let strip = |f: &Frame| {
        let [px, py, pw, ph] = f.area;
        [px + pw + 2, py, 640, ph]
    };
    assert_eq!(inked(&c1, strip(&f1)), 0);
    assert!(
        inked(&c2, strip(&f2)) > 100,
        "right tick labels and axis label"
    );
    // The last crack point (0.005, 2500) sits at the top-right corner of the area.
    let [px, py, pw, _] = f2.area;
    assert!(count(&c2, [px + pw - 6, py - 4, 10, 10], PALETTE[0]) > 5);
}

#[test]
fn log_axes_place_decades_evenly_and_skip_non_positive_points() {
    // y = 10^x for x in 0..4 on a log y axis is a straight line; the point at y = 0 is skipped.
    let mut pts: Vec<(f64, f64)> = (0..=40)
        .map(|i| (i as f64 / 10.0, 10f64.powf(i as f64 / 10.0)))
        .collect();
    pts.push((2.0, 0.0));
    pts.push((2.0, -5.0));
    let plot = LinePlot::new("log", "x", "y")
        .with(Series::new("exp", pts, PALETTE[1], SeriesStyle::Line))
        .y_log()
        .legend(Legend::None);
    let y = plot.y_axis(YAxis::Left, 6);
    assert_eq!(y.ticks.values, vec![1.0, 10.0, 100.0, 1000.0, 1e4]);
    assert_eq!(y.labels, ["1", "10", "100", "1000", "10000"]);
    let (c, f) = drawn(&plot, 500, 400);
    let [px, py, pw, ph] = f.area;
    // A straight diagonal: the middle (2, 100) is at the centre.
    let (cx, cy) = (px + pw / 2, py + ph / 2);
    assert!(count(&c, [cx - 3, cy - 3, 7, 7], PALETTE[1]) > 0);
    // The grid line of 10 sits a quarter of the way up: ticks a decade apart are evenly spaced.
    let row = py + ph - ph / 4;
    assert!(count(&c, [px + 2, row - 1, pw / 4, 3], GRID) > pw as usize / 8);
    // Log x too: a label per decade.
    let lx = LinePlot::new("", "", "")
        .with(Series::new(
            "",
            vec![(1e-3, 1.0), (1e2, 2.0)],
            PALETTE[0],
            SeriesStyle::Line,
        ))
        .x_log();
    assert_eq!(
        lx.x_axis(8).labels,
        ["0.001", "0.01", "0.1", "1", "10", "100"]
    );
    assert!(inked(&lx.render(500, 400).unwrap(), [0, 330, 500, 70]) > 50);
}

#[test]
fn write_png_files_and_panels() {
    let dir = std::env::temp_dir().join(format!("gtm-plot-panels-{}", std::process::id()));
    let p = dir.join("figs/one.png");
    stress_plot().write_png(&p, 320, 240).unwrap();
    let png = std::fs::read(&p).unwrap();
    assert_png_of(&png, &stress_plot().render(320, 240).unwrap());

    let panels = (0..3).fold(Panels::new(2), |acc, i| {
        let mut plot = stress_plot();
        plot.series[0].colour = colour(i);
        acc.push(plot)
    });
    let q = dir.join("figs/panels.png");
    panels.write_png(&q, 300, 200).unwrap();
    let c = panels.render(300, 200).unwrap();
    assert_png_of(&std::fs::read(&q).unwrap(), &c);
    assert_eq!((c.width(), c.height()), (600, 400));
    assert!(count(&c, [0, 0, 300, 200], colour(0)) > 50);
    assert!(count(&c, [300, 0, 300, 200], colour(1)) > 50);
    assert!(count(&c, [0, 200, 300, 200], colour(2)) > 50);
    assert_eq!(
        count(&c, [300, 200, 300, 200], WHITE),
        300 * 200,
        "empty fourth panel"
    );
    assert_eq!(
        Panels::new(5)
            .push(stress_plot())
            .render(50, 40)
            .unwrap()
            .width(),
        50
    );
    assert_eq!(Panels::new(0).render(50, 40).unwrap().width(), 50);
    let names: Vec<_> = std::fs::read_dir(dir.join("figs")).unwrap().collect();
    assert_eq!(names.len(), 2, "no temporary files left");

    let file = dir.join("plain");
    std::fs::write(&file, b"").unwrap();
    let e = stress_plot()
        .write_png(&file.join("x.png"), 50, 40)
        .unwrap_err();
    assert!(matches!(e, GtmError::Io { .. }), "{e:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn canvas_primitives_clip_without_panicking() {
    let mut c = Canvas::new(20, 10, WHITE);
    c.line(-1e12, 5.0, 1e12, 5.0, BLACK, 1).unwrap();
    assert_eq!(count(&c, [0, 0, 20, 10], BLACK), 20);
    c.line(f64::NAN, 0.0, 3.0, 3.0, BLACK, 1).unwrap();
    c.fill_rect(i64::MAX - 1, i64::MIN, i64::MAX, i64::MAX, BLACK)
        .unwrap();
    c.fill_rect(-5, -5, 3, 100, BLACK).unwrap();
    c.fill_rect(0, 0, 2, 2, [99, 0, 99]).unwrap();
    assert_eq!(count(&c, [0, 0, 20, 10], [99, 0, 99]), 4);
    c.stroke_rect(-3, -3, 1000, 1000, BLACK).unwrap();
    c.fill_circle(-1e300, 4.0, 1e300, BLACK).unwrap();
    c.fill_circle(5.0, 5.0, f64::INFINITY, BLACK).unwrap();
    c.text(-1000, -1000, "clipped", BLACK, 0).unwrap();
    c.text_vertical(i64::MAX / 2, 0, "x", BLACK, 1).unwrap();
    let mut d = Canvas::new(20, 10, WHITE);
    d.fill_circle(10.0, 5.0, 2.0, BLACK).unwrap();
    let n = count(&d, [0, 0, 20, 10], BLACK);
    assert!((9..=25).contains(&n), "{n}");
    assert_eq!(count(&d, [0, 0, 7, 10], BLACK), 0);
    d.stroke_rect(0, 0, 20, 10, [0, 99, 0]).unwrap();
    assert_eq!(count(&d, [0, 0, 20, 10], [0, 99, 0]), 2 * 20 + 2 * 8);
    let e = Canvas::new(0, 0, WHITE);
    assert_eq!((e.width(), e.height()), (1, 1));
    assert_eq!(e.get(1, 0), None);
}

/// Writes figures for a visual check to the system temp directory:
/// `cargo test -p gtm-plot demo -- --ignored`.
#[test]
#[ignore]
fn demo_figure_for_inspection() {
    let eps: Vec<f64> = (0..=300).map(|i| i as f64 * 1.25e-5).collect();
    let sig: Vec<f64> = eps
        .iter()
        .map(|e| 228.0 * (e / 0.0030) * (1.0 - e / 0.0060) * 2.0)
        .collect();
    let cracks: Vec<f64> = eps.iter().map(|e| (e / 0.0037).powi(6) * 4200.0).collect();
    let a = LinePlot::new("(a) UCS: stress and cracks", "axial strain ε", "σ1 (MPa)")
        .with(Series::from_xy(
            "stress",
            &eps,
            &sig,
            colour(0),
            SeriesStyle::Line,
        ))
        .with(
            Series::from_xy("cracks", &eps, &cracks, colour(3), SeriesStyle::Line).on_right_axis(),
        )
        .y2_label("crack count")
        .legend(Legend::TopLeft);
    let b = LinePlot::new("(b) Markers, [x] <y> 50% 'q'", "x", "y: a_b = (c+d)/e")
        .with(Series::new(
            "pts",
            vec![(-3.0, -1.0), (-1.0, 2.0), (f64::NAN, 0.0), (2.0, 0.5)],
            colour(1),
            SeriesStyle::LineAndMarkers,
        ))
        .with(Series::new(
            "ref",
            vec![(-3.0, 0.0), (2.0, 0.0)],
            colour(2),
            SeriesStyle::Line,
        ));
    let c = LinePlot::new("(c) Pa, sci ticks", "time (s)", "stress (Pa)").with(Series::new(
        "p",
        (0..40)
            .map(|i| (i as f64 * 1e-4, 1.7e8 * (i as f64 / 10.0).sin()))
            .collect(),
        colour(4),
        SeriesStyle::Markers,
    ));
    let d = LinePlot::new("(d) log-log", "run time (s)", "error (%)")
        .with(Series::new(
            "err",
            (1..30)
                .map(|i| (i as f64 * 3.0, 100.0 / (i * i) as f64))
                .collect(),
            colour(5),
            SeriesStyle::LineAndMarkers,
        ))
        .x_log()
        .y_log();
    let dir = std::env::temp_dir().join("gtm-plot-demo");
    Panels::new(2)
        .push(a.clone())
        .push(b)
        .push(c)
        .push(d)
        .write_png(&dir.join("panels.png"), 640, 480)
        .unwrap();
    a.write_png(&dir.join("single.png"), 1000, 700).unwrap();
    a.write_png(&dir.join("small.png"), 400, 300).unwrap();
    let mut f = Canvas::new(500, 70, WHITE);
    f.text(
        4,
        4,
        " !\"#$%&'()*+,-./0123456789:;<=>?@ABCDEFGHIJKLMNOPQRSTUVWXYZ",
        BLACK,
        1,
    )
    .unwrap();
    f.text(4, 20, "[\\]^_`abcdefghijklmnopqrstuvwxyz{|}~", BLACK, 1)
        .unwrap();
    f.text(4, 36, "σ1 ε ν φ 0.0035 σ_ci", BLACK, 2).unwrap();
    f.write_png(&dir.join("font.png")).unwrap();
}
