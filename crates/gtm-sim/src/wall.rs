//! Walls of a simulation: shape, motion, contact properties and what they measure.

use gtm_core::material::ContactMaterial;
use gtm_core::{Real, Vec3};
use gtm_geom::walls::WallShape;
use gtm_integrate::wall::WallMotion;
use serde::{Deserialize, Serialize};

/// How the area over which a wall's stress is measured is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub enum WallArea {
    /// Fixed area \[m²\].
    Fixed(Real),
    /// From the other walls: a plane whose normal is a coordinate axis spans the separation of the
    /// opposing plane pairs along the two other axes (or the disc of a cylinder wall along its axis);
    /// a cylinder spans `2πR` times the separation of the planes normal to its axis.
    #[default]
    Auto,
}

/// A wall.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Wall {
    /// Name used in outputs (`top`, `bottom`, `lateral` ...).
    pub name: String,
    /// Current shape and position.
    pub shape: WallShape,
    /// Motion rule.
    pub motion: WallMotion,
    /// Contact properties of ball–wall contacts.
    pub material: ContactMaterial,
    /// Area rule for the stress.
    pub area: WallArea,
    /// Current translation velocity \[m/s\].
    pub velocity: Vec3,
    /// Current rate of change of the radius (cylinders) \[m/s\].
    pub radial_velocity: Real,
    /// Total rigid displacement since the start \[m\].
    pub displacement: Vec3,
    /// Force exerted by the particles on the wall this step \[N\].
    pub force: Vec3,
    /// Sum of the normal forces pushing on the wall this step \[N\].
    pub normal_force: Real,
    /// Active contacts this step.
    pub contacts: usize,
    /// Sum of the normal stiffness of its active contacts \[N/m\].
    pub kn_sum: Real,
    /// Work done by the wall on the particles since the start \[J\].
    pub work: Real,
    /// Area used for the stress at the last step \[m²\].
    pub current_area: Real,
}

impl Wall {
    /// A wall at rest.
    pub fn new(
        name: impl Into<String>,
        shape: WallShape,
        motion: WallMotion,
        material: ContactMaterial,
    ) -> Self {
        let velocity = match motion {
            WallMotion::Velocity { velocity_m_s } => velocity_m_s,
            _ => Vec3::ZERO,
        };
        Wall {
            name: name.into(),
            shape,
            motion,
            material,
            area: WallArea::Auto,
            velocity,
            radial_velocity: 0.0,
            displacement: Vec3::ZERO,
            force: Vec3::ZERO,
            normal_force: 0.0,
            contacts: 0,
            kn_sum: 0.0,
            work: 0.0,
            current_area: 0.0,
        }
    }

    /// Velocity of the wall surface at a contact whose normal (ball → wall) is `n` \[m/s\].
    #[inline]
    pub fn surface_velocity(&self, n: Vec3) -> Vec3 {
        match self.shape {
            WallShape::Plane { .. } => self.velocity,
            WallShape::CylinderInside { .. } => self.velocity + n * self.radial_velocity,
        }
    }

    /// The wall's inward normal for planes (toward the particles).
    pub fn inward_normal(&self) -> Option<Vec3> {
        match self.shape {
            WallShape::Plane { normal, .. } => Some(normal),
            WallShape::CylinderInside { .. } => None,
        }
    }

    /// Normal stress on the wall, compression-positive \[Pa\] (`Σ F·n / A`).
    pub fn stress(&self) -> Real {
        if self.current_area > 0.0 {
            self.normal_force / self.current_area
        } else {
            0.0
        }
    }

    /// Move the wall over one step with its current velocity and radial rate.
    pub fn advance(&mut self, dt: Real) {
        let d = self.velocity * dt;
        self.shape.translate(d);
        self.displacement += d;
        if let WallShape::CylinderInside { radius, .. } = self.shape {
            self.shape.set_radius(radius + self.radial_velocity * dt);
        }
    }

    /// Position along the inward normal (plane) or radius (cylinder), for history output \[m\].
    pub fn position_coordinate(&self) -> Real {
        match self.shape {
            WallShape::Plane { point, normal } => point.dot(normal),
            WallShape::CylinderInside { radius, .. } => radius,
        }
    }
}

/// Axis index (0, 1, 2) of a unit vector aligned with a coordinate axis, if any.
fn axis_of(v: Vec3) -> Option<usize> {
    let a = v.abs();
    (0..3).find(|&k| a[k] > 1.0 - 1e-9)
}

/// Recompute every wall's `current_area` from its area rule.
pub fn update_areas(walls: &mut [Wall]) {
    // Extent along each axis from opposing planes; cylinder radius per axis.
    let mut lo = [Real::NEG_INFINITY; 3];
    let mut hi = [Real::INFINITY; 3];
    let mut have_lo = [false; 3];
    let mut have_hi = [false; 3];
    let mut cyl: [Option<Real>; 3] = [None; 3];
    for w in walls.iter() {
        match w.shape {
            WallShape::Plane { point, normal } => {
                if let Some(k) = axis_of(normal) {
                    if normal[k] > 0.0 {
                        lo[k] = point[k];
                        have_lo[k] = true;
                    } else {
                        hi[k] = point[k];
                        have_hi[k] = true;
                    }
                }
            }
            WallShape::CylinderInside { axis, radius, .. } => {
                if let Some(k) = axis_of(axis) {
                    cyl[k] = Some(radius);
                }
            }
        }
    }
    let extent = |k: usize| {
        if have_lo[k] && have_hi[k] {
            Some(hi[k] - lo[k])
        } else {
            None
        }
    };
    for w in walls.iter_mut() {
        w.current_area = match w.area {
            WallArea::Fixed(a) => a,
            WallArea::Auto => match w.shape {
                WallShape::Plane { normal, .. } => match axis_of(normal) {
                    Some(k) => {
                        if let Some(r) = cyl[k] {
                            std::f64::consts::PI * r * r
                        } else {
                            let (a, b) = ((k + 1) % 3, (k + 2) % 3);
                            match (extent(a), extent(b)) {
                                (Some(ea), Some(eb)) => ea * eb,
                                _ => 0.0,
                            }
                        }
                    }
                    None => 0.0,
                },
                WallShape::CylinderInside { axis, radius, .. } => match axis_of(axis) {
                    Some(k) => extent(k)
                        .map(|h| 2.0 * std::f64::consts::PI * radius * h)
                        .unwrap_or(0.0),
                    None => 0.0,
                },
            },
        };
    }
}
