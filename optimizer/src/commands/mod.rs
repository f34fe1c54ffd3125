//! One module per command: its clap arguments and its run function (as cargo keeps
//! `src/bin/cargo/commands/*` over its library).

pub mod control;
pub mod cosim;
pub mod export_fmu;
pub mod modes;
pub mod optimize;
pub mod place;
pub mod simulate;
pub mod study;
pub mod sweep;
pub mod validate_fmu;
