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
//!
//! Its place in the pipeline: a co-simulation component beside the stage FMU (`fmu-stage`), not
//! a layer of the design chain; `optimizer cosim` wires one drive per actuator between the
//! stage's `force_cmd[j]` and `force_ext[j]` in an SSP system (run by `fmi-host`'s master).
//!
//! The main entry point is [`Drive`]: its current loop is a first-order lag of the loop bandwidth
//! (the PI cancels the coil pole, `crate::parameters`), so a 20 N command (2 A at 10 N/A) reaches
//! `2 A (1 - exp(-w_c t))`:
//!
//! ```
//! use fmu_drive::variables::{variables, Role};
//! use fmu_drive::Drive;
//! let force_cmd = variables().iter().position(|v| v.role == Role::ForceCmd).unwrap() as u32;
//! let mut drive = Drive::default();
//! drive.set(force_cmd, 20.0, fmi2_cs::Phase::Stepping)?;
//! let w_c_rad_s = drive.parameters().bandwidth_rad_s();
//! for k in 1..=20 {
//!     let t_s = k as f64 * 1e-5;
//!     drive.advance(t_s)?; // 10 us communication steps
//!     let exact_a = 2.0 * (1.0 - (-w_c_rad_s * t_s).exp());
//!     assert!((drive.value(Role::Current) - exact_a).abs() < 1e-9);
//! }
//! assert!((drive.value(Role::Force) - 10.0 * drive.value(Role::Current)).abs() < 1e-12);
//! # Ok::<(), String>(())
//! ```

// The public surface; `variables` stays a namespace (the FMU's variable table and description).
pub use model::{Drive, DriveState, MAX_INTERNAL_STEPS};
pub use parameters::DriveParameters;

mod model;
mod parameters;
pub mod variables;
