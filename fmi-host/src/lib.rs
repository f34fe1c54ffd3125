//! The FMI 2.0 Co-Simulation host: everything the tool needs to run FMUs, its own and others'.
//!
//! - `archive`: the FMU zip (entries, atomic writing, unpacking into a temporary directory),
//! - `binary`: loading a binary (with `host_runtime`: the Python runtime pythonfmu binaries
//!   expect from their host) and calling its 34 functions under the FMI 2.0 status rules
//!   (the C ABI is `fmi2-abi`'s; the variadic logger is the C shim `csrc/logger_shim.c`),
//! - `import`: an opened FMU (modelDescription.xml + binary + resources),
//! - `simulate`: fixed-step simulation with input tables,
//! - [`ssp`], `master`: SSP 1.0 system structures and the co-simulation master over them.

// The public surface: everything the tool's other crates use, from one list; the modules
// themselves are private (`ssp` stays a namespace: the SSP 1.0 data model's own names).
pub use archive::{
    binary_entry, file_uri, write_zip_atomically, Archive, TempDir, DESIGN_ENTRY, MAX_ENTRIES,
    MAX_ENTRY_READ_BYTES, MAX_EXTRACTED_BYTES, MODEL_DESCRIPTION, PLATFORM,
};
pub use binary::{
    Binary, CallError, FmuState, Instance, InstanceSpec, LoadError, LogRecord, Status,
    FMI2_CS_FUNCTIONS,
};
pub use error::{Error, Result};
pub use host_runtime::loaded_python_runtime;
pub use import::{read_model_description, warnings_text, Fmu};
pub use master::{CosimSettings, Scheme, System};
pub use simulate::{
    communication_points, setpoint_step, simulate, InputTable, SimulationResult,
    SimulationSettings, MAX_COMMUNICATION_STEPS, MAX_SIMULATED_TICKS,
};
pub use ssp::SystemStructure;

mod archive;
mod binary;
mod error;
mod host_runtime;
mod import;
mod master;
mod simulate;
pub mod ssp;
