//! `gtm-contact`: contact laws as pure kernels, each with its own parameter and state types.
//!
//! * [`linear::Linear`]: the linear contact of docs/physics.md §1 (Cundall & Strack with optional dashpots).
//! * [`parallel_bond::ParallelBond`]: the linear parallel bond (LPBM) of docs/physics.md §2, a linear
//!   contact in parallel with a finite-size elastic bond that breaks in tension or shear.
//! * [`flat_joint::FlatJoint`]: the flat joint (FJM) of docs/physics.md §3, an `N_r × N_α`-element
//!   interface whose elements break independently and which stays frictional when broken.
//! * [`contact_bond::ContactBond`]: PFC's linear contact bond, the linear contact glued at its
//!   contact point (tension allowed, no slip, no moment) until its tensile or shear strength, both
//!   forces, is reached; a frictional linear contact afterwards.
//! * [`bonded::BondedLaw`]: what a bonded law adds to `ContactLaw` (installation, validation, the
//!   strengths the scatter draws), so that the simulation handles every bonded law alike.
//! * [`conformance`]: a harness, usable from any crate's tests, that checks a law for frame
//!   invariance, objectivity under rigid rotation and piece-swap (action–reaction) symmetry.
//!
//! A law implements [`gtm_core::contact::ContactLaw`]; the simulation keeps one bucket of contacts per
//! law and calls the kernel with static dispatch. A law never touches particles: it sees only the
//! contact geometry and the relative motion increments, so every formula can be tested on its own.

pub mod bonded;
pub mod conformance;
pub mod contact_bond;
pub mod flat_joint;
pub mod linear;
pub mod parallel_bond;

pub use bonded::{BondedLaw, ScatteredStrengths};
pub use contact_bond::{ContactBond, ContactBondParams, ContactBondState};
pub use flat_joint::{
    ElementGeometry, ElementLayout, ElementStates, FlatJoint, FlatJointElement, FlatJointParams,
    FlatJointProperties, FlatJointState, Microstructure, Moments,
};
pub use linear::{Linear, LinearParams, LinearState};
pub use parallel_bond::{
    BondState, BondStrength, ParallelBond, ParallelBondParams, ParallelBondProperties,
    ParallelBondState,
};
