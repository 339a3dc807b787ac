//! The error type of the gtm library crates.
//!
//! Every variant names what was wrong (a field, a line, a particle) and the offending value, so that
//! the message reads like help. Nothing in gtm panics on bad input.

use thiserror::Error;

/// Errors raised by gtm library code.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum GtmError {
    /// An input value is out of its valid range.
    #[error("invalid value for `{field}`: {value} ({reason})")]
    InvalidInput {
        /// Dotted path of the field, e.g. `materials[0].young_modulus_pa`.
        field: String,
        /// The value as the user wrote it.
        value: String,
        /// What the value must satisfy.
        reason: String,
    },
    /// A file could not be parsed.
    #[error("{file}:{line}: {message}")]
    Parse {
        /// File name (or a description of the source).
        file: String,
        /// 1-based line number (0 when unknown).
        line: usize,
        /// What went wrong.
        message: String,
    },
    /// The simulation became numerically unstable.
    #[error("numerical instability at step {step}, particle {particle}: {what}")]
    Unstable {
        /// Step at which the problem was detected.
        step: u64,
        /// Index of the particle concerned.
        particle: usize,
        /// Description (non-finite position, exploding kinetic energy, ...).
        what: String,
    },
    /// The time step is above the stable limit.
    #[error("time step {dt:.4e} s is above the stable limit {dt_crit:.4e} s (factor {factor:.3}); lower `timestep_factor` below 1")]
    TimestepTooLarge {
        /// Requested time step.
        dt: f64,
        /// Critical (stable) time step estimate.
        dt_crit: f64,
        /// dt / dt_crit.
        factor: f64,
    },
    /// An I/O failure (reported by the crates that do I/O).
    #[error("{path}: {message}")]
    Io {
        /// Path of the file.
        path: String,
        /// What failed.
        message: String,
    },
}

/// Result with [`GtmError`].
pub type Result<T> = std::result::Result<T, GtmError>;

impl GtmError {
    /// Shorthand for [`GtmError::InvalidInput`].
    pub fn invalid(
        field: impl Into<String>,
        value: impl std::fmt::Display,
        reason: impl Into<String>,
    ) -> Self {
        GtmError::InvalidInput {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }
}

/// Check that `value` is finite and strictly positive; otherwise an error naming `field`.
pub fn require_positive(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(GtmError::invalid(
            field,
            value,
            "must be a finite number > 0",
        ))
    }
}

/// Check that `value` is finite and non-negative; otherwise an error naming `field`.
pub fn require_non_negative(field: &str, value: f64) -> Result<()> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(GtmError::invalid(
            field,
            value,
            "must be a finite number >= 0",
        ))
    }
}

/// Check that `value` is finite; otherwise an error naming `field`.
pub fn require_finite(field: &str, value: f64) -> Result<()> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(GtmError::invalid(field, value, "must be a finite number"))
    }
}

/// Check that `lo <= value <= hi` (and finite); otherwise an error naming `field`.
pub fn require_range(field: &str, value: f64, lo: f64, hi: f64) -> Result<()> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(GtmError::invalid(
            field,
            value,
            format!("must lie in [{lo}, {hi}]"),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn messages_name_field_and_value() {
        let e = require_positive("materials[0].young_modulus_pa", -1.0).unwrap_err();
        let m = e.to_string();
        assert!(m.contains("materials[0].young_modulus_pa"), "{m}");
        assert!(m.contains("-1"), "{m}");
        assert!(require_positive("x", f64::NAN).is_err());
        assert!(require_non_negative("x", 0.0).is_ok());
        assert!(require_range("x", 2.0, 0.0, 1.0).is_err());
        assert!(require_finite("x", f64::INFINITY).is_err());
    }
}
