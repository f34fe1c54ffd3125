//! One design through the sequential chain of the paper: geometry optimization (eq. 2) ->
//! placement (eqs. 3-5) -> control (eqs. 6-7) -> design point -> FMU -> validation by stepping.
//! The study runs it for a baseline and a proposed design; the sweep runs it once per omega_high.

use crate::control_step::{run_control, ControlRequest};
use crate::export::write_fmu;
use crate::pictures::mode_shapes::{plot_flexible_modes, rib_outline};
use crate::pictures::placement::plot_gamma_sweep;
use crate::place::{place_for_control, resolve_placement};
use crate::validation::{validate_fmu, FmuReport, SteppingSettings};
use anyhow::{anyhow, Context, Result};
use design_point::{DesignPoint, Provenance};
use serde::{Deserialize, Serialize};
use stage_codesign::control::ControlReport;
use stage_codesign::placement::rerank::{Rerank, DEFAULT_CANDIDATES};
use stage_codesign::placement::Placement;
use stage_codesign::{optimize_geometry_from, AnalyzedStart, Method};
use stage_codesign::{OptimizationResult, OptimizeSettings};
use stage_codesign::{ReducedModel, ReducedSettings};
use stage_fe::{sparse_solver, Layout, LayoutInstance, SparseEigenSolver, SurfaceModes};
use stage_files::write_atomically;
use stage_spec::Spec;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

/// How many flexible mode shapes the chain draws.
const MODE_PICTURES: usize = 4;

/// Options of one chain run.
#[derive(Debug, Clone, Default)]
pub struct ChainOptions {
    /// Start the geometry optimization at this design (the layout's variables, mm) instead of
    /// the spec's own (sweep warm start).
    pub start_mm: Option<Vec<f64>>,
    /// Let the spec's `[optimization] coarse_start` apply (a study's baseline and proposed
    /// chains); a sweep keeps every point on the spec's mesh, so that its shards and segments,
    /// which start cold mid-range, reproduce one chain's optima.
    pub coarse_start: bool,
    /// Progress output on stderr.
    pub progress: bool,
    /// Analyzers left at earlier chains' optima (a sweep's): a chain starting at one of those
    /// designs takes its analyzer over, and leaves its own optimum's here.
    pub analyzed_starts: Option<Arc<AnalyzedStarts>>,
}

/// The analyzers a sweep's chains leave at their optima, for the points that start there (see
/// [`AnalyzedStart`]); shared by the sweep's workers, the `capacity` most recent kept (each
/// holds its solver's buffers, about a hundred MB at the default mesh).
pub struct AnalyzedStarts {
    capacity: usize,
    kept: Mutex<Vec<AnalyzedStart<SparseEigenSolver>>>,
}

impl AnalyzedStarts {
    pub fn new(capacity: usize) -> Self {
        AnalyzedStarts {
            capacity,
            kept: Mutex::new(Vec::new()),
        }
    }

    /// Takes out the one that fits `spec` starting at `start_mm` (its FE model, its design), if
    /// any.
    fn take(&self, spec: &Spec, start_mm: &[f64]) -> Option<AnalyzedStart<SparseEigenSolver>> {
        let mut kept = self.kept.lock().unwrap_or_else(|p| p.into_inner());
        let found = kept.iter().position(|s| s.fits(spec, start_mm))?;
        Some(kept.remove(found))
    }

    fn put(&self, start: AnalyzedStart<SparseEigenSolver>) {
        let mut kept = self.kept.lock().unwrap_or_else(|p| p.into_inner());
        kept.push(start);
        let excess = kept.len().saturating_sub(self.capacity);
        kept.drain(..excess);
    }
}

impl std::fmt::Debug for AnalyzedStarts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let kept = self.kept.lock().map_or(0, |k| k.len());
        f.debug_struct("AnalyzedStarts")
            .field("capacity", &self.capacity)
            .field("kept", &kept)
            .finish()
    }
}

/// Bandwidth and robustness of one decoupled channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelResult {
    pub bandwidth_hz: f64,
    pub max_sensitivity: f64,
}

/// The headline numbers of one design (study.json `designs.<role>`, one sweep.jsonl line).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DesignResult {
    /// The design variables, mm (theta_p for the grid family; a layout's in `variables`' order).
    pub theta_mm: Vec<f64>,
    /// A layout's variable names (empty for the grid family: theta_p's t_b, w_e, s, w_i, h_r).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub variables: Vec<String>,
    pub mass_kg: f64,
    pub flexible_hz: Vec<f64>,
    /// J_a + J_o of the chosen placement (paper eqs. 3-4).
    pub placement_objective: f64,
    pub channels: BTreeMap<String, ChannelResult>,
    pub mimo_stable: bool,
    pub mimo_max_sensitivity: f64,
    /// Whether the coupled sampled loop the FMU runs meets the criterion (stable with the damping
    /// margin, peak sigma_max(S) <= `[control] mimo_max_sensitivity`); false in results written
    /// before it was recorded.
    #[serde(default)]
    pub sampled_mimo_criterion_met: bool,
    /// Relative to the chain's out dir.
    pub design_point: PathBuf,
    /// Relative to the chain's out dir.
    pub fmu: PathBuf,
    pub fmu_validated: bool,
    pub fe_evaluations: usize,
    pub seconds: f64,
    pub optimization_status: String,
    /// The control re-ranking of the gramian placement's symmetric candidates: the gramian
    /// choice, the re-ranked choice (the one used) and the bandwidths both reach.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub placement_rerank: Option<Rerank>,
}

/// What a study changes in a chain beyond [`ChainOptions`].
#[derive(Debug, Clone, Copy, Default)]
pub struct ChainOverrides {
    /// Overrides the spec's optimization method.
    pub method: Option<Method>,
    /// Hide the optimizer's spinner even with progress output (chains running side by side
    /// would draw over each other's line).
    pub no_spinner: bool,
    /// Symmetric placement candidates re-ranked by the control design (None: the default 200;
    /// 0: the gramian placement as it is).
    pub rerank_candidates: Option<usize>,
}

/// Everything one chain run produced (the study's report draws on all of it).
#[derive(Debug, Clone)]
pub struct ChainRun {
    pub result: DesignResult,
    pub optimization: OptimizationResult,
    /// The placement used (the re-ranked one when the re-ranking found more bandwidth).
    pub placement: Placement,
    /// The gramian search's own placement (paper eqs. 3-5).
    pub gramian_placement: Placement,
    pub model: ReducedModel,
    pub point: DesignPoint,
    pub control: ControlReport,
    pub validation: FmuReport,
}

impl ChainRun {
    /// The surface modes of the optimum.
    pub fn surface(&self) -> &SurfaceModes {
        self.optimization.optimum_surface()
    }
}

/// geometry optimization -> placement -> control -> design point -> FMU export -> FMU validation,
/// every file written into `out_dir` (created).
pub fn run_design_chain(
    spec: &Spec,
    spec_path: &Path,
    out_dir: &Path,
    options: &ChainOptions,
) -> Result<DesignResult> {
    Ok(design_chain(spec, spec_path, out_dir, options, ChainOverrides::default())?.result)
}

/// The chain with every intermediate result.
pub fn design_chain(
    spec: &Spec,
    spec_path: &Path,
    out_dir: &Path,
    options: &ChainOptions,
    overrides: ChainOverrides,
) -> Result<ChainRun> {
    let start = Instant::now();
    std::fs::create_dir_all(out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let step = |what: &str| {
        if options.progress {
            eprintln!("[{}] {what}", spec.name);
        }
    };
    step("geometry optimization (eq. 2)");
    let optimization = optimize(spec, options, overrides)?;
    let design_mm = optimization.optimum.theta_mm.clone();
    let surface = optimization.optimum_surface();
    step("actuator/sensor placement (eqs. 3-5)");
    let settings = resolve_placement(spec, &design_mm)?;
    let candidates = overrides.rerank_candidates.unwrap_or(DEFAULT_CANDIDATES);
    let found = place_for_control(surface, &settings, &spec.control, candidates)
        .with_context(|| format!("placement of {} at the optimum", spec.name))?;
    if let (true, Some(rr)) = (options.progress, &found.rerank) {
        eprintln!("[{}] placement re-ranking: {}", spec.name, rr.verdict);
    }
    let placement = found.chosen;
    plot_gamma_sweep(
        surface,
        &settings,
        std::slice::from_ref(&placement),
        &out_dir.join("placement.png"),
    )?;
    let geometry = Layout::of_spec(spec)?.instantiate(&design_mm)?;
    crate::geometry_file::write_geometry(&out_dir.join("geometry.json"), &spec.name, &geometry)?;
    let ribs = rib_outline(&geometry);
    plot_flexible_modes(surface, &ribs, &out_dir.join("modes"), MODE_PICTURES)?;
    step("control design (eqs. 6-7)");
    let request = ControlRequest {
        name: spec.name.clone(),
        modes: surface,
        actuators: placement.actuators.selection.points.clone(),
        sensors: placement.sensors.selection.points.clone(),
        target_bandwidth_hz: spec.control.target_bandwidth_hz,
        reduced: ReducedSettings::for_placement(&settings),
        control: stage_codesign::control::ControlSettings::from_spec(&spec.control),
        provenance: Provenance {
            spec: spec_path.display().to_string(),
            theta_mm: design_mm.clone(),
            mass_kg: optimization.optimum.mass_kg,
            ..Provenance::default()
        },
        out_dir: Some(out_dir.to_path_buf()),
    };
    let control = run_control(&request)?;
    step("FMU export and validation by stepping");
    let fmu_name = PathBuf::from(format!("{}.fmu", spec.name));
    write_fmu(&control.point, &out_dir.join(&fmu_name))?;
    let validation = validate_fmu(
        &out_dir.join(&fmu_name),
        &SteppingSettings {
            mimo_max_sensitivity: spec.control.mimo_max_sensitivity,
            ..SteppingSettings::default()
        },
    );
    write_atomically(
        &out_dir.join("validation.json"),
        serde_json::to_string_pretty(&validation)?.as_bytes(),
    )?;
    let result = DesignResult {
        variables: if spec.geometry.family == "layout" {
            optimization.variables.clone()
        } else {
            Vec::new()
        },
        theta_mm: design_mm,
        mass_kg: optimization.optimum.mass_kg,
        flexible_hz: optimization.optimum.flexible_hz.clone(),
        placement_objective: placement.objective,
        channels: channel_results(&control.report),
        mimo_stable: control.report.mimo_stable,
        mimo_max_sensitivity: control.report.mimo_max_sensitivity,
        sampled_mimo_criterion_met: control.report.mimo_criterion_met,
        design_point: PathBuf::from("design-point.json"),
        fmu: fmu_name,
        fmu_validated: validation.passed(),
        fe_evaluations: optimization.fe_evaluations,
        seconds: start.elapsed().as_secs_f64(),
        optimization_status: optimization.status.clone(),
        placement_rerank: found.rerank,
    };
    write_atomically(
        &out_dir.join("design.json"),
        serde_json::to_string_pretty(&result)?.as_bytes(),
    )?;
    Ok(ChainRun {
        result,
        optimization,
        placement,
        gramian_placement: found.gramian,
        model: control.model,
        point: control.point,
        control: control.report,
        validation,
    })
}

/// Geometry optimization of `spec` (from `options.start_mm` when given).
fn optimize(
    spec: &Spec,
    options: &ChainOptions,
    overrides: ChainOverrides,
) -> Result<OptimizationResult> {
    let table = spec.optimization.as_ref().ok_or_else(|| {
        anyhow!(
            "spec {} has no [optimization] table (the constraints of eq. 2)",
            spec.name
        )
    })?;
    let start_mm = match &options.start_mm {
        Some(v) => v.clone(),
        None => Layout::of_spec(spec)?.initial_mm,
    };
    let mut settings =
        OptimizeSettings::from_spec(table).progress(options.progress && !overrides.no_spinner);
    if let Some(method) = overrides.method {
        settings = settings.method(method);
    }
    // A start next to the optimum (the previous sweep point's) gains nothing from a coarse phase.
    if options.start_mm.is_some() || !options.coarse_start {
        settings = settings.coarse_start(false);
    }
    // Sweep points converge by the move limit alone, so that a cold segment start and the warm
    // chain reach the same optimum (the f_tol stop left them 1.5e-4 of mass and 0.24 mm of s
    // apart at 350 Hz).
    if !options.coarse_start {
        settings = settings.f_tol(0.0);
    }
    let starts = options.analyzed_starts.as_deref();
    let start = starts.and_then(|s| s.take(spec, &start_mm));
    let (result, handover) =
        optimize_geometry_from(spec, sparse_solver, &settings, Some(&start_mm), start)
            .with_context(|| format!("geometry optimization of {}", spec.name))?;
    if let (Some(starts), Some(handover)) = (starts, handover) {
        starts.put(handover);
    }
    Ok(result)
}

fn channel_results(report: &ControlReport) -> BTreeMap<String, ChannelResult> {
    report
        .channels
        .iter()
        .map(|(name, ch)| {
            (
                name.clone(),
                ChannelResult {
                    bandwidth_hz: ch.bandwidth_hz,
                    max_sensitivity: ch.max_sensitivity,
                },
            )
        })
        .collect()
}
