//! Sequential linear programming with move limits, solved by clarabel.

use super::*;

/// Weight of the constraint violation in the SLP merit function mass/mass_0 + w * sum(max(0, -c)):
/// larger than any Lagrange multiplier of the scaled problem (O(1)), so the merit is exact.
pub(super) const SLP_PENALTY: f64 = 20.0;
/// Initial and largest move limit of the SLP steps (scaled units).
pub(super) const SLP_INITIAL_RADIUS: f64 = 0.1;
pub(super) const SLP_MAX_RADIUS: f64 = 0.5;
/// The SLP stops when the model predicts less merit decrease than this.
pub(super) const SLP_MIN_PREDICTED: f64 = 1e-6;

pub(super) fn merit(d: &EvaluatedDesign, mass_ref_kg: f64) -> f64 {
    d.mass_kg / mass_ref_kg + SLP_PENALTY * d.violation()
}

/// Sequential linear programming with a trust region: each step minimizes the linearized merit
/// within the move limit; a step whose actual merit decrease is below 10 % of the predicted one is
/// rejected and the move limit halved.
pub(super) fn run_slp<S: EigenStep>(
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
        let linear = ev.linear_constraints(&x);
        let step = lp_step(&x, &gradient, &design.margins, &jacobian, &linear, radius)?;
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
pub(super) struct LpStep {
    pub(super) d: Vec<f64>,
    pub(super) model_change: f64,
}

/// min g.d + w sum(s) + eps/2 |d|^2  s.t.  c + J d + s >= 0, s >= 0, a_l.d <= b_l (the layout's
/// linear constraints, `linear`), |d| <= radius, 0 <= x + d <= 1  (the elastic slacks s keep the
/// LP feasible from an infeasible design; the tiny proximal term makes the step unique).
pub(super) fn lp_step(
    x: &[f64],
    gradient: &[f64],
    margins: &[f64],
    jacobian: &[Vec<f64>],
    linear: &[(Vec<f64>, f64)],
    radius: f64,
) -> Result<LpStep> {
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::NonnegativeConeT;
    let n = x.len();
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
    for (a, limit) in linear {
        let mut r = vec![0.0; nz];
        r[..n].copy_from_slice(a);
        rows.push(r);
        b.push(*limit);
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
