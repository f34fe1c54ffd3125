//! `optimizer place`: actuator/sensor placement on one design (or a modal result file).

use optimizer::{parse_gammas, ModesSource, PlaceReport, PlaceRequest};
use stage_codesign::placement::rerank::Rerank;

// The arguments of `optimizer place`: one source of modes, --spec or --modes (the group makes
// clap name both when neither is given).
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("source").required(true).args(["spec", "modes"])))]
pub struct PlaceArgs {
    /// Stage spec (TOML); its [placement] section gives the settings.
    #[arg(long)]
    spec: Option<std::path::PathBuf>,
    /// Design: the grid family's t_b,w_e,s,w_i,h_r in mm, a layout's name=value,... (default:
    /// the spec's own design).
    #[arg(long, requires = "spec")]
    theta: Option<String>,
    /// Or a modal result to place on: SurfaceModes JSON (default settings), or a modal model of an
    /// external FE tool (.frd, .vtu, or a modal-model .toml with its settings and domains).
    #[arg(long)]
    modes: Option<std::path::PathBuf>,
    /// Weight of the uncontrolled modes (default: the settings' gamma, 50).
    #[arg(long, allow_hyphen_values = true)]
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
    /// Re-rank this many of the best symmetric candidates by the bandwidth the control design
    /// reaches (spec's [control] target; default 200, 0: off).
    #[arg(long)]
    rerank: Option<usize>,
}

impl PlaceArgs {
    fn into_request(self) -> anyhow::Result<PlaceRequest> {
        let source = match (self.spec, self.modes) {
            (Some(path), _) => ModesSource::Spec {
                path,
                theta: self.theta,
            },
            (None, Some(path)) => ModesSource::File(path),
            (None, None) => anyhow::bail!("place needs --spec or --modes"),
        };
        Ok(PlaceRequest {
            source,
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
            rerank: self.rerank,
        })
    }
}

/// Runs `optimizer place`: the import summary of a modal model on stderr (not with --json),
/// then the report on stdout (text, or one JSON object with --json).
pub fn run(args: PlaceArgs) -> anyhow::Result<()> {
    let request = args.into_request()?;
    let outcome = optimizer::run_place(&request)?;
    if request.json {
        println!("{}", serde_json::to_string(&outcome.report)?);
    } else {
        if let Some(import) = &outcome.import {
            eprint!("{}", import.text());
        }
        print_text(&outcome.report);
    }
    Ok(())
}

fn print_text(r: &PlaceReport) {
    let p = &r.placement;
    for (name, side) in [("actuators", &p.actuators), ("sensors", &p.sensors)] {
        let how = if side.fixed { " (fixed)" } else { "" };
        println!(
            "{name}{how}: J = {:.6e}, cond = {:.3}",
            side.selection.objective, side.selection.condition
        );
        for q in &side.selection.points {
            println!("  ({:+.4} m, {:+.4} m)", q.x_m, q.y_m);
        }
        if let Some(c) = &side.certificate {
            println!(
                "  {:?} over {} candidates; bound {:.6e}, gap {:.3e}",
                c.method, c.candidates, c.bound, c.gap
            );
        }
    }
    println!(
        "gamma = {}, J_a + J_o = {:.6e}, collocated: {}",
        p.gamma, p.objective, p.collocated
    );
    if let (Some(b), Some(g)) = (r.bound, r.gap) {
        println!("bound = {b:.6e}, certified gap = {g:.3e}");
    }
    if let Some(rr) = &r.rerank {
        print_rerank(rr);
    }
    for s in &r.sweep {
        let q = s.actuators.selection.points[0];
        println!(
            "sweep gamma = {:>6}: first actuator ({:+.4}, {:+.4}) m, J = {:.6e}",
            s.gamma, q.x_m, q.y_m, s.objective
        );
    }
}

/// The re-ranking's lines of `optimizer place`: the gramian and the re-ranked layout, the
/// bandwidth per channel each reaches, and the verdict.
pub fn print_rerank(rr: &Rerank) {
    println!(
        "control re-ranking ({} varied, target {} Hz, {} of {} candidates evaluated):",
        rr.varied, rr.target_bandwidth_hz, rr.evaluated, rr.considered
    );
    for (what, score) in [("gramian", &rr.gramian), ("re-ranked", &rr.chosen)] {
        let first = score
            .sensors
            .first()
            .map_or((f64::NAN, f64::NAN), |p| (p.x_m, p.y_m));
        let bandwidths = score
            .bandwidth_hz
            .iter()
            .map(|(c, b)| format!("{c} {b:.1}"))
            .collect::<Vec<_>>()
            .join(", ");
        println!(
            "  {what:<9} (candidate {}): sensors (+-{:.4}, +-{:.4}) m, J {:.4e}; bandwidth Hz: {bandwidths}; MIMO {}",
            score.gramian_rank,
            first.0.abs(),
            first.1.abs(),
            score.objective,
            if score.mimo_stable { "stable" } else { "UNSTABLE" }
        );
    }
    println!("  {}", rr.verdict);
}
