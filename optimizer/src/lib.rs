//! Structure-and-control co-design of lightweight precision motion stages.
//!
//! Data flows one way, one module per stage:
//! spec -> geometry -> mesh -> modes -> reduced model -> placement -> control -> design point -> FMU
//! -> validation.

pub mod modes;
