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
        "case",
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

/// A particle CSV: slightly overlapping spheres (radius 0.25 mm, spacing 0.49 mm) on a cubic
/// lattice, kept where `keep(x, y)` (centres in mm about the z axis), `layers` high.
fn lattice_csv(path: &std::path::Path, layers: i32, keep: impl Fn(f64, f64) -> bool) -> usize {
    let mut text = String::from("# a test lattice\nx,y,z,r\n");
    let mut n = 0;
    for k in 0..layers {
        for i in -4..=4 {
            for j in -4..=4 {
                let (x, y) = (i as f64 * 0.49, j as f64 * 0.49);
                if keep(x, y) {
                    text.push_str(&format!(
                        "{:e},{:e},{:e},2.5e-4\n",
                        x * 1e-3,
                        y * 1e-3,
                        k as f64 * 0.49e-3
                    ));
                    n += 1;
                }
            }
        }
    }
    std::fs::write(path, text).unwrap();
    n
}

#[test]
fn ucs_on_a_particle_csv_states_its_stress_area() {
    let d = temp_dir("particles");
    let csv = d.join("lattice.csv");
    let n = lattice_csv(&csv, 8, |x, y| x * x + y * y <= 1.5 * 1.5);
    let run = |extra: &[&str], out: &str| {
        gtm()
            .args(["ucs", "--particles"])
            .arg(&csv)
            .args([
                "--mineral",
                "Qz",
                "--max-steps",
                "200",
                "--sample-interval",
                "20",
            ])
            .args(["--threads", "2", "--checkpoint-interval-s", "0", "--out"])
            .arg(d.join(out))
            .args(extra)
            .output()
            .unwrap()
    };
    // The default: the automatic area pi max(rho + r)^2, stated in the summary.
    let o = run(&[], "auto");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("lattice.csv bonded as quartz") && text.contains("stress area"),
        "{text}"
    );
    assert!(text.contains("auto: pi (R0 (1 - e_l))^2"), "{text}");
    let summary = |out: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join(out).join("summary.json")).unwrap())
            .unwrap()
    };
    let v = summary("auto");
    assert_eq!(v["test"], "uniaxial");
    assert_eq!(v["steps"], 200);
    assert_eq!(v["particles"].as_u64().unwrap() as usize, n);
    assert!(v["contacts"].as_u64().unwrap() > n as u64, "{v}");
    // R0 = max(rho + r): the lattice's outer centres lie at 1.47 mm (0.49 x 3, on the axes).
    let auto = v["stress_area_mm2"].as_f64().unwrap();
    let r0 = 1.47 + 0.25;
    assert!(
        (auto - std::f64::consts::PI * r0 * r0).abs() < 1e-6,
        "{auto}"
    );
    let ron = std::fs::read_to_string(d.join("auto/run.ron")).unwrap();
    assert!(
        ron.contains("lattice.csv") && ron.contains("particles:"),
        "{ron}"
    );
    // The nominal area of a 3 mm cylinder, and a fixed one.
    let o = run(
        &["--stress-area", "nominal", "--diameter-mm", "3"],
        "nominal",
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v = summary("nominal");
    let nominal = v["stress_area_mm2"].as_f64().unwrap();
    assert!(
        (nominal - std::f64::consts::PI * 2.25).abs() < 1e-9,
        "{nominal}"
    );
    assert!(v["stress_area"].as_str().unwrap().starts_with("nominal"));
    // Same forces, smaller area: the stresses scale by the ratio of the areas.
    let peak = |v: &serde_json::Value| v["peak_stress_mpa"].as_f64().unwrap();
    let ratio = peak(&v) / peak(&summary("auto"));
    assert!((ratio - auto / nominal).abs() < 1e-9 * ratio, "{ratio}");
    let o = run(&["--stress-area", "7.5"], "fixed");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let fixed = summary("fixed")["stress_area_mm2"].as_f64().unwrap();
    assert!((fixed - 7.5).abs() < 1e-12, "{fixed}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_particle_files_and_areas_are_errors_naming_the_place() {
    let d = temp_dir("badparticles");
    let out = d.join("o");
    let ucs = |csv: &std::path::Path, extra: &[&str]| {
        let o = gtm()
            .args(["ucs", "--particles"])
            .arg(csv)
            .args(["--max-steps", "10", "--out"])
            .arg(&out)
            .args(extra)
            .output()
            .unwrap();
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).to_string()
    };
    // Coincident particles: the error names the file and both lines.
    let csv = d.join("twice.csv");
    std::fs::write(
        &csv,
        "x,y,z,r\n0,0,0,2.5e-4\n4.9e-4,0,0,2.5e-4\n# again\n0,0,0,2.5e-4\n",
    )
    .unwrap();
    let err = ucs(&csv, &["--mineral", "Qz"]);
    assert!(
        err.contains("twice.csv:5:") && err.contains("line 2") && err.contains("coincide"),
        "{err}"
    );
    // A box of particles has no automatic (cylindrical) area.
    let csv = d.join("box.csv");
    lattice_csv(&csv, 6, |_, _| true);
    let err = ucs(&csv, &["--mineral", "Qz"]);
    assert!(
        err.contains("--stress-area") && err.contains("cannot be determined"),
        "{err}"
    );
    // Nominal needs the nominal diameter of a particle file.
    let err = ucs(&csv, &["--mineral", "Qz", "--stress-area", "nominal"]);
    assert!(
        err.contains("--stress-area") && err.contains("--diameter-mm"),
        "{err}"
    );
    // A rock of several minerals needs --mineral; an unknown one is named.
    let err = ucs(&csv, &[]);
    assert!(err.contains("--mineral") && err.contains("Kfs"), "{err}");
    let err = ucs(&csv, &["--mineral", "olivine"]);
    assert!(
        err.contains("--mineral") && err.contains("olivine"),
        "{err}"
    );
    // Flags of generated specimens do not go with a particle file.
    let err = ucs(&csv, &["--mineral", "Qz", "--seed", "3"]);
    assert!(err.contains("--seed"), "{err}");
    let err = ucs(&csv, &["--mineral", "Qz", "--stress-area", "-2"]);
    assert!(err.contains("--stress-area") && err.contains("-2"), "{err}");
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&d);
}

/// `gtm case run`: a job file of another version or a malformed one is refused naming the file
/// and the field; a case that fails is recorded in its run file beside the job file and the
/// command exits non-zero.
#[test]
fn case_run_checks_the_job_file_and_records_a_failure() {
    use gtm_studies::batch::{self, JobCase, JobFile, StudySpec};
    use gtm_studies::executor::Study;
    use gtm_studies::sweep::{SweepKind, SweepOptions};
    let d = temp_dir("case");
    let spec = StudySpec::Sweep(Box::new(SweepOptions::new(
        SweepKind::Confining,
        1,
        gtm_studies::cases::SpecimenSize::Tiny,
        vec![],
    )));
    let study = Study {
        verbose: false,
        ..Study::new(spec.study_name(), spec.version(), &d.join("results"))
    };
    let jobs = d.join("jobs");
    batch::emit(&study, &spec, &jobs).unwrap();
    let name = std::fs::read_to_string(jobs.join(batch::JOB_LIST))
        .unwrap()
        .lines()
        .next()
        .unwrap()
        .to_string();
    let path = jobs.join(&name);
    let good = std::fs::read_to_string(&path).unwrap();
    let run = |p: &std::path::Path| {
        let o = gtm()
            .args(["case", "run"])
            .arg(p)
            .arg("--no-cache")
            .output()
            .unwrap();
        assert!(!o.status.success());
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    std::fs::write(
        &path,
        good.replace("\n    version: 1,", "\n    version: 9,"),
    )
    .unwrap();
    let e = run(&path);
    assert!(
        e.contains(&path.display().to_string()) && e.contains("`version` is 9"),
        "{e}"
    );
    std::fs::write(&path, good.replace("\n    label:", "\n    lable:")).unwrap();
    let e = run(&path);
    assert!(
        e.contains(&name) && e.contains("missing field named `label`"),
        "{e}"
    );
    // A case whose rock is invalid fails at once; its failure is its run file.
    let mut job: JobFile = ron::from_str(&good).unwrap();
    let JobCase::Sweep(c) = &mut job.case else {
        panic!("a sweep case expected")
    };
    c.lab.specimen.rock.packing.radius_min = -1.0;
    job.key = job
        .case
        .key(&Study::new(job.study.clone(), job.version, &d))
        .unwrap();
    let bad = jobs.join(format!("{}.ron", job.key));
    std::fs::write(&bad, ron::to_string(&job).unwrap()).unwrap();
    let e = run(&bad);
    assert!(
        e.contains("the case failed") && e.contains("radius_min"),
        "{e}"
    );
    let record = std::fs::read_to_string(jobs.join(format!("{}.json", job.key))).unwrap();
    assert!(
        record.contains("\"Failed\"") && record.contains("radius_min"),
        "{record}"
    );
}
