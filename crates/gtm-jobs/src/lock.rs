//! One process per run directory: the lock file `<dir>.lock` beside a run directory (beside,
//! because a lab run directory is replaced as a whole when it is written).
//!
//! [`RunLock::acquire`] creates the lock file atomically (written under a temporary name, then
//! hard-linked to `<dir>.lock`, which fails if the name exists) with the process id and the
//! process start time (from `/proc/<pid>/stat`, so that a reused pid is not taken for the
//! process that wrote the lock). A second process asking for the same directory is refused
//! with an error naming the field `out_dir`, the directory, the lock file and the pid holding it. A lock
//! left by a process that no longer runs (killed, crashed) is stale: it is moved aside and
//! taken over. Within one process the lock is re-entrant (a job that locks its output
//! directory and then runs a test into the same directory). The lock is released (the file
//! removed) when the [`RunLock`] is dropped.
//!
//! Where running processes cannot be listed (no `/proc`), a lock is never taken for stale: the
//! error says to remove the lock file when no gtm process uses the directory.

use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

use gtm_core::{GtmError, Result};

use gtm_io::atomic::io_err;

static TMP: AtomicU64 = AtomicU64::new(0);

/// The directories this process holds, with their hold counts.
static HELD: Mutex<Vec<(PathBuf, usize)>> = Mutex::new(Vec::new());

/// The lock file of the run directory `dir`: `<dir>.lock` beside it.
pub fn lock_path(dir: &Path) -> PathBuf {
    let name = dir
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_else(|| "run".into());
    dir.with_file_name(format!("{name}.lock"))
}

/// The start time of process `pid` (field 22 of `/proc/<pid>/stat`, clock ticks since boot),
/// or `None` where it cannot be read (no such process, or no `/proc`).
fn start_time(pid: u32) -> Option<u64> {
    let text = fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let rest = &text[text.rfind(')')? + 1..];
    rest.split_whitespace().nth(19)?.parse().ok()
}

/// What a lock file says: the pid and the start time of its process.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Owner {
    pid: u32,
    start: u64,
}

impl Owner {
    fn me() -> Owner {
        let pid = std::process::id();
        Owner {
            pid,
            start: start_time(pid).unwrap_or(0),
        }
    }

    fn text(&self) -> String {
        format!("gtm run lock\npid {}\nstart {}\n", self.pid, self.start)
    }

    fn parse(text: &str) -> Option<Owner> {
        let mut pid = None;
        let mut start = None;
        for line in text.lines() {
            if let Some(v) = line.strip_prefix("pid ") {
                pid = v.trim().parse().ok();
            } else if let Some(v) = line.strip_prefix("start ") {
                start = v.trim().parse().ok();
            }
        }
        Some(Owner {
            pid: pid?,
            start: start?,
        })
    }

    /// Whether the process of this lock still runs: `Some(true|false)`, or `None` where it
    /// cannot be told (no `/proc`).
    fn alive(&self) -> Option<bool> {
        if !Path::new("/proc/self/stat").exists() {
            return None;
        }
        Some(match start_time(self.pid) {
            // The same pid, started at the same time: the same process.
            Some(s) => s == self.start || self.start == 0,
            None => false,
        })
    }
}

/// The lock on one run directory, released when dropped (see the module docs).
#[derive(Debug)]
pub struct RunLock {
    /// The lock file.
    path: PathBuf,
}

fn refused(dir: &Path, lock: &Path, why: String) -> GtmError {
    GtmError::invalid(
        "out_dir",
        dir.display(),
        why + &format!(" (lock file {})", lock.display()),
    )
}

impl RunLock {
    /// Lock the run directory `dir` for this process.
    ///
    /// # Errors
    /// [`GtmError::InvalidInput`] naming `out_dir` and the directory when another running
    /// process holds it (the message names its pid and the lock file); [`GtmError::Io`]
    /// naming the path when the lock file cannot be written (an unwritable or missing parent
    /// directory, a full disk).
    pub fn acquire(dir: &Path) -> Result<RunLock> {
        let dir = std::path::absolute(dir).map_err(|e| io_err(dir, "bad path", e))?;
        if dir.file_name().is_none() {
            return Err(refused(
                &dir,
                &dir,
                "must name a directory (it is locked through `<dir>.lock` beside it)".into(),
            ));
        }
        let path = lock_path(&dir);
        let mut held = HELD.lock().unwrap_or_else(|p| p.into_inner());
        if let Some(entry) = held.iter_mut().find(|(p, _)| *p == path) {
            entry.1 += 1;
            return Ok(RunLock { path });
        }
        let parent = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        fs::create_dir_all(&parent).map_err(|e| io_err(&parent, "cannot create directory", e))?;
        let me = Owner::me();
        let name = path
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        let tmp = parent.join(format!(
            ".{name}.tmp.{}.{}",
            me.pid,
            TMP.fetch_add(1, Ordering::Relaxed)
        ));
        fs::write(&tmp, me.text()).map_err(|e| io_err(&tmp, "cannot write the lock file", e))?;
        let result = Self::link(&dir, &path, &tmp, me);
        let _ = fs::remove_file(&tmp);
        result?;
        held.push((path.clone(), 1));
        Ok(RunLock { path })
    }

    /// Put `tmp` in place as `path`, taking over a stale lock.
    fn link(dir: &Path, path: &Path, tmp: &Path, me: Owner) -> Result<()> {
        for _ in 0..8 {
            match fs::hard_link(tmp, path) {
                Ok(()) => return Ok(()),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {}
                Err(e) => return Err(io_err(path, "cannot create the lock file", e)),
            }
            let text = match fs::read_to_string(path) {
                Ok(t) => t,
                // Released in between: try again.
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                Err(e) => return Err(io_err(path, "cannot read the lock file", e)),
            };
            let owner = Owner::parse(&text);
            match owner.map(|o| (o, o.alive())) {
                Some((o, Some(true))) if o.pid != me.pid => {
                    return Err(refused(
                        dir,
                        path,
                        format!(
                            "is in use by another gtm process (pid {}); wait for it to end, or \
                             choose another directory",
                            o.pid
                        ),
                    ))
                }
                Some((o, None)) => {
                    return Err(refused(
                        dir,
                        path,
                        format!(
                            "is locked by process {} and this system cannot tell whether it \
                             still runs; remove the lock file if no gtm process uses the \
                             directory",
                            o.pid
                        ),
                    ))
                }
                // Dead, unreadable, or ours from a thread that let go: stale. Move it aside
                // under a name of our own and check that it is still the file judged stale
                // (another process may have taken it over in between).
                _ => {
                    let aside = path.with_file_name(format!(
                        ".{}.stale.{}.{}",
                        path.file_name().unwrap_or_default().to_string_lossy(),
                        me.pid,
                        TMP.fetch_add(1, Ordering::Relaxed)
                    ));
                    match fs::rename(path, &aside) {
                        Ok(()) => {}
                        Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
                        Err(e) => return Err(io_err(path, "cannot take over the stale lock", e)),
                    }
                    let moved = fs::read_to_string(&aside).unwrap_or_default();
                    if moved != text {
                        // A live lock of another process: give it back if the name is free.
                        let _ = fs::hard_link(&aside, path);
                    }
                    let _ = fs::remove_file(&aside);
                }
            }
        }
        Err(refused(
            dir,
            path,
            "could not be locked: other processes keep taking the lock file".into(),
        ))
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for RunLock {
    fn drop(&mut self) {
        let mut held = HELD.lock().unwrap_or_else(|p| p.into_inner());
        let Some(k) = held.iter().position(|(p, _)| *p == self.path) else {
            return;
        };
        held[k].1 -= 1;
        if held[k].1 == 0 {
            held.remove(k);
            // Remove the file only if it is still ours.
            let ours = fs::read_to_string(&self.path)
                .ok()
                .and_then(|t| Owner::parse(&t))
                .is_some_and(|o| o.pid == std::process::id());
            if ours {
                let _ = fs::remove_file(&self.path);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gtm_io::test_util::TempDir;

    #[test]
    fn a_lock_is_created_reentrant_and_removed() {
        let t = TempDir::new("lock_basic");
        let dir = t.path().join("run");
        let a = RunLock::acquire(&dir).unwrap();
        let lock = lock_path(&std::path::absolute(&dir).unwrap());
        assert_eq!(a.path(), lock);
        let text = fs::read_to_string(&lock).unwrap();
        let owner = Owner::parse(&text).unwrap();
        assert_eq!(owner.pid, std::process::id());
        // Re-entrant within the process; the file stays until the last holder lets go.
        let b = RunLock::acquire(&dir).unwrap();
        drop(a);
        assert!(lock.is_file());
        drop(b);
        assert!(!lock.exists());
        // No temporary files are left.
        let left: Vec<_> = fs::read_dir(t.path()).unwrap().flatten().collect();
        assert!(left.is_empty(), "{left:?}");
    }

    #[test]
    fn a_live_lock_of_another_process_is_refused_and_a_dead_one_taken_over() {
        let t = TempDir::new("lock_other");
        let dir = t.path().join("run");
        let lock = lock_path(&dir);
        if !Path::new("/proc/1/stat").exists() {
            return;
        }
        // Process 1 (init) runs as long as the system does.
        let init = Owner {
            pid: 1,
            start: start_time(1).unwrap(),
        };
        fs::write(&lock, init.text()).unwrap();
        let e = RunLock::acquire(&dir).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("out_dir") && m.contains("pid 1") && m.contains("run.lock"),
            "{m}"
        );
        assert_eq!(fs::read_to_string(&lock).unwrap(), init.text());
        // The same pid with another start time: the pid was reused, the lock is stale.
        fs::write(
            &lock,
            Owner {
                pid: 1,
                start: init.start + 1,
            }
            .text(),
        )
        .unwrap();
        let l = RunLock::acquire(&dir).unwrap();
        assert_eq!(
            Owner::parse(&fs::read_to_string(&lock).unwrap())
                .unwrap()
                .pid,
            std::process::id()
        );
        drop(l);
        // A process that does not exist (above Linux's largest pid), or garbage: stale.
        for text in [
            Owner {
                pid: 4_294_967,
                start: 5,
            }
            .text(),
            "garbage".to_string(),
            String::new(),
        ] {
            fs::write(&lock, &text).unwrap();
            drop(RunLock::acquire(&dir).unwrap());
            assert!(!lock.exists());
        }
        let left: Vec<_> = fs::read_dir(t.path()).unwrap().flatten().collect();
        assert!(left.is_empty(), "{left:?}");
    }

    #[test]
    fn an_unwritable_place_is_an_io_error_naming_it() {
        let t = TempDir::new("lock_io");
        let file = t.path().join("plain");
        fs::write(&file, b"").unwrap();
        let e = RunLock::acquire(&file.join("run")).unwrap_err();
        assert!(matches!(e, GtmError::Io { .. }), "{e:?}");
        assert!(e.to_string().contains("plain"), "{e}");
    }
}
