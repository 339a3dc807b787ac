//! The particle exchange format shared with other DEM codes: plain CSV of spheres.
//!
//! ```text
//! x,y,z,r
//! # comment lines and blank lines are ignored
//! 0.001,0.002,0.0,0.0005
//! 1.5e-3,2e-3,1e-4,4.5e-4,extra,columns,are,ignored
//! ```
//!
//! * The header must start with the four columns `x,y,z,r` (case-insensitive, spaces around the
//!   names allowed); further header columns and the matching values are ignored.
//! * All values are in metres: `x,y,z` is the centre, `r` the radius.
//! * Blank lines and lines whose first non-space character is `#` are ignored anywhere, also
//!   before the header.
//! * A UTF-8 byte-order mark and Windows line ends (`\r\n`) are accepted.
//!
//! A packing for a simulation ([`read_packing_csv`], [`parse_packing_csv`], used by scenes)
//! must in addition have every centre outside every other sphere: coincident or heavily
//! overlapping spheres (centres closer than the larger radius) are an error naming both lines.
//!
//! [`write_particles_csv`] writes numbers with Rust's shortest round-trip formatting, so
//! write → read gives bit-identical `f64` values.

use std::fmt::Write as _;
use std::path::Path;

use gtm_core::{GtmError, Real, Result, Vec3};

use crate::atomic::{io_err, write_atomic};

/// Names of the required columns, in order.
const COLUMNS: [&str; 4] = ["x", "y", "z", "r"];

/// The header line written by [`write_particles_csv`] and expected (as a prefix) by the reader.
pub const PARTICLES_CSV_HEADER: &str = "x,y,z,r";

/// Read spheres `(centre [m], radius [m])` from a particle CSV file.
///
/// # Errors
/// [`GtmError::Io`] naming the path if the file cannot be read or is not UTF-8; otherwise the
/// errors of [`parse_particles_csv`], with the path as the file name.
pub fn read_particles_csv(path: &Path) -> Result<Vec<(Vec3, Real)>> {
    let text = std::fs::read_to_string(path).map_err(|e| io_err(path, "cannot read", e))?;
    parse_particles_csv(&text, &path.display().to_string())
}

/// Read a packing for a simulation: [`read_particles_csv`], then no two centres closer than the
/// larger of their radii.
///
/// # Errors
/// Those of [`read_particles_csv`]; [`GtmError::Parse`] naming the file and the line of the
/// later sphere of the first coincident or heavily overlapping pair (the message names the
/// other line).
pub fn read_packing_csv(path: &Path) -> Result<Vec<(Vec3, Real)>> {
    let text = std::fs::read_to_string(path).map_err(|e| io_err(path, "cannot read", e))?;
    parse_packing_csv(&text, &path.display().to_string())
}

/// [`parse_particles_csv`] of a packing for a simulation (see [`read_packing_csv`]).
///
/// # Errors
/// As [`read_packing_csv`].
///
/// ```
/// let e = gtm_io::particles_csv::parse_packing_csv("x,y,z,r\n0,0,0,1\n0,0,0.5,1\n", "p.csv");
/// assert!(e.unwrap_err().to_string().starts_with("p.csv:3:"));
/// ```
pub fn parse_packing_csv(text: &str, source_name: &str) -> Result<Vec<(Vec3, Real)>> {
    parse_packing_csv_with(text, source_name, None).map(|(v, _)| v)
}

/// One further column of a particle file, by row: the 1-based line and the value as written.
pub type ColumnValues = Vec<(usize, String)>;

/// [`read_packing_csv`] that also returns the values of the further column `column` (its name,
/// case-insensitive), when the header has it.
///
/// # Errors
/// As [`read_packing_csv`]; a row without a value in `column` names its line and the column.
pub fn read_packing_csv_with(path: &Path, column: &str) -> Result<(Spheres, Option<ColumnValues>)> {
    let text = std::fs::read_to_string(path).map_err(|e| io_err(path, "cannot read", e))?;
    parse_packing_csv_with(&text, &path.display().to_string(), Some(column))
}

fn parse_packing_csv_with(
    text: &str,
    source_name: &str,
    column: Option<&str>,
) -> Result<(Spheres, Option<ColumnValues>)> {
    let (out, line_of, extra) = parse_rows_with(text, source_name, column)?;
    if let Some((a, b)) = heavy_overlap(&out) {
        let ((xa, ra), (xb, rb)) = (out[a], out[b]);
        let d = (xa - xb).length();
        return Err(GtmError::Parse {
            file: source_name.to_string(),
            line: line_of[b],
            message: format!(
                "the sphere of this line (radius {rb:e} m) and that of line {} (radius {ra:e} m) \
                 {}: their centres are {d:e} m apart, less than the larger radius; a packing \
                 has each centre outside every other sphere",
                line_of[a],
                if d == 0.0 {
                    "coincide"
                } else {
                    "overlap heavily"
                },
            ),
        });
    }
    Ok((out, extra))
}

/// Parse particle CSV text; `source_name` names the source in error messages (usually the path).
///
/// # Errors
/// [`GtmError::Parse`] with `source_name`, the 1-based line number and a message naming the
/// column, for: an empty input or a header that does not start with `x,y,z,r`; a row with a
/// missing column, an empty or non-numeric value, a non-finite (NaN/inf) coordinate, or a
/// radius that is not a finite number > 0.
///
/// # Example
/// ```
/// use gtm_io::parse_particles_csv;
/// let spheres = parse_particles_csv("x,y,z,r,id\n0,0,1e-3,5e-4,7\n", "pack.csv").unwrap();
/// assert_eq!(spheres[0].1, 5e-4);
/// let err = parse_particles_csv("x,y,z,r\n0,0,0,-1\n", "pack.csv").unwrap_err();
/// assert!(err.to_string().starts_with("pack.csv:2:"));
/// ```
pub fn parse_particles_csv(text: &str, source_name: &str) -> Result<Vec<(Vec3, Real)>> {
    parse_rows(text, source_name).map(|(v, _)| v)
}

/// Spheres `(centre [m], radius [m])`.
pub type Spheres = Vec<(Vec3, Real)>;

/// The spheres and the 1-based line of each.
fn parse_rows(text: &str, source_name: &str) -> Result<(Spheres, Vec<usize>)> {
    parse_rows_with(text, source_name, None).map(|(v, l, _)| (v, l))
}

/// [`parse_rows`], and the values of the further column `column` when the header has it.
fn parse_rows_with(
    text: &str,
    source_name: &str,
    column: Option<&str>,
) -> Result<(Spheres, Vec<usize>, Option<ColumnValues>)> {
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    let err = |line: usize, message: String| GtmError::Parse {
        file: source_name.to_string(),
        line,
        message,
    };

    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim()))
        .filter(|(_, l)| !l.is_empty() && !l.starts_with('#'));

    // Header.
    let Some((header_line, header)) = lines.next() else {
        return Err(err(
            1,
            format!("empty particle file: expected the header `{PARTICLES_CSV_HEADER}` (metres)"),
        ));
    };
    let names: Vec<String> = header
        .split(',')
        .map(|s| s.trim().to_ascii_lowercase())
        .collect();
    if names.len() < COLUMNS.len() || names.iter().zip(COLUMNS).any(|(a, b)| a != b) {
        return Err(err(
            header_line,
            format!(
                "bad header `{header}`: expected the header to start with `{PARTICLES_CSV_HEADER}` \
                 (centre x, y, z and radius r in metres; further columns are ignored)"
            ),
        ));
    }

    // The further column asked for, if the header has it (after x,y,z,r).
    let extra_at = column.and_then(|c| {
        names
            .iter()
            .skip(COLUMNS.len())
            .position(|n| n.eq_ignore_ascii_case(c.trim()))
            .map(|k| (k + COLUMNS.len(), c))
    });
    let mut extra: Option<ColumnValues> = extra_at.map(|_| Vec::new());

    // Rows.
    let mut out = Vec::new();
    let mut line_of = Vec::new();
    for (line_no, line) in lines {
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let mut v = [0.0; 4];
        for (k, name) in COLUMNS.iter().enumerate() {
            let Some(&field) = fields.get(k) else {
                return Err(err(
                    line_no,
                    format!(
                        "missing column `{name}`: the row has {} value(s), expected at least 4 (x,y,z,r)",
                        fields.len()
                    ),
                ));
            };
            if field.is_empty() {
                return Err(err(line_no, format!("empty value in column `{name}`")));
            }
            let x: Real = field.parse().map_err(|_| {
                err(
                    line_no,
                    format!("column `{name}`: `{field}` is not a number"),
                )
            })?;
            if !x.is_finite() {
                return Err(err(
                    line_no,
                    format!("column `{name}`: `{field}` is not a finite number"),
                ));
            }
            v[k] = x;
        }
        let r = v[3];
        if r <= 0.0 {
            return Err(err(
                line_no,
                format!("column `r`: radius {r} m must be > 0"),
            ));
        }
        if let (Some((k, name)), Some(values)) = (extra_at, extra.as_mut()) {
            match fields.get(k) {
                Some(&v) if !v.is_empty() => values.push((line_no, v.to_string())),
                _ => {
                    return Err(err(
                        line_no,
                        format!(
                            "missing value in column `{name}` (column {} of the header)",
                            k + 1
                        ),
                    ))
                }
            }
        }
        out.push((Vec3::new(v[0], v[1], v[2]), r));
        line_of.push(line_no);
    }
    Ok((out, line_of, extra))
}

/// The first pair `(i, j)`, `i < j` by `j` then `i`, of spheres whose centres are closer than
/// the larger of their radii (coincident or heavily overlapping: the centre of one lies inside
/// the other). A uniform grid of cells of the largest diameter: linear in the number of
/// spheres for a packing.
fn heavy_overlap(spheres: &[(Vec3, Real)]) -> Option<(usize, usize)> {
    use std::collections::HashMap;
    let r_max = spheres.iter().map(|s| s.1).fold(0.0, Real::max);
    if spheres.len() < 2 || !(r_max > 0.0 && r_max.is_finite()) {
        return None;
    }
    let cell = 2.0 * r_max;
    let key = |x: Vec3| {
        let q = (x / cell).floor();
        // Far coordinates saturate into the outermost cells: still correct, only slower.
        [q.x as i64, q.y as i64, q.z as i64]
    };
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let mut found: Option<(usize, usize)> = None;
    for (j, &(x, r)) in spheres.iter().enumerate() {
        let k = key(x);
        for dx in -1..=1i64 {
            for dy in -1..=1i64 {
                for dz in -1..=1i64 {
                    let c = [
                        k[0].saturating_add(dx),
                        k[1].saturating_add(dy),
                        k[2].saturating_add(dz),
                    ];
                    for &i in grid.get(&c).into_iter().flatten() {
                        let (xi, ri) = spheres[i];
                        let lim = ri.max(r);
                        if (x - xi).length_squared() < lim * lim
                            && found.is_none_or(|(fi, fj)| (j, i) < (fj, fi))
                        {
                            found = Some((i, j));
                        }
                    }
                }
            }
        }
        if found.is_some() {
            return found;
        }
        grid.entry(k).or_default().push(j);
    }
    None
}

/// Format a real number so that parsing it back gives the identical `f64`.
///
/// Uses plain decimal notation for moderate magnitudes and scientific notation (`1.5e-7`) for
/// very small or very large ones; both are Rust's shortest round-trip representations.
pub fn fmt_real(out: &mut String, v: Real) {
    let a = v.abs();
    // `write!` into a String cannot fail.
    if v == 0.0 || (1e-4..1e15).contains(&a) || !v.is_finite() {
        let _ = write!(out, "{v}");
    } else {
        let _ = write!(out, "{v:e}");
    }
}

/// Write spheres to a particle CSV file (header `x,y,z,r`, metres), atomically.
///
/// Values are written with shortest round-trip formatting: [`read_particles_csv`] returns
/// bit-identical positions and radii.
///
/// # Errors
/// [`GtmError::InvalidInput`] if `pos` and `radius` differ in length, a coordinate is not
/// finite, or a radius is not a finite number > 0 (such a file could not be read back; the field
/// names the particle index). [`GtmError::Io`] naming the path if the write fails.
pub fn write_particles_csv(path: &Path, pos: &[Vec3], radius: &[Real]) -> Result<()> {
    if pos.len() != radius.len() {
        return Err(GtmError::invalid(
            "radius.len()",
            radius.len(),
            format!("must equal the number of positions ({})", pos.len()),
        ));
    }
    let mut s = String::with_capacity(16 + pos.len() * 80);
    s.push_str(PARTICLES_CSV_HEADER);
    s.push('\n');
    for (i, (p, &r)) in pos.iter().zip(radius).enumerate() {
        for (c, x) in ["x", "y", "z"].iter().zip(p.to_array()) {
            gtm_core::error::require_finite(&format!("particles[{i}].{c}"), x)?;
        }
        gtm_core::error::require_positive(&format!("particles[{i}].r"), r)?;
        fmt_real(&mut s, p.x);
        s.push(',');
        fmt_real(&mut s, p.y);
        s.push(',');
        fmt_real(&mut s, p.z);
        s.push(',');
        fmt_real(&mut s, r);
        s.push('\n');
    }
    write_atomic(path, s.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::TempDir;

    /// Unpack a Parse error into (line, message); panic otherwise.
    fn parse_err(text: &str) -> (String, usize, String) {
        match parse_packing_csv(text, "in.csv") {
            Err(GtmError::Parse {
                file,
                line,
                message,
            }) => (file, line, message),
            other => panic!("expected a Parse error for {text:?}, got {other:?}"),
        }
    }

    #[test]
    fn coincident_and_heavily_overlapping_spheres_name_both_lines() {
        // Touching and slightly overlapping spheres (a packing) are fine.
        let ok = "x,y,z,r\n0,0,0,1e-3\n2e-3,0,0,1e-3\n0,1.9e-3,0,1e-3\n";
        assert_eq!(parse_particles_csv(ok, "p.csv").unwrap().len(), 3);
        let (file, line, msg) = parse_err("x,y,z,r\n0,0,0,1e-3\n5e-3,0,0,1e-3\n# c\n0,0,0,1e-3\n");
        assert_eq!((file.as_str(), line), ("in.csv", 5));
        assert!(msg.contains("line 2") && msg.contains("coincide"), "{msg}");
        // The centre of the small sphere inside the large one.
        let (_, line, msg) = parse_err("x,y,z,r\n0,0,0,1e-3\n1e-2,0,0,1e-3\n0,0,0.9e-3,0.2e-3\n");
        assert_eq!(line, 4);
        assert!(
            msg.contains("line 2") && msg.contains("overlap heavily"),
            "{msg}"
        );
    }

    #[test]
    fn parses_basic_file_with_comments_blanks_and_extra_columns() {
        let text = "\u{feff}# exported by other code\n\n X , Y,z, R ,id\r\n\
                    0.001,0.002,0.003,0.0005,7\r\n\
                    # a comment\n\
                    \n\
                    -1.5e-3, 2e-3 ,0,4.5e-4\n";
        let v = parse_particles_csv(text, "in.csv").unwrap();
        assert_eq!(v.len(), 2);
        assert_eq!(v[0], (Vec3::new(0.001, 0.002, 0.003), 0.0005));
        assert_eq!(v[1], (Vec3::new(-1.5e-3, 2e-3, 0.0), 4.5e-4));
    }

    #[test]
    fn header_only_gives_no_particles() {
        assert!(parse_particles_csv("x,y,z,r\n", "f").unwrap().is_empty());
    }

    #[test]
    fn bad_header_is_reported_on_line_1() {
        let (file, line, msg) = parse_err("a,b,c,d\n1,2,3,4\n");
        assert_eq!(file, "in.csv");
        assert_eq!(line, 1);
        assert!(msg.contains("x,y,z,r"), "{msg}");

        // Headerless numeric file.
        let (_, line, msg) = parse_err("1,2,3,0.5\n");
        assert_eq!(line, 1);
        assert!(msg.contains("expected"), "{msg}");

        // Too few header columns; wrong order.
        assert_eq!(parse_err("x,y,z\n").1, 1);
        assert_eq!(parse_err("x,y,r,z\n").1, 1);
        // Empty input.
        let (_, line, msg) = parse_err("");
        assert_eq!(line, 1);
        assert!(msg.contains("x,y,z,r"), "{msg}");
    }

    #[test]
    fn header_after_leading_comment_reports_its_own_line() {
        let (_, line, _) = parse_err("# comment\nfoo\n");
        assert_eq!(line, 2);
    }

    #[test]
    fn bad_rows_name_line_and_column() {
        let cases: &[(&str, usize, &str)] = &[
            ("x,y,z,r\n1,2,abc,0.5\n", 2, "`z`"),
            ("x,y,z,r\n1,2,3,0.5\n1,2,3\n", 3, "missing column `r`"),
            ("x,y,z,r\n\n1\n", 3, "missing column `y`"),
            ("x,y,z,r\nNaN,2,3,0.5\n", 2, "`x`"),
            ("x,y,z,r\n1,inf,3,0.5\n", 2, "`y`"),
            ("x,y,z,r\n1,2,-infinity,0.5\n", 2, "`z`"),
            ("x,y,z,r\n1,2,3,0\n", 2, "`r`"),
            ("x,y,z,r\n1,2,3,-0.1\n", 2, "`r`"),
            ("x,y,z,r\n1,2,3,nan\n", 2, "`r`"),
            ("x,y,z,r\n1,,3,0.5\n", 2, "empty value in column `y`"),
            ("x,y,z,r\n1;2;3;0.5\n", 2, "`x`"),
        ];
        for &(text, want_line, want_msg) in cases {
            let (file, line, msg) = parse_err(text);
            assert_eq!(file, "in.csv");
            assert_eq!(line, want_line, "{text:?}: {msg}");
            assert!(msg.contains(want_msg), "{text:?}: {msg}");
        }
    }

    #[test]
    fn display_of_error_has_file_and_line() {
        let e = parse_particles_csv("x,y,z,r\n1,2,3,zz\n", "pack.csv").unwrap_err();
        let s = e.to_string();
        assert!(s.starts_with("pack.csv:2:"), "{s}");
        assert!(s.contains("zz"), "{s}");
    }

    #[test]
    fn round_trip_is_bit_identical() {
        let t = TempDir::new("pcsv_roundtrip");
        let p = t.path().join("sub/pack.csv");
        // Awkward values: thirds, tiny, huge, negative zero, subnormal, extremes.
        let pos = vec![
            Vec3::new(1.0 / 3.0, -2.0 / 3.0, 0.1 + 0.2),
            Vec3::new(1e-300, -1e300, -0.0),
            Vec3::new(f64::MIN_POSITIVE / 3.0, f64::MAX, f64::MIN),
            Vec3::new(12345.678901234567, 9.999999999999999e14, 1e15),
            Vec3::new(1e-4, 9.99999999999e-5, std::f64::consts::PI),
        ];
        let radius = vec![
            0.000123456789,
            f64::MIN_POSITIVE,
            1e-12,
            2.0_f64.sqrt(),
            f64::EPSILON,
        ];
        write_particles_csv(&p, &pos, &radius).unwrap();
        let text = std::fs::read_to_string(&p).unwrap();
        assert!(text.starts_with("x,y,z,r\n"), "{text}");
        let back = read_particles_csv(&p).unwrap();
        assert_eq!(back.len(), pos.len());
        for (i, (q, r)) in back.iter().enumerate() {
            for (a, b) in q.to_array().iter().zip(pos[i].to_array()) {
                assert_eq!(a.to_bits(), b.to_bits(), "particle {i}");
            }
            assert_eq!(r.to_bits(), radius[i].to_bits(), "particle {i}");
        }
        // Scientific notation keeps the tiny values short.
        assert!(text.len() < 2000, "{text}");
    }

    #[test]
    fn pseudo_random_round_trip() {
        // A simple LCG over many magnitudes (no external RNG needed).
        let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let m = (s >> 11) as f64 / (1u64 << 53) as f64;
            let e = ((s >> 3) % 40) as i32 - 20;
            m * 10f64.powi(e)
        };
        let pos: Vec<Vec3> = (0..500)
            .map(|_| Vec3::new(next() - 0.5, -next(), next()))
            .collect();
        let radius: Vec<Real> = (0..500).map(|_| next() + 1e-30).collect();
        let t = TempDir::new("pcsv_random");
        let p = t.path().join("r.csv");
        write_particles_csv(&p, &pos, &radius).unwrap();
        let back = read_particles_csv(&p).unwrap();
        for (i, (q, r)) in back.iter().enumerate() {
            assert_eq!(*q, pos[i]);
            assert_eq!(r.to_bits(), radius[i].to_bits());
        }
    }

    #[test]
    fn writer_rejects_bad_input() {
        let t = TempDir::new("pcsv_bad");
        let p = t.path().join("bad.csv");
        let e = write_particles_csv(&p, &[Vec3::ZERO], &[]).unwrap_err();
        assert!(matches!(e, GtmError::InvalidInput { .. }), "{e:?}");
        let e = write_particles_csv(&p, &[Vec3::ZERO, Vec3::ONE], &[1.0, 0.0]).unwrap_err();
        assert!(e.to_string().contains("particles[1].r"), "{e}");
        let e = write_particles_csv(&p, &[Vec3::new(0.0, f64::NAN, 0.0)], &[1.0]).unwrap_err();
        assert!(e.to_string().contains("particles[0].y"), "{e}");
        assert!(!p.exists(), "nothing written on error");
    }

    #[test]
    fn missing_file_is_io_error_naming_path() {
        let t = TempDir::new("pcsv_missing");
        let p = t.path().join("nope.csv");
        let e = read_particles_csv(&p).unwrap_err();
        match e {
            GtmError::Io { path, .. } => assert!(path.ends_with("nope.csv")),
            other => panic!("{other:?}"),
        }
    }
}
