//! [`LinePlot`] and [`Panels`]: line charts drawn with plotters.

use std::path::Path;

use gtm_core::Result;
use std::ops::Range;

use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::Shift;
use plotters::prelude::{
    ChartBuilder, Circle, DrawingArea, DrawingBackend, EmptyElement, IntoFont, PathElement,
    Rectangle, SeriesLabelPosition,
};
use plotters::style::{Color, TextStyle, TRANSPARENT};

use crate::canvas::{clip_segment, draw_label, text_box, Canvas, MAX_SIDE};
use crate::ticks::{
    log_label, log_ticks, log_ticks_within, nice_ticks, ticks_within, TickFormat, Ticks,
};
use crate::{draw_err, font_ready, rgb, write_png_file, Rgb, BLACK, FAMILY, GRID, WHITE};

/// How a [`Series`] is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeriesStyle {
    /// Straight segments between consecutive points.
    Line,
    /// A filled disc at each point.
    Markers,
    /// Both.
    LineAndMarkers,
}

/// The y axis a [`Series`] is scaled against.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum YAxis {
    /// The primary axis on the left.
    #[default]
    Left,
    /// The secondary axis on the right (drawn only when some series uses it).
    Right,
}

/// Where the legend box goes, inside the plot area.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Legend {
    /// No legend.
    None,
    /// Top-left corner.
    TopLeft,
    /// Top-right corner.
    #[default]
    TopRight,
    /// Bottom-left corner.
    BottomLeft,
    /// Bottom-right corner.
    BottomRight,
}

/// One data series of a [`LinePlot`].
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend entry; an empty name keeps the series out of the legend.
    pub name: String,
    /// `(x, y)` points in drawing order; a point with a non-finite coordinate is skipped as if
    /// absent (a line joins its finite neighbours).
    pub points: Vec<(f64, f64)>,
    /// Line and marker colour.
    pub colour: Rgb,
    /// Line, markers or both.
    pub style: SeriesStyle,
    /// The y axis the series is scaled against.
    pub axis: YAxis,
    /// Error bars: the half-width of point `k`'s bar, drawn from `y − e` to `y + e` with caps
    /// (empty: none; a missing, zero or non-finite entry draws no bar at that point).
    pub y_errors: Vec<f64>,
}

impl Series {
    /// A series on the left axis.
    pub fn new(
        name: impl Into<String>,
        points: Vec<(f64, f64)>,
        colour: Rgb,
        style: SeriesStyle,
    ) -> Self {
        Series {
            name: name.into(),
            points,
            colour,
            style,
            axis: YAxis::Left,
            y_errors: Vec::new(),
        }
    }

    /// The same series with error bars of half-width `errors[k]` at point `k`.
    pub fn with_y_errors(mut self, errors: Vec<f64>) -> Self {
        self.y_errors = errors;
        self
    }

    /// The ends `(x, y − e)`, `(x, y + e)` of the error bar of each point that has one.
    fn error_bars(&self) -> impl Iterator<Item = ((f64, f64), (f64, f64))> + '_ {
        self.points
            .iter()
            .zip(&self.y_errors)
            .filter(|(_, e)| e.is_finite() && **e > 0.0)
            .map(|(&(x, y), &e)| ((x, y - e), (x, y + e)))
    }

    /// A series from separate x and y columns (paired up to the shorter one).
    pub fn from_xy(
        name: impl Into<String>,
        xs: &[f64],
        ys: &[f64],
        colour: Rgb,
        style: SeriesStyle,
    ) -> Self {
        Self::new(
            name,
            xs.iter().copied().zip(ys.iter().copied()).collect(),
            colour,
            style,
        )
    }

    /// The same series scaled against the secondary (right) y axis.
    pub fn on_right_axis(mut self) -> Self {
        self.axis = YAxis::Right;
        self
    }
}

/// How an axis maps data to the page.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Scale {
    /// Evenly spaced values.
    #[default]
    Linear,
    /// Evenly spaced decades (base 10); points with a value ≤ 0 on this axis are skipped.
    Log,
}

impl Scale {
    /// The position of `v` on the axis (`log10 v` on a logarithmic one), `None` for a value
    /// the axis cannot show.
    fn map(self, v: f64) -> Option<f64> {
        match self {
            Scale::Linear => v.is_finite().then_some(v),
            Scale::Log => (v.is_finite() && v > 0.0).then(|| v.log10()),
        }
    }
}

/// A 2-D line chart: title, axis labels, series, optional fixed ranges, linear or logarithmic
/// axes, legend, and a secondary y axis on the right when a series asks for it.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct LinePlot {
    /// Title above the plot area (empty: none).
    pub title: String,
    /// Label under the x axis.
    pub x_label: String,
    /// Label of the left y axis (drawn vertically).
    pub y_label: String,
    /// Label of the right y axis.
    pub y2_label: String,
    /// The data, drawn in order.
    pub series: Vec<Series>,
    /// Fixed x range; `None`: automatic from the data, widened to whole ticks.
    pub x_range: Option<(f64, f64)>,
    /// Fixed left y range; `None`: automatic from the series on the left axis.
    pub y_range: Option<(f64, f64)>,
    /// Fixed right y range; `None`: automatic from the series on the right axis.
    pub y2_range: Option<(f64, f64)>,
    /// Scale of the x axis.
    pub x_scale: Scale,
    /// Scale of the left y axis.
    pub y_scale: Scale,
    /// Scale of the right y axis.
    pub y2_scale: Scale,
    /// Legend position.
    pub legend: Legend,
}

/// Where [`LinePlot::draw`] put the plot area, in pixels of the area drawn on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Frame {
    /// Plot area `[x, y, w, h]`: the frame lines are just outside, at `x - 1`, `x + w`, `y - 1`
    /// and `y + h`.
    area: [i64; 4],
}

/// Range of the finite values.
fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.filter(|v| v.is_finite()).fold(None, |acc, v| {
        Some(acc.map_or((v, v), |(a, b): (f64, f64)| (a.min(v), b.max(v))))
    })
}

/// One axis as drawn: its ticks in data units, scale and tick labels.
struct Axis {
    ticks: Ticks,
    scale: Scale,
    labels: Vec<String>,
}

impl Axis {
    /// Ticks for a fixed range if given, else for the data extent, else for 0..1 (1..10 on a
    /// logarithmic axis), with about `target` intervals.
    fn new(
        fixed: Option<(f64, f64)>,
        data: Option<(f64, f64)>,
        target: usize,
        scale: Scale,
    ) -> Self {
        let ticks = match (scale, fixed, data) {
            (Scale::Linear, Some((a, b)), _) => ticks_within(a, b, target),
            (Scale::Linear, None, Some((a, b))) => nice_ticks(a, b, target),
            (Scale::Linear, None, None) => nice_ticks(0.0, 1.0, target),
            (Scale::Log, Some((a, b)), _) => log_ticks_within(a, b, target),
            (Scale::Log, None, Some((a, b))) => log_ticks(a, b, target),
            (Scale::Log, None, None) => log_ticks(1.0, 10.0, target),
        };
        let labels = match scale {
            Scale::Linear => {
                let f = TickFormat::new(&ticks);
                ticks.values.iter().map(|&v| f.label(v)).collect()
            }
            Scale::Log => ticks.values.iter().map(|&v| log_label(v)).collect(),
        };
        Axis {
            ticks,
            scale,
            labels,
        }
    }

    /// The position of `v` on the axis.
    fn map(&self, v: f64) -> Option<f64> {
        self.scale.map(v)
    }

    /// The ends of the axis in axis positions (finite and ordered by construction of the ticks).
    fn range(&self) -> (f64, f64) {
        let m = |v: f64| self.map(v).unwrap_or(0.0);
        (m(self.ticks.lo), m(self.ticks.hi))
    }

    /// The plotters coordinate of the axis, with its ticks as key points.
    fn coord(&self) -> AxisCoord {
        let (lo, hi) = self.range();
        let keys = self.ticks.values.iter().filter_map(|&v| self.map(v));
        AxisCoord {
            lo,
            hi,
            keys: keys.collect(),
        }
    }

    /// The label of the tick nearest to the axis position `p`.
    fn label_at(&self, p: f64) -> String {
        let d = |v: f64| self.map(v).map_or(f64::INFINITY, |q| (q - p).abs());
        self.ticks
            .values
            .iter()
            .zip(&self.labels)
            .min_by(|a, b| d(*a.0).total_cmp(&d(*b.0)))
            .map(|(_, l)| l.clone())
            .unwrap_or_default()
    }

    /// The widest tick label in pixels.
    fn label_width(&self, font: f64) -> Result<i64> {
        self.labels
            .iter()
            .map(|l| text_box(l, font).map(|b| b.0))
            .try_fold(0, |m, w| Ok(w?.max(m)))
    }
}

/// A plotters axis coordinate: axis positions `lo..hi` mapped linearly onto the pixels, with
/// exactly the given key points (ticks and grid lines, no light lines).
#[derive(Clone, Debug)]
struct AxisCoord {
    lo: f64,
    hi: f64,
    keys: Vec<f64>,
}

impl Ranged for AxisCoord {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        let t = (v - self.lo) / (self.hi - self.lo);
        let len = f64::from(limit.1) - f64::from(limit.0);
        // `as` saturates, so far-off (already clipped) values cannot overflow.
        (f64::from(limit.0) + (len * t + 1e-3).floor()) as i32
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            Vec::new()
        } else {
            self.keys.clone()
        }
    }

    fn range(&self) -> Range<f64> {
        self.lo..self.hi
    }
}

/// The polyline through `pts` clipped to the rectangle `r`, as the runs of connected pieces
/// that lie inside it.
fn clipped_runs(pts: &[(f64, f64)], r: (f64, f64, f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut open = false;
    for s in pts.windows(2) {
        match clip_segment(s[0], s[1], r) {
            Some((a, b)) => {
                match runs.last_mut() {
                    Some(run) if open && a == s[0] => run.push(b),
                    _ => runs.push(vec![a, b]),
                }
                open = b == s[1];
            }
            None => open = false,
        }
    }
    runs
}

impl LinePlot {
    /// An empty chart with a title and axis labels.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
    ) -> Self {
        LinePlot {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            ..Default::default()
        }
    }

    /// Add a series (builder form of `plot.series.push`).
    pub fn with(mut self, series: Series) -> Self {
        self.series.push(series);
        self
    }

    /// Fix the x range.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = Some((lo, hi));
        self
    }

    /// Fix the left y range.
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = Some((lo, hi));
        self
    }

    /// Fix the right y range.
    pub fn y2_range(mut self, lo: f64, hi: f64) -> Self {
        self.y2_range = Some((lo, hi));
        self
    }

    /// Set the label of the right y axis.
    pub fn y2_label(mut self, label: impl Into<String>) -> Self {
        self.y2_label = label.into();
        self
    }

    /// Draw the x axis logarithmically.
    pub fn x_log(mut self) -> Self {
        self.x_scale = Scale::Log;
        self
    }

    /// Draw the left y axis logarithmically.
    pub fn y_log(mut self) -> Self {
        self.y_scale = Scale::Log;
        self
    }

    /// Draw the right y axis logarithmically.
    pub fn y2_log(mut self) -> Self {
        self.y2_scale = Scale::Log;
        self
    }

    /// Set the legend position ([`Legend::None`] hides it).
    pub fn legend(mut self, legend: Legend) -> Self {
        self.legend = legend;
        self
    }

    /// The chart on a white `width` × `height` canvas (each side clamped to
    /// `1..=`[`MAX_SIDE`]). Text, line width and markers scale with the size: factor
    /// `min(width, 4/3 height) / 320`, between 1 and 4 (2 at 640 × 480).
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`](gtm_core::GtmError::InvalidInput) when plotters fails to
    /// draw.
    pub fn render(&self, width: usize, height: usize) -> Result<Canvas> {
        let mut c = Canvas::new(width, height, WHITE);
        c.with_area(|a| self.draw(a))?;
        Ok(c)
    }

    /// Render and write a PNG file atomically (see [`Canvas::write_png`]).
    ///
    /// # Errors
    /// [`GtmError::Io`](gtm_core::GtmError::Io) naming the path when the write fails;
    /// [`GtmError::InvalidInput`](gtm_core::GtmError::InvalidInput) when drawing fails.
    pub fn write_png(&self, path: &Path, width: usize, height: usize) -> Result<()> {
        write_png_file(path, &self.render(width, height)?.encode_png()?)
    }

    /// The scale of the y axis `axis`.
    fn y_scale_of(&self, axis: YAxis) -> Scale {
        match axis {
            YAxis::Left => self.y_scale,
            YAxis::Right => self.y2_scale,
        }
    }

    /// The points of `s` both of whose coordinates its axes can show.
    fn shown<'s>(&self, s: &'s Series) -> impl Iterator<Item = &'s (f64, f64)> {
        let (xs, ys) = (self.x_scale, self.y_scale_of(s.axis));
        s.points
            .iter()
            .filter(move |p| xs.map(p.0).is_some() && ys.map(p.1).is_some())
    }

    /// The x axis with about `target` intervals.
    fn x_axis(&self, target: usize) -> Axis {
        let data = extent(self.series.iter().flat_map(|s| self.shown(s).map(|p| p.0)));
        Axis::new(self.x_range, data, target, self.x_scale)
    }

    /// The y axis `axis` with about `target` intervals.
    fn y_axis(&self, axis: YAxis, target: usize) -> Axis {
        let fixed = match axis {
            YAxis::Left => self.y_range,
            YAxis::Right => self.y2_range,
        };
        let on_axis = self.series.iter().filter(|s| s.axis == axis);
        let ys = self.y_scale_of(axis);
        let xs = self.x_scale;
        let data = extent(on_axis.flat_map(|s| {
            let bars = s
                .error_bars()
                .filter(move |(a, _)| xs.map(a.0).is_some())
                .flat_map(|(a, b)| [a.1, b.1])
                .filter(move |y| ys.map(*y).is_some());
            self.shown(s).map(|p| p.1).chain(bars)
        }));
        Axis::new(fixed, data, target, self.y_scale_of(axis))
    }

    /// Draw the chart over the whole of `area`.
    fn draw<DB: DrawingBackend>(&self, area: &DrawingArea<DB, Shift>) -> Result<Frame> {
        font_ready()?;
        let fail = |e| draw_err(&self.title, e);
        let (w, h) = area.dim_in_pixel();
        let (w, h) = (i64::from(w), i64::from(h));
        let k = ((w.min(h * 4 / 3)) as f64 / 320.0).clamp(1.0, 4.0);
        let font = 4.0 + 5.0 * k;
        let px = |f: f64| (f * k).round() as i64;
        let (gap, tick) = (px(3.0), px(4.0));
        let th = text_box("0Ag", font)?.1;
        let has_right = self.series.iter().any(|v| v.axis == YAxis::Right);
        let has_left = self.series.iter().any(|v| v.axis == YAxis::Left);
        let opt_line = |l: &str| if l.is_empty() { 0 } else { th + gap };

        let title_font = 1.15 * font;
        let caption = if self.title.is_empty() {
            0
        } else {
            text_box(&self.title, title_font)?.1 + 2 * gap
        };
        let bottom = tick + gap + th + opt_line(&self.x_label) + gap;
        let ph = (h - gap - caption - bottom).max(1);
        // The most ticks (up to `target`) whose labels keep `need` pixels apart.
        let fit = |make: &dyn Fn(usize) -> Axis,
                   target: usize,
                   room: i64,
                   need: &dyn Fn(&Axis) -> Result<i64>|
         -> Result<Axis> {
            let mut t = target;
            loop {
                let a = make(t);
                let n = a.ticks.values.len().max(2) as i64 - 1;
                if t <= 2 || room / n >= need(&a)? {
                    return Ok(a);
                }
                t -= 1;
            }
        };
        let y_target = (ph / px(30.0)).clamp(2, 10) as usize;
        let y_need = |_: &Axis| Ok(th + gap);
        let y = fit(&|t| self.y_axis(YAxis::Left, t), y_target, ph, &y_need)?;
        let y2 = fit(&|t| self.y_axis(YAxis::Right, t), y_target, ph, &y_need)?;
        let left = gap + opt_line(&self.y_label) + y.label_width(font)? + gap + tick;
        let right = if has_right {
            tick + gap + y2.label_width(font)? + gap + opt_line(&self.y2_label)
        } else {
            0
        };
        let margin_right = if has_right { gap } else { px(20.0) };
        let pw = (w - left - right - margin_right).max(1);
        let x_target = (pw / px(40.0)).clamp(2, 10) as usize;
        let x_need = |a: &Axis| Ok(a.label_width(font)? + 2 * gap);
        let x = fit(&|t| self.x_axis(t), x_target, pw, &x_need)?;

        let black = rgb(BLACK);
        let text = TextStyle::from((FAMILY, font).into_font()).color(&black);
        let size = |v: i64| v.clamp(0, i64::from(u32::MAX / 2)) as u32;
        let mut builder = ChartBuilder::on(area);
        builder
            .margin_top(size(gap))
            .margin_right(size(margin_right))
            .x_label_area_size(size(bottom))
            .y_label_area_size(size(left))
            .right_y_label_area_size(size(right));
        if !self.title.is_empty() {
            builder.caption(&self.title, (FAMILY, title_font));
        }
        let mut chart = builder
            .build_cartesian_2d(x.coord(), y.coord())
            .map_err(fail)?
            .set_secondary_coord(x.coord(), y2.coord());
        let (xf, yf, y2f) = (
            |v: &f64| x.label_at(*v),
            |v: &f64| y.label_at(*v),
            |v: &f64| y2.label_at(*v),
        );
        chart
            .configure_mesh()
            .x_label_formatter(&xf)
            .y_label_formatter(&yf)
            .x_labels(x.ticks.values.len())
            .y_labels(y.ticks.values.len())
            .label_style(text.clone())
            .bold_line_style(rgb(GRID))
            .light_line_style(TRANSPARENT)
            .axis_style(rgb(BLACK))
            .set_all_tick_mark_size(size(tick))
            .draw()
            .map_err(fail)?;
        if has_right {
            chart
                .configure_secondary_axes()
                .y_label_formatter(&y2f)
                .y_labels(y2.ticks.values.len())
                .label_style(text.clone())
                .axis_style(rgb(BLACK))
                .set_all_tick_mark_size(size(tick))
                .draw()
                .map_err(fail)?;
        }

        let line_width = k.floor() as u32;
        let marker = (1.5 * k + 1.0).round() as u32;
        let sample = px(16.0) as i32;
        let mut named = 0;
        for sr in &self.series {
            let ya = if sr.axis == YAxis::Right { &y2 } else { &y };
            let pts: Vec<(f64, f64)> = sr
                .points
                .iter()
                .filter_map(|&(a, b)| Some((x.map(a)?, ya.map(b)?)))
                .collect();
            let ((x0, x1), (y0, y1)) = (x.range(), ya.range());
            let rect = (x0, y0, x1, y1);
            let lines = sr.style != SeriesStyle::Markers;
            let runs = if lines {
                clipped_runs(&pts, rect)
            } else {
                Vec::new()
            };
            // plotters polygonises wide paths with truncated offsets, which thins them at some
            // angles: a wide line is drawn as one-pixel paths shifted over a square instead.
            let (bx, by) = area.get_base_pixel();
            let to_px = |p: &(f64, f64)| {
                let q = if sr.axis == YAxis::Right {
                    chart.secondary_plotting_area().map_coordinate(p)
                } else {
                    chart.plotting_area().map_coordinate(p)
                };
                (q.0 - bx, q.1 - by)
            };
            let pixel_runs: Vec<Vec<(i32, i32)>> =
                runs.iter().map(|r| r.iter().map(to_px).collect()).collect();
            let lw = line_width as i32;
            let stroke = rgb(sr.colour).stroke_width(1);
            // Error bars: the clipped vertical segment, and a cap at each end inside the area.
            let cap = marker as i32 + 1;
            for (a, b) in sr.error_bars() {
                let (Some(ax), Some(ay), Some(by)) = (x.map(a.0), ya.map(a.1), ya.map(b.1)) else {
                    continue;
                };
                let Some((p, q)) = clip_segment((ax, ay), (ax, by), rect) else {
                    continue;
                };
                let (p, q) = (to_px(&p), to_px(&q));
                for dx in (0..lw).map(|i| i - (lw - 1) / 2) {
                    let bar = vec![(p.0 + dx, p.1), (q.0 + dx, q.1)];
                    area.draw(&PathElement::new(bar, stroke)).map_err(fail)?;
                }
                for (end, at) in [(ay, p), (by, q)] {
                    if end >= y0 && end <= y1 {
                        let c = vec![(at.0 - cap, at.1), (at.0 + cap, at.1)];
                        area.draw(&PathElement::new(c, stroke)).map_err(fail)?;
                    }
                }
            }
            for run in &pixel_runs {
                for (dx, dy) in (0..lw * lw).map(|i| (i % lw - (lw - 1) / 2, i / lw - (lw - 1) / 2))
                {
                    let shifted: Vec<(i32, i32)> =
                        run.iter().map(|p| (p.0 + dx, p.1 + dy)).collect();
                    area.draw(&PathElement::new(shifted, stroke))
                        .map_err(fail)?;
                }
            }
            let none = std::iter::empty::<EmptyElement<(f64, f64), DB>>();
            let anno = if sr.axis == YAxis::Right {
                chart.draw_secondary_series(none)
            } else {
                chart.draw_series(none)
            }
            .map_err(fail)?;
            if !sr.name.is_empty() {
                let right = has_left && sr.axis == YAxis::Right;
                // The legend sample: a short line, a marker, or both (the part not drawn is
                // transparent, so that every style has one element type).
                let c = rgb(sr.colour);
                let shown = |on: bool| if on { c.to_rgba() } else { TRANSPARENT };
                let line = shown(sr.style != SeriesStyle::Markers).stroke_width(line_width);
                let dot = shown(sr.style != SeriesStyle::Line).filled();
                anno.label(format!(
                    "{}{}",
                    sr.name,
                    if right { " (right)" } else { "" }
                ))
                .legend(move |at| {
                    EmptyElement::at(at)
                        + PathElement::new(vec![(0, 0), (sample, 0)], line)
                        + Circle::new((sample / 2, 0), marker, dot)
                });
                named += 1;
            }
            if !lines || sr.style == SeriesStyle::LineAndMarkers || pts.len() == 1 {
                let inside = |p: &&(f64, f64)| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1;
                let fill = rgb(sr.colour).filled();
                let dots = pts
                    .iter()
                    .filter(inside)
                    .map(|&p| Circle::new(p, marker, fill));
                if sr.axis == YAxis::Right {
                    chart.draw_secondary_series(dots)
                } else {
                    chart.draw_series(dots)
                }
                .map_err(fail)?;
            }
        }

        let (xr, yr) = chart.plotting_area().get_pixel_range();
        let (bx, by) = area.get_base_pixel();
        // The frame encloses the plotting area, on the lines where plotters draws its axes.
        let frame = [
            (xr.start - 1 - bx, yr.start - 1 - by),
            (xr.end - bx, yr.end - by),
        ];
        area.draw(&Rectangle::new(frame, rgb(BLACK).stroke_width(1)))
            .map_err(fail)?;
        // Axis labels: centred on the plot area, outside the tick labels.
        let (ax, ay) = (i64::from(xr.start - bx), i64::from(yr.start - by));
        let (aw, ah) = (i64::from(xr.end - xr.start), i64::from(yr.end - yr.start));
        let (xw, _) = text_box(&self.x_label, font)?;
        let x_at = (ax + (aw - xw) / 2, ay + ah + tick + gap + th + gap);
        draw_label(area, &self.x_label, font, BLACK, x_at, false)?;
        let mid = |l: &str| -> Result<i64> { Ok(ay + (ah - text_box(l, font)?.0) / 2) };
        draw_label(
            area,
            &self.y_label,
            font,
            BLACK,
            (gap, mid(&self.y_label)?),
            true,
        )?;
        if has_right {
            let at = (w - margin_right - th, mid(&self.y2_label)?);
            draw_label(area, &self.y2_label, font, BLACK, at, true)?;
        }

        let position = match self.legend {
            Legend::TopLeft => Some(SeriesLabelPosition::UpperLeft),
            Legend::TopRight => Some(SeriesLabelPosition::UpperRight),
            Legend::BottomLeft => Some(SeriesLabelPosition::LowerLeft),
            Legend::BottomRight => Some(SeriesLabelPosition::LowerRight),
            Legend::None => None,
        };
        if let (Some(position), true) = (position, named > 0) {
            chart
                .configure_series_labels()
                .position(position)
                .margin(size(gap))
                .legend_area_size(size(i64::from(sample) + gap))
                .border_style(rgb(BLACK))
                .background_style(rgb(WHITE).filled())
                .label_font(text.clone())
                .draw()
                .map_err(fail)?;
        }
        Ok(Frame {
            area: [ax, ay, aw, ah],
        })
    }
}

/// Several [`LinePlot`]s in a grid, filled row by row, in one image.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Panels {
    /// Panels per row (0 counts as 1; more than there are plots shrinks to the plot count).
    pub cols: usize,
    /// The charts, row by row.
    pub plots: Vec<LinePlot>,
}

impl Panels {
    /// An empty grid with `cols` panels per row.
    pub fn new(cols: usize) -> Self {
        Panels {
            cols,
            plots: Vec::new(),
        }
    }

    /// Add a chart.
    pub fn push(mut self, plot: LinePlot) -> Self {
        self.plots.push(plot);
        self
    }

    /// All charts, each drawn on a `panel_w` × `panel_h` cell, on one canvas of
    /// `cols × panel_w` by `rows × panel_h` pixels (one blank panel when there is no chart; the
    /// whole is clamped to [`MAX_SIDE`] a side).
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`](gtm_core::GtmError::InvalidInput) when plotters fails to
    /// draw.
    pub fn render(&self, panel_w: usize, panel_h: usize) -> Result<Canvas> {
        let (pw, ph) = (panel_w.clamp(1, MAX_SIDE), panel_h.clamp(1, MAX_SIDE));
        let cols = self.cols.clamp(1, self.plots.len().max(1));
        let rows = self.plots.len().div_ceil(cols).max(1);
        let mut c = Canvas::new(cols.saturating_mul(pw), rows.saturating_mul(ph), WHITE);
        c.with_area(|root| {
            let cells = root.split_evenly((rows, cols));
            for (p, cell) in self.plots.iter().zip(&cells) {
                p.draw(cell)?;
            }
            Ok(())
        })?;
        Ok(c)
    }

    /// Render and write a PNG file atomically (see [`Canvas::write_png`]).
    ///
    /// # Errors
    /// [`GtmError::Io`](gtm_core::GtmError::Io) naming the path when the write fails;
    /// [`GtmError::InvalidInput`](gtm_core::GtmError::InvalidInput) when drawing fails.
    pub fn write_png(&self, path: &Path, panel_w: usize, panel_h: usize) -> Result<()> {
        write_png_file(path, &self.render(panel_w, panel_h)?.encode_png()?)
    }
}

#[cfg(test)]
mod tests;
