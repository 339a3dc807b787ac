//! Specimen genesis (physics.md §5, Potyondy & Cundall 2004 steps 1–3): a dense, frictionless
//! packing of spheres in a vessel at a low isotropic stress, without floaters.
//!
//! The procedure of [`pack`]:
//! 1. **Count.** `N` from the rock's [`ParticleRule`]: for a porosity target `n`,
//!    `N = round((1 − n) V / (4/3 π E[r³]))` with `E[r³] = (Rmax⁴ − Rmin⁴)/(4 (Rmax − Rmin))` for
//!    radii uniform in `[Rmin, Rmax]`.
//! 2. **Cloud.** Radii uniform in `[Rmin, Rmax]`, all scaled down by `s0` to a solid fraction of
//!    [`INITIAL_SOLID_FRACTION`] (0.03 looser per retry when the vessel is too small for that),
//!    placed largest first by random sequential insertion (no overlaps; uniform grid).
//! 3. **Growth, soft and frictionless.** Modulus `E_soft = E* /` [`SOFT_MODULUS_RATIO`], friction
//!    0, local damping 0.7, density scaling, fixed walls of the nominal vessel. The radii grow from
//!    `s0` to their drawn size in [`GROWTH_INCREMENTS`] geometric increments (`invalidate()` after
//!    each), each followed by up to [`GROWTH_SETTLE_STEPS`] steps of settling.
//! 4. **Soft servo.** All walls (platens and lateral wall) become stress servos at σ0
//!    (`relaxation` 0.5, speed cap `10⁻⁴ Rmin / Δt`) and run until the mean wall stress is within
//!    5 % and every wall within 10 % of σ0 (unbalanced-force ratio ≤ 3·10⁻²), at most
//!    [`MAX_SERVO_STEPS`]. At `σ0 / E_soft` (50 × `σ0 / E*`) the packing is better connected and
//!    relaxes much faster than at the real modulus.
//! 5. **Floaters, soft** (fewer than 3 active contacts, walls included): up to [`FLOATER_ROUNDS`]
//!    rounds; each floater is enlarged to touch its 4th-nearest surface (particles or walls; the
//!    3rd when the 4th is beyond the cap) with a relative overlap of 10⁻⁴, its radius capped at
//!    [`FLOATER_RADIUS_CAP`] `· Rmax`; then step 4 again (≤ `MAX_SERVO_STEPS / 4`).
//! 6. **Real modulus.** The material and the walls get `E*` (contacts rebuilt: the overlaps stay,
//!    the stress jumps 50-fold), the servo cap becomes `2·10⁻⁵ Rmin / Δt` and the walls relax to
//!    σ0 (they move micrometres). Criteria: mean wall stress within [`MEAN_STRESS_TOLERANCE`],
//!    every wall within [`WALL_STRESS_TOLERANCE`], unbalanced-force ratio ≤ [`UFR_TOLERANCE`],
//!    held for two checks 25 steps apart; at most [`MAX_SERVO_STEPS`].
//! 7. **Removal.** If the stress criteria hold, the remaining floaters are removed and the servo
//!    runs again (≤ `MAX_SERVO_STEPS / 8`), up to `2 ·` [`FLOATER_ROUNDS`] rounds (a removal can leave a
//!    neighbour with fewer than 3 contacts). Floaters are never removed from a packing that is not
//!    at σ0; `floaters_left` reports those that remain.
//! 8. **Nominal size.** The walls end slightly away from the nominal vessel. The particles are
//!    translated so that the lower walls are at the origin and scaled uniformly (positions and
//!    radii) by `f = (V_nominal / V_achieved)^(1/3)` ([`PackedSpecimen::vessel_scale`]); with the
//!    linear model `kn ∝ R` and the overlaps scale with `R`, so the stress is kept.
//! 9. The particles are stored in Morton order ([`gtm_geom::space_filling_order`], cell `2 Rmax`),
//!    at rest.
//!
//! Set the environment variable `GTM_GENESIS_DEBUG` to print the progress of each stage to stderr.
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

/// Solid fraction of the random-sequential-insertion cloud (radii scaled down by `s0`).
pub const INITIAL_SOLID_FRACTION: Real = 0.35;
/// Ratio `E* / E_soft` of the packing modulus to the soft modulus of the growth stage.
pub const SOFT_MODULUS_RATIO: Real = 50.0;
/// Number of radius-growth increments from `s0` to 1.
pub const GROWTH_INCREMENTS: usize = 30;
/// DEM steps of settling after each growth increment (fewer when the packing is at rest).
pub const GROWTH_SETTLE_STEPS: u64 = 150;
/// Rounds of floater treatment.
pub const FLOATER_ROUNDS: usize = 4;
/// Largest number of DEM steps of one servo equilibration.
pub const MAX_SERVO_STEPS: u64 = 8_000;
/// Unbalanced-force ratio required at the end of a servo equilibration.
pub const UFR_TOLERANCE: Real = 1e-3;
/// Tolerance of the mean wall stress around σ0 (relative).
pub const MEAN_STRESS_TOLERANCE: Real = 0.02;
/// Tolerance of every single wall's stress around σ0 (relative).
pub const WALL_STRESS_TOLERANCE: Real = 0.05;
/// Cap on an enlarged floater's radius, relative to `Rmax` (times the final radius scale).
pub const FLOATER_RADIUS_CAP: Real = 1.1;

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
    /// Uniform factor applied at the end to restore the nominal vessel (nominal / achieved size).
    pub vessel_scale: Real,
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

/// Mean wall stress `Σ F_n / Σ A` and the largest relative deviation of a single wall from
/// `target`.
fn wall_stress(sim: &Simulation, target: Real) -> (Real, Real) {
    let (mut f, mut a) = (0.0, 0.0);
    let mut worst: Real = 0.0;
    for w in &sim.walls {
        f += w.normal_force;
        a += w.current_area;
        worst = worst.max((w.stress() / target - 1.0).abs());
    }
    (if a > 0.0 { f / a } else { 0.0 }, worst)
}

fn dbg_line(sim: &Simulation, what: &str, target: Real) {
    if std::env::var_os("GTM_GENESIS_DEBUG").is_some() {
        let (s, worst) = wall_stress(sim, target);
        let fl = sim.contact_counts().iter().filter(|&&c| c < 3).count();
        eprintln!(
            "{what}: step {} sigma/target {:.4} worst {:.3} ufr {:.2e} floaters {fl} walls {:?}",
            sim.step,
            s / target,
            worst,
            sim.unbalanced_force_ratio(),
            sim.walls
                .iter()
                .map(|w| format!("{:.6e}", w.position_coordinate()))
                .collect::<Vec<_>>()
        );
    }
}

/// Enlarge every floater (< 3 active contacts, walls included) to touch its 4th-nearest surface
/// (3rd when the 4th lies beyond `cap`) with a relative overlap `overlap`, capped at `cap`.
/// Returns how many were enlarged.
fn enlarge_floaters(sim: &mut Simulation, cap: Real, overlap: Real, rmax: Real) -> Result<usize> {
    let counts = sim.contact_counts();
    let is_f: Vec<bool> = counts.iter().map(|&c| c < 3).collect();
    if !is_f.iter().any(|&f| f) {
        return Ok(0);
    }
    let mut nl = NeighbourList::new(BroadPhaseKind::CellGrid, 2.0 * rmax);
    nl.rebuild(&sim.particles.pos, &sim.particles.radius);
    let mut near: Vec<Vec<Real>> = vec![Vec::new(); sim.particles.len()];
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
    let mut new_r = Vec::new();
    for i in (0..p.len()).filter(|&i| is_f[i]) {
        let mut d = std::mem::take(&mut near[i]);
        d.extend(wall_distances(&sim.walls, p.pos[i]));
        d.sort_by(Real::total_cmp);
        let d4 = d.get(3).copied().unwrap_or(Real::INFINITY);
        let d3 = d.get(2).copied().unwrap_or(Real::INFINITY);
        let want = if d4 <= cap { d4 } else { d3 } * (1.0 + overlap);
        let r = want.min(cap).max(p.radius[i]);
        if r > p.radius[i] {
            new_r.push((i, r));
        }
    }
    let k = new_r.len();
    for (i, r) in new_r {
        sim.particles.set_radius(i, r)?;
    }
    sim.invalidate();
    Ok(k)
}

/// Outcome of one servo equilibration.
struct Equilibrium {
    converged: bool,
    stress: Real,
}

/// Run the servo walls until the mean wall stress is within `mean_tol` of `target`, every wall
/// within `wall_tol` and the unbalanced-force ratio below `ufr_tol`, checked every 25 steps and
/// held for two consecutive checks; at most `max_steps`.
fn equilibrate(
    sim: &mut Simulation,
    target: Real,
    (mean_tol, wall_tol, ufr_tol): (Real, Real, Real),
    max_steps: u64,
) -> Result<Equilibrium> {
    let mut held = 0;
    let mut stress = 0.0;
    let mut k = 0u64;
    while k < max_steps {
        sim.step()?;
        k += 1;
        if k % 25 == 0 {
            let (s, worst) = wall_stress(sim, target);
            stress = s;
            let ok = (s / target - 1.0).abs() <= mean_tol
                && worst <= wall_tol
                && sim.unbalanced_force_ratio() <= ufr_tol;
            held = if ok { held + 1 } else { 0 };
            if held >= 2 {
                return Ok(Equilibrium {
                    converged: true,
                    stress,
                });
            }
        }
    }
    Ok(Equilibrium {
        converged: false,
        stress,
    })
}

/// Set the walls' motion: stress servos at `target` with the speed cap `vmax`, or fixed.
fn set_servo(sim: &mut Simulation, target: Option<Real>, vmax: Real) {
    for w in sim.walls.iter_mut() {
        w.motion = match target {
            Some(t) => WallMotion::Servo {
                target_stress_pa: t,
                relaxation: 0.5,
                max_speed_m_s: vmax,
            },
            None => WallMotion::Fixed,
        };
        w.velocity = Vec3::ZERO;
        w.radial_velocity = 0.0;
    }
}

/// Change the packing modulus of the particles and the walls (contacts are rebuilt).
fn set_modulus(sim: &mut Simulation, e: Real) {
    for m in sim.materials.iter_mut() {
        m.effective_modulus_pa = e;
    }
    for w in sim.walls.iter_mut() {
        w.material.effective_modulus = e;
    }
    sim.invalidate();
}

/// Surface distance from a sphere centre `x` to each (current) wall.
fn wall_distances(walls: &[Wall], x: Vec3) -> Vec<Real> {
    walls
        .iter()
        .map(|w| match w.shape {
            WallShape::Plane { point, normal } => (x - point).dot(normal),
            WallShape::CylinderInside { base, axis, radius } => {
                let d = x - base;
                radius - (d - axis * d.dot(axis)).length()
            }
        })
        .collect()
}

/// Random sequential insertion of spheres of radii `radius` into the vessel (no overlaps), with a
/// uniform grid of cell edge ≥ the largest diameter.
fn insert(vessel: &Vessel, radius: &[Real], rng: &mut gtm_core::rng::GtmRng) -> Result<Vec<Vec3>> {
    let rmax = radius.iter().copied().fold(0.0, Real::max);
    let (lo, hi) = match *vessel {
        Vessel::Cylinder {
            diameter_m,
            height_m,
        } => (
            Vec3::new(-0.5 * diameter_m, -0.5 * diameter_m, 0.0),
            Vec3::new(0.5 * diameter_m, 0.5 * diameter_m, height_m),
        ),
        Vessel::Box { size_m } => (Vec3::ZERO, Vec3::from_array(size_m)),
    };
    let cell = 2.0 * rmax;
    let dims = ((hi - lo) / cell).ceil().max(Vec3::ONE);
    let (nx, ny, nz) = (dims.x as usize, dims.y as usize, dims.z as usize);
    let mut grid: Vec<Vec<u32>> = vec![Vec::new(); nx * ny * nz];
    let idx = |p: Vec3| {
        let c = ((p - lo) / cell).floor();
        (
            (c.x.max(0.0) as usize).min(nx - 1),
            (c.y.max(0.0) as usize).min(ny - 1),
            (c.z.max(0.0) as usize).min(nz - 1),
        )
    };
    let mut pos: Vec<Vec3> = Vec::with_capacity(radius.len());
    for (i, &r) in radius.iter().enumerate() {
        let mut placed = false;
        for _ in 0..20_000 {
            let p = vessel.random_point(r, rng);
            let (cx, cy, cz) = idx(p);
            let mut free = true;
            'search: for x in cx.saturating_sub(1)..=(cx + 1).min(nx - 1) {
                for y in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                    for z in cz.saturating_sub(1)..=(cz + 1).min(nz - 1) {
                        for &j in &grid[(x * ny + y) * nz + z] {
                            let j = j as usize;
                            let rr = r + radius[j];
                            if (pos[j] - p).length_squared() < rr * rr {
                                free = false;
                                break 'search;
                            }
                        }
                    }
                }
            }
            if free {
                grid[(cx * ny + cy) * nz + cz].push(i as u32);
                pos.push(p);
                placed = true;
                break;
            }
        }
        if !placed {
            return Err(GtmError::invalid(
                "packing.particles",
                radius.len(),
                "random insertion could not place every particle in the vessel",
            ));
        }
    }
    Ok(pos)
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
    // Largest first: random sequential insertion gets denser that way.
    let mut radius0 = radius0;
    radius0.sort_by(|a, b| b.total_cmp(a));
    let vs: Real = radius0.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum();
    // Insertion at INITIAL_SOLID_FRACTION; when the vessel is too small for that (wall effect),
    // retry 0.03 looser, down to 0.2.
    let mut fraction = INITIAL_SOLID_FRACTION;
    let (s0, pos) = loop {
        let s0 = (fraction * vessel.volume() / vs).cbrt().min(1.0);
        let radius: Vec<Real> = radius0.iter().map(|r| r * s0).collect();
        match insert(vessel, &radius, &mut rng) {
            Ok(pos) => break (s0, pos),
            Err(e) if fraction < 0.2 => return Err(e),
            Err(_) => fraction -= 0.03,
        }
    };
    let radius: Vec<Real> = radius0.iter().map(|r| r * s0).collect();
    let target = pk.isotropic_stress;
    let e_real = pk.effective_modulus;
    let e_soft = e_real / SOFT_MODULUS_RATIO;
    let mut mat = packing_material(rock);
    mat.effective_modulus_pa = e_soft;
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
    let mut sim = Simulation::new(particles, vec![mat.clone()], vessel.walls(cm), settings)?;
    // Growth: radii from s0 to 1 in GROWTH_INCREMENTS steps (soft modulus, fixed walls).
    let mut scale = s0;
    let mut steps = 0u64;
    for k in 1..=GROWTH_INCREMENTS {
        progress("growth", 0.05 + 0.35 * k as f64 / GROWTH_INCREMENTS as f64);
        scale = if k == GROWTH_INCREMENTS {
            1.0
        } else {
            s0 * (1.0 / s0).powf(k as Real / GROWTH_INCREMENTS as Real)
        };
        for (i, &r) in radius0.iter().enumerate() {
            sim.particles.set_radius(i, r * scale)?;
        }
        sim.invalidate();
        let mut j = 0;
        while j < GROWTH_SETTLE_STEPS {
            sim.step()?;
            j += 1;
            if j >= 50 && j % 25 == 0 && sim.unbalanced_force_ratio() < 1e-2 {
                break;
            }
        }
        dbg_line(&sim, &format!("growth {k} scale {scale:.4}"), target);
    }
    // Servo at σ0 with the soft modulus (σ0/E_soft is 50× larger than σ0/E*: a better
    // connected, faster relaxing packing), with floater enlargement at the soft modulus.
    progress("isotropic stress", 0.45);
    let dt_soft = sim.dt;
    set_servo(&mut sim, Some(target), 1e-4 * rmin / dt_soft);
    let soft_tol = (0.05, 0.1, 3e-2);
    let e0 = equilibrate(&mut sim, target, soft_tol, MAX_SERVO_STEPS)?;
    dbg_line(&sim, &format!("soft servo conv {}", e0.converged), target);
    let cap = FLOATER_RADIUS_CAP * rmax * scale;
    let mut enlarged = 0usize;
    for round in 0..FLOATER_ROUNDS {
        progress("floaters", 0.5 + 0.05 * round as f64);
        let k = enlarge_floaters(&mut sim, cap, 1e-4, rmax)?;
        if k == 0 {
            break;
        }
        enlarged += k;
        let e = equilibrate(&mut sim, target, soft_tol, MAX_SERVO_STEPS / 4)?;
        dbg_line(
            &sim,
            &format!(
                "soft floater round {round}: {k} enlarged, conv {}",
                e.converged
            ),
            target,
        );
    }
    // The real packing modulus: the overlaps shrink 50-fold, the walls move micrometres.
    progress("isotropic stress", 0.75);
    set_modulus(&mut sim, e_real);
    sim.step()?;
    let vmax = 2e-5 * rmin / sim.dt;
    set_servo(&mut sim, Some(target), vmax);
    let tol = (MEAN_STRESS_TOLERANCE, WALL_STRESS_TOLERANCE, UFR_TOLERANCE);
    let mut eq = equilibrate(&mut sim, target, tol, MAX_SERVO_STEPS)?;
    dbg_line(&sim, &format!("real servo conv {}", eq.converged), target);
    progress("floaters", 0.85);
    let mut removed = 0usize;
    let stress_ok = |sim: &Simulation| {
        let (s, worst) = wall_stress(sim, target);
        (s / target - 1.0).abs() <= MEAN_STRESS_TOLERANCE && worst <= WALL_STRESS_TOLERANCE
    };
    let mut left = sim.contact_counts().iter().filter(|&&c| c < 3).count();
    // Remove the last few, from a packing at σ0 only (removal can leave neighbours with < 3
    // contacts: up to 2 · FLOATER_ROUNDS rounds).
    for _ in 0..2 * FLOATER_ROUNDS {
        if left == 0 || !stress_ok(&sim) {
            break;
        }
        let keep: Vec<bool> = sim.contact_counts().iter().map(|&c| c >= 3).collect();
        removed += left;
        let mut ps = std::mem::take(&mut sim.particles);
        ps.retain(&keep);
        for v in ps.vel.iter_mut().chain(ps.omega.iter_mut()) {
            *v = Vec3::ZERO;
        }
        steps += sim.step;
        let (mats, walls, set) = (
            sim.materials.clone(),
            sim.walls.clone(),
            sim.settings.clone(),
        );
        sim = Simulation::new(ps, mats, walls, set)?;
        eq = equilibrate(&mut sim, target, tol, MAX_SERVO_STEPS / 8)?;
        left = sim.contact_counts().iter().filter(|&&c| c < 3).count();
        dbg_line(
            &sim,
            &format!("removed {removed}, conv {}", eq.converged),
            target,
        );
    }
    if !eq.converged {
        eq.stress = wall_stress(&sim, target).0;
    }
    progress("ordering", 0.95);
    let wall_stress_pa = sim
        .walls
        .iter()
        .map(|w| (w.name.clone(), w.stress()))
        .collect();
    let ufr = sim.unbalanced_force_ratio();
    let dem_steps = steps + sim.step;
    steps = dem_steps;
    // Restore the nominal vessel: translate the lower walls to the origin and scale uniformly by
    // the cube root of the volume ratio (linear contacts: kn ∝ R, overlap ∝ R, stress kept).
    let mut lo = Vec3::ZERO;
    let mut achieved_volume = 1.0;
    let mut radial = None;
    for w in &sim.walls {
        match w.shape {
            WallShape::Plane { point, normal } if normal.max_element() > 0.5 => {
                lo += normal * point.dot(normal);
            }
            WallShape::CylinderInside { radius, .. } => radial = Some(radius),
            _ => {}
        }
    }
    let mut ext = [0.0; 3];
    for w in &sim.walls {
        if let WallShape::Plane { point, normal } = w.shape {
            if normal.min_element() < -0.5 {
                let k = (0..3).find(|&k| normal[k] < -0.5).unwrap_or(2);
                ext[k] = point[k] - lo[k];
            }
        }
    }
    achieved_volume *= match radial {
        Some(r) => PI * r * r * ext[2],
        None => ext[0] * ext[1] * ext[2],
    };
    let f = (vessel.volume() / achieved_volume).cbrt();
    let mut ps = sim.particles;
    for i in 0..ps.len() {
        ps.pos[i] = (ps.pos[i] - lo) * f;
        let r = ps.radius[i] * f;
        ps.set_radius(i, r)?;
    }
    scale *= f;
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
        dem_steps: steps,
        radius_scale: scale,
        vessel_scale: f,
        time_s: t0.elapsed().as_secs_f64(),
    })
}
