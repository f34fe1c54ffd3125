//! Upper bound on the k-of-N placement objective from its Boolean relaxation, solved by clarabel.
//!
//! Integer problem: maximize s^T z over z in {0,1}^N, 1^T z = k, cond(B_S) <= kappa where
//! B_S = [b_j : z_j = 1] (d x k) and G(z) = sum_j z_j b_j b_j^T = B_S B_S^T.
//!
//! Conditioning as an LMI valid for every feasible set: cond(B_S) <= kappa means
//! lambda_min(G) >= lambda_max(G) / kappa^2 >= tr(G) / (d kappa^2), and tr(G) = sum_j z_j ||b_j||^2 is
//! linear in z, so every feasible z satisfies
//!     sum_j z_j M_j >= 0,   M_j = b_j b_j^T - ||b_j||^2 / (d kappa^2) I.
//! This is the requirement "G >= t_min I" with a z-dependent t_min = tr(G) / (d kappa^2); it implies the
//! constant floor t_min >= k min_j ||b_j||^2 / (d kappa^2) and is tighter. Relaxing z to [0,1]^N gives a
//! convex SDP (one d x d PSD cone) whose optimum bounds J from above.
//!
//! The bound reported is not the solver's objective (accurate only to its tolerances) but the
//! Lagrangian dual function evaluated at clarabel's dual point projected onto the dual cone:
//!     J <= k y0 + sum_j max(0, s_j + <M_j, Y> - y0)   for every y0 and every Y >= 0,
//! which holds exactly (up to roundoff) for any such (y0, Y): a certificate, not an estimate. It holds
//! for the candidate set it was solved on.

use super::Candidates;
use anyhow::{ensure, Result};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{NonnegativeConeT, PSDTriangleConeT, ZeroConeT};
use nalgebra::{DMatrix, SymmetricEigen};

/// Result of the relaxation.
#[derive(Debug, Clone, PartialEq)]
pub struct RelaxationBound {
    /// Certified upper bound on J over all feasible k-subsets of the candidates.
    pub bound: f64,
    /// The relaxed optimum as clarabel reports it (primal objective), for comparison.
    pub relaxed_objective: f64,
    /// The relaxed solution z in [0,1]^N.
    pub z: Vec<f64>,
    pub iterations: u32,
}

/// Index of entry (i, j), i <= j, in clarabel's svec (upper triangle, column by column).
fn svec_index(i: usize, j: usize) -> usize {
    j * (j + 1) / 2 + i
}

/// svec of a symmetric d x d matrix: upper triangle by columns, off-diagonals scaled by sqrt(2),
/// so that <svec(A), svec(B)> = trace(A B) (clarabel's PSDTriangleConeT convention).
fn svec(m: &DMatrix<f64>) -> Vec<f64> {
    let d = m.nrows();
    let mut v = vec![0.0; d * (d + 1) / 2];
    for j in 0..d {
        for i in 0..=j {
            let scale = if i == j {
                1.0
            } else {
                std::f64::consts::SQRT_2
            };
            v[svec_index(i, j)] = scale * m[(i, j)];
        }
    }
    v
}

fn smat(v: &[f64], d: usize) -> DMatrix<f64> {
    DMatrix::from_fn(d, d, |i, j| {
        let (a, b) = if i <= j { (i, j) } else { (j, i) };
        let scale = if a == b {
            1.0
        } else {
            std::f64::consts::FRAC_1_SQRT_2
        };
        scale * v[svec_index(a, b)]
    })
}

/// Nearest PSD matrix (eigenvalues clipped at 0).
fn project_psd(m: DMatrix<f64>) -> DMatrix<f64> {
    let eig = SymmetricEigen::new(m);
    let clipped = eig.eigenvalues.map(|l| l.max(0.0));
    &eig.eigenvectors * DMatrix::from_diagonal(&clipped) * eig.eigenvectors.transpose()
}

/// M_j = b_j b_j^T - ||b_j||^2 / (d kappa^2) I, as svec.
fn lmi_terms(c: &Candidates, max_condition: f64) -> Vec<Vec<f64>> {
    c.controlled
        .iter()
        .map(|b| {
            let d = b.len();
            let floor = b.iter().map(|x| x * x).sum::<f64>() / (d as f64 * max_condition.powi(2));
            let m = DMatrix::from_fn(d, d, |i, j| b[i] * b[j] - if i == j { floor } else { 0.0 });
            svec(&m)
        })
        .collect()
}

/// Solves the relaxation on the candidate set and returns the certified bound.
pub fn upper_bound(c: &Candidates, k: usize, max_condition: f64) -> Result<RelaxationBound> {
    let n = c.len();
    ensure!(n > 0 && k <= n, "cannot choose {k} of {n} candidates");
    let d = c.controlled[0].len();
    let nv = d * (d + 1) / 2;
    let terms = lmi_terms(c, max_condition);

    // Rows: [1^T z = k | -z <= 0 | z <= 1 | svec(sum z_j M_j) in PSD].
    let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    for (j, term) in terms.iter().enumerate() {
        let mut push = |r: usize, v: f64| {
            rows.push(r);
            cols.push(j);
            vals.push(v);
        };
        push(0, 1.0);
        push(1 + j, -1.0);
        push(1 + n + j, 1.0);
        for (r, &v) in term.iter().enumerate() {
            if v != 0.0 {
                push(1 + 2 * n + r, -v);
            }
        }
    }
    let a = CscMatrix::new_from_triplets(1 + 2 * n + nv, n, rows, cols, vals);
    let mut b = vec![0.0; 1 + 2 * n + nv];
    b[0] = k as f64;
    b[1 + n..1 + 2 * n].fill(1.0);
    let q: Vec<f64> = c.score.iter().map(|s| -s).collect();
    let p = CscMatrix::zeros((n, n));
    let cones = [ZeroConeT(1), NonnegativeConeT(2 * n), PSDTriangleConeT(d)];
    let sol = crate::conic::solve(&p, &q, &a, &b, &cones, "the placement relaxation")?;

    let y0 = sol.z[0];
    let y_psd = project_psd(smat(&sol.z[1 + 2 * n..], d));
    let y_svec = svec(&y_psd);
    let bound = dual_function(&c.score, &terms, k, y0, &y_svec);
    Ok(RelaxationBound {
        bound,
        relaxed_objective: -sol.obj_val,
        z: sol.x.clone(),
        iterations: sol.iterations,
    })
}

/// Lagrangian dual function of the relaxation: max over z in [0,1]^N of
/// s^T z + y0 (k - 1^T z) + <Y, sum z_j M_j>, an upper bound on J for y0 free and Y >= 0.
fn dual_function(score: &[f64], terms: &[Vec<f64>], k: usize, y0: f64, y_svec: &[f64]) -> f64 {
    let reduced = score.iter().zip(terms).map(|(s, m)| {
        let inner: f64 = m.iter().zip(y_svec).map(|(a, b)| a * b).sum();
        (s + inner - y0).max(0.0)
    });
    k as f64 * y0 + reduced.sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// svec must make <svec A, svec B> = trace(AB) (clarabel docs: PSDTriangleConeT uses the
    /// scaled upper triangle), and smat must invert svec.
    #[test]
    fn svec_is_an_isometry_and_smat_inverts_it() {
        let a = DMatrix::from_row_slice(3, 3, &[2.0, 0.5, -1.0, 0.5, 3.0, 0.25, -1.0, 0.25, 1.0]);
        let bm = DMatrix::from_row_slice(3, 3, &[1.0, -2.0, 0.0, -2.0, 0.5, 4.0, 0.0, 4.0, 2.0]);
        let inner: f64 = svec(&a).iter().zip(svec(&bm)).map(|(x, y)| x * y).sum();
        assert!((inner - (&a * &bm).trace()).abs() < 1e-12);
        assert!((smat(&svec(&a), 3) - &a).norm() < 1e-14);
    }
}
