//! Structure-and-control co-design of lightweight precision motion stages.
//!
//! Data flows one way, one module per stage:
//! spec -> geometry -> mesh -> modes -> reduced model -> placement -> control -> design point -> FMU
//! -> validation.

pub mod assembly;
pub mod conic;
pub mod control;
pub mod cosim;
pub mod design;
pub mod eigen;
pub mod files;
pub mod fmu;
pub mod geometry;
pub mod memory;
pub mod mesh;
pub mod modes;
pub mod optimize;
pub mod placement;
pub mod plot;
pub mod reduced;
pub mod shell;
pub mod spec;
pub mod study;
pub mod sweep;
pub mod validation;
pub mod vtk;
