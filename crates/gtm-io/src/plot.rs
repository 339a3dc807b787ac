//! PNG plots without external dependencies.
//!
//! * [`Canvas`]: an RGB raster with lines, rectangles, discs and an embedded 5×7 bitmap font
//!   (printable ASCII), encoded by a hand-written PNG writer: one zlib stream with a single
//!   fixed-Huffman deflate block (greedy LZ77), CRC-32 and Adler-32 by hand, 8-bit RGB, filter 0.
//! * [`LinePlot`]: a 2-D chart with "nice" ticks (1, 2, 5 × 10^k), grid, legend and an optional
//!   secondary y axis on the right (crack count against strain beside the stress).
//! * [`Panels`]: several charts in a grid in one image (a paper figure with four subplots).
//!
//! This is a drawing module and knows no units: write them into the labels
//! (`"axial stress (MPa)"`) and Greek letters as words (`"sigma"`, `"eps"`, `"nu"`). Pixel
//! coordinates start at the top-left corner, x to the right and y down. Drawing never panics:
//! everything is clipped to the canvas and non-finite data are skipped.

use std::path::Path;

use gtm_core::Result;

use crate::atomic::write_atomic;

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

/// Glyphs of ASCII 32..=126, five columns each, bit `r` of a column = row `r` from the top
/// (rows 0..=6 hold capitals and digits, row 7 the descenders).
#[rustfmt::skip]
const FONT: [[u8; 5]; 95] = [
    [0x00,0x00,0x00,0x00,0x00], [0x00,0x00,0x5F,0x00,0x00], [0x00,0x07,0x00,0x07,0x00], [0x14,0x7F,0x14,0x7F,0x14], // ' ' ! " #
    [0x24,0x2A,0x7F,0x2A,0x12], [0x23,0x13,0x08,0x64,0x62], [0x36,0x49,0x55,0x22,0x50], [0x00,0x05,0x03,0x00,0x00], // $ % & '
    [0x00,0x1C,0x22,0x41,0x00], [0x00,0x41,0x22,0x1C,0x00], [0x14,0x08,0x3E,0x08,0x14], [0x08,0x08,0x3E,0x08,0x08], // ( ) * +
    [0x00,0xA0,0x60,0x00,0x00], [0x08,0x08,0x08,0x08,0x08], [0x00,0x60,0x60,0x00,0x00], [0x20,0x10,0x08,0x04,0x02], // , - . /
    [0x3E,0x51,0x49,0x45,0x3E], [0x00,0x42,0x7F,0x40,0x00], [0x42,0x61,0x51,0x49,0x46], [0x21,0x41,0x45,0x4B,0x31], // 0 1 2 3
    [0x18,0x14,0x12,0x7F,0x10], [0x27,0x45,0x45,0x45,0x39], [0x3C,0x4A,0x49,0x49,0x30], [0x01,0x71,0x09,0x05,0x03], // 4 5 6 7
    [0x36,0x49,0x49,0x49,0x36], [0x06,0x49,0x49,0x29,0x1E], [0x00,0x36,0x36,0x00,0x00], [0x00,0x56,0x36,0x00,0x00], // 8 9 : ;
    [0x08,0x14,0x22,0x41,0x00], [0x14,0x14,0x14,0x14,0x14], [0x00,0x41,0x22,0x14,0x08], [0x02,0x01,0x51,0x09,0x06], // < = > ?
    [0x32,0x49,0x79,0x41,0x3E], [0x7E,0x11,0x11,0x11,0x7E], [0x7F,0x49,0x49,0x49,0x36], [0x3E,0x41,0x41,0x41,0x22], // @ A B C
    [0x7F,0x41,0x41,0x22,0x1C], [0x7F,0x49,0x49,0x49,0x41], [0x7F,0x09,0x09,0x09,0x01], [0x3E,0x41,0x49,0x49,0x7A], // D E F G
    [0x7F,0x08,0x08,0x08,0x7F], [0x00,0x41,0x7F,0x41,0x00], [0x20,0x40,0x41,0x3F,0x01], [0x7F,0x08,0x14,0x22,0x41], // H I J K
    [0x7F,0x40,0x40,0x40,0x40], [0x7F,0x02,0x0C,0x02,0x7F], [0x7F,0x04,0x08,0x10,0x7F], [0x3E,0x41,0x41,0x41,0x3E], // L M N O
    [0x7F,0x09,0x09,0x09,0x06], [0x3E,0x41,0x51,0x21,0x5E], [0x7F,0x09,0x19,0x29,0x46], [0x46,0x49,0x49,0x49,0x31], // P Q R S
    [0x01,0x01,0x7F,0x01,0x01], [0x3F,0x40,0x40,0x40,0x3F], [0x1F,0x20,0x40,0x20,0x1F], [0x3F,0x40,0x38,0x40,0x3F], // T U V W
    [0x63,0x14,0x08,0x14,0x63], [0x07,0x08,0x70,0x08,0x07], [0x61,0x51,0x49,0x45,0x43], [0x00,0x7F,0x41,0x41,0x00], // X Y Z [
    [0x02,0x04,0x08,0x10,0x20], [0x00,0x41,0x41,0x7F,0x00], [0x04,0x02,0x01,0x02,0x04], [0x80,0x80,0x80,0x80,0x80], // \ ] ^ _
    [0x00,0x01,0x02,0x04,0x00], [0x20,0x54,0x54,0x54,0x78], [0x7F,0x48,0x44,0x44,0x38], [0x38,0x44,0x44,0x44,0x20], // ` a b c
    [0x38,0x44,0x44,0x48,0x7F], [0x38,0x54,0x54,0x54,0x18], [0x08,0x7E,0x09,0x01,0x02], [0x18,0xA4,0xA4,0xA4,0x7C], // d e f g
    [0x7F,0x08,0x04,0x04,0x78], [0x00,0x44,0x7D,0x40,0x00], [0x40,0x80,0x84,0x7D,0x00], [0x7F,0x10,0x28,0x44,0x00], // h i j k
    [0x00,0x41,0x7F,0x40,0x00], [0x7C,0x04,0x18,0x04,0x78], [0x7C,0x08,0x04,0x04,0x78], [0x38,0x44,0x44,0x44,0x38], // l m n o
    [0xFC,0x24,0x24,0x24,0x18], [0x18,0x24,0x24,0x24,0xFC], [0x7C,0x08,0x04,0x04,0x08], [0x48,0x54,0x54,0x54,0x20], // p q r s
    [0x04,0x3F,0x44,0x40,0x20], [0x3C,0x40,0x40,0x20,0x7C], [0x1C,0x20,0x40,0x20,0x1C], [0x3C,0x40,0x30,0x40,0x3C], // t u v w
    [0x44,0x28,0x10,0x28,0x44], [0x1C,0xA0,0xA0,0xA0,0x7C], [0x44,0x64,0x54,0x4C,0x44], [0x00,0x08,0x36,0x41,0x00], // x y z {
    [0x00,0x00,0x7F,0x00,0x00], [0x00,0x41,0x36,0x08,0x00], [0x08,0x04,0x08,0x10,0x08],                              // | } ~
];

/// The glyph of `c`; characters outside printable ASCII are drawn as `?`.
fn glyph(c: char) -> [u8; 5] {
    let i = c as usize;
    FONT[if (32..127).contains(&i) { i - 32 } else { 31 }]
}

/// Clip the segment `a`–`b` to the rectangle `(xmin, ymin, xmax, ymax)` (Liang–Barsky).
/// `None` when nothing is inside or a coordinate is not finite.
fn clip_segment(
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
    Some((
        (a.0 + t0 * dx, a.1 + t0 * dy),
        (a.0 + t1 * dx, a.1 + t1 * dy),
    ))
}

/// An RGB raster image, row-major from the top-left pixel. Build it with [`Canvas::new`]; a
/// canvas assembled by hand must keep `width, height >= 1` and `pixels.len() == width * height`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Canvas {
    /// Width in pixels (at least 1).
    pub width: usize,
    /// Height in pixels (at least 1).
    pub height: usize,
    /// `width * height` pixels, row by row from the top.
    pub pixels: Vec<Rgb>,
}

impl Canvas {
    /// A `width` × `height` canvas filled with `background`; a zero size is raised to 1.
    pub fn new(width: usize, height: usize, background: Rgb) -> Self {
        let (width, height) = (width.max(1), height.max(1));
        Canvas {
            width,
            height,
            pixels: vec![background; width * height],
        }
    }

    /// The pixel at `(x, y)`, `None` outside the canvas.
    pub fn get(&self, x: usize, y: usize) -> Option<Rgb> {
        (x < self.width && y < self.height).then(|| self.pixels[y * self.width + x])
    }

    /// Set the pixel at `(x, y)`; points outside the canvas are ignored.
    pub fn set(&mut self, x: i64, y: i64, colour: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            self.pixels[y as usize * self.width + x as usize] = colour;
        }
    }

    /// Fill the `w` × `h` rectangle whose top-left pixel is `(x, y)`, clipped to the canvas.
    pub fn fill_rect(&mut self, x: i64, y: i64, w: i64, h: i64, colour: Rgb) {
        let (x0, y0) = (x.max(0), y.max(0));
        let x1 = x.saturating_add(w).min(self.width as i64);
        let y1 = y.saturating_add(h).min(self.height as i64);
        if x1 <= x0 {
            return;
        }
        for yy in y0..y1 {
            let row = yy as usize * self.width;
            self.pixels[row + x0 as usize..row + x1 as usize].fill(colour);
        }
    }

    /// Draw the one-pixel outline of the `w` × `h` rectangle with top-left pixel `(x, y)`.
    pub fn stroke_rect(&mut self, x: i64, y: i64, w: i64, h: i64, colour: Rgb) {
        if w > 0 && h > 0 {
            self.fill_rect(x, y, w, 1, colour);
            self.fill_rect(x, y + h - 1, w, 1, colour);
            self.fill_rect(x, y, 1, h, colour);
            self.fill_rect(x + w - 1, y, 1, h, colour);
        }
    }

    /// Draw a straight line from `(x0, y0)` to `(x1, y1)` (pixel centres at integer
    /// coordinates), `thickness` pixels wide (0 counts as 1), without anti-aliasing.
    /// Lines with a non-finite end are not drawn.
    pub fn line(&mut self, x0: f64, y0: f64, x1: f64, y1: f64, colour: Rgb, thickness: u32) {
        let t = i64::from(thickness.max(1));
        let m = t as f64 + 1.0;
        let bounds = (-m, -m, self.width as f64 + m, self.height as f64 + m);
        let Some(((x0, y0), (x1, y1))) = clip_segment((x0, y0), (x1, y1), bounds) else {
            return;
        };
        let n = (x1 - x0).abs().max((y1 - y0).abs()).ceil().max(1.0) as usize;
        let off = (t - 1) / 2;
        for i in 0..=n {
            let f = i as f64 / n as f64;
            let x = (x0 + (x1 - x0) * f).round() as i64 - off;
            let y = (y0 + (y1 - y0) * f).round() as i64 - off;
            self.fill_rect(x, y, t, t, colour);
        }
    }

    /// Fill the disc of radius `r` centred at `(cx, cy)`; nothing for a non-finite argument or a
    /// negative radius.
    pub fn fill_circle(&mut self, cx: f64, cy: f64, r: f64, colour: Rgb) {
        if !(cx.is_finite() && cy.is_finite() && r.is_finite()) || r < 0.0 {
            return;
        }
        let y0 = (cy - r).floor().max(0.0) as i64;
        let y1 = (cy + r).ceil().min(self.height as f64 - 1.0) as i64;
        let x0 = (cx - r).floor().max(0.0) as i64;
        let x1 = (cx + r).ceil().min(self.width as f64 - 1.0) as i64;
        let r2 = r * r + 1e-9;
        for y in y0..=y1 {
            for x in x0..=x1 {
                let (dx, dy) = (x as f64 - cx, y as f64 - cy);
                if dx * dx + dy * dy <= r2 {
                    self.set(x, y, colour);
                }
            }
        }
    }

    /// Width in pixels of `s` drawn by [`Canvas::text`] at `scale` (6 × scale per character,
    /// less the trailing gap).
    pub fn text_width(s: &str, scale: u32) -> i64 {
        let n = s.chars().count() as i64;
        if n == 0 {
            0
        } else {
            (6 * n - 1) * i64::from(scale.max(1))
        }
    }

    /// Height in pixels of a line of text at `scale` (8 × scale: 7 rows and a descender row).
    pub fn text_height(scale: u32) -> i64 {
        8 * i64::from(scale.max(1))
    }

    /// Call `put(gx, gy, k)` for every set `k` × `k` block of `s`, in text coordinates.
    fn glyph_blocks(s: &str, scale: u32, mut put: impl FnMut(i64, i64, i64)) {
        let k = i64::from(scale.max(1));
        for (i, c) in s.chars().enumerate() {
            for (col, bits) in glyph(c).iter().enumerate() {
                for row in 0..8 {
                    if bits >> row & 1 == 1 {
                        put((i as i64 * 6 + col as i64) * k, row * k, k);
                    }
                }
            }
        }
    }

    /// Draw `s` left to right with its top-left corner at `(x, y)`, each font pixel a
    /// `scale` × `scale` block (0 counts as 1). Characters outside printable ASCII show as `?`.
    pub fn text(&mut self, x: i64, y: i64, s: &str, colour: Rgb, scale: u32) {
        Self::glyph_blocks(s, scale, |gx, gy, k| {
            self.fill_rect(x + gx, y + gy, k, k, colour)
        });
    }

    /// Draw `s` rotated a quarter turn anticlockwise (reading bottom to top, as a y-axis label).
    /// The text occupies [`Canvas::text_height`] columns from `x` and [`Canvas::text_width`]
    /// rows from `y`; `(x, y)` is the top-left corner of that box.
    pub fn text_vertical(&mut self, x: i64, y: i64, s: &str, colour: Rgb, scale: u32) {
        let w = Self::text_width(s, scale);
        Self::glyph_blocks(s, scale, |gx, gy, k| {
            self.fill_rect(x + gy, y + w - gx - k, k, k, colour)
        });
    }

    /// Copy `src` onto this canvas with its top-left pixel at `(x, y)`, clipped.
    pub fn blit(&mut self, src: &Canvas, x: i64, y: i64) {
        for (sy, row) in src.pixels.chunks(src.width).enumerate() {
            for (sx, &p) in row.iter().enumerate() {
                self.set(x + sx as i64, y + sy as i64, p);
            }
        }
    }

    /// The canvas as a PNG file: 8-bit RGB, no interlace, filter type 0 on every row, one IDAT
    /// chunk holding a zlib stream with a single fixed-Huffman deflate block.
    pub fn encode_png(&self) -> Vec<u8> {
        let mut raw = Vec::with_capacity((3 * self.width + 1) * self.height);
        for row in self.pixels.chunks(self.width) {
            raw.push(0);
            raw.extend(row.iter().flatten());
        }
        let mut zlib = vec![0x78, 0x01];
        zlib.extend(deflate_fixed(&raw));
        zlib.extend(adler32(&raw).to_be_bytes());
        let mut ihdr = Vec::with_capacity(13);
        ihdr.extend((self.width as u32).to_be_bytes());
        ihdr.extend((self.height as u32).to_be_bytes());
        ihdr.extend([8, 2, 0, 0, 0]);
        let mut out = PNG_SIGNATURE.to_vec();
        push_chunk(&mut out, b"IHDR", &ihdr);
        push_chunk(&mut out, b"IDAT", &zlib);
        push_chunk(&mut out, b"IEND", &[]);
        out
    }

    /// Write the canvas as a PNG file through [`write_atomic`] (temporary file in the same
    /// directory, fsync, rename; parent directories are created).
    ///
    /// # Errors
    /// [`GtmError::Io`](gtm_core::GtmError::Io) naming the path when the write fails.
    pub fn write_png(&self, path: &Path) -> Result<()> {
        write_atomic(path, &self.encode_png())
    }
}

/// The eight bytes that open every PNG file.
const PNG_SIGNATURE: [u8; 8] = [0x89, b'P', b'N', b'G', 0x0D, 0x0A, 0x1A, 0x0A];

/// CRC-32 (IEEE, reflected polynomial 0xEDB88320) lookup table.
const CRC_TABLE: [u32; 256] = {
    let mut t = [0u32; 256];
    let mut i = 0;
    while i < 256 {
        let mut c = i as u32;
        let mut k = 0;
        while k < 8 {
            c = (c >> 1) ^ (0xEDB8_8320 & (c & 1).wrapping_neg());
            k += 1;
        }
        t[i] = c;
        i += 1;
    }
    t
};

/// CRC-32 of `bytes` as PNG chunks use it.
fn crc32(bytes: &[u8]) -> u32 {
    !bytes.iter().fold(!0u32, |c, &b| {
        CRC_TABLE[((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8)
    })
}

/// Adler-32 of `bytes` as the zlib trailer uses it.
fn adler32(bytes: &[u8]) -> u32 {
    let (mut a, mut b) = (1u32, 0u32);
    for chunk in bytes.chunks(5552) {
        for &x in chunk {
            a += u32::from(x);
            b += a;
        }
        a %= 65521;
        b %= 65521;
    }
    (b << 16) | a
}

/// Append a PNG chunk: length, type, data, CRC of type and data.
fn push_chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend((data.len() as u32).to_be_bytes());
    let start = out.len();
    out.extend(kind);
    out.extend(data);
    let crc = crc32(&out[start..]);
    out.extend(crc.to_be_bytes());
}

/// Base match lengths of the deflate length codes 257..=285.
const LEN_BASE: [u16; 29] = [
    3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115, 131,
    163, 195, 227, 258,
];
/// Extra bits of the length codes.
const LEN_EXTRA: [u8; 29] = [
    0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0,
];
/// Base distances of the deflate distance codes 0..=29.
const DIST_BASE: [u16; 30] = [
    1, 2, 3, 4, 5, 7, 9, 13, 17, 25, 33, 49, 65, 97, 129, 193, 257, 385, 513, 769, 1025, 1537,
    2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577,
];
/// Extra bits of the distance codes.
const DIST_EXTRA: [u8; 30] = [
    0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13,
    13,
];

/// Deflate's bit order: values LSB first, Huffman codes MSB first.
struct BitWriter {
    out: Vec<u8>,
    acc: u64,
    n: u32,
}

impl BitWriter {
    fn bits(&mut self, v: u32, n: u32) {
        self.acc |= u64::from(v) << self.n;
        self.n += n;
        while self.n >= 8 {
            self.out.push(self.acc as u8);
            self.acc >>= 8;
            self.n -= 8;
        }
    }

    fn code(&mut self, code: u32, len: u32) {
        self.bits(code.reverse_bits() >> (32 - len), len);
    }

    /// A literal/length symbol in the fixed Huffman code (RFC 1951, 3.2.6).
    fn symbol(&mut self, sym: u32) {
        match sym {
            0..=143 => self.code(0x30 + sym, 8),
            144..=255 => self.code(0x190 + sym - 144, 9),
            256..=279 => self.code(sym - 256, 7),
            _ => self.code(0xC0 + sym - 280, 8),
        }
    }
}

/// Compress `data` into one final fixed-Huffman deflate block, with greedy LZ77 matching over
/// hash chains (3-byte hash, at most 16 candidates, 32 KiB window).
fn deflate_fixed(data: &[u8]) -> Vec<u8> {
    const HASH_BITS: u32 = 15;
    const NONE: u32 = u32::MAX;
    let mut w = BitWriter {
        out: Vec::with_capacity(data.len() / 16 + 16),
        acc: 0,
        n: 0,
    };
    w.bits(1, 1); // BFINAL
    w.bits(1, 2); // BTYPE = 01, fixed Huffman
    let mut head = vec![NONE; 1 << HASH_BITS];
    let mut prev = vec![NONE; data.len()];
    let hash = |i: usize| {
        let v = u32::from(data[i]) | u32::from(data[i + 1]) << 8 | u32::from(data[i + 2]) << 16;
        (v.wrapping_mul(0x9E37_79B1) >> (32 - HASH_BITS)) as usize
    };
    let insert = |i: usize, head: &mut [u32], prev: &mut [u32]| {
        if i + 3 <= data.len() {
            let h = hash(i);
            prev[i] = head[h];
            head[h] = i as u32;
        }
    };
    let mut i = 0;
    while i < data.len() {
        let (mut best_len, mut best_dist) = (0, 0);
        if i + 3 <= data.len() {
            let max_len = (data.len() - i).min(258);
            let mut cand = head[hash(i)];
            let mut chain = 0;
            while cand != NONE && chain < 16 && i - cand as usize <= 32768 {
                let c = cand as usize;
                let l = (0..max_len)
                    .take_while(|&l| data[c + l] == data[i + l])
                    .count();
                if l > best_len {
                    (best_len, best_dist) = (l, i - c);
                    if l == max_len {
                        break;
                    }
                }
                cand = prev[c];
                chain += 1;
            }
        }
        if best_len >= 3 {
            let li = LEN_BASE.partition_point(|&b| usize::from(b) <= best_len) - 1;
            w.symbol(257 + li as u32);
            w.bits(
                (best_len - usize::from(LEN_BASE[li])) as u32,
                u32::from(LEN_EXTRA[li]),
            );
            let di = DIST_BASE.partition_point(|&b| usize::from(b) <= best_dist) - 1;
            w.code(di as u32, 5);
            let extra = (best_dist - usize::from(DIST_BASE[di])) as u32;
            w.bits(extra, u32::from(DIST_EXTRA[di]));
            for j in i..i + best_len {
                insert(j, &mut head, &mut prev);
            }
            i += best_len;
        } else {
            w.symbol(u32::from(data[i]));
            insert(i, &mut head, &mut prev);
            i += 1;
        }
    }
    w.symbol(256);
    if w.n > 0 {
        w.out.push(w.acc as u8);
    }
    w.out
}

/// Axis ticks: the axis range and the tick values inside it, `step` apart.
#[derive(Clone, Debug, PartialEq)]
pub struct Ticks {
    /// Lower end of the axis.
    pub lo: f64,
    /// Upper end of the axis (always above `lo`).
    pub hi: f64,
    /// Distance between ticks: 1, 2 or 5 × 10^k.
    pub step: f64,
    /// Tick positions, ascending, integer multiples of `step` (exactly 0 where one is zero).
    pub values: Vec<f64>,
}

/// The smallest step of the form 1, 2 or 5 × 10^k not below `span / target`, so that `span`
/// takes at most about `target` ticks (1.0 when `span` is not finite and positive).
pub fn nice_step(span: f64, target: usize) -> f64 {
    let raw = span / target.max(1) as f64;
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let mag = 10f64.powf(raw.log10().floor());
    let norm = raw / mag;
    let f = [1.0, 2.0, 5.0]
        .into_iter()
        .find(|&f| norm <= f * (1.0 + 1e-9));
    f.unwrap_or(10.0) * mag
}

/// Order the ends, replace non-finite ones, and widen an empty interval.
fn sanitize(lo: f64, hi: f64) -> (f64, f64) {
    let (lo, hi) = match (lo.is_finite(), hi.is_finite()) {
        (true, true) => (lo.min(hi).max(-1e300), hi.max(lo).min(1e300)),
        (true, false) => (lo, lo),
        (false, true) => (hi, hi),
        (false, false) => (0.0, 1.0),
    };
    if hi > lo {
        (lo, hi)
    } else {
        let d = if lo.abs() < 1e-290 {
            1.0
        } else {
            lo.abs() * 0.1
        };
        (lo - d, hi + d)
    }
}

/// `x` rounded to an integer when it is within 1e-9 of one, else `f(x)`.
fn snap(x: f64, f: fn(f64) -> f64) -> f64 {
    if (x - x.round()).abs() < 1e-9 {
        x.round()
    } else {
        f(x)
    }
}

/// Ticks of an axis; `expand` widens the range to whole steps, otherwise it is kept.
fn make_ticks(lo: f64, hi: f64, target: usize, expand: bool) -> Ticks {
    let (lo, hi) = sanitize(lo, hi);
    let step = nice_step(hi - lo, target);
    let (k0, k1) = (snap(lo / step, f64::ceil), snap(hi / step, f64::floor));
    if !(step > 0.0 && step.is_finite() && k0.is_finite() && k1.is_finite() && k1 - k0 < 1e3) {
        return Ticks {
            lo,
            hi,
            step: hi - lo,
            values: vec![lo, hi],
        };
    }
    let (k0, lo, hi) = if expand {
        let k0 = snap(lo / step, f64::floor);
        (k0, k0 * step, snap(hi / step, f64::ceil) * step)
    } else {
        (k0, lo, hi)
    };
    let values = (0..)
        .map(|i| (k0 + f64::from(i)) * step)
        .take_while(|&v| v <= hi + step * 1e-9)
        .map(|v| if v.abs() < step * 1e-9 { 0.0 } else { v })
        .collect();
    Ticks {
        lo,
        hi,
        step,
        values,
    }
}

/// Automatic ticks for data spanning `lo..hi`: the range widened to whole multiples of a
/// [`nice_step`] giving about `target` intervals. Reversed ends are swapped, a non-finite end is
/// replaced by the other, and an empty range is widened (by ±10 %, or ±1 around zero).
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Ticks {
    make_ticks(lo, hi, target, true)
}

/// Ticks for a fixed axis range `lo..hi` (kept as given after the same sanitising as
/// [`nice_ticks`]): the multiples of a [`nice_step`] that lie inside it.
pub fn ticks_within(lo: f64, hi: f64, target: usize) -> Ticks {
    make_ticks(lo, hi, target, false)
}

/// How tick values of one axis are written: fixed decimals, or scientific with a mantissa
/// precision, chosen once per axis so that all labels agree.
enum TickFormat {
    Fixed(usize),
    Sci(usize),
}

impl TickFormat {
    fn new(t: &Ticks) -> Self {
        let m = t.lo.abs().max(t.hi.abs());
        let s = (t.step.log10() + 1e-9).floor();
        if m >= 1e5 || (m > 0.0 && m < 1e-3) {
            TickFormat::Sci(((m.log10() + 1e-9).floor() - s).clamp(0.0, 12.0) as usize)
        } else {
            TickFormat::Fixed((-s).clamp(0.0, 12.0) as usize)
        }
    }

    fn label(&self, v: f64) -> String {
        match *self {
            _ if v == 0.0 => "0".to_string(),
            TickFormat::Fixed(d) => format!("{v:.d$}"),
            TickFormat::Sci(d) => format!("{v:.d$e}"),
        }
    }
}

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
        }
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

/// A 2-D line chart: title, axis labels, series, optional fixed ranges, legend, and a secondary
/// y axis on the right when a series asks for it.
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
    /// Legend position.
    pub legend: Legend,
}

/// Where [`LinePlot::draw`] put the plot area and the legend (checked by the tests).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct Frame {
    /// Plot area `[x, y, w, h]`: the frame lines are at `x`, `x + w`, `y`, `y + h`.
    area: [i64; 4],
    /// The legend box `[x, y, w, h]`, if one was drawn.
    legend: Option<[i64; 4]>,
}

/// Range of the finite values.
fn extent(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values.filter(|v| v.is_finite()).fold(None, |acc, v| {
        Some(acc.map_or((v, v), |(a, b): (f64, f64)| (a.min(v), b.max(v))))
    })
}

/// Ticks for a fixed range if given, else for the data extent, else for 0..1.
fn axis_ticks(fixed: Option<(f64, f64)>, data: Option<(f64, f64)>, target: usize) -> Ticks {
    match (fixed, data) {
        (Some((a, b)), _) => ticks_within(a, b, target),
        (None, Some((a, b))) => nice_ticks(a, b, target),
        (None, None) => nice_ticks(0.0, 1.0, target),
    }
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

    /// Set the legend position ([`Legend::None`] hides it).
    pub fn legend(mut self, legend: Legend) -> Self {
        self.legend = legend;
        self
    }

    /// The chart on a white `width` × `height` canvas. Text, line width and markers scale with
    /// the size: factor `min(width, 4/3 height) / 320`, between 1 and 4 (2 at 640 × 480).
    pub fn render(&self, width: usize, height: usize) -> Canvas {
        let mut c = Canvas::new(width, height, WHITE);
        self.draw(&mut c);
        c
    }

    /// Render and write a PNG file (see [`Canvas::write_png`]).
    ///
    /// # Errors
    /// [`GtmError::Io`](gtm_core::GtmError::Io) naming the path when the write fails.
    pub fn write_png(&self, path: &Path, width: usize, height: usize) -> Result<()> {
        self.render(width, height).write_png(path)
    }

    /// Ticks of the x axis with about `target` intervals.
    fn x_ticks(&self, target: usize) -> Ticks {
        let data = self.series.iter().flat_map(|s| s.points.iter());
        axis_ticks(
            self.x_range,
            extent(data.filter(|p| p.1.is_finite()).map(|p| p.0)),
            target,
        )
    }

    /// Ticks of the y axis `axis` with about `target` intervals.
    fn y_ticks(&self, axis: YAxis, target: usize) -> Ticks {
        let fixed = if axis == YAxis::Left {
            self.y_range
        } else {
            self.y2_range
        };
        let data = self
            .series
            .iter()
            .filter(|s| s.axis == axis)
            .flat_map(|s| s.points.iter());
        axis_ticks(
            fixed,
            extent(data.filter(|p| p.0.is_finite()).map(|p| p.1)),
            target,
        )
    }

    /// Draw the chart over the whole canvas.
    fn draw(&self, c: &mut Canvas) -> Frame {
        let (w, h) = (c.width as i64, c.height as i64);
        let s = (w.min(h * 4 / 3) / 320).clamp(1, 4) as u32;
        let k = i64::from(s);
        let (th, tick) = (Canvas::text_height(s), 4 * k);
        let line_h = th + 4 * k;
        let has_right = self.series.iter().any(|v| v.axis == YAxis::Right);
        let has_left = self.series.iter().any(|v| v.axis == YAxis::Left);
        let labels = |t: &Ticks| -> Vec<String> {
            let f = TickFormat::new(t);
            t.values.iter().map(|&v| f.label(v)).collect()
        };
        let max_w = |l: &[String]| {
            l.iter()
                .map(|l| Canvas::text_width(l, s))
                .max()
                .unwrap_or(0)
        };
        let opt_line = |l: &str| if l.is_empty() { 0 } else { line_h };

        let top = 3 * k
            + if self.title.is_empty() {
                th / 2
            } else {
                line_h + k
            };
        let bottom = tick + 2 * k + th + opt_line(&self.x_label) + 3 * k;
        let ph = (h - top - bottom).max(1);
        let y_target = (ph / (30 * k)).clamp(2, 10) as usize;
        let (yt, y2t) = (
            self.y_ticks(YAxis::Left, y_target),
            self.y_ticks(YAxis::Right, y_target),
        );
        let (yl, y2l) = (labels(&yt), labels(&y2t));
        let left = 3 * k + opt_line(&self.y_label) + max_w(&yl) + tick + 2 * k;
        let right = if has_right {
            tick + 2 * k + max_w(&y2l) + opt_line(&self.y2_label) + 3 * k
        } else {
            20 * k
        };
        let pw = (w - left - right).max(1);
        let x_target = (pw / (40 * k)).clamp(2, 10) as usize;
        let xt = self.x_ticks(x_target);
        let xl = labels(&xt);
        let (px, py) = (left, top);
        let mx = |x: f64| px as f64 + (x - xt.lo) / (xt.hi - xt.lo) * pw as f64;
        let my = |t: &Ticks, y: f64| (py + ph) as f64 - (y - t.lo) / (t.hi - t.lo) * ph as f64;
        let rect = (px as f64, py as f64, (px + pw) as f64, (py + ph) as f64);

        // Grid, then data, then frame, ticks and labels on top.
        for &v in &xt.values {
            c.fill_rect(mx(v).round() as i64, py, 1, ph, GRID);
        }
        for &v in &yt.values {
            c.fill_rect(px, my(&yt, v).round() as i64, pw, 1, GRID);
        }
        let marker_r = 1.5 * f64::from(s) + 1.0;
        for sr in &self.series {
            let t = if sr.axis == YAxis::Right { &y2t } else { &yt };
            let pts: Vec<(f64, f64)> = sr
                .points
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|&(x, y)| (mx(x), my(t, y)))
                .collect();
            let lines = sr.style != SeriesStyle::Markers;
            if lines {
                for seg in pts.windows(2) {
                    if let Some((a, b)) = clip_segment(seg[0], seg[1], rect) {
                        c.line(a.0, a.1, b.0, b.1, sr.colour, s);
                    }
                }
            }
            if !lines || sr.style == SeriesStyle::LineAndMarkers || pts.len() == 1 {
                for &(x, y) in &pts {
                    if x >= rect.0 && x <= rect.2 && y >= rect.1 && y <= rect.3 {
                        c.fill_circle(x, y, marker_r, sr.colour);
                    }
                }
            }
        }
        c.stroke_rect(px, py, pw + 1, ph + 1, BLACK);

        let stride = |n: usize, room: i64, need: i64| -> usize {
            let gap = room / (n.max(2) as i64 - 1).max(1);
            ((need + gap - 1) / gap.max(1)).max(1) as usize
        };
        let xs = stride(xt.values.len(), pw, max_w(&xl) + 4 * k);
        for (i, (&v, l)) in xt.values.iter().zip(&xl).enumerate() {
            let x = mx(v).round() as i64;
            c.fill_rect(x, py + ph + 1, 1, tick, BLACK);
            if i % xs == 0 {
                c.text(
                    x - Canvas::text_width(l, s) / 2,
                    py + ph + tick + 2 * k,
                    l,
                    BLACK,
                    s,
                );
            }
        }
        let ys = stride(yt.values.len(), ph, th + 2 * k);
        for (axis, t, ls) in [(YAxis::Left, &yt, &yl), (YAxis::Right, &y2t, &y2l)] {
            if axis == YAxis::Right && !has_right {
                continue;
            }
            for (i, (&v, l)) in t.values.iter().zip(ls).enumerate() {
                let y = my(t, v).round() as i64;
                let lw = Canvas::text_width(l, s);
                let (tx, lx) = match axis {
                    YAxis::Left => (px - tick, px - tick - 2 * k - lw),
                    YAxis::Right => (px + pw + 1, px + pw + tick + 2 * k),
                };
                c.fill_rect(tx, y, tick, 1, BLACK);
                if i % ys == 0 {
                    c.text(lx, y - 7 * k / 2, l, BLACK, s);
                }
            }
        }

        let centred = |l: &str| px + (pw - Canvas::text_width(l, s)) / 2;
        c.text(centred(&self.title).max(0), 3 * k, &self.title, BLACK, s);
        let xl_y = py + ph + tick + 2 * k + th + 4 * k;
        c.text(centred(&self.x_label), xl_y, &self.x_label, BLACK, s);
        let vy = |l: &str| py + (ph - Canvas::text_width(l, s)) / 2;
        c.text_vertical(3 * k, vy(&self.y_label), &self.y_label, BLACK, s);
        if has_right {
            c.text_vertical(w - 3 * k - th, vy(&self.y2_label), &self.y2_label, BLACK, s);
        }

        let entries: Vec<(&Series, String)> = self
            .series
            .iter()
            .filter(|v| !v.name.is_empty())
            .map(|v| {
                let right = has_left && v.axis == YAxis::Right;
                (
                    v,
                    format!("{}{}", v.name, if right { " (right)" } else { "" }),
                )
            })
            .collect();
        let mut legend = None;
        if self.legend != Legend::None && !entries.is_empty() {
            let sample = 16 * k;
            let names: Vec<String> = entries.iter().map(|e| e.1.clone()).collect();
            let (bw, bh) = (
                sample + max_w(&names) + 12 * k,
                entries.len() as i64 * line_h + 2 * k,
            );
            let bx = match self.legend {
                Legend::TopLeft | Legend::BottomLeft => px + 6 * k,
                _ => px + pw - 6 * k - bw,
            };
            let by = match self.legend {
                Legend::TopLeft | Legend::TopRight => py + 6 * k,
                _ => py + ph - 6 * k - bh,
            };
            c.fill_rect(bx, by, bw, bh, WHITE);
            c.stroke_rect(bx, by, bw, bh, BLACK);
            for (i, (sr, name)) in entries.iter().enumerate() {
                let ty = by + 3 * k + i as i64 * line_h;
                let (sx, sy) = ((bx + 4 * k) as f64, (ty + 7 * k / 2) as f64);
                if sr.style != SeriesStyle::Markers {
                    c.line(sx, sy, sx + sample as f64, sy, sr.colour, s);
                }
                if sr.style != SeriesStyle::Line {
                    c.fill_circle(sx + sample as f64 / 2.0, sy, marker_r, sr.colour);
                }
                c.text(bx + 8 * k + sample, ty, name, BLACK, s);
            }
            legend = Some([bx, by, bw, bh]);
        }
        Frame {
            area: [px, py, pw, ph],
            legend,
        }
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

    /// All charts, each rendered at `panel_w` × `panel_h`, on one canvas of
    /// `cols × panel_w` by `rows × panel_h` pixels (one blank panel when there is no chart).
    pub fn render(&self, panel_w: usize, panel_h: usize) -> Canvas {
        let (pw, ph) = (panel_w.max(1), panel_h.max(1));
        let cols = self.cols.clamp(1, self.plots.len().max(1));
        let rows = self.plots.len().div_ceil(cols).max(1);
        let mut c = Canvas::new(cols * pw, rows * ph, WHITE);
        for (i, p) in self.plots.iter().enumerate() {
            c.blit(
                &p.render(pw, ph),
                ((i % cols) * pw) as i64,
                ((i / cols) * ph) as i64,
            );
        }
        c
    }

    /// Render and write a PNG file (see [`Canvas::write_png`]).
    ///
    /// # Errors
    /// [`GtmError::Io`](gtm_core::GtmError::Io) naming the path when the write fails.
    pub fn write_png(&self, path: &Path, panel_w: usize, panel_h: usize) -> Result<()> {
        self.render(panel_w, panel_h).write_png(path)
    }
}

#[cfg(test)]
mod tests;
