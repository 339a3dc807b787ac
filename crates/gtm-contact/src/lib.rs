//! `gtm-contact`: contact laws as pure kernels, each with its own parameter and state types.
//!
//! * [`linear::Linear`]: the linear contact of physics.md §1 (Cundall & Strack with optional dashpots).
//!
//! A law implements [`gtm_core::contact::ContactLaw`]; the simulation keeps one bucket of contacts per
//! law and calls the kernel with static dispatch. A law never touches particles: it sees only the
//! contact geometry and the relative motion increments, so every formula can be tested on its own.

pub mod linear;

pub use linear::{Linear, LinearParams, LinearState};
