//! The `optimizer` command line: argument parsing and dispatch; one module per command in
//! [`commands`], the work in the library and the pipeline crates.

mod commands;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[global_allocator]
static ALLOCATOR: stage_fe::HugePageAllocator = stage_fe::HugePageAllocator;

/// Structure-and-control co-design of lightweight precision motion stages.
#[derive(Parser)]
#[command(name = "optimizer", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    // ---- modal analysis ----
    /// Free-free modes of a stage design (hexahedral solid FE model): mass, frequencies, mode shapes.
    Modes(commands::modes::ModesArgs),
    // ---- placement ----
    /// Place actuators and sensors by modal gramians (paper eqs. 3-5), optionally with the
    /// certified convex bound (--general).
    Place(commands::place::PlaceArgs),
    // ---- control ----
    /// Placement (the spec's gamma) and control design at one geometry: writes
    /// DIR/design-point.json, DIR/control.json and DIR/loop-gains.png.
    Control(commands::control::ControlArgs),
    /// Geometry optimization (paper eq. 2): minimum mass under the spec's frequency bounds.
    Optimize(commands::optimize::OptimizeArgs),

    // ---- case studies ----
    /// A case study end to end for a baseline and a proposed design (the paper's case1, case2,
    /// or any study TOML, e.g. optimizer/specs/long-stage-study.toml): geometry optimization ->
    /// placement -> control -> design point -> FMU -> validation; writes study.json, report.md,
    /// pictures, each design's solid and both FMUs to --out.
    Study(commands::study::StudyArgs),

    // ---- FMU export / import / validation ----
    /// Package a design point (JSON) as an FMI 2.0 Co-Simulation FMU.
    ExportFmu(commands::export_fmu::ExportFmuArgs),
    /// Simulate an FMU with fixed communication steps; prints every output as CSV.
    Simulate(commands::simulate::SimulateArgs),
    /// Check an FMU: archive, modelDescription, GUID, binary, and setpoint steps against the
    /// continuous-time closed loop. Exits non-zero on failure.
    ///
    /// Every FMI 2.0 Co-Simulation FMU gets the general checks: the archive's entries, the model
    /// description (parsed, the FMI 2.0 rules; errors and conformance warnings both fail) and the
    /// linux64 binary (loads, exports all 34 functions). A stage FMU (written by `export-fmu`,
    /// with resources/design.json) then gets its design point and GUID checked, the discrete
    /// closed loop rebuilt from its design point (stable, peak sigma_max(S) at most
    /// --mimo-max-sensitivity) and a setpoint step per rigid channel compared with the
    /// continuous-time closed loop; any other FMU a short run. Prints one line per check, or the
    /// report as JSON (--json).
    ValidateFmu(commands::validate_fmu::ValidateFmuArgs),
    // ---- sweep ----
    /// The omega_high sweep: the whole design chain per point, warm-started, resumable
    /// (DIR/sweep.jsonl, DIR/sweep.csv, pictures).
    Sweep(commands::sweep::SweepArgs),
    /// Combine sweep directories (e.g. Slurm array tasks) into one.
    Merge(commands::sweep::MergeArgs),
    // ---- co-simulation ----
    /// Co-simulate an SSP 1.0 system of FMUs (fixed step, Jacobi or Gauss-Seidel): CSV of every
    /// connected signal. With --example DIR: write a stage + one-drive-per-actuator system.
    Cosim(commands::cosim::CosimArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(command: Command) -> anyhow::Result<()> {
    match command {
        // ---- modal analysis ----
        Command::Modes(args) => commands::modes::run(args),
        // ---- placement ----
        Command::Place(args) => commands::place::run(args),
        // ---- control ----
        Command::Control(args) => commands::control::run(args),
        Command::Optimize(args) => commands::optimize::run(args),
        // ---- case studies ----
        Command::Study(args) => commands::study::run(args),
        // ---- FMU export / import / validation ----
        Command::ExportFmu(args) => commands::export_fmu::run(args),
        Command::Simulate(args) => commands::simulate::run(args),
        Command::ValidateFmu(args) => commands::validate_fmu::run(args),
        // ---- sweep ----
        Command::Sweep(args) => commands::sweep::run(args),
        Command::Merge(args) => commands::sweep::merge(args),
        // ---- co-simulation ----
        Command::Cosim(args) => commands::cosim::run(args),
    }
}
