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
    /// Studies that pick the proposed design from an omega_high sweep (case2): first (highest)
    /// omega_high, Hz (default: the proposed spec's sweep.from_hz).
    #[arg(long)]
    sweep_from: Option<f64>,
    /// Last (lowest) omega_high of the sweep, Hz (default: sweep.to_hz).
    #[arg(long)]
    sweep_to: Option<f64>,
    /// Decrement of omega_high, Hz (default: sweep.step_hz).
    #[arg(long)]
    sweep_step: Option<f64>,
    /// Re-rank this many of the best symmetric placement candidates by the bandwidth the control
    /// design reaches (default 200; 0: the gramian placement as it is).
    #[arg(long)]
    rerank: Option<usize>,
}

/// Runs `optimizer study`; prints the summary (or study.json with --json).
pub fn run(args: StudyArgs) -> anyhow::Result<()> {
    let request = optimizer::study::StudyRequest {
        source: args.case,
        out_dir: args.out,
        method: args.method,
        element_size_mm: args.element_size_mm,
        progress: !args.json,
        sweep_range: optimizer::sweep::plan::RangeOverride {
            from_hz: args.sweep_from,
            to_hz: args.sweep_to,
            step_hz: args.sweep_step,
        },
        rerank_candidates: args.rerank,
    };
    let report = optimizer::study::run_study(&request)?;
    print!("{}", optimizer::study::summary(&report, args.json)?);
    Ok(())
}
