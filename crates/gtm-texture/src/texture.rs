//! The grain texture model, steps 1 and 3–6 of docs/grain-texture.md: grain seeds, ellipsoid masks,
//! growth, contact classes, mixed boundary properties and bond installation.

use crate::genesis::Vessel;
use crate::mix::boundary_params;
use crate::rock::{GrainShape, MicroParams, Mineral, Rock};
use gtm_contact::{
    BondStrength, FlatJointParams, LinearParams, Microstructure, ParallelBondParams,
};
use gtm_core::material::ContactMaterial;
use gtm_core::rng::rng_stream;
use gtm_core::{GtmError, Real, Result, Vec3};
use rand::RngExt;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Sentinel grain id of a gap ball (no grain yet).
pub const NO_GRAIN: u32 = u32::MAX;

/// Volume of the drawn seed spheres as a fraction of the vessel volume (split between minerals
/// in proportion to their target fractions): the seeds are drawn at the size of the grains they
/// become, so together they are as large as the specimen, and the seed packing
/// ([`place_seeds`]) scales them down until they fit.
pub const SEED_FILL: Real = 1.0;

/// A grain seed: a sphere of radius `radius` at `centre`, of mineral `mineral`, masked by the
/// prolate spheroid of its mineral's shape.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Seed {
    /// Centre \[m\].
    pub centre: Vec3,
    /// Seed-sphere radius R \[m\].
    pub radius: Real,
    /// Mineral index.
    pub mineral: u32,
    /// Unit long axis `u = Rz(θz) Ry(θy) x̂ = (cos θz cos θy, sin θz cos θy, −sin θy)`.
    pub axis: Vec3,
    /// Long semi-axis `a = λ² R`, `λ = AR^(1/3)` \[m\].
    pub a: Real,
    /// Short semi-axes `b = c = R / λ` \[m\].
    pub b: Real,
}

impl Seed {
    /// Normalised squared distance of a world point `p` in the spheroid's body frame:
    /// `q = (Rz Ry)ᵀ (p − c)`, `d = (qx/a)² + (qy/b)² + (qz/b)²`; inside when `d ≤ 1`.
    /// Uses `qx = u·(p − c)` and `qy² + qz² = |p − c|² − qx²` (b = c).
    pub fn normalised_distance(&self, p: Vec3) -> Real {
        let v = p - self.centre;
        let qx = self.axis.dot(v);
        let perp2 = (v.length_squared() - qx * qx).max(0.0);
        (qx / self.a).powi(2) + perp2 / (self.b * self.b)
    }
}

/// Long axis and semi-axes of the spheroid of equal volume to a sphere of radius `r`:
/// `λ = AR^(1/3)`, `a = λ² R`, `b = R/λ`, axis `Rz(θz) Ry(θy) x̂` (see [`Seed::axis`]).
pub fn spheroid(shape: &GrainShape, r: Real) -> (Vec3, Real, Real) {
    let lam = shape.aspect_ratio.cbrt();
    let (sz, cz) = shape.dip_direction.sin_cos();
    let (sy, cy) = shape.dip_angle.sin_cos();
    (Vec3::new(cz * cy, sz * cy, -sy), lam * lam * r, r / lam)
}

/// The mineral whose grain seeds do not fit in `vessel`, with its index: the one with the
/// largest seeds (`seed_diameter_max`), when they are larger than the smallest extent of the
/// vessel. `None` when every seed fits.
pub fn oversized_seeds<'a>(rock: &'a Rock, vessel: &Vessel) -> Option<(usize, &'a Mineral)> {
    rock.minerals
        .iter()
        .enumerate()
        .max_by(|a, b| a.1.seed_diameter_max.total_cmp(&b.1.seed_diameter_max))
        .filter(|(_, m)| m.seed_diameter_max > vessel.min_extent())
}

/// Check that every grain seed of `rock` fits in `vessel` ([`oversized_seeds`]): the texture
/// grows grains from seeds placed inside the vessel. Run before any packing by the jobs, and
/// by [`place_seeds`].
///
/// # Errors
/// [`GtmError::InvalidInput`] naming `minerals[m].seed_diameter_max_mm` of the mineral with
/// the largest seeds when they are larger than the smallest extent of the vessel.
pub fn check_seeds_fit(rock: &Rock, vessel: &Vessel) -> Result<()> {
    match oversized_seeds(rock, vessel) {
        Some((k, m)) => Err(GtmError::invalid(
            format!("minerals[{k}].seed_diameter_max_mm"),
            m.seed_diameter_max * 1e3,
            format!(
                "the {} grain seed is larger than the specimen (smallest extent {} mm): make the \
                 specimen larger or use a rock with smaller seeds",
                m.name,
                vessel.min_extent() * 1e3
            ),
        )),
        None => Ok(()),
    }
}

/// How the grain seeds were packed ([`place_seeds`], reported as
/// [`crate::SpecimenStats::seed_packing`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum SeedPacking {
    /// Every mineral has aspect ratio 1: the seed spheres are packed in the vessel and are the
    /// masks (the stretch map is the identity).
    #[default]
    Spheres,
    /// Every mineral has the same aspect ratio `A > 1` and long axis `u`: spheres packed in the
    /// preimage of the vessel under the stretch `S = I + (A − 1) u uᵀ` (a box covering it), then
    /// mapped by `S`, so the seed spheroids tile space without overlapping ([`stretch`]).
    AlignedSpheroids,
    /// The minerals differ in aspect ratio or long axis (no common map): spheres packed in the
    /// vessel, each then replaced by its mineral's spheroid of equal volume, which overlap their
    /// neighbours along the long axes.
    SpheresThenSpheroids,
    /// The single-mineral model ([`crate::single_mineral_specimen`]): one grain, no seeds packed.
    SingleGrain,
}

impl SeedPacking {
    /// One line for a report.
    pub fn describe(&self) -> &'static str {
        match self {
            SeedPacking::Spheres => "spheres in the vessel (aspect ratio 1)",
            SeedPacking::AlignedSpheroids => {
                "aligned spheroids (spheres packed in the vessel's preimage under the common \
                 stretch, then stretched)"
            }
            SeedPacking::SpheresThenSpheroids => {
                "spheres in the vessel, then replaced by spheroids (the minerals differ in aspect \
                 ratio or axis: no common stretch, the spheroids overlap along their long axes)"
            }
            SeedPacking::SingleGrain => "one grain (single-mineral model)",
        }
    }
}

/// The seed packing that `shapes` allow ([`SeedPacking`]) and, for
/// [`SeedPacking::AlignedSpheroids`], the common aspect ratio `A` and unit long axis `u`: aligned
/// spheroids when every mineral has the same `A > 1` and the same axis (the axes of
/// [`spheroid`] equal to 1e-12), spheres when every `A` is 1 (the axis does not matter), else
/// spheres replaced by spheroids.
pub fn seed_packing_for(shapes: &[GrainShape]) -> (SeedPacking, Option<(Real, Vec3)>) {
    if shapes.iter().all(|s| s.aspect_ratio == 1.0) {
        return (SeedPacking::Spheres, None);
    }
    let (u0, _, _) = spheroid(&shapes[0], 1.0);
    let a0 = shapes[0].aspect_ratio;
    let common = shapes.iter().all(|s| {
        let (u, _, _) = spheroid(s, 1.0);
        s.aspect_ratio == a0 && (u - u0).length() <= 1e-12
    });
    if common {
        (SeedPacking::AlignedSpheroids, Some((a0, u0)))
    } else {
        (SeedPacking::SpheresThenSpheroids, None)
    }
}

/// The stretch along the unit axis `u` by the factor `f`: `S_f(p) = p + (f − 1) (u·p) u`. With
/// `f = A` it maps a sphere of radius `ρ` to the prolate spheroid of semi-axes `A ρ` (along `u`)
/// and `ρ`; with `f = 1/A` it is the inverse (the compression into the packing space). A
/// spheroid of aspect ratio `A` with the volume of a sphere of radius `r` (semi-axes
/// `r A^(2/3)`, `r A^(−1/3)`, [`spheroid`]) is the image of the sphere of radius
/// `ρ = r A^(−1/3)`.
pub fn stretch(p: Vec3, u: Vec3, f: Real) -> Vec3 {
    p + (f - 1.0) * u.dot(p) * u
}

/// Lower and upper corner of the axis-aligned box bounding the preimage `S_{1/A}(V)` of the
/// vessel under the stretch [`stretch`] by `A` along `u`. The map `L = S_{1/A}` is linear; for
/// the cylinder (disc of radius `R` at heights `0..H`) coordinate `i` of the image spans
/// `L_i3 z ± R √(L_i1² + L_i2²)` over `z ∈ {0, H}`, for the box the image of its eight corners.
pub fn preimage_bounds(vessel: &Vessel, u: Vec3, a: Real) -> (Vec3, Vec3) {
    let col = |e: Vec3| stretch(e, u, 1.0 / a);
    let (lx, ly, lz) = (col(Vec3::X), col(Vec3::Y), col(Vec3::Z));
    match *vessel {
        Vessel::Cylinder {
            diameter_m,
            height_m,
        } => {
            let r = 0.5 * diameter_m;
            let half = Vec3::new(
                (lx.x * lx.x + ly.x * ly.x).sqrt(),
                (lx.y * lx.y + ly.y * ly.y).sqrt(),
                (lx.z * lx.z + ly.z * ly.z).sqrt(),
            ) * r;
            let top = lz * height_m;
            (Vec3::ZERO.min(top) - half, Vec3::ZERO.max(top) + half)
        }
        Vessel::Box { size_m } => {
            let mut lo = Vec3::splat(Real::INFINITY);
            let mut hi = Vec3::splat(Real::NEG_INFINITY);
            for k in 0..8 {
                let c = Vec3::new(
                    if k & 1 == 1 { size_m[0] } else { 0.0 },
                    if k & 2 == 2 { size_m[1] } else { 0.0 },
                    if k & 4 == 4 { size_m[2] } else { 0.0 },
                );
                let q = stretch(c, u, 1.0 / a);
                lo = lo.min(q);
                hi = hi.max(q);
            }
            (lo, hi)
        }
    }
}

/// Step 1a: the drawn seeds. For each mineral, diameters uniform in `[D_min, D_max]` are drawn
/// (stream `rng_stream(seed, 100 + m)`) until the mineral's seed volume reaches
/// `weight_m · SEED_FILL · volume` (the last seed is kept when that brings the volume closer to
/// the target). Returns `(drawn radius, mineral)` in drawing order.
fn draw_seeds(rock: &Rock, weights: &[Real], volume: Real, seed: u64) -> Vec<(Real, u32)> {
    let mut list: Vec<(Real, u32)> = Vec::new();
    for (m, min) in rock.minerals.iter().enumerate() {
        let target = weights[m] * SEED_FILL * volume;
        let mut rng = rng_stream(seed, 100 + m as u64);
        let mut vol = 0.0;
        loop {
            let d = if min.seed_diameter_max > min.seed_diameter_min {
                rng.random_range(min.seed_diameter_min..=min.seed_diameter_max)
            } else {
                min.seed_diameter_min
            };
            let sv = PI * d.powi(3) / 6.0;
            if vol + sv > target && (vol + sv - target) > (target - vol) {
                break;
            }
            list.push((0.5 * d, m as u32));
            vol += sv;
            if vol >= target {
                break;
            }
        }
    }
    list
}

/// Step 1: distribute the grain seeds as a packing (Zhao et al. 2021 step 1: Potyondy's material
/// genesis at the seed scale). Seeds are drawn ([`draw_seeds`]) and packed together
/// ([`crate::genesis::pack_spheres`], stream `rng_stream(seed, 99)`, the rock's packing modulus
/// divided by [`crate::genesis::SOFT_MODULUS_RATIO`] and its isotropic stress): a frictionless
/// jammed packing, every seed scaled by the same factor `s` (about 0.8), so a seed of drawn
/// diameter `D` ends as a seed of equivalent diameter `s D` and its grain, once the gap balls
/// are grown into (about `1/s³` of its seed's volume), is about `D` across again. How the seeds
/// are packed depends on the shapes ([`seed_packing_for`]):
///
/// * [`SeedPacking::Spheres`] and [`SeedPacking::SpheresThenSpheroids`]: the drawn volume is
///   that of the vessel `V`, the spheres are packed in the vessel and each replaced by the
///   spheroid of its mineral's shape and of its volume ([`spheroid`]).
/// * [`SeedPacking::AlignedSpheroids`] (common aspect ratio `A`, axis `u`): the packing space is
///   the box `B` covering the preimage `S_{1/A}(V)` ([`preimage_bounds`]) widened on every side
///   by the largest drawn seed diameter in that space, `D_max A^(−1/3)`; the drawn volume is
///   that of its image, `A |B|`; spheres of radii `r A^(−1/3)` are packed in `B` and their
///   centres mapped by `S_A` ([`stretch`]): a packed sphere of radius `ρ = s r A^(−1/3)` becomes
///   the spheroid of equivalent radius `s r`, semi-axes `A ρ` and `ρ`. The returned seeds
///   include those outside the vessel; [`apply_texture`](crate::apply_texture) keeps the ones
///   whose spheroid holds a particle centre.
///
/// `weights` are the per-mineral seed-volume targets (the volume fractions, possibly corrected by
/// [`crate::apply_texture`]).
pub fn place_seeds(
    rock: &Rock,
    vessel: &Vessel,
    shapes: &[GrainShape],
    weights: &[Real],
    seed: u64,
) -> Result<SeedPlacement> {
    check_seeds_fit(rock, vessel)?;
    let (packing, map) = seed_packing_for(shapes);
    // Packing space, its offset from the specimen's frame, the common stretch.
    let (space, offset, stretch_by) = match map {
        Some((a, u)) => {
            let margin = rock
                .minerals
                .iter()
                .map(|m| m.seed_diameter_max)
                .fold(0.0, Real::max)
                * a.powf(-1.0 / 3.0);
            let (lo, hi) = preimage_bounds(vessel, u, a);
            let size = hi - lo + Vec3::splat(2.0 * margin);
            (
                Vessel::Box {
                    size_m: size.to_array(),
                },
                lo - Vec3::splat(margin),
                Some((a, u)),
            )
        }
        None => (*vessel, Vec3::ZERO, None),
    };
    let a = stretch_by.map_or(1.0, |x| x.0);
    let list = draw_seeds(rock, weights, a * space.volume(), seed);
    if list.is_empty() {
        return Ok(SeedPlacement {
            seeds: Vec::new(),
            scale: 1.0,
            converged: true,
            packing,
        });
    }
    let shrink = a.powf(-1.0 / 3.0);
    let radii: Vec<Real> = list.iter().map(|x| x.0 * shrink).collect();
    let mut rng = rng_stream(seed, 99);
    let packed = crate::genesis::pack_spheres(
        &radii,
        &space,
        rock.packing.effective_modulus / crate::genesis::SOFT_MODULUS_RATIO,
        rock.packing.isotropic_stress,
        &mut rng,
    )?;
    let seeds = list
        .iter()
        .zip(packed.pos.iter().zip(&packed.radius))
        .map(|(&(_, m), (&p, &rho))| {
            let (centre, r) = match stretch_by {
                Some((a, u)) => (stretch(p + offset, u, a), rho / shrink),
                None => (p, rho),
            };
            let (axis, long, short) = spheroid(&shapes[m as usize], r);
            Seed {
                centre,
                radius: r,
                mineral: m,
                axis,
                a: long,
                b: short,
            }
        })
        .collect();
    Ok(SeedPlacement {
        seeds,
        scale: packed.scale,
        converged: packed.converged,
        packing,
    })
}

/// The seeds that hold a grain: those of `seeds` whose index appears in `grain` (a mask,
/// [`mask`]), in their order, and `grain` renumbered to them. Seeds of
/// [`SeedPacking::AlignedSpheroids`] outside the specimen hold no particle centre and go.
pub fn keep_seeds_with_particles(seeds: &[Seed], grain: &mut [u32]) -> Vec<Seed> {
    let mut used = vec![false; seeds.len()];
    for &g in grain.iter() {
        if g != NO_GRAIN {
            used[g as usize] = true;
        }
    }
    let mut new_id = vec![NO_GRAIN; seeds.len()];
    let mut kept = Vec::new();
    for (k, s) in seeds.iter().enumerate() {
        if used[k] {
            new_id[k] = kept.len() as u32;
            kept.push(*s);
        }
    }
    for g in grain.iter_mut() {
        if *g != NO_GRAIN {
            *g = new_id[*g as usize];
        }
    }
    kept
}

/// The grain seeds of [`place_seeds`] and how their packing went.
#[derive(Debug, Clone, PartialEq)]
pub struct SeedPlacement {
    /// The seeds (index = grain id).
    pub seeds: Vec<Seed>,
    /// Packed / drawn seed radius (equivalent radius; the same for every seed).
    pub scale: Real,
    /// Whether the seed packing's radius servo met its criteria.
    pub converged: bool,
    /// How the seeds were packed.
    pub packing: SeedPacking,
}

/// Step 3: each particle centre inside one or more spheroids joins the grain (seed index) whose
/// normalised distance [`Seed::normalised_distance`] is smallest (ties: lowest index); others are
/// gap balls ([`NO_GRAIN`]).
pub fn mask(seeds: &[Seed], pos: &[Vec3]) -> Vec<u32> {
    use rayon::prelude::*;
    pos.par_iter()
        .map(|&p| {
            let mut best = (1.0 + 1e-12, NO_GRAIN);
            for (g, s) in seeds.iter().enumerate() {
                if (p - s.centre).length_squared() > s.a * s.a {
                    continue;
                }
                let d = s.normalised_distance(p);
                if d <= 1.0 && d < best.0 {
                    best = (d, g as u32);
                }
            }
            best.1
        })
        .collect()
}

/// Step 4: growth. Rounds of synchronous updates: every gap ball touching at least one grain
/// particle (in `pairs`) joins the grain with the most contacts to it, ties to the lowest grain
/// id, using the assignment at the start of the round. Repeats until no gap ball changes. Gap balls
/// with no path to any grain (isolated clusters) join the grain whose seed spheroid is nearest in
/// normalised distance (ties: lowest id). Returns the number of growth rounds.
pub fn grow(grain: &mut [u32], pairs: &[[u32; 2]], seeds: &[Seed], pos: &[Vec3]) -> usize {
    grow_rounds(grain, pairs, seeds, pos, false)
}

/// Step 4, [`crate::rock::GrowthRule::NormalisedDistance`]: rounds as in [`grow`], but a gap ball
/// joins the touching grain whose seed spheroid is nearest in normalised distance
/// `d = (qx/a)² + (q⊥/b)²` (ties: lowest grain id). Returns the number of growth rounds.
pub fn grow_by_normalised_distance(
    grain: &mut [u32],
    pairs: &[[u32; 2]],
    seeds: &[Seed],
    pos: &[Vec3],
) -> usize {
    grow_rounds(grain, pairs, seeds, pos, true)
}

fn grow_rounds(
    grain: &mut [u32],
    pairs: &[[u32; 2]],
    seeds: &[Seed],
    pos: &[Vec3],
    by_distance: bool,
) -> usize {
    let n = grain.len();
    let mut offs = vec![0u32; n + 1];
    for p in pairs {
        offs[p[0] as usize + 1] += 1;
        offs[p[1] as usize + 1] += 1;
    }
    for i in 0..n {
        offs[i + 1] += offs[i];
    }
    let mut adj = vec![0u32; offs[n] as usize];
    let mut fill: Vec<u32> = offs[..n].to_vec();
    for p in pairs {
        adj[fill[p[0] as usize] as usize] = p[1];
        fill[p[0] as usize] += 1;
        adj[fill[p[1] as usize] as usize] = p[0];
        fill[p[1] as usize] += 1;
    }
    let mut rounds = 0;
    let mut counts: Vec<(u32, u32)> = Vec::new();
    loop {
        let mut changes: Vec<(usize, u32)> = Vec::new();
        for i in 0..n {
            if grain[i] != NO_GRAIN {
                continue;
            }
            counts.clear();
            for &j in &adj[offs[i] as usize..offs[i + 1] as usize] {
                let g = grain[j as usize];
                if g == NO_GRAIN {
                    continue;
                }
                match counts.iter_mut().find(|c| c.0 == g) {
                    Some(c) => c.1 += 1,
                    None => counts.push((g, 1)),
                }
            }
            let best = if by_distance {
                counts
                    .iter()
                    .map(|&(g, _)| (seeds[g as usize].normalised_distance(pos[i]), g))
                    .min_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)))
                    .map(|x| x.1)
            } else {
                counts
                    .iter()
                    .copied()
                    .max_by(|a, b| a.1.cmp(&b.1).then(b.0.cmp(&a.0)))
                    .map(|x| x.0)
            };
            if let Some(g) = best {
                changes.push((i, g));
            }
        }
        if changes.is_empty() {
            break;
        }
        rounds += 1;
        for (i, g) in changes {
            grain[i] = g;
        }
    }
    for i in 0..n {
        if grain[i] == NO_GRAIN && !seeds.is_empty() {
            let mut best = (Real::INFINITY, 0u32);
            for (g, s) in seeds.iter().enumerate() {
                let d = s.normalised_distance(pos[i]);
                if d < best.0 {
                    best = (d, g as u32);
                }
            }
            grain[i] = best.1;
        }
    }
    rounds
}

/// Step 4, [`crate::rock::GrowthRule::ContactOrder`]: sweeps over `pairs` in their order; a
/// pair of a grain particle and a gap ball gives the gap ball that grain at once. Sweeps repeat
/// until none changes; gap balls with no path to a grain then join the nearest seed as in
/// [`grow`]. Returns the number of sweeps that changed something.
pub fn grow_in_contact_order(
    grain: &mut [u32],
    pairs: &[[u32; 2]],
    seeds: &[Seed],
    pos: &[Vec3],
) -> usize {
    let mut sweeps = 0;
    loop {
        let mut changed = false;
        for &[i, j] in pairs {
            let (i, j) = (i as usize, j as usize);
            if grain[i] != NO_GRAIN && grain[j] == NO_GRAIN {
                grain[j] = grain[i];
                changed = true;
            } else if grain[j] != NO_GRAIN && grain[i] == NO_GRAIN {
                grain[i] = grain[j];
                changed = true;
            }
        }
        if !changed {
            break;
        }
        sweeps += 1;
    }
    // Isolated gap balls: the nearest seed, as in `grow` (no pair left to change anything).
    sweeps + grow(grain, &[], seeds, pos)
}

/// What a contact class is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum ClassKind {
    /// Contact inside a grain of this mineral (flat joint, the mineral's own properties).
    IntraGrain {
        /// Mineral index.
        mineral: u32,
    },
    /// Grain boundary between minerals `m1 ≤ m2` (parallel bond with β̄ = 0, mixed properties).
    Boundary {
        /// Lower mineral index.
        m1: u32,
        /// Higher (or equal) mineral index.
        m2: u32,
    },
}

/// A contact class (step 5): tag, name, kind and its micro-parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContactClass {
    /// Tag stored on each bonded contact.
    pub tag: u32,
    /// `intra:Pl`, `boundary:Pl-Kfs`, ...
    pub name: String,
    /// Kind.
    pub kind: ClassKind,
    /// Micro-parameters (own for intra-grain, Eq. 7–8 for boundaries).
    pub params: MicroParams,
}

/// Tag of the boundary class of minerals `{m1, m2}` among `s` minerals: `s + index` of the pair in
/// the upper triangle in row order (`(0,0), (0,1), …, (0,s−1), (1,1), …`).
pub fn boundary_tag(s: usize, m1: u32, m2: u32) -> u32 {
    let (a, b) = (m1.min(m2) as usize, m1.max(m2) as usize);
    (s + row_offset(s, a) + (b - a)) as u32
}

fn row_offset(s: usize, a: usize) -> usize {
    (0..a).map(|r| s - r).sum()
}

/// The `S + S(S+1)/2` contact classes of a rock: tags `0..S` intra-grain per mineral, then the
/// boundary pairs in upper-triangle row order ([`boundary_tag`]).
pub fn contact_classes(rock: &Rock) -> Vec<ContactClass> {
    let s = rock.minerals.len();
    let mut v = Vec::new();
    for (m, min) in rock.minerals.iter().enumerate() {
        v.push(ContactClass {
            tag: m as u32,
            name: format!("intra:{}", min.abbreviation),
            kind: ClassKind::IntraGrain { mineral: m as u32 },
            params: min.micro,
        });
    }
    for a in 0..s {
        for b in a..s {
            v.push(ContactClass {
                tag: boundary_tag(s, a as u32, b as u32),
                name: format!(
                    "boundary:{}-{}",
                    rock.minerals[a].abbreviation, rock.minerals[b].abbreviation
                ),
                kind: ClassKind::Boundary {
                    m1: a as u32,
                    m2: b as u32,
                },
                params: boundary_params(
                    &rock.minerals[a].micro,
                    &rock.minerals[b].micro,
                    &rock.attenuation,
                ),
            });
        }
    }
    v
}

/// Step 5–6: the bond of one contact. Same grain → flat joint of the mineral (`E_b`, `k_b`, μ_c,
/// `σ_t,b`, `C_b`, `φ_b`; `N_r`, `N_α` and radius multiplier of `layout`, by default the paper's
/// 1, 3 and 1; bonded); different grains → linear parallel bond with moment contribution 0,
/// radius multiplier of `layout` (default 1), the boundary class's
/// mixed properties, and a linear part at the mixed `E_c`, `k_c`, μ. Returns the bond and its tag.
#[allow(clippy::too_many_arguments)]
pub fn bond_for(
    classes: &[ContactClass],
    layout: &crate::rock::BondLayout,
    s: usize,
    (gi, gj): (u32, u32),
    (mi, mj): (u32, u32),
    (ri, rj): (Real, Real),
    (massi, massj): (Real, Real),
) -> Result<(gtm_sim::BondChoice, u32)> {
    if gi == gj {
        let c = &classes[mi as usize];
        let p = &c.params;
        let fj = FlatJointParams::ball_ball(
            &gtm_contact::FlatJointProperties {
                modulus_pa: p.bond_modulus,
                stiffness_ratio: p.bond_kratio,
                radius_multiplier: layout.flat_joint_radius_multiplier,
                friction: p.friction,
                strength: BondStrength::new(p.tensile_strength, p.cohesion, p.friction_angle)?,
                radial_elements: layout.flat_joint_nr as u16,
                circumferential_elements: layout.flat_joint_nalpha as u16,
                microstructure: Microstructure::Bonded,
            },
            ri,
            rj,
        )?;
        Ok((gtm_sim::BondChoice::FlatJoint(fj), c.tag))
    } else {
        let tag = boundary_tag(s, mi, mj);
        let c = &classes[tag as usize];
        let p = &c.params;
        let cm = ContactMaterial {
            effective_modulus: p.contact_modulus,
            stiffness_ratio: p.contact_kratio,
            friction: p.friction,
            normal_damping_ratio: 0.0,
            shear_damping_ratio: 0.0,
        };
        let lin = LinearParams::ball_ball(&cm, ri, rj, massi, massj);
        let pb = ParallelBondParams::ball_ball(
            lin,
            &gtm_contact::ParallelBondProperties {
                modulus_pa: p.bond_modulus,
                stiffness_ratio: p.bond_kratio,
                radius_multiplier: layout.parallel_bond_radius_multiplier,
                moment_factor: 0.0,
                strength: BondStrength::new(p.tensile_strength, p.cohesion, p.friction_angle)?,
            },
            ri,
            rj,
        )?;
        Ok((gtm_sim::BondChoice::ParallelBond(pb), tag))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rock::LAC_DU_BONNET_RON;

    #[test]
    fn the_largest_seeds_must_fit_in_the_smallest_extent() {
        let rock = Rock::from_ron_str(LAC_DU_BONNET_RON, "ldb").unwrap();
        let cylinder = |d: Real, h: Real| Vessel::Cylinder {
            diameter_m: d,
            height_m: h,
        };
        // The largest seeds of Lac du Bonnet are 6 mm (mineral 0).
        assert!(oversized_seeds(&rock, &cylinder(6e-3, 12e-3)).is_none());
        assert!(check_seeds_fit(&rock, &cylinder(10e-3, 6e-3)).is_ok());
        let (k, m) = oversized_seeds(&rock, &cylinder(10e-3, 5e-3)).unwrap();
        assert_eq!((k, m.seed_diameter_max), (0, 6e-3));
        let e = check_seeds_fit(&rock, &cylinder(5e-3, 10e-3))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("minerals[0].seed_diameter_max_mm") && e.contains("smallest extent 5 mm"),
            "{e}"
        );
    }

    fn shapes(ar: &[Real], dip_direction: &[Real], dip: Real) -> Vec<GrainShape> {
        ar.iter()
            .zip(dip_direction)
            .map(|(&aspect_ratio, &dip_direction)| GrainShape {
                aspect_ratio,
                dip_direction,
                dip_angle: dip,
            })
            .collect()
    }

    /// Pairs of seeds whose spheroids share a point that lies `depth` inside both in normalised
    /// distance (`d ≤ 1 − depth`), sought on 2,000 points of the segment between their centres
    /// (two spheroids of one shape and axis are affine images of two spheres, so if they
    /// overlap their common part meets that segment; for other pairs the segment is a sample).
    fn overlapping_pairs(seeds: &[Seed], depth: Real) -> usize {
        let mut n = 0;
        for (i, s) in seeds.iter().enumerate() {
            for t in &seeds[i + 1..] {
                if (s.centre - t.centre).length() > s.a + t.a {
                    continue;
                }
                let hit = (0..=2000).any(|k| {
                    let p = s.centre + (t.centre - s.centre) * (k as Real / 2000.0);
                    s.normalised_distance(p) <= 1.0 - depth
                        && t.normalised_distance(p) <= 1.0 - depth
                });
                n += hit as usize;
            }
        }
        n
    }

    #[test]
    fn one_shape_for_every_mineral_gives_one_stretch() {
        let (k, m) = seed_packing_for(&shapes(&[1.0, 1.0], &[0.0, 0.7], 0.2));
        assert_eq!((k, m), (SeedPacking::Spheres, None));
        let (k, m) = seed_packing_for(&shapes(&[2.0, 2.0], &[0.7, 0.7], 0.2));
        assert_eq!(k, SeedPacking::AlignedSpheroids);
        let (a, u) = m.unwrap();
        assert_eq!(a, 2.0);
        assert!((u - spheroid(&shapes(&[2.0], &[0.7], 0.2)[0], 1.0).0).length() < 1e-15);
        for (ar, dd) in [
            ([2.0, 3.0], [0.7, 0.7]),
            ([2.0, 2.0], [0.7, 0.8]),
            ([1.0, 2.0], [0.0, 0.0]),
        ] {
            assert_eq!(
                seed_packing_for(&shapes(&ar, &dd, 0.2)),
                (SeedPacking::SpheresThenSpheroids, None),
                "{ar:?} {dd:?}"
            );
        }
        // The stretch by A and by 1/A are inverse; a unit sphere's point on the axis goes to A.
        let u = Vec3::new(0.6, 0.0, -0.8);
        let p = Vec3::new(0.3, -1.2, 2.0);
        assert!((stretch(stretch(p, u, 3.0), u, 1.0 / 3.0) - p).length() < 1e-15);
        assert!((stretch(u, u, 3.0) - 3.0 * u).length() < 1e-15);
        let w = Vec3::new(0.8, 0.0, 0.6);
        assert!((stretch(w, u, 3.0) - w).length() < 1e-15);
    }

    #[test]
    fn preimage_bounds_hold_the_compressed_vessel_tightly() {
        let u = spheroid(&shapes(&[3.0], &[0.4], 0.6)[0], 1.0).0;
        let mut rng = rng_stream(3, 0);
        for vessel in [
            Vessel::Cylinder {
                diameter_m: 0.025,
                height_m: 0.05,
            },
            Vessel::Box {
                size_m: [0.01, 0.02, 0.03],
            },
        ] {
            let (lo, hi) = preimage_bounds(&vessel, u, 3.0);
            let (mut min, mut max) = (Vec3::splat(Real::INFINITY), Vec3::splat(-Real::INFINITY));
            for _ in 0..20_000 {
                let q = stretch(vessel.random_point(0.0, &mut rng), u, 1.0 / 3.0);
                assert!(q.cmpge(lo - Vec3::splat(1e-15)).all(), "{q} below {lo}");
                assert!(q.cmple(hi + Vec3::splat(1e-15)).all(), "{q} above {hi}");
                (min, max) = (min.min(q), max.max(q));
            }
            // Tight: the samples reach within 5 % of the extent on every side.
            let ext = hi - lo;
            assert!(
                ((min - lo) / ext).max_element() < 0.05,
                "{vessel:?} {min} {lo}"
            );
            assert!(
                ((hi - max) / ext).max_element() < 0.05,
                "{vessel:?} {max} {hi}"
            );
        }
    }

    /// The affine seed packing: every seed is a spheroid of the requested aspect ratio and axis
    /// with the volume of its sphere, the spheroids do not overlap (by more than 1 % in
    /// normalised distance), and they fill the vessel as
    /// densely as the sphere packing fills its space (0.5–0.7). The same seeds as spheres
    /// replaced by spheroids (a second mineral's axis turned by 0.01 rad, so there is no common
    /// stretch) overlap along their long axes.
    #[test]
    fn aligned_seed_packing_gives_spheroids_that_do_not_overlap() {
        let rock = Rock::from_ron_str(LAC_DU_BONNET_RON, "ldb").unwrap();
        let vessel = Vessel::Box {
            size_m: [0.012, 0.012, 0.012],
        };
        let weights: Vec<Real> = rock.minerals.iter().map(|m| m.volume_fraction).collect();
        let (dd, dip) = (0.4, 0.6);
        let sh = shapes(&[3.0; 4], &[dd; 4], dip);
        let pl = place_seeds(&rock, &vessel, &sh, &weights, 5).unwrap();
        assert_eq!(pl.packing, SeedPacking::AlignedSpheroids);
        assert!(pl.seeds.len() > 30, "{}", pl.seeds.len());
        let u = spheroid(&sh[0], 1.0).0;
        for s in &pl.seeds {
            assert!((s.a / s.b - 3.0).abs() < 1e-12);
            assert!((s.a * s.b * s.b / s.radius.powi(3) - 1.0).abs() < 1e-12);
            assert!((s.axis - u).length() < 1e-15);
        }
        // The jammed packing's contacts overlap by 1e-4 to 1e-3 of a radius (σ0 at E*/50, force
        // chains): none deeper than 1 % in normalised distance.
        assert_eq!(overlapping_pairs(&pl.seeds, 0.01), 0);
        let mut rng = rng_stream(4, 0);
        let inside = (0..20_000)
            .filter(|_| {
                let p = vessel.random_point(0.0, &mut rng);
                pl.seeds.iter().any(|s| s.normalised_distance(p) <= 1.0)
            })
            .count() as Real
            / 20_000.0;
        assert!((0.5..0.7).contains(&inside), "covered {inside}");
        assert!((0.6..1.0).contains(&pl.scale), "{}", pl.scale);
        // Seeds beyond the vessel: the packing space covers its preimage with a margin.
        assert!(pl.seeds.iter().any(|s| !vessel.contains(s.centre)));

        let mut mixed = sh.clone();
        mixed[1].dip_direction += 0.01;
        let sp = place_seeds(&rock, &vessel, &mixed, &weights, 5).unwrap();
        assert_eq!(sp.packing, SeedPacking::SpheresThenSpheroids);
        assert!(sp.seeds.iter().all(|s| vessel.contains(s.centre)));
        let n = overlapping_pairs(&sp.seeds, 0.1);
        assert!(n > sp.seeds.len() / 4, "{n} of {} seeds", sp.seeds.len());
    }

    #[test]
    fn seeds_without_particles_go_and_the_grains_are_renumbered() {
        let mk = |x: Real| Seed {
            centre: Vec3::new(x, 0.0, 0.0),
            radius: 1.0,
            mineral: x as u32,
            axis: Vec3::X,
            a: 1.0,
            b: 1.0,
        };
        let seeds = [mk(0.0), mk(1.0), mk(2.0), mk(3.0)];
        let mut grain = vec![3, NO_GRAIN, 1, 3, 1];
        let kept = keep_seeds_with_particles(&seeds, &mut grain);
        assert_eq!(kept, vec![seeds[1], seeds[3]]);
        assert_eq!(grain, vec![1, NO_GRAIN, 0, 1, 0]);
    }

    #[test]
    fn spheroid_keeps_volume_and_axis() {
        for ar in [1.0, 2.0, 3.0] {
            let sh = GrainShape {
                aspect_ratio: ar,
                dip_direction: 0.3,
                dip_angle: 0.7,
            };
            let (u, a, b) = spheroid(&sh, 1.0);
            assert!((a * b * b - 1.0).abs() < 1e-12, "volume");
            assert!((a / b - ar).abs() < 1e-12, "aspect ratio");
            assert!((u.length() - 1.0).abs() < 1e-12);
            // Rz(0.3) Ry(0.7) applied to x.
            let (sz, cz) = (0.3f64).sin_cos();
            let (sy, cy) = (0.7f64).sin_cos();
            let ry = [[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]];
            let rz = [[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]];
            let ryx = [ry[0][0], ry[1][0], ry[2][0]];
            let w: Vec<Real> = (0..3)
                .map(|i| (0..3).map(|k| rz[i][k] * ryx[k]).sum())
                .collect();
            assert!((u - Vec3::new(w[0], w[1], w[2])).length() < 1e-12);
        }
    }

    #[test]
    fn ellipsoid_membership_uses_the_transpose() {
        let sh = GrainShape {
            aspect_ratio: 8.0,
            dip_direction: 0.5 * PI, // long axis along +y
            dip_angle: 0.0,
        };
        let (axis, a, b) = spheroid(&sh, 1.0);
        let s = Seed {
            centre: Vec3::ZERO,
            radius: 1.0,
            mineral: 0,
            axis,
            a,
            b,
        };
        assert!((a - 4.0).abs() < 1e-12 && (b - 0.5).abs() < 1e-12);
        assert!(s.normalised_distance(Vec3::new(0.0, 3.9, 0.0)) < 1.0);
        assert!(s.normalised_distance(Vec3::new(3.9, 0.0, 0.0)) > 1.0);
        assert!(s.normalised_distance(Vec3::new(0.0, 0.0, 0.6)) > 1.0);
        assert!((s.normalised_distance(Vec3::new(0.0, 0.0, 0.5)) - 1.0).abs() < 1e-12);
        // Dip 90 deg: vertical axis.
        let (u, _, _) = spheroid(
            &GrainShape {
                aspect_ratio: 2.0,
                dip_direction: 0.0,
                dip_angle: 0.5 * PI,
            },
            1.0,
        );
        assert!((u.z.abs() - 1.0).abs() < 1e-12);
    }

    #[test]
    fn overlap_goes_to_smallest_normalised_distance() {
        let mk = |c: Vec3, r: Real| Seed {
            centre: c,
            radius: r,
            mineral: 0,
            axis: Vec3::X,
            a: r,
            b: r,
        };
        let seeds = [mk(Vec3::ZERO, 1.0), mk(Vec3::new(1.5, 0.0, 0.0), 1.0)];
        let g = mask(
            &seeds,
            &[
                Vec3::new(0.7, 0.0, 0.0),
                Vec3::new(0.8, 0.0, 0.0),
                Vec3::new(5.0, 0.0, 0.0),
            ],
        );
        assert_eq!(g, vec![0, 1, NO_GRAIN]);
    }

    #[test]
    fn growth_most_contacts_then_lowest_id() {
        // Chain 0(g0) - 2 - 1(g1), plus 3 touching 2 and 4(g1): 2 has one contact each -> g0;
        // 3 touches 2 (gap) and 4 (g1) -> g1 in round 1.
        let mut g = vec![0, 1, NO_GRAIN, NO_GRAIN, 1, NO_GRAIN];
        let pairs = [[0, 2], [1, 2], [2, 3], [3, 4], [3, 1]];
        let mk = |c: Vec3| Seed {
            centre: c,
            radius: 1.0,
            mineral: 0,
            axis: Vec3::X,
            a: 1.0,
            b: 1.0,
        };
        let seeds = [mk(Vec3::ZERO), mk(Vec3::new(10.0, 0.0, 0.0))];
        let pos = vec![Vec3::ZERO; 5]
            .into_iter()
            .chain([Vec3::new(9.0, 0.0, 0.0)])
            .collect::<Vec<_>>();
        let rounds = grow(&mut g, &pairs, &seeds, &pos);
        assert_eq!(g[2], 0, "tie -> lowest id");
        assert_eq!(g[3], 1, "two contacts to grain 1");
        assert_eq!(g[5], 1, "isolated -> nearest seed");
        assert_eq!(rounds, 1);
    }

    #[test]
    fn contact_order_growth_passes_a_grain_on_within_a_sweep() {
        // Chain 0(g0) - 1 - 2 - 3(g1): in pair order (0,1), (1,2), (2,3) grain 0 reaches 1 and
        // then 2 in the first sweep; the majority rule splits the chain instead.
        let mk = |c: Vec3| Seed {
            centre: c,
            radius: 1.0,
            mineral: 0,
            axis: Vec3::X,
            a: 1.0,
            b: 1.0,
        };
        let seeds = [mk(Vec3::ZERO), mk(Vec3::new(3.0, 0.0, 0.0))];
        let pos: Vec<Vec3> = (0..4).map(|k| Vec3::new(k as Real, 0.0, 0.0)).collect();
        let pairs = [[0, 1], [1, 2], [2, 3]];
        let mut g = vec![0, NO_GRAIN, NO_GRAIN, 1];
        let sweeps = grow_in_contact_order(&mut g, &pairs, &seeds, &pos);
        assert_eq!(g, vec![0, 0, 0, 1]);
        assert_eq!(sweeps, 1);
        let mut m = vec![0, NO_GRAIN, NO_GRAIN, 1];
        grow(&mut m, &pairs, &seeds, &pos);
        assert_eq!(m, vec![0, 0, 1, 1]);
    }

    #[test]
    fn normalised_distance_growth_follows_the_spheroids() {
        // Gap ball 2 touches grain 0 (twice) and grain 1 (once); it lies nearer seed 1 in
        // normalised distance: the majority rule gives grain 0, the distance rule grain 1.
        let mk = |c: Vec3, a: Real| Seed {
            centre: c,
            radius: 1.0,
            mineral: 0,
            axis: Vec3::X,
            a,
            b: 1.0,
        };
        let seeds = [mk(Vec3::ZERO, 1.0), mk(Vec3::new(4.0, 0.0, 0.0), 4.0)];
        let pos = vec![
            Vec3::ZERO,
            Vec3::new(4.0, 0.0, 0.0),
            Vec3::new(2.0, 0.0, 0.0),
            Vec3::new(0.5, 0.0, 0.0),
        ];
        let pairs = [[0, 2], [1, 2], [2, 3]];
        let mut m = vec![0, 1, NO_GRAIN, 0];
        grow(&mut m, &pairs, &seeds, &pos);
        assert_eq!(m[2], 0);
        let mut d = vec![0, 1, NO_GRAIN, 0];
        let rounds = grow_by_normalised_distance(&mut d, &pairs, &seeds, &pos);
        assert_eq!(d[2], 1);
        assert_eq!(rounds, 1);
    }

    #[test]
    fn classes_and_tags() {
        let rock = Rock::from_ron_str(LAC_DU_BONNET_RON, "ldb").unwrap();
        let c = contact_classes(&rock);
        assert_eq!(c.len(), 14);
        for (k, cl) in c.iter().enumerate() {
            assert_eq!(cl.tag as usize, k, "{}", cl.name);
        }
        assert_eq!(c[5].name, "boundary:Pl-Kfs");
        assert_eq!(boundary_tag(4, 1, 0), 5);
        assert_eq!(boundary_tag(4, 3, 3), 13);
        assert_eq!(boundary_tag(4, 2, 3), 12);
        assert_eq!(c[12].name, "boundary:Qz-Bt");
        assert!((c[12].params.contact_modulus - 42.61e9).abs() < 0.006e9);
    }
}
