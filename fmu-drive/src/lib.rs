//! A per-actuator voice-coil motor drive as an FMI 2.0 Co-Simulation model, built on the
//! project's FMI wrapper ([`fmi2_cs`]); the binary is the `fmu-drive-cdylib` crate.
//!
//! One FMU instance is one actuator channel (a four-actuator stage uses four instances of the
//! same FMU): the channel count is then a property of the system structure, not of the drive.
//!
//! - `parameters` ([`DriveParameters`]): the documented parameters and the current-loop PI design,
//! - [`variables`]: the variable table (single source of names and value references) and the
//!   modelDescription.xml,
//! - `model` ([`Drive`]): the dynamics (current-loop PI, L-R coil, back-EMF, saturations) and the
//!   [`fmi2_cs::Model`] implementation.

// The public surface; `variables` stays a namespace (the FMU's variable table and description).
pub use model::{Drive, DriveState, MAX_INTERNAL_STEPS};
pub use parameters::DriveParameters;

mod model;
mod parameters;
pub mod variables;
