//! Golden fingerprints: a tiny textured specimen, a uniaxial and a direct tension test on it,
//! compared bit for bit with values recorded from the code (FNV-1a 64 of the particle arrays and
//! of the result files). A refactor that must not change any arithmetic or random-number use
//! keeps every value here; a deliberate change of the physics updates them and says why in the
//! commit. Run with `GTM_GOLDEN_PRINT=1` to print the current values.

use std::path::Path;

use gtm_jobs::lab::{class_names, run_test_in_dir, run_ucs_job, LabJob, Protocol, RunRecord};
use gtm_lab::ReportOptions;

mod support;
use support::{fast_tension, fast_ucs, temp_dir, tiny_cylinder, tiny_rock};

fn fnv(bytes: impl IntoIterator<Item = u8>) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

fn file_hash(p: &Path) -> u64 {
    fnv(std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
}

#[test]
fn tiny_specimen_and_tests_are_bit_for_bit_the_recorded_ones() {
    let root = temp_dir("run");
    let job = LabJob::new(
        tiny_rock(),
        "test:tiny",
        tiny_cylinder(5),
        &root.join("ucs"),
    );
    let run = run_ucs_job(&job, &fast_ucs(), &mut |_| {}).unwrap();
    let r = &run.report;

    let specimen = gtm_texture::generate(&job.rock, &job.spec, &mut |_, _| {}).unwrap();
    let p = &specimen.sim.particles;
    let mut bits = Vec::new();
    for i in 0..p.len() {
        for v in [p.pos[i].x, p.pos[i].y, p.pos[i].z, p.radius[i]] {
            bits.extend_from_slice(&v.to_bits().to_le_bytes());
        }
    }
    let mut tags = Vec::new();
    for i in 0..p.len() {
        tags.extend_from_slice(&p.mineral[i].to_le_bytes());
        tags.extend_from_slice(&p.grain[i].to_le_bytes());
    }

    let names = class_names(&specimen.classes);
    let rec: RunRecord =
        ron::from_str(&std::fs::read_to_string(run.dir.join("run.ron")).unwrap()).unwrap();
    let tension = Protocol::DirectTension(fast_tension());
    let tdir = root.join("tension");
    let t = run_test_in_dir(
        &specimen.sim,
        &names,
        &tension,
        "direct tension",
        &rec,
        &ReportOptions::default(),
        2,
        &tdir,
        None,
        &mut |_| {},
    )
    .unwrap();

    let got: Vec<(&str, u64)> = vec![
        ("particles", p.len() as u64),
        ("particle_bits", fnv(bits)),
        ("mineral_grain", fnv(tags)),
        ("ucs_steps", r.steps),
        ("ucs_peak_bits", r.peak_stress_mpa.to_bits()),
        ("ucs_e_bits", r.young_modulus_gpa.unwrap().to_bits()),
        ("ucs_cracks", r.cracks.total),
        ("ucs_history_csv", file_hash(&run.dir.join("history.csv"))),
        ("ucs_cracks_csv", file_hash(&run.dir.join("cracks.csv"))),
        (
            "ucs_final_vtu",
            file_hash(&run.dir.join("particles_final.vtu")),
        ),
        ("tension_steps", t.steps),
        ("tension_ts_bits", t.tensile_strength_mpa.unwrap().to_bits()),
        ("tension_history_csv", file_hash(&tdir.join("history.csv"))),
        ("tension_cracks_csv", file_hash(&tdir.join("cracks.csv"))),
    ];
    if std::env::var_os("GTM_GOLDEN_PRINT").is_some() {
        for (k, v) in &got {
            eprintln!("        (\"{k}\", {v:#x}),");
        }
        eprintln!(
            "UCS {} MPa, TS {:?} MPa",
            r.peak_stress_mpa, t.tensile_strength_mpa
        );
    }
    let want: Vec<(&str, u64)> = vec![
        ("particles", 0x14e),
        ("particle_bits", 0xa7423260def30b42),
        ("mineral_grain", 0xfcb651ccc81a5c93),
        ("ucs_steps", 0xab4a),
        ("ucs_peak_bits", 0x405835f83943d938),
        ("ucs_e_bits", 0x403185e35b5a93de),
        ("ucs_cracks", 0x2c8),
        ("ucs_history_csv", 0x398eebeca352ee48),
        ("ucs_cracks_csv", 0x40888ce9ee42234e),
        ("ucs_final_vtu", 0x25e6b6cfa349df50),
        ("tension_steps", 0x708),
        ("tension_ts_bits", 0x400ea3babc69cf78),
        ("tension_history_csv", 0xe2b8f62f447953a),
        ("tension_cracks_csv", 0x6cd02194b071378b),
    ];
    let _ = std::fs::remove_dir_all(&root);
    assert_eq!(got, want);
}
