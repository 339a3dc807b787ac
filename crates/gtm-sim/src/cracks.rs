//! Crack records (docs/physics.md §6): one record per bond or flat-joint element break.

use gtm_core::contact::BreakMode;

pub use crate::laws::{BondLaw, BreakCounts};
use gtm_core::{Real, Vec3};
use serde::{Deserialize, Serialize};

/// One break: a crack disc at the broken bond or element.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CrackRecord {
    /// Simulated time \[s\].
    pub time_s: Real,
    /// Step of the break.
    pub step: u64,
    /// Law of the contact.
    pub law: BondLaw,
    /// Index of the contact in its law's bucket.
    pub contact: u32,
    /// Particle ids (piece 1, piece 2).
    pub particles: [u32; 2],
    /// Crack centre: the contact point, or the global element centroid for a flat joint \[m\].
    pub position_m: Vec3,
    /// Crack normal (the contact normal).
    pub normal: Vec3,
    /// Crack radius: bond radius R̄, or `√(A_e/π)` of the element \[m\].
    pub radius_m: Real,
    /// Tension or shear.
    pub mode: BreakMode,
    /// Element index (0 for a parallel bond).
    pub element: u16,
    /// The contact's class tag (supplied when the bond was installed).
    pub tag: u32,
    /// Tensile stress at failure, tension-positive \[Pa\].
    pub sigma_pa: Real,
    /// Shear stress at failure \[Pa\].
    pub tau_pa: Real,
    /// The strength that was exceeded \[Pa\].
    pub strength_pa: Real,
    /// Strain energy stored in the bond (or element) just before it broke \[J\] (what the
    /// break dissipates, `EnergyLedger::bond_break`, is this less what the broken element still
    /// stores, plus the half-step work of the force jump: docs/energy.md).
    pub energy_j: Real,
}
