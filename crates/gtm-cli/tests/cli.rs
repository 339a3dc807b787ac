//! The `gtm` binary: help text, error output and exit codes, one tiny run.

use std::path::PathBuf;
use std::process::Command;

fn gtm() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gtm"))
}

/// A fresh directory under the system temp dir.
fn temp_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let p = std::env::temp_dir().join(format!("gtm-cli-{tag}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&p).unwrap();
    p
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
fn help_lists_the_jobs() {
    let o = gtm().arg("--help").output().unwrap();
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    for job in [
        "run",
        "check",
        "specimen",
        "ucs",
        "triaxial",
        "tension",
        "brazilian",
        "envelope",
    ] {
        assert!(text.contains(job), "{job}: {text}");
    }
}

#[test]
fn errors_print_as_help_and_exit_non_zero() {
    let d = temp_dir("err");
    let bad = d.join("bad.ron");
    std::fs::write(
        &bad,
        SCENE.replace("radius_min_m: 2.5e-4", "radius_min_m: -2.5e-4"),
    )
    .unwrap();
    let o = gtm()
        .args([
            "run",
            bad.to_str().unwrap(),
            "--out",
            d.join("o").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with("error: ")
            && err.contains("particles.radius_min_m")
            && err.contains("-0.00025"),
        "{err}"
    );
    let typo = d.join("typo.ron");
    std::fs::write(&typo, SCENE.replace("seed: 3,", "seed: 3, sede: 4,")).unwrap();
    let o = gtm()
        .args(["check", typo.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("typo.ron:3:") && err.contains("sede"), "{err}");
    let o = gtm()
        .args(["check", d.join("absent.ron").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("absent.ron"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_tiny_run_succeeds() {
    let d = temp_dir("run");
    let scene = d.join("s.ron");
    std::fs::write(&scene, SCENE).unwrap();
    let out = d.join("out");
    let o = gtm()
        .args([
            "run",
            scene.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--threads",
            "1",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("30 particles"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(v["steps"], 50);
    let o = gtm()
        .args(["check", scene.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success());
    let _ = std::fs::remove_dir_all(&d);
}

/// The Lac du Bonnet rock with `R_min` 0.2 mm and grain seeds of 1–1.5 mm, for tiny specimens.
fn tiny_rock(dir: &std::path::Path) -> PathBuf {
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

#[test]
fn specimen_and_ucs_on_a_tiny_cylinder() {
    let d = temp_dir("specimen");
    let rock = tiny_rock(&d);
    let cache = d.join("cache");
    let args = |cmd: &str, out: &str| {
        vec![
            cmd.to_string(),
            "--rock".into(),
            rock.display().to_string(),
            "--diameter-mm".into(),
            "3".into(),
            "--height-mm".into(),
            "6".into(),
            "--seed".into(),
            "2".into(),
            "--threads".into(),
            "2".into(),
            "--cache".into(),
            cache.display().to_string(),
            "--out".into(),
            d.join(out).display().to_string(),
        ]
    };
    let o = gtm().args(args("specimen", "s")).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("cylinder 3 x 6 mm") && text.contains("particles"),
        "{text}"
    );
    assert!(text.contains("cached in"), "{text}");
    for f in [
        "specimen_stats.json",
        "specimen.vtu",
        "cross_section.png",
        "run.ron",
    ] {
        assert!(d.join("s").join(f).is_file(), "{f}");
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("s/specimen_stats.json")).unwrap())
            .unwrap();
    assert!(v["particles"].as_u64().unwrap() > 100);
    // A short UCS on the cached specimen: it stops at the step budget and says so.
    let mut a = args("ucs", "u");
    a.extend(["--max-steps".into(), "1000".into()]);
    let o = gtm().args(a).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("loaded from") && text.contains("max_steps"),
        "{text}"
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("u/summary.json")).unwrap()).unwrap();
    assert_eq!(v["steps"], 1000);
    assert_eq!(v["test"], "uniaxial");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn lab_errors_name_the_flag_and_value() {
    let d = temp_dir("laberr");
    let out = d.join("o");
    let o = gtm()
        .args(["specimen", "--diameter-mm", "-3", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--diameter-mm") && err.contains("-3"), "{err}");
    assert!(!out.exists());
    let o = gtm()
        .args(["triaxial", "--confining-mpa", "5,-10", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--confining-mpa") && err.contains("-10"),
        "{err}"
    );
    // A disc thinner than the rock's largest grain seeds (6 mm) is refused before any work.
    let o = gtm()
        .args(["brazilian", "--height-mm", "5", "--no-cache", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("'--height-mm'") && err.contains("'5'") && err.contains("6 mm"),
        "{err}"
    );
    assert!(!out.exists());
    let o = gtm()
        .args(["ucs", "--rock"])
        .arg(d.join("absent.ron"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.starts_with("error: ") && err.contains("--rock") && err.contains("absent.ron"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&d);
}
