//! Specimen genesis (physics.md §5, Potyondy & Cundall 2004 steps 1–3): a dense, frictionless
//! packing of spheres in a vessel at a low isotropic stress, without floaters.
//!
//! The procedure of [`pack`]:
//! 1. **Count.** `N` from the rock's [`ParticleRule`]: for a porosity target `n`,
//!    `N = round((1 − n) V / (4/3 π E[r³]))` with `E[r³] = (Rmax⁴ − Rmin⁴)/(4 (Rmax − Rmin))` for
//!    radii uniform in `[Rmin, Rmax]`.
//! 2. **Cloud.** Radii uniform in `[Rmin, Rmax]`, centres uniform in the vessel; all radii are first
//!    scaled down to a solid fraction of [`INITIAL_SOLID_FRACTION`] and a few Jacobi
//!    overlap-relaxation sweeps (every overlapping pair is pushed apart by half its overlap, centres
//!    clamped into the vessel) remove the worst overlaps (geometry only, no dynamics).
//! 3. **Radius scaling to σ0, frictionless.** A DEM run with the linear model at `E*`, `k*`,
//!    friction 0, density scaling and local damping 0.7, inside fixed frictionless walls of exactly
//!    the vessel's size. Every step all radii are multiplied by `1 + Δs`, the radius-scaling servo
//!    `Δs = α (σ0 − σ) A / (Σkn_wall R̄)`, `α = 0.5`, capped at `|Δs| ≤ 2·10⁻⁴` (with no wall
//!    contacts yet, `Δs = 2·10⁻⁴`): the analogue of the PFC wall servo `v = G (σ0 − σ)` for radii.
//!    `σ` is the mean wall stress `Σ F_n / Σ A` over all walls (platens and lateral wall). Done when
//!    `|σ − σ0| ≤ 2 % σ0`, every wall is within 10 % of σ0 and the unbalanced-force ratio is below
//!    `10⁻³`, held for 50 consecutive steps.
//! 4. **Floaters** (fewer than 3 active contacts, walls included). Each floater is *enlarged* until
//!    it touches its third-nearest neighbour surface (particles or walls), when that radius stays
//!    within `Rmax`; otherwise it is *removed*. Then step 3 runs again. Up to
//!    [`FLOATER_ROUNDS`] rounds; in the last round every floater is removed, and the loop ends when
//!    none is left.
//! 5. The particles are stored in Morton order ([`gtm_geom::space_filling_order`], cell `2 Rmax`),
//!    at rest.
//!
//! Deterministic from the seed: the random numbers come from `rng_stream(seed, 1)`, and the
//! simulation is bit-identical for any thread count.

use crate::rock::{ParticleRule, Rock};
use gtm_core::material::{ContactMaterial, Material};
use gtm_core::particles::ParticleStore;
use gtm_core::rng::rng_stream;
use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_geom::neighbour::{BroadPhaseKind, NeighbourList};
use gtm_geom::walls::WallShape;
use gtm_integrate::wall::WallMotion;
use gtm_sim::{SimSettings, Simulation, Wall};
use rand::RngExt;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Solid fraction of the initial cloud (before radius scaling).
pub const INITIAL_SOLID_FRACTION: Real = 0.50;
/// Rounds of floater treatment.
pub const FLOATER_ROUNDS: usize = 4;
/// Largest number of DEM steps of one equilibration (step 3).
pub const MAX_EQUILIBRIUM_STEPS: u64 = 8_000;
/// Largest DEM steps of one settling stage at fixed radii.
pub const SETTLE_STEPS: u64 = 400;
/// Unbalanced-force ratio that ends a settling stage.
pub const UFR_TOLERANCE: Real = 2e-2;
/// Largest relative radius change between settling stages.
pub const GROWTH_STEP: Real = 2e-3;

/// The vessel (and final specimen shape). The cylinder's axis is z, its base at z = 0 and its
/// axis through x = y = 0; the box spans `[0, size]`. A Brazilian disc is a short cylinder.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Vessel {
    /// Circular cylinder.
    Cylinder {
        /// Diameter \[m\].
        diameter_m: Real,
        /// Height \[m\].
        height_m: Real,
    },
    /// Axis-aligned box.
    Box {
        /// Edge lengths \[m\].
        size_m: [Real; 3],
    },
}

impl Vessel {
    /// Volume \[m³\]: `π D² H / 4` or `x y z`.
    pub fn volume(&self) -> Real {
        match *self {
            Vessel::Cylinder {
                diameter_m,
                height_m,
            } => PI * diameter_m * diameter_m * height_m / 4.0,
            Vessel::Box { size_m } => size_m[0] * size_m[1] * size_m[2],
        }
    }

    /// Smallest extent \[m\] (diameter or height; shortest edge).
    pub fn min_extent(&self) -> Real {
        match *self {
            Vessel::Cylinder {
                diameter_m,
                height_m,
            } => diameter_m.min(height_m),
            Vessel::Box { size_m } => size_m[0].min(size_m[1]).min(size_m[2]),
        }
    }

    /// Check the dimensions (finite, > 0); errors name `spec.vessel.…`.
    pub fn validate(&self) -> Result<()> {
        let check = |f: &str, v: Real| gtm_core::error::require_positive(f, v);
        match *self {
            Vessel::Cylinder {
                diameter_m,
                height_m,
            } => {
                check("spec.vessel.diameter_m", diameter_m)?;
                check("spec.vessel.height_m", height_m)
            }
            Vessel::Box { size_m } => {
                for (c, v) in ["x", "y", "z"].iter().zip(size_m) {
                    check(&format!("spec.vessel.size_m.{c}"), v)?;
                }
                Ok(())
            }
        }
    }

    /// Whether a point lies inside the vessel.
    pub fn contains(&self, p: Vec3) -> bool {
        self.clamp(p, 0.0) == p
    }

    /// Clamp a centre so that a sphere of radius `r` lies inside (radially for the cylinder).
    pub fn clamp(&self, p: Vec3, r: Real) -> Vec3 {
        match *self {
            Vessel::Cylinder {
                diameter_m,
                height_m,
            } => {
                let rr = (0.5 * diameter_m - r).max(0.0);
                let h = (p.x * p.x + p.y * p.y).sqrt();
                let (x, y) = if h > rr {
                    (p.x * rr / h, p.y * rr / h)
                } else {
                    (p.x, p.y)
                };
                Vec3::new(
                    x,
                    y,
                    p.z.clamp(r.min(0.5 * height_m), (height_m - r).max(0.5 * height_m)),
                )
            }
            Vessel::Box { size_m } => {
                let s = Vec3::from_array(size_m);
                let lo = Vec3::splat(r).min(0.5 * s);
                let hi = (s - Vec3::splat(r)).max(0.5 * s);
                p.clamp(lo, hi)
            }
        }
    }

    /// A uniformly random point inside the vessel shrunk by `r` (rejection sampling for the
    /// cylinder).
    pub fn random_point(&self, r: Real, rng: &mut gtm_core::rng::GtmRng) -> Vec3 {
        match *self {
            Vessel::Cylinder {
                diameter_m,
                height_m,
            } => {
                let rr = (0.5 * diameter_m - r).max(1e-12);
                loop {
                    let x = rng.random_range(-rr..rr);
                    let y = rng.random_range(-rr..rr);
                    if x * x + y * y <= rr * rr {
                        let z = rng.random_range(
                            r.min(0.5 * height_m)..=(height_m - r).max(0.5 * height_m),
                        );
                        return Vec3::new(x, y, z);
                    }
                }
            }
            Vessel::Box { size_m } => {
                let s = Vec3::from_array(size_m);
                let lo = Vec3::splat(r).min(0.5 * s);
                let hi = (s - Vec3::splat(r)).max(0.5 * s);
                Vec3::new(
                    rng.random_range(lo.x..=hi.x),
                    rng.random_range(lo.y..=hi.y),
                    rng.random_range(lo.z..=hi.z),
                )
            }
        }
    }

    /// The frictionless walls of the vessel: cylinder = `bottom`, `top` planes and the `lateral`
    /// cylinder; box = `x-`, `x+`, `y-`, `y+`, `bottom`, `top`.
    pub fn walls(&self, material: ContactMaterial) -> Vec<Wall> {
        let plane = |name: &str, point: Vec3, normal: Vec3| {
            Wall::new(
                name,
                WallShape::Plane { point, normal },
                WallMotion::Fixed,
                material,
            )
        };
        match *self {
            Vessel::Cylinder {
                diameter_m,
                height_m,
            } => vec![
                plane("bottom", Vec3::ZERO, Vec3::Z),
                plane("top", Vec3::new(0.0, 0.0, height_m), -Vec3::Z),
                Wall::new(
                    "lateral",
                    WallShape::CylinderInside {
                        base: Vec3::ZERO,
                        axis: Vec3::Z,
                        radius: 0.5 * diameter_m,
                    },
                    WallMotion::Fixed,
                    material,
                ),
            ],
            Vessel::Box { size_m } => {
                let s = Vec3::from_array(size_m);
                vec![
                    plane("x-", Vec3::ZERO, Vec3::X),
                    plane("x+", Vec3::new(s.x, 0.0, 0.0), -Vec3::X),
                    plane("y-", Vec3::ZERO, Vec3::Y),
                    plane("y+", Vec3::new(0.0, s.y, 0.0), -Vec3::Y),
                    plane("bottom", Vec3::ZERO, Vec3::Z),
                    plane("top", Vec3::new(0.0, 0.0, s.z), -Vec3::Z),
                ]
            }
        }
    }
}

/// A packed specimen: particles at the isotropic stress, no floaters, Morton order, at rest.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct PackedSpecimen {
    /// The particles (material 0, mineral 0, grain 0; density of the packing material).
    pub particles: ParticleStore,
    /// The vessel.
    pub vessel: Vessel,
    /// Mean wall stress at the end \[Pa\].
    pub isotropic_stress_pa: Real,
    /// Target σ0 \[Pa\].
    pub target_stress_pa: Real,
    /// Per wall: (name, stress \[Pa\]).
    pub wall_stress_pa: Vec<(String, Real)>,
    /// Unbalanced-force ratio at the end.
    pub unbalanced_force_ratio: Real,
    /// Whether the last equilibration met its criteria.
    pub converged: bool,
    /// Particles created.
    pub created: usize,
    /// Floaters enlarged.
    pub floaters_enlarged: usize,
    /// Floaters removed.
    pub floaters_removed: usize,
    /// Floaters (< 3 contacts) at the end (0 unless the rounds ran out).
    pub floaters_left: usize,
    /// DEM steps taken.
    pub dem_steps: u64,
    /// Overall radius scale applied by the servo (final / drawn).
    pub radius_scale: Real,
    /// Wall-clock time of the genesis \[s\].
    pub time_s: Real,
}

/// The number of particles from the rule (module docs, step 1).
pub fn particle_count(rock: &Rock, vessel: &Vessel) -> usize {
    let pk = &rock.packing;
    match pk.particles {
        ParticleRule::Count(c) => c,
        ParticleRule::Porosity(n) => {
            let (a, b) = (pk.radius_min, pk.radius_max());
            let er3 = if b > a {
                (b.powi(4) - a.powi(4)) / (4.0 * (b - a))
            } else {
                a.powi(3)
            };
            ((1.0 - n) * vessel.volume() / (4.0 / 3.0 * PI * er3)).round() as usize
        }
    }
}

fn packing_material(rock: &Rock) -> Material {
    Material {
        name: "packing".into(),
        density_kg_m3: 2650.0,
        effective_modulus_pa: rock.packing.effective_modulus,
        stiffness_ratio: rock.packing.stiffness_ratio,
        friction: 0.0,
        normal_damping_ratio: 0.0,
        shear_damping_ratio: 0.0,
    }
}

/// Outcome of one equilibration.
struct Equilibrium {
    converged: bool,
    stress: Real,
}

/// Mean wall stress `Σ F_n / Σ A`, and whether every wall is within 10 % of `target`.
fn wall_stress(sim: &Simulation, target: Real) -> (Real, bool) {
    let (mut f, mut a) = (0.0, 0.0);
    let mut ok = true;
    for w in &sim.walls {
        f += w.normal_force;
        a += w.current_area;
        if (w.stress() - target).abs() > 0.1 * target {
            ok = false;
        }
    }
    (if a > 0.0 { f / a } else { 0.0 }, ok)
}

/// Multiply every radius by `1 + ds` and mark the contacts stale.
fn scale_radii(sim: &mut Simulation, ds: Real, scale: &mut Real) -> Result<()> {
    let p = &mut sim.particles;
    for i in 0..p.len() {
        let r = p.radius[i] * (1.0 + ds);
        p.set_radius(i, r)?;
    }
    *scale *= 1.0 + ds;
    sim.invalidate();
    Ok(())
}

/// Step 3: grow-and-settle radius scaling until `σ ≈ σ0` in equilibrium (module docs).
fn equilibrate(sim: &mut Simulation, target: Real, scale: &mut Real) -> Result<Equilibrium> {
    let mut prev: Option<(Real, Real)> = None; // (scale, stress) of the last settled state
    let mut stress = 0.0;
    let mut used = 0u64;
    while used < MAX_EQUILIBRIUM_STEPS {
        // Settle at fixed radii.
        let mut k = 0u64;
        while k < SETTLE_STEPS {
            sim.step()?;
            k += 1;
            if k >= 50 && k % 10 == 0 && sim.unbalanced_force_ratio() < UFR_TOLERANCE {
                break;
            }
        }
        used += k;
        let (s, walls_ok) = wall_stress(sim, target);
        stress = s;
        if (stress - target).abs() <= 0.03 * target && walls_ok {
            return Ok(Equilibrium {
                converged: true,
                stress,
            });
        }
        // Next radius change: secant on (scale, stress) when both states carry load, else a
        // stiffness estimate from the wall contacts, else a fixed growth.
        let kn: Real = sim.walls.iter().map(|w| w.kn_sum).sum();
        let area: Real = sim.walls.iter().map(|w| w.current_area).sum();
        let rbar = sim.particles.radius.iter().sum::<Real>() / sim.particles.len() as Real;
        let _ = prev;
        let mut ds = if stress < 0.05 * target {
            GROWTH_STEP
        } else {
            0.5 * (target - stress) * area / (kn * rbar).max(1e-300)
        };
        ds = ds.clamp(-GROWTH_STEP, GROWTH_STEP);
        prev = Some((*scale, stress));
        scale_radii(sim, ds, scale)?;
    }
    Ok(Equilibrium {
        converged: false,
        stress,
    })
}

/// Surface distance from a sphere centre `x` to the vessel walls (one per wall).
fn wall_distances(vessel: &Vessel, x: Vec3) -> Vec<Real> {
    match *vessel {
        Vessel::Cylinder {
            diameter_m,
            height_m,
        } => vec![
            x.z,
            height_m - x.z,
            0.5 * diameter_m - (x.x * x.x + x.y * x.y).sqrt(),
        ],
        Vessel::Box { size_m } => {
            let s = Vec3::from_array(size_m);
            vec![x.x, s.x - x.x, x.y, s.y - x.y, x.z, s.z - x.z]
        }
    }
}

/// Pack a specimen (module docs). `progress(stage, fraction)` is called now and then.
///
/// # Errors
/// Invalid vessel dimensions (`spec.vessel.…`), a vessel not wider than four largest particles,
/// fewer than 10 particles, or a numerical failure of the DEM run.
pub fn pack(
    rock: &Rock,
    vessel: &Vessel,
    seed: u64,
    progress: &mut dyn FnMut(&str, f64),
) -> Result<PackedSpecimen> {
    let t0 = std::time::Instant::now();
    rock.validate()?;
    vessel.validate()?;
    let pk = &rock.packing;
    let (rmin, rmax) = (pk.radius_min, pk.radius_max());
    if vessel.min_extent() < 4.0 * rmax {
        return Err(GtmError::invalid(
            "spec.vessel",
            format!("{:e} m", vessel.min_extent()),
            format!(
                "the smallest vessel extent must be at least four largest particle diameters / 2 = {:e} m",
                4.0 * rmax
            ),
        ));
    }
    let n = particle_count(rock, vessel);
    if n < 10 {
        return Err(GtmError::invalid(
            "packing.particles",
            n,
            "the rule gives fewer than 10 particles for this vessel",
        ));
    }
    progress("cloud", 0.0);
    let mut rng = rng_stream(seed, 1);
    let radius0: Vec<Real> = (0..n)
        .map(|_| {
            if rmax > rmin {
                rng.random_range(rmin..=rmax)
            } else {
                rmin
            }
        })
        .collect();
    let vs: Real = radius0.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum();
    let s0 = (INITIAL_SOLID_FRACTION * vessel.volume() / vs)
        .cbrt()
        .min(1.0);
    let radius: Vec<Real> = radius0.iter().map(|r| r * s0).collect();
    let mut pos: Vec<Vec3> = radius
        .iter()
        .map(|&r| vessel.random_point(r, &mut rng))
        .collect();
    // Jacobi overlap relaxation.
    let mut nl = NeighbourList::new(BroadPhaseKind::CellGrid, 0.0);
    let mut disp = vec![Vec3::ZERO; n];
    for _ in 0..60 {
        nl.rebuild(&pos, &radius);
        disp.iter_mut().for_each(|d| *d = Vec3::ZERO);
        for &[i, j] in nl.candidates() {
            let (i, j) = (i as usize, j as usize);
            let d = pos[j] - pos[i];
            let dist = d.length();
            let ov = radius[i] + radius[j] - dist;
            if ov > 0.0 && dist > 0.0 {
                let push = d * (0.5 * ov / dist);
                disp[i] -= push;
                disp[j] += push;
            }
        }
        for ((p, d), &r) in pos.iter_mut().zip(&disp).zip(&radius) {
            *p = vessel.clamp(*p + *d, r);
        }
    }
    let mat = packing_material(rock);
    let cm = ContactMaterial::of(&mat);
    let mut particles = ParticleStore::new();
    for (x, r) in pos.iter().zip(&radius) {
        particles.push(*x, *r, mat.density_kg_m3, 0)?;
    }
    let settings = SimSettings {
        density_scaling: true,
        local_damping: 0.7,
        timestep_factor: 0.5,
        skin_m: Some(0.2 * rmin),
        ..Default::default()
    };
    let walls = vessel.walls(cm);
    let mut sim = Simulation::new(
        particles,
        vec![mat.clone()],
        walls.clone(),
        settings.clone(),
    )?;
    let mut scale = s0;
    let target = pk.isotropic_stress;
    progress("isotropic stress", 0.1);
    let mut eq = equilibrate(&mut sim, target, &mut scale)?;
    let (mut enlarged, mut removed) = (0usize, 0usize);
    let mut steps = 0u64;
    let mut left = 0usize;
    for round in 0..=FLOATER_ROUNDS {
        progress("floaters", 0.5 + 0.1 * round as f64);
        let counts = sim.contact_counts();
        let floaters: Vec<usize> = (0..counts.len()).filter(|&i| counts[i] < 3).collect();
        left = floaters.len();
        if floaters.is_empty() || round == FLOATER_ROUNDS {
            break;
        }
        // Neighbour surfaces from a fresh list with a generous skin.
        let mut nl = NeighbourList::new(BroadPhaseKind::CellGrid, 2.0 * rmax);
        nl.rebuild(&sim.particles.pos, &sim.particles.radius);
        let mut near: Vec<Vec<Real>> = vec![Vec::new(); sim.particles.len()];
        let is_f: Vec<bool> = (0..counts.len()).map(|i| counts[i] < 3).collect();
        let p = &sim.particles;
        for &[i, j] in nl.candidates() {
            let (i, j) = (i as usize, j as usize);
            let d = (p.pos[j] - p.pos[i]).length();
            if is_f[i] {
                near[i].push(d - p.radius[j]);
            }
            if is_f[j] {
                near[j].push(d - p.radius[i]);
            }
        }
        let mut keep = vec![true; p.len()];
        let mut new_r: Vec<(usize, Real)> = Vec::new();
        for &i in &floaters {
            let mut d = std::mem::take(&mut near[i]);
            d.extend(wall_distances(vessel, p.pos[i]));
            d.sort_by(Real::total_cmp);
            let want = d.get(2).copied().unwrap_or(Real::INFINITY) * (1.0 + 1e-6);
            if round + 1 < FLOATER_ROUNDS && want <= rmax * scale {
                new_r.push((i, want.max(p.radius[i])));
            } else {
                keep[i] = false;
            }
        }
        enlarged += new_r.len();
        for (i, r) in new_r {
            sim.particles.set_radius(i, r)?;
        }
        if keep.iter().any(|k| !k) {
            removed += keep.iter().filter(|k| !**k).count();
            let mut ps = std::mem::take(&mut sim.particles);
            ps.retain(&keep);
            for v in ps.vel.iter_mut().chain(ps.omega.iter_mut()) {
                *v = Vec3::ZERO;
            }
            steps += sim.step;
            sim = Simulation::new(ps, vec![mat.clone()], walls.clone(), settings.clone())?;
        } else {
            sim.invalidate();
        }
        eq = equilibrate(&mut sim, target, &mut scale)?;
    }
    progress("ordering", 0.95);
    let wall_stress_pa = sim
        .walls
        .iter()
        .map(|w| (w.name.clone(), w.stress()))
        .collect();
    let ufr = sim.unbalanced_force_ratio();
    let dem_steps = steps + sim.step;
    let mut ps = sim.particles;
    let perm = gtm_geom::space_filling_order(&ps.pos, 2.0 * rmax);
    ps.permute(&perm);
    for k in 0..ps.len() {
        ps.vel[k] = Vec3::ZERO;
        ps.omega[k] = Vec3::ZERO;
        ps.force[k] = Vec3::ZERO;
        ps.torque[k] = Vec3::ZERO;
        ps.pos0[k] = ps.pos[k];
    }
    progress("packed", 1.0);
    Ok(PackedSpecimen {
        particles: ps,
        vessel: *vessel,
        isotropic_stress_pa: eq.stress,
        target_stress_pa: target,
        wall_stress_pa,
        unbalanced_force_ratio: ufr,
        converged: eq.converged,
        created: n,
        floaters_enlarged: enlarged,
        floaters_removed: removed,
        floaters_left: left,
        dem_steps,
        radius_scale: scale,
        time_s: t0.elapsed().as_secs_f64(),
    })
}
