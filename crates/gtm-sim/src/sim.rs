//! The [`Simulation`] and its cycle (architecture.md §2).
//!
//! Each step: neighbour list (rebuilt only when a particle or a wall moved more than half the skin)
//! → every contact of every law bucket computed in parallel from the state at the start of the
//! step → per-particle gather in a fixed order (CSR, no atomics) → wall forces and servo → leapfrog
//! → observers. The result is bit-identical for any thread count.

use crate::bucket::{
    force_pass, Balls, BallsAndWalls, Bucket, BucketSums, ChunkSums, ContactOut, TaggedBreak,
};
use crate::cracks::{BondLaw, BreakCounts, CrackRecord};
use crate::energy::EnergyLedger;
use crate::wall::{update_areas, Wall};
use gtm_contact::{
    FlatJoint, FlatJointParams, FlatJointState, Linear, LinearParams, LinearState, ParallelBond,
    ParallelBondParams, ParallelBondState,
};
use gtm_core::contact::{ContactFrame, ContactLaw, StoredFrame, TimestepStiffness};
use gtm_core::error::{require_non_negative, require_positive, require_range};
use gtm_core::material::{ContactMaterial, Material};
use gtm_core::particles::{Motion, ParticleStore};
use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_geom::neighbour::{BroadPhaseKind, NeighbourList};
use gtm_geom::walls::{wall_candidates, WallShape};
use gtm_integrate::wall::{servo_speed, WallMotion};
use gtm_integrate::{critical_timestep, density_scaling, leapfrog_with, MotionSettings, CHUNK};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

mod restore;
pub use restore::SIM_MAGIC;

/// Steps between two energy-balance checks of a run above the stable time-step limit.
pub const ENERGY_WATCH_INTERVAL: u64 = 10;
/// Largest relative energy-balance error `|H − H0 + D − W| / (|W| + D)` tolerated above the
/// stable limit (measured on the lab tests of the stability matrix: about 2e-5 at or below the
/// limit since a break books its exact energy drop, 8e-3 to 4e-2 before; 0.83 at twice the
/// limit).
pub const ENERGY_WATCH_LIMIT: Real = 0.1;

/// Run settings of a simulation. SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSettings {
    /// Safety factor f on the critical time step (`Δt = f Δt_crit`), 0 < f ≤ 1.
    pub timestep_factor: Real,
    /// Fixed time step \[s\] instead of `f Δt_crit` (checked against the stable limit).
    pub fixed_timestep_s: Option<Real>,
    /// Run even when the time step exceeds the stable estimate (for stability studies).
    pub allow_above_stable_limit: bool,
    /// Local damping coefficient α, 0 ≤ α < 1.
    pub local_damping: Real,
    /// Gravitational acceleration \[m/s²\].
    pub gravity_m_s2: Vec3,
    /// Verlet skin of the neighbour list \[m\]; `None`: 10 % of the mean radius.
    pub skin_m: Option<Real>,
    /// Broad phase of the neighbour search.
    pub broad_phase: BroadPhaseKind,
    /// Track the energy terms (a few extra flops per particle and contact).
    pub track_energy: bool,
    /// Density scaling (quasi-static packing only: time loses its meaning).
    pub density_scaling: bool,
    /// Keep a record of every bond and flat-joint element break (the crack log). Break counts are
    /// kept either way.
    #[serde(default)]
    pub record_cracks: bool,
}

impl Default for SimSettings {
    fn default() -> Self {
        SimSettings {
            timestep_factor: 0.5,
            fixed_timestep_s: None,
            allow_above_stable_limit: false,
            local_damping: 0.0,
            gravity_m_s2: Vec3::ZERO,
            skin_m: None,
            broad_phase: BroadPhaseKind::default(),
            track_energy: false,
            density_scaling: false,
            record_cracks: false,
        }
    }
}

impl SimSettings {
    /// Check the settings; errors name `{prefix}.field`.
    pub fn validate(&self, prefix: &str) -> Result<()> {
        require_positive(&format!("{prefix}.timestep_factor"), self.timestep_factor)?;
        if self.timestep_factor > 1.0 && !self.allow_above_stable_limit {
            return Err(GtmError::invalid(
                format!("{prefix}.timestep_factor"),
                self.timestep_factor,
                "must be <= 1: above 1 the time step exceeds the stable limit (set allow_above_stable_limit: true to run anyway)",
            ));
        }
        if let Some(dt) = self.fixed_timestep_s {
            require_positive(&format!("{prefix}.fixed_timestep_s"), dt)?;
        }
        require_range(
            &format!("{prefix}.local_damping"),
            self.local_damping,
            0.0,
            0.99,
        )?;
        for (c, v) in ["x", "y", "z"].iter().zip(self.gravity_m_s2.to_array()) {
            gtm_core::error::require_finite(&format!("{prefix}.gravity_m_s2.{c}"), v)?;
        }
        if let Some(s) = self.skin_m {
            require_positive(&format!("{prefix}.skin_m"), s)?;
        }
        Ok(())
    }
}

/// A particle–particle contact offered for bonding by [`Simulation::install_bonds`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BondCandidate {
    /// Piece 1 (the lower id).
    pub i: usize,
    /// Piece 2.
    pub j: usize,
    /// Contact gap \[m\] (negative when overlapping).
    pub gap: Real,
    /// The linear parameters the contact has from its materials.
    pub linear: LinearParams,
}

/// A contact about to enter a bucket: pair, parameters, state, frame, tag.
type NewContact<L> = (
    [u32; 2],
    <L as ContactLaw>::Params,
    <L as ContactLaw>::State,
    StoredFrame,
    u32,
);

/// The bond to install on a contact.
#[derive(Debug, Clone, PartialEq)]
pub enum BondChoice {
    /// A linear parallel bond.
    ParallelBond(ParallelBondParams),
    /// A flat joint.
    FlatJoint(FlatJointParams),
}

/// A per-step sample of the state, for `history.csv`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Sample {
    /// Simulated time \[s\].
    pub time: Real,
    /// Step count.
    pub step: u64,
    /// Time step \[s\].
    pub dt: Real,
    /// Kinetic energy \[J\].
    pub kinetic_energy: Real,
    /// Active contacts (ball–ball and ball–wall).
    pub contacts: usize,
    /// Mean unbalanced force over mean contact force.
    pub unbalanced_force_ratio: Real,
    /// Per wall: (name, force \[N\], position coordinate \[m\], stress \[Pa\]).
    pub walls: Vec<(String, Vec3, Real, Real)>,
}

/// Bytes held by a [`Simulation`], by part ([`Simulation::memory_use`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct MemoryUse {
    /// The particle arrays, the neighbour-list reference positions and the inverse masses.
    pub particles: usize,
    /// The neighbour list and its build buffers.
    pub neighbour_list: usize,
    /// Frictional ball–ball contacts.
    pub linear: usize,
    /// Ball–wall contacts.
    pub wall: usize,
    /// Parallel bonds.
    pub parallel_bond: usize,
    /// Flat joints.
    pub flat_joint: usize,
    /// Per-step outputs of every contact, the gather index, bonded keys, break buffers.
    pub outputs_and_gather: usize,
}

impl MemoryUse {
    /// The sum of every part \[bytes\].
    pub fn total(&self) -> usize {
        self.particles
            + self.neighbour_list
            + self.linear
            + self.wall
            + self.parallel_bond
            + self.flat_joint
            + self.outputs_and_gather
    }
}

/// Shared scratch space rebuilt from the persistent state (not checkpointed).
#[derive(Debug, Clone, Default)]
struct Scratch {
    out: Vec<ContactOut>,
    csr_offsets: Vec<u32>,
    csr_entries: Vec<u32>,
    inv_mass: Vec<Real>,
    inv_inertia: Vec<Real>,
    breaks: Vec<TaggedBreak>,
    pb_breaks: Vec<TaggedBreak>,
    chunk_sums: ChunkSums,
    chunk_energy: gtm_integrate::ChunkResults,
    wall_cands: Vec<u32>,
    wall_velocities: Vec<(Vec3, Real)>,
    valid: bool,
}

/// A DEM simulation: particles, walls, contacts per law, and the cycle.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Simulation {
    /// The particles.
    pub particles: ParticleStore,
    /// Particle materials (indexed by `particles.material`).
    pub materials: Vec<Material>,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Run settings.
    pub settings: SimSettings,
    /// Simulated time \[s\].
    pub time: Real,
    /// Steps taken.
    pub step: u64,
    /// Current time step \[s\].
    pub dt: Real,
    /// Critical time step estimate at the last rebuild \[s\].
    pub dt_critical: Real,
    /// Energy totals.
    pub energy: EnergyLedger,
    skin: Real,
    /// Frictional ball–ball contacts (the Verlet candidates that are not bonded).
    linear: Bucket<Linear>,
    /// Frictional ball–wall contacts, pairs `[particle, wall]`, sorted by `(wall, particle)`.
    wall_linear: Bucket<Linear>,
    /// Parallel-bonded contacts (persist by topology), sorted by pair.
    pbond: Bucket<ParallelBond>,
    /// Flat-jointed contacts (persist by topology), sorted by pair.
    fjoint: Bucket<FlatJoint>,
    /// Sorted keys of bonded pairs (excluded from the frictional bucket).
    bonded_keys: Vec<[u32; 2]>,
    /// Break counts by law and mode.
    pub breaks: BreakCounts,
    /// The crack log (only filled when `settings.record_cracks`).
    pub cracks: Vec<CrackRecord>,
    /// Positions at the last neighbour build.
    ref_pos: Vec<Vec3>,
    /// Wall position coordinates at the last neighbour build.
    ref_walls: Vec<WallShape>,
    /// Number of neighbour-list builds.
    pub rebuilds: u64,
    #[serde(skip, default = "default_nl")]
    nl: NeighbourList,
    #[serde(skip)]
    scratch: Scratch,
}

fn default_nl() -> NeighbourList {
    NeighbourList::new(BroadPhaseKind::default(), 1.0)
}

impl Simulation {
    /// A simulation of `particles` with `materials` and `walls`. Validates every input.
    pub fn new(
        particles: ParticleStore,
        materials: Vec<Material>,
        walls: Vec<Wall>,
        settings: SimSettings,
    ) -> Result<Self> {
        settings.validate("run")?;
        particles.validate()?;
        for (k, m) in materials.iter().enumerate() {
            m.validate(&format!("materials[{k}]"))?;
        }
        for (i, &m) in particles.material.iter().enumerate() {
            if m as usize >= materials.len() {
                return Err(GtmError::invalid(
                    format!("particles[{i}].material"),
                    m,
                    format!("there are only {} materials", materials.len()),
                ));
            }
        }
        let mut walls = walls;
        for (k, w) in walls.iter_mut().enumerate() {
            w.shape = w.shape.validated(&format!("walls[{k}]"))?;
            w.motion.validate(&format!("walls[{k}].motion"))?;
            require_positive(
                &format!("walls[{k}].effective_modulus_pa"),
                w.material.effective_modulus,
            )?;
            require_positive(
                &format!("walls[{k}].stiffness_ratio"),
                w.material.stiffness_ratio,
            )?;
            require_non_negative(&format!("walls[{k}].friction"), w.material.friction)?;
        }
        let mean_r = if particles.is_empty() {
            1.0
        } else {
            particles.radius.iter().sum::<Real>() / particles.len() as Real
        };
        let skin = settings.skin_m.unwrap_or(0.1 * mean_r);
        let nl = NeighbourList::new(settings.broad_phase, skin);
        let mut sim = Simulation {
            particles,
            materials,
            walls,
            settings,
            time: 0.0,
            step: 0,
            dt: 0.0,
            dt_critical: 0.0,
            energy: EnergyLedger::default(),
            skin,
            linear: Bucket::default(),
            wall_linear: Bucket::default(),
            pbond: Bucket::default(),
            fjoint: Bucket::default(),
            bonded_keys: Vec::new(),
            breaks: BreakCounts::default(),
            cracks: Vec::new(),
            ref_pos: Vec::new(),
            ref_walls: Vec::new(),
            rebuilds: 0,
            nl,
            scratch: Scratch::default(),
        };
        update_areas(&mut sim.walls);
        sim.rebuild_contacts()?;
        Ok(sim)
    }

    /// Bytes held by the simulation, by part (vector capacities; see [`MemoryUse`]).
    pub fn memory_use(&self) -> MemoryUse {
        use std::mem::size_of;
        let p = &self.particles;
        let v3 = size_of::<Vec3>();
        let r = size_of::<Real>();
        let particles = (p.pos.capacity()
            + p.pos0.capacity()
            + p.vel.capacity()
            + p.omega.capacity()
            + p.force.capacity()
            + p.torque.capacity()
            + p.external_force.capacity()
            + self.ref_pos.capacity())
            * v3
            + (p.radius.capacity()
                + p.mass.capacity()
                + p.inertia.capacity()
                + self.scratch.inv_mass.capacity()
                + self.scratch.inv_inertia.capacity())
                * r
            + (p.material.capacity() + p.mineral.capacity() + p.grain.capacity())
                * size_of::<u32>()
            + p.motion.capacity() * size_of::<Motion>();
        let s = &self.scratch;
        MemoryUse {
            particles,
            neighbour_list: self.nl.memory_bytes(),
            linear: self.linear.memory_bytes(),
            wall: self.wall_linear.memory_bytes(),
            parallel_bond: self.pbond.memory_bytes(),
            flat_joint: self.fjoint.memory_bytes(),
            outputs_and_gather: s.out.capacity() * size_of::<ContactOut>()
                + (s.csr_offsets.capacity() + s.csr_entries.capacity() + s.wall_cands.capacity())
                    * size_of::<u32>()
                + self.bonded_keys.capacity() * size_of::<[u32; 2]>()
                + (s.breaks.capacity() + s.pb_breaks.capacity()) * size_of::<TaggedBreak>(),
        }
    }

    /// The Verlet skin \[m\].
    pub fn skin(&self) -> Real {
        self.skin
    }

    /// The frictional ball–ball contact bucket.
    pub fn linear_contacts(&self) -> &Bucket<Linear> {
        &self.linear
    }

    /// The ball–wall contact bucket.
    pub fn wall_contacts(&self) -> &Bucket<Linear> {
        &self.wall_linear
    }

    /// The parallel-bond bucket.
    pub fn parallel_bonds(&self) -> &Bucket<ParallelBond> {
        &self.pbond
    }

    /// The flat-joint bucket.
    pub fn flat_joints(&self) -> &Bucket<FlatJoint> {
        &self.fjoint
    }

    /// Per-contact outputs of the last step, in the order frictional, wall, parallel-bond,
    /// flat-joint contacts (see [`Simulation::output_offsets`]).
    pub fn contact_outputs(&self) -> &[ContactOut] {
        &self.scratch.out
    }

    /// Start of each bucket in [`Simulation::contact_outputs`]: `[linear, wall, parallel bond,
    /// flat joint, end]`.
    pub fn output_offsets(&self) -> [usize; 5] {
        let a = self.linear.len();
        let b = a + self.wall_linear.len();
        let c = b + self.pbond.len();
        let d = c + self.fjoint.len();
        [0, a, b, c, d]
    }

    /// Whether the neighbour list must be rebuilt: some particle moved more than half the skin,
    /// or some wall moved (or changed radius) by more than half the skin, since the last build.
    pub fn needs_rebuild(&self) -> bool {
        if !self.scratch.valid || self.ref_pos.len() != self.particles.len() {
            return true;
        }
        let h2 = 0.25 * self.skin * self.skin;
        let moved = self
            .particles
            .pos
            .par_iter()
            .zip(self.ref_pos.par_iter())
            .any(|(a, b)| (*a - *b).length_squared() > h2);
        if moved {
            return true;
        }
        self.walls
            .iter()
            .zip(self.ref_walls.iter())
            .any(|(w, r)| wall_moved(&w.shape, r) > 0.5 * self.skin)
    }

    /// Mark everything derived from the geometry (neighbour list, contact parameters, time step)
    /// stale: call after changing radii, removing particles or moving walls by hand.
    pub fn invalidate(&mut self) {
        self.scratch.valid = false;
    }

    /// Rebuild the neighbour list, the contact buckets (state carried by a sorted merge on the pair
    /// key), the gather index, the time step and the inertial masses.
    pub fn rebuild_contacts(&mut self) -> Result<()> {
        let n = self.particles.len();
        self.ref_pos.clone_from(&self.particles.pos);
        self.ref_walls = self.walls.iter().map(|w| w.shape).collect();
        self.nl.rebuild(&self.ref_pos, &self.particles.radius);
        self.rebuilds += 1;
        // Frictional ball–ball contacts: candidates minus bonded pairs, merged with the old bucket.
        let old = std::mem::take(&mut self.linear);
        let mut new: Bucket<Linear>;
        {
            let cands = self.nl.candidates();
            new = Bucket::with_capacity(cands.len().saturating_sub(self.bonded_keys.len()));
            let (mut o, mut b) = (0usize, 0usize);
            for &pair in cands {
                while b < self.bonded_keys.len() && self.bonded_keys[b] < pair {
                    b += 1;
                }
                if b < self.bonded_keys.len() && self.bonded_keys[b] == pair {
                    continue;
                }
                while o < old.pairs.len() && old.pairs[o] < pair {
                    o += 1;
                }
                let (state, frame) = if o < old.pairs.len() && old.pairs[o] == pair {
                    (old.state[o], old.frame[o])
                } else {
                    Default::default()
                };
                let params = self.ball_ball_params(pair[0] as usize, pair[1] as usize);
                new.push(pair, params, state, frame, 0);
            }
        }
        self.linear = new;
        // Ball–wall contacts, keyed (wall, particle).
        let old = std::mem::take(&mut self.wall_linear);
        let mut new: Bucket<Linear> = Bucket::default();
        let mut o = 0usize;
        let mut cands = std::mem::take(&mut self.scratch.wall_cands);
        for (w, wall) in self.walls.iter().enumerate() {
            wall_candidates(
                &wall.shape,
                &self.particles.pos,
                &self.particles.radius,
                self.skin,
                &mut cands,
            );
            for &i in cands.iter() {
                let key = (w as u32, i);
                while o < old.pairs.len() && (old.pairs[o][1], old.pairs[o][0]) < key {
                    o += 1;
                }
                let (state, frame) =
                    if o < old.pairs.len() && (old.pairs[o][1], old.pairs[o][0]) == key {
                        (old.state[o], old.frame[o])
                    } else {
                        Default::default()
                    };
                let i = i as usize;
                let params = LinearParams::ball_wall(
                    &wall.material,
                    self.particles.radius[i],
                    self.particles.mass[i],
                );
                new.push([i as u32, w as u32], params, state, frame, 0);
            }
        }
        self.scratch.wall_cands = cands;
        self.wall_linear = new;
        self.build_gather_index();
        self.update_timestep()?;
        self.scratch.valid = true;
        let _ = n;
        Ok(())
    }

    fn ball_ball_params(&self, i: usize, j: usize) -> LinearParams {
        let p = &self.particles;
        let mi = &self.materials[p.material[i] as usize];
        let mj = &self.materials[p.material[j] as usize];
        let cm = if p.material[i] == p.material[j] {
            ContactMaterial::of(mi)
        } else {
            ContactMaterial::mix(mi, mj)
        };
        LinearParams::ball_ball(&cm, p.radius[i], p.radius[j], p.mass[i], p.mass[j])
    }

    /// Build the CSR gather index: for each particle, the global output indices of its contacts
    /// in ascending order, the low bit telling whether it is piece 2.
    fn build_gather_index(&mut self) {
        let n = self.particles.len();
        let [_, off_w, off_pb, off_fj, total] = self.output_offsets();
        let s = &mut self.scratch;
        s.out.clear();
        s.out.resize(total, ContactOut::default());
        s.csr_offsets.clear();
        s.csr_offsets.resize(n + 1, 0);
        for p in &self.linear.pairs {
            s.csr_offsets[p[0] as usize + 1] += 1;
            s.csr_offsets[p[1] as usize + 1] += 1;
        }
        for p in &self.wall_linear.pairs {
            s.csr_offsets[p[0] as usize + 1] += 1;
        }
        for p in self.pbond.pairs.iter().chain(self.fjoint.pairs.iter()) {
            s.csr_offsets[p[0] as usize + 1] += 1;
            s.csr_offsets[p[1] as usize + 1] += 1;
        }
        for i in 0..n {
            s.csr_offsets[i + 1] += s.csr_offsets[i];
        }
        s.csr_entries.clear();
        s.csr_entries.resize(s.csr_offsets[n] as usize, 0);
        let mut fill: Vec<u32> = s.csr_offsets[..n].to_vec();
        let mut put = |particle: u32, entry: u32| {
            let f = &mut fill[particle as usize];
            s.csr_entries[*f as usize] = entry;
            *f += 1;
        };
        for (c, p) in self.linear.pairs.iter().enumerate() {
            put(p[0], (c as u32) << 1);
            put(p[1], ((c as u32) << 1) | 1);
        }
        for (c, p) in self.wall_linear.pairs.iter().enumerate() {
            put(p[0], ((off_w + c) as u32) << 1);
        }
        for (c, p) in self.pbond.pairs.iter().enumerate() {
            put(p[0], ((off_pb + c) as u32) << 1);
            put(p[1], (((off_pb + c) as u32) << 1) | 1);
        }
        for (c, p) in self.fjoint.pairs.iter().enumerate() {
            put(p[0], ((off_fj + c) as u32) << 1);
            put(p[1], (((off_fj + c) as u32) << 1) | 1);
        }
    }

    /// Per-particle translational and rotational stiffness sums over all contacts (candidates
    /// included) for the critical time step.
    fn stiffness_sums(&self) -> (Vec<Real>, Vec<Real>) {
        let n = self.particles.len();
        let r = &self.particles.radius;
        let mut kt = vec![0.0; n];
        let mut kr = vec![0.0; n];
        let mut add = |i: usize, k: TimestepStiffness| {
            kt[i] += k.kn.max(k.ks);
            kr[i] += k.k_twist.max(k.k_bend) + k.ks * r[i] * r[i];
        };
        for (c, p) in self.linear.pairs.iter().enumerate() {
            let k = Linear::stiffness(&self.linear.params[c], &self.linear.state[c]);
            add(p[0] as usize, k);
            add(p[1] as usize, k);
        }
        for (c, p) in self.wall_linear.pairs.iter().enumerate() {
            let k = Linear::stiffness(&self.wall_linear.params[c], &self.wall_linear.state[c]);
            add(p[0] as usize, k);
        }
        for (c, p) in self.pbond.pairs.iter().enumerate() {
            let k = ParallelBond::stiffness(&self.pbond.params[c], &self.pbond.state[c]);
            add(p[0] as usize, k);
            add(p[1] as usize, k);
        }
        for (c, p) in self.fjoint.pairs.iter().enumerate() {
            let k = FlatJoint::stiffness(&self.fjoint.params[c], &self.fjoint.state[c]);
            add(p[0] as usize, k);
            add(p[1] as usize, k);
        }
        // A particle without any candidate contact: assume one contact with an equal twin, so
        // that the step stays sensible while contacts form.
        for i in 0..n {
            if kt[i] == 0.0 {
                let m = &self.materials[self.particles.material[i] as usize];
                let kn = std::f64::consts::PI * r[i] * m.effective_modulus_pa / 2.0;
                let ks = kn / m.stiffness_ratio;
                kt[i] = kn.max(ks);
                kr[i] = ks * r[i] * r[i];
            }
        }
        (kt, kr)
    }

    /// Recompute the critical time step and the time step; check a fixed step against the limit.
    fn update_timestep(&mut self) -> Result<()> {
        let n = self.particles.len();
        if n == 0 {
            self.dt = self.settings.fixed_timestep_s.unwrap_or(1.0);
            self.dt_critical = self.dt;
            return Ok(());
        }
        let (kt, kr) = self.stiffness_sums();
        let p = &self.particles;
        let f = self.settings.timestep_factor;
        if self.settings.density_scaling {
            let dt = match self.settings.fixed_timestep_s {
                Some(dt) => dt,
                None => {
                    // The mean of the per-particle limits with true masses.
                    let mut sum = 0.0;
                    for i in 0..n {
                        let (d, _) = critical_timestep(
                            &p.mass[i..=i],
                            &p.inertia[i..=i],
                            &kt[i..=i],
                            &kr[i..=i],
                        )
                        .unwrap_or((1.0, i));
                        sum += d;
                    }
                    f * sum / n as Real
                }
            };
            let (im, ii) = density_scaling(p, &kt, &kr, dt, f);
            self.scratch.inv_mass = im;
            self.scratch.inv_inertia = ii;
            self.dt = dt;
            self.dt_critical = dt / f;
            return Ok(());
        }
        let (dtc, _) = critical_timestep(&p.mass, &p.inertia, &kt, &kr).unwrap_or((1.0, 0));
        self.dt_critical = dtc;
        self.dt = match self.settings.fixed_timestep_s {
            Some(dt) => {
                if dt > dtc && !self.settings.allow_above_stable_limit {
                    return Err(GtmError::TimestepTooLarge {
                        dt,
                        dt_crit: dtc,
                        factor: dt / dtc,
                    });
                }
                dt
            }
            None => f * dtc,
        };
        self.scratch.inv_mass = p.mass.iter().map(|m| 1.0 / m).collect();
        self.scratch.inv_inertia = p.inertia.iter().map(|m| 1.0 / m).collect();
        Ok(())
    }

    /// Restore the derived data after deserialising a checkpoint: the neighbour list is rebuilt from
    /// the positions of its last build, so the run continues bit for bit.
    fn restore_derived(&mut self) -> Result<()> {
        self.nl = NeighbourList::new(self.settings.broad_phase, self.skin);
        self.nl.rebuild(&self.ref_pos, &self.particles.radius);
        self.build_gather_index();
        let dt = self.dt;
        let dtc = self.dt_critical;
        self.update_timestep()?;
        self.dt = dt;
        self.dt_critical = dtc;
        self.scratch.valid = true;
        Ok(())
    }

    /// Serialise the whole state (binary, exact), in the envelope of [`crate::envelope`] with
    /// the magic [`SIM_MAGIC`].
    pub fn checkpoint(&self) -> Result<Vec<u8>> {
        crate::envelope::encode(SIM_MAGIC, self, "checkpoint")
    }

    /// Restore a simulation from [`Simulation::checkpoint`] bytes.
    ///
    /// # Errors
    /// [`GtmError::Parse`] (file `checkpoint`) when the bytes are not a checkpoint of this
    /// version, are truncated or damaged (checksum) or do not decode;
    /// [`GtmError::InvalidInput`] naming the place (`checkpoint: fjoint.pairs[3]`) when the
    /// decoded state is inconsistent (an index out of range, arrays of different lengths, a
    /// NaN, an invalid parameter); the errors of the time-step check.
    pub fn from_checkpoint(bytes: &[u8]) -> Result<Self> {
        let mut sim: Simulation = crate::envelope::decode(SIM_MAGIC, bytes, "checkpoint")?;
        sim.check_restored()?;
        sim.restore_derived()?;
        Ok(sim)
    }

    /// Advance `n` steps.
    pub fn run(&mut self, n: u64) -> Result<()> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// The force phase of a step: rebuild the neighbour list if needed, run every bucket's
    /// force pass (in parallel) from the current state, gather the resultants into
    /// `particles.force`/`torque`, and count the breaks. Does not move anything. Returns the sums
    /// over the buckets.
    pub fn compute_forces(&mut self) -> Result<BucketSums> {
        if self.needs_rebuild() {
            self.rebuild_contacts()?;
        }
        let dt = self.dt;
        // The strain energy is summed whenever `step` keeps the ledger (also above the limit).
        let track = self.settings.track_energy || self.above_stable_limit();
        // Force pass, bucket by bucket, each in parallel.
        let [_, off_w, off_pb, off_fj, _] = self.output_offsets();
        let s = &mut self.scratch;
        s.breaks.clear();
        let (out_lin, rest) = s.out.split_at_mut(off_w);
        let (out_wall, rest) = rest.split_at_mut(off_pb - off_w);
        let (out_pb, out_fj) = rest.split_at_mut(off_fj - off_pb);
        let mut sums = force_pass::<Linear, _, false>(
            &mut self.linear,
            &Balls(&self.particles),
            dt,
            track,
            out_lin,
            &mut s.breaks,
            &mut s.chunk_sums,
        );
        let ws = force_pass::<Linear, _, false>(
            &mut self.wall_linear,
            &BallsAndWalls {
                particles: &self.particles,
                walls: &self.walls,
            },
            dt,
            track,
            out_wall,
            &mut s.breaks,
            &mut s.chunk_sums,
        );
        sums = add_sums(sums, ws);
        let mut pb_breaks = std::mem::take(&mut s.pb_breaks);
        pb_breaks.clear();
        if !self.pbond.is_empty() {
            let bs = force_pass::<ParallelBond, _, true>(
                &mut self.pbond,
                &Balls(&self.particles),
                dt,
                track,
                out_pb,
                &mut pb_breaks,
                &mut s.chunk_sums,
            );
            sums = add_sums(sums, bs);
        }
        if !self.fjoint.is_empty() {
            let bs = force_pass::<FlatJoint, _, true>(
                &mut self.fjoint,
                &Balls(&self.particles),
                dt,
                track,
                out_fj,
                &mut s.breaks,
                &mut s.chunk_sums,
            );
            sums = add_sums(sums, bs);
        }
        let fj_breaks = std::mem::take(&mut s.breaks);
        // Gather per particle in a fixed order.
        gather(
            &s.csr_offsets,
            &s.csr_entries,
            &s.out,
            &mut self.particles.force,
            &mut self.particles.torque,
        );
        self.record_breaks(BondLaw::ParallelBond, &pb_breaks);
        self.record_breaks(BondLaw::FlatJoint, &fj_breaks);
        self.scratch.breaks = fj_breaks;
        self.scratch.pb_breaks = pb_breaks;
        Ok(sums)
    }

    /// One cycle: forces, walls and servo, law of motion, energy, wall motion.
    ///
    /// Above the stable limit (`dt > dt_critical`, only with `allow_above_stable_limit`) the
    /// energy ledger is kept whatever `track_energy` says, and every
    /// [`ENERGY_WATCH_INTERVAL`] steps the relative balance error
    /// `|H − H0 + D − W| / (|W| + D)` is checked: above [`ENERGY_WATCH_LIMIT`] the run stops with
    /// [`GtmError::Unstable`] instead of producing energy from nothing.
    pub fn step(&mut self) -> Result<()> {
        let sums = self.compute_forces()?;
        let dt = self.dt;
        let above_limit = self.above_stable_limit();
        let track = self.settings.track_energy || above_limit;
        // Walls: forces, stresses, servo.
        self.measure_walls();
        let mut old_wall_v = std::mem::take(&mut self.scratch.wall_velocities);
        old_wall_v.clear();
        if track {
            old_wall_v.extend(self.walls.iter().map(|w| (w.velocity, w.radial_velocity)));
        }
        self.servo(dt);
        // Law of motion.
        let ms = MotionSettings {
            dt,
            local_damping: self.settings.local_damping,
            gravity: self.settings.gravity_m_s2,
            track_energy: track,
        };
        let e = leapfrog_with(
            &mut self.particles,
            &self.scratch.inv_mass,
            &self.scratch.inv_inertia,
            &ms,
            self.step,
            &mut self.scratch.chunk_energy,
        )?;
        // Energy.
        if track {
            let mut wall_work = 0.0;
            let mut wall_corr = 0.0;
            for (w, &(v0, r0)) in self.walls.iter_mut().zip(old_wall_v.iter()) {
                let vbar = 0.5 * (v0 + w.velocity);
                let rbar = 0.5 * (r0 + w.radial_velocity);
                let pw = w.force.dot(vbar) + radial_power(w, rbar);
                let ww = -dt * pw;
                w.work += ww;
                wall_work += ww;
                wall_corr +=
                    0.5 * dt * (w.force.dot(w.velocity) + radial_power(w, w.radial_velocity));
            }
            let led = &mut self.energy;
            led.kinetic = e.kinetic;
            led.strain = sums.strain;
            led.correction = e.correction + wall_corr;
            if led.reference.is_none() {
                led.reference = Some(led.mechanical());
            } else {
                led.slip += sums.slip;
                led.dashpot += sums.dashpot;
                led.bond_break += sums.bond_break;
                led.damping += e.damping;
                led.gravity_work += e.gravity_work;
                led.prescribed_work += e.prescribed_work;
                led.applied_work += e.applied_work;
                led.wall_work += wall_work;
            }
        }
        self.scratch.wall_velocities = old_wall_v;
        for w in self.walls.iter_mut() {
            w.advance(dt);
        }
        update_areas(&mut self.walls);
        self.time += dt;
        self.step += 1;
        if above_limit && self.step % ENERGY_WATCH_INTERVAL == 0 {
            let led = &self.energy;
            let scale = led.external_work().abs() + led.dissipated();
            let err = led.balance_error().abs();
            if scale > 0.0 && err > ENERGY_WATCH_LIMIT * scale {
                return Err(GtmError::Unstable {
                    step: self.step,
                    particle: 0,
                    what: format!(
                        "the time step {dt:.4e} s is {:.2} times the stable limit and the energy balance is open by {:.1} % of the work and dissipation; lower `timestep_factor` to 1 or below",
                        dt / self.dt_critical,
                        100.0 * err / scale
                    ),
                });
            }
        }
        Ok(())
    }

    /// Whether the time step exceeds the stable limit (`Δt > Δt_crit`, only possible with
    /// `allow_above_stable_limit`): the energy ledger is then kept whatever `track_energy` says.
    fn above_stable_limit(&self) -> bool {
        self.dt_critical > 0.0 && self.dt > self.dt_critical * (1.0 + 1e-12)
    }

    fn measure_walls(&mut self) {
        for w in self.walls.iter_mut() {
            w.force = Vec3::ZERO;
            w.normal_force = 0.0;
            w.contacts = 0;
            w.kn_sum = 0.0;
        }
        let off_w = self.linear.len();
        for (c, p) in self.wall_linear.pairs.iter().enumerate() {
            let o = &self.scratch.out[off_w + c];
            if o.active {
                let w = &mut self.walls[p[1] as usize];
                w.force += o.force;
                w.normal_force += o.normal_force;
                w.contacts += 1;
                w.kn_sum += self.wall_linear.params[c].kn;
            }
        }
    }

    fn servo(&mut self, dt: Real) {
        for w in self.walls.iter_mut() {
            if let WallMotion::Servo {
                target_stress_pa,
                relaxation,
                max_speed_m_s,
            } = w.motion
            {
                let v = servo_speed(
                    w.stress(),
                    target_stress_pa,
                    w.current_area,
                    w.kn_sum,
                    dt,
                    relaxation,
                    max_speed_m_s,
                );
                match w.shape {
                    WallShape::Plane { normal, .. } => w.velocity = normal * v,
                    WallShape::CylinderInside { .. } => w.radial_velocity = -v,
                }
            }
        }
    }

    /// Number of active contacts at the last step (ball–ball of every law, ball–wall).
    pub fn active_contacts(&self) -> (usize, usize) {
        let [_, off_w, off_pb, _, _] = self.output_offsets();
        let out = &self.scratch.out;
        let active = |r: &[ContactOut]| r.iter().filter(|o| o.active).count();
        let b = active(&out[off_w..off_pb]);
        (active(&out[..off_w]) + active(&out[off_pb..]), b)
    }

    /// Count (and, when asked, log) the breaks of one bonded bucket. (Their share of the energy
    /// balance comes with the force pass's sums: [`BucketSums::bond_break`].)
    fn record_breaks(&mut self, law: BondLaw, breaks: &[TaggedBreak]) {
        for b in breaks {
            self.breaks.count(law, b.event.mode);
            if self.settings.record_cracks {
                let (pair, tag) = match law {
                    BondLaw::ParallelBond => {
                        (self.pbond.pairs[b.contact], self.pbond.tag[b.contact])
                    }
                    BondLaw::FlatJoint => {
                        (self.fjoint.pairs[b.contact], self.fjoint.tag[b.contact])
                    }
                };
                self.cracks.push(CrackRecord {
                    time_s: self.time,
                    step: self.step,
                    law,
                    contact: b.contact as u32,
                    particles: pair,
                    position_m: b.point + b.frame.from_plane(b.event.offset),
                    normal: b.frame.n,
                    radius_m: b.event.size,
                    mode: b.event.mode,
                    element: b.event.element,
                    tag,
                    sigma_pa: b.event.sigma,
                    tau_pa: b.event.tau,
                    strength_pa: b.event.strength,
                    energy_j: b.event.energy,
                });
            }
        }
    }

    /// Install bonds (physics.md §5 step 4): every particle–particle contact whose gap is at or
    /// below `installation_gap` \[m\] is offered to `rule`, which returns the bond to install and
    /// its class tag, or `None` to leave the contact frictional. A chosen contact leaves the
    /// frictional bucket (its linear force is kept by a parallel bond, as PFC does); bonds start
    /// stress-free. Contacts that form later are frictional with the material's linear law.
    /// Returns the number of parallel bonds and flat joints installed.
    pub fn install_bonds(
        &mut self,
        installation_gap: Real,
        mut rule: impl FnMut(&BondCandidate) -> Option<(BondChoice, u32)>,
    ) -> Result<(usize, usize)> {
        require_range(
            "installation_gap",
            installation_gap,
            -Real::INFINITY,
            self.skin,
        )
        .map_err(|_| {
            GtmError::invalid(
                "installation_gap",
                installation_gap,
                format!(
                    "must be finite and at most the Verlet skin {:e} m",
                    self.skin
                ),
            )
        })?;
        self.rebuild_contacts()?;
        let p = &self.particles;
        let mut new_pb: Vec<(
            [u32; 2],
            ParallelBondParams,
            ParallelBondState,
            StoredFrame,
            u32,
        )> = Vec::new();
        let mut new_fj: Vec<([u32; 2], FlatJointParams, FlatJointState, StoredFrame, u32)> =
            Vec::new();
        for c in 0..self.linear.len() {
            let pair = self.linear.pairs[c];
            let (i, j) = (pair[0] as usize, pair[1] as usize);
            let d = p.pos[j] - p.pos[i];
            let gap = d.length() - p.radius[i] - p.radius[j];
            if gap > installation_gap {
                continue;
            }
            let cand = BondCandidate {
                i,
                j,
                gap,
                linear: self.linear.params[c],
            };
            let Some((choice, tag)) = rule(&cand) else {
                continue;
            };
            let lin_state: LinearState = self.linear.state[c];
            let frame: StoredFrame = if lin_state.active {
                self.linear.frame[c]
            } else {
                ContactFrame::from_normal(d.normalize()).into()
            };
            match choice {
                BondChoice::ParallelBond(bp) => {
                    bp.validate()?;
                    new_pb.push((pair, bp, ParallelBondState::bonded(lin_state), frame, tag));
                }
                BondChoice::FlatJoint(fp) => {
                    fp.validate()?;
                    let st = FlatJointState::install(&fp);
                    new_fj.push((pair, fp, st, frame, tag));
                }
            }
        }
        let counts = (new_pb.len(), new_fj.len());
        // Merge into the (sorted) bonded buckets.
        fn merge<L: ContactLaw>(b: &mut Bucket<L>, new: Vec<NewContact<L>>) {
            if new.is_empty() {
                return;
            }
            let old = std::mem::take(b);
            let mut all: Vec<NewContact<L>> = old
                .pairs
                .into_iter()
                .zip(old.params)
                .zip(old.state)
                .zip(old.frame)
                .zip(old.tag)
                .map(|((((a, p), s), f), t)| (a, p, s, f, t))
                .collect();
            all.extend(new);
            all.sort_by_key(|x| x.0);
            all.dedup_by_key(|x| x.0);
            *b = Bucket::with_capacity(all.len());
            for (a, p, s, f, t) in all {
                b.push(a, p, s, f, t);
            }
        }
        merge(&mut self.pbond, new_pb);
        merge(&mut self.fjoint, new_fj);
        self.bonded_keys = self
            .pbond
            .pairs
            .iter()
            .chain(self.fjoint.pairs.iter())
            .copied()
            .collect();
        self.bonded_keys.sort_unstable();
        self.rebuild_contacts()?;
        Ok(counts)
    }

    /// Bond every contact whose gap is at or below `installation_gap` \[m\] with the same
    /// flat joint (via [`Simulation::install_bonds`]): effective modulus `modulus_pa`, stiffness
    /// ratio `stiffness_ratio`, friction `friction`, `strength`, `N_r = 1`, `N_α = 3`, radius
    /// multiplier 1, bonded, tag 0; `kn = E/(R_i + R_j)` per contact from its radii. The bonded
    /// one-material block of tests and examples. Returns the flat joints installed.
    ///
    /// # Errors
    /// An invalid flat-joint parameter (named) or installation gap.
    pub fn install_uniform_flat_joints(
        &mut self,
        installation_gap: Real,
        modulus_pa: Real,
        stiffness_ratio: Real,
        friction: Real,
        strength: gtm_contact::BondStrength,
    ) -> Result<usize> {
        let radius = self.particles.radius.clone();
        let mut err = None;
        let (_, fj) =
            self.install_bonds(installation_gap, |c| {
                match FlatJointParams::ball_ball(
                    modulus_pa,
                    stiffness_ratio,
                    radius[c.i],
                    radius[c.j],
                    1.0,
                    friction,
                    strength,
                    1,
                    3,
                    gtm_contact::Microstructure::Bonded,
                ) {
                    Ok(p) => Some((BondChoice::FlatJoint(p), 0)),
                    Err(e) => {
                        err.get_or_insert(e);
                        None
                    }
                }
            })?;
        match err {
            Some(e) => Err(e),
            None => Ok(fj),
        }
    }

    /// Mutable access to the parameters of the bonded contacts (for strength scatter): calls `f`
    /// for every parallel bond and every flat joint, in bucket order.
    pub fn for_each_bond_strength(
        &mut self,
        mut f: impl FnMut(BondLaw, usize, &mut gtm_contact::BondStrength),
    ) {
        for (c, p) in self.pbond.params.iter_mut().enumerate() {
            f(BondLaw::ParallelBond, c, &mut p.strength);
        }
        for (c, p) in self.fjoint.params.iter_mut().enumerate() {
            f(BondLaw::FlatJoint, c, &mut p.strength);
        }
    }

    /// `(mean unbalanced force of the free particles, mean force of the active contacts)` \[N\]
    /// at the last step.
    pub fn force_means(&self) -> (Real, Real) {
        let p = &self.particles;
        let g = self.settings.gravity_m_s2;
        let mut fu = 0.0;
        let mut nf = 0usize;
        for i in 0..p.len() {
            if p.motion[i] == Motion::Free {
                fu += (p.force[i] + g * p.mass[i] + p.external_force[i]).length();
                nf += 1;
            }
        }
        let mut fc = 0.0;
        let mut nc = 0usize;
        for o in &self.scratch.out {
            if o.active {
                fc += o.force.length();
                nc += 1;
            }
        }
        (
            if nf > 0 { fu / nf as Real } else { 0.0 },
            if nc > 0 { fc / nc as Real } else { 0.0 },
        )
    }

    /// Mean unbalanced force of the free particles over the mean force of the active contacts.
    /// (0 when there are no contacts.)
    pub fn unbalanced_force_ratio(&self) -> Real {
        let (fu, fc) = self.force_means();
        if fc > 0.0 {
            fu / fc
        } else {
            0.0
        }
    }

    /// A history sample of the current state.
    pub fn sample(&self) -> Sample {
        let (a, b) = self.active_contacts();
        Sample {
            time: self.time,
            step: self.step,
            dt: self.dt,
            kinetic_energy: gtm_integrate::kinetic_energy(&self.particles),
            contacts: a + b,
            unbalanced_force_ratio: self.unbalanced_force_ratio(),
            walls: self
                .walls
                .iter()
                .map(|w| (w.name.clone(), w.force, w.position_coordinate(), w.stress()))
                .collect(),
        }
    }

    /// Number of contacts (active or not) of each particle at the last step.
    pub fn contact_counts(&self) -> Vec<u32> {
        let s = &self.scratch;
        (0..self.particles.len())
            .map(|i| {
                s.csr_entries[s.csr_offsets[i] as usize..s.csr_offsets[i + 1] as usize]
                    .iter()
                    .filter(|&&e| s.out[(e >> 1) as usize].active)
                    .count() as u32
            })
            .collect()
    }
}

fn radial_power(w: &Wall, rate: Real) -> Real {
    match w.shape {
        WallShape::CylinderInside { .. } => rate * w.normal_force,
        WallShape::Plane { .. } => 0.0,
    }
}

fn add_sums(a: BucketSums, b: BucketSums) -> BucketSums {
    BucketSums {
        slip: a.slip + b.slip,
        dashpot: a.dashpot + b.dashpot,
        bond_break: a.bond_break + b.bond_break,
        strain: a.strain + b.strain,
        active: a.active + b.active,
    }
}

/// Largest distance a wall surface moved between two shapes of the same wall \[m\].
fn wall_moved(a: &WallShape, b: &WallShape) -> Real {
    match (a, b) {
        (WallShape::Plane { point: p1, .. }, WallShape::Plane { point: p2, .. }) => {
            (*p1 - *p2).length()
        }
        (
            WallShape::CylinderInside {
                base: b1,
                radius: r1,
                ..
            },
            WallShape::CylinderInside {
                base: b2,
                radius: r2,
                ..
            },
        ) => (*b1 - *b2).length() + (r1 - r2).abs(),
        _ => Real::INFINITY,
    }
}

/// Per-particle gather: `F_i = Σ ±F_c`, `T_i = Σ T_c,side` over the particle's contacts in
/// ascending contact order. Race-free and independent of the thread count.
fn gather(
    offsets: &[u32],
    entries: &[u32],
    out: &[ContactOut],
    force: &mut [Vec3],
    torque: &mut [Vec3],
) {
    force
        .par_chunks_mut(CHUNK)
        .zip(torque.par_chunks_mut(CHUNK))
        .enumerate()
        .for_each(|(c, (f, t))| {
            let base = c * CHUNK;
            for k in 0..f.len() {
                let i = base + k;
                let mut fs = Vec3::ZERO;
                let mut ts = Vec3::ZERO;
                for &e in &entries[offsets[i] as usize..offsets[i + 1] as usize] {
                    let o = &out[(e >> 1) as usize];
                    if e & 1 == 1 {
                        fs += o.force;
                        ts += o.torque2;
                    } else {
                        fs -= o.force;
                        ts += o.torque1;
                    }
                }
                f[k] = fs;
                t[k] = ts;
            }
        });
}

#[cfg(test)]
mod tests {
    use super::*;
    use gtm_contact::{BondStrength, Microstructure};

    fn pair_sim() -> Simulation {
        let mut p = ParticleStore::new();
        p.push(Vec3::ZERO, 1e-3, 2650.0, 0).unwrap();
        p.push(Vec3::new(1.999e-3, 0.0, 0.0), 1e-3, 2650.0, 0)
            .unwrap();
        let mat = Material {
            name: "m".into(),
            density_kg_m3: 2650.0,
            effective_modulus_pa: 50e9,
            stiffness_ratio: 2.0,
            friction: 0.5,
            normal_damping_ratio: 0.0,
            shear_damping_ratio: 0.0,
        };
        Simulation::new(p, vec![mat], vec![], SimSettings::default()).unwrap()
    }

    fn bond_with(sim: &mut Simulation, nr: u16, nal: u16) {
        let s = BondStrength::new(1e6, 1e6, 0.5).unwrap();
        sim.install_bonds(0.0, |_| {
            let fj = FlatJointParams::ball_ball(
                50e9,
                2.0,
                1e-3,
                1e-3,
                1.0,
                0.5,
                s,
                nr,
                nal,
                Microstructure::Bonded,
            )
            .unwrap();
            Some((BondChoice::FlatJoint(fj), 0))
        })
        .unwrap();
    }

    /// The memory report counts each bucket's arrays and, for flat joints larger than the inline
    /// layout, the element states on the heap; an empty bucket costs nothing.
    #[test]
    fn memory_use_counts_buckets_and_heap() {
        use std::mem::size_of;
        let mut small = pair_sim();
        let before = small.memory_use();
        assert_eq!(before.flat_joint, 0);
        assert_eq!(before.parallel_bond, 0);
        assert!(before.particles >= 2 * (8 * size_of::<Vec3>() + 3 * size_of::<Real>()));
        bond_with(&mut small, 1, 3);
        let inline = small.memory_use().flat_joint;
        let per = size_of::<FlatJointParams>()
            + size_of::<FlatJointState>()
            + size_of::<StoredFrame>()
            + size_of::<[u32; 2]>()
            + size_of::<u32>();
        assert!(inline >= per, "{inline} < {per}");
        let mut large = pair_sim();
        bond_with(&mut large, 2, 4);
        let heap = large.memory_use().flat_joint - inline;
        assert!(
            heap >= 8 * size_of::<gtm_contact::FlatJointElement>(),
            "2 x 4 heap {heap}"
        );
        assert_eq!(large.memory_use().total(), {
            let m = large.memory_use();
            m.particles
                + m.neighbour_list
                + m.linear
                + m.wall
                + m.parallel_bond
                + m.flat_joint
                + m.outputs_and_gather
        });
    }
}
