//! Walls as contact partners of spheres: infinite planes (platens) and the inside of a circular
//! cylinder (a rigid confining wall).
//!
//! Conventions (PFC): the sphere is piece 1 of the contact, the contact normal points from the
//! sphere centre towards the wall, the gap is the distance from the centre to the wall surface
//! minus the radius (negative when overlapping), and the contact point lies in the middle of the
//! overlap (or of the gap), `x + (r + gap/2) n`.
//!
//! The formulas are analytic; the tests cross-check them against parry3d-f64's `HalfSpace` and
//! `Cylinder` point projections.

use gtm_core::{GtmError, Real, Result, Vec3};
use serde::{Deserialize, Serialize};

/// A wall shape. Units: metres.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum WallShape {
    /// Infinite plane through `point`; `normal` (unit) points to the side where the particles are.
    Plane {
        /// A point on the plane \[m\].
        point: Vec3,
        /// Unit normal, pointing towards the particles.
        normal: Vec3,
    },
    /// Inside of a circular cylinder (particles inside): axis through `base` along unit `axis`,
    /// radius `radius`. The cylinder is infinitely long (no end caps).
    CylinderInside {
        /// A point on the axis \[m\].
        base: Vec3,
        /// Unit axis direction.
        axis: Vec3,
        /// Inner radius of the wall \[m\].
        radius: Real,
    },
}

/// Geometry of a sphere (centre `x`, radius `r`) against a wall.
///
/// The sphere is piece 1; `normal` points from the sphere centre to the wall;
/// `gap = distance(centre, wall surface) - r` (negative when overlapping);
/// `point = x + (r + gap/2) * normal` (PFC convention: the middle of the overlap).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WallGeometry {
    /// Surface gap \[m\]; negative when the sphere overlaps the wall.
    pub gap: Real,
    /// Unit contact normal, from the sphere centre towards the wall.
    pub normal: Vec3,
    /// Contact point \[m\].
    pub point: Vec3,
}

impl WallShape {
    /// Signed distance `d` from `x` to the wall surface (positive on the particle side) and the
    /// unit normal from `x` towards the wall.
    ///
    /// * Plane: `d = (x - point) · normal`, direction `-normal`.
    /// * Cylinder: with `v = x - base` and the radial part `ρ = v - (v · axis) axis`,
    ///   `d = radius - |ρ|`, direction `ρ / |ρ|`; on the axis (`|ρ| = 0`) the direction is
    ///   `axis.any_orthonormal_vector()` (deterministic).
    #[inline]
    fn distance_and_normal(&self, x: Vec3) -> (Real, Vec3) {
        match *self {
            WallShape::Plane { point, normal } => ((x - point).dot(normal), -normal),
            WallShape::CylinderInside { base, axis, radius } => {
                let v = x - base;
                let radial = v - v.dot(axis) * axis;
                let rho = radial.length();
                let n = radial
                    .try_normalize()
                    .unwrap_or_else(|| axis.any_orthonormal_vector());
                (radius - rho, n)
            }
        }
    }

    /// The gap `distance(x, wall surface) - r` alone (see [`WallShape::geometry`]); negative when
    /// the sphere overlaps the wall.
    #[inline]
    pub fn gap(&self, x: Vec3, r: Real) -> Real {
        match *self {
            WallShape::Plane { point, normal } => (x - point).dot(normal) - r,
            WallShape::CylinderInside { base, axis, radius } => {
                let v = x - base;
                radius - (v - v.dot(axis) * axis).length() - r
            }
        }
    }

    /// Geometry of the sphere (centre `x`, radius `r`) against this wall: `gap = d - r` with `d`
    /// the signed distance of the centre from the wall surface (plane: `(x - point) · normal`;
    /// cylinder: `radius - |radial offset of x from the axis|`), `normal` from the centre to the
    /// wall (plane: `-normal`; cylinder: the outward radial unit vector, or
    /// `axis.any_orthonormal_vector()` for a centre exactly on the axis) and
    /// `point = x + (r + gap/2) normal`.
    pub fn geometry(&self, x: Vec3, r: Real) -> WallGeometry {
        let (d, normal) = self.distance_and_normal(x);
        let gap = d - r;
        WallGeometry {
            gap,
            normal,
            point: x + (r + 0.5 * gap) * normal,
        }
    }

    /// Move the wall rigidly by `d` (plane: `point += d`; cylinder: `base += d`).
    pub fn translate(&mut self, d: Vec3) {
        match self {
            WallShape::Plane { point, .. } => *point += d,
            WallShape::CylinderInside { base, .. } => *base += d,
        }
    }

    /// Change the cylinder radius to `r` (no-op for planes). The value is not checked; call
    /// [`WallShape::validated`] when it comes from user input.
    pub fn set_radius(&mut self, r: Real) {
        if let WallShape::CylinderInside { radius, .. } = self {
            *radius = r;
        }
    }

    /// Check the shape and return it with its direction normalised.
    ///
    /// `point`/`base` must be finite; `normal`/`axis` must be finite and non-zero (it is divided
    /// by its length); `radius` must be finite and `> 0`. Errors are
    /// [`GtmError::InvalidInput`] naming `field` (a prefix like `"walls[2]"`) plus `.point`,
    /// `.normal`, `.base`, `.axis` or `.radius`.
    pub fn validated(self, field: &str) -> Result<Self> {
        fn finite(field: &str, name: &str, v: Vec3) -> Result<()> {
            if v.is_finite() {
                Ok(())
            } else {
                Err(GtmError::invalid(
                    format!("{field}.{name}"),
                    v,
                    "all components must be finite",
                ))
            }
        }
        fn unit(field: &str, name: &str, v: Vec3) -> Result<Vec3> {
            finite(field, name, v)?;
            v.try_normalize().ok_or_else(|| {
                GtmError::invalid(format!("{field}.{name}"), v, "must be a non-zero vector")
            })
        }
        match self {
            WallShape::Plane { point, normal } => {
                finite(field, "point", point)?;
                let normal = unit(field, "normal", normal)?;
                Ok(WallShape::Plane { point, normal })
            }
            WallShape::CylinderInside { base, axis, radius } => {
                finite(field, "base", base)?;
                let axis = unit(field, "axis", axis)?;
                gtm_core::error::require_positive(&format!("{field}.radius"), radius)?;
                Ok(WallShape::CylinderInside { base, axis, radius })
            }
        }
    }
}

/// Indices of the particles whose gap to the wall is below `skin`
/// (`gap(x_i, r_i) < skin`, see [`WallShape::gap`]), ascending, written to `out` (cleared first).
/// These are the candidates for wall contacts until a particle has moved by more than the part of
/// the skin not yet used.
///
/// # Panics
/// If `pos` and `radius` differ in length.
pub fn wall_candidates(
    shape: &WallShape,
    pos: &[Vec3],
    radius: &[Real],
    skin: Real,
    out: &mut Vec<u32>,
) {
    assert_eq!(pos.len(), radius.len(), "pos and radius lengths differ");
    out.clear();
    out.extend(
        pos.iter()
            .zip(radius)
            .enumerate()
            .filter(|(_, (&x, &r))| shape.gap(x, r) < skin)
            .map(|(i, _)| i as u32),
    );
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use parry3d_f64::math::Pose;
    use parry3d_f64::query::PointQuery;
    use parry3d_f64::shape::{Cylinder, HalfSpace};

    #[test]
    fn plane_hand_computed() {
        // Floor z = 1, particles above.
        let w = WallShape::Plane {
            point: Vec3::new(5.0, -3.0, 1.0),
            normal: Vec3::Z,
        };
        let g = w.geometry(Vec3::new(0.2, 0.3, 1.4), 0.5);
        assert_abs_diff_eq!(g.gap, -0.1, epsilon = 1e-15);
        assert_eq!(g.normal, -Vec3::Z);
        // point = x + (r + gap/2) n = (0.2, 0.3, 1.4 - 0.45)
        assert_abs_diff_eq!(g.point, Vec3::new(0.2, 0.3, 0.95), epsilon = 1e-15);
        assert_abs_diff_eq!(w.gap(Vec3::new(0.2, 0.3, 1.4), 0.5), -0.1, epsilon = 1e-15);
        // Separated.
        let g = w.geometry(Vec3::new(0.0, 0.0, 3.0), 0.5);
        assert_abs_diff_eq!(g.gap, 1.5, epsilon = 1e-15);
        assert_abs_diff_eq!(g.point, Vec3::new(0.0, 0.0, 1.75), epsilon = 1e-15);
        // Tilted plane x + y = 0 with normal (1,1,0)/sqrt2; centre at (1,1,0), r = 1.
        let n = Vec3::new(1.0, 1.0, 0.0).normalize();
        let w = WallShape::Plane {
            point: Vec3::ZERO,
            normal: n,
        };
        let g = w.geometry(Vec3::new(1.0, 1.0, 0.0), 1.0);
        assert_abs_diff_eq!(g.gap, 2f64.sqrt() - 1.0, epsilon = 1e-15);
        assert_abs_diff_eq!(g.normal, -n, epsilon = 1e-15);
        let half = 0.5 * (2f64.sqrt() + 1.0);
        assert_abs_diff_eq!(
            g.point,
            Vec3::new(1.0, 1.0, 0.0) - half * n,
            epsilon = 1e-15
        );
    }

    #[test]
    fn cylinder_hand_computed() {
        // Axis along z through (1, 2, 0), radius 3; centre at radial offset (2, 0) from the axis.
        let w = WallShape::CylinderInside {
            base: Vec3::new(1.0, 2.0, 0.0),
            axis: Vec3::Z,
            radius: 3.0,
        };
        let x = Vec3::new(3.0, 2.0, 7.0);
        let g = w.geometry(x, 1.2);
        assert_abs_diff_eq!(g.gap, 3.0 - 2.0 - 1.2, epsilon = 1e-15);
        assert_abs_diff_eq!(g.normal, Vec3::X, epsilon = 1e-15);
        // point = x + (1.2 - 0.1) e_x = (4.1, 2, 7)
        assert_abs_diff_eq!(g.point, Vec3::new(4.1, 2.0, 7.0), epsilon = 1e-14);
        // Offset (0.6, 0.8) * 1 from the axis: distance to the wall 2, direction (0.6, 0.8, 0).
        let g = w.geometry(Vec3::new(1.6, 2.8, -4.0), 0.5);
        assert_abs_diff_eq!(g.gap, 1.5, epsilon = 1e-14);
        assert_abs_diff_eq!(g.normal, Vec3::new(0.6, 0.8, 0.0), epsilon = 1e-15);
        // On the axis: gap = R - r, a deterministic unit normal perpendicular to the axis.
        let g1 = w.geometry(Vec3::new(1.0, 2.0, 5.0), 0.5);
        let g2 = w.geometry(Vec3::new(1.0, 2.0, 5.0), 0.5);
        assert_eq!(g1, g2);
        assert_abs_diff_eq!(g1.gap, 2.5, epsilon = 1e-15);
        assert_abs_diff_eq!(g1.normal.length(), 1.0, epsilon = 1e-15);
        assert_abs_diff_eq!(g1.normal.dot(Vec3::Z), 0.0, epsilon = 1e-15);
        // Tilted axis (1,1,1)/sqrt3 through the origin; x = (1,-1,0) is perpendicular to it.
        let a = Vec3::ONE.normalize();
        let w = WallShape::CylinderInside {
            base: Vec3::ZERO,
            axis: a,
            radius: 2.0,
        };
        let x = Vec3::new(1.0, -1.0, 0.0) + 3.0 * a;
        let g = w.geometry(x, 0.25);
        assert_abs_diff_eq!(g.gap, 2.0 - 2f64.sqrt() - 0.25, epsilon = 1e-14);
        assert_abs_diff_eq!(
            g.normal,
            Vec3::new(1.0, -1.0, 0.0) / 2f64.sqrt(),
            epsilon = 1e-15
        );
        // Overlapping the wall (centre outside the surface).
        let w = WallShape::CylinderInside {
            base: Vec3::ZERO,
            axis: Vec3::Y,
            radius: 1.0,
        };
        let g = w.geometry(Vec3::new(0.0, 0.0, 1.1), 0.2);
        assert_abs_diff_eq!(g.gap, -0.3, epsilon = 1e-15);
        assert_abs_diff_eq!(g.point, Vec3::new(0.0, 0.0, 1.15), epsilon = 1e-15);
    }

    #[test]
    fn plane_matches_parry_half_space() {
        let n = Vec3::new(0.3, -0.5, 0.8).normalize();
        let p0 = Vec3::new(0.1, 0.7, -0.2);
        let w = WallShape::Plane {
            point: p0,
            normal: n,
        };
        let hs = HalfSpace::new(n);
        let pose = Pose::from_translation(p0);
        for x in [
            Vec3::new(1.0, 2.0, 3.0),
            Vec3::new(-0.4, 0.1, 0.5),
            Vec3::new(0.2, 0.6, -0.1),
        ] {
            let r = 0.3;
            let g = w.geometry(x, r);
            let proj = hs.project_point(&pose, x, true);
            let dist = hs.distance_to_point(&pose, x, true);
            if !proj.is_inside {
                assert_abs_diff_eq!(g.gap, dist - r, epsilon = 1e-14);
            }
            // The wall surface point along the normal equals parry's projection (outside points).
            let foot = x + (g.gap + r) * g.normal;
            if !proj.is_inside {
                assert_abs_diff_eq!(foot, proj.point, epsilon = 1e-14);
            }
            assert_abs_diff_eq!((foot - p0).dot(n), 0.0, epsilon = 1e-14);
        }
    }

    #[test]
    fn cylinder_matches_parry_cylinder() {
        // parry's cylinder is along its local y axis; make it very long so the caps are far away.
        let axis = Vec3::new(0.2, 0.9, -0.4).normalize();
        let base = Vec3::new(0.5, -1.0, 2.0);
        let radius = 1.5;
        let w = WallShape::CylinderInside { base, axis, radius };
        let cyl = Cylinder::new(1e3, radius);
        let rot = gtm_core::Quat::from_rotation_arc(Vec3::Y, axis);
        let pose = Pose::from_parts(base, rot);
        for x in [
            base + 0.3 * axis + Vec3::new(0.4, 0.0, 0.1),
            base - 2.0 * axis + Vec3::new(-0.7, 0.2, 0.5),
            base + 5.0 * axis + Vec3::new(0.0, 0.05, -1.1),
        ] {
            let r = 0.2;
            let g = w.geometry(x, r);
            let proj = cyl.project_point(&pose, x, false);
            assert!(proj.is_inside);
            assert_abs_diff_eq!(g.gap, (proj.point - x).length() - r, epsilon = 1e-12);
            assert_abs_diff_eq!(g.normal, (proj.point - x).normalize(), epsilon = 1e-12);
        }
    }

    #[test]
    fn translate_and_set_radius() {
        let mut w = WallShape::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Z,
        };
        w.translate(Vec3::new(0.0, 0.0, 0.5));
        w.set_radius(7.0);
        assert_eq!(
            w,
            WallShape::Plane {
                point: Vec3::new(0.0, 0.0, 0.5),
                normal: Vec3::Z
            }
        );
        assert_abs_diff_eq!(w.gap(Vec3::new(0.0, 0.0, 1.0), 0.2), 0.3, epsilon = 1e-15);
        let mut c = WallShape::CylinderInside {
            base: Vec3::ZERO,
            axis: Vec3::Z,
            radius: 1.0,
        };
        c.translate(Vec3::X);
        c.set_radius(2.0);
        assert_eq!(
            c,
            WallShape::CylinderInside {
                base: Vec3::X,
                axis: Vec3::Z,
                radius: 2.0
            }
        );
        assert_abs_diff_eq!(c.gap(Vec3::new(1.5, 0.0, 9.0), 0.1), 1.4, epsilon = 1e-15);
    }

    #[test]
    fn validation_normalises_and_names_fields() {
        let w = WallShape::Plane {
            point: Vec3::ZERO,
            normal: Vec3::new(0.0, 0.0, 2.0),
        }
        .validated("walls[0]")
        .unwrap();
        assert_eq!(
            w,
            WallShape::Plane {
                point: Vec3::ZERO,
                normal: Vec3::Z
            }
        );
        let c = WallShape::CylinderInside {
            base: Vec3::ONE,
            axis: Vec3::new(3.0, 0.0, 4.0),
            radius: 1.0,
        }
        .validated("walls[1]")
        .unwrap();
        match c {
            WallShape::CylinderInside { base, axis, radius } => {
                assert_eq!((base, radius), (Vec3::ONE, 1.0));
                assert_abs_diff_eq!(axis, Vec3::new(0.6, 0.0, 0.8), epsilon = 1e-15);
            }
            other => panic!("unexpected {other:?}"),
        }

        let field_of = |e: GtmError| match e {
            GtmError::InvalidInput { field, .. } => field,
            other => panic!("unexpected {other:?}"),
        };
        let bad = [
            (
                WallShape::Plane {
                    point: Vec3::ZERO,
                    normal: Vec3::ZERO,
                },
                "walls[2].normal",
            ),
            (
                WallShape::Plane {
                    point: Vec3::ZERO,
                    normal: Vec3::new(Real::NAN, 0.0, 1.0),
                },
                "walls[2].normal",
            ),
            (
                WallShape::Plane {
                    point: Vec3::splat(Real::INFINITY),
                    normal: Vec3::Z,
                },
                "walls[2].point",
            ),
            (
                WallShape::CylinderInside {
                    base: Vec3::ZERO,
                    axis: Vec3::ZERO,
                    radius: 1.0,
                },
                "walls[2].axis",
            ),
            (
                WallShape::CylinderInside {
                    base: Vec3::ZERO,
                    axis: Vec3::Z,
                    radius: 0.0,
                },
                "walls[2].radius",
            ),
            (
                WallShape::CylinderInside {
                    base: Vec3::ZERO,
                    axis: Vec3::Z,
                    radius: Real::NAN,
                },
                "walls[2].radius",
            ),
            (
                WallShape::CylinderInside {
                    base: Vec3::new(0.0, Real::NAN, 0.0),
                    axis: Vec3::Z,
                    radius: 1.0,
                },
                "walls[2].base",
            ),
        ];
        for (shape, field) in bad {
            let e = shape.validated("walls[2]").unwrap_err();
            assert!(e.to_string().contains(field), "{e}");
            assert_eq!(field_of(e), field);
        }
    }

    #[test]
    fn wall_candidates_below_skin() {
        let w = WallShape::Plane {
            point: Vec3::ZERO,
            normal: Vec3::Z,
        };
        let pos = [
            Vec3::new(0.0, 0.0, 0.5),  // gap 0
            Vec3::new(0.0, 0.0, 0.64), // gap 0.14
            Vec3::new(0.0, 0.0, 0.66), // gap 0.16
            Vec3::new(0.0, 0.0, 0.3),  // gap -0.2
            Vec3::new(0.0, 0.0, 5.0),
        ];
        let rad = [0.5; 5];
        let mut out = vec![99];
        wall_candidates(&w, &pos, &rad, 0.15, &mut out);
        assert_eq!(out, vec![0, 1, 3]);
        let c = WallShape::CylinderInside {
            base: Vec3::ZERO,
            axis: Vec3::Z,
            radius: 2.0,
        };
        let pos = [
            Vec3::ZERO,
            Vec3::new(1.45, 0.0, 0.0),
            Vec3::new(0.0, -1.6, 3.0),
        ];
        wall_candidates(&c, &pos, &[0.5; 3], 0.1, &mut out);
        assert_eq!(out, vec![1, 2]);
        wall_candidates(&c, &[], &[], 0.1, &mut out);
        assert!(out.is_empty());
    }

    #[test]
    fn wall_shape_serde_round_trip() {
        for w in [
            WallShape::Plane {
                point: Vec3::new(1.0, 2.0, 3.0),
                normal: Vec3::Z,
            },
            WallShape::CylinderInside {
                base: Vec3::ZERO,
                axis: Vec3::Z,
                radius: 0.025,
            },
        ] {
            let text = serde_json::to_string(&w).unwrap();
            let back: WallShape = serde_json::from_str(&text).unwrap();
            assert_eq!(back, w);
        }
    }
}
