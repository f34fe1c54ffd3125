//! `optimizer modes`: FE free-free modes of one design, with the VTK file and mode pictures.

use anyhow::Result;
use optimizer::{plot_flexible_modes, rib_outline};
use stage_fe::{
    sparse_solver, EigenStep, EigenStepFactory, ModalAnalyzer, ModesSummary, SolvedModel,
};
use stage_fe::{Layout, LayoutInstance};
use stage_spec::ModelChoice;
use std::time::Instant;

// The arguments of `optimizer modes`.
#[derive(clap::Args)]
pub struct ModesArgs {
    /// Stage spec (TOML), e.g. optimizer/specs/case1-proposed.toml.
    #[arg(long)]
    spec: std::path::PathBuf,
    /// Design: the grid family's t_b,w_e,s,w_i,h_r in mm, a layout's name=value,... (default:
    /// the spec's own design).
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
    /// Solve the whole stage in one eigenproblem instead of four quarter models (the spec's
    /// `[modes] model = "full"`; for checking).
    #[arg(long)]
    full: bool,
    /// Largest mesh accepted, in DOFs of the whole stage (default: the spec's
    /// `[mesh] max_dofs`, 2,000,000).
    #[arg(long)]
    max_dofs: Option<usize>,
    /// Write the instantiated solid to this JSON file as disjoint boxes (min/max corner in mm,
    /// material name, density, E, nu), for CAD or another FE code.
    #[arg(long)]
    geometry: Option<std::path::PathBuf>,
}

impl From<ModesArgs> for ModesOptions {
    fn from(a: ModesArgs) -> Self {
        ModesOptions {
            spec: a.spec,
            theta: a.theta,
            json: a.json,
            vtk: a.vtk,
            plot: a.plot,
            full: a.full,
            max_dofs: a.max_dofs,
            geometry: a.geometry,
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
    pub full: bool,
    pub max_dofs: Option<usize>,
    pub geometry: Option<std::path::PathBuf>,
}

/// Number of flexible modes `--plot` draws.
const PLOTTED_MODES: usize = 6;

/// Runs `optimizer modes` with the eigen step `factory`; returns what goes to stdout.
pub fn run_modes_with<S: EigenStep>(
    opts: &ModesOptions,
    factory: EigenStepFactory<S>,
) -> Result<String> {
    // Checked before the FE work, so a wrong path costs no solve.
    if let Some(dir) = opts.plot.as_deref().filter(|d| d.exists() && !d.is_dir()) {
        anyhow::bail!(
            "--plot {}: that is a file; --plot names a folder for the mode pictures \
             (flex01.png, flex02.png, ...), created when missing",
            dir.display()
        );
    }
    if let Some(vtk) = &opts.vtk {
        stage_files::check_folder(vtk)?;
    }
    let mut spec = optimizer::load_spec(&opts.spec)?;
    if opts.full {
        spec.modes.model = ModelChoice::Full;
    }
    if let Some(max_dofs) = opts.max_dofs {
        spec.mesh.max_dofs = max_dofs;
    }
    for warning in spec.warnings() {
        eprintln!("warning: {warning}");
    }
    let layout = Layout::of_spec(&spec)?;
    let design_mm = optimizer::parse_design(&spec, &layout, opts.theta.as_deref())?;
    let geometry = layout.instantiate(&design_mm)?;
    if let Some(path) = &opts.geometry {
        optimizer::write_geometry(path, &spec.name, &geometry)?;
    }
    let start = Instant::now();
    let mut analyzer = ModalAnalyzer::with_solver(&spec, factory);
    let mut analysis = analyzer.analyze_design(&design_mm, None)?;
    analysis.seconds = start.elapsed().as_secs_f64();
    if spec.modes.model == ModelChoice::Auto && analysis.model != SolvedModel::Quarter {
        let planes = match analysis.model.mirrors() {
            [true, false] => "about x = 0 only",
            [false, true] => "about y = 0 only",
            _ => "about neither x = 0 nor y = 0",
        };
        eprintln!(
            "note: the design is mirror-symmetric {planes}; solved as {}",
            analysis.model.describe()
        );
    }
    if let Some(path) = &opts.vtk {
        stage_fe::write_vtu(path, &analysis)?;
    }
    let plots = match &opts.plot {
        Some(dir) => plot_flexible_modes(
            &analysis.surface,
            &rib_outline(&geometry),
            dir,
            PLOTTED_MODES,
        )?,
        None => Vec::new(),
    };
    let mut summary = analysis.summary(&spec.name);
    if spec.geometry.family == "layout" {
        summary.variables_mm = layout
            .names
            .iter()
            .cloned()
            .zip(design_mm.iter().copied())
            .collect();
    }
    if opts.json {
        return Ok(serde_json::to_string(&summary)? + "\n");
    }
    Ok(summary_table(
        &summary,
        spec.geometry.family == "layout",
        opts.vtk.as_deref(),
        opts.geometry.as_deref(),
        &plots,
    ))
}

/// The human-readable report of `optimizer modes`.
fn summary_table(
    s: &ModesSummary,
    layout: bool,
    vtk: Option<&std::path::Path>,
    geometry: Option<&std::path::Path>,
    plots: &[std::path::PathBuf],
) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let t = s.theta_p_mm;
    let _ = writeln!(out, "spec {}", s.spec);
    if !layout {
        let _ = writeln!(
            out,
            "theta_p [mm]: t_b {} w_e {} s {} w_i {} h_r {}",
            t[0], t[1], t[2], t[3], t[4]
        );
    } else {
        let vars: Vec<String> = s
            .variables_mm
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        let _ = writeln!(out, "variables [mm]: {}", vars.join(" "));
    }
    let _ = writeln!(
        out,
        "mass {:.4} kg (closed form), {:.4} kg (FE)",
        s.mass_kg, s.fe_mass_kg
    );
    let model = s.model.describe();
    let _ = writeln!(
        out,
        "{} DOFs, solved as {model}, {:.3} s",
        s.dofs, s.seconds
    );
    let _ = writeln!(
        out,
        "rigid modes [Hz]: {}",
        s.rigid_hz
            .iter()
            .map(|f| format!("{f:.2e}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    let _ = writeln!(out, " mode  frequency [Hz]  symmetry");
    for (i, f) in s.flexible_hz.iter().enumerate() {
        let class = s
            .flexible_symmetry
            .as_ref()
            .map_or(String::new(), |c| c[i].to_string());
        let _ = writeln!(out, " {:>4}  {f:>14.2}  {class}", i + 1);
    }
    if let Some(p) = vtk {
        let _ = writeln!(out, "wrote {}", p.display());
    }
    if let Some(p) = geometry {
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
