//! The `optimizer` tool over the pipeline crates: the design chain and the case studies, the
//! sweep, every picture, the FMU export and the FMU validation. The command line itself is the
//! binary (`main.rs`, one module per command in `commands/`).
//!
//! The pipeline, one crate per layer, each importing only from the layers before it:
//! `stage-spec` (the spec) -> `stage-fe` (geometry -> mesh -> modes) -> `stage-codesign` (reduced
//! model -> placement -> control -> design point; geometry optimization) -> `fmu-stage` (the
//! design point's FMU model) -> this crate (FMU export, validation, study, sweep), with `fmi-host`
//! (FMU import, simulation, co-simulation) beside it.
//!
//! A design point to a validated FMU (the fixture design point of the tests):
//!
//! ```
//! let dir = std::env::temp_dir().join(format!("optimizer-doc-{}", std::process::id()));
//! std::fs::create_dir_all(&dir)?;
//! let design = concat!(env!("CARGO_MANIFEST_DIR"), "/../tests/fixtures/design-point.json");
//! let fmu = dir.join("stage.fmu");
//! let message = optimizer::export_fmu(std::path::Path::new(design), &fmu)?;
//! assert!(message.starts_with("wrote"), "{message}");
//! let report = optimizer::validate_fmu(&fmu, &optimizer::SteppingSettings::default());
//! assert!(report.passed(), "{}", report.to_text());
//! std::fs::remove_dir_all(&dir)?;
//! # Ok::<(), anyhow::Error>(())
//! ```

// The public surface, for the binary (`main.rs`, `commands/`) and the integration tests: the
// stages' entry points are re-exported here from private modules; `cosim`, `imported` and `sweep`
// stay namespaces, each the whole API of its command (`sweep::plan`, `sweep::store`,
// `cosim::example`, ...). Three command entry points are renamed so that they read at the root.
pub use chain::{
    design_chain, run_design_chain, AnalyzedStarts, ChainOptions, ChainOverrides, ChainRun,
    ChannelResult, DesignResult,
};
pub use control_step::{run_control, ControlOutcome, ControlRequest};
pub use export::{
    export_fmu, fmu_binary, fmu_entries, read_design_point, write_fmu,
    written_message as fmu_written_message,
};
pub use fmu_kind::FmuKind;
pub use geometry_file::write_geometry;
pub use pictures::{
    control::plot_loop_gains,
    mode_shapes::{plot_flexible_modes, rib_outline},
};
pub use place::{
    analyze_spec, load_spec, parse_design, parse_gammas, place_for_control, resolve_placement,
    run as run_place, ModesSource, PlaceOutcome, PlaceReport, PlaceRequest,
};
pub use results::{tidy_time, write_csv as write_simulation_csv};
pub use study::{run_study, summary as study_summary, StudyReport, StudyRequest};
pub use validation::{
    discrete_loop_check, stepping_check, validate_fmu, ClosedLoop, DiscreteLoopReport, FmuReport,
    SteppingSettings,
};

mod chain;
mod control_step;
pub mod cosim;
mod export;
mod fmu_kind;
mod geometry_file;
pub mod imported;
mod interrupt;
mod pictures;
mod place;
mod results;
mod study;
pub mod sweep;
mod validation;
