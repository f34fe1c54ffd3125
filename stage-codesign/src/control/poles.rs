//! Closed-loop poles: the closed-loop state matrix, its eigenvalues, stability.

use super::*;

/// State matrix of the plant in negative feedback with one SISO controller per channel
/// (e_k = -y_k, u_k = C_k x_k + D_k e_k). The same algebra holds in continuous and discrete time.
pub fn closed_loop_matrix(plant: &StateSpace, controllers: &[SisoSs]) -> DMatrix<f64> {
    let np = plant.a.nrows();
    let orders: Vec<usize> = controllers.iter().map(SisoSs::order).collect();
    let n = np + orders.iter().sum::<usize>();
    let mut a = DMatrix::zeros(n, n);
    let d = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        controllers.len(),
        controllers.iter().map(|c| c.d),
    ));
    let plant_block = &plant.a - &plant.b * d * &plant.c;
    a.view_mut((0, 0), (np, np)).copy_from(&plant_block);
    let mut offset = np;
    for (k, ctrl) in controllers.iter().enumerate() {
        for i in 0..ctrl.order() {
            for p in 0..np {
                a[(p, offset + i)] += plant.b[(p, k)] * ctrl.c[i];
                a[(offset + i, p)] -= ctrl.b[i] * plant.c[(k, p)];
            }
            for j in 0..ctrl.order() {
                a[(offset + i, offset + j)] = ctrl.a[i][j];
            }
        }
        offset += ctrl.order();
    }
    a
}

/// Eigenvalues of a real matrix (after diagonal balancing, which the badly scaled companion
/// forms of the controllers need for accurate eigenvalues).
pub fn eigenvalues(a: &DMatrix<f64>) -> anyhow::Result<Vec<Complex<f64>>> {
    let balanced = balance(a.clone());
    // The QR iteration to machine precision can stall on clustered eigenvalues (a discrete
    // loop's poles crowd near z = 1); a threshold of 1e-14 x the matrix norm still places every
    // eigenvalue to ~1e-14 relative, far below the margins the checks use.
    let schur = nalgebra::linalg::Schur::try_new(balanced.clone(), f64::EPSILON, 100_000)
        .or_else(|| nalgebra::linalg::Schur::try_new(balanced, 1e-14 * a.norm().max(1.0), 100_000))
        .context("the closed-loop eigenvalue iteration did not converge")?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// Parlett-Reinsch balancing by powers of 2 (Numerical Recipes `balanc`; a diagonal similarity
/// transform, eigenvalues unchanged, round-off of the eigen-solve reduced).
pub(crate) fn balance(mut a: DMatrix<f64>) -> DMatrix<f64> {
    const RADIX: f64 = 2.0;
    let n = a.nrows();
    for _ in 0..200 {
        let mut converged = true;
        for i in 0..n {
            let mut c: f64 = (0..n).filter(|&j| j != i).map(|j| a[(j, i)].abs()).sum();
            let r: f64 = (0..n).filter(|&j| j != i).map(|j| a[(i, j)].abs()).sum();
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            while c < r / RADIX {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            while c > r * RADIX {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                converged = false;
                for j in 0..n {
                    a[(i, j)] /= f;
                    a[(j, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    a
}

/// Continuous time: every eigenvalue strictly in the left half plane, by more than the
/// round-off of the balanced eigen-solve (relative to the spectral radius).
pub(crate) fn continuous_stable(poles: &[Complex<f64>]) -> bool {
    let radius = poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
    let tol = 1e-10 * radius.max(1.0);
    poles.iter().all(|p| p.re < -tol)
}

/// Discrete time: every eigenvalue strictly inside the unit circle.
pub(crate) fn discrete_stable(poles: &[Complex<f64>]) -> bool {
    poles.iter().all(|p| p.norm() < 1.0 - 1e-12)
}
