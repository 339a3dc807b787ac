//! Shapes, contact geometry and neighbour search for gtm.
//!
//! * [`neighbour`]: the Verlet-skin [`NeighbourList`] for sphere pairs, with two interchangeable
//!   broad phases ([`BroadPhaseKind::ParryBvh`], parry3d-f64's `Bvh`; [`BroadPhaseKind::CellGrid`],
//!   a uniform cell grid) that return identical, sorted candidate lists; the reference
//!   [`brute_force_pairs`]; and [`space_filling_order`] for cache-friendly particle ordering.
//! * [`reference_packings`]: the reference relaxed packing used by benchmarks and tests.
//! * [`walls`]: plane and cylinder walls as contact partners ([`WallShape`], [`WallGeometry`],
//!   [`wall_candidates`]).
//!
//! Positions and radii are passed as structure-of-arrays slices indexed by particle id, in SI
//! units. All outputs are deterministic (independent of the number of threads).

#![warn(missing_docs)]

pub mod neighbour;
pub mod reference_packings;
pub mod walls;

pub use neighbour::{
    brute_force_pairs, space_filling_order, within, BroadPhaseKind, NeighbourList,
};
pub use walls::{wall_candidates, WallGeometry, WallShape};
