//! Builds the paper's Lac du Bonnet specimen (25 x 50 mm cylinder, Rmin 0.35 mm, ratio 1.66) once,
//! textures it at AR 1, 2, 3 (dip 0) and prints the statistics table.
//!
//! `cargo run --release -p gtm-texture --example specimen_stats`
//! Environment: `D_MM`, `H_MM` (vessel, default 25 x 50), `RMIN_MM` (default from the rock file),
//! `SEED` (default 1), `DIPS=1` to add the AR 2 dip sweep 0..90 deg.
use gtm_texture::rock::LAC_DU_BONNET_RON;
use gtm_texture::{apply_texture, pack, Rock, SpecimenSpec, Vessel};
use std::time::Instant;

fn env(name: &str, default: f64) -> f64 {
    std::env::var(name)
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

fn main() {
    let mut rock = Rock::from_ron_str(LAC_DU_BONNET_RON, "lac_du_bonnet.ron").unwrap();
    rock.packing.radius_min = env("RMIN_MM", rock.packing.radius_min * 1e3) * 1e-3;
    let vessel = Vessel::Cylinder {
        diameter_m: env("D_MM", 25.0) * 1e-3,
        height_m: env("H_MM", 50.0) * 1e-3,
    };
    let seed = env("SEED", 1.0) as u64;
    let t = Instant::now();
    let mut last = String::new();
    let packed = pack(&rock, &vessel, seed, &mut |stage, _| {
        if stage != last {
            eprintln!("[{:7.2} s] {stage}", t.elapsed().as_secs_f64());
            last = stage.to_string();
        }
    })
    .unwrap();
    println!(
        "genesis: {} particles (created {}), {:.2} s, {} DEM steps, sigma {:.4} MPa (target {:.4}), walls {:?}, ufr {:.2e}, converged {}, floaters enlarged {} removed {} left {}, radius scale {:.4}",
        packed.particles.len(), packed.created, packed.time_s, packed.dem_steps,
        packed.isotropic_stress_pa / 1e6, packed.target_stress_pa / 1e6,
        packed.wall_stress_pa.iter().map(|(n, s)| format!("{n} {:.4}", s / 1e6)).collect::<Vec<_>>(),
        packed.unbalanced_force_ratio, packed.converged,
        packed.floaters_enlarged, packed.floaters_removed, packed.floaters_left, packed.radius_scale
    );
    let mut cases: Vec<(f64, f64)> = vec![(1.0, 0.0), (2.0, 0.0), (3.0, 0.0)];
    if std::env::var_os("DIPS").is_some() {
        for d in [15.0, 30.0, 45.0, 60.0, 75.0, 90.0] {
            cases.push((2.0, d));
        }
    }
    println!("| AR | dip | particles | porosity | coord. | Pl % | Kfs % | Qz % | Bt % | grains Pl/Kfs/Qz/Bt | inter-grain % | measured AR (Pl/Kfs/Qz/Bt; all) | measured dip (all) | sigma0 MPa | genesis s | texture s |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for (ar, dip) in cases {
        let mut spec = SpecimenSpec::new(vessel, seed);
        spec.aspect_ratio = Some(ar);
        spec.dip_angle_rad = Some(dip.to_radians());
        let sp = apply_texture(&rock, &packed, &spec, &mut |_, _| {}).unwrap();
        let s = &sp.stats;
        let f: Vec<String> = s
            .minerals
            .iter()
            .map(|m| format!("{:.2}", m.achieved_percent))
            .collect();
        let g: Vec<String> = s.minerals.iter().map(|m| m.grains.to_string()).collect();
        let a: Vec<String> = s
            .minerals
            .iter()
            .map(|m| format!("{:.2}", m.mean_aspect_ratio))
            .collect();
        println!(
            "| {ar} | {dip} | {} | {:.4} | {:.2} | {} | {} | {:.1} | {}; {:.2} | {:.1} | {:.4} | {:.1} | {:.2} |",
            s.particles, s.porosity, s.coordination_number, f.join(" | "), g.join("/"), s.inter_grain_percent,
            a.join("/"), s.mean_aspect_ratio, s.mean_dip_angle_deg, s.isotropic_stress_pa / 1e6, s.genesis_time_s, s.texture_time_s
        );
    }
}
