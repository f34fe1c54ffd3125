//! `optimizer validate-fmu`: archive, modelDescription, discrete closed loop and stepping checks
//! of an FMU.

use anyhow::{bail, Context};
use optimizer::{validate_fmu, SteppingSettings};

// The arguments of `optimizer validate-fmu`.
#[derive(clap::Args)]
pub struct ValidateFmuArgs {
    /// The FMU to check (.fmu): a stage FMU from `export-fmu`, or any FMI 2.0 Co-Simulation FMU.
    fmu: std::path::PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
    /// Bound on the peak sigma_max(S) of the FMU's discrete closed loop (the spec's
    /// `[control] mimo_max_sensitivity`).
    #[arg(long, default_value_t = stage_codesign::control::DEFAULT_MIMO_MAX_SENSITIVITY)]
    mimo_max_sensitivity: f64,
}

/// Runs `optimizer validate-fmu`: prints the report (text or JSON); an error when a check failed.
pub fn run(args: ValidateFmuArgs) -> anyhow::Result<()> {
    if !(args.mimo_max_sensitivity.is_finite() && args.mimo_max_sensitivity > 1.0) {
        bail!(
            "--mimo-max-sensitivity must be a number above 1, got {}",
            args.mimo_max_sensitivity
        );
    }
    let settings = SteppingSettings {
        mimo_max_sensitivity: args.mimo_max_sensitivity,
        ..SteppingSettings::default()
    };
    let report = validate_fmu(&args.fmu, &settings);
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).context("serializing the report")?
        );
    } else {
        print!("{}", report.to_text());
    }
    if report.passed() {
        Ok(())
    } else {
        bail!("{} failed validation", args.fmu.display())
    }
}
