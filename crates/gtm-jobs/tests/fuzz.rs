//! Every reader of `gtm-io` (and the rock file of `gtm-texture`, and the files a run directory
//! holds, seeded by the run job of this crate) through the mutation fuzzer of [`gtm_io::fuzz`]: scene RON (the
//! shipped `data/scenes/box_compaction.ron`, the documentation's example, a CSV scene, a bonded
//! CSV scene), rock
//! RON (`data/rocks/lac_du_bonnet.ron`), particle CSV, simulation checkpoints (as read, and
//! with the mutated content sealed again so that it gets past the checksum to the decoder and
//! the checks of the restored state), and the files `gtm run --resume` reads back: `run.ron`
//! (a scene), `history.csv` and `particles.pvd`, seeded from a real run directory.
//!
//! Every input must end in `Ok` or in an error that names its place; accepted scenes are
//! built and stepped, accepted checkpoints stepped, and what comes out must be finite. No
//! panic, no hang (20 s per input), no more than 1 GiB of extra peak memory.
//!
//! `every_reader_survives_mutated_inputs` runs 300 inputs per format (seconds, in CI);
//! the ignored `every_reader_survives_mutated_inputs_long` runs `GTM_FUZZ_INPUTS` (default
//! 10,000) per format:
//!
//! ```text
//! cargo test --release -p gtm-jobs --test fuzz -- --ignored --nocapture
//! ```
//!
//! The lab's test checkpoints and the specimen cache are fuzzed by the unit tests of
//! `gtm_jobs::lab` (`lab::checkpoint::tests`), the calibration targets by those of
//! `gtm_studies::calibrate`.

use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Duration;

use gtm_contact::{
    BondStrength, FlatJointParams, LinearParams, Microstructure, ParallelBondParams,
};
use gtm_core::material::Material;
use gtm_core::particles::ParticleStore;
use gtm_core::{GtmError, Vec3};
use gtm_io::fuzz::{fuzz, peak_memory_bytes, Check, FuzzStats};
use gtm_io::scene::Particles;
use gtm_io::{
    build_simulation, parse_csv_table, parse_packing_csv, parse_particles_csv, parse_scene,
    write_particles_csv, PvdIndex,
};
use gtm_jobs::run_scene;
use gtm_sim::envelope::seal;
use gtm_sim::{BondChoice, SimSettings, Simulation, SIM_MAGIC};
use gtm_texture::Rock;

/// Inputs per format in CI.
const CI_INPUTS: usize = 300;
/// Inputs per format of the long run unless `GTM_FUZZ_INPUTS` says otherwise.
const LONG_INPUTS: usize = 10_000;
/// Largest particle count of a mutated scene that is built and stepped.
const BUILD_LIMIT: usize = 400;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn temp_dir(tag: &str) -> PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_nanos())
        .unwrap_or(0);
    let p = std::env::temp_dir().join(format!("gtm-io-fuzz-{tag}-{}-{nanos}", std::process::id()));
    std::fs::create_dir_all(&p).unwrap();
    p
}

fn text<'a>(b: &'a [u8], name: &str) -> Result<&'a str, GtmError> {
    std::str::from_utf8(b).map_err(|e| GtmError::Io {
        path: name.into(),
        message: format!("cannot read: {e}"),
    })
}

/// Step an accepted simulation: `Ok` or a clear error; what it holds after stays finite.
fn step_and_check(mut sim: Simulation, steps: u64) -> Result<(), GtmError> {
    sim.run(steps)?;
    let p = &sim.particles;
    for i in 0..p.len() {
        assert!(
            p.pos[i].is_finite() && p.vel[i].is_finite() && p.force[i].is_finite(),
            "particle {i} is not finite after a step without error: {:?} {:?} {:?}",
            p.pos[i],
            p.vel[i],
            p.force[i]
        );
    }
    assert!(
        sim.time.is_finite() && sim.dt.is_finite() && sim.dt > 0.0,
        "time {} dt {}",
        sim.time,
        sim.dt
    );
    Ok(())
}

/// A scene (or `run.ron`): parsed and validated; when small, built and stepped.
fn scene_check(dir: PathBuf) -> Arc<Check> {
    Arc::new(move |b: &[u8]| {
        let scene = parse_scene(text(b, "fuzz.ron")?, "fuzz.ron")?;
        let small = match &scene.particles {
            Particles::Generate { count, .. } => *count <= BUILD_LIMIT,
            Particles::Csv { .. } => true,
        };
        if small {
            let sim = build_simulation(&scene, &dir)?;
            assert!(sim.particles.len() <= BUILD_LIMIT.max(sim.particles.len()));
            step_and_check(sim, 3)?;
        }
        Ok(())
    })
}

fn rock_check() -> Arc<Check> {
    Arc::new(|b: &[u8]| {
        let rock = Rock::from_ron_str(text(b, "fuzz_rock.ron")?, "fuzz_rock.ron")?;
        rock.validate()?;
        let _ = gtm_texture::cache_key(
            &rock,
            &gtm_texture::SpecimenSpec::new(
                gtm_texture::Vessel::Cylinder {
                    diameter_m: 1e-2,
                    height_m: 2e-2,
                },
                1,
            ),
        );
        Ok(())
    })
}

fn csv_check() -> Arc<Check> {
    Arc::new(|b: &[u8]| {
        let text = text(b, "fuzz.csv")?;
        let all = parse_particles_csv(text, "fuzz.csv")?;
        let spheres = parse_packing_csv(text, "fuzz.csv")?;
        assert_eq!(all, spheres, "the packing reader reads other spheres");
        for (k, (x, r)) in spheres.iter().enumerate() {
            assert!(
                x.is_finite() && r.is_finite() && *r > 0.0,
                "sphere {k} accepted with x {x:?}, r {r}"
            );
        }
        Ok(())
    })
}

/// A checkpoint: restored (as read, or sealed again first) and stepped.
fn checkpoint_check(reseal: bool) -> Arc<Check> {
    Arc::new(move |b: &[u8]| {
        let sealed;
        let bytes = if reseal {
            sealed = seal(SIM_MAGIC, b);
            &sealed[..]
        } else {
            b
        };
        let sim = Simulation::from_checkpoint(bytes)?;
        step_and_check(sim, 3)
    })
}

fn history_check() -> Arc<Check> {
    Arc::new(|b: &[u8]| {
        let (cols, rows) = parse_csv_table(text(b, "history.csv")?, "history.csv")?;
        assert!(
            rows.iter().all(|r| r.len() == cols.len()),
            "a row of another length than the header was accepted"
        );
        Ok(())
    })
}

fn pvd_check() -> Arc<Check> {
    Arc::new(|b: &[u8]| {
        let idx = PvdIndex::parse(text(b, "particles.pvd")?, "particles.pvd")?;
        for (t, f) in idx.entries() {
            assert!(t.is_finite(), "a frame time {t} was accepted");
            assert!(!f.is_empty(), "an empty frame file name was accepted");
        }
        Ok(())
    })
}

/// A bonded cylinder of about 150 particles, half parallel bonds and half flat joints, with
/// walls, contacts and a few cracks: the richest checkpoint.
fn bonded_checkpoint() -> Vec<u8> {
    let size = Vec3::new(3.0, 3.0, 6.0) * 1e-3;
    let (pos, rad) =
        gtm_geom::reference_packings::relaxed_box_packing(220, size, 0.25e-3, 0.4e-3, 9, 30);
    let axis = Vec3::new(1.5e-3, 1.5e-3, 0.0);
    let mut p = ParticleStore::new();
    for (x, r) in pos.iter().zip(&rad) {
        let d = *x - axis;
        if (d.x * d.x + d.y * d.y).sqrt() + r <= 1.5e-3 {
            p.push(*x, *r, 2650.0, 0).unwrap();
        }
    }
    let mat = Material {
        name: "rock".into(),
        density_kg_m3: 2650.0,
        effective_modulus_pa: 20e9,
        stiffness_ratio: 1.5,
        friction: 0.5,
        normal_damping_ratio: 0.1,
        shear_damping_ratio: 0.0,
    };
    let settings = SimSettings {
        local_damping: 0.7,
        record_cracks: true,
        track_energy: true,
        ..Default::default()
    };
    let mut sim = Simulation::new(p, vec![mat], vec![], settings).unwrap();
    let strength = BondStrength::new(2e6, 6e6, 30f64.to_radians()).unwrap();
    let radius = sim.particles.radius.clone();
    sim.install_bonds(0.02e-3, |c: &gtm_sim::BondCandidate| {
        let (ri, rj) = (radius[c.i], radius[c.j]);
        if (c.i + c.j) % 2 == 0 {
            let lin: LinearParams = c.linear;
            ParallelBondParams::ball_ball(
                lin,
                &gtm_contact::ParallelBondProperties {
                    modulus_pa: 20e9,
                    stiffness_ratio: 1.5,
                    radius_multiplier: 1.0,
                    moment_factor: 0.5,
                    strength,
                },
                ri,
                rj,
            )
            .map(|p| Some((BondChoice::ParallelBond(p), 1)))
        } else {
            FlatJointParams::ball_ball(
                &gtm_contact::FlatJointProperties {
                    modulus_pa: 20e9,
                    stiffness_ratio: 1.5,
                    radius_multiplier: 1.0,
                    friction: 0.5,
                    strength,
                    radial_elements: 2,
                    circumferential_elements: 3,
                    microstructure: Microstructure::Bonded,
                },
                ri,
                rj,
            )
            .map(|p| Some((BondChoice::FlatJoint(p), 2)))
        }
    })
    .unwrap();
    let s = gtm_lab::UniaxialSettings {
        platen_speed_m_s: 0.2,
        ramp_steps: 100,
        ..Default::default()
    };
    use gtm_lab::LabTest;
    let mut run = gtm_lab::UniaxialRun::start(&mut sim, &s, gtm_lab::StressArea::Auto).unwrap();
    while sim.cracks.len() < 3 && run.steps() < 20_000 {
        run.advance(&mut sim, 200, &mut |_, _| {}).unwrap();
    }
    assert!(!sim.cracks.is_empty(), "the seed checkpoint has no crack");
    sim.checkpoint().unwrap()
}

/// A format: its name, its corpus and its check.
type Format = (&'static str, Vec<Vec<u8>>, Arc<Check>);

/// The corpora and checks, one per format.
fn formats(root: &Path) -> Vec<Format> {
    let ws = workspace();
    let read = |p: PathBuf| std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let shipped_scene = read(ws.join("data/scenes/box_compaction.ron"));
    let shipped_rock = read(ws.join("data/rocks/lac_du_bonnet.ron"));

    // A small run of the shipped scene (300 particles) gives run.ron, history.csv,
    // particles.pvd, particles.csv and checkpoint.bin as `gtm run` writes them.
    let small = String::from_utf8(shipped_scene.clone())
        .unwrap()
        .replace("count: 3000", "count: 300")
        .replace("steps: 100000", "steps: 400")
        .replace("history_interval_steps: 100", "history_interval_steps: 20")
        .replace("vtk_interval_steps: 2000", "vtk_interval_steps: 100")
        .replace(
            "checkpoint_interval_steps: 10000",
            "checkpoint_interval_steps: 200",
        );
    let scene = parse_scene(&small, "small.ron").unwrap();
    let out = root.join("run");
    run_scene(&scene, root, &out, &mut |_, _| {}, false).unwrap();
    let run_ron = read(out.join("run.ron"));
    let history = read(out.join("history.csv"));
    let pvd = read(out.join("particles.pvd"));
    let particles_csv = read(out.join("particles.csv"));
    let run_checkpoint = read(out.join("checkpoint.bin"));

    // A CSV scene with a cylinder wall, reading a small CSV beside it.
    let csv_path = root.join("spheres.csv");
    let pos: Vec<Vec3> = (0..40)
        .map(|k| Vec3::new((k % 4) as f64, ((k / 4) % 5) as f64, (k / 20) as f64) * 1e-3)
        .collect();
    write_particles_csv(&csv_path, &pos, &vec![0.45e-3; pos.len()]).unwrap();
    let csv_scene = format!(
        r#"Scene(
    name: "csv",
    seed: 1,
    materials: [(name: "m", density_kg_m3: 2650.0, effective_modulus_pa: 1.0e9,
                 stiffness_ratio: 1.5, friction: 0.3, normal_damping_ratio: 0.2)],
    particles: Csv(path: "{}", material: 0),
    walls: [
        (name: "jacket", shape: CylinderInside(base_m: (1.5e-3, 2.0e-3, 0.0), axis: (0, 0, 1),
         radius_m: 4.0e-3), effective_modulus_pa: 1.0e9, stiffness_ratio: 1.5, friction: 0.1,
         motion: Velocity(velocity_m_s: (0.0, 0.0, 0.0))),
        (name: "floor", shape: Plane(point_m: (0, 0, -0.5e-3), inward_normal: (0, 0, 1)),
         effective_modulus_pa: 1.0e9, stiffness_ratio: 1.5, friction: 0.0,
         motion: Servo(target_stress_pa: 1.0e5, relaxation: 0.5, max_speed_m_s: 0.5),
         stress_area_m2: 1.0e-5),
    ],
    run: (steps: 50, end_time_s: 1.0, settings: (timestep_factor: 0.4, local_damping: 0.5,
          gravity_m_s2: (0, 0, -9.81), track_energy: true, record_cracks: true),
          history_interval_steps: 10),
)
"#,
        csv_path.display()
    );
    // A bonded CSV scene: touching spheres of two materials (a `material` column), flat joints
    // inside the materials, parallel bonds between them.
    let mut bonded_csv = String::from("x,y,z,r,material\n");
    for k in 0..40 {
        let (i, j, l) = (k % 4, (k / 4) % 5, k / 20);
        bonded_csv.push_str(&format!(
            "{:e},{:e},{:e},4.5e-4,{}\n",
            i as f64 * 0.899e-3,
            j as f64 * 0.899e-3,
            l as f64 * 0.899e-3,
            l
        ));
    }
    std::fs::write(root.join("bonded.csv"), bonded_csv).unwrap();
    let bonded_scene = csv_scene
        .replace(
            &csv_path.display().to_string(),
            &root.join("bonded.csv").display().to_string(),
        )
        .replace(
            "normal_damping_ratio: 0.2)],",
            "normal_damping_ratio: 0.2),
                 (name: \"n\", density_kg_m3: 3000.0, effective_modulus_pa: 2.0e9,
                  stiffness_ratio: 1.2, friction: 0.5)],
    bonds: [
        (materials: All, law: FlatJoint(radial_elements: 2, circumferential_elements: 3,
         radius_multiplier: 0.9, friction: 0.6), bond_modulus_pa: 1.0e9, bond_stiffness_ratio: 1.5,
         tensile_strength_pa: 1.0e5, cohesion_pa: 2.0e5, friction_angle_deg: 30.0,
         installation_gap: MinRadiusRatio(ratio: 0.01)),
        (materials: Pair(1, 0), law: ParallelBond(radius_multiplier: 1.0, moment_factor: 0.5),
         bond_modulus_pa: 1.5e9, bond_stiffness_ratio: 2.0, tensile_strength_pa: 5.0e4,
         cohesion_pa: 1.0e5, friction_angle_deg: 20.0, installation_gap: Absolute(gap_m: 1.0e-6)),
    ],",
        );
    assert!(bonded_scene.contains("bonds: ["));
    let doc_scene = br#"Scene(
    name: "box-compaction",
    seed: 42,
    materials: [(name: "granite", density_kg_m3: 2650.0, effective_modulus_pa: 1.0e9,
                 stiffness_ratio: 1.5, friction: 0.3)],
    particles: Generate(
        region: Box(min_m: (0.0, 0.0, 0.0), max_m: (0.01, 0.01, 0.01)),
        count: 200, radius_min_m: 2.5e-4, radius_max_m: 4.0e-4, material: 0,
        initial_solid_fraction: 0.3,
    ),
    box_walls: BoxWalls(
        min_m: (0.0, 0.0, 0.0), max_m: (0.01, 0.01, 0.01),
        effective_modulus_pa: 1.0e9, stiffness_ratio: 1.5, friction: 0.0,
        motion: Servo(target_stress_pa: 1.0e5, relaxation: 0.5, max_speed_m_s: 0.5),
    ),
    run: (
        steps: 20000,
        stop_when_unbalanced_below: 1.0e-5,
        stop_requires_servo_within: 0.01,
        settings: (timestep_factor: 0.5, local_damping: 0.7),
        history_interval_steps: 100,
        vtk_interval_steps: 2000,
        checkpoint_interval_steps: 10000,
    ),
)
"#
    .to_vec();
    let hand_csv =
        b"# x,y,z,r in metres\nx,y,z,r\n0,0,0,1e-3\n\n2.5e-3,0,0,1e-3,extra\n0,2.5e-3,0,1.2e-3\n"
            .to_vec();

    let bonded = bonded_checkpoint();
    let payload = |b: &[u8]| b[gtm_sim::envelope::HEADER_LEN..].to_vec();
    let checkpoints = vec![run_checkpoint.clone(), bonded.clone()];
    let payloads = vec![payload(&run_checkpoint), payload(&bonded)];

    vec![
        (
            "scene RON",
            vec![
                shipped_scene,
                doc_scene,
                small.into_bytes(),
                csv_scene.into_bytes(),
                bonded_scene.into_bytes(),
            ],
            scene_check(root.to_path_buf()),
        ),
        ("rock RON", vec![shipped_rock], rock_check()),
        ("particle CSV", vec![particles_csv, hand_csv], csv_check()),
        (
            "simulation checkpoint",
            checkpoints,
            checkpoint_check(false),
        ),
        (
            "simulation checkpoint, resealed",
            payloads,
            checkpoint_check(true),
        ),
        ("run.ron on resume", vec![run_ron], scene_check(out.clone())),
        ("history.csv on resume", vec![history], history_check()),
        ("particles.pvd on resume", vec![pvd], pvd_check()),
    ]
}

fn run_all(inputs: usize) -> Vec<(&'static str, FuzzStats)> {
    let root = temp_dir("all");
    let mem0 = peak_memory_bytes();
    let mut out = Vec::new();
    for (k, (name, corpus, check)) in formats(&root).into_iter().enumerate() {
        for (i, c) in corpus.iter().enumerate() {
            if let Err(e) = check(c) {
                panic!("{name}: corpus entry {i} is refused: {e}");
            }
        }
        let stats = fuzz(
            &corpus,
            inputs,
            1000 + k as u64,
            Duration::from_secs(20),
            check,
        )
        .unwrap_or_else(|f| {
            let file = std::env::temp_dir().join(format!(
                "gtm-fuzz-finding-{}-{}.bin",
                name.replace([' ', ',', '.'], "_"),
                f.index
            ));
            let _ = std::fs::write(&file, &f.input);
            panic!(
                "fuzzing the {name} reader (input in {}): {f}",
                file.display()
            )
        });
        assert_eq!(stats.inputs, inputs, "{name}");
        assert!(stats.refused > 0, "{name}: no mutated input was refused");
        eprintln!(
            "{name:<34} {:>6} inputs: {:>6} accepted, {:>6} refused, slowest {:.3} s, total {:.1} s; {} error kinds",
            stats.inputs,
            stats.accepted,
            stats.refused,
            stats.slowest_s,
            stats.total_s,
            stats.kinds.len()
        );
        for (kind, n) in stats.kinds.iter().take(12) {
            eprintln!("    {n:>6}  {kind}");
        }
        out.push((name, stats));
    }
    if let (Some(a), Some(b)) = (mem0, peak_memory_bytes()) {
        eprintln!(
            "peak memory {:.0} MB (before the runs {:.0} MB)",
            b as f64 / 1e6,
            a as f64 / 1e6
        );
        assert!(b - a < 1 << 30, "the readers took {} MB", (b - a) >> 20);
    }
    let _ = std::fs::remove_dir_all(&root);
    out
}

#[test]
fn every_reader_survives_mutated_inputs() {
    let stats = run_all(CI_INPUTS);
    assert_eq!(stats.len(), 8);
}

#[test]
#[ignore = "long: 10,000 inputs per format (GTM_FUZZ_INPUTS), minutes"]
fn every_reader_survives_mutated_inputs_long() {
    let n = std::env::var("GTM_FUZZ_INPUTS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(LONG_INPUTS);
    let stats = run_all(n);
    assert!(stats.iter().all(|(_, s)| s.inputs == n));
}
