//! Texture tests on small specimens (seconds each). The 25 x 50 mm paper specimen is in
//! `examples/specimen_stats.rs` and the `#[ignore]`d test below.
use gtm_texture::rock::LAC_DU_BONNET_RON;
use gtm_texture::{
    apply_texture, cache_key, pack, single_mineral_specimen, PackedSpecimen, Rock, SpecimenSpec,
    Vessel,
};
use std::sync::OnceLock;

fn rock() -> Rock {
    let mut r = Rock::from_ron_str(LAC_DU_BONNET_RON, "lac_du_bonnet.ron").unwrap();
    r.packing.radius_min = 0.5e-3;
    r
}

fn vessel() -> Vessel {
    Vessel::Box {
        size_m: [0.012, 0.012, 0.012],
    }
}

fn packed() -> &'static PackedSpecimen {
    static P: OnceLock<PackedSpecimen> = OnceLock::new();
    P.get_or_init(|| pack(&rock(), &vessel(), 7, &mut |_, _| {}).unwrap())
}

fn texture(seed: u64) -> gtm_texture::Specimen {
    apply_texture(
        &rock(),
        packed(),
        &SpecimenSpec::new(vessel(), seed),
        &mut |_, _| {},
    )
    .unwrap()
}

#[test]
fn small_specimen_texture_is_complete() {
    let p = packed();
    assert!(p.particles.len() > 300, "{}", p.particles.len());
    let sp = texture(7);
    let s = &sp.stats;
    assert_eq!(sp.classes.len(), 14);
    assert_eq!(s.classes.len(), 14);
    let ps = &sp.sim.particles;
    for i in 0..ps.len() {
        assert!((ps.grain[i] as usize) < sp.seeds.len());
        assert_eq!(ps.mineral[i], sp.seeds[ps.grain[i] as usize].mineral);
        assert_eq!(ps.material[i], ps.mineral[i]);
    }
    let fj = sp.sim.flat_joints();
    for (c, pr) in fj.pairs.iter().enumerate() {
        assert_eq!(ps.grain[pr[0] as usize], ps.grain[pr[1] as usize]);
        assert_eq!(fj.tag[c], ps.mineral[pr[0] as usize]);
    }
    let pb = sp.sim.parallel_bonds();
    for (c, pr) in pb.pairs.iter().enumerate() {
        assert_ne!(ps.grain[pr[0] as usize], ps.grain[pr[1] as usize]);
        assert!(pb.tag[c] >= 4);
        assert_eq!(pb.params[c].moment_factor, 0.0);
    }
    assert!(!fj.pairs.is_empty() && !pb.pairs.is_empty());
    let share: f64 = s.classes.iter().map(|c| c.percent).sum();
    assert!((share - 100.0).abs() < 1e-9);
    assert!(s.inter_grain_percent > 0.0 && s.inter_grain_percent < 100.0);
    let frac: f64 = s.minerals.iter().map(|m| m.achieved_percent).sum();
    assert!((frac - 100.0).abs() < 1e-9);
}

#[test]
fn single_mineral_model_bonds_every_touching_pair_with_the_minerals_flat_joint() {
    let p = packed();
    let rock = rock();
    let textured = texture(7);
    let bonded = textured.sim.flat_joints().len() + textured.sim.parallel_bonds().len();
    for m in 0..rock.minerals.len() {
        let sp = single_mineral_specimen(&rock, p, m, &mut |_, _| {}).unwrap();
        let fj = sp.sim.flat_joints();
        // The same touching pairs as the textured specimen, every one a flat joint.
        assert_eq!(fj.len(), bonded);
        assert!(sp.sim.parallel_bonds().is_empty());
        let micro = &rock.minerals[m].micro;
        let ps = &sp.sim.particles;
        for (c, pr) in fj.pairs.iter().enumerate() {
            assert_eq!(fj.tag[c], 0);
            let (i, j) = (pr[0] as usize, pr[1] as usize);
            // kn = E_b / (R_i + R_j), per unit area.
            let kn = micro.bond_modulus / (ps.radius[i] + ps.radius[j]);
            assert!(
                (fj.params[c].kn - kn).abs() <= 1e-9 * kn,
                "{} {}",
                fj.params[c].kn,
                kn
            );
            assert_eq!(fj.params[c].strength.tensile, micro.tensile_strength);
        }
        assert!(ps.mineral.iter().all(|&x| x == 0) && ps.grain.iter().all(|&g| g == 0));
        for i in 0..ps.len() {
            let mass =
                rock.minerals[m].density * 4.0 / 3.0 * std::f64::consts::PI * ps.radius[i].powi(3);
            assert!((ps.mass[i] - mass).abs() <= 1e-12 * mass);
        }
        assert_eq!(sp.stats.minerals.len(), 1);
        assert!((sp.stats.minerals[0].achieved_percent - 100.0).abs() < 1e-9);
        assert_eq!(sp.stats.inter_grain_percent, 0.0);
        assert_eq!(sp.stats.seeds, 1);
    }
    let e = single_mineral_specimen(&rock, p, 4, &mut |_, _| {})
        .unwrap_err()
        .to_string();
    assert!(e.contains("mineral") && e.contains('4'), "{e}");
}

#[test]
fn a_rock_written_back_to_ron_reads_the_same() {
    let r = Rock::from_ron_str(LAC_DU_BONNET_RON, "lac_du_bonnet.ron").unwrap();
    let text = r.to_ron_string(&["calibrated by a test".to_string()]);
    assert!(text.starts_with("// calibrated by a test\n"));
    assert!(text.contains("tensile_strength_mpa"), "{text}");
    let back = Rock::from_ron_str(&text, "written.ron").unwrap();
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1e-300);
    assert_eq!(back.minerals.len(), r.minerals.len());
    for (a, b) in back.minerals.iter().zip(&r.minerals) {
        assert!(close(a.micro.bond_modulus, b.micro.bond_modulus));
        assert!(close(a.micro.cohesion, b.micro.cohesion));
        assert!(close(a.micro.friction_angle, b.micro.friction_angle));
        assert!(close(a.volume_fraction, b.volume_fraction));
        assert!(close(a.seed_diameter_max, b.seed_diameter_max));
    }
    assert!(close(back.packing.radius_min, r.packing.radius_min));
    assert_eq!(back.attenuation, r.attenuation);
}

#[test]
fn same_seed_same_specimen_bit_for_bit() {
    let a = texture(3);
    let b = texture(3);
    assert_eq!(a.sim.particles, b.sim.particles);
    assert_eq!(a.sim.flat_joints().tag, b.sim.flat_joints().tag);
    assert_eq!(a.sim.parallel_bonds().pairs, b.sim.parallel_bonds().pairs);
    let c = texture(4);
    assert_ne!(a.sim.particles.grain, c.sim.particles.grain);
    let r = rock();
    let k = |s| cache_key(&r, &SpecimenSpec::new(vessel(), s));
    assert_eq!(k(3), k(3));
    assert_ne!(k(3), k(4));
}

#[test]
fn small_specimen_reaches_sigma0_and_keeps_its_particles() {
    let p = packed();
    eprintln!(
        "{} particles, sigma {:.4e} / {:.4e}, walls {:?}, ufr {:.2e}, enlarged {} removed {} left {}, scale {:.4}, {} steps, {:.1} s",
        p.particles.len(), p.isotropic_stress_pa, p.target_stress_pa, p.wall_stress_pa,
        p.unbalanced_force_ratio, p.floaters_enlarged, p.floaters_removed, p.floaters_left,
        p.radius_scale, p.dem_steps, p.time_s
    );
    assert!((p.isotropic_stress_pa / p.target_stress_pa - 1.0).abs() <= 0.05);
    for (name, s) in &p.wall_stress_pa {
        assert!((s / p.target_stress_pa - 1.0).abs() <= 0.1, "{name} {s}");
    }
    // Floaters are enlarged, not removed (remove_floaters: false).
    assert_eq!(p.floaters_removed, 0);
    assert_eq!(p.particles.len(), p.created);
    assert!(p.floaters_left * 10 <= p.created, "{}", p.floaters_left);
}

#[test]
fn floater_removal_on_request_leaves_none() {
    let mut r = rock();
    r.packing.remove_floaters = true;
    let p = pack(&r, &vessel(), 7, &mut |_, _| {}).unwrap();
    assert_eq!(p.floaters_left, 0);
    assert!(p.floaters_removed > 0);
    assert_eq!(p.particles.len() + p.floaters_removed, p.created);
    assert!(
        p.floaters_removed * 10 <= p.created,
        "{}",
        p.floaters_removed
    );
}

/// The seeds are a packing (solid fraction of the seed spheres about that of a
/// jammed packing, not the 0.3–0.4 where random insertion jams), so each grain grows to about
/// its drawn seed size: the mean equivalent diameter of every mineral with at least 3 grains lies
/// in its seed range widened by 15 %.
#[test]
fn seeds_are_a_packing_and_grains_have_the_requested_size() {
    let sp = texture(7);
    let v = vessel().volume();
    let seed_fraction: f64 = sp
        .seeds
        .iter()
        .map(|s| 4.0 / 3.0 * std::f64::consts::PI * s.radius.powi(3))
        .sum::<f64>()
        / v;
    assert!(
        (0.45..0.7).contains(&seed_fraction),
        "seed solid fraction {seed_fraction}"
    );
    let st = &sp.stats;
    assert!((st.seed_packing_scale - (seed_fraction).cbrt()).abs() < 0.02);
    for g in &st.grains {
        let s = &sp.seeds[g.grain as usize];
        assert!((g.seed_diameter_m - 2.0 * s.radius / st.seed_packing_scale).abs() < 1e-12);
    }
    let r = rock();
    for (m, ms) in st.minerals.iter().enumerate() {
        assert_eq!(
            st.grains.iter().filter(|g| g.mineral as usize == m).count(),
            ms.grains
        );
        if ms.grains < 3 {
            continue;
        }
        let (lo, hi) = (
            r.minerals[m].seed_diameter_min,
            r.minerals[m].seed_diameter_max,
        );
        assert!(
            ms.grain_diameter_mean_m >= 0.85 * lo && ms.grain_diameter_mean_m <= 1.15 * hi,
            "{}: mean {} mm, seeds {}-{} mm",
            ms.name,
            ms.grain_diameter_mean_m * 1e3,
            lo * 1e3,
            hi * 1e3
        );
        assert!(ms.grain_diameter_min_m <= ms.grain_diameter_mean_m);
        assert!(ms.grain_diameter_max_m >= ms.grain_diameter_mean_m);
    }
    // Interior porosity and neighbour counts are reported and consistent.
    let n_in = st.interior_porosity.expect("12 mm box has an interior");
    assert!(
        n_in > 0.25 && n_in < st.porosity + 0.02,
        "{n_in} {}",
        st.porosity
    );
    let touching = st.neighbours[0].mean_neighbours;
    assert!(
        (touching - st.coordination_number).abs() < 1e-9,
        "{touching}"
    );
    for w in st.neighbours.windows(2) {
        assert!(w[1].mean_neighbours >= w[0].mean_neighbours);
    }
}

/// A positive installation gap bonds near-touching pairs too: more bonds, none at a gap above
/// g_i min(R_i, R_j), and the touching pairs' bonds unchanged.
#[test]
fn installation_gap_bonds_near_touching_pairs() {
    let a = texture(7);
    let mut r = rock();
    r.packing.installation_gap_ratio = 0.1;
    let b = apply_texture(
        &r,
        packed(),
        &SpecimenSpec::new(vessel(), 7),
        &mut |_, _| {},
    )
    .unwrap();
    let (na, nb) = (
        a.sim.flat_joints().len() + a.sim.parallel_bonds().len(),
        b.sim.flat_joints().len() + b.sim.parallel_bonds().len(),
    );
    assert!(nb > na, "{nb} vs {na}");
    let p = &b.sim.particles;
    let mut touching = 0;
    for pr in b
        .sim
        .flat_joints()
        .pairs
        .iter()
        .chain(&b.sim.parallel_bonds().pairs)
    {
        let (i, j) = (pr[0] as usize, pr[1] as usize);
        let gap = (p.pos[j] - p.pos[i]).length() - p.radius[i] - p.radius[j];
        assert!(
            gap <= 0.1 * p.radius[i].min(p.radius[j]) * (1.0 + 1e-12),
            "{gap}"
        );
        if gap <= 0.0 {
            touching += 1;
        }
    }
    assert_eq!(touching, na);
    assert!(b.stats.coordination_number > a.stats.coordination_number);
    let mut bad = rock();
    bad.packing.installation_gap_ratio = -0.1;
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("packing.installation_gap_ratio"), "{e}");
}

/// Another seed gives another specimen (new packing and new texture)
/// whose statistics agree within stated tolerances: particle count within 3 %, porosity within
/// 0.01, coordination number within 0.2, every mineral fraction within 4 percentage points of
/// its target (a 12 mm box holds only ~20 grains of 2–6 mm seeds; the 2-point criterion of the
/// paper specimen is checked in `paper_specimen`), inter-grain share within 5 points, σ0 within
/// 5 %.
#[test]
fn another_seed_gives_statistically_equivalent_specimen() {
    let a = texture(7);
    let p2 = pack(&rock(), &vessel(), 8, &mut |_, _| {}).unwrap();
    assert_ne!(p2.particles.pos, packed().particles.pos);
    let b = apply_texture(
        &rock(),
        &p2,
        &SpecimenSpec::new(vessel(), 8),
        &mut |_, _| {},
    )
    .unwrap();
    let (sa, sb) = (&a.stats, &b.stats);
    let rel = |x: f64, y: f64| (x / y - 1.0).abs();
    assert!(
        rel(sa.particles as f64, sb.particles as f64) <= 0.03,
        "{} vs {}",
        sa.particles,
        sb.particles
    );
    assert!((sa.porosity - sb.porosity).abs() <= 0.01);
    assert!((sa.coordination_number - sb.coordination_number).abs() <= 0.2);
    assert!((sa.inter_grain_percent - sb.inter_grain_percent).abs() <= 5.0);
    for s in [sa, sb] {
        assert!(rel(s.isotropic_stress_pa, s.target_stress_pa) <= 0.05);
        for m in &s.minerals {
            assert!(
                (m.achieved_percent - m.target_percent).abs() <= 4.0,
                "{} {}",
                m.name,
                m.achieved_percent
            );
        }
    }
}

#[test]
fn pack_is_deterministic() {
    let a = pack(&rock(), &vessel(), 7, &mut |_, _| {}).unwrap();
    assert_eq!(a.particles, packed().particles);
}

#[test]
fn bad_specs_are_errors() {
    let r = rock();
    let mut big = rock();
    big.minerals[0].seed_diameter_max = 0.013; // the box is 12 mm
    let e = apply_texture(
        &big,
        packed(),
        &SpecimenSpec::new(vessel(), 1),
        &mut |_, _| {},
    )
    .map(|_| ())
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("seed_diameter_max_mm") && e.contains("larger than the specimen"),
        "{e}"
    );
    let mut spec = SpecimenSpec::new(vessel(), 1);
    spec.aspect_ratio = Some(0.5);
    let e = apply_texture(&r, packed(), &spec, &mut |_, _| {})
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("aspect_ratio"), "{e}");
    let bad = Vessel::Cylinder {
        diameter_m: -1.0,
        height_m: 0.01,
    };
    let e = pack(&r, &bad, 1, &mut |_, _| {})
        .map(|_| ())
        .unwrap_err()
        .to_string();
    assert!(e.contains("spec.vessel.diameter_m"), "{e}");
}

/// Paper specimen: grain sizes, inter-grain share, aspect ratios and porosity (minutes of CPU; run the example for the table).
#[test]
#[ignore = "25 x 50 mm specimen: minutes of CPU; see examples/specimen_stats.rs"]
fn paper_specimen() {
    let r = Rock::from_ron_str(LAC_DU_BONNET_RON, "ldb").unwrap();
    let v = Vessel::Cylinder {
        diameter_m: 0.025,
        height_m: 0.05,
    };
    let p = pack(&r, &v, 1, &mut |_, _| {}).unwrap();
    assert!((33_000..=38_000).contains(&p.particles.len()));
    assert_eq!(p.floaters_removed, 0);
    assert!((p.isotropic_stress_pa / p.target_stress_pa - 1.0).abs() <= 0.05);
    let mut last_ar = 0.0;
    let mut last_inter = 0.0;
    for ar in [1.0, 2.0, 3.0] {
        let mut spec = SpecimenSpec::new(v, 1);
        spec.aspect_ratio = Some(ar);
        let s = apply_texture(&r, &p, &spec, &mut |_, _| {}).unwrap().stats;
        for m in &s.minerals {
            assert!(
                (m.achieved_percent - m.target_percent).abs() <= 2.0,
                "{}",
                m.name
            );
        }
        assert!(s.mean_aspect_ratio > last_ar);
        assert!(s.inter_grain_percent > last_inter);
        last_ar = s.mean_aspect_ratio;
        last_inter = s.inter_grain_percent;
    }
}

/// The bond layout of the rock file reaches every bond: flat-joint radius multiplier and
/// elements, parallel-bond radius multiplier; bad values name the field.
#[test]
fn bond_layout_sets_radius_multipliers_and_elements() {
    let mut r = rock();
    r.bonds.flat_joint_radius_multiplier = 1.4;
    r.bonds.flat_joint_nr = 2;
    r.bonds.flat_joint_nalpha = 4;
    r.bonds.parallel_bond_radius_multiplier = 0.8;
    let sp = apply_texture(
        &r,
        packed(),
        &SpecimenSpec::new(vessel(), 7),
        &mut |_, _| {},
    )
    .unwrap();
    let p = &sp.sim.particles;
    let fj = sp.sim.flat_joints();
    assert!(!fj.pairs.is_empty());
    for (pr, par) in fj.pairs.iter().zip(&fj.params) {
        let rmin = p.radius[pr[0] as usize].min(p.radius[pr[1] as usize]);
        assert!((par.radius() - 1.4 * rmin).abs() <= 1e-12 * rmin);
        assert_eq!(par.element_count(), 8);
    }
    let pb = sp.sim.parallel_bonds();
    for (pr, par) in pb.pairs.iter().zip(&pb.params) {
        let rmin = p.radius[pr[0] as usize].min(p.radius[pr[1] as usize]);
        assert!((par.radius - 0.8 * rmin).abs() <= 1e-12 * rmin);
    }
    let mut bad = rock();
    bad.bonds.flat_joint_radius_multiplier = 0.0;
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("bonds.flat_joint_radius_multiplier"), "{e}");
    bad.bonds.flat_joint_radius_multiplier = 1.0;
    bad.bonds.flat_joint_nalpha = 0;
    let e = bad.validate().unwrap_err().to_string();
    assert!(e.contains("bonds.flat_joint_nalpha"), "{e}");
}

/// Mean measured aspect ratio over all grains ([`gtm_texture::SpecimenStats::mean_aspect_ratio`])
/// of the shared 12 mm packing textured with seeds of 4.5–6 mm (about 35 particles a grain, so
/// that a grain's shape is resolved) at aspect ratio `ar`, dip direction and dip 0; `turn`
/// turns the second mineral's dip direction by that angle \[rad\] (no common stretch).
fn measured_shape(ar: f64, turn: f64) -> gtm_texture::SpecimenStats {
    let mut r = rock();
    for m in &mut r.minerals {
        m.seed_diameter_min = 4.5e-3;
        m.seed_diameter_max = 6e-3;
        m.grain_shape = Some(gtm_texture::rock::GrainShape {
            aspect_ratio: ar,
            dip_direction: 0.0,
            dip_angle: 0.0,
        });
    }
    if let Some(s) = r.minerals[1].grain_shape.as_mut() {
        s.dip_direction += turn;
    }
    apply_texture(
        &r,
        packed(),
        &SpecimenSpec::new(vessel(), 3),
        &mut |_, _| {},
    )
    .unwrap()
    .stats
}

/// The measured aspect ratio follows the requested one when the seeds are packed as aligned
/// spheroids: below 1.4 at AR 1 (the resolution floor of grains of ~35 particles, `stats.rs`),
/// above 1.6 at AR 2 and 2.0 at AR 3, rising by at least 0.3 per step, and at AR 3 at least 0.3
/// above the spheres-replaced-by-spheroids packing (no common stretch: one mineral's axis turned
/// by 0.01 rad). Measured when written: 1.29, 1.79, 2.26, and 1.81 without the common stretch.
#[test]
fn measured_aspect_ratio_rises_as_requested() {
    use gtm_texture::texture::SeedPacking;
    let s1 = measured_shape(1.0, 0.0);
    let s2 = measured_shape(2.0, 0.0);
    let s3 = measured_shape(3.0, 0.0);
    let f3 = measured_shape(3.0, 0.01);
    assert_eq!(s1.seed_packing, SeedPacking::Spheres);
    assert_eq!(s2.seed_packing, SeedPacking::AlignedSpheroids);
    assert_eq!(s3.seed_packing, SeedPacking::AlignedSpheroids);
    assert_eq!(f3.seed_packing, SeedPacking::SpheresThenSpheroids);
    let ar = |s: &gtm_texture::SpecimenStats| s.mean_aspect_ratio;
    let (a1, a2, a3, b3) = (ar(&s1), ar(&s2), ar(&s3), ar(&f3));
    assert!(a1 < 1.4, "{a1}");
    assert!(a2 > 1.6 && a2 > a1 + 0.3, "{a2} after {a1}");
    assert!(a3 > 2.0 && a3 > a2 + 0.3, "{a3} after {a2}");
    assert!(a3 > b3 + 0.3, "{a3} vs {b3} without the common stretch");
    // Dip 0: the long axes lie in the horizontal plane.
    assert!(s3.mean_dip_angle_deg < 5.0, "{}", s3.mean_dip_angle_deg);
}
