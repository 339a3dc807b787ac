//! Wall motion: fixed, prescribed velocity, or stress servo (docs/physics.md §5).
//!
//! The classic PFC servo moves a wall with speed `v = G (σ_target − σ_meas)` toward the particles,
//! `G = α A / (Σ kn Δt)`, with `α` a relaxation factor below 1, `A` the wall area and `Σ kn` the summed
//! normal stiffness of the wall's contacts (`N_c` times their mean). The speed is capped.

use gtm_core::error::{require_non_negative, require_positive, require_range};
use gtm_core::{Real, Result, Vec3};
use serde::{Deserialize, Serialize};

/// How a wall moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub enum WallMotion {
    /// The wall does not move.
    #[default]
    Fixed,
    /// Rigid translation at a constant velocity \[m/s\].
    Velocity {
        /// Velocity \[m/s\].
        velocity_m_s: Vec3,
    },
    /// Stress servo: the wall moves along its normal (a cylinder changes its radius) until the
    /// stress it feels equals the target.
    Servo {
        /// Target normal stress, compression-positive \[Pa\].
        target_stress_pa: Real,
        /// Relaxation factor α of the gain, 0 < α ≤ 1 \[-\].
        #[serde(default = "default_relaxation")]
        relaxation: Real,
        /// Largest servo speed \[m/s\].
        max_speed_m_s: Real,
    },
}

fn default_relaxation() -> Real {
    0.5
}

impl WallMotion {
    /// Check the motion parameters; errors name `{field}.…`.
    pub fn validate(&self, field: &str) -> Result<()> {
        match *self {
            WallMotion::Fixed => Ok(()),
            WallMotion::Velocity { velocity_m_s } => {
                for (c, v) in ["x", "y", "z"].iter().zip(velocity_m_s.to_array()) {
                    gtm_core::error::require_finite(&format!("{field}.velocity_m_s.{c}"), v)?;
                }
                Ok(())
            }
            WallMotion::Servo {
                target_stress_pa,
                relaxation,
                max_speed_m_s,
            } => {
                require_non_negative(&format!("{field}.target_stress_pa"), target_stress_pa)?;
                require_range(&format!("{field}.relaxation"), relaxation, 1e-6, 1.0)?;
                require_positive(&format!("{field}.max_speed_m_s"), max_speed_m_s)
            }
        }
    }
}

/// Servo speed toward the particles \[m/s\]: `v = G (σ_target − σ_meas)`, `G = α A/(Σkn Δt)`,
/// capped to `±max_speed`. With no contacts (`Σkn = 0`) the wall approaches at `max_speed`.
pub fn servo_speed(
    measured_stress: Real,
    target_stress: Real,
    area: Real,
    kn_sum: Real,
    dt: Real,
    relaxation: Real,
    max_speed: Real,
) -> Real {
    if kn_sum <= 0.0 {
        return if measured_stress < target_stress {
            max_speed
        } else {
            0.0
        };
    }
    let gain = relaxation * area / (kn_sum * dt);
    (gain * (target_stress - measured_stress)).clamp(-max_speed, max_speed)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn servo_gain_and_cap() {
        // G = 0.5 * 1e-4 m² / (1e7 N/m * 1e-7 s) = 5e-5 m/(s Pa); error 1 Pa.
        let v = servo_speed(0.0, 1.0, 1e-4, 1e7, 1e-7, 0.5, 10.0);
        assert_relative_eq!(v, 5e-5, max_relative = 1e-12);
        assert_eq!(servo_speed(0.0, 1e9, 1e-4, 1e7, 1e-7, 0.5, 0.2), 0.2);
        assert_eq!(servo_speed(1e9, 0.0, 1e-4, 1e7, 1e-7, 0.5, 0.2), -0.2);
        assert_eq!(servo_speed(0.0, 1e6, 1e-4, 0.0, 1e-7, 0.5, 0.3), 0.3);
    }

    #[test]
    fn bad_servo_is_an_error() {
        let m = WallMotion::Servo {
            target_stress_pa: -1.0,
            relaxation: 0.5,
            max_speed_m_s: 1.0,
        };
        let e = m.validate("walls[1].motion").unwrap_err().to_string();
        assert!(e.contains("walls[1].motion.target_stress_pa"), "{e}");
    }
}
