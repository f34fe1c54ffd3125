//! Structure-and-control co-design on top of the FE modes (`stage-fe`): the stages between the
//! modal analysis and the FMU.
//!
//! - [`reduced`]: the reduced modal model of the placed actuators and sensors (B, C, decoupling),
//! - [`placement`]: actuator/sensor placement by modal gramians, with the certified convex bound
//!   ([`conic`]: the one place clarabel runs),
//! - [`control`]: channel controller tuning, loop analysis, closed-loop poles, sampled-data
//!   evaluation and the robust bandwidth search,
//! - [`coupling`]: how the uncontrolled modes enter the channels, and a mode's symmetry class,
//! - [`design`]: the design point (the FMU's input) of a reduced model and its controllers,
//! - [`optimize`]: geometry optimization (paper eq. 2) by SLP or COBYLA.

pub mod conic;
pub mod control;
pub mod coupling;
pub mod design;
#[doc(hidden)]
pub mod fixtures;
pub mod optimize;
pub mod placement;
pub mod reduced;
pub mod shapes;

pub use control::{design_controllers, ControlDesign, ControlReport, ControlSettings};
pub use design::{design_point, write_control_outputs};
pub use optimize::{optimize_geometry, OptimizationResult, OptimizeSettings};
pub use placement::{place, Placement};
pub use reduced::{ModalPlant, ReducedModel, ReducedSettings};
pub use shapes::ShapeMatrix;
