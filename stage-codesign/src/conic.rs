//! The one place that runs clarabel (the SLP steps of `optimize`, the placement relaxation): quiet
//! default settings, set-up, solve, and the status check, with errors that name the problem.

use anyhow::{anyhow, bail, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolution, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

/// Solves min 1/2 x^T P x + q^T x s.t. A x + s = b, s in `cones`; `what` names the problem in
/// errors. Solved and almost-solved (reduced accuracy) statuses are accepted.
pub fn solve(
    p: &CscMatrix<f64>,
    q: &[f64],
    a: &CscMatrix<f64>,
    b: &[f64],
    cones: &[SupportedConeT<f64>],
    what: &str,
) -> Result<DefaultSolution<f64>> {
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .build()
        .map_err(|e| anyhow!("clarabel settings: {e:?}"))?;
    let mut solver = DefaultSolver::new(p, q, a, b, cones, settings)
        .map_err(|e| anyhow!("clarabel rejected {what}: {e:?}"))?;
    solver.solve();
    let solution = solver.solution;
    if !matches!(
        solution.status,
        SolverStatus::Solved | SolverStatus::AlmostSolved
    ) {
        bail!("{what} ended with clarabel status {:?}", solution.status);
    }
    Ok(solution)
}
