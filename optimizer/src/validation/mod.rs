//! Validation of a design point and its FMU: the discrete closed loop the FMU implements
//! ([`discrete`]: poles with a damping margin, sampled MIMO peak sensitivity), an independent
//! continuous-time closed-loop reference ([`reference`]), the stepping check of the FMU against
//! it ([`stepping`]) and `validate-fmu`'s checks of an FMU archive ([`checks`]).

pub mod checks;
pub mod discrete;
pub mod reference;
pub mod stepping;

pub use checks::{validate_fmu, FmuReport};
pub use discrete::{discrete_loop_check, DiscreteLoopReport};
pub use reference::ClosedLoop;
pub use stepping::{stepping_check, SteppingReport, SteppingSettings};
