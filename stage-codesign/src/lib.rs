//! Structure-and-control co-design on top of the FE modes (`stage-fe`): the stages between the
//! modal analysis and the FMU.
//!
//! - `reduced`: the reduced modal model of the placed actuators and sensors (B, C, decoupling),
//! - [`placement`]: actuator/sensor placement by modal gramians, with the certified convex bound
//!   (`conic`: the one place clarabel runs),
//! - [`control`]: channel controller tuning, loop analysis, closed-loop poles, sampled-data
//!   evaluation and the robust bandwidth search,
//! - `coupling`: how the uncontrolled modes enter the channels, and a mode's symmetry class,
//! - `design`: the design point (the FMU's input) of a reduced model and its controllers,
//! - `optimize`: geometry optimization (paper eq. 2) by SLP or COBYLA.
//!
//! A channel controller tuned for a 1 kg rigid body at 100 Hz, against the reference numbers of
//! the design notes (section 7):
//!
//! ```
//! use stage_codesign::control::{analyze_channel, tune_channel, ControlSettings};
//! use stage_codesign::ModalPlant;
//! let plant = ModalPlant {
//!     omega_rad_s: vec![0.0], // one rigid mode: 1 / (m s^2)
//!     zeta: vec![0.0],
//!     input: nalgebra::DMatrix::from_element(1, 1, 1.0),
//!     output: nalgebra::DMatrix::from_element(1, 1, 1.0),
//! };
//! let settings = ControlSettings::default();
//! let w_bw = 2.0 * std::f64::consts::PI * 100.0;
//! let ctrl = tune_channel(&plant, w_bw, &settings)?;
//! assert!((ctrl.kp / (w_bw * w_bw) / 0.2868 - 1.0).abs() < 1e-3); // K_p = 0.2868 m w_bw^2
//! let channel = analyze_channel(&plant, &ctrl, &settings)?;
//! assert!(channel.stable && (channel.margins.max_sensitivity - 1.631).abs() < 1e-3);
//! # Ok::<(), anyhow::Error>(())
//! ```

// The public surface; the stage modules are private, except `control` and `placement`, the two
// namespaces the tool uses with many items (each a facade over its own private sections).
pub use control::{design_controllers, ControlDesign, ControlReport, ControlSettings};
pub use coupling::{flexible_coupling, mode_class, model_classes, ChannelCouplings, LimitingMode};
pub use design::{design_point, write_control_outputs};
pub use optimize::{
    coarse_mesh, describe_design, eigenvalue_sensitivities_with, optimize_geometry,
    optimize_geometry_from, AnalyzedStart, CoarsePhase, EvaluatedDesign, Method,
    OptimizationResult, OptimizationSpec, OptimizeError, OptimizeSettings, Violation,
};
pub use placement::{place, Placement};
pub use reduced::{
    ChannelInfo, ModalPlant, ReducedModel, ReducedSettings, RetainedMode, StateSpace,
};
pub use shapes::ShapeMatrix;

mod conic;
pub mod control;
mod coupling;
mod design;
/// Synthetic modal data for tests, behind the `fixtures` feature (downstream crates enable it in
/// their dev-dependencies); not part of the API.
#[cfg(any(test, feature = "fixtures"))]
#[doc(hidden)]
pub mod fixtures;
mod optimize;
pub mod placement;
mod reduced;
mod shapes;
