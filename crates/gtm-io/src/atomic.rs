//! Atomic file writes: write to a temporary file in the target's directory, fsync, rename.
//!
//! A reader (ParaView, a plotting script, a resumed run) therefore sees either the old file or the
//! complete new one, never a half-written file. Parent directories are created as needed. Every
//! failure is a [`GtmError::Io`] naming the path concerned.

use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use gtm_core::{GtmError, Result};
use serde::Serialize;

/// Counter that makes temporary names unique between threads of one process.
static TMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Build a [`GtmError::Io`] for `path` from an I/O error and a description of the operation.
pub fn io_err(path: &Path, what: &str, e: impl std::fmt::Display) -> GtmError {
    GtmError::Io {
        path: path.display().to_string(),
        message: format!("{what}: {e}"),
    }
}

/// The directory that holds `path` (`.` for a bare file name).
fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Write `bytes` to `path` atomically.
///
/// The data go to a hidden temporary file (`.<name>.tmp.<pid>.<n>`) in the same directory, which
/// is flushed to disk (`fsync`) and then renamed over `path`. Missing parent directories are
/// created. On failure the temporary file is removed and the previous content of `path`, if
/// any, is left untouched.
///
/// # Errors
/// [`GtmError::Io`] naming the path when the path has no file name, the directory cannot be
/// created, or writing, syncing or renaming fails (for example when `path` is a directory).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let file_name = path
        .file_name()
        .ok_or_else(|| io_err(path, "cannot write", "the path has no file name"))?;
    let dir = parent_dir(path);
    fs::create_dir_all(&dir).map_err(|e| io_err(&dir, "cannot create directory", e))?;

    let n = TMP_COUNTER.fetch_add(1, Ordering::Relaxed);
    let tmp = dir.join(format!(
        ".{}.tmp.{}.{}",
        file_name.to_string_lossy(),
        std::process::id(),
        n
    ));

    let result = (|| {
        let mut f = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(|e| io_err(&tmp, "cannot create temporary file", e))?;
        f.write_all(bytes)
            .map_err(|e| io_err(&tmp, "cannot write temporary file", e))?;
        f.sync_all()
            .map_err(|e| io_err(&tmp, "cannot sync temporary file", e))?;
        drop(f);
        crate::fault::point("atomic-before-rename", &file_name.to_string_lossy());
        fs::rename(&tmp, path).map_err(|e| {
            io_err(
                path,
                &format!("cannot rename {} to this path", tmp.display()),
                e,
            )
        })
    })();

    match result {
        Ok(()) => {
            sync_dir(&dir);
            Ok(())
        }
        Err(e) => {
            let _ = fs::remove_file(&tmp);
            Err(e)
        }
    }
}

/// Best-effort fsync of a directory so that the rename itself survives a power cut (Unix only;
/// errors are ignored because some file systems do not support it).
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}

/// Serialise `value` as pretty-printed JSON (with a trailing newline) and write it atomically.
///
/// # Errors
/// [`GtmError::Io`] naming the path if serialisation or the write fails.
pub fn write_json_atomic<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_string_pretty(value)
        .map_err(|e| io_err(path, "cannot serialise to JSON", e))?;
    text.push('\n');
    write_atomic(path, text.as_bytes())
}

/// Serialise `value` as pretty-printed RON (with a trailing newline) and write it atomically.
///
/// # Errors
/// [`GtmError::Io`] naming the path if serialisation or the write fails.
pub fn write_ron_atomic<T: Serialize + ?Sized>(path: &Path, value: &T) -> Result<()> {
    let mut text = ron::ser::to_string_pretty(value, ron::ser::PrettyConfig::default())
        .map_err(|e| io_err(path, "cannot serialise to RON", e))?;
    if !text.ends_with('\n') {
        text.push('\n');
    }
    write_atomic(path, text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_util::TempDir;
    use serde::Deserialize;

    #[derive(Debug, Serialize, Deserialize, PartialEq)]
    struct Sample {
        name: String,
        young_modulus_pa: f64,
        centre_m: gtm_core::Vec3,
    }

    fn sample() -> Sample {
        Sample {
            name: "granite".into(),
            young_modulus_pa: 6.5e10,
            centre_m: gtm_core::Vec3::new(0.1, -0.2, 1.0 / 3.0),
        }
    }

    fn leftover_tmp_files(dir: &Path) -> Vec<String> {
        fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|n| n.contains(".tmp."))
            .collect()
    }

    #[test]
    fn writes_creates_parents_and_replaces() {
        let t = TempDir::new("atomic_basic");
        let p = t.path().join("a/b/c.txt");
        write_atomic(&p, b"first").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"first");
        write_atomic(&p, b"second, longer").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"second, longer");
        assert!(leftover_tmp_files(p.parent().unwrap()).is_empty());
    }

    #[test]
    fn bare_relative_file_name_is_accepted() {
        // A relative path without a directory part must not fail on the empty parent.
        assert_eq!(parent_dir(Path::new("x.json")), PathBuf::from("."));
        assert_eq!(parent_dir(Path::new("d/x.json")), PathBuf::from("d"));
    }

    #[test]
    fn error_names_the_path() {
        let t = TempDir::new("atomic_err");
        // Target is an existing non-empty directory: rename must fail.
        let d = t.path().join("occupied");
        fs::create_dir_all(d.join("inner")).unwrap();
        let e = write_atomic(&d, b"x").unwrap_err();
        match &e {
            GtmError::Io { path, .. } => assert!(path.contains("occupied"), "{e}"),
            other => panic!("expected Io, got {other:?}"),
        }
        assert!(leftover_tmp_files(t.path()).is_empty());

        // Parent is a regular file: directory creation must fail.
        let f = t.path().join("plain");
        fs::write(&f, b"").unwrap();
        let e = write_atomic(&f.join("child.txt"), b"x").unwrap_err();
        assert!(matches!(e, GtmError::Io { .. }), "{e:?}");
        assert!(e.to_string().contains("plain"), "{e}");

        // No file name at all.
        let e = write_atomic(Path::new("/"), b"x").unwrap_err();
        assert!(matches!(e, GtmError::Io { .. }), "{e:?}");
    }

    #[test]
    fn json_round_trip() {
        let t = TempDir::new("atomic_json");
        let p = t.path().join("summary.json");
        write_json_atomic(&p, &sample()).unwrap();
        let text = fs::read_to_string(&p).unwrap();
        assert!(
            text.contains('\n') && text.ends_with('\n'),
            "pretty: {text}"
        );
        let back: Sample = serde_json::from_str(&text).unwrap();
        assert_eq!(back, sample());
    }

    #[test]
    fn ron_round_trip() {
        let t = TempDir::new("atomic_ron");
        let p = t.path().join("run.ron");
        write_ron_atomic(&p, &sample()).unwrap();
        let text = fs::read_to_string(&p).unwrap();
        assert!(text.contains("young_modulus_pa"), "{text}");
        let back: Sample = ron::from_str(&text).unwrap();
        assert_eq!(back, sample());
    }

    #[test]
    fn json_non_finite_is_not_a_panic() {
        // serde_json writes NaN as null: no panic, and the file is valid JSON.
        let t = TempDir::new("atomic_nan");
        let p = t.path().join("nan.json");
        write_json_atomic(&p, &[f64::NAN]).unwrap();
        let v: serde_json::Value = serde_json::from_str(&fs::read_to_string(&p).unwrap()).unwrap();
        assert!(v[0].is_null());
    }

    #[test]
    fn concurrent_writers_leave_a_complete_file() {
        let t = TempDir::new("atomic_threads");
        let p = t.path().join("shared.txt");
        std::thread::scope(|s| {
            for i in 0..4u8 {
                let p = &p;
                s.spawn(move || {
                    for _ in 0..20 {
                        write_atomic(p, &[b'a' + i; 4096]).unwrap();
                    }
                });
            }
        });
        let bytes = fs::read(&p).unwrap();
        assert_eq!(bytes.len(), 4096);
        assert!(bytes.iter().all(|&b| b == bytes[0]));
        assert!(leftover_tmp_files(t.path()).is_empty());
    }
}
