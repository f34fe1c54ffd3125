//! The FMI 2.0 Co-Simulation host: everything the tool needs to run FMUs, its own and others'.
//!
//! - `archive`: the FMU zip (entries, atomic writing, unpacking into a temporary directory),
//! - `binary`: loading a binary (with `host_runtime`: the Python runtime pythonfmu binaries
//!   expect from their host) and calling its 34 functions under the FMI 2.0 status rules
//!   (the C ABI is `fmi2-abi`'s; the variadic logger is the C shim `csrc/logger_shim.c`),
//! - `import`: an opened FMU (modelDescription.xml + binary + resources),
//! - `simulate`: fixed-step simulation with input tables,
//! - [`ssp`], `master`: SSP 1.0 system structures and the co-simulation master over them.
//!
//! Its place in the pipeline: beside the design chain, at its end. The chain writes a design
//! point and `optimizer export-fmu` makes it an FMU (with `fmu-stage`'s binary); this crate opens
//! that FMU (or any FMI 2.0 Co-Simulation FMU) for `optimizer simulate`, `validate-fmu` and
//! `cosim`. It depends on no crate of the design side: only the FMI ABI (`fmi2-abi`), the model
//! description and the design point's JSON contract.
//!
//! The main entry points are [`Fmu::open`] and [`simulate`]: a 1 um z setpoint step on a stage
//! FMU (not run here: the FMU's binary is built by `fmu-stage-cdylib`, another crate, e.g.
//! `optimizer export-fmu tests/fixtures/design-point.json -o stage.fmu`):
//!
//! ```no_run
//! let fmu = fmi_host::Fmu::open(std::path::Path::new("stage.fmu"))?;
//! let step = fmi_host::setpoint_step(&fmu, "z", 1e-6, 1e-3, 100)?; // 0.1 s in 1 ms steps
//! let z_m = step.column("position.z")?;
//! assert!((z_m[100] - 1e-6).abs() < 2e-8); // settled on the setpoint
//! # Ok::<(), fmi_host::Error>(())
//! ```
//!
//! What runs without a binary: the input table and communication grid a simulation steps
//! through, and an archive's refusal by name:
//!
//! ```
//! use fmi_host::{communication_points, write_zip_atomically, Fmu, InputTable, TempDir};
//! // Inputs are piecewise constant; two rows at one time are a step at that time.
//! let table = InputTable::parse_csv("time,setpoint.z\n0,0\n0.5,0\n0.5,1e-6\n")?;
//! assert_eq!(table.values_at(0.49), &[0.0]);
//! assert_eq!(table.values_at(0.5), &[1e-6]);
//! // Points k h (no drift), the last interval shortened to end on the stop time.
//! assert_eq!(communication_points(0.25, 0.1)?, vec![0.0, 0.1, 0.2, 0.25]);
//! let dir = TempDir::new("fmi-host-doc")?;
//! let path = dir.path().join("empty.fmu");
//! write_zip_atomically(&path, &[("resources/notes.txt".to_string(), b"no model".to_vec())])?;
//! let error = format!("{:#}", Fmu::open(&path).err().unwrap()); // {:#}: with its causes
//! assert!(error.contains("has no modelDescription.xml"), "{error}");
//! # Ok::<(), fmi_host::Error>(())
//! ```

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
