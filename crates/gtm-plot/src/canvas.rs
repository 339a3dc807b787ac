//! [`Canvas`]: an RGB raster drawn on by plotters' bitmap backend, encoded as PNG.

use std::path::Path;

use gtm_core::{GtmError, Result};
use image::ImageEncoder;
use plotters::coord::Shift;
use plotters::prelude::{
    BitMapBackend, Circle, DrawingArea, DrawingBackend, IntoDrawingArea, IntoFont, PathElement,
    Rectangle,
};
use plotters::style::{Color, FontTransform};

use crate::{draw_err, font_ready, rgb, write_png_file, Rgb, FAMILY};

/// The largest width or height of a canvas in pixels; larger requests are clamped to it.
pub const MAX_SIDE: usize = 16_384;

/// The font size in pixels of text drawn at scale 1 (about the line height of a 5 × 7 bitmap
/// font at that scale).
const PX_PER_SCALE: f64 = 10.0;

/// The font size in pixels of `scale`.
fn font_px(scale: u32) -> f64 {
    PX_PER_SCALE * f64::from(scale.max(1))
}

/// Width and height in pixels of `s` in the plot font of `size` pixels.
pub(crate) fn text_box(s: &str, size: f64) -> Result<(i64, i64)> {
    if s.is_empty() {
        return Ok((0, 0));
    }
    let (w, h) = (FAMILY, size)
        .into_font()
        .box_size(s)
        .map_err(|e| draw_err(s, e))?;
    Ok((i64::from(w), i64::from(h)))
}

/// Draw `s` in the plot font of `size` pixels in `colour` with the top-left corner of its box
/// at `at`; `vertical` turns it a quarter anticlockwise (reading bottom to top, as a y-axis
/// label), and the box is then the text's height wide and its width tall.
///
/// # Errors
/// [`GtmError::InvalidInput`] when the font cannot be used or plotters fails to draw.
pub(crate) fn draw_label<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    s: &str,
    size: f64,
    colour: Rgb,
    at: (i64, i64),
    vertical: bool,
) -> Result<()> {
    font_ready()?;
    let (w, _) = text_box(s, size)?;
    if w == 0 {
        return Ok(());
    }
    let font = (FAMILY, size).into_font();
    let (font, y) = if vertical {
        (
            font.transform(FontTransform::Rotate270),
            at.1.saturating_add(w),
        )
    } else {
        (font, at.1)
    };
    let c = rgb(colour);
    area.draw_text(s, &font.color(&c), (px(at.0), px(y)))
        .map_err(|e| draw_err(s, e))
}

/// How far outside the canvas a coordinate may lie before it is clamped (so that plotters'
/// rasterisers neither overflow nor loop over millions of pixels).
const FAR: i64 = 1 << 20;

/// A pixel coordinate as plotters takes it, clamped to within [`FAR`] of the canvas.
fn px(v: i64) -> i32 {
    v.clamp(-FAR, FAR + MAX_SIDE as i64) as i32
}

/// Clip the segment `a`–`b` to the rectangle `(xmin, ymin, xmax, ymax)` (Liang–Barsky).
/// `None` when nothing is inside or a coordinate is not finite.
pub(crate) fn clip_segment(
    a: (f64, f64),
    b: (f64, f64),
    r: (f64, f64, f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (b.0 - a.0, b.1 - a.1);
    if !(a.0.is_finite() && a.1.is_finite() && dx.is_finite() && dy.is_finite()) {
        return None;
    }
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (p, q) in [
        (-dx, a.0 - r.0),
        (dx, r.2 - a.0),
        (-dy, a.1 - r.1),
        (dy, r.3 - a.1),
    ] {
        if p == 0.0 {
            if q < 0.0 {
                return None;
            }
        } else if p < 0.0 {
            t0 = t0.max(q / p);
        } else {
            t1 = t1.min(q / p);
        }
        if t0 > t1 {
            return None;
        }
    }
    let at = |t: f64| {
        if t == 0.0 {
            a
        } else if t == 1.0 {
            b
        } else {
            (a.0 + t * dx, a.1 + t * dy)
        }
    };
    Some((at(t0), at(t1)))
}

/// An RGB raster image, row-major from the top-left pixel, drawn on with plotters.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Canvas {
    width: usize,
    height: usize,
    /// `3 * width * height` bytes, RGB, row by row from the top.
    rgb: Vec<u8>,
}

impl Canvas {
    /// A `width` × `height` canvas filled with `background`; each side is clamped to
    /// `1..=`[`MAX_SIDE`].
    pub fn new(width: usize, height: usize, background: Rgb) -> Self {
        let (width, height) = (width.clamp(1, MAX_SIDE), height.clamp(1, MAX_SIDE));
        Canvas {
            width,
            height,
            rgb: background.repeat(width * height),
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// The pixel at `(x, y)`, `None` outside the canvas.
    pub fn get(&self, x: usize, y: usize) -> Option<Rgb> {
        (x < self.width && y < self.height).then(|| {
            let i = 3 * (y * self.width + x);
            [self.rgb[i], self.rgb[i + 1], self.rgb[i + 2]]
        })
    }

    /// Run `f` on the whole canvas as a plotters drawing area.
    pub(crate) fn with_area<T>(
        &mut self,
        f: impl FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<T>,
    ) -> Result<T> {
        let size = (self.width as u32, self.height as u32);
        let area = BitMapBackend::with_buffer(&mut self.rgb, size).into_drawing_area();
        let out = f(&area)?;
        area.present().map_err(|e| draw_err("canvas", e))?;
        Ok(out)
    }

    /// Fill the `w` × `h` rectangle whose top-left pixel is `(x, y)`, clipped to the canvas.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] when plotters fails to draw.
    pub fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, colour: Rgb) -> Result<()> {
        if w <= 0 || h <= 0 {
            return Ok(());
        }
        // plotters fills up to the lower-right corner, exclusive.
        let c = [
            (px(x), px(y)),
            (px(x.saturating_add(w)), px(y.saturating_add(h))),
        ];
        self.with_area(|a| {
            a.draw(&Rectangle::new(c, rgb(colour).filled()))
                .map_err(|e| draw_err("rectangle", e))
        })
    }

    /// Draw the one-pixel outline of the `w` × `h` rectangle with top-left pixel `(x, y)`.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] when plotters fails to draw.
    pub fn stroke_rect(&mut self, x: i64, y: i64, w: i64, h: i64, colour: Rgb) -> Result<()> {
        if w <= 0 || h <= 0 {
            return Ok(());
        }
        let (x1, y1) = (x.saturating_add(w - 1), y.saturating_add(h - 1));
        let c = [(px(x), px(y)), (px(x1), px(y1))];
        self.with_area(|a| {
            a.draw(&Rectangle::new(c, rgb(colour).stroke_width(1)))
                .map_err(|e| draw_err("rectangle", e))
        })
    }

    /// Draw a straight line from `(x0, y0)` to `(x1, y1)`, `thickness` pixels wide (0 counts as
    /// 1), clipped to the canvas. A line with a non-finite end is not drawn.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] when plotters fails to draw.
    pub fn line(
        &mut self,
        x0: f64,
        y0: f64,
        x1: f64,
        y1: f64,
        colour: Rgb,
        thickness: u32,
    ) -> Result<()> {
        let m = f64::from(thickness.max(1)) + 1.0;
        let bounds = (-m, -m, self.width as f64 + m, self.height as f64 + m);
        let Some((a, b)) = clip_segment((x0, y0), (x1, y1), bounds) else {
            return Ok(());
        };
        let p = |(x, y): (f64, f64)| (px(x.round() as i64), px(y.round() as i64));
        let path = vec![p(a), p(b)];
        let style = rgb(colour).stroke_width(thickness.max(1));
        self.with_area(|a| {
            a.draw(&PathElement::new(path, style))
                .map_err(|e| draw_err("line", e))
        })
    }

    /// Fill the disc of radius `r` centred at `(cx, cy)`; nothing for a non-finite argument or a
    /// negative radius. Centres and radii beyond a million pixels are clamped to that.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] when plotters fails to draw.
    pub fn fill_circle(&mut self, cx: f64, cy: f64, r: f64, colour: Rgb) -> Result<()> {
        if !(cx.is_finite() && cy.is_finite() && r.is_finite()) || r < 0.0 {
            return Ok(());
        }
        let c = (px(cx.round() as i64), px(cy.round() as i64));
        let r = r.min(FAR as f64).round() as u32;
        self.with_area(|a| {
            a.draw(&Circle::new(c, r, rgb(colour).filled()))
                .map_err(|e| draw_err("disc", e))
        })
    }

    /// Width and height in pixels of `s` drawn by [`Canvas::text`] at `scale`.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] when the font cannot be used.
    pub fn text_size(s: &str, scale: u32) -> Result<(i64, i64)> {
        font_ready()?;
        text_box(s, font_px(scale))
    }

    /// Width in pixels of `s` drawn by [`Canvas::text`] at `scale`.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] when the font cannot be used.
    pub fn text_width(s: &str, scale: u32) -> Result<i64> {
        Ok(Self::text_size(s, scale)?.0)
    }

    /// Draw `s` left to right with its top-left corner at `(x, y)`, anti-aliased, in DejaVu Sans
    /// of `10 × scale` pixels (0 counts as 1).
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] when the font cannot be used or plotters fails to draw.
    pub fn text(&mut self, x: i64, y: i64, s: &str, colour: Rgb, scale: u32) -> Result<()> {
        self.with_area(|a| draw_label(a, s, font_px(scale), colour, (x, y), false))
    }

    /// Draw `s` turned a quarter anticlockwise (reading bottom to top, as a y-axis label) with
    /// the top-left corner of its box at `(x, y)`: the box is the text's height wide and its
    /// width tall.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] when the font cannot be used or plotters fails to draw.
    pub fn text_vertical(
        &mut self,
        x: i64,
        y: i64,
        s: &str,
        colour: Rgb,
        scale: u32,
    ) -> Result<()> {
        self.with_area(|a| draw_label(a, s, font_px(scale), colour, (x, y), true))
    }

    /// The canvas as a PNG file: 8-bit RGB, no interlace.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] when the encoder fails.
    pub fn encode_png(&self) -> Result<Vec<u8>> {
        let mut out = Vec::new();
        image::codecs::png::PngEncoder::new(&mut out)
            .write_image(
                &self.rgb,
                self.width as u32,
                self.height as u32,
                image::ColorType::Rgb8,
            )
            .map_err(|e| GtmError::invalid("png", "canvas", e.to_string()))?;
        Ok(out)
    }

    /// Write the canvas as a PNG file atomically (temporary file in the same directory, fsync,
    /// rename; parent directories are created).
    ///
    /// # Errors
    /// [`GtmError::Io`] naming the path when the write fails.
    pub fn write_png(&self, path: &Path) -> Result<()> {
        write_png_file(path, &self.encode_png()?)
    }
}
