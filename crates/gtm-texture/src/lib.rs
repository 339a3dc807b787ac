//! `gtm-texture`: specimen genesis and the grain texture model (GTM) of Zhao et al. (2021).
//!
//! * [`rock`]: rock files (RON, units in field names) → [`Rock`] in SI, validated.
//! * [`genesis`]: [`pack`], a dense frictionless packing at the isotropic stress without floaters.
//! * [`texture`]: seeds, ellipsoid masks, growth, contact classes, bonds.
//! * [`mix`]: grain-boundary properties, Eq. 7–8 (corrected).
//! * [`stats`]: [`SpecimenStats`] and the Jacobi eigen solver.
//!
//! [`generate`] = [`pack`] + [`apply_texture`]. Nothing here does I/O or prints.

#![allow(clippy::needless_range_loop)] // index-heavy numerical loops read better as written

pub mod genesis;
pub mod mix;
pub mod relax;
pub mod rock;
pub mod stats;
pub mod texture;

pub use genesis::{pack, PackedSpecimen, Vessel};
pub use rock::Rock;
pub use stats::SpecimenStats;
pub use texture::{check_seeds_fit, oversized_seeds, ClassKind, ContactClass};

use gtm_core::material::Material;
use gtm_core::particles::ParticleStore;
use gtm_core::{GtmError, Real, Result};
use gtm_geom::neighbour::{BroadPhaseKind, NeighbourList};
use gtm_sim::{SimSettings, Simulation};
use rock::GrainShape;
use serde::{Deserialize, Serialize};
use stats::{axis_angles_deg, cluster_shape, mean_axis, ClassShare, MineralStats};
use std::f64::consts::PI;
use texture::{contact_classes, grow, mask, place_seeds, NO_GRAIN};

/// Version of the genesis/texture algorithms, part of the cache key.
pub const ALGORITHM_VERSION: u32 = 7;

/// What specimen to build.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpecimenSpec {
    /// Vessel / specimen shape.
    pub vessel: Vessel,
    /// Aspect ratio for every mineral (overrides the rock file).
    pub aspect_ratio: Option<Real>,
    /// Dip direction θz for every mineral \[rad\] (overrides the rock file).
    pub dip_direction_rad: Option<Real>,
    /// Dip angle θy for every mineral \[rad\] (overrides the rock file).
    pub dip_angle_rad: Option<Real>,
    /// Seed of every random choice.
    pub seed: u64,
}

impl SpecimenSpec {
    /// A spec with the rock file's grain shape.
    pub fn new(vessel: Vessel, seed: u64) -> Self {
        SpecimenSpec {
            vessel,
            aspect_ratio: None,
            dip_direction_rad: None,
            dip_angle_rad: None,
            seed,
        }
    }

    /// Grain shape of mineral `m`: the spec's overrides on top of the rock's shape.
    pub fn shape_of(&self, rock: &Rock, m: usize) -> GrainShape {
        let mut s = rock.shape_of(m);
        if let Some(a) = self.aspect_ratio {
            s.aspect_ratio = a;
        }
        if let Some(a) = self.dip_direction_rad {
            s.dip_direction = a;
        }
        if let Some(a) = self.dip_angle_rad {
            s.dip_angle = a;
        }
        s
    }
}

/// A finished specimen.
#[derive(Debug, Clone)]
pub struct Specimen {
    /// The bonded simulation (no walls; mineral materials; `mineral`, `grain` set per particle).
    pub sim: Simulation,
    /// Statistics.
    pub stats: SpecimenStats,
    /// Contact classes (index = tag).
    pub classes: Vec<ContactClass>,
    /// Grain seeds (index = grain id).
    pub seeds: Vec<texture::Seed>,
}

/// FNV-1a 64-bit hash: `h = 0xcbf29ce484222325; h = (h ⊕ byte) · 0x100000001b3` per byte.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// Cache key of a whole specimen: FNV-1a over the RON serialisation of
/// `(ALGORITHM_VERSION, rock, spec)`.
pub fn cache_key(rock: &Rock, spec: &SpecimenSpec) -> u64 {
    let s = ron::to_string(&(ALGORITHM_VERSION, rock, spec)).unwrap_or_default();
    fnv1a64(s.as_bytes())
}

/// What of the rock's packing parameters [`pack`] reads: all but the installation gap (used
/// when the bonds are installed, after the packing).
pub fn packing_inputs(rock: &Rock) -> rock::Packing {
    rock::Packing {
        installation_gap_ratio: 0.0,
        ..rock.packing
    }
}

/// Cache key of the packing alone (what [`pack`] reads: the packing, the minerals' mean
/// friction, the vessel and the seed): FNV-1a over the RON serialisation of
/// `(ALGORITHM_VERSION, packing_inputs(rock), packing_friction(rock), vessel, seed)`.
/// Micro-parameters other than the friction, and the installation gap, do not enter: rocks that
/// differ only in them share a packing.
pub fn pack_cache_key(rock: &Rock, vessel: &Vessel, seed: u64) -> u64 {
    let s = ron::to_string(&(
        ALGORITHM_VERSION,
        &packing_inputs(rock),
        genesis::packing_friction(rock),
        vessel,
        seed,
    ))
    .unwrap_or_default();
    fnv1a64(s.as_bytes())
}

/// Pack ([`pack`]) and texture ([`apply_texture`]) a specimen.
pub fn generate(
    rock: &Rock,
    spec: &SpecimenSpec,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Specimen> {
    let packed = pack(rock, &spec.vessel, spec.seed, progress)?;
    apply_texture(rock, &packed, spec, progress)
}

/// Mean neighbours per particle within each gap of [`stats::NEIGHBOUR_GAP_RATIOS`] (times the
/// mean radius).
fn neighbour_counts(pos: &[gtm_core::Vec3], radius: &[Real]) -> Vec<stats::NeighbourCount> {
    let n = pos.len();
    if n == 0 {
        return Vec::new();
    }
    let rmean = radius.iter().sum::<Real>() / n as Real;
    let gmax = stats::NEIGHBOUR_GAP_RATIOS
        .iter()
        .copied()
        .fold(0.0, Real::max)
        * rmean;
    let mut nl = NeighbourList::new(BroadPhaseKind::CellGrid, gmax);
    nl.rebuild(pos, radius);
    let mut counts = [0usize; stats::NEIGHBOUR_GAP_RATIOS.len()];
    for &[i, j] in nl.candidates() {
        let (i, j) = (i as usize, j as usize);
        let gap = (pos[j] - pos[i]).length() - radius[i] - radius[j];
        for (c, &g) in counts.iter_mut().zip(&stats::NEIGHBOUR_GAP_RATIOS) {
            if gap <= g * rmean {
                *c += 1;
            }
        }
    }
    stats::NEIGHBOUR_GAP_RATIOS
        .iter()
        .zip(counts)
        .map(|(&g, c)| stats::NeighbourCount {
            gap_ratio: g,
            mean_neighbours: 2.0 * c as Real / n as Real,
        })
        .collect()
}

/// Touching pairs (gap ≤ 0), sorted, as install_bonds(0.0, …) sees them.
fn touching_pairs(p: &ParticleStore) -> Vec<[u32; 2]> {
    let mut nl = NeighbourList::new(BroadPhaseKind::CellGrid, 0.0);
    nl.rebuild(&p.pos, &p.radius);
    let mut v: Vec<[u32; 2]> = nl
        .candidates()
        .iter()
        .copied()
        .filter(|&[i, j]| {
            let (i, j) = (i as usize, j as usize);
            (p.pos[j] - p.pos[i]).length() - p.radius[i] - p.radius[j] <= 0.0
        })
        .collect();
    v.sort_unstable();
    v
}

/// Texture a packed specimen (docs/grain-texture.md steps 1, 3–7). The geometry is `packed.vessel`;
/// of `spec` only the grain-shape overrides and the seed are used:
///
/// 1. seeds ([`texture::place_seeds`]) → masks ([`texture::mask`]; for
///    [`texture::SeedPacking::AlignedSpheroids`] the seeds that hold no particle centre are
///    dropped, [`texture::keep_seeds_with_particles`]) → growth (the rock's
///    [`rock::GrowthRule`]: [`texture::grow_by_normalised_distance`] by default);
///    the achieved fractions (by particle volume) are measured and, while some mineral is more
///    than 0.5 percentage points off, the per-mineral seed-volume weights are corrected by
///    `w_m ← w_m · target_m / achieved_m` (renormalised) and the seeds are redrawn with the same
///    seed, up to 8 times; the best try (smallest largest deviation) is kept. Deterministic.
/// 2. every particle gets its mineral's density and material (`E_c`, `k_c`, μ_c for frictional
///    contacts that form later), `mineral` and `grain`;
/// 3. `Simulation::install_bonds(0.0, …)`: flat joints inside grains, parallel bonds (β̄ = 0,
///    mixed properties) on boundaries, the class tag on each contact;
/// 4. statistics.
pub fn apply_texture(
    rock: &Rock,
    packed: &PackedSpecimen,
    spec: &SpecimenSpec,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Specimen> {
    let t0 = std::time::Instant::now();
    rock.validate()?;
    let s = rock.minerals.len();
    let shapes: Vec<GrainShape> = (0..s).map(|m| spec.shape_of(rock, m)).collect();
    for (m, sh) in shapes.iter().enumerate() {
        let prefix = if spec.aspect_ratio.is_some()
            || spec.dip_angle_rad.is_some()
            || spec.dip_direction_rad.is_some()
        {
            "spec".to_string()
        } else {
            format!("minerals[{m}].grain_shape")
        };
        sh.validate(&prefix)?;
    }
    let p0 = &packed.particles;
    let n = p0.len();
    let pairs = touching_pairs(p0);
    let vol: Vec<Real> = p0
        .radius
        .iter()
        .map(|r| 4.0 / 3.0 * PI * r.powi(3))
        .collect();
    let vtot: Real = vol.iter().sum();
    let target: Vec<Real> = rock.minerals.iter().map(|m| m.volume_fraction).collect();
    let mut weights = target.clone();
    // (largest fraction deviation, seed placement, grain of each particle, growth rounds)
    let mut best: Option<(Real, texture::SeedPlacement, Vec<u32>, usize)> = None;
    for it in 0..8 {
        progress("texture", it as f64 / 8.0);
        let mut placement = place_seeds(rock, &packed.vessel, &shapes, &weights, spec.seed)?;
        let mut grain = mask(&placement.seeds, &p0.pos);
        if placement.packing == texture::SeedPacking::AlignedSpheroids {
            placement.seeds = texture::keep_seeds_with_particles(&placement.seeds, &mut grain);
        }
        let seeds = &placement.seeds;
        if seeds.is_empty() {
            return Err(GtmError::invalid(
                "minerals",
                s,
                "no grain seed could be placed",
            ));
        }
        let rounds = match rock.growth {
            rock::GrowthRule::Majority => grow(&mut grain, &pairs, seeds, &p0.pos),
            rock::GrowthRule::ContactOrder => {
                texture::grow_in_contact_order(&mut grain, &pairs, seeds, &p0.pos)
            }
            rock::GrowthRule::NormalisedDistance => {
                texture::grow_by_normalised_distance(&mut grain, &pairs, seeds, &p0.pos)
            }
        };
        let mut frac = vec![0.0; s];
        for i in 0..n {
            frac[seeds[grain[i] as usize].mineral as usize] += vol[i] / vtot;
        }
        let dev = (0..s)
            .map(|m| (frac[m] - target[m]).abs())
            .fold(0.0, Real::max);
        if best.as_ref().is_none_or(|b| dev < b.0) {
            best = Some((dev, placement, grain, rounds));
        }
        if dev < 0.005 {
            break;
        }
        for m in 0..s {
            weights[m] *= target[m] / frac[m].max(1e-3);
        }
        let ws: Real = weights.iter().sum();
        weights.iter_mut().for_each(|w| *w /= ws);
    }
    let (_, placement, grain, rounds) = best.expect("at least one try");
    finish_texture(
        rock,
        packed,
        placement.seeds,
        &grain,
        (rounds, placement.scale, placement.packing),
        t0,
        progress,
    )
}

/// The single-mineral model of stage-1 calibration (docs/grain-texture.md): the packing `packed`
/// made of mineral `m` of `rock` alone, one grain spanning the specimen, so that every contact
/// is a flat joint with the mineral's `E_b`, `k_b`, μ_c, `σ_t,b`, `C_b`, `φ_b` (`N_r = 1`,
/// `N_α = 3`), exactly as inside a grain of the textured specimen. The rock of the returned
/// specimen's statistics and classes is [`Rock::single_mineral`]`(m)`.
///
/// # Errors
/// [`GtmError::InvalidInput`] naming `mineral` when `m` is out of range, or the rock's errors.
pub fn single_mineral_specimen(
    rock: &Rock,
    packed: &PackedSpecimen,
    m: usize,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Specimen> {
    let t0 = std::time::Instant::now();
    let one = rock.single_mineral(m)?;
    one.validate()?;
    let (lo, hi) = packed.particles.pos.iter().fold(
        (
            gtm_core::Vec3::splat(Real::INFINITY),
            gtm_core::Vec3::splat(Real::NEG_INFINITY),
        ),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let half = 0.5 * (hi - lo).length() + one.packing.radius_max();
    let seed = texture::Seed {
        centre: 0.5 * (lo + hi),
        radius: half,
        mineral: 0,
        axis: gtm_core::Vec3::X,
        a: half,
        b: half,
    };
    let grain = vec![0u32; packed.particles.len()];
    finish_texture(
        &one,
        packed,
        vec![seed],
        &grain,
        (0, 1.0, texture::SeedPacking::SingleGrain),
        t0,
        progress,
    )
}

/// Steps 2–4 of [`apply_texture`] for a given grain assignment: materials, bonds, statistics.
/// `(rounds, seed_scale, seed_packing)`: growth rounds, the seed packing's scale and kind.
fn finish_texture(
    rock: &Rock,
    packed: &PackedSpecimen,
    seeds: Vec<texture::Seed>,
    grain: &[u32],
    (rounds, seed_scale, seed_packing): (usize, Real, texture::SeedPacking),
    t0: std::time::Instant,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<Specimen> {
    let s = rock.minerals.len();
    let p0 = &packed.particles;
    let n = p0.len();
    debug_assert!(grain.iter().all(|&g| g != NO_GRAIN));
    // Particles with mineral densities and materials.
    let mut ps = ParticleStore::new();
    for i in 0..n {
        let m = seeds[grain[i] as usize].mineral;
        ps.push(
            p0.pos[i],
            p0.radius[i],
            rock.minerals[m as usize].density,
            m,
        )?;
        ps.mineral[i] = m;
        ps.grain[i] = grain[i];
    }
    let materials: Vec<Material> = rock
        .minerals
        .iter()
        .map(|m| Material {
            name: m.name.clone(),
            density_kg_m3: m.density,
            effective_modulus_pa: m.micro.contact_modulus,
            stiffness_ratio: m.micro.contact_kratio,
            friction: m.micro.friction,
            normal_damping_ratio: 0.0,
            shear_damping_ratio: 0.0,
        })
        .collect();
    // Bonds at every pair with gap ≤ g_i min(R_i, R_j) (0: touching pairs). The Verlet skin must
    // cover the largest installation gap; it is the default (10 % of the mean radius) unless
    // that is smaller.
    let gap_ratio = rock.packing.installation_gap_ratio;
    let rmax = p0.radius.iter().copied().fold(0.0, Real::max);
    let rmean = p0.radius.iter().sum::<Real>() / n.max(1) as Real;
    let gap_max = gap_ratio * rmax;
    let settings = SimSettings {
        local_damping: 0.7,
        skin_m: (gap_max > 0.1 * rmean).then_some(1.01 * gap_max),
        ..Default::default()
    };
    let mut sim = Simulation::new(ps, materials, vec![], settings)?;
    let classes = contact_classes(rock);
    progress("bonds", 0.9);
    {
        let p = sim.particles.clone();
        sim.install_bonds(gap_max, |c: &gtm_sim::BondCandidate| {
            if c.gap > gap_ratio * c.radius[0].min(c.radius[1]) {
                return Ok(None);
            }
            texture::bond_for(
                &classes,
                &rock.bonds,
                s,
                (p.grain[c.i], p.grain[c.j]),
                (c.mineral[0], c.mineral[1]),
                (c.radius[0], c.radius[1]),
                (p.mass[c.i], p.mass[c.j]),
            )
            .map(Some)
        })?;
    }
    let stats = compute_stats(
        rock,
        packed,
        &sim,
        &classes,
        &seeds,
        (rounds, seed_scale, seed_packing),
        t0.elapsed().as_secs_f64(),
    );
    progress("done", 1.0);
    Ok(Specimen {
        sim,
        stats,
        classes,
        seeds,
    })
}

/// Statistics of a textured simulation (see [`SpecimenStats`]); `(growth_rounds, seed_scale,
/// seed_packing)` as reported by the texture.
pub fn compute_stats(
    rock: &Rock,
    packed: &PackedSpecimen,
    sim: &Simulation,
    classes: &[ContactClass],
    seeds: &[texture::Seed],
    (growth_rounds, seed_scale, seed_packing): (usize, Real, texture::SeedPacking),
    texture_time_s: Real,
) -> SpecimenStats {
    let p = &sim.particles;
    let n = p.len();
    let s = rock.minerals.len();
    let vol: Vec<Real> = p
        .radius
        .iter()
        .map(|r| 4.0 / 3.0 * PI * r.powi(3))
        .collect();
    let vtot: Real = vol.iter().sum();
    let mut counts = vec![0usize; classes.len()];
    for &t in sim
        .parallel_bonds()
        .tag
        .iter()
        .chain(sim.flat_joints().tag.iter())
    {
        counts[t as usize] += 1;
    }
    let nb: usize = counts.iter().sum();
    let pct = |c: usize| {
        if nb > 0 {
            100.0 * c as Real / nb as Real
        } else {
            0.0
        }
    };
    let inter: usize = counts[s..].iter().sum();
    // Clusters.
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); seeds.len()];
    for i in 0..n {
        members[p.grain[i] as usize].push(i);
    }
    let porosity = 1.0 - vtot / packed.vessel.volume();
    let mut per_min_ar: Vec<Vec<Real>> = vec![Vec::new(); s];
    let mut per_min_ax: Vec<Vec<gtm_core::Vec3>> = vec![Vec::new(); s];
    let mut per_min_d: Vec<Vec<Real>> = vec![Vec::new(); s];
    let mut grains = vec![0usize; s];
    let mut grain_stats = Vec::new();
    for (g, mem) in members.iter().enumerate() {
        if mem.is_empty() {
            continue;
        }
        let m = seeds[g].mineral as usize;
        grains[m] += 1;
        let vp: Real = mem.iter().map(|&i| vol[i]).sum();
        let d_eq = (6.0 * vp / (PI * (1.0 - porosity).max(1e-9))).cbrt();
        per_min_d[m].push(d_eq);
        let mut shape = (None, None, None);
        if mem.len() >= stats::MIN_PARTICLES_FOR_SHAPE {
            let pos: Vec<_> = mem.iter().map(|&i| p.pos[i]).collect();
            let rad: Vec<_> = mem.iter().map(|&i| p.radius[i]).collect();
            let (ar, ax) = cluster_shape(&pos, &rad);
            per_min_ar[m].push(ar);
            per_min_ax[m].push(ax);
            let (dd, dip) = axis_angles_deg(ax);
            shape = (Some(ar), Some(dd), Some(dip));
        }
        grain_stats.push(stats::GrainStats {
            grain: g as u32,
            mineral: m as u32,
            particles: mem.len(),
            equivalent_diameter_m: d_eq,
            seed_diameter_m: 2.0 * seeds[g].radius / seed_scale,
            aspect_ratio: shape.0,
            dip_direction_deg: shape.1,
            dip_angle_deg: shape.2,
        });
    }
    let mean = |v: &[Real]| {
        if v.is_empty() {
            Real::NAN
        } else {
            v.iter().sum::<Real>() / v.len() as Real
        }
    };
    let angles = |v: &[gtm_core::Vec3]| {
        if v.is_empty() {
            (Real::NAN, Real::NAN)
        } else {
            axis_angles_deg(mean_axis(v))
        }
    };
    let minerals = (0..s)
        .map(|m| {
            let (dd, dip) = angles(&per_min_ax[m]);
            let mut vm = 0.0;
            let mut np = 0;
            for i in 0..n {
                if p.mineral[i] as usize == m {
                    vm += vol[i];
                    np += 1;
                }
            }
            let d = &per_min_d[m];
            let dmean = if d.is_empty() { 0.0 } else { mean(d) };
            let dstd = if d.len() > 1 {
                (d.iter().map(|x| (x - dmean).powi(2)).sum::<Real>() / (d.len() - 1) as Real).sqrt()
            } else {
                0.0
            };
            MineralStats {
                seed_diameter_min_m: rock.minerals[m].seed_diameter_min,
                seed_diameter_max_m: rock.minerals[m].seed_diameter_max,
                grain_diameter_mean_m: dmean,
                grain_diameter_std_m: dstd,
                grain_diameter_min_m: d.iter().copied().fold(Real::INFINITY, Real::min).min(dmean),
                grain_diameter_max_m: d.iter().copied().fold(0.0, Real::max),
                name: rock.minerals[m].name.clone(),
                target_percent: 100.0 * rock.minerals[m].volume_fraction,
                achieved_percent: 100.0 * vm / vtot,
                grains: grains[m],
                particles: np,
                mean_aspect_ratio: mean(&per_min_ar[m]),
                mean_dip_direction_deg: dd,
                mean_dip_angle_deg: dip,
            }
        })
        .collect();
    let all_ar: Vec<Real> = per_min_ar.iter().flatten().copied().collect();
    let all_ax: Vec<gtm_core::Vec3> = per_min_ax.iter().flatten().copied().collect();
    let (dd, dip) = angles(&all_ax);
    let rmax = p.radius.iter().copied().fold(0.0, Real::max);
    let interior = packed
        .vessel
        .measurement_sphere(4.0 * rmax)
        .map(|(c, r)| (stats::measured_porosity(&p.pos, &p.radius, c, r), r));
    SpecimenStats {
        interior_porosity: interior.map(|x| x.0),
        interior_sphere_radius_m: interior.map(|x| x.1),
        neighbours: neighbour_counts(&p.pos, &p.radius),
        seed_packing_scale: seed_scale,
        seed_packing,
        grains: grain_stats,
        particles: n,
        porosity,
        coordination_number: if n > 0 {
            2.0 * nb as Real / n as Real
        } else {
            0.0
        },
        minerals,
        classes: classes
            .iter()
            .map(|c| ClassShare {
                tag: c.tag,
                name: c.name.clone(),
                count: counts[c.tag as usize],
                percent: pct(counts[c.tag as usize]),
            })
            .collect(),
        inter_grain_percent: pct(inter),
        mean_aspect_ratio: mean(&all_ar),
        mean_dip_direction_deg: dd,
        mean_dip_angle_deg: dip,
        isotropic_stress_pa: packed.isotropic_stress_pa,
        target_stress_pa: packed.target_stress_pa,
        floaters_enlarged: packed.floaters_enlarged,
        floaters_removed: packed.floaters_removed,
        floaters_left: packed.floaters_left,
        genesis_converged: packed.converged,
        seeds: seeds.len(),
        growth_rounds,
        genesis_time_s: packed.time_s,
        texture_time_s,
    }
}
