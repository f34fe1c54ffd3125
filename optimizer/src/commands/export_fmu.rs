//! `optimizer export-fmu`: a design point as an FMI 2.0 Co-Simulation FMU.

// The arguments of `optimizer export-fmu`.
#[derive(clap::Args)]
pub struct ExportFmuArgs {
    /// The design point JSON.
    #[arg(required_unless_present = "modes", conflicts_with = "modes")]
    design: Option<std::path::PathBuf>,
    /// Or a modal model of an external FE tool (.toml, .frd, .vtu): placement and control design
    /// with its settings, then the FMU of that design point.
    #[arg(long)]
    modes: Option<std::path::PathBuf>,
    /// The FMU to write (must end in .fmu).
    #[arg(short, long)]
    output: std::path::PathBuf,
}

/// Runs `optimizer export-fmu`.
pub fn run(args: ExportFmuArgs) -> anyhow::Result<()> {
    match (&args.design, &args.modes) {
        (Some(design), _) => optimizer::export_fmu(design, &args.output),
        (None, Some(modes)) => {
            let model = optimizer::imported::load(modes)?;
            let placement = optimizer::imported::place_imported(&model, &model.placement)?;
            let request = optimizer::imported::control_request(&model, &placement, None);
            let outcome = optimizer::run_control(&request)?;
            optimizer::write_fmu(&outcome.point, &args.output)
        }
        (None, None) => anyhow::bail!("export-fmu needs a design point or --modes"),
    }
}
