//! `optimizer export-fmu`: a design point as an FMI 2.0 Co-Simulation FMU.

// The arguments of `optimizer export-fmu`.
#[derive(clap::Args)]
pub struct ExportFmuArgs {
    /// The design point JSON.
    design: std::path::PathBuf,
    /// The FMU to write (must end in .fmu).
    #[arg(short, long)]
    output: std::path::PathBuf,
}

/// Runs `optimizer export-fmu`.
pub fn run(args: ExportFmuArgs) -> anyhow::Result<()> {
    optimizer::export::export_fmu(&args.design, &args.output)
}
