//! The FMI 2.0 Co-Simulation host: everything the tool needs to run FMUs, its own and others'.
//!
//! - [`archive`]: the FMU zip (entries, atomic writing, unpacking into a temporary directory),
//! - [`binary`]: loading a binary and calling its 34 functions under the FMI 2.0 status rules
//!   (the C ABI is `fmi2-abi`'s; the variadic logger is the C shim `csrc/logger_shim.c`),
//! - [`import`]: an opened FMU (modelDescription.xml + binary + resources),
//! - [`simulate`]: fixed-step simulation with input tables,
//! - [`ssp`], [`master`]: SSP 1.0 system structures and the co-simulation master over them.

mod error;

pub mod archive;
pub mod binary;
pub mod import;
pub mod master;
pub mod simulate;
pub mod ssp;

pub use archive::{Archive, TempDir};
pub use binary::{Binary, CallError, Instance, InstanceSpec, LoadError, LogRecord, Status};
pub use error::{Error, Result};
pub use import::Fmu;
pub use master::{CosimSettings, Scheme, System};
pub use simulate::{simulate, InputTable, SimulationResult, SimulationSettings};
pub use ssp::SystemStructure;
