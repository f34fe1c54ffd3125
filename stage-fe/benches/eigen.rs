//! Eigen-solver benchmark: a ~50k-DOF pencil with the sparsity of a 4-node shell mesh (bilinear
//! Laplacian x 6 coupled unknowns per node, 6 zero modes), 22 modes (6 zero + 16 flexible), cold
//! and warm-started after a small design change (plate 1% longer), with and without the rigid
//! basis. Eigenvalue errors are against the closed form (`pencils::q1_vector_laplacian`).
//!
//! `cargo bench -p optimizer --bench eigen [-- BLOCK_SIZE [THREADS [MAX_BASIS]]]`

use std::time::Instant;

use faer::Par;
use stage_fe::pencils::{q1_vector_laplacian, q1_vector_null_space};
use stage_fe::{EigenPairs, EigenSettings, SparseEigenSolver};

fn report(label: &str, pairs: &EigenPairs, wall_s: f64, exact: &[f64]) {
    let worst_rel = (pairs.n_rigid.max(6)..pairs.eigenvalues.len())
        .map(|j| ((pairs.eigenvalues[j] - exact[j]) / exact[j]).abs())
        .fold(0.0f64, f64::max);
    let worst_res = pairs.residuals.iter().fold(0.0f64, |a, &b| a.max(b));
    println!(
        "{label:<30} factor {:>6.3} s  iterate {:>6.3} s (solves {:>6.3} s)  total {:>6.3} s  \
         block steps {:>3}  restarts {:>2}  max residual {worst_res:.1e}  max eigenvalue error \
         {worst_rel:.1e}",
        pairs.stats.factorization_seconds,
        pairs.stats.iteration_seconds,
        pairs.stats.triangular_solve_seconds,
        wall_s,
        pairs.iterations,
        pairs.stats.restarts,
    );
}

fn main() {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .filter(|a| a != "--bench")
        .collect();
    let defaults = EigenSettings::default();
    let block = args
        .first()
        .and_then(|a| a.parse().ok())
        .unwrap_or(defaults.block_size);
    let threads: usize = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1);
    let max_basis: usize = args.get(2).and_then(|a| a.parse().ok()).unwrap_or(0);
    let par = if threads <= 1 {
        Par::Seq
    } else {
        Par::rayon(threads)
    };
    let (ex, ey, dofs) = (91, 91, 6);

    let start = Instant::now();
    let p = q1_vector_laplacian(ex, ey, 0.3, 0.3, dofs);
    let rigid = q1_vector_null_space(ex, ey, dofs);
    // A small design change: the plate 1% longer (K and M both change, same pattern and null space).
    let p2 = q1_vector_laplacian(ex, ey, 0.303, 0.3, dofs);
    println!(
        "pencil: {} DOF, {} stored entries, built in {:.3} s; block {block}, {threads} thread(s)",
        p.k.nrows(),
        p.k.compute_nnz(),
        start.elapsed().as_secs_f64()
    );

    let settings = EigenSettings::default()
        .n_modes(22)
        .block_size(block)
        .max_basis(max_basis)
        .par(par);
    let mut solver = SparseEigenSolver::new(p.k.symbolic(), settings).expect("symbolic");
    println!(
        "symbolic Cholesky (AMD): {:.3} s, factor entries {}",
        solver.symbolic_seconds,
        solver.factor_nnz()
    );
    for (label, basis) in [
        ("rigid basis", Some(rigid.as_ref())),
        ("no rigid basis", None),
    ] {
        let t = Instant::now();
        let cold = solver
            .solve(p.k.as_ref(), p.m.as_ref(), basis, None)
            .expect("cold");
        report(
            &format!("cold, {label}"),
            &cold,
            t.elapsed().as_secs_f64(),
            &p.exact_eigenvalues,
        );

        let t = Instant::now();
        let cold2 = solver
            .solve(p2.k.as_ref(), p2.m.as_ref(), basis, None)
            .expect("cold 2");
        let wall_cold2 = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let warm = solver
            .solve(
                p2.k.as_ref(),
                p2.m.as_ref(),
                basis,
                Some(cold.vectors.as_ref()),
            )
            .expect("warm");
        let wall_warm = t.elapsed().as_secs_f64();
        report(
            &format!("cold, changed, {label}"),
            &cold2,
            wall_cold2,
            &p2.exact_eigenvalues,
        );
        report(
            &format!("warm, changed, {label}"),
            &warm,
            wall_warm,
            &p2.exact_eigenvalues,
        );
    }
}
