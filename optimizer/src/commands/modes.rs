//! `optimizer modes`: FE free-free modes of one design, with the VTK file and mode pictures.

use anyhow::Result;
use optimizer::pictures::mode_shapes::plot_flexible_modes;
use stage_fe::modes::{sparse_solver, EigenStep, EigenStepFactory, ModalAnalyzer, ModesSummary};
use stage_fe::spec::{Spec, ThetaP};
use std::time::Instant;

// The arguments of `optimizer modes`.
#[derive(clap::Args)]
pub struct ModesArgs {
    /// Stage spec (TOML), e.g. optimizer/specs/case1-proposed.toml.
    #[arg(long)]
    spec: std::path::PathBuf,
    /// Design t_b,w_e,s,w_i,h_r in mm (default: the spec's geometry.theta_p).
    #[arg(long, allow_hyphen_values = true)]
    theta: Option<String>,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Write the mesh and every mode to this ParaView .vtu file.
    #[arg(long)]
    vtk: Option<std::path::PathBuf>,
    /// Write PNG pictures of the first flexible mode shapes into this directory.
    #[arg(long)]
    plot: Option<std::path::PathBuf>,
}

impl From<ModesArgs> for ModesOptions {
    fn from(a: ModesArgs) -> Self {
        ModesOptions {
            spec: a.spec,
            theta: a.theta,
            json: a.json,
            vtk: a.vtk,
            plot: a.plot,
        }
    }
}

/// Options of `optimizer modes`.
#[derive(Debug, Clone, Default)]
pub struct ModesOptions {
    pub spec: std::path::PathBuf,
    /// "t_b,w_e,s,w_i,h_r" in mm; the spec's initial design when absent.
    pub theta: Option<String>,
    pub json: bool,
    pub vtk: Option<std::path::PathBuf>,
    pub plot: Option<std::path::PathBuf>,
}

/// Number of flexible modes `--plot` draws.
const PLOTTED_MODES: usize = 6;

/// Runs `optimizer modes` with the eigen step `factory`; returns what goes to stdout.
pub fn run_modes_with<S: EigenStep>(
    opts: &ModesOptions,
    factory: EigenStepFactory<S>,
) -> Result<String> {
    let spec = Spec::load(&opts.spec)?;
    let theta = match &opts.theta {
        Some(text) => ThetaP::parse_csv(text)?,
        None => spec.geometry.theta_p,
    };
    spec.geometry.bounds.check(&theta)?;
    let start = Instant::now();
    let mut analyzer = ModalAnalyzer::with_solver(&spec, factory);
    let mut analysis = analyzer.analyze(&theta, None)?;
    analysis.seconds = start.elapsed().as_secs_f64();
    if let Some(path) = &opts.vtk {
        stage_fe::vtk::write_vtu(path, &analysis)?;
    }
    let plots = match &opts.plot {
        Some(dir) => plot_flexible_modes(&analysis.surface, dir, PLOTTED_MODES)?,
        None => Vec::new(),
    };
    let name = if spec.name.is_empty() {
        opts.spec.display().to_string()
    } else {
        spec.name.clone()
    };
    let summary = analysis.summary(&name);
    if opts.json {
        return Ok(serde_json::to_string(&summary)? + "\n");
    }
    Ok(summary_table(&summary, opts.vtk.as_deref(), &plots))
}

/// The human-readable report of `optimizer modes`.
fn summary_table(
    s: &ModesSummary,
    vtk: Option<&std::path::Path>,
    plots: &[std::path::PathBuf],
) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let t = s.theta_p_mm;
    let _ = writeln!(out, "spec {}", s.spec);
    let _ = writeln!(
        out,
        "theta_p [mm]: t_b {} w_e {} s {} w_i {} h_r {}",
        t[0], t[1], t[2], t[3], t[4]
    );
    let _ = writeln!(
        out,
        "mass {:.4} kg (closed form), {:.4} kg (FE)",
        s.mass_kg, s.fe_mass_kg
    );
    let _ = writeln!(out, "{} DOFs, {:.3} s", s.dofs, s.seconds);
    let _ = writeln!(
        out,
        "rigid modes [Hz]: {}",
        s.rigid_hz
            .iter()
            .map(|f| format!("{f:.2e}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let _ = writeln!(out, " mode  frequency [Hz]");
    for (i, f) in s.flexible_hz.iter().enumerate() {
        let _ = writeln!(out, " {:>4}  {f:>12.2}", i + 1);
    }
    if let Some(p) = vtk {
        let _ = writeln!(out, "wrote {}", p.display());
    }
    for p in plots {
        let _ = writeln!(out, "wrote {}", p.display());
    }
    out
}

/// Runs `optimizer modes`; prints the JSON object or the table.
pub fn run(args: ModesArgs) -> Result<()> {
    print!("{}", run_modes_with(&args.into(), sparse_solver)?);
    Ok(())
}
