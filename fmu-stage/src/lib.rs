//! The stage design point's FMI 2.0 Co-Simulation model.
//!
//! The design point (the JSON contract between optimizer and FMU), its plant discretization and
//! its controllers are the `design-point` crate's; this crate is the FMI side:
//! - [`variables`]: the FMU's variables (names, value references) and its modelDescription,
//! - `model` ([`Model`]): the closed-loop simulation on the controller's sample grid,
//! - `fmi2`: the model behind the FMI 2.0 Co-Simulation wrapper (the binary is `fmu-stage-cdylib`).
//!
//! A 1 um z setpoint step on the tests' fixture design point, stepped as an FMU master would:
//!
//! ```
//! let json = std::fs::read_to_string(concat!(
//!     env!("CARGO_MANIFEST_DIR"),
//!     "/../tests/fixtures/design-point.json"
//! ))?;
//! let point = design_point::DesignPoint::from_json(&json)?;
//! let mut model = fmu_stage::Model::new(&point);
//! let setpoint = model.variables().real_vr("setpoint.z").unwrap();
//! let position = model.variables().real_vr("position.z").unwrap();
//! model.set_real(setpoint, 1e-6)?;
//! for k in 1..=100 {
//!     model.do_step(k as f64 * 1e-3)?; // 0.1 s in 1 ms communication steps
//! }
//! let z_m = model.get_real(position)?;
//! assert!((z_m - 1e-6).abs() < 2e-8, "z = {z_m} m"); // settled on the setpoint
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

// The public surface. `variables` stays a namespace (`variables::guid`,
// `variables::model_description`, ...). The model is used by its type; the FMI glue is internal.
pub use model::{Model, State, GRID_SNAP, MAX_TICKS_PER_STEP};

mod fmi2;
mod model;
pub mod variables;
