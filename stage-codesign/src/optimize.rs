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
use stage_fe::spec::{Spec, ThetaP, THETA_NAMES};
use stage_fe::StageGeometry;
use stage_fe::{EigenStep, EigenStepFactory, ModalAnalysis, ModalAnalyzer};
use stage_fe::{Mesh, MeshTopology};
pub use stage_fe::{Method, OptimizationSpec};
use std::cell::RefCell;
use std::sync::Arc;
use std::time::Instant;

/// The constraints of `spec` as (flexible mode index, kind).
fn constraints(spec: &OptimizationSpec) -> Vec<FrequencyBound> {
    let low = (0..spec.low_modes).map(|mode| FrequencyBound {
        mode,
        upper: true,
        hz: spec.f_low_hz.unwrap_or(f64::NAN),
    });
    let high = (spec.low_modes..spec.low_modes + spec.high_modes).map(|mode| FrequencyBound {
        mode,
        upper: false,
        hz: spec.f_high_hz,
    });
    low.chain(high).collect()
}

/// One frequency constraint: flexible mode `mode` (0-based) at most / at least `hz`.
#[derive(Debug, Clone, Copy)]
struct FrequencyBound {
    mode: usize,
    upper: bool,
    hz: f64,
}

impl FrequencyBound {
    /// The relative margin, >= 0 when satisfied.
    fn margin(&self, f_hz: f64) -> f64 {
        if self.upper {
            1.0 - f_hz / self.hz
        } else {
            f_hz / self.hz - 1.0
        }
    }

    /// d margin / d f.
    fn margin_slope(&self) -> f64 {
        if self.upper {
            -1.0 / self.hz
        } else {
            1.0 / self.hz
        }
    }

    fn describe(&self) -> String {
        let op = if self.upper { "<=" } else { ">=" };
        format!("f_{} {op} {} Hz", self.mode + 1, self.hz)
    }
}

/// Settings of a geometry optimization (defaults from the spec's `[optimization]` table).
#[derive(Debug, Clone)]
pub struct OptimizeSettings {
    pub method: Method,
    pub max_evaluations: usize,
    /// A design is feasible when every relative margin is >= -`feasibility_tol`.
    pub feasibility_tol: f64,
    /// Convergence tolerance on the scaled design vector.
    pub x_tol: f64,
    /// Scaled step of the matrix central differences.
    pub sensitivity_step: f64,
    /// Show a progress bar on stderr.
    pub progress: bool,
    /// Run the SLP on a mesh twice as coarse first (see [`optimize_geometry`]).
    pub coarse_start: bool,
    /// A feasible SLP design is converged when the step predicts less than this relative mass
    /// decrease (the flat s direction otherwise costs many evaluations for 0.03% of mass); 0
    /// leaves only the move-limit test (sweeps: segments and shards must reproduce one chain).
    pub f_tol: f64,
}

impl OptimizeSettings {
    pub fn from_spec(spec: &OptimizationSpec) -> Self {
        OptimizeSettings {
            method: spec.method,
            max_evaluations: spec.max_evaluations,
            feasibility_tol: 1e-3,
            x_tol: 1e-3,
            sensitivity_step: 1e-4,
            progress: false,
            coarse_start: spec.coarse_start,
            f_tol: 1e-3,
        }
    }

    pub fn f_tol(mut self, f_tol: f64) -> Self {
        self.f_tol = f_tol;
        self
    }

    pub fn coarse_start(mut self, coarse_start: bool) -> Self {
        self.coarse_start = coarse_start;
        self
    }

    pub fn method(mut self, method: Method) -> Self {
        self.method = method;
        self
    }

    pub fn progress(mut self, progress: bool) -> Self {
        self.progress = progress;
        self
    }

    pub fn max_evaluations(mut self, n: usize) -> Self {
        self.max_evaluations = n;
        self
    }
}

/// One evaluated design.
#[derive(Debug, Clone, Serialize)]
pub struct EvaluatedDesign {
    pub theta_mm: [f64; 5],
    pub mass_kg: f64,
    pub flexible_hz: Vec<f64>,
    /// Relative margins of the constraints (>= 0 satisfied), in the order of `constraints`.
    pub margins: Vec<f64>,
}

impl EvaluatedDesign {
    fn violation(&self) -> f64 {
        self.margins.iter().map(|m| (-m).max(0.0)).sum()
    }

    /// Every relative margin >= -`tol`.
    pub fn is_feasible(&self, tol: f64) -> bool {
        self.margins.iter().all(|&m| m >= -tol)
    }
}

/// The result of `optimize_geometry`.
#[derive(Debug, Clone, Serialize)]
pub struct OptimizationResult {
    pub method: Method,
    /// The optimum on its own mesh topology (what later stages see): re-analyzed, or the
    /// optimizer's own analysis when its mesh already was the optimum's (`optimum_reanalyzed`).
    pub optimum: EvaluatedDesign,
    /// The optimum as the optimizer saw it (its mesh morphed from the initial design's topology);
    /// feasibility is judged on this one.
    pub optimizer_view: EvaluatedDesign,
    /// The initial design.
    pub initial: EvaluatedDesign,
    /// The constraints, e.g. "f_1 <= 50 Hz".
    pub constraints: Vec<String>,
    /// Design variables at a bound (name, "lower"/"upper").
    pub active_bounds: Vec<(String, String)>,
    /// FE evaluations (eigen-solves), the final re-analysis included when there was one.
    pub fe_evaluations: usize,
    /// Whether the optimum needed a re-analysis on its own mesh (false: the optimizer's mesh
    /// already was that mesh, node for node).
    pub optimum_reanalyzed: bool,
    /// Whether the start design's analysis was taken over from a previous optimization (a
    /// sweep's previous point, see [`AnalyzedStart`]) instead of computed: `fe_evaluations`
    /// does not count it.
    pub start_adopted: bool,
    /// Matrix assemblies for the SLP sensitivities (no eigen-solve each).
    pub sensitivity_assemblies: usize,
    pub iterations: usize,
    pub seconds: f64,
    /// Why the method stopped.
    pub status: String,
    /// The coarse-mesh phase the optimization started with, if any (then `initial` is the
    /// spec's start design on the coarse mesh; the other fields are the spec's mesh's, except
    /// `fe_evaluations`, which counts both phases).
    pub coarse: Option<CoarsePhase>,
    /// The analysis of `optimum` on its own mesh (its top-surface modes are what placement and
    /// control start from).
    #[serde(skip)]
    pub optimum_analysis: Arc<ModalAnalysis>,
}

impl OptimizationResult {
    /// The top-surface modes of the optimum.
    pub fn optimum_surface(&self) -> &stage_fe::SurfaceModes {
        &self.optimum_analysis.surface
    }
}

/// The problem in scaled variables, with an FE evaluator that counts and caches.
struct Evaluator<S: EigenStep> {
    spec: Spec,
    lower: [f64; 5],
    upper: [f64; 5],
    bounds: Vec<FrequencyBound>,
    /// Its topology (`analyzer.topology()`) is the mesh topology of the last analysis, under
    /// which the sensitivities' perturbed meshes are built.
    analyzer: ModalAnalyzer<S>,
    mass_ref_kg: f64,
    last: Option<(Vec<f64>, Arc<ModalAnalysis>, EvaluatedDesign)>,
    /// The analysis of `best`, to hand back as the optimum's when its mesh is the optimum's own.
    best_analysis: Option<Arc<ModalAnalysis>>,
    evaluations: usize,
    assemblies: usize,
    max_evaluations: usize,
    best: Option<EvaluatedDesign>,
    feasibility_tol: f64,
    bar: indicatif::ProgressBar,
    error: Option<EvalError>,
}

impl<S: EigenStep> Evaluator<S> {
    fn theta(&self, x: &[f64]) -> ThetaP {
        let mut v = [0.0; 5];
        for k in 0..5 {
            v[k] = self.lower[k] + x[k].clamp(0.0, 1.0) * (self.upper[k] - self.lower[k]);
        }
        ThetaP::from_array(v)
    }

    fn scaled(&self, theta: &ThetaP) -> Vec<f64> {
        let t = theta.to_array();
        (0..5)
            .map(|k| {
                let span = self.upper[k] - self.lower[k];
                if span > 0.0 {
                    (t[k] - self.lower[k]) / span
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// Closed-form mass (cheap: no FE).
    fn mass_kg(&self, theta: &ThetaP) -> Result<f64> {
        Ok(StageGeometry::new(&self.spec, theta)?
            .mass_properties()
            .mass_kg)
    }

    fn objective_gradient(&self, x: &[f64]) -> Result<[f64; 5]> {
        // Central differences of the closed form: the mass is a low-order polynomial in each
        // variable, so the difference is exact up to rounding.
        let h = 1e-4;
        let mut g = [0.0; 5];
        for k in 0..5 {
            let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
            xp[k] = (x[k] + h).min(1.0);
            xm[k] = (x[k] - h).max(0.0);
            let dm = self.mass_kg(&self.theta(&xp))? - self.mass_kg(&self.theta(&xm))?;
            g[k] = dm / (xp[k] - xm[k]) / self.mass_ref_kg;
        }
        Ok(g)
    }

    /// FE analysis of scaled design `x` (cached: the last design is not re-analyzed).
    fn evaluate(&mut self, x: &[f64]) -> Result<EvaluatedDesign, EvalError> {
        let x: Vec<f64> = x.iter().map(|v| v.clamp(0.0, 1.0)).collect();
        if let Some((lx, _, d)) = &self.last {
            if *lx == x {
                return Ok(d.clone());
            }
        }
        if self.evaluations >= self.max_evaluations {
            return Err(EvalError::BudgetExhausted(self.max_evaluations));
        }
        let theta = self.theta(&x);
        let warm = self.last.take().map(|(_, a, _)| a);
        // A warm start that fails to converge is retried cold: the previous design's modes are
        // only a starting subspace, never needed for the answer.
        let analysis = match self.analyzer.analyze(&theta, warm.as_deref()) {
            Ok(a) => Ok(a),
            Err(_) if warm.is_some() => self.analyzer.analyze(&theta, None),
            Err(e) => Err(e),
        }
        .with_context(|| format!("FE analysis at theta_p = {:?} mm", theta.to_array()))?;
        self.evaluations += 1;
        Ok(self.keep(x, Arc::new(analysis)))
    }

    /// Makes `analysis` (of scaled design `x`) the last design, and the best if it is.
    fn keep(&mut self, x: Vec<f64>, analysis: Arc<ModalAnalysis>) -> EvaluatedDesign {
        let design = self.design_of(&analysis);
        if self.record(&design) {
            self.best_analysis = Some(analysis.clone());
        }
        self.last = Some((x, analysis, design.clone()));
        design
    }

    fn design_of(&self, analysis: &ModalAnalysis) -> EvaluatedDesign {
        design_of(&self.bounds, analysis)
    }

    /// Keeps the best design: the lightest feasible one, else the least infeasible one.
    /// Keeps `d` as the best design if it is; returns whether it was.
    fn record(&mut self, d: &EvaluatedDesign) -> bool {
        let tol = self.feasibility_tol;
        let better = match &self.best {
            None => true,
            Some(b) => {
                let (fb, fd) = (b.is_feasible(tol), d.is_feasible(tol));
                match (fb, fd) {
                    (true, true) => d.mass_kg < b.mass_kg,
                    (false, true) => true,
                    (true, false) => false,
                    (false, false) => d.violation() < b.violation(),
                }
            }
        };
        if better {
            self.best = Some(d.clone());
        }
        let best = self.best.as_ref().expect("set above");
        self.bar.set_message(format!(
            "eval {} | mass {:.4} kg | f {} | best {:.4} kg",
            self.evaluations,
            d.mass_kg,
            self.bounds
                .iter()
                .map(|b| format!("{:.1}", d.flexible_hz[b.mode]))
                .collect::<Vec<_>>()
                .join("/"),
            best.mass_kg
        ));
        self.bar.tick();
        better
    }

    /// Gradients of the margins in scaled variables at the last evaluated design.
    fn margin_gradients(&mut self, step: f64) -> Result<Vec<[f64; 5]>> {
        let (_, analysis, _) = self.last.as_ref().ok_or_else(|| anyhow!("no design"))?;
        let topology = self
            .analyzer
            .topology()
            .ok_or_else(|| anyhow!("no topology"))?;
        let modes: Vec<usize> = self.bounds.iter().map(|b| b.mode).collect();
        let step_mm: Vec<f64> = (0..5)
            .map(|k| step * (self.upper[k] - self.lower[k]))
            .collect();
        let d_lambda =
            eigenvalue_sensitivities_with(&self.spec, topology, analysis, &modes, &step_mm)?;
        self.assemblies += 10;
        Ok(self
            .bounds
            .iter()
            .zip(&d_lambda)
            .map(|(b, dl)| {
                let f = analysis.flexible_hz[b.mode];
                let two_pi = 2.0 * std::f64::consts::PI;
                // f = sqrt(lambda) / 2 pi  ->  df = d lambda / (8 pi^2 f)
                let mut g = [0.0; 5];
                for k in 0..5 {
                    let df_dmm = dl[k] / (2.0 * two_pi * two_pi * f);
                    g[k] = b.margin_slope() * df_dmm * (self.upper[k] - self.lower[k]);
                }
                g
            })
            .collect())
    }
}

/// Why the evaluator returned no design.
#[derive(Debug, thiserror::Error)]
enum EvalError {
    /// The FE budget is used up: the methods stop and report their best design.
    #[error("the budget of {0} FE evaluations is used up")]
    BudgetExhausted(usize),
    #[error(transparent)]
    Analysis(#[from] anyhow::Error),
}

/// One violated frequency constraint of a design.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Violation {
    /// e.g. "f_1 <= 50 Hz".
    pub constraint: String,
    /// The constrained mode's frequency.
    pub f_hz: f64,
    /// By how much the bound is missed, relative to it (0.085: 8.5%).
    pub relative: f64,
}

/// Why a geometry optimization gave no feasible optimum (the typed error of
/// [`optimize_geometry`]).
#[derive(Debug, thiserror::Error)]
pub enum OptimizeError {
    /// The FE budget ran out before a feasible design was found.
    #[error(
        "{used} of {budget} FE evaluations used without a feasible design: the best design \
         (theta_p = {:?} mm, mass {:.4} kg) violates {}; raise --max-evaluations (or \
         [optimization] max_evaluations)",
        .best.theta_mm, .best.mass_kg, describe_violations(.violations)
    )]
    BudgetExhausted {
        used: usize,
        budget: usize,
        best: Box<EvaluatedDesign>,
        violations: Vec<Violation>,
    },
    /// The method converged, but not to a feasible design.
    #[error(
        "infeasible: no design satisfies {} (the optimizer converged at theta_p = {:?} mm, mass \
         {:.4} kg, which violates {}; flexible modes {:?} Hz)",
        .violations[0].constraint, .best.theta_mm, .best.mass_kg,
        describe_violations(.violations), .shown_hz
    )]
    Infeasible {
        best: Box<EvaluatedDesign>,
        /// The most violated first.
        violations: Vec<Violation>,
        /// The lowest flexible modes (the constrained ones and the next).
        shown_hz: Vec<f64>,
    },
    #[error(transparent)]
    Other(#[from] anyhow::Error),
}

impl OptimizeError {
    /// The best design found, when the optimization ended without a feasible one.
    pub fn best_design(&self) -> Option<&EvaluatedDesign> {
        match self {
            OptimizeError::BudgetExhausted { best, .. }
            | OptimizeError::Infeasible { best, .. } => Some(best),
            OptimizeError::Other(_) => None,
        }
    }
}

/// "f_1 <= 50 Hz by 8.5% (54.25 Hz) and f_2 >= 700 Hz by 1.3% (690.90 Hz)".
fn describe_violations(violations: &[Violation]) -> String {
    let parts: Vec<String> = violations
        .iter()
        .map(|v| {
            format!(
                "{} by {:.1}% ({:.2} Hz)",
                v.constraint,
                100.0 * v.relative,
                v.f_hz
            )
        })
        .collect();
    match parts.split_last() {
        None => "no constraint".into(),
        Some((last, [])) => last.clone(),
        Some((last, rest)) => format!("{} and {last}", rest.join(", ")),
    }
}

/// Relative gap below which neighbouring eigenvalues form one cluster (a double mode).
const CLUSTER_REL_GAP: f64 = 1e-3;

/// d lambda / d theta (per mm) of the flexible modes `modes` (0-based) of `analysis`.
///
/// Semi-analytic: phi^T (dK - lambda dM) phi, so no extra eigen-solve is needed. dK and dM are
/// summed over the elements: each element's matrices differentiated exactly in its own box size
/// ([`stage_fe::RayleighGradients`]) times the size's change between the meshes at theta +-
/// `step_mm` (one-sided at a bound; exact, the sizes being affine in theta). A mode
/// in a cluster of (nearly) repeated eigenvalues gets the cluster's mean derivative
/// trace(Phi_c^T (dK - lambda dM) Phi_c) / r: exact for the symmetry-degenerate pairs of the
/// square stage (its r x r matrix is a multiple of the identity), the derivative of the cluster's
/// mean otherwise. `topology` must be the mesh topology of `analysis`.
pub fn eigenvalue_sensitivities_with(
    spec: &Spec,
    topology: &MeshTopology,
    analysis: &ModalAnalysis,
    modes: &[usize],
    step_mm: &[f64],
) -> Result<Vec<[f64; 5]>> {
    let lambdas = &analysis.eigenvalues[6..];
    let clusters: Vec<std::ops::Range<usize>> =
        modes.iter().map(|&m| cluster_of(lambdas, m)).collect();
    // Every mode any constrained cluster needs.
    let lo = clusters.iter().map(|c| c.start).min().unwrap_or(0);
    let hi = clusters.iter().map(|c| c.end).max().unwrap_or(0);
    let needed: Vec<usize> = (lo..hi).collect();
    let bounds = spec.geometry.bounds.to_array();
    let theta = analysis.theta.to_array();
    let gradients = analysis.rayleigh_gradients(&needed);
    let mut result = vec![[0.0; 5]; modes.len()];
    for k in 0..5 {
        let [lo_k, hi_k] = bounds[k];
        let plus = (theta[k] + step_mm[k]).min(hi_k);
        let minus = (theta[k] - step_mm[k]).max(lo_k);
        if plus <= minus {
            continue; // a fixed variable
        }
        let mesh = |value: f64| -> Result<Mesh> {
            let mut t = theta;
            t[k] = value;
            perturbed_mesh(spec, topology, analysis, &ThetaP::from_array(t))
        };
        let slopes = gradients.slopes(&mesh(minus)?, &mesh(plus)?, plus - minus);
        for (out, cluster) in result.iter_mut().zip(&clusters) {
            let r = cluster.len();
            let mut trace = 0.0;
            for c in cluster.clone() {
                let (dk, dm) = slopes[c - lo];
                trace += dk - lambdas[c] * dm;
            }
            out[k] = trace / r as f64;
        }
    }
    Ok(result)
}

/// The index range of the cluster of (nearly) equal eigenvalues containing `mode`.
fn cluster_of(lambdas: &[f64], mode: usize) -> std::ops::Range<usize> {
    let close = |a: f64, b: f64| (a - b).abs() <= CLUSTER_REL_GAP * a.abs().max(b.abs());
    let mut start = mode;
    while start > 0 && close(lambdas[start - 1], lambdas[start]) {
        start -= 1;
    }
    let mut end = mode + 1;
    while end < lambdas.len() && close(lambdas[end - 1], lambdas[end]) {
        end += 1;
    }
    start..end
}

/// The solved mesh of `theta` under `topology`, checked to have the connectivity of the mesh
/// `analysis` was solved on.
fn perturbed_mesh(
    spec: &Spec,
    topology: &MeshTopology,
    analysis: &ModalAnalysis,
    theta: &ThetaP,
) -> Result<Mesh> {
    let reference = &analysis.mesh;
    let mesh = analysis
        .model_mesh(topology, &StageGeometry::new(spec, theta)?)
        .with_context(|| {
            format!(
                "sensitivity perturbation to theta_p = {:?} mm",
                theta.to_array()
            )
        })?;
    let same = mesh.nodes_m.len() == reference.nodes_m.len()
        && mesh.elements.len() == reference.elements.len()
        && mesh
            .elements
            .iter()
            .zip(&reference.elements)
            .all(|(a, b)| a.nodes == b.nodes);
    if !same {
        bail!("the sensitivity perturbation changed the mesh connectivity");
    }
    Ok(mesh)
}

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

/// The first phase of a coarse-start optimization (see [`optimize_geometry`]).
#[derive(Debug, Clone, Serialize)]
pub struct CoarsePhase {
    pub element_size_mm: f64,
    pub min_rib_height_elements: usize,
    /// Its optimum (on the coarse mesh): the start of the phase on the spec's mesh.
    pub optimum: EvaluatedDesign,
    pub fe_evaluations: usize,
    pub iterations: usize,
    pub status: String,
    pub seconds: f64,
}

/// Fewest elements across the plate a coarse-start mesh may have.
const COARSE_MIN_ELEMENTS_ACROSS: f64 = 20.0;

/// The mesh of the coarse phase: elements twice the size, half the elements over the rib height
/// (rounded up); None when that mesh would have fewer than `COARSE_MIN_ELEMENTS_ACROSS` (20)
/// elements across the plate (too coarse to lead the way).
pub fn coarse_mesh(spec: &Spec) -> Option<stage_fe::spec::MeshSpec> {
    let mut mesh = spec.mesh.clone();
    mesh.element_size_mm *= 2.0;
    mesh.min_rib_height_elements = mesh.min_rib_height_elements.div_ceil(2);
    (spec.geometry.plate_side_mm / mesh.element_size_mm >= COARSE_MIN_ELEMENTS_ACROSS)
        .then_some(mesh)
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

/// COBYLA on the scaled problem; the evaluator caches, so objective and constraints of one point
/// cost one FE evaluation.
fn run_cobyla<S: EigenStep>(
    ev: &mut Evaluator<S>,
    x0: &[f64],
    settings: &OptimizeSettings,
) -> Result<(usize, String)> {
    let n_cons = ev.bounds.len();
    let outcome = {
        let cell = RefCell::new(&mut *ev);
        let value = |x: &[f64], which: Option<usize>| -> f64 {
            let mut e = cell.borrow_mut();
            if e.error.is_some() {
                return if which.is_some() { -1e3 } else { 1e3 };
            }
            match e.evaluate(x) {
                Ok(d) => match which {
                    None => d.mass_kg / e.mass_ref_kg,
                    Some(i) => d.margins[i],
                },
                Err(err) => {
                    e.error = Some(err);
                    if which.is_some() {
                        -1e3
                    } else {
                        1e3
                    }
                }
            }
        };
        let objective = |x: &[f64], _: &mut ()| value(x, None);
        let cons: Vec<_> = (0..n_cons)
            .map(|i| {
                let value = &value;
                move |x: &[f64], _: &mut ()| value(x, Some(i))
            })
            .collect();
        let stop = cobyla::StopTols {
            ftol_rel: 1e-7,
            xtol_abs: vec![settings.x_tol * 0.1; 5],
            ..cobyla::StopTols::default()
        };
        cobyla::minimize(
            objective,
            x0,
            &[(0.0, 1.0); 5],
            &cons,
            (),
            settings.max_evaluations.saturating_sub(2).max(1),
            cobyla::RhoBeg::All(0.1),
            Some(stop),
        )
    };
    if let Some(EvalError::Analysis(err)) = ev.error.take() {
        return Err(err);
    }
    let status = match outcome {
        Ok((s, _, _)) => format!("{s:?}"),
        Err((s, _, _)) => format!("{s:?}"),
    };
    Ok((ev.evaluations, status))
}

/// Weight of the constraint violation in the SLP merit function mass/mass_0 + w * sum(max(0, -c)):
/// larger than any Lagrange multiplier of the scaled problem (O(1)), so the merit is exact.
const SLP_PENALTY: f64 = 20.0;
/// Initial and largest move limit of the SLP steps (scaled units).
const SLP_INITIAL_RADIUS: f64 = 0.1;
const SLP_MAX_RADIUS: f64 = 0.5;
/// The SLP stops when the model predicts less merit decrease than this.
const SLP_MIN_PREDICTED: f64 = 1e-6;

fn merit(d: &EvaluatedDesign, mass_ref_kg: f64) -> f64 {
    d.mass_kg / mass_ref_kg + SLP_PENALTY * d.violation()
}

/// Sequential linear programming with a trust region: each step minimizes the linearized merit
/// within the move limit; a step whose actual merit decrease is below 10 % of the predicted one is
/// rejected and the move limit halved.
fn run_slp<S: EigenStep>(
    ev: &mut Evaluator<S>,
    x0: &[f64],
    settings: &OptimizeSettings,
) -> Result<(usize, String)> {
    let mut x = x0.to_vec();
    let mut design = ev.evaluate(&x)?;
    let mut jacobian = ev.margin_gradients(settings.sensitivity_step)?;
    let mut gradient = ev.objective_gradient(&x)?;
    let mut radius = SLP_INITIAL_RADIUS;
    let mut iteration = 0;
    loop {
        iteration += 1;
        let current = merit(&design, ev.mass_ref_kg);
        let step = lp_step(&x, &gradient, &design.margins, &jacobian, radius)?;
        let predicted = current - (design.mass_kg / ev.mass_ref_kg + step.model_change);
        let norm = step.d.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        if predicted < SLP_MIN_PREDICTED || norm < 0.1 * settings.x_tol {
            return Ok((iteration, "converged (no predicted improvement)".into()));
        }
        let mass_decrease: f64 = -gradient
            .iter()
            .zip(&step.d)
            .map(|(g, d)| g * d)
            .sum::<f64>()
            * ev.mass_ref_kg
            / design.mass_kg;
        // The prediction is bounded by the move limit, so f_tol also ends a run whose limit has
        // shrunk: a precision of about f_tol in mass (sweeps set 0, see `f_tol`).
        if design.is_feasible(settings.feasibility_tol) && mass_decrease < settings.f_tol {
            return Ok((
                iteration,
                "converged (feasible, predicted mass decrease below f_tol)".into(),
            ));
        }
        let trial_x: Vec<f64> = x
            .iter()
            .zip(&step.d)
            .map(|(a, b)| (a + b).clamp(0.0, 1.0))
            .collect();
        let trial = match ev.evaluate(&trial_x) {
            Ok(d) => d,
            Err(EvalError::BudgetExhausted(_)) => {
                return Ok((iteration, "FE evaluation budget used up".into()));
            }
            Err(EvalError::Analysis(e)) => return Err(e),
        };
        let ratio = (current - merit(&trial, ev.mass_ref_kg)) / predicted;
        if ratio >= 0.1 {
            x = trial_x;
            design = trial;
            jacobian = ev.margin_gradients(settings.sensitivity_step)?;
            gradient = ev.objective_gradient(&x)?;
            if ratio > 0.75 && norm >= 0.99 * radius {
                radius = (2.0 * radius).min(SLP_MAX_RADIUS);
            }
        } else {
            radius = 0.5 * norm;
        }
        if radius < settings.x_tol {
            return Ok((iteration, "converged (move limit below x_tol)".into()));
        }
        if ev.evaluations >= ev.max_evaluations {
            return Ok((iteration, "FE evaluation budget used up".into()));
        }
    }
}

/// An SLP step and the change of the linearized merit (objective + penalty) it predicts, relative
/// to the current objective.
struct LpStep {
    d: Vec<f64>,
    model_change: f64,
}

/// min g.d + w sum(s) + eps/2 |d|^2  s.t.  c + J d + s >= 0, s >= 0, |d| <= radius,
/// 0 <= x + d <= 1  (the elastic slacks s keep the LP feasible from an infeasible design; the tiny
/// proximal term makes the step unique).
fn lp_step(
    x: &[f64],
    gradient: &[f64; 5],
    margins: &[f64],
    jacobian: &[[f64; 5]],
    radius: f64,
) -> Result<LpStep> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::NonnegativeConeT;
    let n = 5;
    let m = margins.len();
    let nz = n + m;
    let eps = 1e-4;
    let p = CscMatrix::new(
        nz,
        nz,
        (0..=nz).map(|c| c.min(n)).collect(),
        (0..n).collect(),
        vec![eps; n],
    );
    let mut q = gradient.to_vec();
    q.extend(std::iter::repeat_n(SLP_PENALTY, m));
    let mut rows: Vec<Vec<f64>> = Vec::new();
    let mut b = Vec::new();
    for i in 0..m {
        let mut r = vec![0.0; nz];
        for k in 0..n {
            r[k] = -jacobian[i][k];
        }
        r[n + i] = -1.0;
        rows.push(r);
        b.push(margins[i]);
        let mut r = vec![0.0; nz];
        r[n + i] = -1.0;
        rows.push(r);
        b.push(0.0);
    }
    for k in 0..n {
        let mut r = vec![0.0; nz];
        r[k] = 1.0;
        rows.push(r.clone());
        b.push(radius.min(1.0 - x[k]).max(0.0));
        r[k] = -1.0;
        rows.push(r);
        b.push(radius.min(x[k]).max(0.0));
    }
    let a = CscMatrix::from(rows.iter().map(|r| r.iter()));
    let cones = [NonnegativeConeT(b.len())];
    let sol = crate::conic::solve(&p, &q, &a, &b, &cones, "the SLP step subproblem")?;
    let d = sol.x[..n].to_vec();
    let model_violation: f64 = (0..m)
        .map(|i| {
            let lin = margins[i] + (0..n).map(|k| jacobian[i][k] * d[k]).sum::<f64>();
            (-lin).max(0.0)
        })
        .sum();
    let model_change =
        (0..n).map(|k| gradient[k] * d[k]).sum::<f64>() + SLP_PENALTY * model_violation;
    Ok(LpStep { d, model_change })
}
