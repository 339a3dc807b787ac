//! VTK XML files for ParaView, written by hand (no external crate).
//!
//! * [`write_points_vtu`] writes a point cloud as an `UnstructuredGrid` (`.vtu`) with one
//!   `VTK_VERTEX` cell (type 1) per point, plus any number of per-point arrays
//!   ([`PointData`]). In ParaView, render spheres with the *Point Gaussian* representation
//!   (scale by the `radius` array, with *Scale Factor* 1 and a Gaussian radius scale of 1) or with
//!   a *Glyph* filter (sphere glyph, scale array `radius`, scale factor 2 for diameter).
//! * [`write_discs_vtu`] writes crack discs: the points are the disc centres and the arrays
//!   `normal` (unit vector) and `radius` \[m\] are added; use a *Glyph* filter with a disc or
//!   flat cylinder oriented by `normal` and scaled by `radius`.
//! * [`PvdIndex`] collects `(time [s], file)` entries and writes a `.pvd` collection, which
//!   ParaView opens as one time series.
//!
//! Data are written either as readable ASCII or as inline base64 binary (the default of
//! [`write_points_vtu`], exact and about half the size for full-precision values); see
//! [`VtuEncoding`]. All values are `Float64` or
//! `Int64`, written in little-endian byte order, SI units. Every file is written atomically.

use std::collections::HashSet;
use std::fmt::Write as _;
use std::path::Path;

use gtm_core::{GtmError, Real, Result, Vec3};

use crate::atomic::write_atomic;
use crate::particles_csv::fmt_real;

/// One per-point data array for a `.vtu` file: a name (put units in it, e.g. `velocity_m_per_s`)
/// and one value per point.
#[derive(Debug, Clone, Copy)]
pub enum PointData<'a> {
    /// A scalar `Float64` array, e.g. `("radius", &store.radius)`.
    Scalar(&'a str, &'a [Real]),
    /// A 3-component `Float64` array, e.g. `("velocity", &store.vel)`.
    Vector(&'a str, &'a [Vec3]),
    /// An `Int64` array (ids, material or grain indices, flags).
    Int(&'a str, &'a [i64]),
}

impl PointData<'_> {
    /// The array's name.
    pub fn name(&self) -> &str {
        match self {
            PointData::Scalar(n, _) | PointData::Vector(n, _) | PointData::Int(n, _) => n,
        }
    }

    /// The number of entries (tuples) in the array.
    pub fn len(&self) -> usize {
        match self {
            PointData::Scalar(_, v) => v.len(),
            PointData::Vector(_, v) => v.len(),
            PointData::Int(_, v) => v.len(),
        }
    }

    /// True when the array has no entries.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// How the arrays of a `.vtu` file are stored.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum VtuEncoding {
    /// Human-readable text (`format="ascii"`), shortest round-trip decimal numbers.
    Ascii,
    /// Inline base64 of the raw little-endian bytes (`format="binary"`, UInt64 size header),
    /// exact and, for full-precision values, about half the size of ASCII.
    #[default]
    Base64,
}

/// Write a point cloud as a VTK XML UnstructuredGrid (`.vtu`), one `VTK_VERTEX` cell per point,
/// with the default encoding ([`VtuEncoding::Base64`]).
///
/// `points` are positions \[m\]; `data` are per-point arrays, each with `points.len()` entries
/// and a unique, non-empty name. The file is written atomically.
///
/// # Errors
/// [`GtmError::InvalidInput`] naming the array (`point_data[name]`, or `points`) when an array
/// has the wrong length, a name is empty or repeated, or a value is NaN or infinite (which
/// ParaView cannot read from ASCII); nothing is written then. [`GtmError::Io`] naming the path
/// if the write fails.
pub fn write_points_vtu(path: &Path, points: &[Vec3], data: &[PointData]) -> Result<()> {
    write_points_vtu_with(path, points, data, VtuEncoding::default())
}

/// Like [`write_points_vtu`], with an explicit [`VtuEncoding`].
///
/// # Errors
/// As [`write_points_vtu`].
pub fn write_points_vtu_with(
    path: &Path,
    points: &[Vec3],
    data: &[PointData],
    encoding: VtuEncoding,
) -> Result<()> {
    let text = points_vtu_string(points, data, encoding)?;
    write_atomic(path, text.as_bytes())
}

/// Write crack discs (or any oriented, sized points) as a `.vtu` point cloud.
///
/// `centres` \[m\] become the points; `normals` (unit vectors) and `radii` \[m\] are written as the
/// arrays `normal` and `radius`, followed by the arrays in `extra` (e.g. the break time or
/// the failure mode). Uses the default encoding.
///
/// # Errors
/// As [`write_points_vtu`]: every array (including `normal` and `radius`) must have
/// `centres.len()` entries, and the names in `extra` must not repeat `normal` or `radius`.
pub fn write_discs_vtu(
    path: &Path,
    centres: &[Vec3],
    normals: &[Vec3],
    radii: &[Real],
    extra: &[PointData],
) -> Result<()> {
    let mut data = Vec::with_capacity(extra.len() + 2);
    data.push(PointData::Vector("normal", normals));
    data.push(PointData::Scalar("radius", radii));
    data.extend_from_slice(extra);
    write_points_vtu(path, centres, &data)
}

/// Check lengths, names and finiteness of every array.
fn validate(points: &[Vec3], data: &[PointData]) -> Result<()> {
    let n = points.len();
    let check_vecs = |field: &str, v: &[Vec3]| -> Result<()> {
        if let Some((i, p)) = v.iter().enumerate().find(|(_, p)| !p.is_finite()) {
            return Err(GtmError::invalid(
                format!("{field}[{i}]"),
                p,
                "must be finite (VTK cannot represent NaN or infinity in ASCII)",
            ));
        }
        Ok(())
    };
    check_vecs("points", points)?;
    let mut names = HashSet::new();
    for d in data {
        let name = d.name();
        let field = format!("point_data[{name:?}]");
        if name.trim().is_empty() {
            return Err(GtmError::invalid(
                "point_data.name",
                format!("{name:?}"),
                "array names must not be empty",
            ));
        }
        if !names.insert(name) {
            return Err(GtmError::invalid(
                &field,
                name,
                "array names must be unique within a file",
            ));
        }
        if d.len() != n {
            return Err(GtmError::invalid(
                format!("{field}.len()"),
                d.len(),
                format!("must have one entry per point ({n})"),
            ));
        }
        match d {
            PointData::Scalar(_, v) => {
                if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                    return Err(GtmError::invalid(
                        format!("{field}[{i}]"),
                        x,
                        "must be finite (VTK cannot represent NaN or infinity in ASCII)",
                    ));
                }
            }
            PointData::Vector(_, v) => check_vecs(&field, v)?,
            PointData::Int(_, _) => {}
        }
    }
    Ok(())
}

/// Escape a string for use inside a double-quoted XML attribute.
fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 => {
                let _ = write!(out, "&#{};", c as u32);
            }
            c => out.push(c),
        }
    }
    out
}

/// Undo [`xml_escape`] (the five named entities and decimal/hex character references).
fn xml_unescape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut rest = s;
    while let Some(i) = rest.find('&') {
        out.push_str(&rest[..i]);
        let tail = &rest[i..];
        let Some(end) = tail.find(';') else {
            out.push_str(tail);
            return out;
        };
        let ent = &tail[1..end];
        let c = match ent {
            "amp" => Some('&'),
            "lt" => Some('<'),
            "gt" => Some('>'),
            "quot" => Some('"'),
            "apos" => Some('\''),
            _ => ent
                .strip_prefix("#x")
                .and_then(|h| u32::from_str_radix(h, 16).ok())
                .or_else(|| ent.strip_prefix('#').and_then(|d| d.parse().ok()))
                .and_then(char::from_u32),
        };
        match c {
            Some(c) => out.push(c),
            None => out.push_str(&tail[..=end]),
        }
        rest = &tail[end + 1..];
    }
    out.push_str(rest);
    out
}

/// Standard base64 (RFC 4648, with padding).
fn base64_encode(bytes: &[u8], out: &mut String) {
    const ALPHABET: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    out.reserve(bytes.len().div_ceil(3) * 4);
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            chunk.get(1).copied().unwrap_or(0),
            chunk.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        let sextet = |k: u32| ALPHABET[((n >> (18 - 6 * k)) & 63) as usize] as char;
        out.push(sextet(0));
        out.push(sextet(1));
        out.push(if chunk.len() > 1 { sextet(2) } else { '=' });
        out.push(if chunk.len() > 2 { sextet(3) } else { '=' });
    }
}

/// The values of one data array, in a form both encodings can write.
enum Values<'a> {
    F64(&'a mut dyn Iterator<Item = f64>),
    I64(&'a mut dyn Iterator<Item = i64>),
    U8(&'a mut dyn Iterator<Item = u8>),
}

/// Append one `<DataArray>` element to `out`.
fn write_data_array(
    out: &mut String,
    indent: &str,
    name: &str,
    components: usize,
    values: Values,
    encoding: VtuEncoding,
) {
    let ty = match values {
        Values::F64(_) => "Float64",
        Values::I64(_) => "Int64",
        Values::U8(_) => "UInt8",
    };
    let fmt = match encoding {
        VtuEncoding::Ascii => "ascii",
        VtuEncoding::Base64 => "binary",
    };
    let _ = write!(
        out,
        "{indent}<DataArray type=\"{ty}\" Name=\"{}\"",
        xml_escape(name)
    );
    if components > 1 {
        let _ = write!(out, " NumberOfComponents=\"{components}\"");
    }
    let _ = writeln!(out, " format=\"{fmt}\">");
    match encoding {
        VtuEncoding::Ascii => {
            // A line break every few tuples keeps lines short for viewers and diffs.
            let per_line = if components > 1 { 3 * components } else { 8 };
            let mut k = 0usize;
            let mut sep = |out: &mut String| {
                if k == 0 {
                    out.push_str(indent);
                    out.push_str("  ");
                } else if k % per_line == 0 {
                    out.push('\n');
                    out.push_str(indent);
                    out.push_str("  ");
                } else {
                    out.push(' ');
                }
                k += 1;
            };
            match values {
                Values::F64(it) => it.for_each(|v| {
                    sep(out);
                    fmt_real(out, v);
                }),
                Values::I64(it) => it.for_each(|v| {
                    sep(out);
                    let _ = write!(out, "{v}");
                }),
                Values::U8(it) => it.for_each(|v| {
                    sep(out);
                    let _ = write!(out, "{v}");
                }),
            }
            if k > 0 {
                out.push('\n');
            }
        }
        VtuEncoding::Base64 => {
            let mut raw = vec![0u8; 8];
            match values {
                Values::F64(it) => it.for_each(|v| raw.extend_from_slice(&v.to_le_bytes())),
                Values::I64(it) => it.for_each(|v| raw.extend_from_slice(&v.to_le_bytes())),
                Values::U8(it) => raw.extend(it),
            }
            let nbytes = (raw.len() - 8) as u64;
            raw[..8].copy_from_slice(&nbytes.to_le_bytes());
            out.push_str(indent);
            out.push_str("  ");
            base64_encode(&raw, out);
            out.push('\n');
        }
    }
    let _ = writeln!(out, "{indent}</DataArray>");
}

/// Build the text of a `.vtu` point-cloud file (validated). See [`write_points_vtu`].
fn points_vtu_string(points: &[Vec3], data: &[PointData], encoding: VtuEncoding) -> Result<String> {
    validate(points, data)?;
    let n = points.len();
    let mut s = String::with_capacity(1024 + n * 32 * (2 + data.len()));
    s.push_str("<?xml version=\"1.0\"?>\n");
    s.push_str(
        "<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" \
         header_type=\"UInt64\">\n",
    );
    s.push_str("  <UnstructuredGrid>\n");
    let _ = writeln!(
        s,
        "    <Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">"
    );

    // Point data; mark the first scalar and vector arrays as the active ones.
    s.push_str("      <PointData");
    if let Some(d) = data.iter().find(|d| matches!(d, PointData::Scalar(..))) {
        let _ = write!(s, " Scalars=\"{}\"", xml_escape(d.name()));
    }
    if let Some(d) = data.iter().find(|d| matches!(d, PointData::Vector(..))) {
        let _ = write!(s, " Vectors=\"{}\"", xml_escape(d.name()));
    }
    s.push_str(">\n");
    let ind = "        ";
    for d in data {
        match d {
            PointData::Scalar(name, v) => {
                let mut it = v.iter().copied();
                write_data_array(&mut s, ind, name, 1, Values::F64(&mut it), encoding);
            }
            PointData::Vector(name, v) => {
                let mut it = v.iter().flat_map(|p| p.to_array());
                write_data_array(&mut s, ind, name, 3, Values::F64(&mut it), encoding);
            }
            PointData::Int(name, v) => {
                let mut it = v.iter().copied();
                write_data_array(&mut s, ind, name, 1, Values::I64(&mut it), encoding);
            }
        }
    }
    s.push_str("      </PointData>\n");

    s.push_str("      <Points>\n");
    let mut it = points.iter().flat_map(|p| p.to_array());
    write_data_array(&mut s, ind, "Points", 3, Values::F64(&mut it), encoding);
    s.push_str("      </Points>\n");

    s.push_str("      <Cells>\n");
    let mut conn = 0..n as i64;
    write_data_array(
        &mut s,
        ind,
        "connectivity",
        1,
        Values::I64(&mut conn),
        encoding,
    );
    let mut offsets = 1..=n as i64;
    write_data_array(
        &mut s,
        ind,
        "offsets",
        1,
        Values::I64(&mut offsets),
        encoding,
    );
    // VTK_VERTEX = 1.
    let mut types = std::iter::repeat_n(1u8, n);
    write_data_array(&mut s, ind, "types", 1, Values::U8(&mut types), encoding);
    s.push_str("      </Cells>\n");

    s.push_str("    </Piece>\n");
    s.push_str("  </UnstructuredGrid>\n");
    s.push_str("</VTKFile>\n");
    Ok(s)
}

/// Index of a time series of VTK files: a ParaView `.pvd` Collection.
///
/// Push one entry per written frame and call [`PvdIndex::write`] (or use
/// [`PvdIndex::push_and_write`]) after each: the index is rewritten atomically every time, so an
/// interrupted run still leaves a valid index of the frames written so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PvdIndex {
    entries: Vec<(Real, String)>,
}

impl PvdIndex {
    /// An empty index.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add a frame: its time \[s\] and its file name **relative to the directory of the `.pvd`
    /// file** (use `/` as separator, e.g. `vtk/particles_000010.vtu`).
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] if `time_s` is not finite or `file` is empty.
    pub fn push(&mut self, time_s: Real, file: impl Into<String>) -> Result<()> {
        let file = file.into();
        gtm_core::error::require_finite("pvd.time_s", time_s)?;
        if file.trim().is_empty() {
            return Err(GtmError::invalid(
                "pvd.file",
                format!("{file:?}"),
                "file name must not be empty",
            ));
        }
        self.entries.push((time_s, file));
        Ok(())
    }

    /// [`push`](Self::push) a frame, then [`write`](Self::write) the index to `path`.
    ///
    /// # Errors
    /// As [`push`](Self::push) (then the index is unchanged) and [`write`](Self::write).
    pub fn push_and_write(
        &mut self,
        time_s: Real,
        file: impl Into<String>,
        path: &Path,
    ) -> Result<()> {
        self.push(time_s, file)?;
        self.write(path)
    }

    /// The entries `(time [s], relative file name)` in the order they were pushed.
    pub fn entries(&self) -> &[(Real, String)] {
        &self.entries
    }

    /// Number of entries.
    pub fn len(&self) -> usize {
        self.entries.len()
    }

    /// True when no entry has been pushed.
    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }

    /// The `.pvd` XML text.
    pub fn to_xml(&self) -> String {
        let mut s = String::with_capacity(128 + 80 * self.entries.len());
        s.push_str("<?xml version=\"1.0\"?>\n");
        s.push_str("<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"LittleEndian\">\n");
        s.push_str("  <Collection>\n");
        for (t, f) in &self.entries {
            s.push_str("    <DataSet timestep=\"");
            fmt_real(&mut s, *t);
            let _ = writeln!(s, "\" group=\"\" part=\"0\" file=\"{}\"/>", xml_escape(f));
        }
        s.push_str("  </Collection>\n");
        s.push_str("</VTKFile>\n");
        s
    }

    /// Parse a `.pvd` collection written by [`PvdIndex::write`] (as when a run is resumed): every
    /// `<DataSet ... timestep="t" ... file="f"/>` element becomes an entry, in file order.
    /// `source_name` names the source in errors.
    ///
    /// # Errors
    /// [`GtmError::Parse`] with the 1-based line of a `DataSet` element that lacks a `timestep` or
    /// `file` attribute or whose time step is not a finite number.
    pub fn parse(text: &str, source_name: &str) -> Result<Self> {
        let mut idx = PvdIndex::new();
        for (ln, line) in text.lines().enumerate() {
            let mut rest = line;
            while let Some(start) = rest.find("<DataSet") {
                let after = &rest[start + "<DataSet".len()..];
                let end = after.find('>').unwrap_or(after.len());
                let attrs = &after[..end];
                rest = &after[end..];
                let err = |message: String| GtmError::Parse {
                    file: source_name.to_string(),
                    line: ln + 1,
                    message,
                };
                let get = |key: &str| -> Option<String> {
                    let pat = format!("{key}=\"");
                    let mut from = 0;
                    while let Some(i) = attrs[from..].find(&pat) {
                        let i = from + i;
                        if i == 0 || attrs.as_bytes()[i - 1].is_ascii_whitespace() {
                            let v = &attrs[i + pat.len()..];
                            return v.find('"').map(|e| xml_unescape(&v[..e]));
                        }
                        from = i + pat.len();
                    }
                    None
                };
                let t = get("timestep")
                    .ok_or_else(|| err("a DataSet element has no `timestep` attribute".into()))?;
                let time: Real = t
                    .trim()
                    .parse()
                    .ok()
                    .filter(|v: &Real| v.is_finite())
                    .ok_or_else(|| err(format!("timestep `{t}` is not a finite number")))?;
                let file = get("file")
                    .ok_or_else(|| err("a DataSet element has no `file` attribute".into()))?;
                idx.push(time, file).map_err(|e| err(e.to_string()))?;
            }
        }
        Ok(idx)
    }

    /// Keep only the entries for which `keep(time, file)` is true (in order).
    pub fn retain(&mut self, mut keep: impl FnMut(Real, &str) -> bool) {
        self.entries.retain(|(t, f)| keep(*t, f));
    }

    /// Write the index to `path` (usually `<run>/particles.pvd`) atomically.
    ///
    /// # Errors
    /// [`GtmError::Io`] naming the path if the write fails.
    pub fn write(&self, path: &Path) -> Result<()> {
        write_atomic(path, self.to_xml().as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::TempDir;

    /// A minimal XML element: name, raw attribute text and the text directly inside it.
    #[derive(Debug)]
    struct Elem {
        name: String,
        attrs: String,
        text: String,
    }

    /// Check that `xml` is a well-formed tree of tags (one root, balanced, no stray `<`/`&`)
    /// and return every element in document order.
    fn parse_xml(xml: &str) -> Vec<Elem> {
        let mut out: Vec<Elem> = Vec::new();
        let mut stack: Vec<usize> = Vec::new();
        let mut roots = 0;
        let mut rest = xml;
        // Prolog.
        if let Some(r) = rest.strip_prefix("<?xml") {
            let end = r.find("?>").expect("unterminated prolog");
            rest = &r[end + 2..];
        }
        loop {
            let lt = rest.find('<');
            let text = &rest[..lt.unwrap_or(rest.len())];
            assert!(!text.contains('>'), "stray '>' in text: {text:?}");
            if let Some(&top) = stack.last() {
                out[top].text.push_str(text);
            } else {
                assert!(text.trim().is_empty(), "text outside the root: {text:?}");
            }
            for (i, _) in text.match_indices('&') {
                let ent = &text[i..];
                assert!(
                    ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;", "&#"]
                        .iter()
                        .any(|e| ent.starts_with(e)),
                    "bad entity in {text:?}"
                );
            }
            let Some(lt) = lt else { break };
            let r = &rest[lt + 1..];
            let gt = r.find('>').expect("unterminated tag");
            let tag = &r[..gt];
            rest = &r[gt + 1..];
            assert!(!tag.contains('<'), "'<' inside tag {tag:?}");
            if let Some(name) = tag.strip_prefix('/') {
                let open = stack.pop().unwrap_or_else(|| panic!("unmatched </{name}>"));
                assert_eq!(out[open].name, name.trim(), "mismatched closing tag");
            } else {
                let self_closing = tag.ends_with('/');
                let body = tag.trim_end_matches('/');
                let (name, attrs) = body.split_once(char::is_whitespace).unwrap_or((body, ""));
                assert!(!name.is_empty(), "empty tag name");
                assert_eq!(
                    attrs.matches('"').count() % 2,
                    0,
                    "unbalanced quotes: {tag}"
                );
                if stack.is_empty() {
                    roots += 1;
                }
                out.push(Elem {
                    name: name.to_string(),
                    attrs: attrs.to_string(),
                    text: String::new(),
                });
                if !self_closing {
                    stack.push(out.len() - 1);
                }
            }
        }
        assert!(stack.is_empty(), "unclosed tags: {stack:?}");
        assert_eq!(roots, 1, "exactly one root element");
        out
    }

    /// The value of attribute `key` in raw attribute text.
    fn attr<'a>(attrs: &'a str, key: &str) -> Option<&'a str> {
        let pat = format!("{key}=\"");
        let start = attrs
            .match_indices(&pat)
            .find(|(i, _)| *i == 0 || attrs.as_bytes()[i - 1].is_ascii_whitespace())?
            .0
            + pat.len();
        let end = attrs[start..].find('"')? + start;
        Some(&attrs[start..end])
    }

    fn array<'a>(elems: &'a [Elem], name: &str) -> &'a Elem {
        elems
            .iter()
            .find(|e| e.name == "DataArray" && attr(&e.attrs, "Name") == Some(name))
            .unwrap_or_else(|| panic!("no DataArray {name}"))
    }

    fn ascii_f64(e: &Elem) -> Vec<f64> {
        e.text
            .split_whitespace()
            .map(|t| t.parse().unwrap())
            .collect()
    }

    fn base64_decode(s: &str) -> Vec<u8> {
        let val = |c: u8| -> u32 {
            match c {
                b'A'..=b'Z' => u32::from(c - b'A'),
                b'a'..=b'z' => u32::from(c - b'a') + 26,
                b'0'..=b'9' => u32::from(c - b'0') + 52,
                b'+' => 62,
                b'/' => 63,
                _ => panic!("bad base64 char {c}"),
            }
        };
        let s: Vec<u8> = s.bytes().filter(|c| !c.is_ascii_whitespace()).collect();
        assert_eq!(s.len() % 4, 0);
        let mut out = Vec::new();
        for q in s.chunks(4) {
            let pad = q.iter().filter(|&&c| c == b'=').count();
            let n = q[..4 - pad]
                .iter()
                .enumerate()
                .fold(0u32, |acc, (k, &c)| acc | (val(c) << (18 - 6 * k)));
            let bytes = [(n >> 16) as u8, (n >> 8) as u8, n as u8];
            out.extend_from_slice(&bytes[..3 - pad]);
        }
        out
    }

    /// Decode a binary DataArray: check the UInt64 size header and return the payload.
    fn binary_payload(e: &Elem) -> Vec<u8> {
        let raw = base64_decode(&e.text);
        let n = u64::from_le_bytes(raw[..8].try_into().unwrap()) as usize;
        assert_eq!(n, raw.len() - 8, "size header");
        raw[8..].to_vec()
    }

    fn sample() -> (Vec<Vec3>, Vec<Real>, Vec<Vec3>, Vec<i64>) {
        let pts = vec![
            Vec3::new(0.0, 0.0, 0.0),
            Vec3::new(1.0e-3, 2.0e-3, -3.0e-3),
            Vec3::new(1.0 / 3.0, 0.5, 0.25),
        ];
        let r = vec![5e-4, 4e-4, 1.0 / 7.0];
        let v = vec![Vec3::X, Vec3::new(0.1, -0.2, 0.3), Vec3::ZERO];
        let id = vec![10, -2, 7];
        (pts, r, v, id)
    }

    #[test]
    fn base64_matches_rfc4648_vectors() {
        for (input, want) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            let mut s = String::new();
            base64_encode(input.as_bytes(), &mut s);
            assert_eq!(s, want);
            assert_eq!(base64_decode(&s), input.as_bytes());
        }
    }

    #[test]
    fn ascii_vtu_structure_and_values() {
        let (pts, r, v, id) = sample();
        let t = TempDir::new("vtu_ascii");
        let p = t.path().join("vtk/particles_000000.vtu");
        let data = [
            PointData::Scalar("radius", &r),
            PointData::Vector("velocity_m_per_s", &v),
            PointData::Int("grain_id", &id),
        ];
        write_points_vtu_with(&p, &pts, &data, VtuEncoding::Ascii).unwrap();
        let xml = std::fs::read_to_string(&p).unwrap();
        let el = parse_xml(&xml);

        let root = &el[0];
        assert_eq!(root.name, "VTKFile");
        assert_eq!(attr(&root.attrs, "type"), Some("UnstructuredGrid"));
        let piece = el.iter().find(|e| e.name == "Piece").unwrap();
        assert_eq!(attr(&piece.attrs, "NumberOfPoints"), Some("3"));
        assert_eq!(attr(&piece.attrs, "NumberOfCells"), Some("3"));
        let pd = el.iter().find(|e| e.name == "PointData").unwrap();
        assert_eq!(attr(&pd.attrs, "Scalars"), Some("radius"));
        assert_eq!(attr(&pd.attrs, "Vectors"), Some("velocity_m_per_s"));

        let radius = array(&el, "radius");
        assert_eq!(attr(&radius.attrs, "type"), Some("Float64"));
        assert_eq!(attr(&radius.attrs, "format"), Some("ascii"));
        assert_eq!(ascii_f64(radius), r, "bit-exact ASCII");

        let vel = array(&el, "velocity_m_per_s");
        assert_eq!(attr(&vel.attrs, "NumberOfComponents"), Some("3"));
        let vv = ascii_f64(vel);
        assert_eq!(vv.len(), 9);
        assert_eq!(&vv[..6], &[1.0, 0.0, 0.0, 0.1, -0.2, 0.3]);

        let gid = array(&el, "grain_id");
        assert_eq!(attr(&gid.attrs, "type"), Some("Int64"));
        assert_eq!(ascii_f64(gid), vec![10.0, -2.0, 7.0]);

        let points = array(&el, "Points");
        let pp = ascii_f64(points);
        assert_eq!(pp.len(), 9);
        assert_eq!(pp[3..6], [1.0e-3, 2.0e-3, -3.0e-3]);
        assert_eq!(pp[6], 1.0 / 3.0);

        assert_eq!(ascii_f64(array(&el, "connectivity")), vec![0.0, 1.0, 2.0]);
        assert_eq!(ascii_f64(array(&el, "offsets")), vec![1.0, 2.0, 3.0]);
        let types = array(&el, "types");
        assert_eq!(attr(&types.attrs, "type"), Some("UInt8"));
        assert_eq!(ascii_f64(types), vec![1.0, 1.0, 1.0]);
    }

    #[test]
    fn binary_vtu_decodes_to_the_same_values() {
        let (pts, r, v, id) = sample();
        let data = [
            PointData::Scalar("radius", &r),
            PointData::Vector("velocity", &v),
            PointData::Int("id", &id),
        ];
        let t = TempDir::new("vtu_binary");
        let p = t.path().join("b.vtu");
        write_points_vtu(&p, &pts, &data).unwrap();
        let xml = std::fs::read_to_string(&p).unwrap();
        let el = parse_xml(&xml);
        let root = &el[0];
        assert_eq!(attr(&root.attrs, "byte_order"), Some("LittleEndian"));
        assert_eq!(attr(&root.attrs, "header_type"), Some("UInt64"));

        let f64s = |e: &Elem| -> Vec<f64> {
            assert_eq!(attr(&e.attrs, "format"), Some("binary"));
            binary_payload(e)
                .chunks(8)
                .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
                .collect()
        };
        let i64s = |e: &Elem| -> Vec<i64> {
            binary_payload(e)
                .chunks(8)
                .map(|c| i64::from_le_bytes(c.try_into().unwrap()))
                .collect()
        };
        assert_eq!(f64s(array(&el, "radius")), r);
        let vv = f64s(array(&el, "velocity"));
        assert_eq!(vv[3..6], [0.1, -0.2, 0.3]);
        assert_eq!(i64s(array(&el, "id")), id);
        let pp = f64s(array(&el, "Points"));
        assert_eq!(pp.len(), 9);
        assert_eq!(pp[6..], [1.0 / 3.0, 0.5, 0.25]);
        assert_eq!(i64s(array(&el, "connectivity")), vec![0, 1, 2]);
        assert_eq!(i64s(array(&el, "offsets")), vec![1, 2, 3]);
        assert_eq!(binary_payload(array(&el, "types")), vec![1u8, 1, 1]);
    }

    #[test]
    fn empty_point_cloud_is_valid() {
        let t = TempDir::new("vtu_empty");
        for enc in [VtuEncoding::Ascii, VtuEncoding::Base64] {
            let p = t.path().join(format!("{enc:?}.vtu"));
            write_points_vtu_with(&p, &[], &[PointData::Scalar("radius", &[])], enc).unwrap();
            let el = parse_xml(&std::fs::read_to_string(&p).unwrap());
            let piece = el.iter().find(|e| e.name == "Piece").unwrap();
            assert_eq!(attr(&piece.attrs, "NumberOfPoints"), Some("0"));
        }
    }

    #[test]
    fn bad_arrays_are_rejected_by_name() {
        let (pts, r, v, _) = sample();
        let t = TempDir::new("vtu_bad");
        let p = t.path().join("bad.vtu");
        let short = &r[..2];
        let e = write_points_vtu(&p, &pts, &[PointData::Scalar("radius", short)]).unwrap_err();
        assert!(matches!(e, GtmError::InvalidInput { .. }), "{e:?}");
        let m = e.to_string();
        assert!(
            m.contains("radius") && m.contains('2') && m.contains('3'),
            "{m}"
        );

        let e = write_points_vtu(&p, &pts, &[PointData::Vector("vel", &v[..1])]).unwrap_err();
        assert!(e.to_string().contains("vel"), "{e}");

        let e = write_points_vtu(&p, &pts, &[PointData::Int("id", &[])]).unwrap_err();
        assert!(e.to_string().contains("id"), "{e}");

        let dup = [PointData::Scalar("a", &r), PointData::Scalar("a", &r)];
        assert!(write_points_vtu(&p, &pts, &dup).is_err());
        assert!(write_points_vtu(&p, &pts, &[PointData::Scalar(" ", &r)]).is_err());

        let nan = [0.0, f64::NAN, 1.0];
        let e = write_points_vtu(&p, &pts, &[PointData::Scalar("s", &nan)]).unwrap_err();
        assert!(e.to_string().contains("[1]"), "{e}");
        let mut bad_pts = pts.clone();
        bad_pts[2].y = f64::INFINITY;
        let e = write_points_vtu(&p, &bad_pts, &[]).unwrap_err();
        assert!(e.to_string().contains("points[2]"), "{e}");
        assert!(!p.exists(), "nothing written on error");
    }

    #[test]
    fn names_are_xml_escaped() {
        let (pts, r, _, _) = sample();
        let t = TempDir::new("vtu_escape");
        let p = t.path().join("e.vtu");
        write_points_vtu(&p, &pts, &[PointData::Scalar("a<b>&\"c\"", &r)]).unwrap();
        let xml = std::fs::read_to_string(&p).unwrap();
        let el = parse_xml(&xml);
        assert!(
            xml.contains("Name=\"a&lt;b&gt;&amp;&quot;c&quot;\""),
            "{xml}"
        );
        assert!(el.iter().any(|e| e.name == "DataArray"));
    }

    #[test]
    fn discs_have_normal_and_radius() {
        let t = TempDir::new("vtu_discs");
        let p = t.path().join("cracks.vtu");
        let c = [Vec3::ZERO, Vec3::ONE];
        let n = [Vec3::Z, Vec3::X];
        let r = [1e-4, 2e-4];
        let time = [0.5, 0.75];
        write_discs_vtu(&p, &c, &n, &r, &[PointData::Scalar("break_time_s", &time)]).unwrap();
        let el = parse_xml(&std::fs::read_to_string(&p).unwrap());
        for name in ["normal", "radius", "break_time_s", "Points"] {
            array(&el, name);
        }
        assert!(write_discs_vtu(&p, &c, &n[..1], &r, &[]).is_err());
        let dup = [PointData::Scalar("radius", &r)];
        assert!(write_discs_vtu(&p, &c, &n, &r, &dup).is_err());
    }

    #[test]
    fn pvd_is_rewritten_after_each_entry() {
        let t = TempDir::new("pvd");
        let pvd = t.path().join("particles.pvd");
        let mut idx = PvdIndex::new();
        assert!(idx.is_empty());
        idx.write(&pvd).unwrap();
        parse_xml(&std::fs::read_to_string(&pvd).unwrap());

        for (k, time) in [0.0, 1.5e-6, 3.0e-6].into_iter().enumerate() {
            let file = format!("vtk/particles_{k:06}.vtu");
            idx.push_and_write(time, file, &pvd).unwrap();
            let el = parse_xml(&std::fs::read_to_string(&pvd).unwrap());
            assert_eq!(el[0].name, "VTKFile");
            assert_eq!(attr(&el[0].attrs, "type"), Some("Collection"));
            let sets: Vec<&Elem> = el.iter().filter(|e| e.name == "DataSet").collect();
            assert_eq!(sets.len(), k + 1, "index rewritten after each push");
            let last = sets[k];
            let ts: f64 = attr(&last.attrs, "timestep").unwrap().parse().unwrap();
            assert_eq!(ts, time);
            assert_eq!(
                attr(&last.attrs, "file"),
                Some(format!("vtk/particles_{k:06}.vtu").as_str())
            );
        }
        assert_eq!(idx.len(), 3);
        assert_eq!(idx.entries()[1].0, 1.5e-6);

        // Bad entries are rejected and leave the index unchanged.
        assert!(idx.push(f64::NAN, "x.vtu").is_err());
        assert!(idx.push(1.0, "").is_err());
        assert_eq!(idx.len(), 3);
    }

    #[test]
    fn pvd_parses_back() {
        let mut idx = PvdIndex::new();
        idx.push(0.0, "particles_00000000.vtu").unwrap();
        idx.push(1.0 / 3.0, "a&b \"c\".vtu").unwrap();
        idx.push(2.5e-7, "particles_00000100.vtu").unwrap();
        let back = PvdIndex::parse(&idx.to_xml(), "p.pvd").unwrap();
        assert_eq!(back, idx);
        let mut kept = back.clone();
        kept.retain(|t, _| t < 0.1);
        assert_eq!(kept.len(), 2);
        let bad = "<Collection>\n<DataSet timestep=\"x\" file=\"a.vtu\"/>\n";
        match PvdIndex::parse(bad, "p.pvd") {
            Err(GtmError::Parse { line, .. }) => assert_eq!(line, 2),
            other => panic!("{other:?}"),
        }
        assert!(PvdIndex::parse("<DataSet timestep=\"1\"/>", "p").is_err());
    }

    #[test]
    fn pvd_escapes_file_names() {
        let mut idx = PvdIndex::new();
        idx.push(0.0, "a&b.vtu").unwrap();
        let xml = idx.to_xml();
        parse_xml(&xml);
        assert!(xml.contains("file=\"a&amp;b.vtu\""), "{xml}");
    }
}
