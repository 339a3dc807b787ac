//! Faults from outside the `gtm` process, on a tiny UCS (a 3 x 6 mm cylinder of about 300
//! particles, 5,000 steps, a checkpoint at every 1,000 steps):
//!
//! * SIGKILL at chosen moments (paused there by the fault points of `gtm_io::fault`: while a
//!   checkpoint is written, before and between the two renames that put the run directory in
//!   place) and at random moments; `--resume` then gives the files of an uninterrupted run byte
//!   for byte (`summary.json` apart from its `run_time_s`), and nothing is left beside the run
//!   directory (staging directories, the lock, the checkpoint, temporary files);
//! * a second process on the same `--out` is refused while the first runs (`gtm ucs` and
//!   `gtm run`), and the lock of a killed process is taken over;
//! * an unwritable output place (a path under a regular file) and a write that fails half-way
//!   (a file-size limit, `ulimit -f`, as a full disk would) give a clear error and leave the
//!   previous run directory as it was.
//!
//! The CI test runs five kill trials; the ignored `sigkill_trials_long` runs
//! `GTM_KILL_TRIALS` (default 16) and, as root where it can, the full disk on a 128 KiB tmpfs
//! and an immutable parent directory (`chattr +i`):
//!
//! ```text
//! cargo test --release -p gtm-cli --test faults -- --ignored --nocapture
//! ```

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

fn gtm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gtm"))
}

fn temp_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let p = std::env::temp_dir().join(format!("gtm-faults-{tag}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&p).unwrap();
    p
}

/// The Lac du Bonnet rock with `R_min` 0.2 mm and grain seeds of 1–1.5 mm.
fn tiny_rock(dir: &Path) -> PathBuf {
    let text: String = gtm_texture::rock::LAC_DU_BONNET_RON
        .lines()
        .map(|l| {
            let t = l.trim_start();
            let indent = &l[..l.len() - t.len()];
            if t.starts_with("seed_diameter_min_mm:") {
                format!("{indent}seed_diameter_min_mm: 1.0,")
            } else if t.starts_with("seed_diameter_max_mm:") {
                format!("{indent}seed_diameter_max_mm: 1.5,")
            } else if t.starts_with("radius_min_mm:") {
                format!("{indent}radius_min_mm: 0.2,")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let p = dir.join("tiny_rock.ron");
    std::fs::write(&p, text).unwrap();
    p
}

/// A tiny UCS set-up: a rock file, a cache holding the specimen, a reference run.
struct Lab {
    root: PathBuf,
    rock: PathBuf,
    cache: PathBuf,
    reference: BTreeMap<String, Vec<u8>>,
}

impl Lab {
    fn new(tag: &str) -> Lab {
        let root = temp_dir(tag);
        let rock = tiny_rock(&root);
        let cache = root.join("cache");
        let mut lab = Lab {
            root,
            rock,
            cache,
            reference: BTreeMap::new(),
        };
        let o = lab.ucs(&lab.root.join("reference"), &[]).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        lab.reference = files(&lab.root.join("reference"));
        assert!(lab.reference.contains_key("history.csv") && lab.reference.len() > 8);
        lab
    }

    /// `gtm ucs` on the tiny cylinder into `out`, checkpoints at every 1,000 steps.
    fn ucs(&self, out: &Path, extra: &[&str]) -> Command {
        let mut c = gtm();
        c.args(["ucs", "--rock"])
            .arg(&self.rock)
            .args(["--diameter-mm", "3", "--height-mm", "6", "--seed", "2"])
            .args(["--threads", "1", "--max-steps", "5000"])
            .args(["--platen-speed-m-s", "0.05", "--crack-frames", "3"])
            .args(["--cache"])
            .arg(&self.cache)
            .arg("--out")
            .arg(out)
            .args(extra)
            .env_remove("GTM_FAULT");
        if !extra.contains(&"--checkpoint-interval-s") {
            c.args(["--checkpoint-interval-s", "0.000001"]);
        }
        c
    }
}

/// The files of a run directory, `summary.json` without its `run_time_s` line.
fn files(dir: &Path) -> BTreeMap<String, Vec<u8>> {
    let mut m = BTreeMap::new();
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let name = e.file_name().to_string_lossy().to_string();
        let mut bytes = std::fs::read(e.path()).unwrap();
        if name == "summary.json" {
            let text = String::from_utf8(bytes).unwrap();
            bytes = text
                .lines()
                .filter(|l| !l.trim_start().starts_with("\"run_time_s\""))
                .collect::<Vec<_>>()
                .join("\n")
                .into_bytes();
        }
        m.insert(name, bytes);
    }
    m
}

/// What lies beside the run directory `dir` in its parent, other than `dir` itself.
fn beside(dir: &Path) -> Vec<String> {
    let name = dir.file_name().unwrap().to_string_lossy().to_string();
    std::fs::read_dir(dir.parent().unwrap())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|f| *f != name && f.contains(&name))
        .collect()
}

/// Spawn `cmd` with stderr read line by line; the receiver gets every line.
fn spawn(mut cmd: Command) -> (Child, mpsc::Receiver<String>) {
    let mut child = cmd
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let err = child.stderr.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(err).lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    (child, rx)
}

/// Wait (at most two minutes) until the child reports that it paused at its fault point.
fn wait_paused(child: &mut Child, rx: &mpsc::Receiver<String>, what: &str) {
    let mut seen = Vec::new();
    loop {
        match rx.recv_timeout(Duration::from_secs(120)) {
            Ok(l) if l.starts_with("GTM_FAULT_PAUSED") => return,
            Ok(l) => seen.push(l),
            Err(_) => {
                let status = child.try_wait().unwrap();
                panic!("{what}: never paused (status {status:?}); stderr: {seen:?}")
            }
        }
    }
}

/// How a trial stops the run.
#[derive(Debug, Clone)]
enum Kill {
    /// SIGKILL while paused at `GTM_FAULT`.
    At(String),
    /// SIGKILL after this many milliseconds.
    After(u64),
}

/// One trial: (optionally a previous run in the directory,) a run killed as `kill` says, then
/// `--resume`: the reference files byte for byte, nothing left beside.
fn trial(lab: &Lab, k: usize, kill: &Kill, previous: bool) -> String {
    let out = lab.root.join(format!("trial{k}"));
    if previous {
        let o = lab.ucs(&out, &[]).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let mut cmd = lab.ucs(&out, &[]);
    if let Kill::At(fault) = kill {
        cmd.env("GTM_FAULT", fault);
    }
    let (mut child, rx) = spawn(cmd);
    match kill {
        Kill::At(fault) => wait_paused(&mut child, &rx, fault),
        Kill::After(ms) => std::thread::sleep(Duration::from_millis(*ms)),
    }
    let finished_first = child.try_wait().unwrap().is_some();
    child.kill().unwrap();
    child.wait().unwrap();
    let left = beside(&out);
    let o = lab.ucs(&out, &["--resume"]).output().unwrap();
    assert!(
        o.status.success(),
        "trial {k} {kill:?}: the resume failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let got = files(&out);
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        lab.reference.keys().collect::<Vec<_>>(),
        "trial {k} {kill:?}: other files"
    );
    for (name, bytes) in &lab.reference {
        assert!(
            got[name] == *bytes,
            "trial {k} {kill:?}: {name} differs from the uninterrupted run"
        );
    }
    assert!(
        beside(&out).is_empty(),
        "trial {k} {kill:?}: left beside the run directory: {:?}",
        beside(&out)
    );
    let _ = std::fs::remove_dir_all(&out);
    format!(
        "trial {k:>2}: {kill:?}{}{} -> left at the kill {left:?}; resumed, identical",
        if previous {
            ", over a previous run"
        } else {
            ""
        },
        if finished_first {
            " (had finished)"
        } else {
            ""
        }
    )
}

fn trials(n: usize) -> Vec<String> {
    let lab = Lab::new("kill");
    // The moments: a checkpoint write (its 1st to 4th), before and between the renames of the
    // run directory (over a previous run), then random moments over the run (deterministic).
    let mut plan: Vec<(Kill, bool)> = vec![
        (
            Kill::At("atomic-before-rename@checkpoint.bin#2".into()),
            false,
        ),
        (Kill::At("stage-between-renames".into()), true),
        (Kill::At("stage-before-commit".into()), false),
        (
            Kill::At("atomic-before-rename@checkpoint.bin#4".into()),
            true,
        ),
    ];
    let started = std::time::Instant::now();
    let o = lab.ucs(&lab.root.join("timed"), &[]).output().unwrap();
    assert!(o.status.success());
    let run_ms = started.elapsed().as_millis() as u64;
    let mut rng: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut k = 1;
    while plan.len() < n {
        match k % 4 {
            1 => plan.push((
                Kill::At(format!(
                    "atomic-before-rename@checkpoint.bin#{}",
                    1 + (k / 4) % 4
                )),
                k % 3 == 0,
            )),
            2 => plan.push((Kill::At("atomic-before-rename@summary.json".into()), false)),
            _ => {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                plan.push((Kill::After(50 + rng % run_ms.max(100)), k % 2 == 0));
            }
        }
        k += 1;
    }
    plan.truncate(n);
    let log: Vec<String> = plan
        .iter()
        .enumerate()
        .map(|(k, (kill, previous))| trial(&lab, k, kill, *previous))
        .collect();
    for l in &log {
        eprintln!("{l}");
    }
    let _ = std::fs::remove_dir_all(&lab.root);
    log
}

#[test]
fn sigkill_at_chosen_and_random_moments_resumes_to_identical_files() {
    assert_eq!(trials(5).len(), 5);
}

#[test]
#[ignore = "long: GTM_KILL_TRIALS (default 16) SIGKILL trials, a minute or more"]
fn sigkill_trials_long() {
    let n = std::env::var("GTM_KILL_TRIALS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(16);
    assert_eq!(trials(n).len(), n);
    root_only_disk_faults();
}

#[test]
fn a_second_process_on_the_same_out_is_refused_and_a_dead_ones_lock_taken_over() {
    let lab = Lab::new("lock");
    let out = lab.root.join("busy");
    let mut first = lab.ucs(&out, &[]);
    first.env("GTM_FAULT", "run-locked");
    let (mut child, rx) = spawn(first);
    wait_paused(&mut child, &rx, "run-locked");
    let o = lab.ucs(&out, &[]).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--out")
            && err.contains("in use by another gtm process")
            && err.contains(&format!("pid {}", child.id()))
            && err.contains("busy.lock"),
        "{err}"
    );
    // `gtm run` on a scene, into the same directory, is refused too.
    let scene = lab.root.join("s.ron");
    std::fs::write(&scene, SCENE).unwrap();
    let o = gtm()
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("in use by another gtm process"), "{err}");
    // Killed, it leaves its lock; the next run takes it over and completes.
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(out.with_file_name("busy.lock").is_file());
    let o = lab.ucs(&out, &[]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(files(&out), lab.reference);
    assert!(beside(&out).is_empty(), "{:?}", beside(&out));

    // The same for `gtm run`: refused while one runs, then the stale lock is taken over.
    let run_out = lab.root.join("scene_run");
    let mut first = gtm();
    first
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&run_out)
        .env("GTM_FAULT", "run-locked");
    let (mut child, rx) = spawn(first);
    wait_paused(&mut child, &rx, "run-locked (gtm run)");
    let o = gtm()
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&run_out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains(&format!("pid {}", child.id())) && err.contains("scene_run.lock"),
        "{err}"
    );
    child.kill().unwrap();
    child.wait().unwrap();
    let o = gtm()
        .arg("run")
        .arg(&scene)
        .arg("--out")
        .arg(&run_out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!run_out.with_file_name("scene_run.lock").exists());
    let _ = std::fs::remove_dir_all(&lab.root);
}

const SCENE: &str = r#"Scene(
    name: "cli",
    seed: 3,
    materials: [(name: "m", density_kg_m3: 2650.0, effective_modulus_pa: 1.0e8, stiffness_ratio: 1.5, friction: 0.3)],
    particles: Generate(region: Box(min_m: (0, 0, 0), max_m: (0.004, 0.004, 0.004)),
        count: 30, radius_min_m: 2.5e-4, radius_max_m: 4.0e-4, initial_solid_fraction: 0.3),
    box_walls: BoxWalls(min_m: (0, 0, 0), max_m: (0.004, 0.004, 0.004), effective_modulus_pa: 1.0e8,
        stiffness_ratio: 1.5, friction: 0.0,
        motion: Servo(target_stress_pa: 1.0e4, relaxation: 0.5, max_speed_m_s: 0.5)),
    run: (steps: 50, settings: (local_damping: 0.7), history_interval_steps: 10),
)
"#;

#[test]
fn an_unwritable_output_gives_a_clear_error_and_keeps_the_previous_run() {
    let lab = Lab::new("unwritable");
    // A path under a regular file (chmod does not stop root; this stops everyone).
    let plain = lab.root.join("plain");
    std::fs::write(&plain, b"not a directory").unwrap();
    let o = lab.ucs(&plain.join("run"), &[]).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("error: ") && err.contains("plain"), "{err}");
    assert_eq!(std::fs::read(&plain).unwrap(), b"not a directory");

    // A previous run, then a run whose writes fail half-way: a file-size limit of 64 KiB (as a
    // full disk would; the limit stops root too), with SIGXFSZ ignored so that the write
    // returns an error.
    let out = lab.root.join("keep");
    std::fs::create_dir_all(&out).unwrap();
    for (name, bytes) in &lab.reference {
        std::fs::write(out.join(name), bytes).unwrap();
    }
    let before = files(&out);
    let cmd = lab.ucs(&out, &["--checkpoint-interval-s", "0"]);
    let mut line = format!(
        "trap '' XFSZ; ulimit -f 64; exec '{}'",
        env!("CARGO_BIN_EXE_gtm")
    );
    for a in cmd.get_args() {
        line.push_str(&format!(" '{}'", a.to_string_lossy()));
    }
    let o = Command::new("sh").arg("-c").arg(&line).output().unwrap();
    assert!(!o.status.success(), "the limited run succeeded");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("error: ") && err.contains("too large") && err.contains("keep"),
        "{err}"
    );
    assert_eq!(files(&out), before, "the previous run directory changed");
    assert!(beside(&out).is_empty(), "{:?}", beside(&out));
    let _ = std::fs::remove_dir_all(&lab.root);
}

/// As root, where the system allows it: a full disk (a 128 KiB tmpfs) and an immutable parent
/// directory (`chattr +i`); each gives a clear error and keeps the previous run. Prints what
/// it could not try.
fn root_only_disk_faults() {
    let lab = Lab::new("disk");
    let mnt = lab.root.join("small_disk");
    std::fs::create_dir_all(&mnt).unwrap();
    let mounted = Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=128k", "tmpfs"])
        .arg(&mnt)
        .status()
        .is_ok_and(|s| s.success());
    if mounted {
        let out = mnt.join("run");
        std::fs::create_dir_all(&out).unwrap();
        std::fs::write(out.join("run.ron"), b"previous").unwrap();
        let o = lab.ucs(&out, &[]).output().unwrap();
        let kept = std::fs::read(out.join("run.ron")).ok();
        let left = beside(&out);
        let _ = Command::new("umount").arg(&mnt).status();
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert!(!o.status.success(), "a run on a 128 KiB disk succeeded");
        assert_eq!(
            kept.as_deref(),
            Some(&b"previous"[..]),
            "the previous run is lost"
        );
        assert!(left.is_empty(), "left on the full disk: {left:?}");
        assert!(
            err.contains("No space left") && err.contains("small_disk"),
            "{err}"
        );
        eprintln!("full disk (128 KiB tmpfs): {}", err.trim());
    } else {
        eprintln!("full disk: not tried (cannot mount a tmpfs here)");
    }
    let parent = lab.root.join("frozen");
    let out = parent.join("run");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("run.ron"), b"previous").unwrap();
    let frozen = Command::new("chattr")
        .arg("+i")
        .arg(&parent)
        .status()
        .is_ok_and(|s| s.success());
    if frozen {
        let o = lab.ucs(&out, &[]).output().unwrap();
        let _ = Command::new("chattr").arg("-i").arg(&parent).status();
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!o.status.success() && err.contains("frozen"), "{err}");
        assert_eq!(std::fs::read(out.join("run.ron")).unwrap(), b"previous");
        eprintln!("immutable parent: {}", err.trim());
    } else {
        eprintln!("immutable parent: not tried (chattr +i not available)");
    }
    let _ = std::fs::remove_dir_all(&lab.root);
}
