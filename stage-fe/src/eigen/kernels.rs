//! Allocation-aware numeric kernels of the eigen-solver: the symmetric sparse x dense-block product,
//! the M-orthonormalization of a block (SVQB) and a small deterministic random generator.

use faer::linalg::matmul::matmul;
use faer::reborrow::{Reborrow, ReborrowMut};
use faer::sparse::SparseColMatRef;
use faer::utils::thread::join_raw;
use faer::{Accum, Mat, MatMut, MatRef, Par, Side};

/// Deterministic SplitMix64 generator (Steele, Lea & Flood 2014): reproducible starting blocks
/// without a dependency on a particular `rand` version.
#[derive(Debug, Clone)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [-1, 1).
    pub fn next_signed_unit(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (2.0 / (1u64 << 53) as f64) - 1.0
    }
}

/// Reusable buffers of [`sym_spmm`] and [`m_orthonormalize`] (so repeated products do not
/// allocate).
#[derive(Debug)]
pub struct SpmmWork {
    x_rows: Vec<f64>,
    y_rows: Vec<f64>,
    /// Target of the block transforms of [`m_orthonormalize`] (swapped with the block).
    scratch: Mat<f64>,
    /// `M w` of [`m_orthonormalize`]; callers hand it back with [`SpmmWork::recycle`].
    m_block: Mat<f64>,
}

impl Default for SpmmWork {
    fn default() -> Self {
        Self {
            x_rows: Vec::new(),
            y_rows: Vec::new(),
            scratch: Mat::new(),
            m_block: Mat::new(),
        }
    }
}

impl SpmmWork {
    /// Returns a block (an [`Orthonormalized::m_w`] done with) for reuse.
    pub fn recycle(&mut self, block: Mat<f64>) {
        self.m_block = block;
    }
}

/// `x <- x t` through `scratch` (swapped in, so no allocation once the sizes settle).
fn transform_in_place(x: &mut Mat<f64>, t: MatRef<'_, f64>, scratch: &mut Mat<f64>, par: Par) {
    if scratch.nrows() != x.nrows() || scratch.ncols() != t.ncols() {
        *scratch = Mat::zeros(x.nrows(), t.ncols());
    }
    matmul(scratch.as_mut(), Accum::Replace, x.as_ref(), t, 1.0, par);
    std::mem::swap(x, scratch);
}

/// `y = A x` for a symmetric `A` stored with both triangles (CSC).
///
/// Why not faer's `sparse_dense_matmul`: it streams the whole matrix once per right-hand side
/// column. Here the block is transposed to row-major so every stored entry of `A` is read once
/// for all columns (`(A x)[j, :] = sum_i A[i, j] x[i, :]` by symmetry), and the rows of the
/// result are split between threads by nonzero count.
pub fn sym_spmm(
    a: SparseColMatRef<'_, usize, f64>,
    x: MatRef<'_, f64>,
    y: MatMut<'_, f64>,
    par: Par,
    work: &mut SpmmWork,
) {
    let n = a.ncols();
    let p = x.ncols();
    debug_assert!(x.nrows() == n && y.nrows() == n && y.ncols() == p);
    if p == 0 {
        return;
    }
    work.x_rows.resize(n * p, 0.0);
    work.y_rows.resize(n * p, 0.0);
    transpose_to_rows(x, &mut work.x_rows);
    spmm_rows(a, &work.x_rows, &mut work.y_rows, 0, p, par);
    transpose_from_rows(&work.y_rows, y);
}

/// A sparse matrix with its exact zeros dropped, rebuilt in place (the buffers are reused).
///
/// Why: K and M share one pattern (so `K - sigma M` is formed value by value), but the shell's
/// consistent mass couples only like translations and the bending rotations: on the stage mesh M
/// has 7x fewer nonzeros than the shared pattern, and every Lanczos step multiplies by M.
#[derive(Debug, Default)]
pub struct CompactMatrix {
    n: usize,
    col_ptr: Vec<usize>,
    row_idx: Vec<usize>,
    val: Vec<f64>,
}

impl CompactMatrix {
    pub fn refill(&mut self, a: SparseColMatRef<'_, usize, f64>) {
        self.n = a.ncols();
        self.col_ptr.clear();
        self.row_idx.clear();
        self.val.clear();
        self.col_ptr.push(0);
        for j in 0..a.ncols() {
            for (i, &v) in a.row_idx_of_col(j).zip(a.val_of_col(j)) {
                if v != 0.0 {
                    self.row_idx.push(i);
                    self.val.push(v);
                }
            }
            self.col_ptr.push(self.row_idx.len());
        }
    }

    pub fn as_ref(&self) -> SparseColMatRef<'_, usize, f64> {
        let symbolic = faer::sparse::SymbolicSparseColMatRef::new_checked(
            self.n,
            self.n,
            &self.col_ptr,
            None,
            &self.row_idx,
        );
        SparseColMatRef::new(symbolic, &self.val)
    }
}

/// Rows of the transposition tiles: a tile of `TILE_ROWS x p` stays in L1 while its `p` column
/// streams are read (or written) sequentially, instead of one pass over the whole row-major buffer
/// per column.
const TILE_ROWS: usize = 64;

/// `rows[i * p + c] = x[(i, c)]`.
fn transpose_to_rows(x: MatRef<'_, f64>, rows: &mut [f64]) {
    let (n, p) = (x.nrows(), x.ncols());
    for i0 in (0..n).step_by(TILE_ROWS) {
        let len = TILE_ROWS.min(n - i0);
        for c in 0..p {
            let col = x.col(c).subrows(i0, len);
            for (k, &v) in col.iter().enumerate() {
                rows[(i0 + k) * p + c] = v;
            }
        }
    }
}

/// `y[(i, c)] = rows[i * p + c]`.
fn transpose_from_rows(rows: &[f64], mut y: MatMut<'_, f64>) {
    let (n, p) = (y.nrows(), y.ncols());
    for i0 in (0..n).step_by(TILE_ROWS) {
        let len = TILE_ROWS.min(n - i0);
        for c in 0..p {
            let col = y.rb_mut().col_mut(c).subrows_mut(i0, len);
            for (k, v) in col.iter_mut().enumerate() {
                *v = rows[(i0 + k) * p + c];
            }
        }
    }
}

/// Rows `first_row .. first_row + y_rows.len() / p` of the row-major product.
fn spmm_rows(
    a: SparseColMatRef<'_, usize, f64>,
    x_rows: &[f64],
    y_rows: &mut [f64],
    first_row: usize,
    p: usize,
    par: Par,
) {
    let rows = y_rows.len() / p;
    let col_ptr = a.col_ptr();
    let nnz = col_ptr[first_row + rows] - col_ptr[first_row];
    if par.degree() <= 1 || rows < 2 || nnz < 20_000 {
        spmm_rows_seq(a, x_rows, y_rows, first_row, p);
        return;
    }
    // Split where half of the nonzeros of this range lie, so both threads get equal work.
    let half = col_ptr[first_row] + nnz / 2;
    let split = col_ptr[first_row..=first_row + rows]
        .partition_point(|&c| c < half)
        .clamp(1, rows - 1);
    let (lo, hi) = y_rows.split_at_mut(split * p);
    join_raw(
        |par| spmm_rows(a, x_rows, lo, first_row, p, par),
        |par| spmm_rows(a, x_rows, hi, first_row + split, p, par),
        par,
    );
}

fn spmm_rows_seq(
    a: SparseColMatRef<'_, usize, f64>,
    x_rows: &[f64],
    y_rows: &mut [f64],
    first_row: usize,
    p: usize,
) {
    for (local, y_row) in y_rows.chunks_exact_mut(p).enumerate() {
        let j = first_row + local;
        y_row.fill(0.0);
        for (i, &a_ij) in a.row_idx_of_col(j).zip(a.val_of_col(j)) {
            let x_row = &x_rows[i * p..(i + 1) * p];
            for (y, &x) in y_row.iter_mut().zip(x_row) {
                *y += a_ij * x;
            }
        }
    }
}

/// `dst = lhs^T rhs`.
pub fn gram(dst: MatMut<'_, f64>, lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>, par: Par) {
    matmul(dst, Accum::Replace, lhs.transpose(), rhs, 1.0, par);
}

/// `lhs rhs` as a new matrix.
pub fn product(lhs: MatRef<'_, f64>, rhs: MatRef<'_, f64>, par: Par) -> Mat<f64> {
    let mut out = Mat::zeros(lhs.nrows(), rhs.ncols());
    matmul(out.as_mut(), Accum::Replace, lhs, rhs, 1.0, par);
    out
}

/// `x += alpha basis coeffs`.
pub fn add_combination(
    x: MatMut<'_, f64>,
    basis: MatRef<'_, f64>,
    coeffs: MatRef<'_, f64>,
    alpha: f64,
    par: Par,
) {
    if basis.ncols() > 0 {
        matmul(x, Accum::Add, basis, coeffs, alpha, par);
    }
}

/// Projects the M-components along `basis` out of `w` (classical Gram-Schmidt in the M inner
/// product, `basis` M-orthonormal with M-image `m_basis`), keeping `mw = M w` consistent when
/// given. Returns the removed coefficients `basis^T M w`.
pub fn project_out(
    mut w: MatMut<'_, f64>,
    mw: Option<MatMut<'_, f64>>,
    basis: MatRef<'_, f64>,
    m_basis: MatRef<'_, f64>,
    par: Par,
) -> Mat<f64> {
    let mut coeffs = Mat::zeros(basis.ncols(), w.ncols());
    if basis.ncols() == 0 {
        return coeffs;
    }
    gram(coeffs.as_mut(), m_basis, w.rb(), par);
    add_combination(w.rb_mut(), basis, coeffs.as_ref(), -1.0, par);
    if let Some(mw) = mw {
        add_combination(mw, m_basis, coeffs.as_ref(), -1.0, par);
    }
    coeffs
}

/// Largest absolute entry of `g - I`.
pub fn distance_from_identity(g: MatRef<'_, f64>) -> f64 {
    let mut worst = 0.0f64;
    for j in 0..g.ncols() {
        for i in 0..g.nrows() {
            let target = if i == j { 1.0 } else { 0.0 };
            worst = worst.max((g[(i, j)] - target).abs());
        }
    }
    worst
}

pub fn max_abs(x: MatRef<'_, f64>) -> f64 {
    let mut worst = 0.0f64;
    for j in 0..x.ncols() {
        for i in 0..x.nrows() {
            worst = worst.max(x[(i, j)].abs());
        }
    }
    worst
}

/// Symmetric part of a square matrix, `(a + a^T) / 2`.
pub fn symmetric_part(a: MatRef<'_, f64>) -> Mat<f64> {
    Mat::from_fn(a.nrows(), a.ncols(), |i, j| 0.5 * (a[(i, j)] + a[(j, i)]))
}

/// Everything [`m_orthonormalize`] needs besides the block itself.
pub struct OrthoContext<'a> {
    /// M-orthonormal vectors the block must become M-orthogonal to, and their M-images.
    pub basis: MatRef<'a, f64>,
    pub m_basis: MatRef<'a, f64>,
    pub m: SparseColMatRef<'a, usize, f64>,
    pub par: Par,
}

/// Why a block could not be orthonormalized (only for degenerate input such as NaN).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OrthoFailure;

const MAX_ORTHO_ROUNDS: usize = 6;
/// Orthogonality accepted (absolute, in the M inner product of unit vectors).
const ORTHO_TOL: f64 = 1e-13;
/// A direction whose M-norm fell below this fraction of the block's norm before projection lies
/// (numerically) in the basis already: it is replaced by a random direction. Near the rounding
/// level on purpose: a Lanczos remainder that is merely small (a nearly invariant warm start) is
/// real information, and dropping it breaks the Krylov relation in exactly the stiff directions
/// the true residual sees (with 1e-8 a warm-started coarse stage mesh stalled at residuals 1e-3).
const DEPENDENCE_TOL: f64 = 1e-12;

/// What [`m_orthonormalize`] returns besides the orthonormalized block.
pub struct Orthonormalized {
    /// `M w` of the result.
    pub m_w: Mat<f64>,
    /// `ctx.basis^T M w` of the input block (the first projection): the caller's Krylov
    /// relation must include them (see `eigen::expand`).
    pub first_pass: Mat<f64>,
}

/// Makes the columns of `w` M-orthonormal and M-orthogonal to `ctx.basis`, returning `M w` too.
///
/// SVQB (Stathopoulos & Wu, SIAM J. Sci. Comput. 23 (2002) 2165): Gram matrix `G = w^T M w = U D
/// U^T`, `w <- w U D^{-1/2}`, repeated with a Gram-Schmidt pass against the basis until both
/// orthogonality errors are below 1e-13. Numerically dependent directions (`sqrt(D_i)` below 1e-12
/// of the largest column's M-norm before projection; `removed_norm2[j]` is what the caller already
/// projected out of column `j`) are replaced by random ones, so the block keeps its size. `ctx.basis` must leave room (fewer than n - ncols
/// columns).
pub fn m_orthonormalize(
    w: &mut Mat<f64>,
    removed_norm2: &[f64],
    ctx: &OrthoContext<'_>,
    rng: &mut SplitMix64,
    work: &mut SpmmWork,
) -> Result<Orthonormalized, OrthoFailure> {
    let (n, b) = (w.nrows(), w.ncols());
    let mut mw = std::mem::replace(&mut work.m_block, Mat::new());
    if mw.nrows() != n || mw.ncols() != b {
        mw = Mat::zeros(n, b);
    }
    let mut g = Mat::zeros(b, b);
    let mut first_pass = None;
    for round in 0..MAX_ORTHO_ROUNDS {
        // The projection needs only `(M basis)^T w`; `M w` is formed afterwards by one sparse
        // product, which costs less than updating it with a second n x basis gemm and is exact
        // (no rounding amplified by an ill-conditioned SVQB transform).
        let e = project_out(w.as_mut(), None, ctx.basis, ctx.m_basis, ctx.par);
        sym_spmm(ctx.m, w.as_ref(), mw.as_mut(), ctx.par, work);
        gram(g.as_mut(), w.as_ref(), mw.as_ref(), ctx.par);
        let (distance, leak) = (distance_from_identity(g.as_ref()), max_abs(e.as_ref()));
        if round > 0 && distance < ORTHO_TOL && leak < ORTHO_TOL {
            return Ok(Orthonormalized {
                m_w: mw,
                first_pass: first_pass.expect("set in round 0"),
            });
        }
        let g_sym = symmetric_part(g.as_ref());
        let evd = g_sym
            .self_adjoint_eigen(Side::Lower)
            .map_err(|_| OrthoFailure)?;
        let (d, u) = (evd.S().column_vector(), evd.U());
        let d_max = (0..b).map(|i| d[i]).fold(0.0f64, f64::max);
        if !d_max.is_finite() || d_max <= 0.0 {
            return Err(OrthoFailure);
        }
        // Squared M-norm of the largest column before any projection of this call.
        let input_norm2 = (0..b)
            .map(|j| {
                let removed_now: f64 = (0..e.nrows()).map(|i| e[(i, j)].powi(2)).sum();
                let removed_before = if round == 0 { removed_norm2[j] } else { 0.0 };
                removed_before + removed_now + g[(j, j)]
            })
            .fold(0.0f64, f64::max);
        let threshold = DEPENDENCE_TOL.powi(2) * input_norm2;
        let kept = |j: usize| d[j] > threshold;
        let transform = Mat::from_fn(b, b, |i, j| {
            if kept(j) {
                u[(i, j)] / d[j].sqrt()
            } else {
                0.0
            }
        });
        let dropped: Vec<usize> = (0..b).filter(|&j| !kept(j)).collect();
        let d_min_kept = (0..b)
            .filter(|&j| kept(j))
            .map(|j| d[j])
            .fold(d_max, f64::min);
        transform_in_place(w, transform.as_ref(), &mut work.scratch, ctx.par);
        transform_in_place(&mut mw, transform.as_ref(), &mut work.scratch, ctx.par);
        // Kahan's "twice is enough": after the caller's pass and this one, a pass that removed
        // little (no cancellation) followed by a well-conditioned SVQB is orthogonal to rounding.
        let removed_little = (0..b).all(|j| {
            let removed = (0..e.nrows()).map(|i| e[(i, j)].powi(2)).sum::<f64>();
            removed <= 0.01 * g[(j, j)]
        });
        if round == 0 {
            let accept = dropped.is_empty() && removed_little && d_max <= 1e2 * d_min_kept;
            if accept {
                return Ok(Orthonormalized {
                    m_w: mw,
                    first_pass: e,
                });
            }
            first_pass = Some(e);
        }
        if !dropped.is_empty() {
            refill_random(w, &mut mw, &dropped, ctx, rng, work);
        }
    }
    Err(OrthoFailure)
}

/// Puts random vectors into the `cols` of `w` (and their M-images into `mw`); the next SVQB round
/// orthonormalizes them.
fn refill_random(
    w: &mut Mat<f64>,
    mw: &mut Mat<f64>,
    cols: &[usize],
    ctx: &OrthoContext<'_>,
    rng: &mut SplitMix64,
    work: &mut SpmmWork,
) {
    let n = w.nrows();
    let mut fresh = Mat::from_fn(n, cols.len(), |_, _| rng.next_signed_unit());
    let mut m_fresh = Mat::zeros(n, cols.len());
    sym_spmm(ctx.m, fresh.as_ref(), m_fresh.as_mut(), ctx.par, work);
    // Normalize so the random directions are on the same scale as the kept unit vectors.
    for c in 0..cols.len() {
        let norm2: f64 = (0..n).map(|i| fresh[(i, c)] * m_fresh[(i, c)]).sum();
        let inv = 1.0 / norm2.sqrt();
        for i in 0..n {
            fresh[(i, c)] *= inv;
            m_fresh[(i, c)] *= inv;
        }
    }
    for (k, &c) in cols.iter().enumerate() {
        w.col_mut(c).copy_from(fresh.col(k));
        mw.col_mut(c).copy_from(m_fresh.col(k));
    }
}
