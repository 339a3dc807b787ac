//! Lab specimens from a user's particle file (`gtm ucs --particles FILE`): a packing made by
//! another DEM code, or by gtm, bonded with the micro-parameters of one mineral of a rock file.
//!
//! * **Particles.** The CSV of [`gtm_io::particles_csv`] (`x,y,z,r` in metres). Coincident or
//!   heavily overlapping spheres (centres closer than the larger radius) are an error naming
//!   both lines ([`gtm_io::particles_csv::read_packing_csv`]).
//! * **Minerals and bonds.** Every particle is of one mineral of the rock (`--mineral`, a name,
//!   abbreviation or 0-based index; a rock of one mineral needs none), and the whole specimen is
//!   one grain: every touching or overlapping contact (gap ≤ 0) becomes a flat joint of that
//!   mineral (`E_b`, `k_b`, μ_c, `σ_t,b`, `C_b`, `φ_b`; `N_r = 1`, `N_α = 3`, radius multiplier
//!   1), exactly the stage-1 single-mineral model of the calibration
//!   ([`gtm_texture::single_mineral_specimen`]). Particles get the mineral's density and the
//!   mineral's `E_c`, `k_c`, μ_c for the frictional contacts that form later.
//! * **Geometry.** The tests load the particles along z, between platens on the lowest and the
//!   highest particle surface, about the axis through the middle of the particles' bounding box
//!   ([`gtm_lab::platens::CylinderExtent`]). The recorded cylinder (the nominal size) is
//!   `--diameter-mm` × `--height-mm` when given, otherwise the bounding cylinder of the
//!   particles: diameter `2 max(ρ + r)`, height `max(z + r) − min(z − r)`.
//! * **Stress area.** The automatic area `π R0²`, `R0 = max(ρ + r)`, is only meaningful on a
//!   cylinder: on a particle file it is an error when the particles do not reach `R0 − 2 r_max`
//!   in each 10° sector around the axis (a box, a slab, a half cylinder) — give the area or the
//!   nominal diameter then ([`check_round`]); the triaxial test, whose σ1 is over the confining
//!   cylinder's section, refuses such particles.

use std::path::{Path, PathBuf};

use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_lab::platens::CylinderExtent;
use gtm_texture::{PackedSpecimen, Rock, Specimen, Vessel};
use serde::{Deserialize, Serialize};

use gtm_io::particles_csv::read_packing_csv;

/// A specimen from a particle file: the file and the mineral of every particle.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParticleFile {
    /// The particle CSV (`x,y,z,r`, metres).
    pub path: PathBuf,
    /// Index of the mineral of the rock that every particle and every bond is made of.
    pub mineral: usize,
    /// Nominal diameter \[m\] (`--diameter-mm`); `None`: the bounding cylinder's.
    pub diameter_m: Option<Real>,
    /// Nominal height \[m\] (`--height-mm`); `None`: the bounding cylinder's.
    pub height_m: Option<Real>,
}

/// The mineral of `rock` named by `choice` (name or abbreviation, case-insensitive, or a 0-based
/// index); `None`: the rock's only mineral.
///
/// # Errors
/// [`GtmError::InvalidInput`] naming `particles.mineral` when it names no mineral of the rock, or when it
/// is missing and the rock has several (the message lists them).
pub fn mineral_index(rock: &Rock, choice: Option<&str>) -> Result<usize> {
    let list = || {
        rock.minerals
            .iter()
            .enumerate()
            .map(|(k, m)| format!("{k} = {} ({})", m.name, m.abbreviation))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let Some(c) = choice else {
        if rock.minerals.len() == 1 {
            return Ok(0);
        }
        return Err(GtmError::invalid(
            "particles.mineral",
            "(none)",
            format!(
                "{} has {} minerals; say which one the particles and their flat joints are made \
                 of: {}",
                rock.name,
                rock.minerals.len(),
                list()
            ),
        ));
    };
    let t = c.trim();
    if let Ok(k) = t.parse::<usize>() {
        if k < rock.minerals.len() {
            return Ok(k);
        }
    }
    rock.minerals
        .iter()
        .position(|m| m.name.eq_ignore_ascii_case(t) || m.abbreviation.eq_ignore_ascii_case(t))
        .ok_or_else(|| {
            GtmError::invalid(
                "particles.mineral",
                c,
                format!("is no mineral of {}; give one of {}", rock.name, list()),
            )
        })
}

/// The bounding cylinder of the particles about the z axis through the middle of their bounding
/// box: `(diameter 2 max(ρ + r), height max(z + r) − min(z − r))` \[m\].
pub fn bounding_cylinder(pos: &[Vec3], radius: &[Real]) -> (Real, Real) {
    let mut p = gtm_core::particles::ParticleStore::new();
    for (x, r) in pos.iter().zip(radius) {
        // Finite positions and positive radii (checked by the reader): push cannot fail.
        let _ = p.push(*x, *r, 1.0, 0);
    }
    let e = CylinderExtent::of(&p);
    (2.0 * e.radius, e.height())
}

/// Sectors around the z axis in which [`min_reach`] looks for particles.
pub const SECTORS: usize = 36;

/// The smallest reach of the particles over [`SECTORS`] sectors of 10° around the z axis
/// ([`CylinderExtent`]): in each sector, the largest `ρ + r` of the particles whose angular span
/// `θ ± asin(r/ρ)` overlaps it (0 for an empty sector) \[m\]. About `max(ρ + r)` for a
/// cylinder, 0.71 of it for a square prism.
pub fn min_reach(p: &gtm_core::particles::ParticleStore) -> Real {
    use std::f64::consts::TAU;
    let e = CylinderExtent::of(p);
    let width = TAU / SECTORS as Real;
    let mut reach = [0.0; SECTORS];
    for i in 0..p.len() {
        let d = p.pos[i] - e.centre;
        let rho = e.radial_distance(p.pos[i]);
        let outer = rho + p.radius[i];
        let half = if rho > p.radius[i] {
            (p.radius[i] / rho).asin()
        } else {
            std::f64::consts::PI
        };
        let a = d.y.atan2(d.x).rem_euclid(TAU);
        let first = ((a - half) / width).floor() as i64;
        let last = ((a + half) / width).floor() as i64;
        for k in first..=last.min(first + SECTORS as i64 - 1) {
            let k = k.rem_euclid(SECTORS as i64) as usize;
            reach[k] = Real::max(reach[k], outer);
        }
    }
    reach.iter().copied().fold(Real::INFINITY, Real::min)
}

/// Check that the automatic stress area `π R0²`, `R0 = max(ρ + r)`, can be determined on the
/// particles `p` of the particle file `source`: they must fill a cylinder about z, reaching
/// `R0 − 2 r_max` at least in every 10° sector ([`min_reach`]; a square prism reaches about
/// `0.71 R0` towards its faces).
///
/// # Errors
/// [`GtmError::InvalidInput`] naming `field` (`stress_area`; `particles.path` for a test that
/// takes no area), ending in `advice` (what to do instead).
pub fn check_round(
    p: &gtm_core::particles::ParticleStore,
    source: &Path,
    field: &str,
    advice: &str,
) -> Result<()> {
    let e = CylinderExtent::of(p);
    let reach = min_reach(p);
    if e.radius.is_finite() && e.radius > 0.0 && reach >= e.radius - 2.0 * e.r_max {
        return Ok(());
    }
    let (value, what) = if field == "stress_area" {
        (
            "auto".to_string(),
            "the automatic stress area cannot be determined",
        )
    } else {
        (
            source.display().to_string(),
            "the confining cylinder cannot be fitted",
        )
    };
    Err(GtmError::invalid(
        field,
        value,
        format!(
            "{what} on {}: its particles reach the outer radius max(rho + r) = {:.4} mm about the \
             z axis in some directions but only {:.4} mm in others (less than that radius minus \
             two particle radii), so they do not form a cylinder about z and pi R0^2 would be \
             wrong; {advice}",
            source.display(),
            e.radius * 1e3,
            reach * 1e3
        ),
    ))
}

/// Read the particle file of `pf` and bond it with mineral `pf.mineral` of `rock` (module docs).
///
/// # Errors
/// Those of [`read_packing_csv`] (file, line and column; coincident or heavily overlapping
/// spheres name both lines); [`GtmError::InvalidInput`] naming `particles.path` for a file with
/// fewer than two particles or no touching pair, `particles.mineral` for an index out of range, and the
/// errors of [`gtm_texture::single_mineral_specimen`].
pub fn particle_file_specimen(
    rock: &Rock,
    pf: &ParticleFile,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Specimen> {
    let spheres = read_packing_csv(&pf.path)?;
    if spheres.len() < 2 {
        return Err(GtmError::invalid(
            "particles.path",
            pf.path.display(),
            format!(
                "the file holds {} particle(s); a specimen needs at least two",
                spheres.len()
            ),
        ));
    }
    let Some(min) = rock.minerals.get(pf.mineral) else {
        return Err(GtmError::invalid(
            "particles.mineral",
            pf.mineral,
            format!(
                "the rock has {} minerals (0-based index)",
                rock.minerals.len()
            ),
        ));
    };
    let mut particles = gtm_core::particles::ParticleStore::new();
    for &(x, r) in &spheres {
        particles.push(x, r, min.density, 0)?;
    }
    let (pos, rad): (Vec<Vec3>, Vec<Real>) = spheres.into_iter().unzip();
    let (d, h) = bounding_cylinder(&pos, &rad);
    let vessel = Vessel::Cylinder {
        diameter_m: pf.diameter_m.unwrap_or(d),
        height_m: pf.height_m.unwrap_or(h),
    };
    let n = particles.len();
    let packed = PackedSpecimen {
        particles,
        vessel,
        isotropic_stress_pa: 0.0,
        target_stress_pa: 0.0,
        wall_stress_pa: Vec::new(),
        unbalanced_force_ratio: 0.0,
        converged: true,
        created: n,
        floaters_enlarged: 0,
        floaters_removed: 0,
        floaters_left: 0,
        dem_steps: 0,
        radius_scale: 1.0,
        time_s: 0.0,
    };
    let s = gtm_texture::single_mineral_specimen(rock, &packed, pf.mineral, progress)?;
    if s.sim.flat_joints().is_empty() {
        return Err(GtmError::invalid(
            "particles.path",
            pf.path.display(),
            "no two particles touch (every gap > 0), so there is nothing to bond; the file must \
             hold a packing whose particles are in contact",
        ));
    }
    Ok(s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use gtm_core::particles::ParticleStore;

    fn store(pts: &[(Vec3, Real)]) -> ParticleStore {
        let mut p = ParticleStore::new();
        for &(x, r) in pts {
            p.push(x, r, 2650.0, 0).unwrap();
        }
        p
    }

    #[test]
    fn a_ring_is_round_a_square_is_not() {
        let ring: Vec<(Vec3, Real)> = (0..36)
            .map(|k| {
                let a = k as Real * std::f64::consts::TAU / 36.0;
                (Vec3::new(a.cos(), a.sin(), 0.0), 0.05)
            })
            .collect();
        assert!(min_reach(&store(&ring)) > 0.99 * 1.05);
        assert!(check_round(&store(&ring), Path::new("ring.csv"), "stress_area", "").is_ok());
        let mut square = Vec::new();
        for i in 0..11 {
            for j in 0..11 {
                square.push((Vec3::new(i as Real * 0.1, j as Real * 0.1, 0.0), 0.05));
            }
        }
        // Half side 0.55, half diagonal 0.757: towards the faces the reach is about 0.55.
        let k = min_reach(&store(&square));
        assert!((0.54..0.6).contains(&k), "{k}");
        let e = check_round(
            &store(&square),
            Path::new("box.csv"),
            "stress_area",
            "give the area",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("stress_area")
                && e.contains("cannot be determined")
                && e.ends_with("give the area)"),
            "{e}"
        );
        // For a test that takes no area (triaxial, and the envelope job whose triaxial tests
        // need the cylinder) the error names the particle file, not a stress area.
        let e = check_round(
            &store(&square),
            Path::new("box.csv"),
            "particles.path",
            "needs a cylinder of particles",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("`particles.path`: box.csv")
                && e.contains("confining cylinder cannot be fitted")
                && !e.contains("stress")
                && e.ends_with("needs a cylinder of particles)"),
            "{e}"
        );
    }

    #[test]
    fn minerals_by_name_abbreviation_or_index() {
        let rock = Rock::from_ron_str(gtm_texture::rock::LAC_DU_BONNET_RON, "ldb").unwrap();
        assert_eq!(mineral_index(&rock, Some("Qz")).unwrap(), 2);
        assert_eq!(mineral_index(&rock, Some("alkali feldspar")).unwrap(), 1);
        assert_eq!(mineral_index(&rock, Some("3")).unwrap(), 3);
        let e = mineral_index(&rock, Some("olivine"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("particles.mineral") && e.contains("Bt"), "{e}");
        let e = mineral_index(&rock, None).unwrap_err().to_string();
        assert!(
            e.contains("particles.mineral") && e.contains("4 minerals"),
            "{e}"
        );
        let one = rock.single_mineral(2).unwrap();
        assert_eq!(mineral_index(&one, None).unwrap(), 0);
    }
}
