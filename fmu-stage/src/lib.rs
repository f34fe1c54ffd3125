//! The stage design point's FMI 2.0 Co-Simulation model.
//!
//! The design point (the JSON contract between optimizer and FMU), its plant discretization and
//! its controllers are the `design-point` crate's; this crate is the FMI side:
//! - [`variables`]: the FMU's variables (names, value references) and its modelDescription,
//! - `model` ([`Model`]): the closed-loop simulation on the controller's sample grid,
//! - `fmi2`: the model behind the FMI 2.0 Co-Simulation wrapper (the binary is `fmu-stage-cdylib`).

// The public surface. `variables` stays a namespace (`variables::guid`,
// `variables::model_description`, ...). The model is used by its type; the FMI glue is internal.
pub use model::{Model, State, GRID_SNAP, MAX_TICKS_PER_STEP};

mod fmi2;
mod model;
pub mod variables;
