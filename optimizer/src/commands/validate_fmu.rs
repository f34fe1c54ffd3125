//! `optimizer validate-fmu`: archive, modelDescription and stepping checks of an FMU.

// The arguments of `optimizer validate-fmu`.
#[derive(clap::Args)]
pub struct ValidateFmuArgs {
    fmu: std::path::PathBuf,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

/// Runs `optimizer validate-fmu`.
pub fn run(args: ValidateFmuArgs) -> anyhow::Result<()> {
    optimizer::run_validate_fmu(&args.fmu, args.json)
}
