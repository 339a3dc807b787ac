//! Tests of the plot module: a PNG reader with its own inflate checks the encoder end to end.

use super::*;
use crate::test_util::TempDir;
use gtm_core::GtmError;

/// Deflate bit reader (LSB first).
struct Bits<'a> {
    data: &'a [u8],
    pos: usize,
}

impl Bits<'_> {
    fn bit(&mut self) -> u32 {
        let b = (self.data[self.pos / 8] >> (self.pos % 8)) & 1;
        self.pos += 1;
        u32::from(b)
    }
    fn bits(&mut self, n: u8) -> u32 {
        (0..n).fold(0, |v, i| v | self.bit() << i)
    }
    /// One symbol of the fixed literal/length code (MSB-first Huffman codes).
    fn fixed_symbol(&mut self) -> u32 {
        let mut code = (0..7).fold(0, |c, _| c << 1 | self.bit());
        if code <= 0x17 {
            return 256 + code;
        }
        code = code << 1 | self.bit();
        match code {
            0x30..=0xBF => code - 0x30,
            0xC0..=0xC7 => 280 + code - 0xC0,
            _ => 144 + (code << 1 | self.bit()) - 0x190,
        }
    }
}

/// A minimal inflate for stored and fixed-Huffman blocks (all the encoder produces).
fn inflate(data: &[u8]) -> Vec<u8> {
    let mut r = Bits { data, pos: 0 };
    let mut out: Vec<u8> = Vec::new();
    loop {
        let last = r.bit() == 1;
        match r.bits(2) {
            0 => {
                r.pos = r.pos.div_ceil(8) * 8;
                let len = r.bits(16) as usize;
                assert_eq!(r.bits(16) as usize, !len & 0xFFFF, "NLEN");
                out.extend_from_slice(&data[r.pos / 8..r.pos / 8 + len]);
                r.pos += 8 * len;
            }
            1 => loop {
                let sym = r.fixed_symbol();
                match sym {
                    0..=255 => out.push(sym as u8),
                    256 => break,
                    _ => {
                        let li = (sym - 257) as usize;
                        let len = usize::from(LEN_BASE[li]) + r.bits(LEN_EXTRA[li]) as usize;
                        let di = (0..5).fold(0, |c, _| c << 1 | r.bit()) as usize;
                        let dist = usize::from(DIST_BASE[di]) + r.bits(DIST_EXTRA[di]) as usize;
                        assert!(dist <= out.len() && dist <= 32768, "distance {dist}");
                        for _ in 0..len {
                            out.push(out[out.len() - dist]);
                        }
                    }
                }
            },
            t => panic!("unexpected block type {t}"),
        }
        if last {
            return out;
        }
    }
}

/// Parse a PNG, verifying the signature, every chunk's CRC, the zlib header and Adler-32, and
/// return `(width, height, pixels)` after undoing filter 0.
fn decode_png(png: &[u8]) -> (usize, usize, Vec<Rgb>) {
    assert_eq!(&png[..8], &PNG_SIGNATURE);
    let be = |b: &[u8]| u32::from_be_bytes([b[0], b[1], b[2], b[3]]);
    let (mut pos, mut kinds, mut ihdr, mut idat) = (8, Vec::new(), Vec::new(), Vec::new());
    while pos < png.len() {
        let len = be(&png[pos..]) as usize;
        let body = &png[pos + 4..pos + 8 + len];
        let crc = be(&png[pos + 8 + len..]);
        assert_eq!(crc, crc32(body), "CRC of chunk {}", kinds.len());
        let kind = String::from_utf8(body[..4].to_vec()).unwrap();
        match kind.as_str() {
            "IHDR" => ihdr = body[4..].to_vec(),
            "IDAT" => idat.extend_from_slice(&body[4..]),
            _ => {}
        }
        kinds.push(kind);
        pos += 12 + len;
    }
    assert_eq!(pos, png.len());
    assert_eq!(kinds.first().map(String::as_str), Some("IHDR"));
    assert_eq!(kinds.last().map(String::as_str), Some("IEND"));
    let (w, h) = (be(&ihdr[0..]) as usize, be(&ihdr[4..]) as usize);
    assert_eq!(&ihdr[8..], &[8, 2, 0, 0, 0], "8-bit RGB, no interlace");
    assert_eq!(idat[0] & 0x0F, 8, "deflate");
    assert_eq!(
        (u32::from(idat[0]) * 256 + u32::from(idat[1])) % 31,
        0,
        "FCHECK"
    );
    let raw = inflate(&idat[2..idat.len() - 4]);
    assert_eq!(be(&idat[idat.len() - 4..]), adler32(&raw), "Adler-32");
    assert_eq!(raw.len(), h * (3 * w + 1));
    let mut pixels = Vec::with_capacity(w * h);
    for row in raw.chunks(3 * w + 1) {
        assert_eq!(row[0], 0, "filter type 0");
        pixels.extend(row[1..].chunks(3).map(|p| [p[0], p[1], p[2]]));
    }
    (w, h, pixels)
}

/// A deterministic byte stream (64-bit LCG).
fn noise(n: usize, mut state: u64) -> Vec<u8> {
    (0..n)
        .map(|_| {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (state >> 56) as u8
        })
        .collect()
}

#[test]
fn crc32_and_adler32_match_reference_values() {
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    assert_eq!(crc32(b""), 0);
    assert_eq!(crc32(b"IEND"), 0xAE42_6082);
    assert_eq!(adler32(b"Wikipedia"), 0x11E6_0398);
    assert_eq!(adler32(b""), 1);
    // Long input: the blockwise modulo must agree with a per-byte one.
    let data = noise(100_000, 7);
    let (mut a, mut b) = (1u64, 0u64);
    for &x in &data {
        a = (a + u64::from(x)) % 65521;
        b = (b + a) % 65521;
    }
    assert_eq!(adler32(&data), ((b << 16) | a) as u32);
}

#[test]
fn deflate_round_trips_varied_data() {
    let mut inputs: Vec<Vec<u8>> = vec![
        vec![],
        vec![42],
        b"abc".to_vec(),
        vec![0; 100_000],
        noise(50_000, 1),
        b"sigma eps nu ".repeat(500),
    ];
    inputs.push((0..90_000u32).map(|i| (i % 3 * 80) as u8).collect());
    // A period longer than the 32 KiB window.
    let block = noise(40_000, 3);
    inputs.push([block.clone(), block].concat());
    for (i, data) in inputs.iter().enumerate() {
        assert_eq!(&inflate(&deflate_fixed(data)), data, "input {i}");
    }
    // Flat images compress well.
    let png = Canvas::new(800, 600, WHITE).encode_png();
    assert!(png.len() < 800 * 600 * 3 / 100, "{} bytes", png.len());
}

#[test]
fn png_has_signature_ihdr_valid_crcs_and_exact_pixels() {
    let mut c = Canvas::new(7, 5, [1, 2, 3]);
    let bytes = noise(7 * 5 * 3, 11);
    for (p, q) in c.pixels.iter_mut().zip(bytes.chunks(3)).step_by(2) {
        *p = [q[0], q[1], q[2]];
    }
    c.set(6, 4, [255, 0, 128]);
    let png = c.encode_png();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    assert_eq!(&png[12..16], b"IHDR");
    assert_eq!(&png[16..20], &7u32.to_be_bytes());
    assert_eq!(&png[20..24], &5u32.to_be_bytes());
    let (w, h, pixels) = decode_png(&png);
    assert_eq!((w, h), (7, 5));
    assert_eq!(pixels, c.pixels);
    // A rendered chart survives the round trip too.
    let chart = LinePlot::new("t", "x", "y")
        .with(Series::new(
            "s",
            vec![(0.0, 1.0), (1.0, 3.0)],
            colour(0),
            SeriesStyle::Line,
        ))
        .render(320, 240);
    assert_eq!(decode_png(&chart.encode_png()).2, chart.pixels);
}

#[test]
fn nice_ticks_for_typical_ranges() {
    for target in [4, 5, 6, 8] {
        let t = nice_ticks(0.0, 0.0037, target);
        assert!([0.0005, 0.001].contains(&t.step), "{t:?}");
        assert_eq!(t.lo, 0.0);
        assert!(t.hi >= 0.0037 && t.hi <= 0.0037 + t.step);
    }
    let t = nice_ticks(0.0, 228.0, 5);
    assert_eq!(t.step, 50.0);
    assert_eq!(t.values, vec![0.0, 50.0, 100.0, 150.0, 200.0, 250.0]);
    let t = nice_ticks(-37.0, -2.0, 6);
    assert_eq!((t.step, t.lo, t.hi), (10.0, -40.0, 0.0));
    assert_eq!(t.values.last(), Some(&0.0));
    let t = nice_ticks(-1.2e8, 3.4e8, 5);
    assert_eq!((t.step, t.lo, t.hi), (1e8, -2e8, 4e8));
    assert!(t.values.contains(&0.0));
    // Steps are 1, 2 or 5 × 10^k and the values are whole multiples of them.
    for (lo, hi) in [
        (0.1, 0.7),
        (3.0, 3.3),
        (-5e-7, 1e-6),
        (1e3, 9.9e3),
        (0.0, 1.0),
    ] {
        let t = nice_ticks(lo, hi, 6);
        let m = t.step / 10f64.powf(t.step.log10().floor());
        assert!(
            [1.0, 2.0, 5.0].iter().any(|f| (m - f).abs() < 1e-9),
            "{t:?}"
        );
        assert!(t.lo <= lo && t.hi >= hi && t.values.len() >= 3, "{t:?}");
        for v in &t.values {
            assert!(((v / t.step) - (v / t.step).round()).abs() < 1e-6, "{t:?}");
        }
    }
    // Reversed, empty and non-finite ranges give a usable axis.
    assert_eq!(nice_ticks(228.0, 0.0, 5), nice_ticks(0.0, 228.0, 5));
    for (lo, hi) in [
        (5.0, 5.0),
        (0.0, 0.0),
        (f64::NAN, f64::NAN),
        (f64::INFINITY, 2.0),
    ] {
        let t = nice_ticks(lo, hi, 5);
        assert!(
            t.hi > t.lo && t.step > 0.0 && !t.values.is_empty(),
            "{lo} {hi}: {t:?}"
        );
    }
    let t = nice_ticks(-1e308, 1e308, 5);
    assert!(t.lo.is_finite() && t.hi.is_finite() && t.hi > t.lo, "{t:?}");
    // A fixed range keeps its ends; the ticks lie inside.
    let t = ticks_within(0.0001, 0.0037, 5);
    assert_eq!((t.lo, t.hi, t.step), (0.0001, 0.0037, 0.001));
    assert_eq!(t.values.len(), 3);
    assert!(t.values.iter().all(|v| *v >= t.lo && *v <= t.hi));
}

#[test]
fn tick_labels_are_consistent_per_axis() {
    let lab = |t: Ticks| {
        let f = TickFormat::new(&t);
        t.values.iter().map(|&v| f.label(v)).collect::<Vec<_>>()
    };
    assert_eq!(
        lab(nice_ticks(0.0, 0.0037, 8))[..3],
        ["0", "0.0005", "0.0010"]
    );
    assert_eq!(lab(nice_ticks(0.0, 228.0, 5))[..2], ["0", "50"]);
    assert_eq!(
        lab(nice_ticks(-1.0, 1.0, 4)),
        ["-1.0", "-0.5", "0", "0.5", "1.0"]
    );
    assert_eq!(
        lab(nice_ticks(0.0, 1.6e8, 4))[1..],
        ["5.0e7", "1.0e8", "1.5e8", "2.0e8"]
    );
    assert_eq!(lab(nice_ticks(0.0, 4e-4, 4))[1], "1e-4");
}

/// Count the pixels of `colour` inside `[x, y, w, h]`.
fn count(c: &Canvas, r: [i64; 4], colour: Rgb) -> usize {
    let mut n = 0;
    for y in r[1].max(0)..(r[1] + r[3]).min(c.height as i64) {
        for x in r[0].max(0)..(r[0] + r[2]).min(c.width as i64) {
            n += usize::from(c.get(x as usize, y as usize) == Some(colour));
        }
    }
    n
}

fn stress_plot() -> LinePlot {
    let pts: Vec<(f64, f64)> = (0..=50)
        .map(|i| (i as f64 * 1e-4, i as f64 * 4.0))
        .collect();
    LinePlot::new("UCS test", "axial strain eps", "sigma (MPa)").with(Series::new(
        "stress",
        pts,
        PALETTE[3],
        SeriesStyle::Line,
    ))
}

#[test]
fn rendered_plot_shows_series_in_area_and_legend() {
    let plot = stress_plot();
    let mut c = Canvas::new(640, 480, WHITE);
    let f = plot.draw(&mut c);
    let [px, py, pw, ph] = f.area;
    assert!(px > 0 && py > 0 && px + pw < 640 && py + ph < 480, "{f:?}");
    assert_eq!(c.get(px as usize, py as usize), Some(BLACK), "frame corner");
    let red = PALETTE[3];
    let total = count(&c, [0, 0, 640, 480], red);
    // Only the line thickness may stick out of the area.
    assert!(
        count(&c, [px - 2, py - 2, pw + 5, ph + 5], red) == total && total > 300,
        "{total}"
    );
    // The data run from (0, 0) to (0.005, 200) on ticks 0..0.005 x 0..200: the middle point
    // (0.0025, 100) is in the middle of the area.
    let (cx, cy) = (px + pw / 2, py + ph / 2);
    assert!(
        count(&c, [cx - 3, cy - 3, 7, 7], red) > 0,
        "series at the centre"
    );
    let lg = f.legend.expect("legend drawn");
    assert!(
        lg[0] > px && lg[1] > py && lg[0] + lg[2] < px + pw,
        "{lg:?}"
    );
    let inner = [lg[0] + 1, lg[1] + 1, lg[2] - 2, lg[3] - 2];
    assert!(count(&c, inner, BLACK) > 60, "legend text");
    assert!(count(&c, lg, red) > 10, "legend sample");
    // Axis labels and titles are drawn outside the area.
    assert!(count(&c, [0, 0, px - 1, 480], BLACK) > 100, "y labels");
    assert!(
        count(&c, [0, py + ph + 2, 640, 480], BLACK) > 100,
        "x labels"
    );
    assert!(count(&c, [0, 0, 640, py - 1], BLACK) > 20, "title");
    // Without a name (or with Legend::None) there is no legend.
    let mut bare = plot.clone().legend(Legend::None);
    assert_eq!(bare.draw(&mut Canvas::new(640, 480, WHITE)).legend, None);
    bare.legend = Legend::BottomLeft;
    bare.series[0].name.clear();
    assert_eq!(bare.draw(&mut Canvas::new(640, 480, WHITE)).legend, None);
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
        let c = plot.render(400, 300);
        assert!(count(&c, [0, 0, 400, 300], PALETTE[2]) > 20, "{style:?}");
        // The axes come from the finite points only.
        assert_eq!(plot.x_ticks(5).hi, 4.0);
        assert_eq!(plot.y_ticks(YAxis::Left, 5).hi, 2.0);
    }
}

#[test]
fn degenerate_empty_and_extreme_plots_do_not_panic() {
    let red = PALETTE[3];
    let vertical = vec![(1.0, 0.0), (1.0, 5.0), (1.0, 2.0)];
    let cases = [
        vertical,
        vec![(2.0, 3.0)],
        vec![(2.0, 3.0), (2.0, 3.0)],
        vec![(f64::NAN, f64::NAN)],
        vec![(0.0, 1e300), (1e-300, -1e300)],
        vec![],
    ];
    for (i, pts) in cases.into_iter().enumerate() {
        let n_finite = pts
            .iter()
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .count();
        let plot = LinePlot::new("t", "x", "y").with(Series::new("s", pts, red, SeriesStyle::Line));
        let mut c = Canvas::new(500, 400, WHITE);
        let f = plot.draw(&mut c);
        let [px, py, pw, ph] = f.area;
        assert_eq!(
            c.get((px + pw) as usize, (py + ph) as usize),
            Some(BLACK),
            "case {i}"
        );
        if n_finite > 0 {
            assert!(count(&c, [px, py, pw + 1, ph + 1], red) > 0, "case {i}");
        }
        for (w, h) in [(1, 1), (12, 9), (40, 30)] {
            plot.render(w, h);
        }
    }
    // Fixed ranges that exclude the data, are reversed or empty.
    let plot = stress_plot()
        .x_range(1.0, 2.0)
        .y_range(5.0, 5.0)
        .y2_range(f64::NAN, 1.0);
    let c = plot.render(400, 300);
    assert_eq!(
        count(&c, [0, 0, 400, 300], PALETTE[3]),
        count(&c, [0, 0, 400, 80], PALETTE[3])
    );
}

#[test]
fn secondary_axis_scales_its_series_and_draws_labels() {
    let cracks: Vec<(f64, f64)> = (0..=50)
        .map(|i| (i as f64 * 1e-4, (i * i) as f64))
        .collect();
    let both = stress_plot()
        .with(Series::new("cracks", cracks, PALETTE[0], SeriesStyle::Markers).on_right_axis())
        .y2_label("crack count")
        .x_range(0.0, 0.005);
    let right = both.y_ticks(YAxis::Right, 6);
    assert_eq!((right.lo, right.hi), (0.0, 2500.0));
    assert_eq!(both.y_ticks(YAxis::Left, 6).hi, 200.0);
    let (mut c1, mut c2) = (Canvas::new(640, 480, WHITE), Canvas::new(640, 480, WHITE));
    let f1 = stress_plot().draw(&mut c1);
    let f2 = both.clone().y2_range(0.0, 2500.0).draw(&mut c2);
    let strip = |f: &Frame| {
        let [px, py, pw, ph] = f.area;
        [px + pw + 2, py, 640, ph]
    };
    assert_eq!(count(&c1, strip(&f1), BLACK), 0);
    assert!(
        count(&c2, strip(&f2), BLACK) > 100,
        "right tick labels and axis label"
    );
    // The last crack point (0.005, 2500) sits at the top-right corner of the area.
    let [px, py, pw, _] = f2.area;
    assert!(count(&c2, [px + pw - 4, py - 4, 9, 9], PALETTE[0]) > 5);
}

#[test]
fn font_covers_required_characters() {
    let required = "0123456789abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ.,-+=()%/:_<>[]'";
    let mut seen = Vec::new();
    for ch in required.chars() {
        let g = glyph(ch);
        assert!(g.iter().any(|&b| b != 0), "{ch:?} is blank");
        assert!(!seen.contains(&g), "{ch:?} duplicates another glyph");
        seen.push(g);
    }
    assert_eq!(glyph(' '), [0; 5]);
    assert_eq!(glyph('σ'), glyph('?'));
    assert_eq!(Canvas::text_width("", 2), 0);
    assert_eq!(Canvas::text_width("ab", 2), 22);
    // Horizontal and vertical text occupy transposed boxes.
    let bbox = |c: &Canvas| {
        let mut b = [usize::MAX, usize::MAX, 0, 0];
        for (i, p) in c.pixels.iter().enumerate() {
            if *p == BLACK {
                let (x, y) = (i % c.width, i / c.width);
                b = [b[0].min(x), b[1].min(y), b[2].max(x), b[3].max(y)];
            }
        }
        b
    };
    let mut h = Canvas::new(60, 60, WHITE);
    h.text(3, 4, "Hg", BLACK, 2);
    assert_eq!(bbox(&h), [3, 4, 3 + 22 - 1, 4 + 16 - 1]);
    let mut v = Canvas::new(60, 60, WHITE);
    v.text_vertical(3, 4, "Hg", BLACK, 2);
    assert_eq!(bbox(&v), [3, 4, 3 + 16 - 1, 4 + 22 - 1]);
    // Reading bottom to top: the 'H' (first letter) is at the bottom.
    assert_eq!(v.get(3, 4 + 21), Some(BLACK));
}

#[test]
fn canvas_primitives_clip_without_panicking() {
    let mut c = Canvas::new(20, 10, WHITE);
    c.line(-1e12, 5.0, 1e12, 5.0, BLACK, 3);
    assert_eq!(count(&c, [0, 0, 20, 10], BLACK), 60);
    c.line(f64::NAN, 0.0, 3.0, 3.0, BLACK, 1);
    c.line(0.0, 0.0, 0.0, 0.0, [9; 3], 0);
    assert_eq!(c.get(0, 0), Some([9; 3]));
    c.fill_rect(i64::MAX - 1, i64::MIN, i64::MAX, i64::MAX, BLACK);
    c.fill_rect(-5, -5, 3, 100, BLACK);
    c.fill_circle(-1e300, 4.0, 1e300, BLACK);
    c.fill_circle(5.0, 5.0, f64::INFINITY, BLACK);
    c.text(-1000, -1000, "clipped", BLACK, 0);
    c.text_vertical(i64::MAX / 2, 0, "x", BLACK, 1);
    let mut d = Canvas::new(20, 10, WHITE);
    d.fill_circle(10.0, 5.0, 2.0, BLACK);
    assert_eq!(count(&d, [0, 0, 20, 10], BLACK), 13);
    let mut e = Canvas::new(0, 0, WHITE);
    assert_eq!((e.width, e.height), (1, 1));
    e.blit(&d, -10, -5);
    assert_eq!(e.get(0, 0), Some(BLACK));
}

#[test]
fn write_png_files_and_panels() {
    let t = TempDir::new("plot");
    let p = t.path().join("figs/one.png");
    stress_plot().write_png(&p, 320, 240).unwrap();
    let (w, h, _) = decode_png(&std::fs::read(&p).unwrap());
    assert_eq!((w, h), (320, 240));

    let panels = (0..3).fold(Panels::new(2), |acc, i| {
        let mut plot = stress_plot();
        plot.series[0].colour = colour(i);
        acc.push(plot)
    });
    let q = t.path().join("figs/panels.png");
    panels.write_png(&q, 300, 200).unwrap();
    let (w, h, pixels) = decode_png(&std::fs::read(&q).unwrap());
    assert_eq!((w, h), (600, 400));
    let c = Canvas {
        width: w,
        height: h,
        pixels,
    };
    assert!(count(&c, [0, 0, 300, 200], colour(0)) > 50);
    assert!(count(&c, [300, 0, 300, 200], colour(1)) > 50);
    assert!(count(&c, [0, 200, 300, 200], colour(2)) > 50);
    assert_eq!(
        count(&c, [300, 200, 300, 200], WHITE),
        300 * 200,
        "empty fourth panel"
    );
    assert_eq!(Panels::new(5).push(stress_plot()).render(50, 40).width, 50);
    assert_eq!(Panels::new(0).render(50, 40).width, 50);
    let names: Vec<_> = std::fs::read_dir(t.path().join("figs")).unwrap().collect();
    assert_eq!(names.len(), 2, "no temporary files left");

    let file = t.path().join("plain");
    std::fs::write(&file, b"").unwrap();
    let e = Canvas::new(2, 2, WHITE)
        .write_png(&file.join("x.png"))
        .unwrap_err();
    assert!(matches!(e, GtmError::Io { .. }), "{e:?}");
}

#[test]
fn palette_colours_are_distinct_and_cycle() {
    for i in 0..10 {
        assert!(PALETTE[i + 1..].iter().all(|c| *c != PALETTE[i]));
        assert_eq!(colour(i), colour(i + 10));
    }
}

/// Writes a four-panel demo figure to the system temp directory for a visual check:
/// `cargo test -p gtm-io plot::tests::demo -- --ignored`.
#[test]
#[ignore]
fn demo_figure_for_inspection() {
    let eps: Vec<f64> = (0..=300).map(|i| i as f64 * 1.25e-5).collect();
    let sig: Vec<f64> = eps
        .iter()
        .map(|e| 228.0 * (e / 0.0030) * (1.0 - e / 0.0060) * 2.0)
        .collect();
    let cracks: Vec<f64> = eps.iter().map(|e| (e / 0.0037).powi(6) * 4200.0).collect();
    let a = LinePlot::new(
        "(a) UCS: stress and cracks",
        "axial strain eps",
        "sigma_1 (MPa)",
    )
    .with(Series::from_xy(
        "stress",
        &eps,
        &sig,
        colour(0),
        SeriesStyle::Line,
    ))
    .with(Series::from_xy("cracks", &eps, &cracks, colour(3), SeriesStyle::Line).on_right_axis())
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
    let d = LinePlot::new("(d) empty", "", "");
    let dir = std::env::temp_dir().join("gtm-plot-demo");
    Panels::new(2)
        .push(a.clone())
        .push(b)
        .push(c)
        .push(d)
        .write_png(&dir.join("panels.png"), 640, 480)
        .unwrap();
    a.write_png(&dir.join("single.png"), 800, 600).unwrap();
    a.write_png(&dir.join("small.png"), 400, 300).unwrap();
    let mut f = Canvas::new(400, 60, WHITE);
    f.text(
        4,
        4,
        " !\"#$%&'()*+,-./0123456789:;<=>?@ABCDEFGHIJKLMNOPQRSTUVWXYZ",
        BLACK,
        1,
    );
    f.text(4, 20, "[\\]^_`abcdefghijklmnopqrstuvwxyz{|}~", BLACK, 1);
    f.text(4, 36, "sigma eps nu 0.0035", BLACK, 2);
    f.write_png(&dir.join("font.png")).unwrap();
}
