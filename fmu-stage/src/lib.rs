//! The stage design point and its FMI 2.0 Co-Simulation model.

pub mod controller;
pub mod design_point;
pub mod plant;
