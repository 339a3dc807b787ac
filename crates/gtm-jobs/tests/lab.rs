//! Lab jobs end to end on tiny generated specimens (a 3 x 6 mm cylinder and a 4 x 2 mm disc of
//! a few hundred particles, with the Lac du Bonnet rock's radius and grain seeds scaled down so
//! that the grains fit): the run directory holds every file, the files parse, `cracks.csv` has
//! one row per break of `summary.json`, the categories add up, and the specimen cache hands
//! back the same specimen. Seconds each.

use std::path::{Path, PathBuf};

use gtm_io::read_csv_table;
use gtm_jobs::lab::{
    checkpoint_path, class_names, run_brazilian_job, run_specimen_job, run_test_in_dir,
    run_triaxial_job, run_ucs_job, specimen_cached, triaxial_dir_name, CacheOutcome, Checkpointing,
    LabJob, LabProgress, Protocol, RunRecord, CRACKS_CSV_HEADER, HISTORY_CRACK_COLUMNS,
};
use gtm_lab::{BrazilianSettings, ReportOptions, TestReport, TriaxialSettings, UniaxialSettings};
use gtm_texture::{SpecimenSpec, Vessel};

mod support;
use support::{fast_tension, fast_ucs, temp_dir, tiny_cylinder, tiny_rock};

fn read_json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// Every file of a test run exists and parses; the crack files agree with the summary.
fn check_run_dir(dir: &Path, report: &TestReport) {
    for f in [
        "summary.json",
        "history.csv",
        "cracks.csv",
        "cracks.pvd",
        "cracks_0000.vtu",
        "particles.pvd",
        "particles_initial.vtu",
        "particles_final.vtu",
        "stress_strain.png",
        "cracks.png",
        "run.ron",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing in {}", dir.display());
    }
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert_eq!(text, serde_json::to_string_pretty(report).unwrap() + "\n");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let back: TestReport = serde_json::from_value(v.clone()).unwrap();
    assert_eq!(back.cracks, report.cracks);
    for k in [
        "peak_stress_mpa",
        "young_modulus_gpa",
        "poisson_ratio",
        "crack_initiation_stress_mpa",
        "crack_initiation_method",
        "crack_damage_stress_mpa",
        "tensile_strength_mpa",
        "particles",
        "contacts",
        "steps",
        "run_time_s",
        "quasi_static_ratio_max",
    ] {
        assert!(v.get(k).is_some(), "summary.json lacks {k}");
    }
    // cracks.csv: one row per break, the categories add up.
    let text = std::fs::read_to_string(dir.join("cracks.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some(CRACKS_CSV_HEADER));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    let c = &report.cracks;
    assert_eq!(rows.len() as u64, c.total);
    assert!(c.total > 0, "the test broke nothing");
    let ncol = CRACKS_CSV_HEADER.split(',').count();
    assert!(rows.iter().all(|r| r.len() == ncol));
    let cat = |name: &str| rows.iter().filter(|r| r[12] == name).count() as u64;
    assert_eq!(cat("intra_grain_tensile"), c.intra_grain_tensile);
    assert_eq!(cat("intra_grain_shear"), c.intra_grain_shear);
    assert_eq!(cat("grain_boundary_tensile"), c.grain_boundary_tensile);
    assert_eq!(cat("grain_boundary_shear"), c.grain_boundary_shear);
    assert_eq!(
        c.intra_grain_tensile
            + c.intra_grain_shear
            + c.grain_boundary_tensile
            + c.grain_boundary_shear,
        c.total
    );
    assert_eq!(c.by_class.iter().map(|k| k.total).sum::<u64>(), c.total);
    for r in &rows {
        r[0].parse::<u64>().unwrap();
        for f in &r[1..10] {
            f.parse::<f64>().unwrap();
        }
        assert!(
            r[14].starts_with("intra:") || r[14].starts_with("boundary:"),
            "{}",
            r[14]
        );
    }
    // history.csv: numbers, cumulative crack columns that add up per row.
    let (cols, data) = read_csv_table(&dir.join("history.csv")).unwrap();
    assert_eq!(data.len(), report.samples);
    let at = |name: &str| cols.iter().position(|c| c == name).unwrap();
    let total = at(HISTORY_CRACK_COLUMNS[0]);
    for row in &data {
        let sum: f64 = HISTORY_CRACK_COLUMNS[1..].iter().map(|c| row[at(c)]).sum();
        assert_eq!(sum, row[total]);
    }
    assert!(data.windows(2).all(|w| w[1][total] >= w[0][total]));
    assert!(data.last().unwrap()[total] <= c.total as f64);
    if report.stop_reason == "post_peak" {
        // The test stops right after its last sample: that sample has seen every break.
        assert_eq!(data.last().unwrap()[total], c.total as f64);
    }
    // VTK index and PNG files.
    let pvd = std::fs::read_to_string(dir.join("cracks.pvd")).unwrap();
    assert!(pvd.contains("cracks_0000.vtu"));
    let png = std::fs::read(dir.join("stress_strain.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    // run.ron reads back.
    let rec: RunRecord =
        ron::from_str(&std::fs::read_to_string(dir.join("run.ron")).unwrap()).unwrap();
    assert!(rec.protocol.is_some() && rec.sim_settings.unwrap().record_cracks);
}

#[test]
fn ucs_job_and_tension_write_consistent_run_directories() {
    let root = temp_dir("ucs");
    let cache = root.join("cache");
    let mut job = LabJob::new(
        tiny_rock(),
        "test:tiny",
        tiny_cylinder(3),
        &root.join("ucs"),
    );
    job.cache_dir = Some(cache.clone());
    job.crack_frames = 4;
    let mut events = 0usize;
    let run = run_ucs_job(&job, &fast_ucs(), &mut |_| events += 1).unwrap();
    assert!(events > 10);
    assert!(matches!(run.specimen, CacheOutcome::Stored(_)));
    let r = &run.report;
    assert!(r.particles > 150 && r.particles < 600, "{}", r.particles);
    assert!(r.peak_stress_mpa > 1.0, "{}", r.peak_stress_mpa);
    assert!(r.young_modulus_gpa.unwrap() > 1.0);
    assert_eq!(r.stop_reason, "post_peak");
    check_run_dir(&run.dir, r);
    assert!(run.dir.join("cracks_0003.vtu").is_file());
    eprintln!(
        "tiny UCS: {} particles, peak {:.2} MPa, E {:.2} GPa, nu {:.3}, {} cracks, {} steps, {:.2} s",
        r.particles,
        r.peak_stress_mpa,
        r.young_modulus_gpa.unwrap(),
        r.poisson_ratio.unwrap_or(f64::NAN),
        r.cracks.total,
        r.steps,
        r.run_time_s
    );

    // The cached specimen comes back bit for bit; a second run replaces the directory.
    let (s, c) = specimen_cached(&job.rock, &job.spec, Some(&cache), &mut |_, _| {}).unwrap();
    assert!(matches!(c, CacheOutcome::Hit(_)));
    assert_eq!(s.sim.particles.len(), r.particles);
    let again = run_ucs_job(&job, &fast_ucs(), &mut |_| {}).unwrap();
    assert!(matches!(again.specimen, CacheOutcome::Hit(_)));
    assert_eq!(again.report.peak_stress_mpa, r.peak_stress_mpa);
    assert_eq!(again.report.cracks, r.cracks);

    // Direct tension on the same specimen through the core function.
    let names = class_names(&s.classes);
    let tension = Protocol::DirectTension(fast_tension());
    let rec: RunRecord =
        ron::from_str(&std::fs::read_to_string(run.dir.join("run.ron")).unwrap()).unwrap();
    let dir = root.join("tension");
    let t = run_test_in_dir(
        &s.sim,
        &names,
        &tension,
        "direct tension",
        &rec,
        &ReportOptions::default(),
        3,
        &dir,
        None,
        &mut |_| {},
    )
    .unwrap();
    let ts = t.tensile_strength_mpa.unwrap();
    assert!(ts > 0.1 && ts < r.peak_stress_mpa, "TS {ts} MPa");
    assert!(t.cracks.tensile > t.cracks.shear, "{:?}", t.cracks);
    check_run_dir(&dir, &t);
    eprintln!(
        "tiny tension: TS {ts:.3} MPa, {} cracks, {} steps",
        t.cracks.total, t.steps
    );
    let _ = std::fs::remove_dir_all(&root);
}

type JobFn<'a> =
    &'a dyn Fn(&LabJob, &mut dyn FnMut(LabProgress)) -> gtm_core::Result<gtm_jobs::lab::TestRun>;

/// Run a test job whole; run it again killed half-way (a panic in the progress callback), which
/// must leave its checkpoint (`run_dir(out_dir)` + `.checkpoint.bin`) behind; check that `other`
/// inputs are refused naming `checkpointing.resume`; resume it and check that it went on from the checkpoint
/// (not from the start), gave the uninterrupted `history.csv` and `cracks.csv` byte for byte,
/// removed the checkpoint and cleared away a staging directory of a killed process.
fn kill_and_resume(tag: &str, run_dir: &dyn Fn(&Path) -> PathBuf, run: JobFn, other: JobFn) {
    let root = temp_dir(tag);
    let mut job = LabJob::new(
        tiny_rock(),
        "test:tiny",
        tiny_cylinder(3),
        &root.join("whole"),
    );
    job.cache_dir = Some(root.join("cache"));
    job.crack_frames = 2;
    let whole = run(&job, &mut |_| {}).unwrap();
    assert!(!checkpoint_path(&whole.dir).exists());
    let mut killed = job.clone();
    killed.out_dir = root.join("killed");
    killed.checkpointing = Some(Checkpointing {
        interval_s: 0.0,
        resume: false,
    });
    let half = whole.report.steps / 2;
    let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run(&killed, &mut |e| {
            if let LabProgress::Sample { step, .. } = e {
                assert!(step <= half, "killed at step {step}");
            }
        })
    }));
    assert!(r.is_err(), "the run was to be killed");
    let dir = run_dir(&killed.out_dir);
    let ck = checkpoint_path(&dir);
    assert!(ck.is_file(), "no checkpoint at {}", ck.display());
    assert!(!dir.join("summary.json").exists());
    killed.checkpointing = Some(Checkpointing {
        interval_s: 0.0,
        resume: true,
    });
    let e = other(&killed, &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("`checkpointing.resume`"), "{e}");
    // A staging directory of a killed process (a pid above Linux's largest).
    let name = dir.file_name().unwrap().to_string_lossy().to_string();
    let stale = dir.with_file_name(format!(".{name}.partial-4294967-0"));
    std::fs::create_dir_all(&stale).unwrap();
    let mut first_step = None;
    let resumed = run(&killed, &mut |e| {
        if let LabProgress::Sample { step, .. } = e {
            first_step.get_or_insert(step);
        }
    })
    .unwrap();
    // It went on from the checkpoint (written every 1000 steps), not from the start: the kill
    // came at the first sample after `half` (at most one sample interval, 50 steps, later), and
    // the last checkpoint before it was at most 1000 steps earlier.
    let first_step = first_step.unwrap();
    assert!(
        first_step > half.saturating_sub(1100) && first_step <= half + 50,
        "resumed at step {first_step}, killed after {half}"
    );
    assert!(!ck.exists(), "the checkpoint of a finished test is removed");
    if Path::new("/proc/self").exists() {
        assert!(!stale.exists(), "stale staging directory left");
    }
    assert_eq!(resumed.report.steps, whole.report.steps);
    assert_eq!(resumed.report.peak_stress_mpa, whole.report.peak_stress_mpa);
    assert_eq!(resumed.report.cracks, whole.report.cracks);
    for f in ["history.csv", "cracks.csv"] {
        let a = std::fs::read(whole.dir.join(f)).unwrap();
        let b = std::fs::read(resumed.dir.join(f)).unwrap();
        assert!(a == b, "{f} differs after the resume");
    }
    std::fs::remove_dir_all(&root).ok();
}

#[test]
fn a_killed_ucs_job_resumes_from_its_checkpoint() {
    let slower = UniaxialSettings {
        platen_speed_m_s: 0.04,
        ..fast_ucs()
    };
    kill_and_resume(
        "resume-ucs",
        &|out| out.to_path_buf(),
        &|job, p| run_ucs_job(job, &fast_ucs(), &mut |e| p(e)),
        &|job, p| run_ucs_job(job, &slower, &mut |e| p(e)),
    );
}

#[test]
fn a_killed_triaxial_job_resumes_from_its_checkpoint() {
    let settings = TriaxialSettings {
        platen_speed_m_s: 0.05,
        ramp_steps: 500,
        max_steps: 300_000,
        confinement: gtm_lab::Confinement::Membrane,
        ..Default::default()
    };
    let wall = TriaxialSettings {
        confinement: gtm_lab::Confinement::Wall,
        ..settings
    };
    let first = |job: &LabJob, s: &TriaxialSettings, p: &mut dyn FnMut(LabProgress)| {
        run_triaxial_job(job, s, &[2.0], &mut |e| p(e)).map(|mut v| v.remove(0))
    };
    kill_and_resume(
        "resume-triaxial",
        &|out| out.join(triaxial_dir_name(2.0)),
        &|job, p| first(job, &settings, p),
        &|job, p| first(job, &wall, p),
    );
}

#[test]
fn brazilian_job_loads_a_generated_disc_across_its_axis() {
    let root = temp_dir("braz");
    let spec = SpecimenSpec::new(
        Vessel::Cylinder {
            diameter_m: 4e-3,
            height_m: 2e-3,
        },
        5,
    );
    let job = LabJob::new(tiny_rock(), "test:tiny", spec, &root.join("b"));
    let s = BrazilianSettings {
        platen_speed_m_s: 0.05,
        ramp_steps: 500,
        max_steps: 300_000,
        ..Default::default()
    };
    let run = run_brazilian_job(&job, &s, &mut |_| {}).unwrap();
    let r = &run.report;
    let (d, t) = r.disc_size_mm.unwrap();
    assert!(
        (d - 4.0).abs() < 0.5 && (t - 2.0).abs() < 0.5,
        "{d} x {t} mm"
    );
    assert!(r.tensile_strength_mpa.unwrap() > 0.1);
    check_run_dir(&run.dir, r);
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn specimen_job_writes_its_files_and_refuses_a_foreign_directory() {
    let root = temp_dir("spec");
    let out = root.join("specimen");
    let mut job = LabJob::new(tiny_rock(), "test:tiny", tiny_cylinder(3), &out);
    job.cache_dir = Some(root.join("cache"));
    let run = run_specimen_job(&job, &mut |_| {}).unwrap();
    for f in [
        "specimen_stats.json",
        "specimen.vtu",
        "contacts.vtu",
        "cross_section.png",
        "grain_sizes.png",
        "run.ron",
    ] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let v = read_json(&out.join("specimen_stats.json"));
    assert_eq!(v["particles"], run.stats.particles);
    assert_eq!(
        v["grains"].as_array().map(|g| g.len()),
        Some(run.stats.grains.len())
    );
    assert!(v["minerals"][0]["grain_diameter_mean_m"].as_f64().unwrap() > 0.0);
    assert_eq!(v["flat_joints"], run.bonds.1);
    let vtu = std::fs::read_to_string(out.join("contacts.vtu")).unwrap();
    assert!(vtu.contains(&format!("NumberOfPoints=\"{}\"", run.bonds.0 + run.bonds.1)));
    // A second run loads the cached specimen and replaces the directory.
    let again = run_specimen_job(&job, &mut |_| {}).unwrap();
    assert!(matches!(again.specimen, CacheOutcome::Hit(_)));
    // Another grain shape reuses the cached packing, and gives bit for bit the specimen that
    // generating it from scratch gives.
    let packings = || {
        std::fs::read_dir(root.join("cache"))
            .unwrap()
            .filter(|e| {
                e.as_ref()
                    .unwrap()
                    .file_name()
                    .to_string_lossy()
                    .starts_with("packing-")
            })
            .count()
    };
    assert_eq!(packings(), 1);
    let mut job2 = job.clone();
    job2.spec.aspect_ratio = Some(2.0);
    job2.out_dir = root.join("ar2");
    let (from_cache, outcome) = job2.specimen(&mut |_| {}).unwrap();
    assert!(matches!(outcome, CacheOutcome::Stored(_)));
    assert_eq!(packings(), 1);
    let fresh = gtm_texture::generate(&job2.rock, &job2.spec, &mut |_, _| {}).unwrap();
    assert_eq!(from_cache.sim.particles.pos, fresh.sim.particles.pos);
    assert_eq!(from_cache.sim.particles.grain, fresh.sim.particles.grain);
    assert_eq!(
        from_cache.sim.flat_joints().pairs,
        fresh.sim.flat_joints().pairs
    );
    assert_eq!(from_cache.stats.grains, fresh.stats.grains);
    // A non-empty directory that is not a run directory is refused, naming `out_dir`.
    let foreign = root.join("foreign");
    std::fs::create_dir_all(&foreign).unwrap();
    std::fs::write(foreign.join("notes.txt"), "mine").unwrap();
    job.out_dir = foreign.clone();
    let e = run_specimen_job(&job, &mut |_| {}).unwrap_err().to_string();
    assert!(e.contains("`out_dir`") && e.contains("foreign"), "{e}");
    assert!(foreign.join("notes.txt").is_file());
    let _ = std::fs::remove_dir_all(&root);
}
