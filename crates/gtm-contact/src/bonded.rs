//! What a bonded law adds to [`ContactLaw`]: how a bond is installed on a contact, how its
//! parameters are checked, and which of its strengths the strength scatter draws.
//!
//! The simulation keeps one bucket per bonded law and installs, checks and scatters bonds through
//! this trait alone, so a new bonded law is its own file (the kernel, [`ContactLaw`] and
//! [`BondedLaw`]) plus one registration line in `gtm-sim` (`gtm_sim::laws`).

use crate::linear::LinearState;
use gtm_core::contact::ContactLaw;
use gtm_core::{Real, Result};

/// The two strengths of a bond that the strength scatter draws, in this order: the tensile
/// strength, then the shear strength at zero normal stress (the cohesion of a Mohr–Coulomb bond,
/// the shear strength of a contact bond). Units are the law's own (stresses or forces).
#[derive(Debug)]
pub struct ScatteredStrengths<'a> {
    /// Tensile strength (σ_c \[Pa\] or F_n,c \[N\]).
    pub tensile: &'a mut Real,
    /// Shear strength at zero normal stress (cohesion c \[Pa\] or F_s,c \[N\]).
    pub shear: &'a mut Real,
}

/// A law whose contacts are bonds: installed on chosen contacts, persisting by topology.
pub trait BondedLaw: ContactLaw {
    /// Check the parameters of a bond about to be installed (or restored); the error names the
    /// field (`parallel_bond.radius`, ...).
    fn validate(p: &Self::Params) -> Result<()>;

    /// The state of a bond installed with parameters `p` on a contact whose frictional part has
    /// the state `linear` (its existing linear force) and whose gap is `gap` \[m\].
    fn install(p: &Self::Params, linear: LinearState, gap: Real) -> Self::State;

    /// The strengths the strength scatter draws (see [`ScatteredStrengths`]).
    fn strengths_mut(p: &mut Self::Params) -> ScatteredStrengths<'_>;

    /// Check that a restored state fits its parameters (the flat joint: one element state per
    /// element); the error names the field below the state. Nothing to check by default.
    fn check_state(_p: &Self::Params, _s: &Self::State) -> Result<()> {
        Ok(())
    }
}
