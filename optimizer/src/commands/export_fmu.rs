//! `optimizer export-fmu`: a design point as an FMI 2.0 Co-Simulation FMU.

// The arguments of `optimizer export-fmu`: a design point or --modes (the group makes clap name
// both when neither is given).
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["design", "modes"])))]
pub struct ExportFmuArgs {
    /// The design point JSON (design-point.json, written by `optimizer control`).
    design: Option<std::path::PathBuf>,
    /// Or a modal model of an external FE tool (.toml, .frd, .vtu): placement and control design
    /// with its settings, then the FMU of that design point.
    #[arg(long)]
    modes: Option<std::path::PathBuf>,
    /// The FMU to write (must end in .fmu).
    #[arg(short, long)]
    output: std::path::PathBuf,
}

/// Runs `optimizer export-fmu`; prints what it wrote.
pub fn run(args: ExportFmuArgs) -> anyhow::Result<()> {
    let message = match (&args.design, &args.modes) {
        (Some(design), _) => optimizer::export_fmu(design, &args.output)?,
        (None, Some(modes)) => {
            let model = optimizer::imported::load(modes)?;
            let placement = optimizer::imported::place_imported(&model, &model.placement)?;
            let request = optimizer::imported::control_request(&model, &placement, None);
            let outcome = optimizer::run_control(&request)?;
            optimizer::write_fmu(&outcome.point, &args.output)?;
            optimizer::fmu_written_message(&outcome.point, &args.output)
        }
        (None, None) => anyhow::bail!("export-fmu needs a design point or --modes"),
    };
    println!("{message}");
    Ok(())
}
