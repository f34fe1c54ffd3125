//! Geometry optimization (paper eq. 2): minimize the closed-form mass of the stage subject to
//! frequency bounds on its flexible modes, f_i <= f_low for the n lowest ones and f_j >= f_high for
//! the modes above them, with theta_p inside its bounds.
//!
//! Two methods share one evaluator (FE evaluations counted, the analyzer and the previous modes
//! reused as warm start):
//! - COBYLA (the `cobyla` crate, derivative-free, as in the paper);
//! - SLP: sequential linear programming with move limits (a trust region) solved by clarabel, with
//!   semi-analytic eigenvalue sensitivities d lambda/d p = phi^T (dK/dp - lambda dM/dp) phi, where
//!   dK/dp and dM/dp follow from each element's matrices differentiated exactly in its own box
//!   size and the sizes' change with p (no extra eigen-solve).
//!
//! The design variables are the stage description's (`stage_spec::layout::Layout`): theta_p's
//! five for the `grid` family, the named `[geometry.layout.variables]` (and a ground structure's)
//! for a `layout`; the layout's linear constraints between variables enter the SLP's LP as they
//! are (and COBYLA's constraint list).
//!
//! Everything is solved in scaled variables: x in [0, 1]^n maps linearly onto the bounds, the
//! objective is mass / (mass of the initial design), and the constraints are relative frequency
//! margins (1 - f/f_low >= 0, f/f_high - 1 >= 0), so all quantities are O(1).

use anyhow::{anyhow, Context, Result};
use serde::Serialize;
use stage_fe::{EigenStep, EigenStepFactory, ModalAnalysis, ModalAnalyzer};
use stage_fe::{Layout, LayoutInstance, MeshTopology};
use stage_spec::Spec;
pub use stage_spec::{Method, OptimizationSpec};
use std::cell::RefCell;
use std::sync::Arc;
use std::time::Instant;

mod coarse;
mod cobyla_search;
mod evaluator;
mod problem;
mod sensitivities;
mod slp;

pub use coarse::*;
use cobyla_search::*;
use evaluator::*;
pub use problem::*;
pub use sensitivities::*;
use slp::*;

/// An analyzer left at a design it has just analyzed from scratch (an optimum's re-analysis on
/// its own mesh), with that analysis: a later optimization of the same FE model that starts at
/// that design takes both over instead of analyzing its start again. A sweep point starts at
/// the previous point's optimum, so this saves one of its three or so FE evaluations; the
/// analyzer is in the state a fresh one would reach by analyzing the start, so the optimization
/// runs as it would from a cold start there.
pub struct AnalyzedStart<S: EigenStep> {
    analyzer: ModalAnalyzer<S>,
    analysis: Arc<ModalAnalysis>,
}

impl<S: EigenStep> AnalyzedStart<S> {
    /// The design the analyzer was left at (the layout's variables, mm).
    pub fn design_mm(&self) -> &[f64] {
        &self.analysis.design_mm
    }

    /// Whether an optimization of `spec` starting at `start_mm` can take this over: the same FE
    /// model, and exactly this design.
    pub fn fits(&self, spec: &Spec, start_mm: &[f64]) -> bool {
        self.analysis.design_mm == start_mm && self.analyzer.spec().same_fe_model(spec)
    }
}

impl<S: EigenStep> std::fmt::Debug for AnalyzedStart<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AnalyzedStart")
            .field("analysis", &self.analysis)
            .finish_non_exhaustive()
    }
}

/// Minimizes the stage mass of `spec` under its `[optimization]` constraints (paper eq. 2),
/// from the spec's own design.
///
/// With `settings.coarse_start` (SLP from the spec's own start), the optimization first runs on
/// a mesh twice as coarse (see [`coarse_mesh`]) and then polishes that optimum on the spec's
/// mesh: the long way from a far start costs a fifth per FE evaluation there.
pub fn optimize_geometry<S: EigenStep>(
    spec: &Spec,
    factory: EigenStepFactory<S>,
    settings: &OptimizeSettings,
) -> Result<OptimizationResult, OptimizeError> {
    Ok(optimize_geometry_from(spec, factory, settings, None, None)?.0)
}

/// [`optimize_geometry`] from `start_mm` (the layout's variables in mm; None: the spec's own
/// design), taking over `analyzed_start` when it [fits](AnalyzedStart::fits) (else it is
/// dropped), and handing back the analyzer left at the optimum for the next optimization (None
/// when the optimum needed no re-analysis: that analyzer has seen the optimization's path, so a
/// start there is analyzed afresh).
pub fn optimize_geometry_from<S: EigenStep>(
    spec: &Spec,
    factory: EigenStepFactory<S>,
    settings: &OptimizeSettings,
    start_mm: Option<&[f64]>,
    analyzed_start: Option<AnalyzedStart<S>>,
) -> Result<(OptimizationResult, Option<AnalyzedStart<S>>), OptimizeError> {
    let opt = spec.optimization.as_ref().ok_or_else(|| {
        anyhow!("the spec has no [optimization] table (the constraints of eq. 2)")
    })?;
    let budget = settings.max_evaluations;
    opt.validate(spec.modes.flexible_modes)?;
    let layout = Layout::of_spec(spec)?;
    let spec_start = match start_mm {
        Some(v) => {
            layout.check(v).context("the optimization's start design")?;
            v.to_vec()
        }
        None => layout.initial_mm.clone(),
    };
    let start = Instant::now();
    let coarse_mesh = coarse_mesh(spec).filter(|_| settings.coarse_start);
    let (coarse, coarse_initial, fine_start) = match coarse_mesh {
        Some(mesh) if settings.method == Method::Slp => {
            let mut coarse_spec = spec.clone();
            coarse_spec.mesh = mesh.clone();
            let phase = run_phase(&coarse_spec, &layout, &spec_start, factory, settings, None)
                .context("the coarse-mesh phase of the optimization")?;
            let summary = CoarsePhase {
                element_size_mm: mesh.element_size_mm,
                min_rib_height_elements: mesh.min_rib_height_elements,
                optimum: phase.best.clone(),
                fe_evaluations: phase.evaluations,
                iterations: phase.iterations,
                status: phase.status.clone(),
                seconds: start.elapsed().as_secs_f64(),
            };
            let fine_start = phase.best.theta_mm.clone();
            (Some(summary), Some(phase.initial), fine_start)
        }
        _ => (None, None, spec_start.clone()),
    };
    let adopted = analyzed_start.filter(|s| s.fits(spec, &fine_start));
    let mut phase = run_phase(spec, &layout, &fine_start, factory, settings, adopted)?;
    let mut discarded_evaluations = 0;
    if coarse.is_some() && !phase.best.is_feasible(settings.feasibility_tol) {
        // The coarse mesh can lead into a region where the spec's mesh has no feasible design
        // nearby (seen on the case-2 baseline: ribs as high as the magnets are thick); then the
        // coarse start is no help, and the optimization runs on the spec's mesh from the start.
        discarded_evaluations = phase.evaluations;
        let margin = phase
            .best
            .margins
            .iter()
            .fold(f64::INFINITY, |a, &m| a.min(m));
        phase = run_phase(spec, &layout, &spec_start, factory, settings, None)?;
        phase.status = format!(
            "{} (the coarse start ended infeasible on the spec's mesh, worst margin {margin:.4}: \
             re-run on the spec's mesh from the initial design)",
            phase.status
        );
    }
    let best = phase.best.clone();
    let (analysis, handover) =
        optimum_analysis(spec, &layout, factory, &best, phase.best_analysis)?;
    let reanalyzed = handover.is_some();
    let bounds = constraints(opt);
    let optimum = design_of(&bounds, &analysis);
    let constraints: Vec<String> = bounds.iter().map(|b| b.describe()).collect();
    // Feasibility is judged on the optimizer's own analyses (the mesh it optimized on); the
    // re-analysis on the optimum's own topology may shift the frequencies by the discretization
    // difference, which `optimum.margins` shows. The error names the most violated constraint.
    let mut violated: Vec<(usize, f64)> = best
        .margins
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, m)| *m < -settings.feasibility_tol)
        .collect();
    if !violated.is_empty() {
        violated.sort_by(|a, b| a.1.total_cmp(&b.1));
        let violations = violated
            .iter()
            .map(|&(i, m)| Violation {
                constraint: constraints[i].clone(),
                f_hz: best.flexible_hz[bounds[i].mode],
                relative: -m,
            })
            .collect();
        let shown = (opt.low_modes + opt.high_modes + 1).min(best.flexible_hz.len());
        let design = describe_design(&layout.names, &best.theta_mm);
        return Err(if phase.budget_used_up {
            OptimizeError::BudgetExhausted {
                used: phase.evaluations,
                budget,
                design,
                best: Box::new(best),
                violations,
            }
        } else {
            OptimizeError::Infeasible {
                shown_hz: best.flexible_hz[..shown].to_vec(),
                design,
                best: Box::new(best),
                violations,
            }
        });
    }
    let active_bounds = active_bounds(&layout, &optimum.theta_mm);
    let coarse_evaluations = coarse.as_ref().map_or(0, |c| c.fe_evaluations);
    let result = OptimizationResult {
        method: settings.method,
        variables: layout.names.clone(),
        optimum,
        optimizer_view: best,
        initial: coarse_initial.unwrap_or(phase.initial),
        constraints,
        active_bounds,
        fe_evaluations: coarse_evaluations
            + discarded_evaluations
            + phase.evaluations
            + usize::from(reanalyzed),
        optimum_reanalyzed: reanalyzed,
        start_adopted: phase.start_adopted,
        sensitivity_evaluations: phase.gradients,
        iterations: phase.iterations,
        seconds: start.elapsed().as_secs_f64(),
        status: phase.status,
        coarse,
        optimum_analysis: analysis,
    };
    Ok((result, handover))
}

fn design_of(bounds: &[FrequencyBound], analysis: &ModalAnalysis) -> EvaluatedDesign {
    EvaluatedDesign {
        theta_mm: analysis.design_mm.clone(),
        mass_kg: analysis.mass_kg,
        flexible_hz: analysis.flexible_hz.clone(),
        margins: bounds
            .iter()
            .map(|b| b.margin(analysis.flexible_hz[b.mode]))
            .collect(),
    }
}

/// What one optimization run on one mesh leaves.
struct Phase {
    initial: EvaluatedDesign,
    start_adopted: bool,
    best: EvaluatedDesign,
    best_analysis: Option<Arc<ModalAnalysis>>,
    evaluations: usize,
    gradients: usize,
    iterations: usize,
    status: String,
    /// Whether it stopped because its FE budget was used up.
    budget_used_up: bool,
}

/// Runs the settings' method on `spec`'s mesh from `start_mm` (whose analysis `adopted`, which
/// fits, already holds).
fn run_phase<S: EigenStep>(
    spec: &Spec,
    layout: &Layout,
    start_mm: &[f64],
    factory: EigenStepFactory<S>,
    settings: &OptimizeSettings,
    adopted: Option<AnalyzedStart<S>>,
) -> Result<Phase> {
    let opt = spec
        .optimization
        .as_ref()
        .expect("validated by optimize_geometry");
    let method = format!("{:?}", settings.method).to_lowercase();
    let bar = stage_files::progress_spinner(settings.progress, &method);
    let start_adopted = adopted.is_some();
    let (analyzer, start_analysis) = match adopted {
        Some(AnalyzedStart { analyzer, analysis }) => (analyzer, Some(analysis)),
        None => (ModalAnalyzer::with_solver(spec, factory), None),
    };
    let mut stage = layout.clone();
    let linear = std::mem::take(&mut stage.constraints);
    let mut ev = Evaluator {
        layout: stage,
        linear,
        lower: layout.bounds_mm.iter().map(|b| b[0]).collect(),
        upper: layout.bounds_mm.iter().map(|b| b[1]).collect(),
        removes_ribs: rib_removing_variables(layout),
        bounds: constraints(opt),
        analyzer: analyzer.keep_workspaces(true),
        mass_ref_kg: 1.0,
        last: None,
        best_analysis: None,
        evaluations: 0,
        gradients: 0,
        max_evaluations: settings.max_evaluations,
        best: None,
        feasibility_tol: settings.feasibility_tol,
        bar,
        error: None,
    };
    ev.mass_ref_kg = ev.mass_kg(start_mm)?;
    let x0: Vec<f64> = ev
        .scaled(start_mm)
        .iter()
        .map(|v| v.clamp(0.0, 1.0))
        .collect();
    let initial = match start_analysis {
        Some(analysis) => ev.keep(x0.clone(), analysis),
        None => ev.evaluate(&x0).context("analysis of the initial design")?,
    };
    let (iterations, status) = match settings.method {
        Method::Cobyla => run_cobyla(&mut ev, &x0, settings)?,
        Method::Slp => run_slp(&mut ev, &x0, settings)?,
    };
    ev.bar.finish_and_clear();
    let best = ev
        .best
        .clone()
        .ok_or_else(|| anyhow!("no design evaluated"))?;
    Ok(Phase {
        initial,
        start_adopted,
        best,
        best_analysis: ev.best_analysis.take(),
        evaluations: ev.evaluations,
        gradients: ev.gradients,
        iterations,
        status,
        budget_used_up: ev.evaluations >= ev.max_evaluations,
    })
}

/// The analysis of the optimum on the optimum's own mesh, and, when that took a new FE analysis,
/// the fresh analyzer left at the optimum (the next optimization's [`AnalyzedStart`]).
///
/// The optimizer morphs the mesh topology (element counts and the grading towards the magnets)
/// of the design it started from; the optimum's own topology usually differs, and the result
/// must not depend on the path. When the mesh the best design was analyzed on is exactly the
/// mesh a fresh analysis would build (same topology, same nodes), that analysis is the answer
/// (the eigenpairs differ only by the solver's start, far below its tolerance). Otherwise the
/// optimum is re-analyzed by a fresh analyzer.
fn optimum_analysis<S: EigenStep>(
    spec: &Spec,
    layout: &Layout,
    factory: EigenStepFactory<S>,
    best: &EvaluatedDesign,
    best_analysis: Option<Arc<ModalAnalysis>>,
) -> Result<(Arc<ModalAnalysis>, Option<AnalyzedStart<S>>)> {
    let design = &best.theta_mm;
    if let Some(analysis) = best_analysis {
        let geometry = layout.instantiate(design)?;
        let own_mesh = analysis.model_mesh(&MeshTopology::new(&geometry, &spec.mesh), &geometry)?;
        if analysis.design_mm == *design && analysis.mesh == own_mesh {
            return Ok((analysis, None));
        }
    }
    let mut analyzer = ModalAnalyzer::with_solver(spec, factory);
    let analysis = Arc::new(analyzer.analyze_design(design, None)?);
    let handover = AnalyzedStart {
        analyzer,
        analysis: analysis.clone(),
    };
    Ok((analysis, Some(handover)))
}

fn active_bounds(layout: &Layout, design_mm: &[f64]) -> Vec<(String, String)> {
    layout
        .names
        .iter()
        .zip(&layout.bounds_mm)
        .zip(design_mm)
        .filter_map(|((name, &[lo, hi]), &v)| {
            let span = hi - lo;
            let x = if span > 0.0 { (v - lo) / span } else { 0.0 };
            let side = if x <= 1e-4 {
                "lower"
            } else if x >= 1.0 - 1e-4 {
                "upper"
            } else {
                return None;
            };
            Some((name.clone(), side.to_string()))
        })
        .collect()
}

/// A design in words: `"theta_p = [t_b 1.000, w_e 1.000, s 65.000, w_i 1.000, h_r 20.000] mm"` for
/// the grid family, `"design [mm]: h_outer 12.000, s 40.000"` for a layout (`names`: its variables).
pub fn describe_design(names: &[String], design_mm: &[f64]) -> String {
    let pairs = |short: &dyn Fn(&str) -> String| -> Vec<String> {
        names
            .iter()
            .zip(design_mm)
            .map(|(n, v)| format!("{} {v:.3}", short(n)))
            .collect()
    };
    if names.iter().map(String::as_str).eq(stage_spec::THETA_NAMES) {
        let short = |n: &str| n.trim_end_matches("_mm").to_string();
        return format!("theta_p = [{}] mm", pairs(&short).join(", "));
    }
    format!(
        "design [mm]: {}",
        pairs(&|n: &str| n.to_string()).join(", ")
    )
}
