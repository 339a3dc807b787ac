//! `cargo xtask report`: every study's Markdown gathered into `<results>/REPORT.md`.
//!
//! A study is a directory of the results directory holding one of `matrix.md` (stability),
//! `summary.md` (sweeps), `convergence.md` or `calibration.md`. The studies are taken in
//! alphabetical order; headings are shifted one level down and relative links (the figures)
//! are prefixed with the study's directory, so that they resolve from `REPORT.md`.

use crate::output::write_text;
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// The Markdown files a study directory may hold, in the order they are taken.
pub const STUDY_FILES: &[&str] = &[
    "matrix.md",
    "summary.md",
    "convergence.md",
    "calibration.md",
];

/// Rewrite one study's Markdown for inclusion under `dir_name`: headings one level deeper,
/// image and link targets without a scheme or leading `/` prefixed with `dir_name/`.
pub fn rebase(md: &str, dir_name: &str) -> String {
    let mut out = String::new();
    for line in md.lines() {
        let mut l = if line.starts_with('#') {
            format!("#{line}")
        } else {
            line.to_string()
        };
        let mut from = 0;
        while let Some(k) = l[from..].find("](") {
            let start = from + k + 2;
            let target = &l[start..];
            if !(target.starts_with("http") || target.starts_with('/') || target.starts_with('#')) {
                l.insert_str(start, &format!("{dir_name}/"));
            }
            from = start;
        }
        out.push_str(&l);
        out.push('\n');
    }
    out
}

/// Gather the studies under `results` into `results/REPORT.md`; returns its path and the
/// number of studies.
///
/// # Errors
/// When the directory cannot be read or the report cannot be written.
pub fn gather(results: &Path) -> Result<(PathBuf, usize)> {
    let mut dirs: Vec<PathBuf> = std::fs::read_dir(results)
        .with_context(|| format!("reading {}", results.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir())
        .collect();
    dirs.sort();
    let mut md = String::from(
        "# gtm study report\n\nGathered by `cargo xtask report` from the studies under this \
         directory.\n",
    );
    let mut n = 0;
    for d in &dirs {
        let name = d
            .file_name()
            .map(|s| s.to_string_lossy().to_string())
            .unwrap_or_default();
        for f in STUDY_FILES {
            let p = d.join(f);
            if let Ok(text) = std::fs::read_to_string(&p) {
                md.push_str(&format!("\n<!-- {name}/{f} -->\n"));
                md.push_str(&rebase(&text, &name));
                n += 1;
            }
        }
    }
    let path = results.join("REPORT.md");
    write_text(&path, &md)?;
    Ok((path, n))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn headings_and_links_are_rebased() {
        let md = "# Title\n![a](fig.png) and [b](https://x.org) [c](/abs)\ntext";
        assert_eq!(
            rebase(md, "sweep"),
            "## Title\n![a](sweep/fig.png) and [b](https://x.org) [c](/abs)\ntext\n"
        );
    }

    #[test]
    fn gathers_every_study() {
        let d = crate::test_util::TempDir::new("report");
        std::fs::create_dir_all(d.path().join("b")).unwrap();
        std::fs::create_dir_all(d.path().join("a/runs")).unwrap();
        std::fs::write(d.path().join("a/matrix.md"), "# A\n").unwrap();
        std::fs::write(d.path().join("b/summary.md"), "# B\n![f](f.png)\n").unwrap();
        let (p, n) = gather(d.path()).unwrap();
        assert_eq!(n, 2);
        let t = std::fs::read_to_string(p).unwrap();
        let (a, b) = (t.find("## A").unwrap(), t.find("## B").unwrap());
        assert!(a < b && t.contains("![f](b/f.png)"), "{t}");
    }
}
