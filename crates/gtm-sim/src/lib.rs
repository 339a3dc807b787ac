//! `gtm-sim`: the [`Simulation`] and its cycle.
//!
//! Joins the neighbour search (`gtm-geom`), the contact laws (`gtm-contact`) and the law of motion
//! (`gtm-integrate`); keeps one contact bucket per law; gathers forces in a fixed order; tracks
//! energy; writes and restores exact checkpoints.

pub mod bucket;
pub mod cracks;
pub mod energy;
pub mod envelope;
pub mod laws;
pub mod packing;
pub mod reference;
pub mod scatter;
pub mod sim;
pub mod wall;

pub use cracks::{BondLaw, BreakCounts, CrackRecord};
pub use energy::EnergyLedger;
/// The reference relaxed packing (re-exported from `gtm-geom`).
pub use gtm_geom::reference_packings;
pub use laws::{BondCounts, MemoryUse, StoredBond};
pub use scatter::StrengthScatter;
pub use sim::{
    BondCandidate, BondChoice, BondRule, Sample, SimSettings, Simulation, WallSample, SIM_MAGIC,
};
pub use wall::{Wall, WallArea};

// Everything a user needs to build a wall: the shape (`gtm-geom`), the motion (`gtm-integrate`)
// and the contact material (`gtm-core`), beside [`Wall`] and [`WallArea`].
pub use gtm_core::material::ContactMaterial;
pub use gtm_geom::walls::WallShape;
pub use gtm_integrate::wall::WallMotion;
