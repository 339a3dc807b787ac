//! Cross-crate verification tests live in `tests/tests/`.
