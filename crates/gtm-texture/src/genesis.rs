//! Specimen genesis (docs/physics.md §5, Potyondy & Cundall 2004 steps 1–3): a dense packing of
//! spheres, rearranged without friction, in a vessel at a low isotropic stress, without floaters.
//!
//! The procedure of [`pack`]:
//! 1. **Count.** `N` from the rock's [`ParticleRule`]: for a porosity target `n`,
//!    `N = round((1 − n) V / (4/3 π E[r³]))` with `E[r³] = (Rmax⁴ − Rmin⁴)/(4 (Rmax − Rmin))` for
//!    radii uniform in `[Rmin, Rmax]`.
//! 2. **Cloud.** Radii uniform in `[Rmin, Rmax]`, all scaled down by `s0` to a solid fraction of
//!    [`INITIAL_SOLID_FRACTION`] (0.03 looser per retry when the vessel is too small for that),
//!    placed largest first by random sequential insertion (no overlaps; uniform grid).
//! 3. **Growth, soft and frictionless.** Modulus `E_soft = E* /` [`SOFT_MODULUS_RATIO`], friction
//!    0, local damping 0.7, density scaling with the time-step factor
//!    [`FRICTIONLESS_TIMESTEP_FACTOR`] (0.9; stable for any factor below 1 while no contact carries
//!    a shear force, see its docs), the walls fixed at the nominal vessel throughout. The radii
//!    grow from `s0` to the drawn radii in [`GROWTH_UPDATES`] equal factors, one every
//!    [`SERVO_INTERVAL`] steps, then 160 steps of settling: the packing ends far above σ0 (about
//!    100–300 σ0).
//! 4. **Radius servo to σ0** (P&C step 2: "scale all radii uniformly until the mean wall stress
//!    reaches σ0"): every [`SERVO_INTERVAL`] steps the mean wall stress `σ` is measured and all
//!    radii are scaled by `e^ε`, `ε = g (σ0 − σ)/M`, with the affine modulus
//!    `M = (1/3V) Σ_c k_n d_c²` of the active contacts, an adaptive gain `g` and
//!    `|ε| ≤` [`MAX_RADIUS_STEP`], unless `|σ/σ0 − 1|` is within [`SERVO_DEAD_BAND`] (0.2) times
//!    the stage's mean-stress tolerance (see `radius_servo`). Radius scaling compresses the whole
//!    assembly at once; a wall servo has to push the stress in from the boundary, which is
//!    diffusive and slow on a 70-particle-tall specimen. Done at the soft modulus when the mean
//!    wall stress is within 10 %, every wall within 20 % and the unbalanced-force ratio ≤ 0.1,
//!    held for two checks; at most [`MAX_SERVO_STEPS`].
//! 5. **Floaters, soft** (P&C step 3; fewer than 3 active contacts, walls included): up to
//!    [`FLOATER_ROUNDS`] rounds; each floater is enlarged to touch its 4th-nearest surface
//!    (particles or walls; the 3rd when the 4th is beyond the cap) with a relative overlap of
//!    10⁻⁴, its radius capped at [`FLOATER_RADIUS_CAP`] `· Rmax`; then step 4 again
//!    (≤ `MAX_SERVO_STEPS / 4`). The soft, frictionless packing absorbs the overlaps.
//!
//!    Stages 3–6 (and [`pack_spheres`]) run on [`crate::relax::Frictionless`], a solver for
//!    frictionless spheres without rotation (the same normal stiffnesses, local damping and
//!    density scaling as the engine, one loop over the Verlet candidates, no rebuild for a
//!    radius update that stays inside the skin): a frictionless contact has no shear force and
//!    no torque, so the general engine did several times the work.
//! 6. **Real modulus, frictionless.** The particles and the walls get `E*` (the overlaps stay,
//!    the stress jumps 50-fold) and the servo shrinks the radii back to σ0 during
//!    [`REAL_STAGE_STEPS`] steps of frictionless relaxation at the real modulus (`converged`
//!    when, at the end, the mean stress is within 5 %, every wall within 10 % and the ratio
//!    ≤ 0.1, held for two checks).
//! 7. **Friction** (P&C step 4, "set the friction": the volume-weighted mean of the minerals'
//!    friction; the walls stay frictionless), from here on on the engine
//!    ([`gtm_sim::Simulation`], started at rest from the frictionless packing) with the
//!    time-step factor
//!    [`FRICTIONAL_TIMESTEP_FACTOR`] (0.6; a sticking shear spring lowers the stable bound to
//!    `1/√2`). At `σ0/E* ≈ 2·10⁻⁶` a frictionless packing sits at
//!    the jamming point and keeps rearranging: with fixed walls and radii its mean contact force
//!    fell 200-fold in 10,000 steps (measured on the 10 × 20 mm Lac du Bonnet cylinder) and its
//!    unbalanced-force ratio stayed at 5·10⁻²; with friction it settles. The servo runs to the
//!    final criteria: mean wall stress within [`MEAN_STRESS_TOLERANCE`], every wall within
//!    [`WALL_STRESS_TOLERANCE`], ratio ≤ [`UFR_TOLERANCE`], held for two checks; at most
//!    [`MAX_SERVO_STEPS`].
//! 8. **Removal, on request only** (`packing.remove_floaters`, default `false`: the floaters left
//!    after step 5 stay in the specimen, unbonded or bonded to one or two neighbours, as in
//!    Potyondy & Cundall's procedure, which only enlarges them, and in PFC's material genesis,
//!    where floater elimination is optional; on the 10 × 20 mm cylinder 80 of 2,311 particles,
//!    and removing them raised the vessel porosity from 0.395 to 0.411).
//!    If requested and the stress criteria hold, the particles outside the 3-core of the contact
//!    graph (fewer than 3 active contacts, counted again after each removal, so a whole cascade
//!    goes at once) are removed and the servo runs again (≤ `MAX_SERVO_STEPS / 4`);
//!    [`REMOVAL_ROUNDS`] such rounds (each servo opens a few contacts again, about 0.5 % of the
//!    particles), then one last cut without a servo. Removed particles become ghosts until the
//!    end (radius 10⁻⁶ of their own, no contacts) so that the frictional contacts keep their
//!    shear state. The reported stresses, unbalanced-force ratio and `floaters_left` are those of
//!    one force evaluation of the final configuration. Floaters are never removed from a packing
//!    that is not at σ0. Enlarging floaters of the frictional packing instead (moved to the
//!    largest empty sphere of their cage, touching three surfaces with an overlap of 10⁻⁶ R) was
//!    tried: most of them lost their contacts again in the next servo and the removals that
//!    followed were larger, so it was dropped.
//! 9. The vessel is the nominal one throughout; the radii end at `radius_scale` times the drawn
//!    ones (reported), as in Potyondy & Cundall's procedure.
//! 10. The particles are stored in Morton order ([`gtm_geom::space_filling_order`], cell `2 Rmax`),
//!     at rest.
//!
//! Set the environment variable `GTM_GENESIS_DEBUG` to print the progress of each stage to
//! stderr (wall time, DEM steps, neighbour-list rebuilds, stresses, unbalanced-force ratio,
//! floaters) and a summary of the specimen, `GTM_GENESIS_TRACE` to print every servo update.
//!
//! Cost (`docs/genesis.md`): most steps go to the frictionless stages 4–6 (the servos of 4 and
//! 5 end when the unbalanced-force ratio of a near-jamming packing has come down to 0.1, stage 6
//! is [`REAL_STAGE_STEPS`] long), now on the lean solver; the few hundred steps of the
//! frictional stage 7 on the engine cost about as much as all of them on the 25 × 50 mm
//! cylinder.
//!
//! Deterministic from the seed: the random numbers come from `rng_stream(seed, 1)`, the
//! frictionless solver is sequential, and the engine is bit-identical for any thread count.

use crate::relax::{frictionless_wall_material, Frictionless};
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
/// DEM steps between two updates of the radius servo.
pub const SERVO_INTERVAL: u64 = 40;
/// Number of radius-growth updates from the insertion size to the drawn radii.
pub const GROWTH_UPDATES: usize = 20;
/// Time-step factor `f = Δt / Δt_b` of the frictionless stages (the engine's default is 0.5).
/// With density scaling every particle's inertial mass is `m' ≥ K h²/2` (`K = Σ_c k_c` its
/// stiffness sum, `h = Δt/f`). A contact's stiffness is a rank-one block `k v vᵀ`; by
/// Cauchy–Schwarz `k v vᵀ ≤ k p diag(v²)` with `p` the number of its non-zero coordinates. A
/// normal spring has `p = 2` (the two centres along `n`), so the stiffness matrix is bounded by
/// `2K` on the diagonal and `ω_max² ≤ max 2K/m' ≤ 4/h²`: the leapfrog step (stable for
/// `ω_max Δt < 2`) is stable for every `f < 1`. Frictionless contacts carry no shear force and
/// no torque.
pub const FRICTIONLESS_TIMESTEP_FACTOR: Real = 0.9;
/// Time-step factor of the frictional stages. A sticking shear spring along a tangent `t`
/// couples four coordinates, `s = t·(u_j − u_i) − (R_i θ_i + R_j θ_j)·(n × t)` (`p = 4`), so the
/// bound doubles to `ω_max² ≤ 8/h²` (the rotational sums `Σ k_s R²` enter `I'` the same way) and
/// the step is stable for `f < 1/√2 ≈ 0.71`.
pub const FRICTIONAL_TIMESTEP_FACTOR: Real = 0.6;
/// DEM steps of the frictionless real-modulus stage (module docs, step 6), always run in full.
/// Its stress and unbalanced-force criteria are met by chance, when the limit cycle of the servo
/// against the creeping stress of the near-jamming packing happens to stay inside them for two
/// checks, and the floaters left depend on how long the packing relaxed: on the 12 mm box of the
/// tests, with the criteria ending the stage, seeds 7 and 8 took 5,000 and 2,560 steps and removed
/// 36 and 68 of 872 particles (porosities 0.427 and 0.440, outside the 0.01 of the
/// seed-equivalence test), so the length is fixed. On the full engine (ALGORITHM_VERSION 5–6) it
/// was 5,000 steps; on [`crate::relax::Frictionless`] (version 7, whose density-scaled masses
/// are updated at every radius change and rebuild) 3,000 steps leave as few floaters on the
/// 10 × 20 mm cylinder as the engine's 5,000 did (76/79/89 on seeds 1/2/3 against 80/108/108;
/// 1,500 steps: 104–120; 5,000: 52–72), docs/genesis.md.
pub const REAL_STAGE_STEPS: u64 = 3_000;
/// Verlet skin of the frictionless stages, relative to the smallest radius of the cloud.
pub const GENESIS_SKIN: Real = 0.2;
/// Dead band of the radius servo, relative to the mean-stress tolerance of the stage: no
/// radius update while `|σ/σ0 − 1| ≤ SERVO_DEAD_BAND · tol`.
pub const SERVO_DEAD_BAND: Real = 0.2;
/// Largest relative radius change of one servo update.
pub const MAX_RADIUS_STEP: Real = 5e-3;
/// Rounds of floater removal followed by a servo; one more cut without a servo ends it.
pub const REMOVAL_ROUNDS: usize = 2;
/// Rounds of floater treatment.
pub const FLOATER_ROUNDS: usize = 4;
/// Largest number of DEM steps of one servo equilibration.
pub const MAX_SERVO_STEPS: u64 = 10_000;
/// Unbalanced-force ratio required at the end of a servo equilibration.
pub const UFR_TOLERANCE: Real = 1e-3;
/// Tolerance of the mean wall stress around σ0 (relative).
pub const MEAN_STRESS_TOLERANCE: Real = 0.02;
/// Tolerance of every single wall's stress around σ0 (relative). The radius servo is
/// isotropic; an anisotropy left by the frictionless stages is locked in by the friction.
pub const WALL_STRESS_TOLERANCE: Real = 0.1;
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

    /// The largest measurement sphere at the vessel's centre that stays `clearance` inside every
    /// wall: centre and radius `min_extent/2 − clearance`; none when that is not positive.
    pub fn measurement_sphere(&self, clearance: Real) -> Option<(Vec3, Real)> {
        let centre = match *self {
            Vessel::Cylinder { height_m, .. } => Vec3::new(0.0, 0.0, 0.5 * height_m),
            Vessel::Box { size_m } => 0.5 * Vec3::from_array(size_m),
        };
        let r = 0.5 * self.min_extent() - clearance;
        (r > 0.0).then_some((centre, r))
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

/// Mean wall stress `Σ F_n / Σ A` and the largest relative deviation of a single wall from
/// `target`.
fn wall_stress(walls: &[Wall], target: Real) -> (Real, Real) {
    let (mut f, mut a) = (0.0, 0.0);
    let mut worst: Real = 0.0;
    for w in walls {
        f += w.normal_force;
        a += w.current_area;
        worst = worst.max((w.stress() / target - 1.0).abs());
    }
    (if a > 0.0 { f / a } else { 0.0 }, worst)
}

/// What the radius servo drives: the frictionless packing of stages 3–6 ([`Frictionless`]) or
/// the engine of the frictional stages ([`Simulation`]).
trait ServoTarget {
    /// One DEM step.
    fn advance(&mut self) -> Result<()>;
    /// The walls, with the forces of the last step.
    fn walls(&self) -> &[Wall];
    /// Unbalanced-force ratio of the last step.
    fn ufr(&self) -> Real;
    /// The affine modulus `M = (1/3V) Σ_c k_n d_c²` of the active ball–ball contacts.
    fn affine(&self, volume: Real) -> Real;
    /// Scale every radius by `f`.
    fn scale_all(&mut self, f: Real) -> Result<()>;
    /// DEM steps and neighbour-list builds so far.
    fn counters(&self) -> (u64, u64);
    /// Particles with fewer than 3 active contacts (walls included).
    fn floater_count(&self) -> usize;
}

impl ServoTarget for Frictionless {
    fn advance(&mut self) -> Result<()> {
        self.step()
    }
    fn walls(&self) -> &[Wall] {
        &self.walls
    }
    fn ufr(&self) -> Real {
        self.unbalanced_force_ratio()
    }
    fn affine(&self, volume: Real) -> Real {
        self.affine_modulus(volume)
    }
    fn scale_all(&mut self, f: Real) -> Result<()> {
        self.scale_radii(f)
    }
    fn counters(&self) -> (u64, u64) {
        (self.steps, self.rebuilds)
    }
    fn floater_count(&self) -> usize {
        self.contact_counts().iter().filter(|&&c| c < 3).count()
    }
}

impl ServoTarget for Simulation {
    fn advance(&mut self) -> Result<()> {
        self.step()
    }
    fn walls(&self) -> &[Wall] {
        &self.walls
    }
    fn ufr(&self) -> Real {
        self.unbalanced_force_ratio()
    }
    fn affine(&self, volume: Real) -> Real {
        affine_modulus(self, volume)
    }
    fn scale_all(&mut self, f: Real) -> Result<()> {
        scale_radii(self, f)
    }
    fn counters(&self) -> (u64, u64) {
        (self.step, self.rebuilds)
    }
    fn floater_count(&self) -> usize {
        self.contact_counts().iter().filter(|&&c| c < 3).count()
    }
}

/// The frictionless packing of the genesis ([`Frictionless`]): centres `pos`, radii `radius`,
/// the vessel's walls, modulus `modulus`, local damping 0.7, the time-step factor
/// [`FRICTIONLESS_TIMESTEP_FACTOR`] and a skin of [`GENESIS_SKIN`] `· rmin`.
fn frictionless(
    vessel: &Vessel,
    pos: Vec<Vec3>,
    radius: Vec<Real>,
    modulus: Real,
    rmin: Real,
) -> Result<Frictionless> {
    Frictionless::new(
        pos,
        radius,
        vessel.walls(frictionless_wall_material(modulus)),
        modulus,
        0.7,
        FRICTIONLESS_TIMESTEP_FACTOR,
        GENESIS_SKIN * rmin,
    )
}

/// Progress line of a stage (with `GTM_GENESIS_DEBUG`): wall time since `t0`, DEM steps,
/// neighbour-list rebuilds, stresses, unbalanced-force ratio, floaters, wall positions.
fn dbg_line(sim: &impl ServoTarget, what: &str, target: Real, t0: std::time::Instant) {
    if std::env::var_os("GTM_GENESIS_DEBUG").is_some() {
        let (s, worst) = wall_stress(sim.walls(), target);
        let (steps, rebuilds) = sim.counters();
        eprintln!(
            "[{:.2} s] {what}: step {steps} rebuilds {rebuilds} sigma/target {:.4} worst {:.3} ufr {:.2e} floaters {} walls {:?}",
            t0.elapsed().as_secs_f64(),
            s / target,
            worst,
            sim.ufr(),
            sim.floater_count(),
            sim.walls()
                .iter()
                .map(|w| format!("{:.4}", w.stress() / target))
                .collect::<Vec<_>>()
        );
    }
}

/// Enlarge every floater (< 3 active contacts, walls included) to touch its 4th-nearest surface
/// (3rd when the 4th lies beyond `cap`) with a relative overlap `overlap`, capped at `cap`.
/// Returns how many were enlarged.
fn enlarge_floaters(sim: &mut Frictionless, cap: Real, overlap: Real, rmax: Real) -> Result<usize> {
    let is_f: Vec<bool> = sim.contact_counts().iter().map(|&c| c < 3).collect();
    if !is_f.iter().any(|&f| f) {
        return Ok(0);
    }
    let mut nl = NeighbourList::new(BroadPhaseKind::CellGrid, 2.0 * rmax);
    nl.rebuild(&sim.pos, &sim.radius);
    let mut near: Vec<Vec<Real>> = vec![Vec::new(); sim.len()];
    let (pos, radius) = (&sim.pos, &sim.radius);
    for &[i, j] in nl.candidates() {
        let (i, j) = (i as usize, j as usize);
        let d = (pos[j] - pos[i]).length();
        if is_f[i] {
            near[i].push(d - radius[j]);
        }
        if is_f[j] {
            near[j].push(d - radius[i]);
        }
    }
    let mut new_r = Vec::new();
    for i in (0..sim.len()).filter(|&i| is_f[i]) {
        let mut d = std::mem::take(&mut near[i]);
        d.extend(sim.walls.iter().map(|w| w.shape.gap(pos[i], 0.0)));
        d.sort_by(Real::total_cmp);
        let d4 = d.get(3).copied().unwrap_or(Real::INFINITY);
        let d3 = d.get(2).copied().unwrap_or(Real::INFINITY);
        let want = if d4 <= cap { d4 } else { d3 } * (1.0 + overlap);
        let r = want.min(cap).max(radius[i]);
        if r > radius[i] {
            new_r.push((i, r));
        }
    }
    let k = new_r.len();
    for (i, r) in new_r {
        sim.set_radius(i, r)?;
    }
    Ok(k)
}
/// The particles of the 3-core of the active-contact graph (walls count as neighbours that are
/// never removed; ghosts are already removed): repeatedly drop every particle with fewer than 3
/// active contacts to particles still kept, so that a removal that leaves a neighbour with 2 contacts removes that neighbour
/// in the same round. Returns the keep mask.
fn three_core(sim: &Simulation, ghost: &[bool]) -> Vec<bool> {
    let n = sim.particles.len();
    let out = sim.contact_outputs();
    let [lin, wall, end, ..] = sim.output_offsets();
    let mut count = vec![0u32; n];
    let mut adj: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (k, [i, j]) in sim.linear_contacts().pairs.iter().enumerate() {
        if out[lin + k].active {
            count[*i as usize] += 1;
            count[*j as usize] += 1;
            adj[*i as usize].push(*j);
            adj[*j as usize].push(*i);
        }
    }
    for (k, [i, _]) in sim.wall_contacts().pairs.iter().enumerate() {
        if wall + k < end && out[wall + k].active {
            count[*i as usize] += 1;
        }
    }
    let mut keep: Vec<bool> = ghost.iter().map(|g| !g).collect();
    let mut stack: Vec<usize> = (0..n).filter(|&i| keep[i] && count[i] < 3).collect();
    for &i in &stack {
        keep[i] = false;
    }
    while let Some(i) = stack.pop() {
        for &j in &adj[i] {
            let j = j as usize;
            count[j] -= 1;
            if keep[j] && count[j] < 3 {
                keep[j] = false;
                stack.push(j);
            }
        }
    }
    keep
}

/// Stop every particle (velocities and spins zero) and evaluate the contact forces of the
/// configuration once: with no relative motion the frictional contacts keep their shear state,
/// so the evaluation can be repeated and gives the same forces.
fn evaluate_at_rest(sim: &mut Simulation) -> Result<()> {
    for i in 0..sim.particles.len() {
        sim.particles.vel[i] = Vec3::ZERO;
        sim.particles.omega[i] = Vec3::ZERO;
    }
    sim.invalidate();
    sim.compute_forces()?;
    Ok(())
}

/// Mean stress of the assembly from an affine expansion: `M = (1/3V) Σ_c k_n d_c²` over the
/// active ball–ball contacts (`d_c` the centre distance), so that scaling every radius by
/// `e^ε` raises the mean stress by about `M ε` \[Pa\]. An upper bound of the real response (the
/// packing relaxes non-affinely), which makes the servo approach its target from one side.
fn affine_modulus(sim: &Simulation, volume: Real) -> Real {
    let out = sim.contact_outputs();
    let b = sim.linear_contacts();
    let p = &sim.particles;
    let mut m = 0.0;
    for (k, [i, j]) in b.pairs.iter().enumerate() {
        if out.get(k).is_some_and(|o| o.active) {
            let d = (p.pos[*j as usize] - p.pos[*i as usize]).length();
            m += b.params[k].kn * d * d;
        }
    }
    m / (3.0 * volume)
}

/// Scale every radius by `f` (masses follow) and rebuild the contacts.
fn scale_radii(sim: &mut Simulation, f: Real) -> Result<()> {
    for i in 0..sim.particles.len() {
        let r = sim.particles.radius[i] * f;
        sim.particles.set_radius(i, r)?;
    }
    sim.invalidate();
    Ok(())
}

/// Outcome of one servo equilibration.
struct Equilibrium {
    converged: bool,
    stress: Real,
    /// Product of the radius factors applied.
    scale: Real,
}

/// Tolerances of an equilibration: mean wall stress, every wall (relative to σ0), the
/// unbalanced-force ratio, how many consecutive checks they must hold and how many steps must
/// have passed.
#[derive(Clone, Copy)]
struct Tolerance {
    mean: Real,
    wall: Real,
    ufr: Real,
    /// Consecutive checks the tolerances must hold.
    hold: u32,
    /// DEM steps before a convergence counts.
    min_steps: u64,
}

/// Tolerances of the soft, frictionless servos (module docs, steps 4–5, and
/// [`pack_spheres`]): mean wall stress within 10 %, every wall within 20 %, unbalanced-force
/// ratio ≤ 0.1, held for two checks.
const SOFT_TOLERANCE: Tolerance = Tolerance {
    mean: 0.1,
    wall: 0.2,
    ufr: 0.1,
    hold: 2,
    min_steps: 0,
};

/// The radius-scaling servo of Potyondy & Cundall (2004) step 2, with fixed walls. Every
/// [`SERVO_INTERVAL`] steps the mean wall stress `σ` is measured; when it is off the target by
/// more than [`SERVO_DEAD_BAND`] times the tolerance, every radius is scaled by `e^ε` with
/// `ε = g (σ0 − σ) / M`
/// ([`affine_modulus`]), `|ε| ≤` [`MAX_RADIUS_STEP`]. The gain `g` starts at 0.5 and doubles
/// (up to 64) while the error keeps its sign without halving, and halves when it changes sign:
/// the affine modulus overestimates the response of a packing that relaxes non-affinely, most
/// near jamming. Converged when the tolerances hold at `tol.hold` consecutive checks; at most
/// `max_steps` steps.
fn radius_servo(
    sim: &mut impl ServoTarget,
    target: Real,
    volume: Real,
    tol: Tolerance,
    max_steps: u64,
) -> Result<Equilibrium> {
    let mut held = 0;
    let mut stress = 0.0;
    let mut scale = 1.0;
    let mut gain: Real = 0.5;
    let mut last_off: Real = 0.0;
    let mut k = 0u64;
    while k < max_steps {
        sim.advance()?;
        k += 1;
        if k % SERVO_INTERVAL != 0 {
            continue;
        }
        let (s, worst) = wall_stress(sim.walls(), target);
        stress = s;
        let off = s / target - 1.0;
        let ok = off.abs() <= tol.mean && worst <= tol.wall && sim.ufr() <= tol.ufr;
        held = if ok { held + 1 } else { 0 };
        if std::env::var_os("GTM_GENESIS_TRACE").is_some() {
            eprintln!(
                "  servo step {} sigma/target {:.4} worst {:.3} ufr {:.2e} scale {:.6} gain {gain}",
                sim.counters().0,
                s / target,
                worst,
                sim.ufr(),
                scale
            );
        }
        if held >= tol.hold && k >= tol.min_steps {
            return Ok(Equilibrium {
                converged: true,
                stress,
                scale,
            });
        }
        if off.abs() > SERVO_DEAD_BAND * tol.mean {
            if last_off != 0.0 {
                if off.signum() != last_off.signum() {
                    gain = (0.5 * gain).max(0.5);
                } else if off.abs() > 0.5 * last_off.abs() {
                    gain = (2.0 * gain).min(64.0);
                }
            }
            last_off = off;
            let m = sim.affine(volume);
            let eps = if m > 0.0 {
                (gain * (target - s) / m).clamp(-MAX_RADIUS_STEP, MAX_RADIUS_STEP)
            } else {
                MAX_RADIUS_STEP
            };
            let f = eps.exp();
            scale *= f;
            sim.scale_all(f)?;
        } else {
            last_off = 0.0;
        }
    }
    Ok(Equilibrium {
        converged: false,
        stress,
        scale,
    })
}

/// Random sequential insertion ([`insert`]) of the radii `radius` (solid volume `vs`) scaled by
/// `s0 = min((f V / vs)^(1/3), cap)` at the solid fraction `f =` [`INITIAL_SOLID_FRACTION`], or
/// 0.03 looser per failed try (the vessel too small for it, wall effect) down to 0.2. Returns
/// `s0` and the centres.
fn insert_scaled(
    vessel: &Vessel,
    radius: &[Real],
    vs: Real,
    cap: Real,
    rng: &mut gtm_core::rng::GtmRng,
) -> Result<(Real, Vec<Vec3>)> {
    let mut fraction = INITIAL_SOLID_FRACTION;
    loop {
        let s0 = (fraction * vessel.volume() / vs).cbrt().min(cap);
        let r: Vec<Real> = radius.iter().map(|r| r * s0).collect();
        match insert(vessel, &r, rng) {
            Ok(pos) => return Ok((s0, pos)),
            Err(e) if fraction < 0.2 => return Err(e),
            Err(_) => fraction -= 0.03,
        }
    }
}

/// Random sequential insertion of spheres of radii `radius` into the vessel (no overlaps), in
/// index order, up to 20,000 tries each ([`gtm_sim::packing::insert_without_overlap`] with the
/// vessel's [`Vessel::random_point`]).
fn insert(vessel: &Vessel, radius: &[Real], rng: &mut gtm_core::rng::GtmRng) -> Result<Vec<Vec3>> {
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
    let order: Vec<usize> = (0..radius.len()).collect();
    gtm_sim::packing::insert_without_overlap(radius, &order, lo, hi, 20_000, |r| {
        vessel.random_point(r, rng)
    })
    .map_err(|_| {
        GtmError::invalid(
            "packing.particles",
            radius.len(),
            "random insertion could not place every particle in the vessel",
        )
    })
}

/// Friction of the last genesis stages: the volume-weighted mean of the minerals' contact
/// friction, `μ = Σ C_m μ_m / Σ C_m`.
pub fn packing_friction(rock: &Rock) -> Real {
    rock.minerals
        .iter()
        .map(|m| m.volume_fraction * m.micro.friction)
        .sum::<Real>()
        / rock
            .minerals
            .iter()
            .map(|m| m.volume_fraction)
            .sum::<Real>()
}

/// Solid fraction to which [`pack_spheres`] grows its cloud before the radius servo takes over
/// (below the jamming fraction of a polydisperse packing in a vessel, about 0.55–0.64).
pub const SPHERE_GROWTH_FRACTION: Real = 0.5;

/// A frictionless, jammed packing of spheres of given relative sizes ([`pack_spheres`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SpherePacking {
    /// Centres, in the order of the radii given \[m\].
    pub pos: Vec<Vec3>,
    /// Final radii `scale · r_k` \[m\].
    pub radius: Vec<Real>,
    /// Final radius / given radius (the same for every sphere).
    pub scale: Real,
    /// Whether the radius servo met its criteria (mean wall stress within 10 %, every wall within
    /// 20 %, unbalanced-force ratio ≤ 0.1, held for two checks).
    pub converged: bool,
    /// Mean wall stress at the end \[Pa\].
    pub stress_pa: Real,
    /// DEM steps taken.
    pub dem_steps: u64,
}

/// A jammed packing of spheres whose radii are `radius` up to one common factor: the frictionless
/// stages 2–4 of [`pack`] (module docs) for a given list of radii. Random sequential insertion
/// (largest first, stream `rng`) at [`INITIAL_SOLID_FRACTION`] (looser on retry), growth in
/// [`GROWTH_UPDATES`] equal factors to the solid fraction [`SPHERE_GROWTH_FRACTION`] of the
/// vessel, then the radius servo to the mean wall stress `stress` at the effective modulus
/// `modulus` (no friction, local damping 0.7, density scaling; walls fixed at the vessel). Every
/// sphere is scaled by the same factor, so their relative sizes stay those given.
///
/// This is how the grain seeds are distributed (Potyondy's material genesis at the seed scale,
/// Zhao et al. 2021 step 1): the seeds fill the vessel as densely as a packing does.
///
/// # Errors
/// `radius` empty or not finite and positive, or insertion failed even at a solid fraction 0.2.
pub fn pack_spheres(
    radius: &[Real],
    vessel: &Vessel,
    modulus: Real,
    stress: Real,
    rng: &mut gtm_core::rng::GtmRng,
) -> Result<SpherePacking> {
    vessel.validate()?;
    if radius.is_empty() {
        return Err(GtmError::invalid("seeds", 0, "no sphere to pack"));
    }
    if let Some((k, r)) = radius
        .iter()
        .enumerate()
        .find(|(_, r)| !(r.is_finite() && **r > 0.0))
    {
        return Err(GtmError::invalid(
            format!("seeds[{k}].radius_m"),
            r,
            "a radius must be finite and positive",
        ));
    }
    let mut order: Vec<usize> = (0..radius.len()).collect();
    order.sort_by(|&a, &b| radius[b].total_cmp(&radius[a]).then(a.cmp(&b)));
    let sorted: Vec<Real> = order.iter().map(|&k| radius[k]).collect();
    let volume = vessel.volume();
    let vs: Real = sorted.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum();
    let (s0, pos) = insert_scaled(vessel, &sorted, vs, Real::INFINITY, rng)?;
    let rmin = sorted.last().copied().unwrap_or(0.0) * s0;
    // Morton order for the contact loops: slot `k` holds the sphere `order[perm[k]]`.
    let perm = gtm_geom::space_filling_order(&pos, 2.0 * sorted[0] * s0);
    let order: Vec<usize> = perm.iter().map(|&k| order[k as usize]).collect();
    let r0: Vec<Real> = perm.iter().map(|&k| sorted[k as usize] * s0).collect();
    let pos: Vec<Vec3> = perm.iter().map(|&k| pos[k as usize]).collect();
    let mut sim = frictionless(vessel, pos, r0, modulus, rmin)?;
    let mut scale = s0;
    let s1 = (SPHERE_GROWTH_FRACTION * volume / vs).cbrt().max(s0);
    let g = (s1 / s0).powf(1.0 / GROWTH_UPDATES as Real);
    for _ in 0..GROWTH_UPDATES {
        sim.run(SERVO_INTERVAL)?;
        scale *= g;
        sim.scale_radii(g)?;
    }
    sim.run(4 * SERVO_INTERVAL)?;
    let eq = radius_servo(&mut sim, stress, volume, SOFT_TOLERANCE, MAX_SERVO_STEPS)?;
    scale *= eq.scale;
    let mut out_pos = vec![Vec3::ZERO; radius.len()];
    let mut out_r = vec![0.0; radius.len()];
    for (slot, &k) in order.iter().enumerate() {
        out_pos[k] = sim.pos[slot];
        out_r[k] = sim.radius[slot];
    }
    Ok(SpherePacking {
        pos: out_pos,
        radius: out_r,
        scale,
        converged: eq.converged,
        stress_pa: eq.stress,
        dem_steps: sim.steps,
    })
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
    let mut radius0: Vec<Real> = (0..n)
        .map(|_| {
            if rmax > rmin {
                rng.random_range(rmin..=rmax)
            } else {
                rmin
            }
        })
        .collect();
    // Largest first: random sequential insertion gets denser that way.
    radius0.sort_by(|a, b| b.total_cmp(a));
    let vs: Real = radius0.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum();
    // Insertion at INITIAL_SOLID_FRACTION; when the vessel is too small for that (wall effect),
    // retry 0.03 looser, down to 0.2.
    let (s0, pos) = insert_scaled(vessel, &radius0, vs, 1.0, &mut rng)?;
    let target = pk.isotropic_stress;
    let e_real = pk.effective_modulus;
    let e_soft = e_real / SOFT_MODULUS_RATIO;
    let volume = vessel.volume();
    // Morton order of the cloud for the contact loops (the specimen is put in Morton order again
    // at the end).
    let perm = gtm_geom::space_filling_order(&pos, 2.0 * rmax * s0);
    let r0: Vec<Real> = perm.iter().map(|&k| radius0[k as usize] * s0).collect();
    let pos: Vec<Vec3> = perm.iter().map(|&k| pos[k as usize]).collect();
    let mut fl = frictionless(vessel, pos, r0, e_soft, rmin)?;
    let mut scale = s0;
    // Growth to the drawn radii (the porosity target) in GROWTH_UPDATES equal factors, one every
    // SERVO_INTERVAL steps; the soft packing ends above σ0 and the servo then shrinks it.
    let g = (1.0 / s0).powf(1.0 / GROWTH_UPDATES as Real);
    for k in 0..GROWTH_UPDATES {
        progress("growth", 0.05 + 0.3 * k as f64 / GROWTH_UPDATES as f64);
        fl.run(SERVO_INTERVAL)?;
        let f = if k + 1 == GROWTH_UPDATES {
            1.0 / scale
        } else {
            g
        };
        scale *= f;
        fl.scale_radii(f)?;
    }
    fl.run(4 * SERVO_INTERVAL)?;
    dbg_line(&fl, "growth", target, t0);
    // Servo at the soft modulus (σ0/E_soft is 50× larger than σ0/E*: a better
    // connected, faster relaxing packing).
    progress("isotropic stress", 0.1);
    let soft = SOFT_TOLERANCE;
    let e0 = radius_servo(&mut fl, target, volume, soft, MAX_SERVO_STEPS)?;
    scale *= e0.scale;
    dbg_line(
        &fl,
        &format!("soft servo conv {}", e0.converged),
        target,
        t0,
    );
    let mut enlarged = 0usize;
    for round in 0..FLOATER_ROUNDS {
        progress("floaters", 0.5 + 0.05 * round as f64);
        let cap = FLOATER_RADIUS_CAP * rmax * scale;
        let k = enlarge_floaters(&mut fl, cap, 1e-4, rmax * scale)?;
        if k == 0 {
            break;
        }
        enlarged += k;
        let e = radius_servo(&mut fl, target, volume, soft, MAX_SERVO_STEPS / 4)?;
        scale *= e.scale;
        dbg_line(
            &fl,
            &format!(
                "soft floater round {round}: {k} enlarged, conv {}",
                e.converged
            ),
            target,
            t0,
        );
    }
    // The real packing modulus, still frictionless: the stress jumps 50-fold and the servo
    // shrinks the radii back (the stress criteria only: at σ0/E* ~ 10⁻⁶ a frictionless packing
    // sits at the jamming point and keeps rearranging; its mean contact force decays by orders
    // of magnitude at fixed walls).
    progress("isotropic stress", 0.7);
    fl.set_modulus(e_real);
    let loose = Tolerance {
        mean: 0.05,
        wall: 0.1,
        ufr: 0.1,
        hold: 2,
        min_steps: REAL_STAGE_STEPS,
    };
    let e1 = radius_servo(&mut fl, target, volume, loose, REAL_STAGE_STEPS)?;
    scale *= e1.scale;
    dbg_line(
        &fl,
        &format!("real servo conv {}", e1.converged),
        target,
        t0,
    );
    // The friction (P&C step 4 "set the friction"; the walls stay frictionless) stops the creep
    // and the packing settles: from here on the full engine (shear springs, rotations), started
    // at rest from the frictionless packing (whose contacts carry no shear force).
    let mut mat = packing_material(rock);
    mat.effective_modulus_pa = e_real;
    mat.friction = packing_friction(rock);
    let mut wall_mat = ContactMaterial::of(&mat);
    wall_mat.friction = 0.0;
    let mut particles = ParticleStore::new();
    for (x, r) in fl.pos.iter().zip(&fl.radius) {
        particles.push(*x, *r, mat.density_kg_m3, 0)?;
    }
    let settings = SimSettings {
        density_scaling: true,
        local_damping: 0.7,
        timestep_factor: FRICTIONAL_TIMESTEP_FACTOR,
        skin_m: Some(0.2 * rmin),
        ..Default::default()
    };
    let frictionless_steps = fl.steps;
    let mut sim = Simulation::new(particles, vec![mat], vessel.walls(wall_mat), settings)?;
    progress("equilibrium", 0.85);
    let tol = Tolerance {
        mean: MEAN_STRESS_TOLERANCE,
        wall: WALL_STRESS_TOLERANCE,
        ufr: UFR_TOLERANCE,
        hold: 2,
        min_steps: 0,
    };
    let mut eq = radius_servo(&mut sim, target, volume, tol, MAX_SERVO_STEPS)?;
    scale *= eq.scale;
    dbg_line(
        &sim,
        &format!("frictional servo conv {}", eq.converged),
        target,
        t0,
    );
    progress("floaters", 0.85);
    let mut removed = 0usize;
    let stress_ok = |sim: &Simulation| {
        let (s, worst) = wall_stress(&sim.walls, target);
        (s / target - 1.0).abs() <= MEAN_STRESS_TOLERANCE && worst <= WALL_STRESS_TOLERANCE
    };
    // Remove the last floaters, from a packing at σ0 only. A removed particle first becomes a
    // ghost (radius 10⁻⁶ of its own, at rest, no contacts) so that the frictional contacts of the
    // others keep their shear state (a new simulation would start every contact from zero shear
    // force and the packing would rearrange); ghosts are dropped at the end. Each round removes
    // the whole cascade at once (the complement of the 3-core of the contact graph); the servo
    // after it can still open a few contacts (about 0.5 % of the particles each time, and more
    // after each further round: a cascade), so after REMOVAL_ROUNDS rounds with a servo a last
    // cut is made without one.
    let mut ghost = vec![false; sim.particles.len()];
    let floaters = |sim: &Simulation, ghost: &[bool]| {
        sim.contact_counts()
            .iter()
            .zip(ghost)
            .filter(|(&c, &g)| c < 3 && !g)
            .count()
    };
    let mut left = floaters(&sim, &ghost);
    let mut last_cut = 0usize;
    for round in 0..=REMOVAL_ROUNDS {
        if !pk.remove_floaters || left == 0 || !stress_ok(&sim) {
            break;
        }
        let keep = three_core(&sim, &ghost);
        if round == REMOVAL_ROUNDS {
            // The last cut is not followed by a servo: every kept particle has at least three
            // active contacts with kept particles or walls at this configuration.
            for i in 0..keep.len() {
                if !keep[i] && !ghost[i] {
                    ghost[i] = true;
                    removed += 1;
                    last_cut += 1;
                    let r = sim.particles.radius[i];
                    sim.particles.set_radius(i, 1e-6 * r)?;
                }
            }
            break;
        }
        for i in 0..keep.len() {
            if !keep[i] && !ghost[i] {
                ghost[i] = true;
                removed += 1;
                let r = sim.particles.radius[i];
                sim.particles.set_radius(i, 1e-6 * r)?;
                sim.particles.vel[i] = Vec3::ZERO;
                sim.particles.omega[i] = Vec3::ZERO;
            }
        }
        sim.invalidate();
        eq = radius_servo(&mut sim, target, volume, tol, MAX_SERVO_STEPS / 4)?;
        scale *= eq.scale;
        // The contacts of the configuration itself (the last step's contact outputs are those of
        // the positions before its update, and a contact can open in it).
        evaluate_at_rest(&mut sim)?;
        left = floaters(&sim, &ghost);
        dbg_line(
            &sim,
            &format!("removed {removed}, conv {}", eq.converged),
            target,
            t0,
        );
    }
    let dem_steps = frictionless_steps + sim.step;
    progress("ordering", 0.95);
    // Evaluate the contact forces of the final configuration at rest (nothing moves; the
    // frictional contacts keep their shear state): the reported stresses, ratio and floaters are
    // those of the specimen handed on. Then drop the ghosts.
    evaluate_at_rest(&mut sim)?;
    left = sim
        .contact_counts()
        .iter()
        .zip(&ghost)
        .filter(|(&c, &g)| c < 3 && !g)
        .count();
    eq.stress = wall_stress(&sim.walls, target).0;
    let wall_stress_pa: Vec<(String, Real)> = sim
        .walls
        .iter()
        .map(|w| (w.name.clone(), w.stress()))
        .collect();
    let ufr = sim.unbalanced_force_ratio();
    dbg_line(
        &sim,
        &format!("final: {last_cut} removed without a servo"),
        target,
        t0,
    );
    let mut ps = std::mem::take(&mut sim.particles);
    let keep: Vec<bool> = ghost.iter().map(|g| !g).collect();
    ps.retain(&keep);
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
    if std::env::var_os("GTM_GENESIS_DEBUG").is_some() {
        let solid: Real = ps.radius.iter().map(|r| 4.0 / 3.0 * PI * r.powi(3)).sum();
        eprintln!(
            "summary: created {n} kept {} removed {removed} enlarged {enlarged} left {left} porosity {:.5} radius scale {:.6} sigma/target {:.5} walls/target {:?} ufr {:.3e} steps {dem_steps} rebuilds {} time {:.2} s",
            ps.len(),
            1.0 - solid / volume,
            scale,
            eq.stress / target,
            wall_stress_pa
                .iter()
                .map(|(_, s)| format!("{:.4}", s / target))
                .collect::<Vec<_>>(),
            ufr,
            fl.rebuilds + sim.rebuilds,
            t0.elapsed().as_secs_f64()
        );
    }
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
