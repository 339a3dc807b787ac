//! Energy accounting (see `docs/energy.md`).
//!
//! The leapfrog scheme conserves `H = KE(v^{n+½}) + U(x^n) − ½Δt Σ_b (F_b·v_b^{n+½} + T_b·ω_b^{n+½})`
//! exactly for linear springs (for one spring: `½ m v_{n+½}² + ½ k x_n x_{n+1}`), where the sum runs
//! over every body that contact forces act on (particles and walls). With dissipation and external
//! work the balance reads `H^n − H^0 + D^n − W^n = 0`, with `D` the energy dissipated by slip,
//! dashpots, local damping and bond breaks and `W` the work of walls, prescribed particles,
//! gravity and applied forces, all accumulated after the reference step.

use gtm_core::Real;
use serde::{Deserialize, Serialize};

/// Running energy totals \[J\].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct EnergyLedger {
    /// Kinetic energy at the current half step.
    pub kinetic: Real,
    /// Elastic strain energy stored in all contacts and bonds.
    pub strain: Real,
    /// Cumulative frictional slip dissipation.
    pub slip: Real,
    /// Cumulative dashpot dissipation.
    pub dashpot: Real,
    /// Cumulative local-damping dissipation.
    pub damping: Real,
    /// Cumulative work of the walls on the particles.
    pub wall_work: Real,
    /// Cumulative work of gravity.
    pub gravity_work: Real,
    /// Cumulative work of particles with prescribed motion.
    pub prescribed_work: Real,
    /// Cumulative work of the applied (external) particle forces.
    #[serde(default)]
    pub applied_work: Real,
    /// Cumulative energy dissipated by bond and flat-joint element breaks: per break
    /// `U_trial − U_after + ½ (F_trial − F_after)·Δx` (docs/energy.md, "A break"; booked from
    /// [`gtm_core::contact::LawOutput::break_work`]). Not the sum of the crack log's
    /// `energy_j`, which is each bond's whole strain energy just before it broke.
    pub bond_break: Real,
    /// Current leapfrog correction term.
    pub correction: Real,
    /// `H` at the reference step (None until the first tracked step).
    pub reference: Option<Real>,
}

impl EnergyLedger {
    /// Conserved mechanical energy of the scheme, `H = KE + U − correction`.
    pub fn mechanical(&self) -> Real {
        self.kinetic + self.strain - self.correction
    }

    /// Dissipated energy so far (slip, dashpot, damping, released bond energy).
    pub fn dissipated(&self) -> Real {
        self.slip + self.dashpot + self.damping + self.bond_break
    }

    /// External work so far (walls, gravity, prescribed particles).
    pub fn external_work(&self) -> Real {
        self.wall_work + self.gravity_work + self.prescribed_work + self.applied_work
    }

    /// Energy balance error `H − H0 + D − W` \[J\].
    pub fn balance_error(&self) -> Real {
        match self.reference {
            Some(h0) => self.mechanical() - h0 + self.dissipated() - self.external_work(),
            None => 0.0,
        }
    }
}
