//! FMU packaging (export), loading (libloading importer) and stepping of stage FMUs.

pub mod archive;
pub mod binary;
pub mod export;
pub mod import;
pub mod simulate;
