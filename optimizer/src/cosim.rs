//! System-level co-simulation: the stage FMU next to motor-drive FMUs in an SSP 1.0 system.
//!
//! - [`fmi_host::ssp`]: `SystemStructure.ssd` as plain data (read and written),
//! - [`fmi_host::System`]: the fixed-step Jacobi / Gauss-Seidel master over the libloading importer,
//! - [`example`]: the ready stage + one-drive-per-actuator system of `optimizer cosim --example`,
//! - [`reference`](mod@reference): the monolithic linear reference the co-simulation converges to.

pub mod example;
pub mod reference;

use anyhow::{anyhow, bail, Context, Result};
use design_point::DesignPoint;
use fmi_host::{CosimSettings, Scheme, System};
use stage_files::write_atomically;
use std::path::PathBuf;

/// Arguments of `optimizer cosim`.
#[derive(Debug, Clone)]
pub struct CliArgs {
    /// The `.ssp` to run (absent with `example`).
    pub system: Option<PathBuf>,
    /// Write the example system into this directory instead of running one.
    pub example: Option<PathBuf>,
    /// Design point of the example.
    pub design: PathBuf,
    /// Unity drives in the example.
    pub ideal_drives: bool,
    /// Current-loop bandwidth of the example's drives (Hz).
    pub bandwidth_hz: Option<f64>,
    /// Stop time (s); default: the SSD's DefaultExperiment stopTime.
    pub stop_time_s: Option<f64>,
    /// Communication step (s); default: the smallest FMU default step.
    pub step_s: Option<f64>,
    pub scheme: Scheme,
    pub no_initial_exchange: bool,
    /// Comma-separated Gauss-Seidel order.
    pub order: Option<String>,
    /// Further outputs to record, `<component>.<variable>`.
    pub record: Vec<String>,
    /// Results CSV; standard output if absent.
    pub output: Option<PathBuf>,
    /// Conformance warnings of the FMUs are errors.
    pub strict: bool,
}

fn read_design(path: &std::path::Path) -> Result<DesignPoint> {
    let text = std::fs::read_to_string(path).with_context(|| {
        format!(
            "reading design point {} (write one with `optimizer control --spec ...` or pass --design)",
            path.display()
        )
    })?;
    DesignPoint::from_json(&text).with_context(|| format!("{}", path.display()))
}

/// `optimizer cosim`: writes the example system, or runs an `.ssp` and writes the results CSV.
pub fn run_cli(args: &CliArgs) -> Result<()> {
    if let Some(dir) = &args.example {
        let point = read_design(&args.design)?;
        let mut options = example::ExampleOptions {
            ideal_drives: args.ideal_drives,
            ..Default::default()
        };
        if let Some(hz) = args.bandwidth_hz {
            options.drive.bandwidth_hz = hz;
        }
        let path = example::write_example(dir, &point, &options)?;
        println!(
            "wrote {} (stage {:?} + {} drives); run it with `optimizer cosim {}`",
            path.display(),
            point.name,
            point.n_actuators(),
            path.display()
        );
        return Ok(());
    }
    let path = args
        .system
        .as_ref()
        .ok_or_else(|| anyhow!("cosim needs an SSP file (or --example DIR)"))?;
    let system = System::open_checked(path, args.strict)?;
    for (source, components, warnings) in system.warnings() {
        let label = format!("{source} (component {})", components.join(", "));
        if let Some(text) = fmi_host::warnings_text(&label, warnings) {
            eprint!("{text}");
        }
    }
    let stop_time_s = args
        .stop_time_s
        .or(system.structure.stop_time_s)
        .ok_or_else(|| {
            anyhow!(
                "{} has no DefaultExperiment stopTime: pass --stop-time",
                path.display()
            )
        })?;
    let step_s = args
        .step_s
        .or_else(|| system.default_step_s())
        .ok_or_else(|| {
            anyhow!(
                "no FMU of {} has a default step size: pass --step",
                path.display()
            )
        })?;
    if system.structure.start_time_s.is_some_and(|t| t != 0.0) {
        bail!("the co-simulation starts at t = 0 (DefaultExperiment startTime must be 0)");
    }
    let mut settings = CosimSettings::new(stop_time_s, step_s)
        .scheme(args.scheme)
        .initial_exchange(!args.no_initial_exchange);
    settings.order = args
        .order
        .as_ref()
        .map(|o| o.split(',').map(|s| s.trim().to_string()).collect());
    settings.record.clone_from(&args.record);
    settings.progress = true;
    let result = system.simulate(&settings)?;
    let csv = result.to_csv();
    match &args.output {
        Some(out) => {
            write_atomically(out, csv.as_bytes())?;
            eprintln!(
                "{} signals x {} points ({:?}, step {step_s} s) -> {}",
                result.names.len(),
                result.time_s.len(),
                args.scheme,
                out.display()
            );
            Ok(())
        }
        None => {
            use std::io::Write;
            std::io::stdout()
                .lock()
                .write_all(csv.as_bytes())
                .context("writing the CSV to standard output")
        }
    }
}
