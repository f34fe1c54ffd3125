//! Sparse generalized symmetric eigen-solver: shift-invert block Lanczos on a sparse Cholesky of
//! K - sigma M, with symbolic/numeric split and warm starts.
//!
//! Solves `K phi = lambda M phi` for the lowest eigenpairs, `K` symmetric positive semi-definite
//! (free-free structures: singular), `M` symmetric positive definite, both sparse with one shared
//! pattern (both triangles stored, sorted row indices).
//!
//! Method (Ericsson & Ruhe, Math. Comp. 35 (1980) 1251; Grimes, Lewis & Simon, SIAM J. Matrix Anal.
//! Appl. 15 (1994) 228):
//! - `K - sigma M = L L^T` (faer supernodal Cholesky, AMD ordering) with a negative shift, so the
//!   factor exists although `K` is singular. The symbolic analysis is done once per pattern in
//!   [`SparseEigenSolver::new`]; each [`SparseEigenSolver::solve`] only refactors numerically.
//! - The operator `OP = (K - sigma M)^{-1} M` is self-adjoint in the M inner product; its largest
//!   eigenvalues `theta = 1 / (lambda - sigma)` are the wanted lowest `lambda`, well separated.
//! - Block Lanczos on `OP` with full M-reorthogonalization (a local classical Gram-Schmidt pass on
//!   the blocks the recurrence couples to, a second full pass whose coefficients enter `T` too,
//!   SVQB), Ritz vectors purified through the Krylov relation (`OP x / theta`),
//!   one multi-right-hand-side triangular solve per block step, Rayleigh-Ritz on the projected
//!   matrix `T = V^T M OP V` after every step, thick restart (Wu & Simon, SIAM J. Matrix Anal.
//!   Appl. 22 (2000) 602) when the basis is full.
//! - A given rigid-body basis is M-orthonormalized, returned as the first eigenpairs and kept out of
//!   the Krylov space (every new block is M-orthogonalized against it).
//! - Converged vectors are checked with their true residual against `K` and `M`; the eigenvalues
//!   returned are Rayleigh quotients `x^T K x` (`x^T M x = 1`).

mod kernels;
pub mod pencils;
#[cfg(test)]
mod tests;

use std::fmt;
use std::time::Instant;

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::linalg::cholesky::llt::factor::{LltError, LltRegularization};
use faer::sparse::linalg::cholesky::{
    factorize_symbolic_cholesky, CholeskySymbolicParams, LltRef, SymbolicCholesky,
    SymmetricOrdering,
};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMat, SymbolicSparseColMatRef};
use faer::{ColRef, Conj, Mat, MatMut, MatRef, Par, Side};

use kernels::{
    gram, m_orthonormalize, product, project_out, sym_spmm, CompactMatrix, OrthoContext,
    Orthonormalized, SplitMix64, SpmmWork,
};

/// Shift `sigma` of the factorized matrix `K - sigma M`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shift {
    /// `sigma = -1e-8 tr(K) / tr(M)`: `tr(K) / tr(M)` is the mean of the pencil's spectrum (high
    /// mesh frequencies), so this is far below the first flexible eigenvalue of structural meshes
    /// yet far above the rounding level of `K`'s null space. If the factorization still finds a
    /// non-positive pivot the magnitude is raised 100x (twice) before giving up.
    Auto,
    /// A fixed shift; must be negative for a singular `K` (any value with `K - sigma M` positive
    /// definite works).
    Fixed(f64),
}

/// Settings of [`SparseEigenSolver`] (builder methods named after the fields).
#[derive(Debug, Clone, PartialEq)]
pub struct EigenSettings {
    /// Eigenpairs wanted in total, rigid-body modes included.
    pub n_modes: usize,
    pub shift: Shift,
    /// Vectors per block (one multi-right-hand-side solve per block step).
    pub block_size: usize,
    /// Largest Krylov basis before a thick restart; 0 picks `n_wanted + 20 block_size`, rounded up
    /// to whole blocks (`n_wanted` excludes the rigid basis). Large on purpose: stage solves need
    /// 11-16 block steps, and a thick restart before convergence left the last pairs' true
    /// residual at a floor of 1e-5 on some stages (see `ResidualHistory`). Only the filled part
    /// costs (memory is touched and orthogonalized against as the basis grows).
    pub max_basis: usize,
    /// Relative residual `||K x - lambda M x|| / (||K x|| + (|lambda| + |sigma|) ||M x||)` every
    /// returned eigenpair must reach. Default 1e-6: the eigenvalues are Rayleigh quotients, whose
    /// error goes with the residual squared (1e-10 relative and better in the tests), and a
    /// 1e-6 residual is far below what mode shapes need.
    pub tol: f64,
    /// Most block steps (multi-right-hand-side solves) before [`EigenError::NoConvergence`].
    pub max_iterations: usize,
    /// Threads for the factorization, solves and block products. Sequential by default: on the
    /// 2-core test machine `Par::rayon(2)` was slower (see docs/02-modal-analysis.md, "Eigen-solver").
    pub par: Par,
    /// Threads the triangular solves split a block's columns over, each solving its share with
    /// the whole factor (1.4x faster solves on 2 cores, where faer's parallel solve was slower);
    /// 0 picks the machine's core count. The pairs do not depend on it.
    pub solve_threads: usize,
    /// Seed of the random part of the starting block (runs are reproducible).
    pub seed: u64,
}

impl Default for EigenSettings {
    fn default() -> Self {
        Self {
            n_modes: 22,
            shift: Shift::Auto,
            block_size: 12,
            max_basis: 0,
            tol: 1e-6,
            max_iterations: 60,
            par: Par::Seq,
            solve_threads: 0,
            seed: 0x5EED_E16E,
        }
    }
}

impl EigenSettings {
    pub fn n_modes(mut self, n_modes: usize) -> Self {
        self.n_modes = n_modes;
        self
    }
    pub fn shift(mut self, shift: Shift) -> Self {
        self.shift = shift;
        self
    }
    pub fn block_size(mut self, block_size: usize) -> Self {
        self.block_size = block_size;
        self
    }
    pub fn max_basis(mut self, max_basis: usize) -> Self {
        self.max_basis = max_basis;
        self
    }
    pub fn tol(mut self, tol: f64) -> Self {
        self.tol = tol;
        self
    }
    pub fn max_iterations(mut self, max_iterations: usize) -> Self {
        self.max_iterations = max_iterations;
        self
    }
    pub fn par(mut self, par: Par) -> Self {
        self.par = par;
        self
    }
    pub fn solve_threads(mut self, solve_threads: usize) -> Self {
        self.solve_threads = solve_threads;
        self
    }
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    fn validate(&self) -> Result<(), EigenError> {
        let bad = |msg: String| Err(EigenError::InvalidSettings(msg));
        if self.n_modes == 0 {
            return bad("n_modes must be at least 1".into());
        }
        if self.block_size == 0 {
            return bad("block_size must be at least 1".into());
        }
        if !(self.tol.is_finite() && self.tol > 0.0 && self.tol < 1.0) {
            return bad(format!("tol must be in (0, 1), got {}", self.tol));
        }
        if self.max_iterations == 0 {
            return bad("max_iterations must be at least 1".into());
        }
        if let Shift::Fixed(sigma) = self.shift {
            if !sigma.is_finite() {
                return bad(format!("shift must be finite, got {sigma}"));
            }
        }
        Ok(())
    }
}

/// Why a solve failed.
#[derive(Debug, Clone, PartialEq)]
pub enum EigenError {
    InvalidSettings(String),
    /// A matrix or block has the wrong shape.
    DimensionMismatch {
        what: &'static str,
        expected: String,
        found: String,
    },
    /// `K` or `M` does not have the pattern the solver was built for.
    PatternMismatch {
        what: &'static str,
    },
    NonFinite {
        what: &'static str,
        index: usize,
    },
    /// The Cholesky factorization of `K - sigma M` met a non-positive pivot.
    NotPositiveDefinite {
        shift: f64,
        pivot: usize,
    },
    /// The rigid basis has (numerically) dependent columns.
    RigidBasisDegenerate {
        columns: usize,
        rank: usize,
    },
    NoConvergence {
        iterations: usize,
        converged: usize,
        wanted: usize,
        worst_residual: f64,
        tol: f64,
    },
    /// Allocation or index overflow inside the sparse factorization, or a breakdown of the dense
    /// kernels on degenerate data.
    Numerical(String),
}

impl fmt::Display for EigenError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidSettings(msg) => write!(f, "invalid eigen-solver settings: {msg}"),
            Self::DimensionMismatch {
                what,
                expected,
                found,
            } => write!(
                f,
                "dimension mismatch: {what} must be {expected}, got {found}"
            ),
            Self::PatternMismatch { what } => write!(
                f,
                "{what} does not have the sparsity pattern the eigen-solver was built for \
                 (K and M must share one pattern, both triangles stored, sorted row indices)"
            ),
            Self::NonFinite { what, index } => {
                write!(f, "{what} contains a non-finite value (entry {index})")
            }
            Self::NotPositiveDefinite { shift, pivot } => write!(
                f,
                "K - sigma M is not positive definite for sigma = {shift:e} (non-positive pivot \
                 {pivot} in the Cholesky factorization): K must be positive semi-definite, M \
                 positive definite and the shift negative"
            ),
            Self::RigidBasisDegenerate { columns, rank } => write!(
                f,
                "the rigid-body basis has {columns} columns but numerical rank {rank} in the M \
                 inner product"
            ),
            Self::NoConvergence {
                iterations,
                converged,
                wanted,
                worst_residual,
                tol,
            } => write!(
                f,
                "eigen-solver did not converge: {converged} of {wanted} eigenpairs below the \
                 relative residual {tol:e} after {iterations} block steps (worst residual \
                 {worst_residual:e})"
            ),
            Self::Numerical(msg) => write!(f, "eigen-solver numerical failure: {msg}"),
        }
    }
}

impl std::error::Error for EigenError {}

/// Timings and counters of one solve.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SolveStats {
    /// The shift actually used.
    pub shift: f64,
    pub factorization_seconds: f64,
    /// Lanczos iteration, Rayleigh-Ritz and residual checks.
    pub iteration_seconds: f64,
    pub total_seconds: f64,
    /// Part of `iteration_seconds` spent in the triangular solves.
    pub triangular_solve_seconds: f64,
    /// Part of `iteration_seconds` spent M-orthogonalizing the new blocks (both passes, SVQB).
    pub orthogonalization_seconds: f64,
    /// Part of `iteration_seconds` spent forming Ritz vectors and their true residuals.
    pub convergence_check_seconds: f64,
    pub restarts: usize,
    /// Set when the run stalled above `tol` and was accepted within 10x of it: the worst
    /// residual reached (see `ResidualHistory`).
    pub stall_residual: Option<f64>,
    /// Columns passed through the triangular solves.
    pub solved_columns: usize,
}

/// The result: `vectors` are M-orthonormal, column `j` belongs to `eigenvalues[j]`.
#[derive(Debug, Clone)]
pub struct EigenPairs {
    /// `omega^2`, rigid-body modes first (those of `rigid_basis`, then ascending).
    pub eigenvalues: Vec<f64>,
    /// `n x n_modes`.
    pub vectors: Mat<f64>,
    /// Block steps (multi-right-hand-side solves) taken.
    pub iterations: usize,
    /// Relative residual of each pair (definition at [`EigenSettings::tol`]).
    pub residuals: Vec<f64>,
    /// How many leading pairs come from the given rigid basis.
    pub n_rigid: usize,
    pub stats: SolveStats,
}

/// The large buffers of a solve: the Cholesky factor's values, the shifted matrix `K - sigma M`
/// and the Krylov basis (`V` and `M V`). A design loop keeps one per
/// worker thread and lends it to whichever solver runs there: memory the process already has is
/// reused instead of being mapped and cleared by the kernel for every solve (that clearing was a
/// third of an optimization's time on the 2-core machine), while the peak stays that of the
/// solves running at the same time.
#[derive(Default)]
pub struct SolveWorkspace {
    factor_values: Vec<f64>,
    shifted_values: Vec<f64>,
    basis: KrylovStorage,
}

/// The buffers a Lanczos run works in: the product scratch and the basis storage.
struct Scratch<'a> {
    products: &'a mut SpmmWork,
    basis: &'a mut KrylovStorage,
}

/// Column-major storage of the Krylov basis `V` and `M V` (see [`Basis`]).
#[derive(Default)]
struct KrylovStorage {
    v: Vec<f64>,
    mv: Vec<f64>,
}

/// Shift-invert block Lanczos solver for one sparsity pattern (one mesh topology); reuse it for
/// every design with that topology.
pub struct SparseEigenSolver {
    pattern: SymbolicSparseColMat<usize>,
    /// faer's symbolic Cholesky (the engine inside `SymbolicLlt`), used directly so the
    /// parallelism is explicit and the factorization workspace is allocated once.
    symbolic: SymbolicCholesky<usize>,
    settings: EigenSettings,
    /// The numeric factorization's scratch requirement (allocated by each factorization).
    factor_workspace_req: StackReq,
    spmm_work: SpmmWork,
    /// M without its exact zeros, for the products (see [`CompactMatrix`]).
    m_compact: CompactMatrix,
    /// Seconds spent in the symbolic analysis (ordering + elimination tree + supernodes).
    pub symbolic_seconds: f64,
}

impl SparseEigenSolver {
    /// Analyses the pattern shared by `K` and `M` (AMD ordering, symbolic Cholesky).
    pub fn new(
        pattern: SymbolicSparseColMatRef<'_, usize>,
        settings: EigenSettings,
    ) -> Result<Self, EigenError> {
        settings.validate()?;
        if pattern.nrows() != pattern.ncols() {
            return Err(EigenError::DimensionMismatch {
                what: "the sparsity pattern",
                expected: "square".into(),
                found: format!("{} x {}", pattern.nrows(), pattern.ncols()),
            });
        }
        let start = Instant::now();
        let symbolic = factorize_symbolic_cholesky(
            pattern,
            Side::Lower,
            SymmetricOrdering::Amd,
            CholeskySymbolicParams::default(),
        )
        .map_err(|e| EigenError::Numerical(format!("symbolic Cholesky failed: {e:?}")))?;
        let factor_workspace_req =
            symbolic.factorize_numeric_llt_scratch::<f64>(settings.par, Default::default());
        let symbolic_seconds = start.elapsed().as_secs_f64();
        Ok(Self {
            pattern: pattern
                .to_owned()
                .map_err(|e| EigenError::Numerical(format!("{e:?}")))?,
            symbolic,
            settings,
            factor_workspace_req,
            spmm_work: SpmmWork::default(),
            m_compact: CompactMatrix::default(),
            symbolic_seconds,
        })
    }

    pub fn settings(&self) -> &EigenSettings {
        &self.settings
    }

    /// Replaces the settings (same pattern and symbolic factorization).
    pub fn set_settings(&mut self, settings: EigenSettings) -> Result<(), EigenError> {
        settings.validate()?;
        self.settings = settings;
        Ok(())
    }

    /// Number of stored entries of the Cholesky factor (a measure of the fill).
    pub fn factor_nnz(&self) -> usize {
        self.symbolic.len_val()
    }

    /// The lowest `settings.n_modes` eigenpairs of `K phi = lambda M phi`.
    ///
    /// `rigid_basis` (n x r) spans the null space of `K`: returned as the first r pairs and
    /// deflated. `warm_start` (n x p): vectors close to the wanted ones (the previous design's
    /// modes) used as the starting block.
    ///
    /// The solve's large buffers are allocated for it and freed afterwards; a design loop should
    /// call [`SparseEigenSolver::solve_in`] with a workspace it keeps.
    pub fn solve(
        &mut self,
        k: SparseColMatRef<'_, usize, f64>,
        m: SparseColMatRef<'_, usize, f64>,
        rigid_basis: Option<MatRef<'_, f64>>,
        warm_start: Option<MatRef<'_, f64>>,
    ) -> Result<EigenPairs, EigenError> {
        self.solve_in(
            &mut SolveWorkspace::default(),
            k,
            m,
            rigid_basis,
            warm_start,
        )
    }

    /// [`SparseEigenSolver::solve`] with the factor, the shifted matrix and the Krylov basis
    /// held in `workspace`, which any solver may reuse afterwards
    /// (whatever its size: the buffers grow as needed and are overwritten before they are read).
    pub fn solve_in(
        &mut self,
        workspace: &mut SolveWorkspace,
        k: SparseColMatRef<'_, usize, f64>,
        m: SparseColMatRef<'_, usize, f64>,
        rigid_basis: Option<MatRef<'_, f64>>,
        warm_start: Option<MatRef<'_, f64>>,
    ) -> Result<EigenPairs, EigenError> {
        let start = Instant::now();
        self.check_matrix("K", k)?;
        self.check_matrix("M", m)?;
        let n = self.pattern.nrows();
        let r = rigid_basis.map_or(0, |x| x.ncols());
        check_block("rigid_basis", rigid_basis, n)?;
        check_block("warm_start", warm_start, n)?;
        if self.settings.n_modes <= r || self.settings.n_modes + 2 > n {
            return Err(EigenError::InvalidSettings(format!(
                "n_modes = {} must exceed the {r} rigid-basis columns and be at most n - 2 = {}",
                self.settings.n_modes,
                n.saturating_sub(2)
            )));
        }
        let par = self.settings.par;

        let mut stats = SolveStats::default();
        let factor_start = Instant::now();
        stats.shift = self.factorize(workspace, k, m)?;
        stats.factorization_seconds = factor_start.elapsed().as_secs_f64();

        let iteration_start = Instant::now();
        let mut rng = SplitMix64::new(self.settings.seed);
        let mut m_compact = std::mem::take(&mut self.m_compact);
        m_compact.refill(m);
        let m = m_compact.as_ref();
        let rigid = match rigid_basis {
            Some(basis) => Some(self.rigid_modes(k, m, basis)?),
            None => None,
        };
        let problem = Problem {
            k,
            m,
            shift: stats.shift,
            k_norm_1: norm_1(k),
            par,
            factor: LltRef::new(&self.symbolic, &workspace.factor_values),
            solve_threads: match self.settings.solve_threads {
                0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
                threads => threads,
            },
        };
        let flexible = lanczos(
            &problem,
            &self.settings,
            rigid.as_ref(),
            warm_start,
            &mut rng,
            &mut Scratch {
                products: &mut self.spmm_work,
                basis: &mut workspace.basis,
            },
            &mut stats,
        );
        let k_norm_1 = problem.k_norm_1;
        self.m_compact = m_compact;
        let flexible = flexible?;
        stats.iteration_seconds = iteration_start.elapsed().as_secs_f64();
        stats.total_seconds = start.elapsed().as_secs_f64();
        Ok(assemble_pairs(rigid, flexible, k_norm_1, n, stats))
    }

    fn check_matrix(
        &self,
        what: &'static str,
        a: SparseColMatRef<'_, usize, f64>,
    ) -> Result<(), EigenError> {
        let n = self.pattern.nrows();
        if a.nrows() != n || a.ncols() != n {
            return Err(EigenError::DimensionMismatch {
                what,
                expected: format!("{n} x {n}"),
                found: format!("{} x {}", a.nrows(), a.ncols()),
            });
        }
        let same_pattern = a.symbolic().col_nnz().is_none()
            && a.col_ptr() == self.pattern.col_ptr()
            && a.row_idx() == self.pattern.row_idx();
        if !same_pattern {
            return Err(EigenError::PatternMismatch { what });
        }
        if let Some(index) = a.val().iter().position(|v| !v.is_finite()) {
            return Err(EigenError::NonFinite { what, index });
        }
        Ok(())
    }

    /// Numeric factorization of `K - sigma M`; returns the shift used.
    fn factorize(
        &mut self,
        workspace: &mut SolveWorkspace,
        k: SparseColMatRef<'_, usize, f64>,
        m: SparseColMatRef<'_, usize, f64>,
    ) -> Result<f64, EigenError> {
        let (mut sigma, retries) = match self.settings.shift {
            Shift::Fixed(sigma) => (sigma, 0),
            Shift::Auto => (auto_shift(k, m), 2),
        };
        let mut attempt = 0;
        // Exact growth: a workspace serves solvers of several sizes, and the amortized doubling of
        // `resize` could hold twice the largest factor.
        let len = self.symbolic.len_val();
        let values = &mut workspace.factor_values;
        values.reserve_exact(len.saturating_sub(values.len()));
        values.resize(len, 0.0);
        // The scratch is only needed here: freed before the iterations, it does not add to the
        // solve's peak.
        let mut scratch = MemBuffer::try_new(self.factor_workspace_req).map_err(|_| {
            EigenError::Numerical("out of memory for the factorization workspace".into())
        })?;
        loop {
            workspace.shifted_values.clear();
            workspace.shifted_values.reserve_exact(k.val().len());
            workspace.shifted_values.extend(
                k.val()
                    .iter()
                    .zip(m.val())
                    .map(|(&kv, &mv)| kv - sigma * mv),
            );
            let shifted = SparseColMatRef::new(self.pattern.as_ref(), &workspace.shifted_values);
            let result = self.symbolic.factorize_numeric_llt(
                &mut workspace.factor_values,
                shifted,
                Side::Lower,
                LltRegularization::default(),
                self.settings.par,
                MemStack::new(&mut scratch),
                Default::default(),
            );
            match result {
                Ok(_) => return Ok(sigma),
                Err(LltError::NonPositivePivot { index }) => {
                    if attempt == retries {
                        return Err(EigenError::NotPositiveDefinite {
                            shift: sigma,
                            pivot: index,
                        });
                    }
                }
            }
            attempt += 1;
            sigma *= 100.0;
        }
    }

    /// M-orthonormalizes the rigid basis and diagonalizes `K` on it.
    fn rigid_modes(
        &mut self,
        k: SparseColMatRef<'_, usize, f64>,
        m: SparseColMatRef<'_, usize, f64>,
        basis: MatRef<'_, f64>,
    ) -> Result<RitzPairs, EigenError> {
        let (n, r) = (basis.nrows(), basis.ncols());
        let par = self.settings.par;
        if let Some(index) = (0..r)
            .flat_map(|j| (0..n).map(move |i| (i, j)))
            .position(|(i, j)| !basis[(i, j)].is_finite())
        {
            return Err(EigenError::NonFinite {
                what: "rigid_basis",
                index,
            });
        }
        let mut x = basis.to_owned();
        let mut mx = Mat::zeros(n, r);
        sym_spmm(m, x.as_ref(), mx.as_mut(), par, &mut self.spmm_work);
        // SVQB twice: the second pass brings M-orthonormality to rounding level even for a basis
        // with very different column scales (translations vs rotations).
        for _pass in 0..2 {
            let g = kernels::symmetric_part(gram_of(x.as_ref(), mx.as_ref(), par).as_ref());
            let evd = g
                .self_adjoint_eigen(Side::Lower)
                .map_err(|e| EigenError::Numerical(format!("{e:?}")))?;
            let d = evd.S().column_vector();
            let d_max = (0..r).map(|i| d[i]).fold(0.0f64, f64::max);
            let rank = (0..r).filter(|&i| d[i] > 1e-20 * d_max).count();
            if rank < r || d_max.is_nan() || d_max <= 0.0 {
                return Err(EigenError::RigidBasisDegenerate { columns: r, rank });
            }
            let to_orthonormal = Mat::from_fn(r, r, |i, j| evd.U()[(i, j)] / d[j].sqrt());
            x = product(x.as_ref(), to_orthonormal.as_ref(), par);
            mx = product(mx.as_ref(), to_orthonormal.as_ref(), par);
        }
        let mut kx = Mat::zeros(n, r);
        sym_spmm(k, x.as_ref(), kx.as_mut(), par, &mut self.spmm_work);
        let a = kernels::symmetric_part(gram_of(x.as_ref(), kx.as_ref(), par).as_ref());
        let evd = a
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| EigenError::Numerical(format!("{e:?}")))?;
        let u = evd.U();
        let x = product(x.as_ref(), u, par);
        let mx = product(mx.as_ref(), u, par);
        let kx = product(kx.as_ref(), u, par);
        Ok(RitzPairs::from_vectors(x, mx, kx))
    }
}

fn gram_of(lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut g = Mat::zeros(lhs.ncols(), rhs.ncols());
    gram(g.as_mut(), lhs, rhs, par);
    g
}

fn check_block(
    what: &'static str,
    block: Option<MatRef<'_, f64>>,
    n: usize,
) -> Result<(), EigenError> {
    let Some(block) = block else { return Ok(()) };
    if block.nrows() != n {
        return Err(EigenError::DimensionMismatch {
            what,
            expected: format!("{n} rows"),
            found: format!("{} rows", block.nrows()),
        });
    }
    for j in 0..block.ncols() {
        for i in 0..n {
            if !block[(i, j)].is_finite() {
                return Err(EigenError::NonFinite {
                    what,
                    index: j * n + i,
                });
            }
        }
    }
    Ok(())
}

/// See [`Shift::Auto`].
fn auto_shift(k: SparseColMatRef<'_, usize, f64>, m: SparseColMatRef<'_, usize, f64>) -> f64 {
    let trace = |a: SparseColMatRef<'_, usize, f64>| -> f64 {
        (0..a.ncols())
            .map(|j| {
                a.row_idx_of_col(j)
                    .zip(a.val_of_col(j))
                    .filter(|&(i, _)| i == j)
                    .map(|(_, &v)| v)
                    .sum::<f64>()
            })
            .sum()
    };
    let (tk, tm) = (trace(k), trace(m));
    if tk > 0.0 && tm > 0.0 {
        -1e-8 * tk / tm
    } else {
        -1.0
    }
}

/// What the Lanczos iteration works on.
struct Problem<'a> {
    k: SparseColMatRef<'a, usize, f64>,
    m: SparseColMatRef<'a, usize, f64>,
    shift: f64,
    k_norm_1: f64,
    par: Par,
    factor: LltRef<'a, usize, f64>,
    /// Threads of the triangular solves (at least 1).
    solve_threads: usize,
}

/// Least columns a solve thread gets: narrower shares lose the multi-right-hand-side speed.
const MIN_COLUMNS_PER_SOLVE_THREAD: usize = 4;

impl Problem<'_> {
    /// Workspace of [`Problem::solve_in_place`] for blocks of up to `block` columns.
    fn solve_workspace(&self, block: usize) -> Vec<MemBuffer> {
        let threads = self.solve_threads_for(block);
        let share = block.div_ceil(threads);
        let scratch = self
            .factor
            .symbolic()
            .solve_in_place_scratch::<f64>(share, self.par);
        (0..threads).map(|_| MemBuffer::new(scratch)).collect()
    }

    fn solve_threads_for(&self, columns: usize) -> usize {
        self.solve_threads
            .min(columns / MIN_COLUMNS_PER_SOLVE_THREAD)
            .max(1)
    }

    /// `rhs <- (K - sigma M)^{-1} rhs`: multi-right-hand-side solves, the columns split over
    /// the workspace's threads (each streams the whole factor; the solves are bound by memory
    /// traffic and dense kernels, not by synchronization).
    fn solve_in_place(&self, rhs: &mut Mat<f64>, workspace: &mut [MemBuffer]) {
        let threads = self.solve_threads_for(rhs.ncols()).min(workspace.len());
        let share = rhs.ncols().div_ceil(threads);
        let (factor, par) = (self.factor, self.par);
        let solve = move |cols: MatMut<'_, f64>, stack: &mut MemBuffer| {
            factor.solve_in_place_with_conj(Conj::No, cols, par, MemStack::new(stack));
        };
        if threads == 1 {
            solve(rhs.as_mut(), &mut workspace[0]);
            return;
        }
        let (own_stack, other_stacks) = workspace[..threads]
            .split_first_mut()
            .expect("one stack a thread");
        let (own, mut tail) = rhs.as_mut().split_at_col_mut(share);
        std::thread::scope(|scope| {
            for stack in other_stacks {
                let width = share.min(tail.ncols());
                let (cols, next) = tail.split_at_col_mut(width);
                tail = next;
                scope.spawn(move || solve(cols, stack));
            }
            solve(own, own_stack);
        });
    }
}

/// Column sums of |A| (max): the scale of the rounding error of `A x`.
fn norm_1(a: SparseColMatRef<'_, usize, f64>) -> f64 {
    (0..a.ncols())
        .map(|j| a.val_of_col(j).iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// The eigenvalue scale of the zero modes' residuals: the smallest `|lambda|` that is not a zero
/// mode (above 1e-6 of the largest), i.e. the first flexible eigenvalue.
fn first_flexible(lambda: &[f64]) -> f64 {
    let top = lambda.iter().fold(0.0f64, |a, &l| a.max(l.abs()));
    lambda
        .iter()
        .map(|l| l.abs())
        .filter(|&l| l > 1e-6 * top)
        .fold(top, f64::min)
}

/// Relative residual of a pair (definition at [`EigenSettings::tol`]), and the level below which
/// rounding in `K x` makes it meaningless (`100 eps ||K||_1 ||x||` over the same denominator).
fn relative_residual(
    lambda: f64,
    x: ColRef<'_, f64>,
    kx: ColRef<'_, f64>,
    mx: ColRef<'_, f64>,
    lambda_low: f64,
    k_norm_1: f64,
) -> (f64, f64) {
    let mut r2 = 0.0;
    for i in 0..kx.nrows() {
        let d = kx[i] - lambda * mx[i];
        r2 += d * d;
    }
    let denominator = kx.norm_l2() + lambda.abs().max(lambda_low) * mx.norm_l2();
    let floor = 100.0 * f64::EPSILON * k_norm_1 * x.norm_l2() / denominator;
    (r2.sqrt() / denominator, floor)
}

/// Eigenpairs with their M- and K-images.
struct RitzPairs {
    lambda: Vec<f64>,
    x: Mat<f64>,
    mx: Mat<f64>,
    kx: Mat<f64>,
}

impl RitzPairs {
    /// Rayleigh quotients of the columns of `x`.
    fn from_vectors(x: Mat<f64>, mx: Mat<f64>, kx: Mat<f64>) -> Self {
        let lambda = (0..x.ncols())
            .map(|j| x.col(j).transpose() * kx.col(j) / (x.col(j).transpose() * mx.col(j)))
            .collect();
        Self { lambda, x, mx, kx }
    }

    /// Rayleigh-Ritz on the span of the columns (`x^T M x = I`, `x^T K x` diagonal): restores
    /// the M-orthonormality the purification (see [`ritz_vectors`]) perturbs at the level of the
    /// residual. Pairs come out with ascending `lambda`.
    fn orthonormalized(self, par: Par) -> Result<Self, EigenError> {
        let breakdown =
            |e| EigenError::Numerical(format!("Rayleigh-Ritz on the Ritz vectors: {e:?}"));
        let p = self.x.ncols();
        let g = kernels::symmetric_part(gram_of(self.x.as_ref(), self.mx.as_ref(), par).as_ref());
        let evd = g.self_adjoint_eigen(Side::Lower).map_err(breakdown)?;
        let d = evd.S().column_vector();
        // NaN-safe: a NaN fails `> 0` too.
        if !(0..p).all(|i| d[i] > 0.0) {
            return Err(EigenError::Numerical(
                "the purified Ritz vectors are linearly dependent".into(),
            ));
        }
        let to_orthonormal = Mat::from_fn(p, p, |i, j| evd.U()[(i, j)] / d[j].sqrt());
        let a = gram_of(self.x.as_ref(), self.kx.as_ref(), par);
        let a = to_orthonormal.transpose() * a * to_orthonormal.as_ref();
        let evd = kernels::symmetric_part(a.as_ref())
            .self_adjoint_eigen(Side::Lower)
            .map_err(breakdown)?;
        let transform = to_orthonormal * evd.U();
        Ok(Self::from_vectors(
            product(self.x.as_ref(), transform.as_ref(), par),
            product(self.mx.as_ref(), transform.as_ref(), par),
            product(self.kx.as_ref(), transform.as_ref(), par),
        ))
    }

    /// `(residual, rounding floor)` of every pair.
    fn residuals(&self, lambda_low: f64, k_norm_1: f64) -> Vec<(f64, f64)> {
        (0..self.x.ncols())
            .map(|j| {
                relative_residual(
                    self.lambda[j],
                    self.x.col(j),
                    self.kx.col(j),
                    self.mx.col(j),
                    lambda_low,
                    k_norm_1,
                )
            })
            .collect()
    }
}

/// The Krylov basis: `v` holds `locked` rigid vectors, then the Lanczos vectors; `mv = M v`;
/// `t` (Lanczos part only) is `V^T M OP V`. Columns `complete..filled` are the active block whose
/// image under `OP` has not been computed yet.
struct Basis<'w> {
    n: usize,
    /// Column-major `n x capacity` buffers; columns at and beyond `locked + filled` hold stale
    /// values from earlier solves and are never read before they are written.
    v: &'w mut Vec<f64>,
    mv: &'w mut Vec<f64>,
    t: Mat<f64>,
    locked: usize,
    complete: usize,
    filled: usize,
    /// First Lanczos column `OP V_active` couples to in exact arithmetic: the previous block, or 0
    /// (the kept Ritz vectors) right after a start or thick restart.
    coupled_from: usize,
}

impl<'w> Basis<'w> {
    /// An empty basis of `columns` columns at most, in `storage`.
    fn new(storage: &'w mut KrylovStorage, n: usize, columns: usize, locked: usize) -> Self {
        for buffer in [&mut storage.v, &mut storage.mv] {
            // Reserved, not filled: the basis grows as it fills, and zeroing all columns at the
            // start would touch memory most solves never use.
            buffer.reserve_exact((n * columns).saturating_sub(buffer.len()));
        }
        Basis {
            n,
            v: &mut storage.v,
            mv: &mut storage.mv,
            t: Mat::zeros(columns - locked, columns - locked),
            locked,
            complete: 0,
            filled: 0,
            coupled_from: 0,
        }
    }

    /// Columns `first..first + count` of `V` and `M V` (absolute, locked included).
    fn columns(&self, first: usize, count: usize) -> (MatRef<'_, f64>, MatRef<'_, f64>) {
        let range = first * self.n..(first + count) * self.n;
        (
            MatRef::from_column_major_slice(&self.v[range.clone()], self.n, count),
            MatRef::from_column_major_slice(&self.mv[range], self.n, count),
        )
    }

    fn cols(&self, from: usize, to: usize) -> (MatRef<'_, f64>, MatRef<'_, f64>) {
        self.columns(self.locked + from, to - from)
    }

    /// Locked + Lanczos columns `0..to`.
    fn prefix(&self, to: usize) -> (MatRef<'_, f64>, MatRef<'_, f64>) {
        self.columns(0, self.locked + to)
    }

    fn write(&mut self, at: usize, x: MatRef<'_, f64>, mx: MatRef<'_, f64>) {
        self.write_columns(self.locked + at, x, mx);
    }

    /// Writes `x`, `mx` into the absolute columns from `first` on.
    fn write_columns(&mut self, first: usize, x: MatRef<'_, f64>, mx: MatRef<'_, f64>) {
        let n = self.n;
        let range = first * n..(first + x.ncols()) * n;
        for buffer in [&mut *self.v, &mut *self.mv] {
            if buffer.len() < range.end {
                buffer.resize(range.end, 0.0);
            }
        }
        MatMut::from_column_major_slice_mut(&mut self.v[range.clone()], n, x.ncols()).copy_from(x);
        MatMut::from_column_major_slice_mut(&mut self.mv[range], n, x.ncols()).copy_from(mx);
    }

    /// Sets the symmetric pair of blocks `t[rows, cols]` and `t[cols, rows]`.
    fn set_t(&mut self, row0: usize, col0: usize, block: MatRef<'_, f64>) {
        for j in 0..block.ncols() {
            for i in 0..block.nrows() {
                self.t[(row0 + i, col0 + j)] = block[(i, j)];
                self.t[(col0 + j, row0 + i)] = block[(i, j)];
            }
        }
    }
}

/// Blocks beyond the wanted pairs in the automatic `max_basis`.
const AUTO_BASIS_BLOCKS: usize = 20;

/// Block sizes for a problem: `(block, max_basis, keep_on_restart)`.
fn basis_layout(
    settings: &EigenSettings,
    wanted: usize,
    available: usize,
    warm: usize,
) -> (usize, usize, usize) {
    let mut block = settings.block_size.max(warm.min(available / 3)).max(1);
    block = block.min(((available - wanted) / 2).max(1));
    let auto_basis = (wanted + AUTO_BASIS_BLOCKS * block).div_ceil(block) * block;
    let max_basis = if settings.max_basis == 0 {
        auto_basis
    } else {
        settings.max_basis.max(wanted + 2 * block)
    };
    let max_basis = max_basis.min(available);
    let keep = (max_basis - 2 * block).min(wanted + block).max(wanted);
    (block, max_basis, keep)
}

/// The converged wanted pairs of [`lanczos`].
struct LanczosResult {
    pairs: RitzPairs,
    /// Zero modes found (and locked) on the way, when no rigid basis was given.
    zero_modes: Option<RitzPairs>,
    /// See [`first_flexible`].
    lambda_low: f64,
    iterations: usize,
}

/// How one Lanczos run ended.
enum Outcome {
    Converged(RitzPairs),
    /// Converged zero modes to lock, and the next Ritz vectors to restart from. Without a rigid
    /// basis the first blocks carry the null space amplified by `1 / |sigma|`; the solves' rounding
    /// then pollutes the flexible part of the Krylov relation (relative `eps lambda_max / |sigma|`),
    /// so the null space is locked and the iteration restarted clean.
    ZeroModes {
        zero: RitzPairs,
        restart: Mat<f64>,
    },
}

/// Shift-invert block Lanczos: locks the zero modes first when no rigid basis is given (see
/// [`Outcome::ZeroModes`]), then iterates on the M-orthogonal complement of the locked vectors.
fn lanczos(
    problem: &Problem<'_>,
    settings: &EigenSettings,
    rigid: Option<&RitzPairs>,
    warm_start: Option<MatRef<'_, f64>>,
    rng: &mut SplitMix64,
    scratch: &mut Scratch<'_>,
    stats: &mut SolveStats,
) -> Result<LanczosResult, EigenError> {
    let n = problem.k.nrows();
    let mut start = match warm_start {
        Some(warm) => warm.to_owned(),
        None => Mat::zeros(n, 0),
    };
    let mut zero_modes: Option<RitzPairs> = None;
    let mut iterations = 0;
    loop {
        let locked = match (rigid, &zero_modes) {
            (Some(r), _) => Some(r),
            (None, Some(z)) => Some(z),
            (None, None) => None,
        };
        let detect_zero_modes = rigid.is_none() && zero_modes.is_none();
        let run = LanczosRun {
            problem,
            settings,
            locked,
            detect_zero_modes,
        };
        match run.iterate(start.as_ref(), &mut iterations, rng, scratch, stats)? {
            Outcome::Converged(pairs) => {
                let mut all: Vec<f64> = pairs.lambda.clone();
                if let Some(locked) = locked {
                    all.extend_from_slice(&locked.lambda);
                }
                return Ok(LanczosResult {
                    pairs,
                    zero_modes,
                    lambda_low: first_flexible(&all),
                    iterations,
                });
            }
            Outcome::ZeroModes { zero, restart } => {
                zero_modes = Some(zero);
                start = restart;
            }
        }
    }
}

/// One Lanczos run on the complement of `locked`.
struct LanczosRun<'a, 'p> {
    problem: &'a Problem<'p>,
    settings: &'a EigenSettings,
    locked: Option<&'a RitzPairs>,
    detect_zero_modes: bool,
}

impl LanczosRun<'_, '_> {
    fn iterate(
        &self,
        start: MatRef<'_, f64>,
        iterations: &mut usize,
        rng: &mut SplitMix64,
        scratch: &mut Scratch<'_>,
        stats: &mut SolveStats,
    ) -> Result<Outcome, EigenError> {
        let (work, storage) = (&mut *scratch.products, &mut *scratch.basis);
        let (problem, settings) = (self.problem, self.settings);
        let n = problem.k.nrows();
        let par = problem.par;
        let locked = self.locked.map_or(0, |r| r.x.ncols());
        let wanted = settings.n_modes - locked;
        let start = self.outside_locked_span(start, work);
        let (block, max_basis, keep) = basis_layout(settings, wanted, n - locked, start.ncols());
        let mut basis = Basis::new(storage, n, locked + max_basis, locked);
        if let Some(lock) = self.locked {
            basis.write_columns(0, lock.x.as_ref(), lock.mx.as_ref());
        }
        let mut solve_stack = problem.solve_workspace(block);
        // Starting block: the given vectors, topped up with random ones.
        let mut first = Mat::from_fn(n, block, |_, _| rng.next_signed_unit());
        let used = start.ncols().min(block);
        first
            .as_mut()
            .subcols_mut(0, used)
            .copy_from(start.as_ref().subcols(0, used));
        let m_first =
            orthonormalize_against(&basis, 0, &mut first, &vec![0.0; block], problem, rng, work)?
                .m_w;
        basis.write(0, first.as_ref(), m_first.as_ref());
        basis.filled = block;

        let mut buffers = StepBuffers::new(n, block);
        let mut ritz_tol = 0.1 * settings.tol;
        // (converged pairs, worst residual) at the last true-residual check.
        let mut last_check = (0usize, f64::INFINITY);
        let mut history = ResidualHistory::default();
        let no_convergence =
            |iterations: usize, (converged, worst): (usize, f64)| EigenError::NoConvergence {
                iterations,
                converged,
                wanted,
                worst_residual: worst,
                tol: settings.tol,
            };
        loop {
            if *iterations >= settings.max_iterations {
                return Err(no_convergence(*iterations, last_check));
            }
            expand(
                &mut basis,
                problem,
                &mut buffers,
                &mut solve_stack,
                rng,
                work,
                stats,
            )?;
            *iterations += 1;
            stats.solved_columns += block;
            if basis.complete < wanted {
                continue;
            }
            let ritz = rayleigh_ritz(&basis)?;
            if self.detect_zero_modes {
                if let Some(outcome) = self.lock_zero_modes(&basis, &ritz, block, work) {
                    return Ok(outcome);
                }
            }
            // After a failed check the true residuals are checked every step: the Ritz estimates
            // can keep falling while a residual sits at its floor (see `ResidualHistory`).
            if history.checking() || (0..wanted).all(|i| ritz.estimate[i] < ritz_tol) {
                let check_start = Instant::now();
                let pairs = ritz_vectors(&basis, &ritz, 0..wanted, problem, work);
                let residuals = self.residuals(&pairs);
                stats.convergence_check_seconds += check_start.elapsed().as_secs_f64();
                let within = |factor: f64| {
                    move |&(res, floor): &(f64, f64)| res <= (factor * settings.tol).max(floor)
                };
                let converged = within(1.0);
                if residuals.iter().all(converged) {
                    return Ok(Outcome::Converged(pairs.orthonormalized(par)?));
                }
                let worst = residuals.iter().fold(0.0f64, |a, &(res, _)| a.max(res));
                last_check = (residuals.iter().filter(|r| converged(r)).count(), worst);
                history.push(worst);
                if history.stalled() {
                    if residuals.iter().all(within(STALL_TOL_FACTOR)) {
                        stats.stall_residual = Some(worst);
                        return Ok(Outcome::Converged(pairs.orthonormalized(par)?));
                    }
                    return Err(no_convergence(*iterations, last_check));
                }
                // Calibrate the Ritz estimate against the true residual for the next check.
                for (i, &(res, floor)) in residuals.iter().enumerate() {
                    if res > settings.tol.max(floor) {
                        ritz_tol = ritz_tol.min(0.5 * settings.tol * ritz.estimate[i] / res);
                    }
                }
            }
            if basis.filled + block > max_basis {
                thick_restart(&mut basis, &ritz, keep, par);
                stats.restarts += 1;
            }
        }
    }

    /// `(residual, rounding floor)` of `pairs` (see [`relative_residual`]).
    fn residuals(&self, pairs: &RitzPairs) -> Vec<(f64, f64)> {
        let mut all = pairs.lambda.clone();
        if let Some(lock) = self.locked {
            all.extend_from_slice(&lock.lambda);
        }
        pairs.residuals(first_flexible(&all), self.problem.k_norm_1)
    }

    /// The start columns that are not (numerically) in the span of the locked vectors: a warm start
    /// taken from a previous result carries its rigid columns, which would only be projected away.
    fn outside_locked_span(&self, start: MatRef<'_, f64>, work: &mut SpmmWork) -> Mat<f64> {
        let Some(lock) = self.locked else {
            return start.to_owned();
        };
        if start.ncols() == 0 {
            return start.to_owned();
        }
        let par = self.problem.par;
        let mut m_start = Mat::zeros(start.nrows(), start.ncols());
        sym_spmm(self.problem.m, start, m_start.as_mut(), par, work);
        let along_locked = gram_of(lock.mx.as_ref(), start, par);
        let kept: Vec<usize> = (0..start.ncols())
            .filter(|&j| {
                let norm2 = start.col(j).transpose() * m_start.col(j);
                let locked2: f64 = (0..along_locked.nrows())
                    .map(|i| along_locked[(i, j)].powi(2))
                    .sum();
                norm2 - locked2 > 1e-6 * norm2
            })
            .collect();
        Mat::from_fn(start.nrows(), kept.len(), |i, j| start[(i, kept[j])])
    }

    /// Zero modes: Ritz values `theta > 1 / (2 |sigma|)`, i.e. `|lambda| < |sigma|`.
    fn lock_zero_modes(
        &self,
        basis: &Basis,
        ritz: &Ritz,
        block: usize,
        work: &mut SpmmWork,
    ) -> Option<Outcome> {
        let sigma = self.problem.shift.abs();
        let c = basis.complete;
        let zero = ritz.theta.iter().take_while(|&&t| t * sigma > 0.5).count();
        let converged = (0..zero).all(|i| ritz.estimate[i] < ZERO_MODE_TOL);
        if zero == 0 || !converged || zero >= self.settings.n_modes.min(c) {
            return None;
        }
        let pairs = ritz_vectors(basis, ritz, 0..zero, self.problem, work)
            .orthonormalized(self.problem.par)
            .ok()?;
        let next = (zero + block).min(c);
        let (v, _) = basis.cols(0, c);
        let restart = product(
            v,
            ritz.y.as_ref().subcols(zero, next - zero),
            self.problem.par,
        );
        Some(Outcome::ZeroModes {
            zero: pairs,
            restart,
        })
    }
}

/// Checks without a 2x better worst residual after which an iteration counts as stalled.
const STALL_CHECKS: usize = 4;
/// A stalled iteration is accepted when every pair is within this factor of the tolerance.
const STALL_TOL_FACTOR: f64 = 10.0;

/// The worst true residual at each failed convergence check of one Lanczos run.
///
/// Why: on some stages (thick plates with tall ribs, magnets) the true residual of the last few
/// wanted pairs stops at a floor of 1e-5 to 3e-5, fluctuating from step to step, while the Ritz
/// estimates keep falling (the floor comes from the solves' forward error, which the Krylov
/// relation does not see). Without a stall test such a run used all 60 block steps before the
/// production step's retry converged in 11; now it ends after `STALL_CHECKS` checks without
/// progress: accepted within `STALL_TOL_FACTOR x tol` (eigenvalue error of the order of the
/// residual squared), otherwise reported as not converged.
#[derive(Default)]
struct ResidualHistory {
    worst: Vec<f64>,
}

impl ResidualHistory {
    fn push(&mut self, worst: f64) {
        self.worst.push(worst);
    }

    /// Whether a check has failed already (from then on every step is checked).
    fn checking(&self) -> bool {
        !self.worst.is_empty()
    }

    /// The best of the last `STALL_CHECKS` checks is not 2x better than the best before them.
    fn stalled(&self) -> bool {
        let n = self.worst.len();
        if n <= STALL_CHECKS {
            return false;
        }
        let best = |w: &[f64]| w.iter().copied().fold(f64::INFINITY, f64::min);
        let (before, recent) = self.worst.split_at(n - STALL_CHECKS);
        best(recent) > 0.5 * best(before)
    }
}

/// Ritz estimate at which a zero mode is locked: zero modes converge in two or three block steps
/// (their `theta = 1 / |sigma|` is far above the rest), so this is cheap to reach.
const ZERO_MODE_TOL: f64 = 1e-12;

/// M-orthonormalizes `w` against the locked vectors and the Lanczos columns `0..to`.
fn orthonormalize_against(
    basis: &Basis,
    to: usize,
    w: &mut Mat<f64>,
    removed_norm2: &[f64],
    problem: &Problem<'_>,
    rng: &mut SplitMix64,
    work: &mut SpmmWork,
) -> Result<Orthonormalized, EigenError> {
    let (v, mv) = basis.prefix(to);
    let ctx = OrthoContext {
        basis: v,
        m_basis: mv,
        m: problem.m,
        par: problem.par,
    };
    m_orthonormalize(w, removed_norm2, &ctx, rng, work).map_err(|_| {
        EigenError::Numerical("M-orthonormalization of a Lanczos block broke down".into())
    })
}

/// One block step: `W = OP V_active`, its coefficients into `t`, the orthonormalized remainder
/// appended as the new active block.
/// The n x block buffers of [`expand`], reused across block steps.
struct StepBuffers {
    w: Mat<f64>,
    remainder: Mat<f64>,
}

impl StepBuffers {
    fn new(n: usize, block: usize) -> Self {
        Self {
            w: Mat::zeros(n, block),
            remainder: Mat::zeros(n, block),
        }
    }
}

fn expand(
    basis: &mut Basis,
    problem: &Problem<'_>,
    buffers: &mut StepBuffers,
    solve_stack: &mut [MemBuffer],
    rng: &mut SplitMix64,
    work: &mut SpmmWork,
    stats: &mut SolveStats,
) -> Result<(), EigenError> {
    let (a0, a1) = (basis.complete, basis.filled);
    let par = problem.par;
    let StepBuffers { w, remainder } = buffers;
    w.copy_from(basis.cols(a0, a1).1);
    let solve_start = Instant::now();
    problem.solve_in_place(w, solve_stack);
    stats.triangular_solve_seconds += solve_start.elapsed().as_secs_f64();
    // Coefficients of OP V_active on the existing basis: the new column block of T. By the block
    // Lanczos three-term recurrence (and the arrowhead after a thick restart) they vanish in exact
    // arithmetic outside the columns `coupled_from..a1`, so the first Gram-Schmidt pass runs on
    // those only; the second, full pass (against the locked vectors and the whole basis, inside
    // the orthonormalization) removes the rest. Its coefficients are not rounding noise: the
    // solve's forward error grows with the condition of K - sigma M (lambda_max / |sigma|, 1e10
    // on a coarse stage mesh with 0.5 mm rib rows under 50 mm elements) and lies along the
    // dominant, converged directions of OP, i.e. on the oldest blocks. They go into T too, so the
    // relation OP V = V T + Q B holds for the computed operator (classical Gram-Schmidt twice with
    // both passes' coefficients, at a third of the gemm cost of two full passes). Dropping them
    // broke the Lanczos estimates on warm-started coarse meshes (estimates 1e-20, residuals 1e-2).
    let ortho_start = Instant::now();
    let lo = basis.coupled_from;
    let (v, mv) = basis.cols(lo, a1);
    let local = project_out(w.as_mut(), None, v, mv, par);
    remainder.copy_from(&*w);
    let removed_norm2: Vec<f64> = (0..local.ncols())
        .map(|j| (0..local.nrows()).map(|i| local[(i, j)].powi(2)).sum())
        .collect();
    let Orthonormalized {
        m_w: mw,
        first_pass,
    } = orthonormalize_against(basis, a1, w, &removed_norm2, problem, rng, work)?;
    stats.orthogonalization_seconds += ortho_start.elapsed().as_secs_f64();
    // Both passes' coefficients on the Lanczos columns 0..a1 (the locked rows are deflated).
    let mut coeffs = first_pass.as_ref().subrows(basis.locked, a1).to_owned();
    let summed = coeffs.as_ref().subrows(lo, a1 - lo) + local.as_ref();
    coeffs.as_mut().subrows_mut(lo, a1 - lo).copy_from(&summed);
    let diag = kernels::symmetric_part(coeffs.as_ref().subrows(a0, a1 - a0));
    basis.set_t(0, a0, coeffs.as_ref().subrows(0, a0));
    basis.set_t(a0, a0, diag.as_ref());
    // Coupling of the new block: Q^T M W_remainder (W = V C + Q B exactly, up to rounding).
    let coupling = gram_of(mw.as_ref(), remainder.as_ref(), par);
    basis.write(a1, w.as_ref(), mw.as_ref());
    work.recycle(mw);
    basis.set_t(a1, a0, coupling.as_ref());
    basis.complete = a1;
    basis.filled = a1 + (a1 - a0);
    basis.coupled_from = a0;
    Ok(())
}

/// Ritz values `theta` (descending) and vectors `y` of the complete part of `t`, with the Lanczos
/// residual estimates `||B y|| / theta` (relative, in the M-norm of the shift-inverted problem).
struct Ritz {
    theta: Vec<f64>,
    y: Mat<f64>,
    estimate: Vec<f64>,
}

fn rayleigh_ritz(basis: &Basis) -> Result<Ritz, EigenError> {
    let c = basis.complete;
    let b = basis.filled - c;
    let tc = kernels::symmetric_part(basis.t.as_ref().submatrix(0, 0, c, c));
    let evd = tc
        .self_adjoint_eigen(Side::Lower)
        .map_err(|e| EigenError::Numerical(format!("projected eigenproblem: {e:?}")))?;
    let s = evd.S().column_vector();
    let u = evd.U();
    // Descending theta = ascending lambda.
    let order: Vec<usize> = (0..c).rev().collect();
    let theta: Vec<f64> = order.iter().map(|&i| s[i]).collect();
    let y = Mat::from_fn(c, c, |i, j| u[(i, order[j])]);
    let coupling = basis.t.as_ref().submatrix(c, 0, b, c);
    let by = coupling * y.as_ref();
    let estimate = (0..c)
        .map(|j| by.col(j).norm_l2() / theta[j].abs())
        .collect();
    Ok(Ritz { theta, y, estimate })
}

/// The purified Ritz pairs `range` (0 = largest theta) with their K- and M-images.
///
/// Purification (Ericsson & Ruhe 1980, sec. 3; Nour-Omid, Parlett, Ericsson & Jensen, Math. Comp.
/// 48 (1987) 663): the Ritz vector `x = V y` is replaced by `OP x / theta = x + Q (B y) / theta`,
/// read off the Krylov relation `OP V = V T + Q B` without a solve. Why it matters: the starting
/// block (random vectors, or a previous design's modes, whose error after a design change lies in
/// the stiff membrane and drilling directions) carries components of high eigenvalues that `OP`
/// damps by `theta_high / theta ~ lambda / lambda_high` but that the Krylov space never removes
/// from `x`. They are invisible in the M-norm the Lanczos estimates measure, and dominate the true
/// residual `K x - lambda M x` (amplified by `lambda_high / lambda`): a warm-started solve on a
/// coarse stage mesh stalled at residuals 1e-2 with estimates 1e-20. After the purification the true
/// residual is `||M (OP x - theta x)|| / theta^2`, the estimate's own size.
fn ritz_vectors(
    basis: &Basis,
    ritz: &Ritz,
    range: std::ops::Range<usize>,
    problem: &Problem<'_>,
    work: &mut SpmmWork,
) -> RitzPairs {
    let c = basis.complete;
    let count = range.len();
    let (v, mv) = basis.cols(0, c);
    let y = ritz.y.as_ref().subcols(range.start, count);
    let mut x = product(v, y, problem.par);
    let mut mx = product(mv, y, problem.par);
    let (q, mq) = basis.cols(c, basis.filled);
    let coupling = basis.t.as_ref().submatrix(c, 0, basis.filled - c, c);
    let mut correction = coupling * y;
    for j in 0..count {
        let inv_theta = 1.0 / ritz.theta[range.start + j];
        correction
            .col_mut(j)
            .iter_mut()
            .for_each(|v| *v *= inv_theta);
    }
    kernels::add_combination(x.as_mut(), q, correction.as_ref(), 1.0, problem.par);
    kernels::add_combination(mx.as_mut(), mq, correction.as_ref(), 1.0, problem.par);
    let mut kx = Mat::zeros(x.nrows(), count);
    sym_spmm(problem.k, x.as_ref(), kx.as_mut(), problem.par, work);
    RitzPairs::from_vectors(x, mx, kx)
}

/// Keeps the `keep` best Ritz vectors and the active block (Wu & Simon 2000).
fn thick_restart(basis: &mut Basis, ritz: &Ritz, keep: usize, par: Par) {
    let c = basis.complete;
    let b = basis.filled - c;
    let y = ritz.y.as_ref().subcols(0, keep);
    let (v, mv) = basis.cols(0, c);
    let x = product(v, y, par);
    let mx = product(mv, y, par);
    let (q, mq) = basis.cols(c, c + b);
    let (q, mq) = (q.to_owned(), mq.to_owned());
    let coupling = basis.t.as_ref().submatrix(c, 0, b, c) * y;
    basis.write(0, x.as_ref(), mx.as_ref());
    basis.write(keep, q.as_ref(), mq.as_ref());
    basis.t.fill(0.0);
    for i in 0..keep {
        basis.t[(i, i)] = ritz.theta[i];
    }
    basis.set_t(keep, 0, coupling.as_ref());
    basis.complete = keep;
    basis.filled = keep + b;
    basis.coupled_from = 0;
}

/// Rigid pairs first, then the others (zero modes found on the way included) ascending.
fn assemble_pairs(
    rigid: Option<RitzPairs>,
    found: LanczosResult,
    k_norm_1: f64,
    n: usize,
    stats: SolveStats,
) -> EigenPairs {
    let n_rigid = rigid.as_ref().map_or(0, |r| r.x.ncols());
    let groups: Vec<&RitzPairs> = rigid
        .iter()
        .chain(found.zero_modes.iter())
        .chain(std::iter::once(&found.pairs))
        .collect();
    // (group, column) of every pair; the rigid basis keeps its place, the rest sorted by lambda.
    let mut order: Vec<(usize, usize)> = groups
        .iter()
        .enumerate()
        .flat_map(|(g, pairs)| (0..pairs.x.ncols()).map(move |j| (g, j)))
        .collect();
    let lambda_of = |&(g, j): &(usize, usize)| groups[g].lambda[j];
    let first_free = usize::from(rigid.is_some());
    order[..].sort_by(|a, b| {
        let rigid_rank = |p: &(usize, usize)| usize::from(p.0 >= first_free);
        rigid_rank(a)
            .cmp(&rigid_rank(b))
            .then(lambda_of(a).total_cmp(&lambda_of(b)))
    });
    let mut vectors = Mat::zeros(n, order.len());
    let mut eigenvalues = Vec::with_capacity(order.len());
    let mut residuals = Vec::with_capacity(order.len());
    for (slot, &(g, j)) in order.iter().enumerate() {
        let pairs = groups[g];
        vectors.col_mut(slot).copy_from(pairs.x.col(j));
        eigenvalues.push(pairs.lambda[j]);
        let (res, _) = relative_residual(
            pairs.lambda[j],
            pairs.x.col(j),
            pairs.kx.col(j),
            pairs.mx.col(j),
            found.lambda_low,
            k_norm_1,
        );
        residuals.push(res);
    }
    EigenPairs {
        eigenvalues,
        vectors,
        iterations: found.iterations,
        residuals,
        n_rigid,
        stats,
    }
}
