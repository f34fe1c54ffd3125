//! The `optimizer` tool over the pipeline crates: the design chain and the case studies, the
//! sweep, every picture, the FMU export and the FMU validation. The command line itself is the
//! binary (`main.rs`, one module per command in `commands/`).
//!
//! The pipeline, one crate per layer, each importing only from the layers before it:
//! `stage-fe` (spec -> geometry -> mesh -> modes) -> `stage-codesign` (reduced model -> placement
//! -> control -> design point; geometry optimization) -> `fmu-stage` (the design point's FMU
//! model) -> this crate (FMU export, validation, study, sweep), with `fmi-host` (FMU import,
//! simulation, co-simulation) beside it.

pub mod control_step;
pub mod cosim;
pub mod export;
pub mod imported;
pub mod pictures;
pub mod place;
pub mod study;
pub mod sweep;
pub mod validation;
