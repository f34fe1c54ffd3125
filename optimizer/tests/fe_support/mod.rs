//! Shared helpers of the FE integration tests: a dense reference generalized eigen-solver for small
//! verification meshes (independent of the production sparse solver) and reference data.
#![allow(dead_code)]

use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::{Mat, Par, Side};
use optimizer::assembly::SystemMatrices;

/// All eigenpairs of K phi = lambda M phi, ascending, M-orthonormal: dense shift-invert
/// (K - sigma M = L L^T, eigen of L^-1 M L^-T), valid with a singular M.
pub fn dense_modes(sys: &SystemMatrices, sigma: f64) -> (Vec<f64>, Mat<f64>) {
    let k = sys.k.to_dense();
    let m = sys.m.to_dense();
    let n = k.nrows();
    let a = Mat::from_fn(n, n, |i, j| k[(i, j)] - sigma * m[(i, j)]);
    let llt = a.llt(Side::Lower).expect("K - sigma M positive definite");
    let l = llt.L();
    let mut x = m.clone();
    solve_lower_triangular_in_place(l, x.as_mut(), Par::Seq);
    let mut c = x.transpose().to_owned();
    solve_lower_triangular_in_place(l, c.as_mut(), Par::Seq);
    let c = Mat::from_fn(n, n, |i, j| 0.5 * (c[(i, j)] + c[(j, i)]));
    let evd = c.self_adjoint_eigen(Side::Lower).expect("eigen");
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
