//! The problem in scaled variables with an FE evaluator that counts, caches and keeps the best design.

use super::*;

/// The problem in scaled variables, with an FE evaluator that counts and caches.
pub(super) struct Evaluator<S: EigenStep> {
    /// The stage description whose variables are optimized, without its linear constraints
    /// (`linear`): a design outside them is still a stage (the mass gradient's and COBYLA's
    /// probes go there).
    pub(super) layout: Layout,
    /// The layout's linear constraints between variables.
    pub(super) linear: Vec<stage_spec::layout::LinearConstraint>,
    pub(super) lower: Vec<f64>,
    pub(super) upper: Vec<f64>,
    /// Per variable: whether it can take a rib's height to 0 (see [`rib_removing_variables`]).
    pub(super) removes_ribs: Vec<bool>,
    pub(super) bounds: Vec<FrequencyBound>,
    /// Its topology (`analyzer.topology()`) is the mesh topology of the last analysis, under
    /// which the sensitivities' perturbed meshes are built.
    pub(super) analyzer: ModalAnalyzer<S>,
    pub(super) mass_ref_kg: f64,
    pub(super) last: Option<(Vec<f64>, Arc<ModalAnalysis>, EvaluatedDesign)>,
    /// The analysis of `best`, to hand back as the optimum's when its mesh is the optimum's own.
    pub(super) best_analysis: Option<Arc<ModalAnalysis>>,
    pub(super) evaluations: usize,
    pub(super) gradients: usize,
    pub(super) max_evaluations: usize,
    pub(super) best: Option<EvaluatedDesign>,
    pub(super) feasibility_tol: f64,
    pub(super) bar: indicatif::ProgressBar,
    pub(super) error: Option<EvalError>,
}

impl<S: EigenStep> Evaluator<S> {
    /// The number of design variables.
    pub(super) fn n(&self) -> usize {
        self.lower.len()
    }

    /// The design (mm) of scaled variables `x`. A variable that can take a rib's height to 0 is
    /// put exactly on its bound when within 1e-7 of it: the LP's interior-point solutions land
    /// there only to its tolerance, and a rib a few nanometres high would be a sliver, not an
    /// absent rib.
    pub(super) fn design(&self, x: &[f64]) -> Vec<f64> {
        (0..self.n())
            .map(|k| {
                let mut xk = x[k].clamp(0.0, 1.0);
                if self.removes_ribs[k] {
                    if xk < 1e-7 {
                        xk = 0.0;
                    } else if xk > 1.0 - 1e-7 {
                        xk = 1.0;
                    }
                }
                self.lower[k] + xk * (self.upper[k] - self.lower[k])
            })
            .collect()
    }

    pub(super) fn scaled(&self, design_mm: &[f64]) -> Vec<f64> {
        (0..self.n())
            .map(|k| {
                let span = self.upper[k] - self.lower[k];
                if span > 0.0 {
                    (design_mm[k] - self.lower[k]) / span
                } else {
                    0.0
                }
            })
            .collect()
    }

    /// Closed-form mass (cheap: no FE).
    pub(super) fn mass_kg(&self, design_mm: &[f64]) -> Result<f64> {
        Ok(self
            .layout
            .instantiate(design_mm)?
            .mass_properties()
            .mass_kg)
    }

    pub(super) fn objective_gradient(&self, x: &[f64]) -> Result<Vec<f64>> {
        // Central differences of the closed form: the mass is a low-order polynomial in each
        // variable, so the difference is exact up to rounding (one-sided at a bound: a rib
        // growing from height 0 adds its mass linearly).
        let h = 1e-4;
        (0..self.n())
            .map(|k| {
                let (mut xp, mut xm) = (x.to_vec(), x.to_vec());
                xp[k] = (x[k] + h).min(1.0);
                xm[k] = (x[k] - h).max(0.0);
                if xp[k] <= xm[k] {
                    return Ok(0.0); // a fixed variable
                }
                let dm = self.mass_kg(&self.design(&xp))? - self.mass_kg(&self.design(&xm))?;
                Ok(dm / (xp[k] - xm[k]) / self.mass_ref_kg)
            })
            .collect()
    }

    /// The layout's linear constraints in scaled variables at `x`: rows (a, b) with a.d <= b for
    /// a step d (b >= 0 at a feasible `x`).
    pub(super) fn linear_constraints(&self, x: &[f64]) -> Vec<(Vec<f64>, f64)> {
        let design = self.design(x);
        self.linear
            .iter()
            .map(|c| {
                let mut a = vec![0.0; self.n()];
                for &(k, coef) in &c.lhs.terms {
                    a[k] += coef * (self.upper[k] - self.lower[k]);
                }
                // A hair inside, so that the LP's tolerance cannot leave the step outside.
                let slack = -c.lhs.eval_mm(&design) - LINEAR_CONSTRAINT_MARGIN_MM;
                (a, slack.max(0.0))
            })
            .collect()
    }

    /// FE analysis of scaled design `x` (cached: the last design is not re-analyzed).
    pub(super) fn evaluate(&mut self, x: &[f64]) -> Result<EvaluatedDesign, EvalError> {
        let x: Vec<f64> = x.iter().map(|v| v.clamp(0.0, 1.0)).collect();
        if let Some((lx, _, d)) = &self.last {
            if *lx == x {
                return Ok(d.clone());
            }
        }
        if self.evaluations >= self.max_evaluations {
            return Err(EvalError::BudgetExhausted(self.max_evaluations));
        }
        let design = self.design(&x);
        let warm = self.last.take().map(|(_, a, _)| a);
        // A warm start that fails to converge is retried cold: the previous design's modes are
        // only a starting subspace, never needed for the answer.
        let analysis = match self.analyzer.analyze_design(&design, warm.as_deref()) {
            Ok(a) => Ok(a),
            Err(_) if warm.is_some() => self.analyzer.analyze_design(&design, None),
            Err(e) => Err(e),
        }
        .with_context(|| {
            format!(
                "FE analysis at {}",
                describe_design(&self.layout.names, &design)
            )
        })?;
        self.evaluations += 1;
        Ok(self.keep(x, Arc::new(analysis)))
    }

    /// Makes `analysis` (of scaled design `x`) the last design, and the best if it is.
    pub(super) fn keep(&mut self, x: Vec<f64>, analysis: Arc<ModalAnalysis>) -> EvaluatedDesign {
        let design = self.design_of(&analysis);
        if self.record(&design) {
            self.best_analysis = Some(analysis.clone());
        }
        self.last = Some((x, analysis, design.clone()));
        design
    }

    pub(super) fn design_of(&self, analysis: &ModalAnalysis) -> EvaluatedDesign {
        design_of(&self.bounds, analysis)
    }

    /// Keeps the best design: the lightest feasible one, else the least infeasible one.
    /// Keeps `d` as the best design if it is; returns whether it was.
    pub(super) fn record(&mut self, d: &EvaluatedDesign) -> bool {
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
    pub(super) fn margin_gradients(&mut self, step: f64) -> Result<Vec<Vec<f64>>> {
        let (_, analysis, _) = self.last.as_ref().ok_or_else(|| anyhow!("no design"))?;
        let topology = self
            .analyzer
            .topology()
            .ok_or_else(|| anyhow!("no topology"))?;
        let modes: Vec<usize> = self.bounds.iter().map(|b| b.mode).collect();
        let step_mm: Vec<f64> = (0..self.n())
            .map(|k| step * (self.upper[k] - self.lower[k]))
            .collect();
        let d_lambda =
            eigenvalue_sensitivities_with(&self.layout, topology, analysis, &modes, &step_mm)?;
        self.gradients += 1;
        Ok(self
            .bounds
            .iter()
            .zip(&d_lambda)
            .map(|(b, dl)| {
                let f = analysis.flexible_hz[b.mode];
                let two_pi = 2.0 * std::f64::consts::PI;
                // f = sqrt(lambda) / 2 pi  ->  df = d lambda / (8 pi^2 f)
                (0..self.n())
                    .map(|k| {
                        let df_dmm = dl[k] / (2.0 * two_pi * two_pi * f);
                        b.margin_slope() * df_dmm * (self.upper[k] - self.lower[k])
                    })
                    .collect()
            })
            .collect())
    }
}

/// Per variable of `layout`: whether it appears in the height of a rib whose height can reach 0
/// inside the bounds (a rib that vanishes there).
pub(super) fn rib_removing_variables(layout: &Layout) -> Vec<bool> {
    let mut removes = vec![false; layout.names.len()];
    for rib in &layout.ribs {
        if rib.height.range_mm(&layout.bounds_mm)[0] <= 0.0 {
            for &(k, _) in &rib.height.terms {
                removes[k] = true;
            }
        }
    }
    removes
}

/// How far inside a linear constraint between variables the SLP steps aim, mm.
const LINEAR_CONSTRAINT_MARGIN_MM: f64 = 1e-7;

/// Why the evaluator returned no design.
#[derive(Debug, thiserror::Error)]
pub(super) enum EvalError {
    /// The FE budget is used up: the methods stop and report their best design.
    #[error("the budget of {0} FE evaluations is used up")]
    BudgetExhausted(usize),
    #[error(transparent)]
    Analysis(#[from] anyhow::Error),
}
