//! `libfmu_stage_binary.so`, shipped as `binaries/linux64/<modelIdentifier>.so` in the stage FMU:
//! the 34 FMI 2.0 Co-Simulation functions of [`fmu_stage::Model`]. The exports are ordinary
//! Rust functions too, so the tests call them directly.

#![allow(clippy::missing_safety_doc)] // The safety contract of every export is the FMI 2.0 standard's.

pub use fmi2_cs::*;

fmi2_cs::export_fmi2!(fmu_stage::Model);
