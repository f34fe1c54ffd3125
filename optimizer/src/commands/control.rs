//! `optimizer control`: placement (the spec's gamma) and control design at one geometry.

use anyhow::Context as _;
use design_point::{DesignPoint, Provenance};
use optimizer::plot_loop_gains;
use optimizer::{analyze_spec, place_for_control};
use optimizer::{run_control, ControlOutcome, ControlRequest};
use stage_codesign::control::ControlSettings;
use stage_codesign::placement::rerank::{Rerank, DEFAULT_CANDIDATES};
use stage_codesign::ReducedSettings;
use std::path::PathBuf;

// The arguments of `optimizer control`.
// One source of modes, --spec or --modes (the group makes clap name both when neither is given).
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["spec", "modes"])))]
pub struct ControlArgs {
    /// Stage spec, e.g. optimizer/specs/case1-proposed.toml.
    #[arg(long)]
    spec: Option<std::path::PathBuf>,
    /// Design: the grid family's t_b,w_e,s,w_i,h_r in mm, a layout's name=value,... (default:
    /// the spec's own design).
    #[arg(long, allow_hyphen_values = true, requires = "spec")]
    theta: Option<String>,
    /// Or a modal model of an external FE tool instead of --spec/--theta: a modal-model .toml, or
    /// a .frd / .vtu (with an optional .toml of the same stem next to it).
    #[arg(long)]
    modes: Option<std::path::PathBuf>,
    /// Output directory.
    #[arg(long, default_value = "out/control")]
    out: std::path::PathBuf,
    /// Overlay this design point's loop gains (e.g. the baseline's) in DIR/loop-gains-compare.png.
    #[arg(long)]
    compare: Option<std::path::PathBuf>,
    /// Re-rank this many of the best symmetric placement candidates by the bandwidth the control
    /// design reaches, and use the best (default 200; 0: the gramian placement as it is).
    #[arg(long)]
    rerank: Option<usize>,
}

/// Runs `optimizer control`; prints the report table and the out directory.
pub fn run(args: ControlArgs) -> anyhow::Result<()> {
    // The design point to compare with is read first: a wrong file fails before any FE work.
    let compare = args.compare.as_deref().map(read_compare).transpose()?;
    if let Some(modes) = &args.modes {
        return run_imported(modes, &args.out, compare.as_ref());
    }
    let command = ControlCommand {
        spec: args
            .spec
            .ok_or_else(|| anyhow::anyhow!("control needs --spec or --modes"))?,
        theta: args.theta,
        out_dir: args.out,
        compare,
        rerank: args.rerank,
    };
    let (outcome, reranked) = run_control_command(&command)?;
    if let Some(rr) = &reranked {
        super::place::print_rerank(rr);
    }
    print!("{}", outcome.report.summary());
    println!("wrote {}", command.out_dir.display());
    Ok(())
}

/// What `optimizer control` asks for.
#[derive(Debug, Clone)]
pub struct ControlCommand {
    pub spec: PathBuf,
    /// The design ([`crate::place::parse_design`]); the spec's own when absent.
    pub theta: Option<String>,
    pub out_dir: PathBuf,
    /// Another design point (e.g. the baseline) whose loop gains are overlaid with this design's
    /// in `DIR/loop-gains-compare.png` (paper Figs. "loop gains": proposed vs baseline).
    pub compare: Option<DesignPoint>,
    /// Symmetric placement candidates re-ranked by the control design (None: 200, 0: off).
    pub rerank: Option<usize>,
}

/// `optimizer control`: FE modes at theta -> placement (the spec's `[placement]`) -> control design
/// (the spec's `[control]`) -> `design-point.json`, `control.json`, `loop-gains.png` in the out dir,
/// and `placement.json` (the gramian placement, the control re-ranking, the placement used).
pub fn run_control_command(
    command: &ControlCommand,
) -> anyhow::Result<(ControlOutcome, Option<Rerank>)> {
    // Spec::load has validated [control] before any FE work starts.
    let analyzed = analyze_spec(&command.spec, command.theta.as_deref())?;
    let surface = &analyzed.analysis.surface;
    let found = place_for_control(
        surface,
        &analyzed.placement,
        &analyzed.spec.control,
        command.rerank.unwrap_or(DEFAULT_CANDIDATES),
    )?;
    let placement = &found.chosen;
    let control = ControlSettings::from_spec(&analyzed.spec.control);
    let name = analyzed.spec.name.clone();
    let request = ControlRequest {
        name,
        modes: surface,
        actuators: placement.actuators.selection.points.clone(),
        sensors: placement.sensors.selection.points.clone(),
        target_bandwidth_hz: analyzed.spec.control.target_bandwidth_hz,
        reduced: ReducedSettings::for_placement(&analyzed.placement),
        control,
        provenance: Provenance {
            spec: command.spec.display().to_string(),
            theta_mm: analyzed.design_mm.clone(),
            mass_kg: analyzed.analysis.mass_kg,
            ..Provenance::default()
        },
        out_dir: Some(command.out_dir.clone()),
    };
    let outcome = run_control(&request)?;
    stage_files::write_atomically(
        &command.out_dir.join("placement.json"),
        serde_json::to_string_pretty(&serde_json::json!({
            "gramian": found.gramian,
            "rerank": found.rerank,
            "chosen": found.chosen,
        }))?
        .as_bytes(),
    )?;
    if let Some(other) = &command.compare {
        plot_compare(&request.name, &outcome.point, other, &command.out_dir)?;
    }
    Ok((outcome, found.rerank))
}

/// `optimizer control --modes FILE`: the chain on an imported modal model (placement with its
/// settings and domains, control design), the same outputs as with a spec plus `import.json`,
/// `placement.json`, `placement.png` and `modes/`.
fn run_imported(
    modes: &std::path::Path,
    out_dir: &std::path::Path,
    compare: Option<&DesignPoint>,
) -> anyhow::Result<()> {
    let model = optimizer::imported::load(modes)?;
    eprint!("{}", optimizer::imported::ImportSummary::new(&model).text());
    let run = optimizer::imported::run_chain(
        &model,
        out_dir,
        &optimizer::imported::ChainOptions::default(),
    )?;
    if let Some(other) = compare {
        plot_compare(&model.name, &run.control.point, other, out_dir)?;
    }
    print!("{}", run.control.report.summary());
    println!("wrote {}", out_dir.display());
    Ok(())
}

/// The design point of `--compare FILE`. A file of another kind (a control.json, an FMU, ...) is
/// named as such, with the design point to pass instead (`read_design_point`).
fn read_compare(path: &std::path::Path) -> anyhow::Result<DesignPoint> {
    optimizer::read_design_point(path)
        .context("--compare expects the design point (design-point.json) of the design to overlay")
}

/// This design's loop gains (`name`, `point`) and those of `other` in
/// `out_dir/loop-gains-compare.png`.
fn plot_compare(
    name: &str,
    point: &DesignPoint,
    other: &DesignPoint,
    out_dir: &std::path::Path,
) -> anyhow::Result<()> {
    plot_loop_gains(
        &[(name, point), (other.name.as_str(), other)],
        &out_dir.join("loop-gains-compare.png"),
    )
}
