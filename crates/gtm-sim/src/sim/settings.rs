//! The run settings of a [`super::Simulation`].

use gtm_core::error::{require_positive, require_range};
use gtm_core::{GtmError, Real, Result, Vec3};
use gtm_geom::neighbour::BroadPhaseKind;
use serde::{Deserialize, Serialize};

/// Run settings of a simulation. SI units.
///
/// Read directly from a scene's `run.settings` (RON): every field may be left out, the defaults
/// are those of [`SimSettings::default`]; an unknown field is an error naming it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimSettings {
    /// Safety factor f on the critical time step (`Δt = f Δt_crit`), 0 < f ≤ 1 (default 0.5).
    pub timestep_factor: Real,
    /// Fixed time step \[s\] instead of `f Δt_crit` (checked against the stable limit).
    pub fixed_timestep_s: Option<Real>,
    /// Run even when the time step exceeds the stable estimate (for stability studies).
    pub allow_above_stable_limit: bool,
    /// Local damping coefficient α, 0 ≤ α ≤ 0.99 (default 0; 0.7 for quasi-static packing).
    pub local_damping: Real,
    /// Gravitational acceleration \[m/s²\].
    pub gravity_m_s2: Vec3,
    /// Verlet skin of the neighbour list \[m\]; `None`: 10 % of the mean radius.
    pub skin_m: Option<Real>,
    /// Broad phase of the neighbour search: `ParryBvh` (default) or `CellGrid`.
    pub broad_phase: BroadPhaseKind,
    /// Track the energy terms (a few extra flops per particle and contact).
    pub track_energy: bool,
    /// Density scaling (quasi-static packing only: time loses its meaning).
    pub density_scaling: bool,
    /// Keep a record of every bond and flat-joint element break (the crack log). Break counts are
    /// kept either way.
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
