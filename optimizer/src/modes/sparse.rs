//! The production eigen step: the sparse shift-invert block Lanczos solver of `crate::eigen`, one
//! instance (symbolic Cholesky) per assembly pattern.

use super::{EigenSolution, EigenStep, ModalAnalyzer, ModesOptions};
use crate::assembly::{AssemblyPattern, SystemMatrices};
use crate::eigen::{EigenSettings, SparseEigenSolver};
use crate::spec::Spec;
use anyhow::{anyhow, Result};
use faer::MatRef;

impl EigenStep for SparseEigenSolver {
    fn solve(
        &mut self,
        system: &SystemMatrices,
        _n_modes: usize,
        rigid_basis: MatRef<'_, f64>,
        warm_start: Option<MatRef<'_, f64>>,
    ) -> Result<EigenSolution> {
        let pairs = SparseEigenSolver::solve(
            self,
            system.k.as_ref(),
            system.m.as_ref(),
            Some(rigid_basis),
            warm_start,
        )
        .map_err(|e| anyhow!("eigen-solver: {e}"))?;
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
}

/// A sparse eigen-solver for `pattern` computing `n_modes` modes (rigid ones included).
pub fn sparse_solver(pattern: &AssemblyPattern, n_modes: usize) -> Result<SparseEigenSolver> {
    let solver = SparseEigenSolver::new(
        pattern.symbolic().as_ref(),
        EigenSettings::default().n_modes(n_modes),
    )
    .map_err(|e| anyhow!("eigen-solver set-up: {e}"))?;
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

/// Runs `optimizer modes`; returns what goes to stdout.
pub fn run_modes(opts: &ModesOptions) -> Result<String> {
    super::run_modes_with(opts, sparse_solver)
}
