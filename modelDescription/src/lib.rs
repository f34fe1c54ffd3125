//! FMI 2.0 `modelDescription.xml` as plain Rust types.
