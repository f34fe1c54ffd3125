//! The optimization problem: frequency constraints, settings, evaluated designs, the result and
//! the typed errors.

use super::*;

/// The constraints of `spec` as (flexible mode index, kind).
pub(super) fn constraints(spec: &OptimizationSpec) -> Vec<FrequencyBound> {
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
pub(super) struct FrequencyBound {
    pub(super) mode: usize,
    pub(super) upper: bool,
    pub(super) hz: f64,
}

impl FrequencyBound {
    /// The relative margin, >= 0 when satisfied.
    pub(super) fn margin(&self, f_hz: f64) -> f64 {
        if self.upper {
            1.0 - f_hz / self.hz
        } else {
            f_hz / self.hz - 1.0
        }
    }

    /// d margin / d f.
    pub(super) fn margin_slope(&self) -> f64 {
        if self.upper {
            -1.0 / self.hz
        } else {
            1.0 / self.hz
        }
    }

    pub(super) fn describe(&self) -> String {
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
    /// The design variables in mm, in the layout's order (`OptimizationResult::variables`;
    /// theta_p for the grid family).
    pub theta_mm: Vec<f64>,
    pub mass_kg: f64,
    pub flexible_hz: Vec<f64>,
    /// Relative margins of the constraints (>= 0 satisfied), in the order of `constraints`.
    pub margins: Vec<f64>,
}

impl EvaluatedDesign {
    pub(super) fn violation(&self) -> f64 {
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
    /// The design variables' names, in the order of every `theta_mm` (theta_p's for the grid
    /// family).
    pub variables: Vec<String>,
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
    /// Gradients of the constraints the SLP computed (each from the analysis it linearizes at:
    /// no eigen-solve, no assembly).
    pub sensitivity_evaluations: usize,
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
         ({design}, mass {:.4} kg) violates {}; raise --max-evaluations (or \
         [optimization] max_evaluations)",
        .best.mass_kg, describe_violations(.violations)
    )]
    BudgetExhausted {
        used: usize,
        budget: usize,
        /// The best design's variables, named.
        design: String,
        best: Box<EvaluatedDesign>,
        violations: Vec<Violation>,
    },
    /// The method converged, but not to a feasible design.
    #[error(
        "infeasible: no design satisfies {} (the optimizer converged at {design}, mass \
         {:.4} kg, which violates {}; flexible modes {:?} Hz)",
        .violations[0].constraint, .best.mass_kg,
        describe_violations(.violations), .shown_hz
    )]
    Infeasible {
        /// The best design's variables, named.
        design: String,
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
pub(super) fn describe_violations(violations: &[Violation]) -> String {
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
