//! The `optimizer` command line.

use clap::Parser;

/// Structure-and-control co-design of lightweight precision motion stages.
#[derive(Parser)]
#[command(name = "optimizer", version, about)]
struct Cli {}

fn main() {
    let _cli = Cli::parse();
}
