//! `optimizer simulate`: steps an FMU and writes every output as CSV.

use anyhow::{anyhow, Context, Result};
use fmi_host::{simulate, InputTable, SimulationSettings};
use fmi_host::{warnings_text, Fmu};
use std::path::PathBuf;

// The arguments of `optimizer simulate`.
#[derive(clap::Args)]
pub struct SimulateArgs {
    /// The FMU to run (FMI 2.0 Co-Simulation, e.g. from `optimizer export-fmu`).
    fmu: std::path::PathBuf,
    /// Stop time, seconds (the simulation starts at 0).
    #[arg(long, allow_hyphen_values = true)]
    stop_time: f64,
    /// Communication step, seconds.
    #[arg(long, allow_hyphen_values = true)]
    step: f64,
    /// Input table: header `time,<input names>`, piecewise constant; a repeated time is a step.
    #[arg(long)]
    input: Option<std::path::PathBuf>,
    /// Output CSV (`time,<every output name>`); standard output if absent.
    #[arg(long)]
    output: Option<std::path::PathBuf>,
    /// A parameter, `name=value` (e.g. internal_actuation=false); repeatable.
    #[arg(long = "param", value_name = "NAME=VALUE")]
    params: Vec<String>,
    /// Refuse an FMU whose model description has conformance warnings (by default they are
    /// printed and the FMU runs).
    #[arg(long)]
    strict: bool,
}

/// Runs `optimizer simulate`.
pub fn run(a: SimulateArgs) -> Result<()> {
    run_cli(&CliArgs {
        fmu: a.fmu,
        stop_time_s: a.stop_time,
        step_s: a.step,
        input: a.input,
        output: a.output,
        params: a.params,
        strict: a.strict,
    })
}

/// Arguments of `optimizer simulate`.
#[derive(Debug, Clone)]
pub struct CliArgs {
    pub fmu: PathBuf,
    pub stop_time_s: f64,
    pub step_s: f64,
    pub input: Option<PathBuf>,
    pub output: Option<PathBuf>,
    /// `name=value` strings.
    pub params: Vec<String>,
    /// Conformance warnings are errors.
    pub strict: bool,
}

/// `optimizer simulate`: runs the FMU and writes the output CSV (to stdout without `--output`).
pub fn run_cli(args: &CliArgs) -> Result<()> {
    if !(args.step_s.is_finite() && args.step_s > 0.0) {
        anyhow::bail!(
            "--step {}: the communication step must be a positive number of seconds",
            args.step_s
        );
    }
    if !(args.stop_time_s.is_finite() && args.stop_time_s > 0.0) {
        anyhow::bail!(
            "--stop-time {}: the stop time must be a positive number of seconds",
            args.stop_time_s
        );
    }
    let parameters = args
        .params
        .iter()
        .map(|p| {
            p.split_once('=')
                .map(|(n, v)| (n.trim().to_string(), v.trim().to_string()))
                .ok_or_else(|| anyhow!("--param {p:?}: expected NAME=VALUE"))
        })
        .collect::<Result<Vec<_>>>()?;
    let input = match &args.input {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading input CSV {}", path.display()))?;
            Some(InputTable::parse_csv(&text).with_context(|| format!("{}", path.display()))?)
        }
        None => None,
    };
    let fmu = Fmu::open_checked(&args.fmu, args.strict)?;
    if let Some(text) = warnings_text(&args.fmu.display().to_string(), fmu.warnings()) {
        eprint!("{text}");
    }
    let settings = SimulationSettings {
        stop_time_s: args.stop_time_s,
        step_s: args.step_s,
        parameters,
    };
    let result = simulate(&fmu, &settings, input.as_ref())?;
    optimizer::write_simulation_csv(&result, args.output.as_deref())
}
