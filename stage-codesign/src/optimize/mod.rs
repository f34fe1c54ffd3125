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
//! Everything is solved in scaled variables: x in [0, 1]^5 maps linearly onto the bounds, the
//! objective is mass / (mass of the initial design), and the constraints are relative frequency
//! margins (1 - f/f_low >= 0, f/f_high - 1 >= 0), so all quantities are O(1).

use anyhow::{anyhow, bail, Context, Result};
use serde::Serialize;
use stage_fe::StageGeometry;
use stage_fe::{EigenStep, EigenStepFactory, ModalAnalysis, ModalAnalyzer};
use stage_fe::{Mesh, MeshTopology};
pub use stage_spec::{Method, OptimizationSpec};
use stage_spec::{Spec, ThetaP, THETA_NAMES};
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
    /// The design the analyzer was left at.
    pub fn theta(&self) -> ThetaP {
        self.analysis.theta
    }

    /// Whether an optimization of `spec` can take this over: the same FE model, and `spec`
    /// starts at exactly this design.
    pub fn fits(&self, spec: &Spec) -> bool {
        self.analysis.theta == spec.geometry.theta_p && self.analyzer.spec().same_fe_model(spec)
    }
}

impl<S: EigenStep> std::fmt::Debug for AnalyzedStart<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("AnalyzedStart")
            .field("analysis", &self.analysis)
            .finish_non_exhaustive()
    }
}

/// Minimizes the stage mass of `spec` under its `[optimization]` constraints (paper eq. 2).
///
/// With `settings.coarse_start` (SLP from the spec's own start), the optimization first runs on
/// a mesh twice as coarse (see [`coarse_mesh`]) and then polishes that optimum on the spec's
/// mesh: the long way from a far start costs a fifth per FE evaluation there.
pub fn optimize_geometry<S: EigenStep>(
    spec: &Spec,
    factory: EigenStepFactory<S>,
    settings: &OptimizeSettings,
) -> Result<OptimizationResult, OptimizeError> {
    Ok(optimize_geometry_from(spec, factory, settings, None)?.0)
}

/// [`optimize_geometry`], taking over `analyzed_start` when it [fits](AnalyzedStart::fits) the spec
/// (else it is dropped), and handing back the analyzer left at the optimum for the next
/// optimization (None when the optimum needed no re-analysis: that analyzer has seen the
/// optimization's path, so a start there is analyzed afresh).
pub fn optimize_geometry_from<S: EigenStep>(
    spec: &Spec,
    factory: EigenStepFactory<S>,
    settings: &OptimizeSettings,
    analyzed_start: Option<AnalyzedStart<S>>,
) -> Result<(OptimizationResult, Option<AnalyzedStart<S>>), OptimizeError> {
    let opt = spec.optimization.as_ref().ok_or_else(|| {
        anyhow!("the spec has no [optimization] table (the constraints of eq. 2)")
    })?;
    let budget = settings.max_evaluations;
    opt.validate(spec.modes.flexible_modes)?;
    let start = Instant::now();
    let coarse_mesh = coarse_mesh(spec).filter(|_| settings.coarse_start);
    let (coarse, coarse_initial, fine_start) = match coarse_mesh {
        Some(mesh) if settings.method == Method::Slp => {
            let mut coarse_spec = spec.clone();
            coarse_spec.mesh = mesh.clone();
            let phase = run_phase(&coarse_spec, factory, settings, None)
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
            let theta = ThetaP::from_array(phase.best.theta_mm);
            (Some(summary), Some(phase.initial), theta)
        }
        _ => (None, None, spec.geometry.theta_p),
    };
    let mut fine_spec = spec.clone();
    fine_spec.geometry.theta_p = fine_start;
    let adopted = analyzed_start.filter(|s| s.fits(&fine_spec));
    let mut phase = run_phase(&fine_spec, factory, settings, adopted)?;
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
        phase = run_phase(spec, factory, settings, None)?;
        phase.status = format!(
            "{} (the coarse start ended infeasible on the spec's mesh, worst margin {margin:.4}: \
             re-run on the spec's mesh from the initial design)",
            phase.status
        );
    }
    let best = phase.best.clone();
    let (analysis, handover) = optimum_analysis(spec, factory, &best, phase.best_analysis)?;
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
        return Err(if phase.budget_used_up {
            OptimizeError::BudgetExhausted {
                used: phase.evaluations,
                budget,
                best: Box::new(best),
                violations,
            }
        } else {
            OptimizeError::Infeasible {
                shown_hz: best.flexible_hz[..shown].to_vec(),
                best: Box::new(best),
                violations,
            }
        });
    }
    let active_bounds = active_bounds(spec, &optimum.theta_mm);
    let coarse_evaluations = coarse.as_ref().map_or(0, |c| c.fe_evaluations);
    let result = OptimizationResult {
        method: settings.method,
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
        sensitivity_assemblies: phase.assemblies,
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
        theta_mm: analysis.theta.to_array(),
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
    assemblies: usize,
    iterations: usize,
    status: String,
    /// Whether it stopped because its FE budget was used up.
    budget_used_up: bool,
}

/// Runs the settings' method on `spec`'s mesh from `spec.geometry.theta_p` (whose analysis
/// `adopted`, which fits `spec`, already holds).
fn run_phase<S: EigenStep>(
    spec: &Spec,
    factory: EigenStepFactory<S>,
    settings: &OptimizeSettings,
    adopted: Option<AnalyzedStart<S>>,
) -> Result<Phase> {
    let opt = spec
        .optimization
        .as_ref()
        .expect("validated by optimize_geometry");
    let bounds = spec.geometry.bounds;
    let method = format!("{:?}", settings.method).to_lowercase();
    let bar = stage_files::progress_spinner(settings.progress, &method);
    let start_adopted = adopted.is_some();
    let (analyzer, start_analysis) = match adopted {
        Some(AnalyzedStart { analyzer, analysis }) => (analyzer, Some(analysis)),
        None => (ModalAnalyzer::with_solver(spec, factory), None),
    };
    let mut ev = Evaluator {
        spec: spec.clone(),
        lower: bounds.lower(),
        upper: bounds.upper(),
        bounds: constraints(opt),
        analyzer: analyzer.keep_workspaces(true),
        mass_ref_kg: 1.0,
        last: None,
        best_analysis: None,
        evaluations: 0,
        assemblies: 0,
        max_evaluations: settings.max_evaluations,
        best: None,
        feasibility_tol: settings.feasibility_tol,
        bar,
        error: None,
    };
    ev.mass_ref_kg = ev.mass_kg(&spec.geometry.theta_p)?;
    let x0: Vec<f64> = ev
        .scaled(&spec.geometry.theta_p)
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
        assemblies: ev.assemblies,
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
    factory: EigenStepFactory<S>,
    best: &EvaluatedDesign,
    best_analysis: Option<Arc<ModalAnalysis>>,
) -> Result<(Arc<ModalAnalysis>, Option<AnalyzedStart<S>>)> {
    let theta = ThetaP::from_array(best.theta_mm);
    if let Some(analysis) = best_analysis {
        let geometry = StageGeometry::new(spec, &theta)?;
        let own_mesh = analysis.model_mesh(&MeshTopology::new(&geometry, &spec.mesh), &geometry)?;
        if analysis.theta == theta && analysis.mesh == own_mesh {
            return Ok((analysis, None));
        }
    }
    let mut analyzer = ModalAnalyzer::with_solver(spec, factory);
    let analysis = Arc::new(analyzer.analyze(&theta, None)?);
    let handover = AnalyzedStart {
        analyzer,
        analysis: analysis.clone(),
    };
    Ok((analysis, Some(handover)))
}

fn active_bounds(spec: &Spec, theta_mm: &[f64; 5]) -> Vec<(String, String)> {
    let (lower, upper) = (spec.geometry.bounds.lower(), spec.geometry.bounds.upper());
    (0..5)
        .filter_map(|k| {
            let span = upper[k] - lower[k];
            let x = if span > 0.0 {
                (theta_mm[k] - lower[k]) / span
            } else {
                0.0
            };
            let side = if x <= 1e-4 {
                "lower"
            } else if x >= 1.0 - 1e-4 {
                "upper"
            } else {
                return None;
            };
            Some((THETA_NAMES[k].to_string(), side.to_string()))
        })
        .collect()
}
