//! The stage design point and its FMI 2.0 Co-Simulation model.
//!
//! - [`design_point`]: the JSON contract between optimizer and FMU (the `design-point` crate),
//! - [`plant`]: exact ZOH discretization of the modal blocks,
//! - [`controller`]: the channel controllers' realization and Tustin discretization,
//! - [`variables`]: the FMU's variables (names, value references) and its modelDescription,
//! - `model` ([`Model`]): the closed-loop simulation on the controller's sample grid,
//! - `fmi2`: the model behind the FMI 2.0 Co-Simulation wrapper (the binary is `fmu-stage-cdylib`).

// The public surface. `controller`, `plant` and `variables` stay namespaces: the co-design side
// evaluates its loops with exactly this code (`controller::tustin`, `plant::discretize_mode`,
// `variables::guid`, ...). The model is used by its type; the FMI glue is internal.
pub use design_point;
pub use model::{Model, State, GRID_SNAP, MAX_TICKS_PER_STEP};

pub mod controller;
mod fmi2;
mod model;
pub mod plant;
pub mod variables;
