//! The production eigen step: the sparse shift-invert block Lanczos solver of `crate::eigen`, one
//! instance (symbolic Cholesky) per assembly pattern.

use super::{EigenSolution, EigenStep, ModalAnalyzer};
use crate::assembly::{AssemblyPattern, SystemMatrices};
use crate::eigen::{EigenError, EigenSettings, SolveWorkspace, SparseEigenSolver};

/// Basis columns per wanted mode of the retry after a stalled solve (twice this in all: 352 for
/// 22 modes, above the 256 of the first attempt's automatic basis).
const RETRY_BASIS_PER_MODE: usize = 8;
/// Residual tolerance of the retry relative to the settings' tolerance.
const RETRY_TOL_FACTOR: f64 = 10.0;
use anyhow::{Context, Result};
use faer::MatRef;
use stage_spec::Spec;

impl EigenStep for SparseEigenSolver {
    type Workspace = SolveWorkspace;

    fn solve(
        &mut self,
        workspace: &mut SolveWorkspace,
        system: &SystemMatrices,
        n_modes: usize,
        rigid_basis: MatRef<'_, f64>,
        warm_start: Option<MatRef<'_, f64>>,
    ) -> Result<EigenSolution> {
        if self.settings().n_modes != n_modes {
            let settings = self.settings().clone().n_modes(n_modes);
            self.set_settings(settings).context("eigen-solver")?;
        }
        let k = system.k.as_ref();
        let m = system.m.as_ref();
        let pairs = match self.solve_in(workspace, k, m, Some(rigid_basis), warm_start) {
            Err(first @ EigenError::NoConvergence { .. }) => {
                if std::env::var_os("FE_EIGEN_STATS").is_some() {
                    eprintln!("eigen: first attempt failed ({first}); retrying");
                }
                // A stalled iteration (the last wanted pair stuck a little above tolerance, seen at
                // ~3e-6 on stages with magnets) gets one more attempt from a fresh random start
                // with a twice larger basis and a 10x looser residual tolerance: the frequencies'
                // error is of the order of the residual squared, the mode shapes' of the residual
                // over the relative gap, both far below the FE discretization error.
                let original = self.settings().clone();
                let retry = original
                    .clone()
                    .tol(RETRY_TOL_FACTOR * original.tol)
                    .max_basis(2 * RETRY_BASIS_PER_MODE * original.n_modes)
                    .max_iterations(2 * original.max_iterations)
                    .seed(original.seed ^ 0x9E37_79B9_7F4A_7C15);
                self.set_settings(retry).context("eigen-solver")?;
                let second = self.solve_in(workspace, k, m, Some(rigid_basis), None);
                self.set_settings(original).context("eigen-solver")?;
                second
            }
            first => first,
        }
        .context("eigen-solver")?;
        if std::env::var_os("FE_EIGEN_STATS").is_some() {
            eprintln!(
                "eigen: {} block steps, K nnz {}, M nonzeros {}, factor nnz {}, {:?}",
                pairs.iterations,
                system.k.val().len(),
                system.m.val().iter().filter(|v| **v != 0.0).count(),
                self.factor_nnz(),
                pairs.stats
            );
        }
        Ok(EigenSolution {
            eigenvalues: pairs.eigenvalues,
            vectors: pairs.vectors,
            factorization_s: pairs.stats.factorization_seconds,
        })
    }

    fn set_threads(&mut self, threads: usize) {
        let settings = self.settings().clone().solve_threads(threads);
        // Only the thread count changes, which the settings' validation always accepts.
        let _ = self.set_settings(settings);
    }
}

/// A sparse eigen-solver for `pattern` computing `n_modes` modes (rigid ones included).
pub fn sparse_solver(pattern: &AssemblyPattern, n_modes: usize) -> Result<SparseEigenSolver> {
    let solver = SparseEigenSolver::new(
        pattern.symbolic().as_ref(),
        EigenSettings::default().n_modes(n_modes),
    )
    .context("eigen-solver set-up")?;
    if std::env::var_os("FE_EIGEN_STATS").is_some() {
        eprintln!(
            "eigen set-up: symbolic Cholesky {:.3} s",
            solver.symbolic_seconds
        );
    }
    Ok(solver)
}

impl ModalAnalyzer<SparseEigenSolver> {
    /// The production analyzer (sparse shift-invert eigen-solver).
    pub fn new(spec: &Spec) -> Self {
        ModalAnalyzer::with_solver(spec, sparse_solver)
    }
}
