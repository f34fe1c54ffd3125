//! Geometry optimization (paper eq. 2, DESIGN.md section 9) on a coarse mesh with the independent
//! reference eigen-solver of the FE tests.

mod fe_support;

use optimizer::geometry::StageGeometry;
use optimizer::mesh::MeshTopology;
use optimizer::modes::ModalAnalyzer;
use optimizer::optimize::{
    eigenvalue_sensitivities_with, optimize_geometry, Method, OptimizeSettings,
};
use optimizer::spec::{Spec, ThetaP};
use optimizer::assembly::{AssemblyPattern, SystemMatrices};
use optimizer::modes::{EigenSolution, EigenStep};
use faer::linalg::solvers::Solve;
use faer::linalg::triangular_solve::solve_lower_triangular_in_place;
use faer::sparse::linalg::solvers::{Llt, SymbolicLlt};
use faer::sparse::SparseColMat;
use faer::{Mat, MatRef, Par, Side};

/// A case spec on a coarse mesh (seconds per analysis in the dev profile).
fn coarse_spec(name: &str) -> Spec {
    let mut s =
        Spec::load(format!("{}/specs/{name}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap();
    s.mesh.element_size_mm = 50.0;
    s.mesh.min_rib_height_elements = 1;
    s.modes.flexible_modes = 12;
    s
}

fn settings(s: &Spec, method: Method) -> OptimizeSettings {
    OptimizeSettings::from_spec(s.optimization.as_ref().unwrap()).method(method)
}

/// A warm-started shift-invert subspace iteration: the optimizer's successive designs differ
/// little, so the previous modes converge in a few sweeps (the FE tests' reference solver starts
/// cold every time).
struct WarmSubspace {
    symbolic: SymbolicLlt<usize>,
}

fn warm_factory(pattern: &AssemblyPattern, _: usize) -> anyhow::Result<WarmSubspace> {
    Ok(WarmSubspace {
        symbolic: SymbolicLlt::try_new(pattern.symbolic().as_ref(), Side::Lower)?,
    })
}

impl EigenStep for WarmSubspace {
    fn solve(
        &mut self,
        system: &SystemMatrices,
        n_modes: usize,
        _rigid: MatRef<'_, f64>,
        warm: Option<MatRef<'_, f64>>,
    ) -> anyhow::Result<EigenSolution> {
        // Shift at about -(2 pi 1 Hz)^2 keeps K - sigma M positive definite.
        let sigma = -40.0;
        let n = system.k.nrows();
        let (sym, kv) = system.k.parts();
        let vals: Vec<f64> = kv.iter().zip(system.m.val()).map(|(k, m)| k - sigma * m).collect();
        let a = SparseColMat::new(sym.to_owned()?, vals);
        let llt = Llt::try_new_with_symbolic(self.symbolic.clone(), a.as_ref(), Side::Lower)?;
        let p = (n_modes + 8).min(n);
        let mut q = Mat::from_fn(n, p, |i, j| {
            ((i * (j + 1)) as f64 * 0.618_033_988_7).sin() + 0.1 * ((i + j) as f64).cos()
        });
        if let Some(w) = warm {
            for j in 0..w.ncols().min(p) {
                for i in 0..n {
                    q[(i, j)] = w[(i, j)];
                }
            }
        }
        let mut last = vec![0.0; n_modes];
        for _ in 0..300 {
            let mut y = &system.m * &q;
            llt.solve_in_place(y.as_mut());
            let y = y.qr().compute_thin_Q();
            // M-orthonormalize, then Rayleigh-Ritz is a standard symmetric eigenproblem.
            let g = y.transpose() * (&system.m * &y);
            let g = Mat::from_fn(p, p, |i, j| 0.5 * (g[(i, j)] + g[(j, i)]));
            let l = g.llt(Side::Lower).map_err(|e| anyhow::anyhow!("{e:?}"))?;
            let mut yt = y.transpose().to_owned();
            solve_lower_triangular_in_place(l.L(), yt.as_mut(), Par::Seq);
            let y = yt.transpose().to_owned();
            let kr = y.transpose() * (&system.k * &y);
            let kr = Mat::from_fn(p, p, |i, j| 0.5 * (kr[(i, j)] + kr[(j, i)]));
            let evd = kr.self_adjoint_eigen(Side::Lower).map_err(|e| anyhow::anyhow!("{e:?}"))?;
            q = &y * evd.U();
            let lambdas: Vec<f64> = (0..p).map(|i| evd.S().column_vector()[i]).collect();
            let top = lambdas[n_modes - 1].abs();
            let done = (0..n_modes).all(|i| (lambdas[i] - last[i]).abs() <= 1e-9 * top);
            last.copy_from_slice(&lambdas[..n_modes]);
            if done {
                return Ok(EigenSolution {
                    eigenvalues: last,
                    vectors: q.subcols(0, n_modes).to_owned(),
                    factorization_s: 0.0,
                });
            }
        }
        anyhow::bail!("subspace iteration did not converge")
    }
}

#[test]
fn probe_slp_and_cobyla() {
    let s = coarse_spec("case1-proposed");
    for method in [Method::Slp, Method::Cobyla] {
        let r = optimize_geometry(&s, warm_factory, &settings(&s, method)).unwrap();
        println!("{}", serde_json::to_string(&r).unwrap());
    }
}
