//! `optimizer study`: a case study end to end.

use stage_codesign::optimize::Method;

// The arguments of `optimizer study`.
#[derive(clap::Args)]
pub struct StudyArgs {
    /// case1, case2, or a study TOML file naming two specs (e.g. optimizer/specs/case1-study.toml).
    case: String,
    /// Output directory (default: out/<case>).
    #[arg(long)]
    out: Option<std::path::PathBuf>,
    /// slp or cobyla; overrides both specs' optimization.method.
    #[arg(long)]
    method: Option<Method>,
    /// Mesh element size in mm for both designs (a quicker, coarser study; default: the specs').
    #[arg(long, allow_hyphen_values = true)]
    element_size_mm: Option<f64>,
    /// Print study.json on stdout instead of the summary.
    #[arg(long)]
    json: bool,
}

/// Runs `optimizer study`; prints the summary (or study.json with --json).
pub fn run(args: StudyArgs) -> anyhow::Result<()> {
    let request = optimizer::study::StudyRequest {
        source: args.case,
        out_dir: args.out,
        method: args.method,
        element_size_mm: args.element_size_mm,
        progress: !args.json,
    };
    let report = optimizer::study::run_study(&request)?;
    print!("{}", optimizer::study::summary(&report, args.json)?);
    Ok(())
}
