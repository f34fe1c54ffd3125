//! System-level co-simulation: the stage FMU next to motor-drive FMUs in an SSP 1.0 system.
//!
//! - [`fmi_host::ssp`]: `SystemStructure.ssd` as plain data (read and written),
//! - [`fmi_host::System`]: the fixed-step Jacobi / Gauss-Seidel master over the libloading importer,
//! - [`example`]: the ready stage + one-drive-per-actuator system of `optimizer cosim --example`,
//! - [`reference`](mod@reference): the monolithic linear reference the co-simulation converges to.

pub mod example;
pub mod reference;

use anyhow::{anyhow, bail, Result};
use design_point::DesignPoint;
use fmi_host::{CosimSettings, Scheme, System};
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
    if !path.exists() {
        bail!(
            "no design point at {} (write one with `optimizer control --spec ...` or pass --design)",
            path.display()
        );
    }
    crate::read_design_point(path)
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
    check_step(step_s, stop_time_s, system.default_step_s())?;
    let mut settings = CosimSettings::new(stop_time_s, step_s)
        .scheme(args.scheme)
        .initial_exchange(!args.no_initial_exchange);
    settings.order = args
        .order
        .as_ref()
        .map(|o| o.split(',').map(|s| s.trim().to_string()).collect());
    settings.record.clone_from(&args.record);
    settings.progress = true;
    let example = example::read_back(path, &system.structure)?;
    // The example's positions are not exchanged signals: record them for the reference check.
    let checked: Vec<String> = example
        .as_ref()
        .map(|(_, options)| {
            options
                .setpoints
                .iter()
                .map(|(channel, _)| format!("stage.position.{channel}"))
                .filter(|name| !settings.record.contains(name))
                .collect()
        })
        .unwrap_or_default();
    settings.record.extend(checked.iter().cloned());
    let mut result = system.simulate(&settings)?;
    if let Some((point, options)) = &example {
        let advice = system.default_step_s().unwrap_or(point.sample_time_s);
        for warning in reference_warnings(point, options, &result, step_s, advice)? {
            eprintln!("warning: {warning}");
        }
    }
    drop_columns(&mut result, &checked);
    crate::results::write_csv(&result, args.output.as_deref())?;
    if let Some(out) = &args.output {
        eprintln!(
            "wrote {} ({} signals x {} points, {:?}, step {step_s} s)",
            out.display(),
            result.names.len(),
            result.time_s.len(),
            args.scheme,
        );
    }
    Ok(())
}

/// Refuses a communication step the run cannot use and warns about one above the FMUs' own.
fn check_step(step_s: f64, stop_time_s: f64, default_step_s: Option<f64>) -> Result<()> {
    if !(step_s.is_finite() && step_s > 0.0) {
        bail!("--step {step_s}: the communication step must be a positive number of seconds");
    }
    if !(stop_time_s.is_finite() && stop_time_s > 0.0) {
        bail!("--stop-time {stop_time_s}: the stop time must be a positive number of seconds");
    }
    if step_s > stop_time_s {
        bail!(
            "--step {step_s} s is longer than the stop time {stop_time_s} s: the co-simulation \
             would exchange no signal before it ends (use a step of at most {stop_time_s} s)"
        );
    }
    if let Some(default) = default_step_s.filter(|d| step_s > d * (1.0 + 1e-9)) {
        eprintln!(
            "warning: --step {step_s} s is above the FMUs' default step {default} s (their \
             DefaultExperiment stepSize): the coupling delay may change the result; omit --step \
             to use the default"
        );
    }
    Ok(())
}

/// How far the co-simulated positions may stray from the monolithic reference, relative to the
/// reference's largest excursion, before the step is reported: the zero-order-hold coupling is
/// first order in the step (a few percent at the FMUs' default step, see tests/cosim_system.rs),
/// so a larger difference is a coupled loop that the step itself destabilizes or detunes.
pub const REFERENCE_TOLERANCE: f64 = 0.1;

/// Compares the example system's positions with the monolithic reference (plant, controllers
/// and drives integrated as one linear system, [`reference::monolithic_response`]); one warning
/// per channel that differs by more than [`REFERENCE_TOLERANCE`].
fn reference_warnings(
    point: &DesignPoint,
    options: &example::ExampleOptions,
    result: &fmi_host::SimulationResult,
    step_s: f64,
    advised_step_s: f64,
) -> Result<Vec<String>> {
    let stop_time_s = result.time_s.last().copied().unwrap_or(0.0);
    let drive = if options.ideal_drives {
        reference::DriveModel::Ideal
    } else {
        reference::DriveModel::Coil(options.drive)
    };
    let monolithic =
        reference::monolithic_response(point, &drive, &options.setpoints, stop_time_s, 20)?;
    let mut warnings = Vec::new();
    for (channel, _) in &options.setpoints {
        let expected = monolithic.column(&format!("position.{channel}"))?;
        let name = format!("stage.position.{channel}");
        let got = result.column(&name)?;
        let peak = expected.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let difference = result
            .time_s
            .iter()
            .zip(&got)
            .map(|(t, v)| (v - interpolate(&monolithic.time_s, &expected, *t)).abs())
            .fold(0.0_f64, f64::max);
        if peak > 0.0 && difference > REFERENCE_TOLERANCE * peak {
            let (end, end_expected) = (got[got.len() - 1], expected[expected.len() - 1]);
            warnings.push(format!(
                "with a communication step of {step_s} s the co-simulation ends at {name} = \
                 {end:.3e}, the monolithic reference (the same stage, controllers and drives as \
                 one system, no communication step) at {end_expected:.3e}: they differ by up to \
                 {:.0}% of the reference's peak {peak:.3e}. The step is too coarse for this loop: \
                 use --step {advised_step_s} (the FMUs' default) or smaller",
                100.0 * difference / peak,
            ));
        }
    }
    Ok(warnings)
}

/// `values` (at ascending `times`) linearly interpolated at `t`, held beyond the ends.
fn interpolate(times: &[f64], values: &[f64], t: f64) -> f64 {
    let k = times.partition_point(|&s| s <= t);
    match k {
        0 => values[0],
        k if k >= times.len() => values[times.len() - 1],
        k => {
            let (t0, t1) = (times[k - 1], times[k]);
            let w = (t - t0) / (t1 - t0);
            values[k - 1] + w * (values[k] - values[k - 1])
        }
    }
}

/// Removes the columns `names` (recorded only for a check) from `result`.
fn drop_columns(result: &mut fmi_host::SimulationResult, names: &[String]) {
    let keep: Vec<usize> = (0..result.names.len())
        .filter(|&i| !names.contains(&result.names[i]))
        .collect();
    result.names = keep.iter().map(|&i| result.names[i].clone()).collect();
    for row in &mut result.rows {
        *row = keep.iter().map(|&i| row[i]).collect();
    }
}
