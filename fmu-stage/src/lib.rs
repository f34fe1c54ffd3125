//! The stage design point and its FMI 2.0 Co-Simulation model.
//!
//! - [`design_point`]: the JSON contract between optimizer and FMU (the `design-point` crate),
//! - [`plant`]: exact ZOH discretization of the modal blocks,
//! - [`controller`]: the channel controllers' realization and Tustin discretization,
//! - [`variables`]: the FMU's variables (names, value references) and its modelDescription,
//! - [`model`]: the closed-loop simulation on the controller's sample grid,
//! - [`fmi2`]: the model behind the FMI 2.0 Co-Simulation wrapper (the binary is `fmu-stage-cdylib`).

pub mod controller;
pub mod fmi2;
pub mod model;
pub mod plant;
pub mod variables;

pub use design_point;
