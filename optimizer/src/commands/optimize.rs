//! `optimizer optimize`: geometry optimization (paper eq. 2) of one spec.

use anyhow::{anyhow, Result};
use stage_codesign::{
    optimize_geometry, Method, OptimizationResult, OptimizeError, OptimizeSettings,
};
use stage_fe::sparse_solver;

// The arguments of `optimizer optimize`.
#[derive(clap::Args)]
pub struct OptimizeArgs {
    /// Stage spec with an [optimization] table, e.g. optimizer/specs/case1-proposed.toml.
    #[arg(long)]
    spec: std::path::PathBuf,
    /// slp (sensitivity-based, default) or cobyla; overrides optimization.method.
    #[arg(long)]
    method: Option<Method>,
    /// Budget of FE evaluations; overrides optimization.max_evaluations.
    #[arg(long)]
    max_evaluations: Option<usize>,
    /// Optimize on the spec's mesh from the start (no coarse-mesh phase first); overrides
    /// optimization.coarse_start.
    #[arg(long)]
    no_coarse_start: bool,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
}

/// Runs `optimizer optimize`; prints the JSON object or the table.
pub fn run(args: OptimizeArgs) -> Result<()> {
    let opts = OptimizeOptions {
        spec: args.spec,
        method: args.method,
        max_evaluations: args.max_evaluations,
        no_coarse_start: args.no_coarse_start,
        json: args.json,
    };
    print!("{}", run_optimize(&opts)?);
    Ok(())
}

/// Options of `optimizer optimize`.
#[derive(Debug, Clone, Default)]
pub struct OptimizeOptions {
    pub spec: std::path::PathBuf,
    /// Overrides the spec's `optimization.method`.
    pub method: Option<Method>,
    pub max_evaluations: Option<usize>,
    pub no_coarse_start: bool,
    pub json: bool,
}

/// Runs `optimizer optimize`; returns what goes to stdout (progress goes to stderr).
pub fn run_optimize(opts: &OptimizeOptions) -> Result<String> {
    let spec = optimizer::load_spec(&opts.spec)?;
    for warning in spec.warnings() {
        eprintln!("warning: {warning}");
    }
    let table = spec.optimization.as_ref().ok_or_else(|| {
        anyhow!(
            "spec {} has no [optimization] table (the constraints of eq. 2)",
            opts.spec.display()
        )
    })?;
    let mut settings = OptimizeSettings::from_spec(table).progress(!opts.json);
    if let Some(m) = opts.method {
        settings = settings.method(m);
    }
    if let Some(n) = opts.max_evaluations {
        settings = settings.max_evaluations(n);
    }
    if opts.no_coarse_start {
        settings = settings.coarse_start(false);
    }
    let result = match optimize_geometry(&spec, sparse_solver, &settings) {
        Ok(r) => r,
        Err(e) => return Err(with_best_design_file(e, &opts.spec)),
    };
    if opts.json {
        return Ok(serde_json::to_string(&result)? + "\n");
    }
    Ok(result_table(&spec.name, &result))
}

/// The human-readable report of `optimizer optimize`.
fn result_table(name: &str, r: &OptimizationResult) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let _ = writeln!(out, "spec {name}: {:?}, {}", r.method, r.status);
    let _ = writeln!(
        out,
        "{} FE evaluations, {} sensitivity evaluations, {} iterations, {:.2} s",
        r.fe_evaluations, r.sensitivity_evaluations, r.iterations, r.seconds
    );
    if let Some(c) = &r.coarse {
        let _ = writeln!(
            out,
            "coarse start: {} FE evaluations on a {} mm mesh ({} elements over the rib height, \
             {:.2} s, {}), to {}",
            c.fe_evaluations,
            c.element_size_mm,
            c.min_rib_height_elements,
            c.seconds,
            c.status,
            stage_codesign::describe_design(&r.variables, &c.optimum.theta_mm)
        );
    }
    let _ = writeln!(
        out,
        "{}",
        stage_codesign::describe_design(&r.variables, &r.optimum.theta_mm)
    );
    let _ = writeln!(
        out,
        "mass {:.4} kg (initial design {:.4} kg)",
        r.optimum.mass_kg, r.initial.mass_kg
    );
    for (c, m) in r.constraints.iter().zip(&r.optimum.margins) {
        let _ = writeln!(out, "  {c:<18} margin {:+.4}", m);
    }
    let shown = r.optimum.flexible_hz.len().min(6);
    let _ = writeln!(
        out,
        "flexible modes [Hz]: {}",
        r.optimum.flexible_hz[..shown]
            .iter()
            .map(|f| format!("{f:.1}"))
            .collect::<Vec<_>>()
            .join(" ")
    );
    if !r.active_bounds.is_empty() {
        let _ = writeln!(
            out,
            "at bounds: {}",
            r.active_bounds
                .iter()
                .map(|(n, s)| format!("{n} ({s})"))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    out
}

/// An optimization that ended without a feasible design writes its best design next to the spec
/// (`<spec>.best-design.json`) and says where; other errors pass unchanged.
fn with_best_design_file(err: OptimizeError, spec_path: &std::path::Path) -> anyhow::Error {
    let Some(best) = err.best_design() else {
        return err.into();
    };
    let path = spec_path.with_extension("best-design.json");
    let written = serde_json::to_vec_pretty(best)
        .map_err(anyhow::Error::from)
        .and_then(|bytes| Ok(stage_files::write_atomically(&path, &bytes)?));
    match written {
        Ok(()) => anyhow!("{err}; the best design found is in {}", path.display()),
        Err(w) => anyhow!(
            "{err} (the best design could not be written to {}: {w:#})",
            path.display()
        ),
    }
}
