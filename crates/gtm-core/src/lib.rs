//! `gtm-core`: the vocabulary every other gtm crate speaks.
//!
//! * [`Real`] is `f64`; vectors are glam's double-precision types ([`Vec3`], [`Vec2`], [`Quat`]).
//! * SI units everywhere inside the code (m, kg, s, N, Pa, rad).
//! * [`particles::ParticleStore`] holds spheres as a structure of arrays.
//! * [`contact`] defines the contact frame, the relative-motion increments and the
//!   [`contact::ContactLaw`] trait that every law (linear, parallel bond, flat joint) implements.
//! * [`error::GtmError`] is the error type of every library crate: it names the field and the value.
//!
//! Sign conventions are written once in `docs/conventions.md`.

pub mod contact;
pub mod error;
pub mod finite;
pub mod material;
pub mod particles;
pub mod rng;

/// The floating-point type used everywhere (double precision).
pub type Real = f64;
/// Double-precision quaternion.
pub use glam::DQuat as Quat;
/// Two-dimensional double-precision vector (in-plane contact-frame components).
pub use glam::DVec2 as Vec2;
/// Three-dimensional double-precision vector.
pub use glam::DVec3 as Vec3;

pub use error::{GtmError, Result};
