use std::time::Instant;

use faer::sparse::SparseColMat;
use faer::{Mat, MatRef, Side};

use super::pencils::{
    neumann_grid_laplacian, q1_vector_laplacian, q1_vector_null_space, random_banded, spring_chain,
};
use super::*;

fn solver_for(k: &SparseColMat<usize, f64>, settings: EigenSettings) -> SparseEigenSolver {
    SparseEigenSolver::new(k.symbolic(), settings).expect("symbolic analysis")
}

fn solve_cold(
    k: &SparseColMat<usize, f64>,
    m: &SparseColMat<usize, f64>,
    settings: EigenSettings,
) -> EigenPairs {
    solver_for(k, settings)
        .solve(k.as_ref(), m.as_ref(), None, None)
        .expect("eigen solve")
}

fn relative_error(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// Largest |(Phi^T M Phi - I)_ij|.
fn m_orthonormality_error(m: &SparseColMat<usize, f64>, phi: MatRef<'_, f64>) -> f64 {
    let mphi = m.as_ref() * phi;
    let g = phi.transpose() * &mphi;
    kernels::distance_from_identity(g.as_ref())
}

/// Shift-size-independent check of the rigid modes: ||K x|| / (||K||_F ||x||).
fn null_residual(k: &SparseColMat<usize, f64>, x: faer::ColRef<'_, f64>) -> f64 {
    let kx = k.as_ref() * x;
    let k_norm = k.val().iter().map(|v| v * v).sum::<f64>().sqrt();
    kx.norm_l2() / (k_norm * x.norm_l2())
}

#[test]
fn spring_chain_matches_closed_form() {
    // Reference: free-free chain, lambda_j = 2k/m (1 - cos(j pi / n)) (pencils::spring_chain).
    let p = spring_chain(300, 1.0e4, 0.5);
    // Default settings: the eigenvalues reach 1e-10 although only the residual tol is asked for
    // (Rayleigh quotients: eigenvalue error ~ residual^2).
    let settings = EigenSettings::default().n_modes(12);
    let pairs = solve_cold(&p.k, &p.m, settings.clone());
    assert_eq!(pairs.eigenvalues.len(), 12);
    // The zero mode: lambda_0 = 0 exactly, so compare on the scale of the first flexible value.
    assert!(pairs.eigenvalues[0].abs() < 1e-10 * p.exact_eigenvalues[1]);
    for j in 1..12 {
        let err = relative_error(pairs.eigenvalues[j], p.exact_eigenvalues[j]);
        assert!(
            err < 1e-10,
            "mode {j}: {} vs {} (rel {err:e})",
            pairs.eigenvalues[j],
            p.exact_eigenvalues[j]
        );
    }
    assert!(pairs.residuals.iter().all(|&r| r <= settings.tol));
}

#[test]
fn neumann_grid_has_exact_double_eigenvalues() {
    // Reference: 4/h^2 (sin^2(i pi/(2 nx)) + sin^2(j pi/(2 ny))) (pencils::neumann_grid_laplacian);
    // on a square grid (i, j) and (j, i) give exact double eigenvalues.
    let p = neumann_grid_laplacian(30, 30, 0.1);
    let pairs = solve_cold(&p.k, &p.m, EigenSettings::default().n_modes(20));
    assert!(pairs.eigenvalues[0].abs() < 1e-10 * p.exact_eigenvalues[1]);
    for j in 1..20 {
        let err = relative_error(pairs.eigenvalues[j], p.exact_eigenvalues[j]);
        assert!(
            err < 1e-10,
            "mode {j}: {} vs {} (rel {err:e})",
            pairs.eigenvalues[j],
            p.exact_eigenvalues[j]
        );
    }
    // Modes 1-2 are the (1,0)/(0,1) pair: both copies equal to solver precision.
    assert!(relative_error(pairs.eigenvalues[1], pairs.eigenvalues[2]) < 1e-12);
    assert!(m_orthonormality_error(&p.m, pairs.vectors.as_ref()) < 1e-10);
}

#[test]
fn random_banded_pencil_matches_dense_generalized_solution() {
    let p = random_banded(300, 4, 7);
    let n_modes = 16;
    let pairs = solve_cold(
        &p.k,
        &p.m,
        EigenSettings::default().n_modes(n_modes).tol(1e-9),
    );
    // Reference: dense generalized solution, M = L L^T, eig(L^-1 K L^-T) (faer dense Cholesky and
    // self-adjoint eigen).
    let k = p.k.to_dense();
    let m = p.m.to_dense();
    let l = m.llt(Side::Lower).expect("M is SPD").L().to_owned();
    let mut c = k.clone();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        l.as_ref(),
        c.as_mut(),
        faer::Par::Seq,
    );
    let mut ct = c.transpose().to_owned();
    faer::linalg::triangular_solve::solve_lower_triangular_in_place(
        l.as_ref(),
        ct.as_mut(),
        faer::Par::Seq,
    );
    let dense = ct
        .self_adjoint_eigenvalues(Side::Lower)
        .expect("dense eigen");
    for (j, &reference) in dense.iter().take(n_modes).enumerate() {
        let err = relative_error(pairs.eigenvalues[j], reference);
        assert!(
            err < 1e-10,
            "mode {j}: {} vs dense {reference} (rel {err:e})",
            pairs.eigenvalues[j]
        );
    }
}

#[test]
fn vectors_are_m_orthonormal_with_small_residuals() {
    // Reference: the definition of a mass-normalized modal basis, Phi^T M Phi = I (docs/design-notes.md sec. 4).
    let p = q1_vector_laplacian(14, 11, 0.3, 0.25, 6);
    let settings = EigenSettings::default().n_modes(22).tol(1e-9);
    let pairs = solve_cold(&p.k, &p.m, settings);
    assert!(m_orthonormality_error(&p.m, pairs.vectors.as_ref()) < 1e-10);
    for (j, &r) in pairs.residuals.iter().enumerate() {
        assert!(r <= 1e-9, "mode {j}: residual {r:e}");
    }
    // Independent recomputation (faer's sparse products) of the residual of every returned pair.
    let lambda_low = first_flexible(&pairs.eigenvalues);
    for j in 0..pairs.vectors.ncols() {
        let x = pairs.vectors.col(j);
        let (kx, mx) = (p.k.as_ref() * x, p.m.as_ref() * x);
        let (r, _) = relative_residual(
            pairs.eigenvalues[j],
            x,
            kx.as_ref(),
            mx.as_ref(),
            lambda_low,
            norm_1(p.k.as_ref()),
        );
        assert!(r <= 1e-9, "mode {j}: recomputed residual {r:e}");
    }
    // Reference: closed-form Q1 x coupling spectrum (pencils::q1_vector_laplacian), 6 zero modes.
    for j in 0..6 {
        assert!(null_residual(&p.k, pairs.vectors.col(j)) < 1e-10);
    }
    for j in 6..22 {
        let err = relative_error(pairs.eigenvalues[j], p.exact_eigenvalues[j]);
        assert!(
            err < 1e-10,
            "mode {j}: {} vs {} (rel {err:e})",
            pairs.eigenvalues[j],
            p.exact_eigenvalues[j]
        );
    }
}

/// `D K D` with `D = diag(1 + eps sin(i))`: same pattern, still PSD with the same null-space
/// dimension, spectrum moved by O(eps).
fn perturbed(k: &SparseColMat<usize, f64>, eps: f64) -> SparseColMat<usize, f64> {
    let mut out = k.clone();
    let d = |i: usize| 1.0 + eps * (i as f64 * 0.37).sin();
    let col_ptr = k.col_ptr().to_vec();
    let row_idx = k.row_idx().to_vec();
    let vals = out.val_mut();
    for j in 0..k.ncols() {
        for p in col_ptr[j]..col_ptr[j + 1] {
            vals[p] *= d(row_idx[p]) * d(j);
        }
    }
    out
}

#[test]
fn warm_start_takes_fewer_iterations() {
    let p = q1_vector_laplacian(20, 16, 0.3, 0.25, 6);
    let k2 = perturbed(&p.k, 0.01);
    let settings = EigenSettings::default().n_modes(22);
    let mut solver = solver_for(&p.k, settings);
    let previous = solver
        .solve(p.k.as_ref(), p.m.as_ref(), None, None)
        .unwrap();
    let cold = solver.solve(k2.as_ref(), p.m.as_ref(), None, None).unwrap();
    let warm = solver
        .solve(
            k2.as_ref(),
            p.m.as_ref(),
            None,
            Some(previous.vectors.as_ref()),
        )
        .unwrap();
    // Reference: the cold solve of the same perturbed pencil.
    for j in 6..22 {
        assert!(relative_error(warm.eigenvalues[j], cold.eigenvalues[j]) < 1e-10);
    }
    eprintln!(
        "warm start: {} vs cold {} block steps",
        warm.iterations, cold.iterations
    );
    assert!(
        warm.iterations < cold.iterations,
        "warm {} vs cold {} block steps",
        warm.iterations,
        cold.iterations
    );
}

#[test]
fn rigid_basis_is_deflated() {
    let (ex, ey, dofs) = (14, 11, 6);
    let p = q1_vector_laplacian(ex, ey, 0.3, 0.25, dofs);
    let rigid = q1_vector_null_space(ex, ey, dofs);
    let settings = EigenSettings::default().n_modes(22);
    let mut solver = solver_for(&p.k, settings);
    let deflated = solver
        .solve(p.k.as_ref(), p.m.as_ref(), Some(rigid.as_ref()), None)
        .unwrap();
    let plain = solver
        .solve(p.k.as_ref(), p.m.as_ref(), None, None)
        .unwrap();
    assert_eq!(deflated.n_rigid, dofs);
    assert_eq!(deflated.eigenvalues.len(), 22);
    let first_flexible = p.exact_eigenvalues[dofs];
    for j in 0..dofs {
        assert!(deflated.eigenvalues[j].abs() < 1e-12 * first_flexible);
    }
    // Reference: the same pencil solved without deflation (and the closed form).
    for j in dofs..22 {
        assert!(relative_error(deflated.eigenvalues[j], plain.eigenvalues[j]) < 1e-10);
        assert!(relative_error(deflated.eigenvalues[j], p.exact_eigenvalues[j]) < 1e-10);
        assert!(deflated.eigenvalues[j] > 1e-3 * first_flexible);
    }
    assert!(m_orthonormality_error(&p.m, deflated.vectors.as_ref()) < 1e-10);
}

#[test]
fn bad_input_gives_clear_errors() {
    let p = spring_chain(50, 1.0, 1.0);
    let mut solver = solver_for(&p.k, EigenSettings::default().n_modes(5));

    let other = spring_chain(40, 1.0, 1.0);
    let err = solver
        .solve(other.k.as_ref(), other.m.as_ref(), None, None)
        .unwrap_err();
    assert!(
        matches!(err, EigenError::DimensionMismatch { what: "K", .. }),
        "{err}"
    );
    assert!(err.to_string().contains("50 x 50"), "{err}");

    let short_rigid = Mat::<f64>::zeros(49, 1);
    let err = solver
        .solve(p.k.as_ref(), p.m.as_ref(), Some(short_rigid.as_ref()), None)
        .unwrap_err();
    assert!(
        matches!(
            err,
            EigenError::DimensionMismatch {
                what: "rigid_basis",
                ..
            }
        ),
        "{err}"
    );

    let mut nan_k = p.k.clone();
    nan_k.val_mut()[3] = f64::NAN;
    let err = solver
        .solve(nan_k.as_ref(), p.m.as_ref(), None, None)
        .unwrap_err();
    assert!(
        matches!(err, EigenError::NonFinite { what: "K", .. }),
        "{err}"
    );
    assert!(err.to_string().contains("non-finite"), "{err}");

    // sigma = 1 lies inside the spectrum (lambda_max = 4): K - sigma M is indefinite.
    let mut indefinite = solver_for(
        &p.k,
        EigenSettings::default().n_modes(5).shift(Shift::Fixed(1.0)),
    );
    let err = indefinite
        .solve(p.k.as_ref(), p.m.as_ref(), None, None)
        .unwrap_err();
    assert!(
        matches!(err, EigenError::NotPositiveDefinite { .. }),
        "{err}"
    );
    assert!(err.to_string().contains("not positive definite"), "{err}");

    let dependent_rigid = Mat::<f64>::from_fn(50, 2, |_, _| 1.0);
    let err = solver
        .solve(
            p.k.as_ref(),
            p.m.as_ref(),
            Some(dependent_rigid.as_ref()),
            None,
        )
        .unwrap_err();
    assert!(
        matches!(
            err,
            EigenError::RigidBasisDegenerate {
                columns: 2,
                rank: 1
            }
        ),
        "{err}"
    );

    let err = SparseEigenSolver::new(p.k.symbolic(), EigenSettings::default().tol(0.0))
        .err()
        .unwrap();
    assert!(matches!(err, EigenError::InvalidSettings(_)), "{err}");
}

#[test]
fn grid_laplacian_50k_smoke() {
    // ~50k unknowns: size/speed smoke test. Reference: closed form (pencils::neumann_grid_laplacian).
    let p = neumann_grid_laplacian(224, 224, 1.0 / 224.0);
    let start = Instant::now();
    let mut solver = solver_for(&p.k, EigenSettings::default().n_modes(22));
    let pairs = solver
        .solve(p.k.as_ref(), p.m.as_ref(), None, None)
        .unwrap();
    eprintln!(
        "50k grid: symbolic {:.3} s, factor {:.3} s, iterate {:.3} s, {} block steps, total {:.3} s",
        solver.symbolic_seconds,
        pairs.stats.factorization_seconds,
        pairs.stats.iteration_seconds,
        pairs.iterations,
        start.elapsed().as_secs_f64()
    );
    for j in 1..22 {
        let err = relative_error(pairs.eigenvalues[j], p.exact_eigenvalues[j]);
        assert!(err < 1e-9, "mode {j}: rel {err:e}");
    }
}

#[test]
fn warm_start_with_rigid_basis_and_rigid_columns() {
    let (ex, ey, dofs) = (14, 11, 6);
    let p = q1_vector_laplacian(ex, ey, 0.3, 0.25, dofs);
    let p2 = q1_vector_laplacian(ex, ey, 0.303, 0.25, dofs);
    let rigid = q1_vector_null_space(ex, ey, dofs);
    let settings = EigenSettings::default().n_modes(22).block_size(16);
    let mut solver = solver_for(&p.k, settings);
    let first = solver
        .solve(p.k.as_ref(), p.m.as_ref(), Some(rigid.as_ref()), None)
        .unwrap();
    // The previous result's vectors include the rigid columns: they are deflated from the start.
    let warm = solver
        .solve(
            p2.k.as_ref(),
            p2.m.as_ref(),
            Some(rigid.as_ref()),
            Some(first.vectors.as_ref()),
        )
        .unwrap();
    for j in dofs..22 {
        assert!(relative_error(warm.eigenvalues[j], p2.exact_eigenvalues[j]) < 1e-10);
    }
}

#[test]
fn two_threads_give_the_same_pairs() {
    // Reference: the sequential solve (same algorithm; only the summation order may differ).
    let p = q1_vector_laplacian(30, 24, 0.3, 0.25, 6);
    let seq = solve_cold(&p.k, &p.m, EigenSettings::default().n_modes(22));
    let par = solve_cold(
        &p.k,
        &p.m,
        EigenSettings::default()
            .n_modes(22)
            .par(faer::Par::rayon(2)),
    );
    for j in 6..22 {
        assert!(relative_error(par.eigenvalues[j], seq.eigenvalues[j]) < 1e-11);
    }
    assert!(m_orthonormality_error(&p.m, par.vectors.as_ref()) < 1e-10);
}

#[test]
fn split_solves_give_the_same_pairs() {
    // Reference: one solve thread. Splitting a block's columns over threads changes nothing but
    // the schedule (each column's solve is the same sequence of operations), including an uneven
    // split (12 columns over 5 threads: shares of 3 are below the 4-column minimum, so 3 threads).
    let p = q1_vector_laplacian(30, 24, 0.3, 0.25, 6);
    let one = solve_cold(
        &p.k,
        &p.m,
        EigenSettings::default().n_modes(22).solve_threads(1),
    );
    for threads in [2, 5] {
        let split = solve_cold(
            &p.k,
            &p.m,
            EigenSettings::default().n_modes(22).solve_threads(threads),
        );
        assert_eq!(split.iterations, one.iterations);
        for j in 6..22 {
            assert!(
                relative_error(split.eigenvalues[j], one.eigenvalues[j]) < 1e-12,
                "{threads} threads, mode {j}"
            );
        }
        assert!(m_orthonormality_error(&p.m, split.vectors.as_ref()) < 1e-10);
    }
}

#[test]
fn stall_means_no_2x_progress_over_the_last_checks() {
    use super::{ResidualHistory, STALL_CHECKS};
    let history = |worst: &[f64]| {
        let mut h = ResidualHistory::default();
        worst.iter().for_each(|&w| h.push(w));
        h
    };
    // Fewer checks than the window: never stalled.
    assert!(!history(&[2e-5; STALL_CHECKS]).stalled());
    // A floor that fluctuates (the residuals seen on the thick-plate stage): stalled.
    assert!(history(&[2.2e-5, 2.1e-5, 2.6e-5, 3.1e-5, 3.7e-5]).stalled());
    // Slow but real progress (2x within the window): not stalled.
    assert!(!history(&[2.2e-5, 2.0e-5, 1.6e-5, 1.3e-5, 1.0e-5]).stalled());
    // Converging fast: not stalled.
    assert!(!history(&[1e-3, 1e-4, 1e-5, 1e-6, 1e-7]).stalled());
}

#[test]
fn a_shared_workspace_changes_no_result() {
    // Reference: each problem solved with buffers of its own. One workspace lent to three solvers
    // in turn (a large problem, a smaller one over its stale buffers, then the large one again)
    // must give bit-identical pairs: the reused buffers are overwritten before they are read.
    let large = q1_vector_laplacian(30, 24, 0.3, 0.25, 6);
    let small = q1_vector_laplacian(12, 10, 0.2, 0.15, 3);
    let settings = EigenSettings::default().n_modes(22);
    let fresh_large = solve_cold(&large.k, &large.m, settings.clone());
    let fresh_small = solve_cold(&small.k, &small.m, settings.clone());
    let mut workspace = SolveWorkspace::default();
    for (p, fresh) in [
        (&large, &fresh_large),
        (&small, &fresh_small),
        (&large, &fresh_large),
    ] {
        let shared = solver_for(&p.k, settings.clone())
            .solve_in(&mut workspace, p.k.as_ref(), p.m.as_ref(), None, None)
            .expect("eigen solve");
        assert_eq!(shared.iterations, fresh.iterations);
        assert_eq!(shared.eigenvalues, fresh.eigenvalues);
        assert_eq!(shared.vectors, fresh.vectors);
    }
}
