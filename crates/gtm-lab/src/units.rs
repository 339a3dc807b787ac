//! Unit helpers for reporting. Everything inside `gtm-lab` is SI (Pa, dimensionless strain);
//! these convert at the reporting boundary only.

/// Pascals per megapascal: 1 MPa = 10⁶ Pa.
pub const PA_PER_MPA: f64 = 1.0e6;
/// Pascals per gigapascal: 1 GPa = 10⁹ Pa.
pub const PA_PER_GPA: f64 = 1.0e9;

/// Pa → MPa: `σ[MPa] = σ[Pa] / 10⁶`.
pub fn pa_to_mpa(pa: f64) -> f64 {
    pa / PA_PER_MPA
}

/// Pa → GPa: `E[GPa] = E[Pa] / 10⁹`.
pub fn pa_to_gpa(pa: f64) -> f64 {
    pa / PA_PER_GPA
}

/// MPa → Pa: `σ[Pa] = σ[MPa] · 10⁶`.
pub fn mpa_to_pa(mpa: f64) -> f64 {
    mpa * PA_PER_MPA
}

/// GPa → Pa: `E[Pa] = E[GPa] · 10⁹`.
pub fn gpa_to_pa(gpa: f64) -> f64 {
    gpa * PA_PER_GPA
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conversions_round_trip_and_scale() {
        assert_eq!(pa_to_mpa(206.8e6), 206.8);
        assert_eq!(pa_to_gpa(69.8e9), 69.8);
        assert_eq!(mpa_to_pa(71.1), 71.1e6);
        assert_eq!(gpa_to_pa(70.0), 70.0e9);
        assert_eq!(pa_to_mpa(mpa_to_pa(9.8)), 9.8);
    }
}
