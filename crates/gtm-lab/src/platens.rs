//! What the protocols put on a specimen: the platen pair, the frictionless wall material of
//! platens and confining walls, the loading-velocity ramp, and the extent of a cylindrical
//! specimen about the z axis that places them.

use gtm_core::material::ContactMaterial;
use gtm_core::particles::ParticleStore;
use gtm_core::{Real, Vec3};
use gtm_geom::walls::WallShape;
use gtm_integrate::wall::WallMotion;
use gtm_sim::{Simulation, Wall};

/// Linear velocity ramp: `v(step) = v_max · min(1, (step + 1)/ramp_steps)`.
pub fn ramped_speed(step: u64, ramp_steps: u64, v_max: Real) -> Real {
    v_max * ((step + 1) as Real / ramp_steps.max(1) as Real).min(1.0)
}

/// A frictionless wall material of effective modulus `modulus_pa` (platens, lateral walls).
pub fn frictionless_wall(modulus_pa: Real) -> ContactMaterial {
    ContactMaterial {
        effective_modulus: modulus_pa,
        stiffness_ratio: 1.0,
        friction: 0.0,
        normal_damping_ratio: 0.0,
        shear_damping_ratio: 0.0,
    }
}

/// Add two platens normal to z through `(centre.x, centre.y, z_bottom)` (normal +z) and
/// `(centre.x, centre.y, z_top)` (normal −z) with the given motion; returns their wall indices
/// `(bottom, top)`. The caller invalidates the simulation once its walls are complete.
pub fn add_platens(
    sim: &mut Simulation,
    centre: Vec3,
    z_bottom: Real,
    z_top: Real,
    motion: WallMotion,
    material: ContactMaterial,
) -> (usize, usize) {
    let bottom = sim.walls.len();
    sim.walls.push(Wall::new(
        "platen_bottom",
        WallShape::Plane {
            point: Vec3::new(centre.x, centre.y, z_bottom),
            normal: Vec3::Z,
        },
        motion,
        material,
    ));
    sim.walls.push(Wall::new(
        "platen_top",
        WallShape::Plane {
            point: Vec3::new(centre.x, centre.y, z_top),
            normal: -Vec3::Z,
        },
        motion,
        material,
    ));
    (bottom, bottom + 1)
}

/// Extent of a specimen whose axis is z through the centroid of its particles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderExtent {
    /// A point of the axis: x and y at the middle of the particles' bounding box
    /// `½(min(x − r) + max(x + r))` (exact for a specimen packed in a cylindrical vessel; the
    /// centroid of the centres lies tens of micrometres off it on a small random packing), z the
    /// centroid of the centres \[m\].
    pub centre: Vec3,
    /// Lowest particle surface `min(z − r)` \[m\].
    pub z_min: Real,
    /// Highest particle surface `max(z + r)` \[m\].
    pub z_max: Real,
    /// Outer radius `max(ρ + r)`, `ρ` the distance of a centre from the axis \[m\].
    pub radius: Real,
    /// Largest particle radius \[m\].
    pub r_max: Real,
}

impl CylinderExtent {
    /// The extent of the particles in `p` (empty stores give a degenerate extent at the origin).
    pub fn of(p: &ParticleStore) -> Self {
        let n = p.len();
        let mut centre = p.pos.iter().fold(Vec3::ZERO, |a, &x| a + x) / n.max(1) as Real;
        if n > 0 {
            let (mut lo, mut hi) = (Vec3::splat(Real::INFINITY), Vec3::splat(Real::NEG_INFINITY));
            for i in 0..n {
                lo = lo.min(p.pos[i] - Vec3::splat(p.radius[i]));
                hi = hi.max(p.pos[i] + Vec3::splat(p.radius[i]));
            }
            centre.x = 0.5 * (lo.x + hi.x);
            centre.y = 0.5 * (lo.y + hi.y);
        }
        let mut e = CylinderExtent {
            centre,
            z_min: Real::INFINITY,
            z_max: Real::NEG_INFINITY,
            radius: 0.0,
            r_max: 0.0,
        };
        for i in 0..n {
            e.z_min = e.z_min.min(p.pos[i].z - p.radius[i]);
            e.z_max = e.z_max.max(p.pos[i].z + p.radius[i]);
            e.radius = e.radius.max(e.radial_distance(p.pos[i]) + p.radius[i]);
            e.r_max = e.r_max.max(p.radius[i]);
        }
        e
    }

    /// Distance of a point from the specimen axis \[m\].
    pub fn radial_distance(&self, x: Vec3) -> Real {
        let d = x - self.centre;
        (d.x * d.x + d.y * d.y).sqrt()
    }

    /// Height `z_max − z_min` \[m\].
    pub fn height(&self) -> Real {
        self.z_max - self.z_min
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extent_of_two_spheres() {
        let mut p = ParticleStore::new();
        p.push(Vec3::new(1.0, 0.0, 0.0), 0.5, 1.0, 0).unwrap();
        p.push(Vec3::new(-1.0, 0.0, 4.0), 0.25, 1.0, 0).unwrap();
        let e = CylinderExtent::of(&p);
        // Axis at the middle of the bounding box in x, y: ½(−1.25 + 1.5) = 0.125; z centroid.
        assert_eq!(e.centre, Vec3::new(0.125, 0.0, 2.0));
        assert_eq!(e.z_min, -0.5);
        assert_eq!(e.z_max, 4.25);
        assert_eq!(e.radius, 1.375);
        assert_eq!(e.r_max, 0.5);
        assert_eq!(e.height(), 4.75);
    }
}
