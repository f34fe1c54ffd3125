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

// The public surface; the stage modules are private, except `control` and `placement`, the two
// namespaces the tool uses with many items (each a facade over its own private sections).
pub use control::{design_controllers, ControlDesign, ControlReport, ControlSettings};
pub use coupling::{flexible_coupling, mode_class, model_classes, ChannelCouplings, LimitingMode};
pub use design::{design_point, write_control_outputs};
pub use optimize::{
    coarse_mesh, eigenvalue_sensitivities_with, optimize_geometry, optimize_geometry_from,
    AnalyzedStart, CoarsePhase, EvaluatedDesign, Method, OptimizationResult, OptimizationSpec,
    OptimizeError, OptimizeSettings, Violation,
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
#[doc(hidden)]
pub mod fixtures;
mod optimize;
pub mod placement;
mod reduced;
mod shapes;
