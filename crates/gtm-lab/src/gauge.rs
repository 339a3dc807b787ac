//! Virtual strain gauges on the specimen: what an LVDT pair and a circumferential gauge measure on
//! a laboratory sample, away from the platens.
//!
//! The platen gap also counts the compliance of the particle–platen contacts and of the end
//! layers (particles next to a platen have about half the bonds of an interior particle), which
//! depends on the confinement; the gauges do not. With `H` the specimen height and `z_min` its
//! lowest surface:
//!
//! * **Axial gauge** over the middle half: the particles whose centres lie in the slices
//!   `|z − (z_min + H/4)| ≤ H/16` (lower) and `|z − (z_min + 3H/4)| ≤ H/16` (upper);
//!   `ε_a = −(L − L0)/L0` with `L = z̄_upper − z̄_lower` (mean centre heights), contraction
//!   positive.
//! * **Lateral gauge**: the surface particles of the mid-height band (centres within
//!   `band_fraction · H/2` of mid-height and within `2 R_max` of the lateral surface);
//!   `ε_l = −⟨(ρ − ρ0)/ρ0⟩`, `ρ` the distance from the axis (expansion negative).
//!
//! [`StrainGauges::zero`] takes the current state as the reference (the start of a test stage).

use crate::platens::CylinderExtent;
use gtm_core::particles::ParticleStore;
use gtm_core::{GtmError, Real, Result, Vec3};

/// Axial and lateral strain gauges fixed on particles of a cylindrical specimen (module docs).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StrainGauges {
    centre: Vec3,
    lower: Vec<usize>,
    upper: Vec<usize>,
    lateral: Vec<(usize, Real)>,
    length0: Real,
}

fn mean_z(p: &ParticleStore, ids: &[usize]) -> Real {
    ids.iter().map(|&i| p.pos[i].z).sum::<Real>() / ids.len() as Real
}

impl StrainGauges {
    /// Check gauges restored from a checkpoint against the simulation `sim`: every particle is
    /// one of `sim`, no gauge is empty, the reference lengths are positive. Errors name
    /// `{field}.lower[k]`, ...
    pub(crate) fn check_resumable(&self, field: &str, sim: &gtm_sim::Simulation) -> Result<()> {
        use crate::sample_log::check;
        check::particles(&format!("{field}.lower"), self.lower.iter().copied(), sim)?;
        check::particles(&format!("{field}.upper"), self.upper.iter().copied(), sim)?;
        check::particles(
            &format!("{field}.lateral"),
            self.lateral.iter().map(|&(i, _)| i),
            sim,
        )?;
        for (k, &(_, rho0)) in self.lateral.iter().enumerate() {
            check::positive(&format!("{field}.lateral[{k}].1"), rho0)?;
        }
        if !(self.length0.is_finite() && self.length0 != 0.0) {
            return Err(GtmError::invalid(
                format!("{field}.length0"),
                self.length0,
                "must be a finite non-zero length",
            ));
        }
        Ok(())
    }
}

impl StrainGauges {
    /// Place the gauges on the particles of `p` (module docs) and zero them.
    ///
    /// # Errors
    /// `band_fraction` (named `field`) outside `(0, 1]`, or a gauge with no particle (a specimen
    /// too small or too thin).
    pub fn new(
        p: &ParticleStore,
        ext: &CylinderExtent,
        band_fraction: Real,
        field: &str,
    ) -> Result<Self> {
        gtm_core::error::require_range(field, band_fraction, 1e-3, 1.0)?;
        let h = ext.height();
        let zq = |f: Real| ext.z_min + f * h;
        let slice = |z0: Real| -> Vec<usize> {
            (0..p.len())
                .filter(|&i| (p.pos[i].z - z0).abs() <= h / 16.0)
                .collect()
        };
        let (lower, upper) = (slice(zq(0.25)), slice(zq(0.75)));
        let zmid = zq(0.5);
        let lateral: Vec<(usize, Real)> = (0..p.len())
            .filter_map(|i| {
                let rho = ext.radial_distance(p.pos[i]);
                let in_band = (p.pos[i].z - zmid).abs() <= 0.5 * band_fraction * h;
                (in_band && rho >= ext.radius - 2.0 * ext.r_max && rho > 0.0).then_some((i, rho))
            })
            .collect();
        if lateral.is_empty() {
            return Err(GtmError::invalid(
                field,
                band_fraction,
                "no surface particle lies in the mid-height band",
            ));
        }
        if lower.is_empty() || upper.is_empty() {
            return Err(GtmError::invalid(
                "specimen.height",
                h,
                "the axial gauge slices at 1/4 and 3/4 of the height hold no particle",
            ));
        }
        let mut g = StrainGauges {
            centre: ext.centre,
            lower,
            upper,
            lateral,
            length0: 0.0,
        };
        g.zero(p);
        Ok(g)
    }

    /// Take the current positions as the reference of both gauges.
    pub fn zero(&mut self, p: &ParticleStore) {
        self.length0 = mean_z(p, &self.upper) - mean_z(p, &self.lower);
        for (i, rho0) in self.lateral.iter_mut() {
            let d = p.pos[*i] - self.centre;
            *rho0 = (d.x * d.x + d.y * d.y).sqrt();
        }
    }

    /// `(ε_a, ε_l)` since the last [`StrainGauges::zero`] (contraction positive).
    pub fn read(&self, p: &ParticleStore) -> (Real, Real) {
        let l = mean_z(p, &self.upper) - mean_z(p, &self.lower);
        let lateral = -self
            .lateral
            .iter()
            .map(|&(i, rho0)| {
                let d = p.pos[i] - self.centre;
                ((d.x * d.x + d.y * d.y).sqrt() - rho0) / rho0
            })
            .sum::<Real>()
            / self.lateral.len() as Real;
        (-(l - self.length0) / self.length0, lateral)
    }

    /// Number of particles in the (lower, upper, lateral) gauges.
    pub fn sizes(&self) -> (usize, usize, usize) {
        (self.lower.len(), self.upper.len(), self.lateral.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// A homogeneous deformation `x' = (x (1 + e_l), y (1 + e_l), z (1 − e_a))` about the axis
    /// reads exactly `(e_a, −e_l)`.
    #[test]
    fn homogeneous_strain_is_read_exactly() {
        let mut p = ParticleStore::new();
        for k in 0..400 {
            let t = k as Real * 0.7;
            let rho = 1e-3 * (1.0 + (k % 5) as Real) / 5.0;
            let z = 1e-4 * (k % 100) as Real;
            p.push(Vec3::new(rho * t.cos(), rho * t.sin(), z), 5e-5, 2650.0, 0)
                .unwrap();
        }
        let ext = CylinderExtent::of(&p);
        let g = StrainGauges::new(&p, &ext, 0.5, "band").unwrap();
        let (ea, el) = (2e-3, 5e-4);
        let c = ext.centre;
        for x in p.pos.iter_mut() {
            let d = *x - c;
            *x = c + Vec3::new(d.x * (1.0 + el), d.y * (1.0 + el), d.z * (1.0 - ea));
        }
        let (a, l) = g.read(&p);
        assert_relative_eq!(a, ea, max_relative = 1e-9);
        assert_relative_eq!(l, -el, max_relative = 1e-9);
        let (lo, up, lat) = g.sizes();
        assert!(lo > 0 && up > 0 && lat > 0);
    }

    #[test]
    fn bad_band_is_an_error_naming_the_field() {
        let mut p = ParticleStore::new();
        p.push(Vec3::ZERO, 1e-4, 2650.0, 0).unwrap();
        p.push(Vec3::new(0.0, 0.0, 1e-3), 1e-4, 2650.0, 0).unwrap();
        let ext = CylinderExtent::of(&p);
        let e = StrainGauges::new(&p, &ext, 1.5, "uniaxial.band_fraction").unwrap_err();
        assert!(e.to_string().contains("uniaxial.band_fraction"), "{e}");
    }
}
