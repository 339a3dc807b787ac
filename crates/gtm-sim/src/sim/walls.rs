//! Walls in the cycle: the forces and stresses they measure, the servo, how far they moved since
//! the last neighbour build.

use super::Simulation;
use crate::wall::Wall;
use gtm_core::{Real, Vec3};
use gtm_geom::walls::WallShape;
use gtm_integrate::wall::{servo_speed, WallMotion};

impl Simulation {
    /// Gather the wall forces of the last force pass ([`Simulation::compute_forces`]): each
    /// wall's force `F_w = Σ F_c` over its active contacts (the force on the wall, piece 2), its
    /// normal force `Σ F_c·n`, its contact count and stiffness sum `Σ k_n` (for the servo). Its
    /// stress is then [`crate::Wall::stress`]. [`Simulation::step`] calls it; a user driving the
    /// step by hand calls it after `compute_forces`.
    pub fn measure_walls(&mut self) {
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
                w.normal_force += o.force.dot(self.wall_linear.frame[c].n);
                w.contacts += 1;
                w.kn_sum += self.wall_linear.params[c].kn;
            }
        }
    }

    /// Set the velocity of every servo-controlled wall from its measured stress
    /// ([`gtm_integrate::wall::servo_speed`]) for a step of `dt` \[s\].
    pub(super) fn servo(&mut self, dt: Real) {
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
}

/// Power of a cylinder wall's radial motion at the radial rate `rate` \[W\] (0 for a plane).
pub(super) fn radial_power(w: &Wall, rate: Real) -> Real {
    match w.shape {
        WallShape::CylinderInside { .. } => rate * w.normal_force,
        WallShape::Plane { .. } => 0.0,
    }
}

/// Largest distance a wall surface moved between two shapes of the same wall \[m\].
pub(super) fn wall_moved(a: &WallShape, b: &WallShape) -> Real {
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
