//! The command-line flag of each library field. The library crates name the field a value came
//! from (`out_dir`, `checkpointing.resume`), never a flag; the messages this tool prints name the
//! flag that sets the field, so the user reads "run without `--resume`".

/// `(field as the library crates write it, flag that sets it)`. A library message names a
/// field in backticks (`` `out_dir` ``); [`with_flags`] puts the flag in its place.
pub const FIELD_FLAGS: &[(&str, &str)] = &[
    ("out_dir", "--out"),
    ("cache_dir", "--cache"),
    ("resume", "--resume"),
    ("checkpointing.resume", "--resume"),
    ("confining_stresses_mpa", "--confining-mpa"),
    ("stress_area", "--stress-area"),
    ("particles.path", "--particles"),
    ("particles.mineral", "--mineral"),
    ("particles.diameter_m", "--diameter-mm"),
    ("platen_speed_m_s", "--platen-speed-m-s"),
];

/// `text` (an error or a warning of the library crates) with every backticked field of
/// [`FIELD_FLAGS`] replaced by its backticked flag; other text is left as it is.
pub fn with_flags(text: &str) -> String {
    let mut out = text.to_string();
    for (field, flag) in FIELD_FLAGS {
        out = out.replace(&format!("`{field}`"), &format!("`{flag}`"));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use gtm_core::GtmError;

    #[test]
    fn fields_become_flags_in_messages() {
        let e = GtmError::invalid(
            "checkpointing.resume",
            "x.checkpoint.bin",
            "written for other inputs; run without `checkpointing.resume` to start again",
        );
        let m = with_flags(&e.to_string());
        assert_eq!(
            m,
            "invalid value for `--resume`: x.checkpoint.bin (written for other inputs; run \
             without `--resume` to start again)"
        );
    }

    #[test]
    fn other_text_and_unbackticked_words_stay() {
        let m = "the resume of `walls` and out_dir";
        assert_eq!(with_flags(m), m);
    }

    #[test]
    fn every_field_has_a_flag_of_this_tool() {
        for (field, flag) in FIELD_FLAGS {
            assert!(
                flag.starts_with("--") && !field.starts_with('-'),
                "{field} {flag}"
            );
        }
    }
}
