//! The frictionless relaxation of the genesis (module docs of [`crate::genesis`], stages 3–6, and
//! [`crate::genesis::pack_spheres`]): spheres with linear normal springs only, no friction, no
//! rotation, local damping, density scaling, fixed walls.
//!
//! A frictionless contact carries no shear force and no torque, so the spins stay zero and the
//! general engine ([`gtm_sim::Simulation`]: shear springs, frames, torques, energy ledger, per-law
//! buckets) does several times the work the packing needs. [`Frictionless`] integrates the same
//! equations as the engine would for these contacts (the same contact stiffnesses, density
//! scaling and local damping) with one loop over the Verlet candidates:
//!
//! * ball–ball: `kn = π min(R_i, R_j)² E* / (R_i + R_j)`, `F = kn δ n`, `δ = R_i + R_j − d`;
//! * ball–wall: `kn = π R E*`, `F = kn δ n_w` (`δ` the overlap with the wall);
//! * density scaling: `m'_i = K_i h² / 2` with `K_i = Σ kn` over the particle's candidates and
//!   walls within the skin (a particle without any: one contact with an equal twin,
//!   `π R E*/2`) and `h = Δt / f`; time is measured in steps (`Δt = 1`), which changes nothing
//!   in a quasi-static run with rate-independent local damping;
//! * leapfrog with local damping: `v ← v + (F + F_d)/m'`, `F_d,k = −α |F_k| sign(v_k)`,
//!   `x ← x + v`.
//!
//! The candidate list is rebuilt only when some particle may have closed the skin:
//! `max_i (|x_i − x_i^b| + max(0, R_i − R_i^b)) > skin / 2` (`b`: the last build), so a radius
//! update of the servo does not force a rebuild. Sequential and deterministic.

use gtm_contact::linear::{ball_ball_normal_stiffness, ball_wall_normal_stiffness};
use gtm_core::material::ContactMaterial;
use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_geom::neighbour::{BroadPhaseKind, NeighbourList};
use gtm_geom::walls::WallShape;
use gtm_sim::Wall;
use std::f64::consts::PI;

/// A frictionless packing in fixed walls (module docs).
#[derive(Debug, Clone)]
pub struct Frictionless {
    /// Centres \[m\].
    pub pos: Vec<Vec3>,
    /// Radii \[m\].
    pub radius: Vec<Real>,
    vel: Vec<Vec3>,
    force: Vec<Vec3>,
    inv_mass: Vec<Real>,
    counts: Vec<u32>,
    /// The walls; `normal_force` holds the last force evaluation's sum (so `Wall::stress`
    /// works), `current_area` their areas.
    pub walls: Vec<Wall>,
    modulus: Real,
    damping: Real,
    factor: Real,
    skin: Real,
    nl: NeighbourList,
    build_pos: Vec<Vec3>,
    build_radius: Vec<Real>,
    masses_stale: bool,
    /// Normal stiffness of each candidate pair ([`pair_stiffness`]), recomputed with the masses
    /// whenever a radius or the modulus changed or the list was rebuilt.
    kn: Vec<Real>,
    /// Per wall, the particles within the skin of it at the last build.
    near_wall: Vec<Vec<u32>>,
    /// Mean force of the active contacts at the last force evaluation (0: none).
    mean_contact_force: Real,
    /// DEM steps taken.
    pub steps: u64,
    /// Candidate-list builds.
    pub rebuilds: u64,
}

impl Frictionless {
    /// A packing of spheres at `pos` with radii `radius` in `walls` (their areas are set here),
    /// contact modulus `modulus` (E*), local damping `damping`, time-step factor `factor` and
    /// Verlet skin `skin` \[m\].
    ///
    /// # Errors
    /// `pos` and `radius` of different lengths, a radius not finite and positive, a modulus or
    /// skin not finite and positive, or a factor outside (0, 1).
    pub fn new(
        pos: Vec<Vec3>,
        radius: Vec<Real>,
        mut walls: Vec<Wall>,
        modulus: Real,
        damping: Real,
        factor: Real,
        skin: Real,
    ) -> Result<Self> {
        if pos.len() != radius.len() {
            return Err(GtmError::invalid(
                "radius",
                radius.len(),
                format!("one radius per centre ({})", pos.len()),
            ));
        }
        if let Some((k, r)) = radius
            .iter()
            .enumerate()
            .find(|(_, r)| !(r.is_finite() && **r > 0.0))
        {
            return Err(GtmError::invalid(
                format!("radius[{k}]"),
                r,
                "a radius must be finite and positive",
            ));
        }
        gtm_core::error::require_positive("modulus", modulus)?;
        gtm_core::error::require_positive("skin", skin)?;
        if !(factor > 0.0 && factor < 1.0) {
            return Err(GtmError::invalid(
                "factor",
                factor,
                "the time-step factor of a frictionless packing must lie in (0, 1)",
            ));
        }
        gtm_sim::wall::update_areas(&mut walls);
        let n = pos.len();
        Ok(Self {
            vel: vec![Vec3::ZERO; n],
            force: vec![Vec3::ZERO; n],
            inv_mass: vec![0.0; n],
            counts: vec![0; n],
            build_pos: Vec::new(),
            build_radius: Vec::new(),
            pos,
            radius,
            walls,
            modulus,
            damping,
            factor,
            skin,
            nl: NeighbourList::new(BroadPhaseKind::CellGrid, skin),
            masses_stale: true,
            kn: Vec::new(),
            near_wall: Vec::new(),
            mean_contact_force: 0.0,
            steps: 0,
            rebuilds: 0,
        })
    }

    /// Particle count.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// Whether there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Set the contact modulus E* of the particles and walls \[Pa\].
    pub fn set_modulus(&mut self, modulus: Real) {
        self.modulus = modulus;
        self.masses_stale = true;
    }

    /// Set one radius \[m\] (masses follow at the next step).
    ///
    /// # Errors
    /// A radius not finite and positive.
    pub fn set_radius(&mut self, i: usize, r: Real) -> Result<()> {
        if !(r.is_finite() && r > 0.0) {
            return Err(GtmError::invalid(
                format!("radius[{i}]"),
                r,
                "a radius must be finite and positive",
            ));
        }
        self.radius[i] = r;
        self.masses_stale = true;
        Ok(())
    }

    /// Scale every radius by `f` (masses and stiffnesses follow at the next step).
    ///
    /// # Errors
    /// A resulting radius not finite and positive.
    pub fn scale_radii(&mut self, f: Real) -> Result<()> {
        for i in 0..self.len() {
            self.set_radius(i, self.radius[i] * f)?;
        }
        Ok(())
    }

    /// Active contacts of each particle at the last force evaluation (walls included).
    pub fn contact_counts(&self) -> &[u32] {
        &self.counts
    }

    /// Unbalanced-force ratio of the last force evaluation: mean `|F_i|` over the particles over
    /// the mean contact force `|F_c|` of the active contacts (0 without contacts).
    pub fn unbalanced_force_ratio(&self) -> Real {
        if self.mean_contact_force > 0.0 {
            let fu: Real = self.force.iter().map(|f| f.length()).sum();
            fu / self.len() as Real / self.mean_contact_force
        } else {
            0.0
        }
    }

    /// The Verlet candidates of the last build, `[i, j]` with `i < j`.
    pub fn candidates(&self) -> &[[u32; 2]] {
        self.nl.candidates()
    }

    /// Affine modulus `M = (1/3V) Σ_c k_n d_c²` over the touching ball–ball pairs (`d_c` the
    /// centre distance) \[Pa\]: scaling every radius by `e^ε` raises the mean stress by about
    /// `M ε`.
    pub fn affine_modulus(&self, volume: Real) -> Real {
        let (p, r) = (&self.pos, &self.radius);
        let mut m = 0.0;
        for &[i, j] in self.nl.candidates() {
            let (i, j) = (i as usize, j as usize);
            let s = r[i] + r[j];
            let d2 = (p[j] - p[i]).length_squared();
            if d2 < s * s {
                m += pair_stiffness(self.modulus, r[i], r[j]) * d2;
            }
        }
        m / (3.0 * volume)
    }

    /// Whether some particle may have closed the skin since the last build (module docs).
    fn needs_rebuild(&self) -> bool {
        if self.build_pos.len() != self.len() {
            return true;
        }
        // |Δx| + max(0, ΔR) > skin/2, without a square root.
        let half = 0.5 * self.skin;
        (0..self.len()).any(|i| {
            let left = half - (self.radius[i] - self.build_radius[i]).max(0.0);
            let d2 = (self.pos[i] - self.build_pos[i]).length_squared();
            !(left >= 0.0 && d2 <= left * left)
        })
    }

    /// The density-scaled inverse masses `1/m'_i = 2 f² / K_i` (module docs).
    fn update_masses(&mut self) {
        let (r, e) = (&self.radius, self.modulus);
        let mut k = vec![0.0; self.len()];
        self.kn.clear();
        for &[i, j] in self.nl.candidates() {
            let (i, j) = (i as usize, j as usize);
            let kn = pair_stiffness(e, r[i], r[j]);
            self.kn.push(kn);
            k[i] += kn;
            k[j] += kn;
        }
        for near in &self.near_wall {
            for &i in near {
                k[i as usize] += ball_wall_normal_stiffness(e, r[i as usize]);
            }
        }
        for i in 0..self.len() {
            if k[i] == 0.0 {
                k[i] = 0.5 * PI * r[i] * e;
            }
            self.inv_mass[i] = 2.0 * self.factor * self.factor / k[i];
        }
        self.masses_stale = false;
    }

    /// One step: rebuild if needed, contact forces (wall sums, contact counts, unbalanced-force
    /// ratio), leapfrog with local damping.
    ///
    /// # Errors
    /// A non-finite position after the step (a numerical failure).
    pub fn step(&mut self) -> Result<()> {
        if self.needs_rebuild() {
            self.nl.rebuild(&self.pos, &self.radius);
            self.build_pos.clone_from(&self.pos);
            self.build_radius.clone_from(&self.radius);
            let (p, r, skin) = (&self.pos, &self.radius, self.skin);
            self.near_wall = self
                .walls
                .iter()
                .map(|w| {
                    (0..p.len() as u32)
                        .filter(|&i| w.shape.gap(p[i as usize], r[i as usize]) < skin)
                        .collect()
                })
                .collect();
            self.rebuilds += 1;
            self.masses_stale = true;
        }
        if self.masses_stale {
            self.update_masses();
        }
        self.compute_forces();
        let a = self.damping;
        let mut bad = None;
        for i in 0..self.len() {
            let f = self.force[i];
            let v = self.vel[i];
            let fd = Vec3::new(
                gtm_integrate::local_damping(f.x, v.x, a),
                gtm_integrate::local_damping(f.y, v.y, a),
                gtm_integrate::local_damping(f.z, v.z, a),
            );
            let v = v + (f + fd) * self.inv_mass[i];
            self.vel[i] = v;
            self.pos[i] += v;
            if bad.is_none() && !self.pos[i].is_finite() {
                bad = Some(i);
            }
        }
        self.steps += 1;
        match bad {
            Some(i) => Err(GtmError::invalid(
                format!("pos[{i}]"),
                format!("{:?}", self.pos[i]),
                "the frictionless packing became numerically unstable",
            )),
            None => Ok(()),
        }
    }

    /// `n` steps.
    ///
    /// # Errors
    /// As [`step`](Self::step).
    pub fn run(&mut self, n: u64) -> Result<()> {
        for _ in 0..n {
            self.step()?;
        }
        Ok(())
    }

    /// Contact forces of the current configuration (module docs).
    fn compute_forces(&mut self) {
        let (p, r, e) = (&self.pos, &self.radius, self.modulus);
        let force = &mut self.force;
        let counts = &mut self.counts;
        force.fill(Vec3::ZERO);
        counts.fill(0);
        let mut fc = 0.0;
        let mut nc = 0usize;
        for (&[i, j], &kn) in self.nl.candidates().iter().zip(&self.kn) {
            let (i, j) = (i as usize, j as usize);
            let d = p[j] - p[i];
            let s = r[i] + r[j];
            let d2 = d.length_squared();
            if d2 < s * s && d2 > 0.0 {
                let dist = d2.sqrt();
                let f = kn * (s - dist);
                let fv = d * (f / dist);
                force[i] -= fv;
                force[j] += fv;
                counts[i] += 1;
                counts[j] += 1;
                fc += f;
                nc += 1;
            }
        }
        for (w, near) in self.walls.iter_mut().zip(&self.near_wall) {
            w.normal_force = 0.0;
            w.contacts = 0;
            let mut sum = 0.0;
            for &i in near {
                let i = i as usize;
                let overlap = -w.shape.gap(p[i], r[i]);
                if overlap > 0.0 {
                    let f = ball_wall_normal_stiffness(e, r[i]) * overlap;
                    force[i] += wall_normal(&w.shape, p[i]) * f;
                    counts[i] += 1;
                    sum += f;
                    w.contacts += 1;
                    fc += f;
                    nc += 1;
                }
            }
            w.normal_force = sum;
        }
        self.mean_contact_force = if nc > 0 { fc / nc as Real } else { 0.0 };
    }
}

/// Normal stiffness of a ball–ball contact, `kn = π min(R_i, R_j)² E* / (R_i + R_j)` \[N/m\]:
/// the engine's deformability rule ([`ball_ball_normal_stiffness`]).
pub fn pair_stiffness(modulus: Real, ri: Real, rj: Real) -> Real {
    ball_ball_normal_stiffness(modulus, ri, rj)
}

/// Unit normal of the wall at `x`, pointing into the vessel (the direction of the force the
/// wall exerts on a sphere at `x`).
fn wall_normal(shape: &WallShape, x: Vec3) -> Vec3 {
    match *shape {
        WallShape::Plane { normal, .. } => normal,
        WallShape::CylinderInside { base, axis, .. } => {
            let d = x - base;
            let radial = d - axis * d.dot(axis);
            let l = radial.length();
            if l > 0.0 {
                -radial / l
            } else {
                Vec3::ZERO
            }
        }
    }
}

/// The contact material of a frictionless wall of modulus `modulus` (the engine's walls of the
/// genesis: stiffness ratio 1, no friction, no dashpots).
pub fn frictionless_wall_material(modulus: Real) -> ContactMaterial {
    ContactMaterial {
        effective_modulus: modulus,
        stiffness_ratio: 1.0,
        friction: 0.0,
        normal_damping_ratio: 0.0,
        shear_damping_ratio: 0.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::genesis::Vessel;

    fn box_walls(size: Real, e: Real) -> Vec<Wall> {
        Vessel::Box { size_m: [size; 3] }.walls(frictionless_wall_material(e))
    }

    #[test]
    fn two_overlapping_spheres_push_apart_and_the_walls_measure_nothing() {
        let e = 1e9;
        let mut f = Frictionless::new(
            vec![Vec3::new(0.45, 0.5, 0.5), Vec3::new(0.55, 0.5, 0.5)],
            vec![0.06, 0.06],
            box_walls(1.0, e),
            e,
            0.7,
            0.9,
            0.01,
        )
        .unwrap();
        f.step().unwrap();
        assert_eq!(f.contact_counts(), &[1, 1]);
        // kn = π r² E/(2r) = π r E / 2; overlap 0.02.
        let kn = pair_stiffness(e, 0.06, 0.06);
        assert!((kn - PI * 0.06 * e / 2.0).abs() < 1e-6 * kn);
        assert!(f.walls.iter().all(|w| w.normal_force == 0.0));
        assert!(f.pos[0].x < 0.45 && f.pos[1].x > 0.55);
        f.run(2_000).unwrap();
        let d = (f.pos[1] - f.pos[0]).length();
        assert!(d >= 0.12 - 1e-9, "apart: {d}");
        assert_eq!(f.unbalanced_force_ratio(), 0.0);
    }

    #[test]
    fn a_sphere_pressed_into_a_plane_wall_loads_it_with_kn_delta() {
        let e = 1e9;
        let r = 0.1;
        let mut f = Frictionless::new(
            vec![Vec3::new(0.5, 0.5, 0.09)],
            vec![r],
            box_walls(1.0, e),
            e,
            0.7,
            0.9,
            0.01,
        )
        .unwrap();
        f.step().unwrap();
        let bottom = f.walls.iter().find(|w| w.name == "bottom").unwrap();
        let expect = PI * r * e * 0.01;
        assert!((bottom.normal_force - expect).abs() < 1e-9 * expect);
        assert!(
            (bottom.stress() - expect).abs() < 1e-9 * expect,
            "area 1 m²"
        );
        assert_eq!(f.contact_counts(), &[1]);
        // One particle, one contact: |F| equals the contact force, ratio 1.
        assert!((f.unbalanced_force_ratio() - 1.0).abs() < 1e-12);
        assert!(f.pos[0].z > 0.09, "pushed up");
    }

    #[test]
    fn the_cylinder_wall_pushes_towards_the_axis() {
        let e = 1e9;
        let walls = Vessel::Cylinder {
            diameter_m: 1.0,
            height_m: 1.0,
        }
        .walls(frictionless_wall_material(e));
        let mut f = Frictionless::new(
            vec![Vec3::new(0.45, 0.0, 0.5)],
            vec![0.1],
            walls,
            e,
            0.7,
            0.9,
            0.01,
        )
        .unwrap();
        f.step().unwrap();
        let lateral = f.walls.iter().find(|w| w.name == "lateral").unwrap();
        let expect = PI * 0.1 * e * 0.05;
        assert!((lateral.normal_force - expect).abs() < 1e-9 * expect);
        assert!((lateral.current_area - PI).abs() < 1e-12, "π D H");
        assert!(f.pos[0].x < 0.45);
    }

    #[test]
    fn relaxation_is_deterministic_and_a_radius_update_needs_no_rebuild() {
        let e = 1e8;
        let mut pos = Vec::new();
        let mut radius = Vec::new();
        for k in 0..27 {
            let (a, b, c) = (k % 3, (k / 3) % 3, k / 9);
            pos.push(Vec3::new(
                0.2 + 0.3 * a as Real,
                0.2 + 0.3 * b as Real + 0.01 * c as Real,
                0.2 + 0.3 * c as Real,
            ));
            radius.push(0.16 + 0.001 * k as Real);
        }
        let walls = box_walls(1.0, e);
        let mut a = Frictionless::new(
            pos.clone(),
            radius.clone(),
            walls.clone(),
            e,
            0.7,
            0.9,
            0.02,
        )
        .unwrap();
        let mut b = Frictionless::new(pos, radius, walls, e, 0.7, 0.9, 0.02).unwrap();
        a.run(100).unwrap();
        b.run(100).unwrap();
        assert_eq!(a.pos, b.pos);
        let builds = a.rebuilds;
        a.scale_radii(1.0 + 1e-5).unwrap();
        a.step().unwrap();
        assert_eq!(
            a.rebuilds, builds,
            "a small radius update stays inside the skin"
        );
        a.scale_radii(1.2).unwrap();
        a.step().unwrap();
        assert_eq!(a.rebuilds, builds + 1, "a large one does not");
    }

    #[test]
    fn bad_inputs_name_the_field() {
        let w = box_walls(1.0, 1e9);
        let e = Frictionless::new(vec![Vec3::ZERO], vec![-1.0], w.clone(), 1e9, 0.7, 0.9, 0.1)
            .unwrap_err();
        assert!(e.to_string().contains("radius[0]"), "{e}");
        let e = Frictionless::new(vec![Vec3::ZERO], vec![1.0], w.clone(), 1e9, 0.7, 1.5, 0.1)
            .unwrap_err();
        assert!(e.to_string().contains("factor"), "{e}");
        let e =
            Frictionless::new(vec![Vec3::ZERO], vec![1.0, 2.0], w, 1e9, 0.7, 0.9, 0.1).unwrap_err();
        assert!(e.to_string().contains("radius"), "{e}");
    }
}
