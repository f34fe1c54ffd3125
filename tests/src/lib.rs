//! Cross-crate and external checks live in `tests/tests/`; this library only carries shared helpers.
