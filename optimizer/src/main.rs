//! The `optimizer` command line: argument parsing and dispatch only; the work lives in the stage
//! modules of the library.

use clap::{Parser, Subcommand};
use std::process::ExitCode;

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

    // ---- placement ----
    /// Place actuators and sensors by modal gramians (paper eqs. 3-5), optionally with the
    /// certified convex bound (--general).
    Place(PlaceArgs),
    // ---- control ----

    // ---- FMU export / import / validation ----
}

// ---- placement ----
#[derive(clap::Args)]
struct PlaceArgs {
    /// Modal result to place on (SurfaceModes JSON).
    #[arg(long)]
    modes: std::path::PathBuf,
    /// Weight of the uncontrolled modes (default: the settings' gamma, 50).
    #[arg(long)]
    gamma: Option<f64>,
    /// General k-of-N search with the clarabel bound instead of the symmetric search.
    #[arg(long)]
    general: bool,
    /// Also place for each of these gammas (comma separated) and draw the sweep.
    #[arg(long)]
    sweep: Option<String>,
    /// Print exactly one JSON object on stdout.
    #[arg(long)]
    json: bool,
    /// Directory for placement.json and the picture.
    #[arg(long)]
    out: Option<std::path::PathBuf>,
}

impl PlaceArgs {
    fn into_request(self) -> anyhow::Result<optimizer::placement::command::PlaceRequest> {
        use optimizer::placement::command::{parse_gammas, PlaceRequest};
        Ok(PlaceRequest {
            modes: self.modes,
            settings: Default::default(),
            gamma: self.gamma,
            general: self.general,
            sweep: self
                .sweep
                .as_deref()
                .map(parse_gammas)
                .transpose()?
                .unwrap_or_default(),
            json: self.json,
            out: self.out,
        })
    }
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

        // ---- placement ----
        Command::Place(a) => optimizer::placement::command::run(&a.into_request()?),
        // ---- control ----

        // ---- FMU export / import / validation ----
    }
}
