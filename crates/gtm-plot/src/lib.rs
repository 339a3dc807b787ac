//! `gtm-plot`: the PNG plots of gtm, drawn with [plotters](https://docs.rs/plotters) on its
//! bitmap backend with an embedded font (DejaVu Sans, `fonts/`), so no system library is needed.
//!
//! * [`LinePlot`]: a 2-D chart with "nice" ticks (1, 2, 5 × 10^k, or decades on a
//!   [logarithmic](Scale::Log) axis), grid, legend and an optional secondary y axis on the right
//!   (crack count against strain beside the stress).
//! * [`Panels`]: several charts in a grid in one image (a paper figure with four subplots).
//! * [`Canvas`]: an RGB raster with rectangles, lines, discs and text, for the pictures that are
//!   not charts (the mid-plane cross sections of a specimen).
//!
//! This crate knows no units: write them into the labels (`"axial stress σ1 (MPa)"`). Text is
//! anti-aliased and covers the font's Unicode range, Greek letters (σ, ν, ε) included. Pixel
//! coordinates start at the top-left corner, x to the right and y down. Drawing never panics:
//! everything is clipped to the image, non-finite data (and non-positive data on a logarithmic
//! axis) are skipped, and failures are [`gtm_core::GtmError`]s.

#![warn(missing_docs)]

mod canvas;
mod chart;
mod ticks;

use std::path::Path;
use std::sync::OnceLock;

use gtm_core::{GtmError, Result};
use plotters::style::FontStyle;

pub use canvas::{Canvas, MAX_SIDE};
pub use chart::{Legend, LinePlot, Panels, Scale, Series, SeriesStyle, YAxis};
pub use ticks::{log_ticks, log_ticks_within, nice_step, nice_ticks, ticks_within, Ticks};

/// An 8-bit RGB colour.
pub type Rgb = [u8; 3];
/// White, the background of plots.
pub const WHITE: Rgb = [255, 255, 255];
/// Black, the colour of frames and text.
pub const BLACK: Rgb = [0, 0, 0];
/// The light grey of grid lines.
pub const GRID: Rgb = [228, 228, 228];

/// Ten distinct colours (the "tab10" palette), in the order series are usually coloured.
pub const PALETTE: [Rgb; 10] = [
    [31, 119, 180],
    [255, 127, 14],
    [44, 160, 44],
    [214, 39, 40],
    [148, 103, 189],
    [140, 86, 75],
    [227, 119, 194],
    [127, 127, 127],
    [188, 189, 34],
    [23, 190, 207],
];

/// The `i`-th colour of [`PALETTE`], cycling after ten.
pub fn colour(i: usize) -> Rgb {
    PALETTE[i % PALETTE.len()]
}

/// The plotters colour of `c`.
fn rgb(c: Rgb) -> plotters::style::RGBColor {
    plotters::style::RGBColor(c[0], c[1], c[2])
}

/// The embedded font: DejaVu Sans (Bitstream Vera licence, `fonts/DejaVuSans-LICENSE.txt`).
const FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// The font family every text of this crate is drawn in.
const FAMILY: &str = "sans-serif";

/// Register the embedded font as plotters' `"sans-serif"` once per process.
///
/// # Errors
/// [`GtmError::InvalidInput`] when the font data cannot be parsed (a broken build).
fn font_ready() -> Result<()> {
    static READY: OnceLock<bool> = OnceLock::new();
    let ok = *READY
        .get_or_init(|| plotters::style::register_font(FAMILY, FontStyle::Normal, FONT).is_ok());
    if ok {
        Ok(())
    } else {
        Err(GtmError::invalid(
            "gtm-plot font",
            "DejaVuSans.ttf",
            "the embedded font could not be parsed",
        ))
    }
}

/// A drawing failure of plotters as a [`GtmError::InvalidInput`] naming what was drawn.
fn draw_err(what: &str, e: impl std::fmt::Display) -> GtmError {
    GtmError::invalid("plot", what, format!("drawing failed: {e}"))
}

/// Write `bytes` to `path` atomically with [`gtm_io::write_atomic`] (hidden temporary file in
/// the same directory, fsync, rename; parent directories created; an earlier `path` is left as
/// it was on failure).
///
/// # Errors
/// [`GtmError::Io`] naming the path when it has no file name or a step fails.
fn write_png_file(path: &Path, bytes: &[u8]) -> Result<()> {
    gtm_io::write_atomic(path, bytes)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::fs;

    #[test]
    fn palette_colours_are_distinct_and_cycle() {
        for (i, c) in PALETTE.iter().enumerate() {
            assert!(!PALETTE[..i].contains(c), "colour {i} repeats");
            assert_eq!(colour(i), colour(i + PALETTE.len()));
        }
        assert!(!PALETTE.contains(&WHITE) && !PALETTE.contains(&BLACK));
    }

    #[test]
    fn the_embedded_font_registers() {
        assert!(FONT.starts_with(&[0, 1, 0, 0]), "a TrueType file");
        font_ready().unwrap();
        font_ready().unwrap();
    }

    #[test]
    fn png_files_are_written_atomically_and_errors_name_the_path() {
        let dir = std::env::temp_dir().join(format!("gtm-plot-write-{}", std::process::id()));
        let path = dir.join("sub").join("a.png");
        write_png_file(&path, b"one").unwrap();
        write_png_file(&path, b"two").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"two");
        let left: Vec<_> = fs::read_dir(dir.join("sub")).unwrap().collect();
        assert_eq!(left.len(), 1, "no temporary file is left behind");
        // A directory in the way: an Io error naming the path, the directory untouched.
        let e = write_png_file(&dir.join("sub"), b"x").unwrap_err();
        assert!(
            matches!(&e, GtmError::Io { path, .. } if path.ends_with("sub")),
            "{e}"
        );
        assert!(dir.join("sub").is_dir());
        assert!(write_png_file(Path::new("/"), b"x").is_err());
        fs::remove_dir_all(&dir).unwrap();
    }
}
