//! `optimizer place`: actuator/sensor placement on one design (or a modal result file).

use optimizer::{parse_gammas, ModesSource, PlaceRequest};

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

/// Runs `optimizer place`.
pub fn run(args: PlaceArgs) -> anyhow::Result<()> {
    optimizer::run_place(&args.into_request()?)
}
