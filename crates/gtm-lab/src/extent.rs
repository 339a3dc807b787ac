//! The extent of a cylindrical specimen about the z axis, shared by the protocols.

use gtm_core::particles::ParticleStore;
use gtm_core::{Real, Vec3};

/// Extent of a specimen whose axis is z through the centroid of its particles.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CylinderExtent {
    /// Centroid of the particle centres \[m\].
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
        let centre = p.pos.iter().fold(Vec3::ZERO, |a, &x| a + x) / n.max(1) as Real;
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
        assert_eq!(e.centre, Vec3::new(0.0, 0.0, 2.0));
        assert_eq!(e.z_min, -0.5);
        assert_eq!(e.z_max, 4.25);
        assert_eq!(e.radius, 1.5);
        assert_eq!(e.r_max, 0.5);
        assert_eq!(e.height(), 4.75);
    }
}
