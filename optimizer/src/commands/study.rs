//! `optimizer study`: a case study end to end.

use stage_codesign::Method;

// The arguments of `optimizer study`.
#[derive(clap::Args)]
pub struct StudyArgs {
    /// case1, case2, or a study TOML file naming two specs (e.g. optimizer/specs/case1-study.toml).
    // Not required by clap: without a source, `run` names every way to give one (clap's message
    // would name the two arguments only, not what CASE may be).
    #[arg(conflicts_with = "modes")]
    case: Option<String>,
    /// Or the chain without geometry optimization on a modal model of an external FE tool (.toml,
    /// .frd, .vtu): placement -> control -> design point -> FMU -> validation (default out/<name>).
    #[arg(long, conflicts_with_all = ["method", "element_size_mm"])]
    modes: Option<std::path::PathBuf>,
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
    #[arg(long, allow_hyphen_values = true)]
    sweep_from: Option<f64>,
    /// Last (lowest) omega_high of the sweep, Hz (default: sweep.to_hz).
    #[arg(long, allow_hyphen_values = true)]
    sweep_to: Option<f64>,
    /// Decrement of omega_high, Hz (default: sweep.step_hz).
    #[arg(long, allow_hyphen_values = true)]
    sweep_step: Option<f64>,
    /// Re-rank this many of the best symmetric placement candidates by the bandwidth the control
    /// design reaches (default 200; 0: the gramian placement as it is).
    #[arg(long)]
    rerank: Option<usize>,
}

/// What `optimizer study` says when it is given no source: every way to give one.
const NO_SOURCE: &str = "study needs a source: case1 or case2 (the paper's case studies), a study \
     TOML file naming two specs (e.g. optimizer/specs/case1-study.toml), or --modes FILE (a modal \
     model of an external FE tool: .toml, .frd or .vtu)";

/// Runs `optimizer study`; prints the summary (or study.json with --json).
pub fn run(args: StudyArgs) -> anyhow::Result<()> {
    if let Some(modes) = &args.modes {
        let model = optimizer::imported::load(modes)?;
        let out = args
            .out
            .clone()
            .unwrap_or_else(|| std::path::Path::new("out").join(&model.name));
        let study = optimizer::imported::run_study(&model, &out, !args.json)?;
        if args.json {
            println!("{}", serde_json::to_string(&study)?);
        } else {
            eprint!("{}", study.import.text());
            for (name, c) in &study.channels {
                println!(
                    "{name:>8}: bandwidth {:7.2} Hz, ||S|| {:.3}, stable {}",
                    c.bandwidth_hz, c.max_sensitivity, c.stable
                );
            }
            println!(
                "MIMO stable {}, max sigma(S) {:.3}; FMU {} validated: {}; wrote {}",
                study.mimo_stable,
                study.mimo_max_sensitivity,
                study.fmu.display(),
                study.fmu_validated,
                out.display()
            );
        }
        anyhow::ensure!(
            study.fmu_validated,
            "the FMU failed validation (see validation.json)"
        );
        return Ok(());
    }
    let request = optimizer::StudyRequest {
        source: args.case.ok_or_else(|| anyhow::anyhow!("{NO_SOURCE}"))?,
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
    let report = optimizer::run_study(&request)?;
    print!("{}", optimizer::study_summary(&report, args.json)?);
    Ok(())
}
