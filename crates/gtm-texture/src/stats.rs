//! Specimen statistics (grain-texture.md step 7) and a small symmetric 3×3 eigen solver.

use gtm_core::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// Eigen-decomposition of a symmetric 3×3 matrix by cyclic Jacobi rotations.
///
/// Each rotation zeroes one off-diagonal entry `a_pq` with `θ = ½ atan2(2 a_pq, a_qq − a_pp)`
/// (`A ← Jᵀ A J`); sweeps repeat until the off-diagonal norm is below `1e-15` of the Frobenius
/// norm. Returns the eigenvalues in descending order and the matching unit eigenvectors.
pub fn symmetric_eigen3(m: [[Real; 3]; 3]) -> ([Real; 3], [Vec3; 3]) {
    let mut a = m;
    let mut v = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let norm: Real = a.iter().flatten().map(|x| x * x).sum::<Real>().sqrt();
    for _ in 0..50 {
        let off = (a[0][1].powi(2) + a[0][2].powi(2) + a[1][2].powi(2)).sqrt();
        if off <= 1e-15 * norm || off == 0.0 {
            break;
        }
        for (p, q) in [(0, 1), (0, 2), (1, 2)] {
            if a[p][q] == 0.0 {
                continue;
            }
            let theta = 0.5 * (2.0 * a[p][q]).atan2(a[q][q] - a[p][p]);
            let (s, c) = theta.sin_cos();
            // A <- J^T A J with J the rotation in the (p, q) plane.
            for k in 0..3 {
                let (akp, akq) = (a[k][p], a[k][q]);
                a[k][p] = c * akp - s * akq;
                a[k][q] = s * akp + c * akq;
            }
            for k in 0..3 {
                let (apk, aqk) = (a[p][k], a[q][k]);
                a[p][k] = c * apk - s * aqk;
                a[q][k] = s * apk + c * aqk;
            }
            for row in v.iter_mut() {
                let (vp, vq) = (row[p], row[q]);
                row[p] = c * vp - s * vq;
                row[q] = s * vp + c * vq;
            }
        }
    }
    let mut idx = [0usize, 1, 2];
    idx.sort_by(|&i, &j| a[j][j].total_cmp(&a[i][i]));
    let vals = idx.map(|i| a[i][i]);
    let vecs = idx.map(|i| Vec3::new(v[0][i], v[1][i], v[2][i]).normalize_or_zero());
    (vals, vecs)
}

/// Shape of one particle cluster (grain) from its second-moment tensor
/// `T = Σ V_k [(x_k − x̄)(x_k − x̄)ᵀ + (R_k²/5) I] / Σ V_k` (each sphere's own moment included):
/// with eigenvalues `t1 ≥ t2 ≥ t3`, aspect ratio `AR = √(t1 / ((t2 + t3)/2))` (for a solid
/// spheroid `t = a²/5, b²/5`, so AR = a/b), long axis = the eigenvector of `t1`.
pub fn cluster_shape(pos: &[Vec3], radius: &[Real]) -> (Real, Vec3) {
    let w: Vec<Real> = radius.iter().map(|r| r.powi(3)).collect();
    let wsum: Real = w.iter().sum();
    let c = pos.iter().zip(&w).map(|(x, &wk)| *x * wk).sum::<Vec3>() / wsum;
    let mut t = [[0.0; 3]; 3];
    for ((x, r), &wk) in pos.iter().zip(radius).zip(&w) {
        let d = (*x - c).to_array();
        for i in 0..3 {
            for j in 0..3 {
                t[i][j] += wk * d[i] * d[j];
            }
            t[i][i] += wk * r * r / 5.0;
        }
    }
    for row in t.iter_mut() {
        for x in row.iter_mut() {
            *x /= wsum;
        }
    }
    let (l, v) = symmetric_eigen3(t);
    ((l[0] / (0.5 * (l[1] + l[2]))).sqrt(), v[0])
}

/// Dip direction and dip angle \[deg\] of an axis (sign-free): dip = `asin |u_z|` (angle from the
/// horizontal plane), direction = `atan2(u_y, u_x)` in `[0, 180)` after orienting `u_z ≤ 0`.
pub fn axis_angles_deg(u: Vec3) -> (Real, Real) {
    let u = if u.z > 0.0 { -u } else { u };
    let dip = u.z.abs().min(1.0).asin().to_degrees();
    let mut dd = u.y.atan2(u.x).to_degrees();
    if dd < 0.0 {
        dd += 360.0;
    }
    (dd % 360.0, dip)
}

/// Per-mineral statistics.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MineralStats {
    /// Mineral name.
    pub name: String,
    /// Target volume fraction \[%\].
    pub target_percent: Real,
    /// Achieved fraction by particle volume \[%\].
    pub achieved_percent: Real,
    /// Grains (with at least one particle).
    pub grains: usize,
    /// Particles.
    pub particles: usize,
    /// Mean measured aspect ratio of its grains with at least [`MIN_PARTICLES_FOR_SHAPE`]
    /// particles (NaN if none).
    pub mean_aspect_ratio: Real,
    /// Dip direction of the mean long axis \[deg\] (principal axis of `Σ u uᵀ`).
    pub mean_dip_direction_deg: Real,
    /// Dip angle of the mean long axis \[deg\].
    pub mean_dip_angle_deg: Real,
}

/// Grains with fewer particles are left out of the shape statistics.
pub const MIN_PARTICLES_FOR_SHAPE: usize = 10;

/// Share of one contact class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassShare {
    /// Tag.
    pub tag: u32,
    /// Name.
    pub name: String,
    /// Number of bonded contacts.
    pub count: usize,
    /// Share of all bonded contacts \[%\].
    pub percent: Real,
}

/// Statistics of a specimen (grain-texture.md step 7).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpecimenStats {
    /// Particles.
    pub particles: usize,
    /// Porosity `1 − V_solid / V_vessel`.
    pub porosity: Real,
    /// Coordination number `2 N_contacts / N` over bonded (touching) ball–ball contacts.
    pub coordination_number: Real,
    /// Per mineral.
    pub minerals: Vec<MineralStats>,
    /// Per contact class.
    pub classes: Vec<ClassShare>,
    /// Share of grain-boundary (inter-grain) contacts \[%\].
    pub inter_grain_percent: Real,
    /// Mean measured aspect ratio over all grains with ≥ [`MIN_PARTICLES_FOR_SHAPE`] particles.
    pub mean_aspect_ratio: Real,
    /// Dip direction of the mean long axis over those grains \[deg\].
    pub mean_dip_direction_deg: Real,
    /// Dip angle of the mean long axis \[deg\].
    pub mean_dip_angle_deg: Real,
    /// Mean wall stress at the end of genesis \[Pa\].
    pub isotropic_stress_pa: Real,
    /// Target σ0 \[Pa\].
    pub target_stress_pa: Real,
    /// Floaters enlarged / removed / left after genesis.
    pub floaters_enlarged: usize,
    /// Floaters removed.
    pub floaters_removed: usize,
    /// Floaters left.
    pub floaters_left: usize,
    /// Whether the genesis equilibrium met its criteria.
    pub genesis_converged: bool,
    /// Seeds placed.
    pub seeds: usize,
    /// Growth rounds.
    pub growth_rounds: usize,
    /// Genesis wall time \[s\].
    pub genesis_time_s: Real,
    /// Texture wall time (seeds to bonds) \[s\].
    pub texture_time_s: Real,
}

/// Principal axis of the orientation tensor `Σ u uᵀ` of unit axes (sign-free mean direction).
pub fn mean_axis(axes: &[Vec3]) -> Vec3 {
    let mut t = [[0.0; 3]; 3];
    for u in axes {
        let a = u.to_array();
        for i in 0..3 {
            for j in 0..3 {
                t[i][j] += a[i] * a[j];
            }
        }
    }
    symmetric_eigen3(t).1[0]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobi_recovers_a_rotated_diagonal() {
        // A = R diag(5, 2, 1) R^T with R a rotation about (1,1,1).
        let q = gtm_core::Quat::from_axis_angle(Vec3::new(1.0, 1.0, 1.0).normalize(), 0.7);
        let e = [q * Vec3::X, q * Vec3::Y, q * Vec3::Z];
        let l = [5.0, 2.0, 1.0];
        let mut m = [[0.0; 3]; 3];
        for k in 0..3 {
            let v = e[k].to_array();
            for i in 0..3 {
                for j in 0..3 {
                    m[i][j] += l[k] * v[i] * v[j];
                }
            }
        }
        let (vals, vecs) = symmetric_eigen3(m);
        for k in 0..3 {
            assert!((vals[k] - l[k]).abs() < 1e-12, "{vals:?}");
            assert!((vecs[k].dot(e[k]).abs() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn cluster_of_a_spheroid_has_its_aspect_ratio() {
        // Lattice points inside a spheroid a = 4, b = 2 along (cos 30, 0, -sin 30); point "radius" 0.
        let u = Vec3::new(30f64.to_radians().cos(), 0.0, -(30f64.to_radians().sin()));
        let mut pos = Vec::new();
        let h = 0.1;
        for i in -45..=45 {
            for j in -25..=25 {
                for k in -45..=45 {
                    let p = Vec3::new(i as Real, j as Real, k as Real) * h;
                    let qx = p.dot(u);
                    let perp2 = p.length_squared() - qx * qx;
                    if (qx / 4.0).powi(2) + perp2 / 4.0 <= 1.0 {
                        pos.push(p);
                    }
                }
            }
        }
        let r = vec![1e-9; pos.len()];
        let (ar, axis) = cluster_shape(&pos, &r);
        assert!((ar - 2.0).abs() < 0.02, "{ar}");
        let (dd, dip) = axis_angles_deg(axis);
        assert!((dip - 30.0).abs() < 0.5, "{dip}");
        assert!(
            dd.abs() < 0.5 || (dd - 180.0).abs() < 0.5 || (dd - 360.0).abs() < 0.5,
            "{dd}"
        );
    }
}
