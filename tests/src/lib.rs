//! Cross-crate integration tests live in `tests/tests/`; this library only gathers shared test helpers.
