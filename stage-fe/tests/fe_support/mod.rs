//! Shared helpers of the FE integration tests: a dense reference generalized eigen-solver for small
//! verification meshes (independent of the production sparse solver) and reference data.
#![allow(dead_code)]

use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Mat, Par, Side};
use stage_fe::SystemMatrices;

/// All eigenpairs of K phi = lambda M phi, ascending, M-orthonormal: dense shift-invert
/// (K - sigma M = L L^T, eigen of L^-1 M L^-T), valid with a singular M.
pub fn dense_modes(sys: &SystemMatrices, sigma: f64) -> (Vec<f64>, Mat<f64>) {
    let k = sys.k.to_dense();
    let m = sys.m.to_dense();
    let n = k.nrows();
    let a = Mat::from_fn(n, n, |i, j| k[(i, j)] - sigma * m[(i, j)]);
    let llt = a.llt(Side::Lower).expect("K - sigma M positive definite");
    let l = llt.L();
    let evd = congruence_eigen(l, &m);
    let s = evd.S().column_vector();
    let u = evd.U();
    // Largest mu = 1 / (lambda - sigma) first.
    let mut order: Vec<usize> = (0..n).filter(|&i| s[i] > 1e-14 * s[n - 1]).collect();
    order.sort_by(|&a, &b| s[b].total_cmp(&s[a]));
    let lambdas: Vec<f64> = order.iter().map(|&i| sigma + 1.0 / s[i]).collect();
    // phi = L^-T y, then M-normalize.
    let mut phi = Mat::from_fn(n, order.len(), |r, c| u[(r, order[c])]);
    faer::linalg::triangular_solve::solve_upper_triangular_in_place(
        l.transpose(),
        phi.as_mut(),
        Par::Seq,
    );
    for c in 0..phi.ncols() {
        let col = phi.col(c);
        let mc = &m * col;
        let norm = (col.transpose() * &mc).sqrt();
        for r in 0..n {
            phi[(r, c)] /= norm;
        }
    }
    (lambdas, phi)
}

pub fn rel_err(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// The `n_modes` lowest eigenpairs by shift-invert block subspace iteration on a sparse Cholesky of
/// K - sigma M (a simple, independent reference for verification meshes too big for
/// `dense_modes`; the production solver is `stage_fe::eigen`).
pub fn subspace_modes(sys: &SystemMatrices, n_modes: usize, sigma: f64) -> (Vec<f64>, Mat<f64>) {
    use faer::linalg::solvers::Solve;
    use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
    let n = sys.k.nrows();
    let (sym, kv) = sys.k.parts();
    let mv = sys.m.val();
    let a_vals: Vec<f64> = kv.iter().zip(mv).map(|(k, m)| k - sigma * m).collect();
    let a = faer::sparse::SparseColMat::new(sym.to_owned().unwrap(), a_vals);
    let symbolic = SymbolicLlt::try_new(sym, Side::Lower).unwrap();
    let llt = Llt::try_new_with_symbolic(symbolic, a.as_ref(), Side::Lower).unwrap();
    let p = (n_modes + 12).max(2 * n_modes).min(n);
    // Deterministic start: smooth and rough fields mixed.
    let mut q = Mat::from_fn(n, p, |i, j| {
        ((i * (j + 1)) as f64 * 0.618_033_988_7).sin() + 0.1 * ((i + j) as f64).cos()
    });
    let mut last = vec![0.0; n_modes];
    let mut lambdas = Vec::new();
    for _ in 0..200 {
        let mut y = &sys.m * &q;
        llt.solve_in_place(y.as_mut());
        // Orthonormal basis of the iterated block before the Rayleigh-Ritz step.
        let y = y.qr().compute_thin_Q();
        let kr = y.transpose() * (&sys.k * &y);
        let mr = y.transpose() * (&sys.m * &y);
        let (l, z) = small_generalized(&kr, &mr);
        q = &y * &z;
        lambdas = l;
        let top = lambdas[n_modes - 1].abs();
        let done = (0..n_modes).all(|i| (lambdas[i] - last[i]).abs() <= 1e-11 * top);
        last.copy_from_slice(&lambdas[..n_modes]);
        if done {
            break;
        }
    }
    lambdas.truncate(n_modes);
    (lambdas, q.subcols(0, n_modes).to_owned())
}

/// Dense K z = lambda M z for small SPD M: ascending, M-orthonormal.
fn small_generalized(k: &Mat<f64>, m: &Mat<f64>) -> (Vec<f64>, Mat<f64>) {
    let p = k.nrows();
    let ms = Mat::from_fn(p, p, |i, j| 0.5 * (m[(i, j)] + m[(j, i)]));
    let llt = ms.llt(Side::Lower).expect("projected M positive definite");
    let l = llt.L();
    let evd = congruence_eigen(l, k);
    let s = evd.S().column_vector();
    let mut z = evd.U().to_owned();
    faer::linalg::triangular_solve::solve_upper_triangular_in_place(
        l.transpose(),
        z.as_mut(),
        Par::Seq,
    );
    ((0..p).map(|i| s[i]).collect(), z)
}

/// The reference subspace iteration as a modal-analysis eigen step.
pub struct ReferenceSolver;

impl stage_fe::EigenStep for ReferenceSolver {
    type Workspace = ();

    fn solve(
        &mut self,
        _workspace: &mut (),
        system: &SystemMatrices,
        n_modes: usize,
        _rigid_basis: faer::MatRef<'_, f64>,
        _warm_start: Option<faer::MatRef<'_, f64>>,
    ) -> anyhow::Result<stage_fe::EigenSolution> {
        // Shift at about -(2 pi 1 Hz)^2: K - sigma M is positive definite, the rigid modes stay
        // well separated from the flexible ones.
        let (eigenvalues, vectors) = subspace_modes(system, n_modes, -40.0);
        Ok(stage_fe::EigenSolution {
            eigenvalues,
            vectors,
            factorization_s: 0.0,
        })
    }
}

pub fn reference_factory(
    _: &stage_fe::AssemblyPattern,
    _: usize,
) -> anyhow::Result<ReferenceSolver> {
    Ok(ReferenceSolver)
}

/// Eigen-decomposition of L^-1 A L^-T (symmetrized).
fn congruence_eigen(
    l: faer::MatRef<'_, f64>,
    a: &Mat<f64>,
) -> faer::linalg::solvers::SelfAdjointEigen<f64> {
    let n = a.nrows();
    let mut x = a.clone();
    solve_lower_triangular_in_place(l, x.as_mut(), Par::Seq);
    let mut c = x.transpose().to_owned();
    solve_lower_triangular_in_place(l, c.as_mut(), Par::Seq);
    let c = Mat::from_fn(n, n, |i, j| 0.5 * (c[(i, j)] + c[(j, i)]));
    c.self_adjoint_eigen(Side::Lower)
        .expect("symmetric eigen-decomposition")
}
