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

    // ---- control ----

    // ---- FMU export / import / validation ----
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

        // ---- control ----

        // ---- FMU export / import / validation ----
    }
}
