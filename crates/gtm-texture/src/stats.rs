//! Specimen statistics (docs/grain-texture.md step 7) and a small symmetric 3×3 eigen solver.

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
    /// Smallest requested seed (grain) diameter D_min \[m\].
    #[serde(default)]
    pub seed_diameter_min_m: Real,
    /// Largest requested seed (grain) diameter D_max \[m\].
    #[serde(default)]
    pub seed_diameter_max_m: Real,
    /// Mean equivalent diameter of its grains \[m\] ([`GrainStats::equivalent_diameter_m`]).
    #[serde(default)]
    pub grain_diameter_mean_m: Real,
    /// Sample standard deviation of the grains' equivalent diameters \[m\] (0 for one grain).
    #[serde(default)]
    pub grain_diameter_std_m: Real,
    /// Smallest grain equivalent diameter \[m\].
    #[serde(default)]
    pub grain_diameter_min_m: Real,
    /// Largest grain equivalent diameter \[m\].
    #[serde(default)]
    pub grain_diameter_max_m: Real,
}

/// One grain (particle cluster) of a textured specimen.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GrainStats {
    /// Grain id (index of its seed).
    pub grain: u32,
    /// Mineral index.
    pub mineral: u32,
    /// Particles in the grain.
    pub particles: usize,
    /// Equivalent diameter with the pore share: the diameter of the sphere of volume
    /// `V_p / (1 − n)`, `V_p` the volume of the grain's particles and `n` the specimen's porosity,
    /// `D = (6 V_p / (π (1 − n)))^(1/3)` \[m\].
    pub equivalent_diameter_m: Real,
    /// Diameter of its seed as drawn, before the seed packing scaled it \[m\].
    pub seed_diameter_m: Real,
    /// Measured aspect ratio ([`cluster_shape`]); none below [`MIN_PARTICLES_FOR_SHAPE`] particles.
    pub aspect_ratio: Option<Real>,
    /// Dip direction of the measured long axis \[deg\].
    pub dip_direction_deg: Option<Real>,
    /// Dip angle of the measured long axis \[deg\].
    pub dip_angle_deg: Option<Real>,
}

/// Mean number of neighbours per particle whose surface gap is at most `gap_ratio` times the mean
/// particle radius (gap 0: touching).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct NeighbourCount {
    /// Gap limit / mean radius \[-\].
    pub gap_ratio: Real,
    /// Mean neighbours per particle `2 N_pairs / N` \[-\].
    pub mean_neighbours: Real,
}

/// Gap limits (relative to the mean radius) of [`SpecimenStats::neighbours`].
pub const NEIGHBOUR_GAP_RATIOS: [Real; 5] = [0.0, 0.01, 0.05, 0.1, 0.2];

/// Porosity inside a measurement sphere (as PFC measures it): `1 − Σ V(p ∩ S) / V(S)`, with the
/// exact volume of the lens where a particle of radius `r` at distance `d` from the centre cuts
/// the sphere of radius `R`: `π (R + r − d)² (d² + 2dr − 3r² + 2dR + 6rR − 3R²) / (12 d)`.
pub fn measured_porosity(pos: &[Vec3], radius: &[Real], centre: Vec3, big_r: Real) -> Real {
    let mut solid = 0.0;
    for (p, &r) in pos.iter().zip(radius) {
        solid += sphere_overlap_volume((*p - centre).length(), r, big_r);
    }
    1.0 - solid / (4.0 / 3.0 * std::f64::consts::PI * big_r.powi(3))
}

/// Volume shared by spheres of radii `r` and `big_r` whose centres are `d` apart (see
/// [`measured_porosity`]).
pub fn sphere_overlap_volume(d: Real, r: Real, big_r: Real) -> Real {
    use std::f64::consts::PI;
    if d >= r + big_r {
        0.0
    } else if d + r.min(big_r) <= r.max(big_r) {
        4.0 / 3.0 * PI * r.min(big_r).powi(3)
    } else {
        PI * (big_r + r - d).powi(2)
            * (d * d + 2.0 * d * r - 3.0 * r * r + 2.0 * d * big_r + 6.0 * r * big_r
                - 3.0 * big_r * big_r)
            / (12.0 * d)
    }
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

/// Statistics of a specimen (docs/grain-texture.md step 7).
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
    /// Porosity inside the largest measurement sphere that stays two largest particle diameters
    /// clear of the vessel walls ([`measured_porosity`]); none when the vessel is too small.
    #[serde(default)]
    pub interior_porosity: Option<Real>,
    /// Radius of that measurement sphere \[m\].
    #[serde(default)]
    pub interior_sphere_radius_m: Option<Real>,
    /// Touching and near-touching neighbours ([`NEIGHBOUR_GAP_RATIOS`]).
    #[serde(default)]
    pub neighbours: Vec<NeighbourCount>,
    /// Seed packing: final / drawn seed diameter (the same factor for every seed).
    #[serde(default)]
    pub seed_packing_scale: Real,
    /// How the seeds were packed: spheres (aspect ratio 1), aligned spheroids (one aspect ratio
    /// and axis for every mineral), or spheres replaced by spheroids (the minerals differ).
    #[serde(default)]
    pub seed_packing: crate::texture::SeedPacking,
    /// Every grain.
    #[serde(default)]
    pub grains: Vec<GrainStats>,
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
    fn lens_volume_limits_and_a_numerical_check() {
        use std::f64::consts::PI;
        let v = |r: Real| 4.0 / 3.0 * PI * r.powi(3);
        assert_eq!(sphere_overlap_volume(3.0, 1.0, 2.0), 0.0);
        assert!((sphere_overlap_volume(0.5, 1.0, 2.0) - v(1.0)).abs() < 1e-12);
        assert!((sphere_overlap_volume(0.5, 2.0, 1.0) - v(1.0)).abs() < 1e-12);
        // Touching from inside: the formula's limit is the whole small sphere.
        assert!((sphere_overlap_volume(1.0 - 1e-12, 1.0, 2.0) - v(1.0)).abs() < 1e-9);
        // Half-way: midpoint rule over a grid for r = 1, R = 1.5, d = 1.8.
        let (r, big_r, d) = (1.0, 1.5, 1.8);
        let h = 0.02;
        let mut count = 0usize;
        let n = (2.0 / h) as i64;
        for i in -n..n {
            for j in -n..n {
                for k in -n..n {
                    let p = Vec3::new(i as Real + 0.5, j as Real + 0.5, k as Real + 0.5) * h;
                    if p.length_squared() <= r * r
                        && (p - Vec3::new(d, 0.0, 0.0)).length_squared() <= big_r * big_r
                    {
                        count += 1;
                    }
                }
            }
        }
        let mc = count as Real * h.powi(3);
        let exact = sphere_overlap_volume(d, r, big_r);
        assert!((mc - exact).abs() < 5e-3 * v(1.0), "{mc} vs {exact}");
        // Porosity of one particle filling the measurement sphere exactly is 0.
        assert!(measured_porosity(&[Vec3::ZERO], &[2.0], Vec3::ZERO, 1.0).abs() < 1e-12);
    }

    /// The resolution limit of [`cluster_shape`]: a spherical grain of `N` particles at random
    /// positions measures an aspect ratio above 1 from sampling alone. Mean over 400 clusters of
    /// centres uniform in a unit sphere, particle radius `r` (the grain-to-particle size of the
    /// Lac du Bonnet minerals with R_min 0.35 mm): about 1.41 for 12 particles (quartz grains),
    /// 1.23 for 35 (alkali feldspar), 1.18 for 60 (plagioclase), 1.11 for 160. docs/texture.md
    /// compares the specimens' measured values with these.
    #[test]
    fn a_round_grain_of_few_particles_measures_elongated() {
        use rand::RngExt;
        let mut rng = gtm_core::rng::rng_stream(5, 0);
        let mut mean_ar = |n: usize, r: Real| {
            let mut sum = 0.0;
            for _ in 0..400 {
                let mut pos = Vec::with_capacity(n);
                while pos.len() < n {
                    let p = Vec3::new(
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                        rng.random_range(-1.0..1.0),
                    );
                    if p.length_squared() <= 1.0 {
                        pos.push(p);
                    }
                }
                sum += cluster_shape(&pos, &vec![r; n]).0;
            }
            sum / 400.0
        };
        let (a12, a35, a60, a160) = (
            mean_ar(12, 0.38),
            mean_ar(35, 0.26),
            mean_ar(60, 0.23),
            mean_ar(160, 0.15),
        );
        assert!((a12 - 1.41).abs() < 0.05, "{a12}");
        assert!((a35 - 1.23).abs() < 0.03, "{a35}");
        assert!((a60 - 1.18).abs() < 0.03, "{a60}");
        assert!((a160 - 1.11).abs() < 0.02, "{a160}");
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
