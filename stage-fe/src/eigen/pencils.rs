//! Reference pencils `(K, M)` with closed-form spectra, in the solver's input convention (one
//! shared pattern, both triangles stored, sorted row indices). Used by the tests and the benchmark.

use faer::sparse::{SparseColMat, Triplet};

use super::kernels::SplitMix64;

/// A pencil and its exact eigenvalues (ascending, with multiplicity).
pub struct Pencil {
    pub k: SparseColMat<usize, f64>,
    pub m: SparseColMat<usize, f64>,
    /// All eigenvalues when known in closed form, ascending.
    pub exact_eigenvalues: Vec<f64>,
}

/// Builds `K` and `M` on the union of their patterns (explicit zeros where only one has an entry).
fn pencil_from_entries(
    n: usize,
    k: &[(usize, usize, f64)],
    m: &[(usize, usize, f64)],
) -> (SparseColMat<usize, f64>, SparseColMat<usize, f64>) {
    let both = |own: &[(usize, usize, f64)], other: &[(usize, usize, f64)]| {
        let mut triplets: Vec<Triplet<usize, usize, f64>> =
            own.iter().map(|&(i, j, v)| Triplet::new(i, j, v)).collect();
        triplets.extend(other.iter().map(|&(i, j, _)| Triplet::new(i, j, 0.0)));
        SparseColMat::try_new_from_triplets(n, n, &triplets).expect("valid pencil triplets")
    };
    (both(k, m), both(m, k))
}

/// Free-free chain of `n` masses `mass` joined by `n - 1` springs `stiffness`.
///
/// Exact eigenvalues (e.g. Gantmacher & Krein, "Oscillation matrices and kernels", ch. III; the
/// 1-D Neumann Laplacian): `lambda_j = 2 k / m (1 - cos(j pi / n))`, `j = 0 .. n-1`.
pub fn spring_chain(n: usize, stiffness: f64, mass: f64) -> Pencil {
    let mut k = Vec::new();
    let mut m = Vec::new();
    for i in 0..n {
        let springs = usize::from(i > 0) + usize::from(i + 1 < n);
        k.push((i, i, springs as f64 * stiffness));
        m.push((i, i, mass));
        if i + 1 < n {
            k.push((i, i + 1, -stiffness));
            k.push((i + 1, i, -stiffness));
        }
    }
    let (k, m) = pencil_from_entries(n, &k, &m);
    let exact = (0..n)
        .map(|j| {
            2.0 * stiffness / mass * (1.0 - (j as f64 * std::f64::consts::PI / n as f64).cos())
        })
        .collect();
    Pencil {
        k,
        m,
        exact_eigenvalues: sorted(exact),
    }
}

/// 5-point Laplacian on an `nx x ny` cell-centred grid of spacing `h` with free (Neumann) edges,
/// `M = I`.
///
/// Exact eigenvalues (separation of variables, discrete cosine modes): `4 / h^2 (sin^2(i pi /
/// (2 nx)) + sin^2(j pi / (2 ny)))`; on a square grid every `i != j` pair is a double eigenvalue.
pub fn neumann_grid_laplacian(nx: usize, ny: usize, h: f64) -> Pencil {
    let n = nx * ny;
    let id = |ix: usize, iy: usize| iy * nx + ix;
    let c = 1.0 / (h * h);
    let mut k = Vec::with_capacity(5 * n);
    let mut m = Vec::with_capacity(n);
    for iy in 0..ny {
        for ix in 0..nx {
            let i = id(ix, iy);
            let mut neighbours = Vec::with_capacity(4);
            if ix > 0 {
                neighbours.push(id(ix - 1, iy));
            }
            if ix + 1 < nx {
                neighbours.push(id(ix + 1, iy));
            }
            if iy > 0 {
                neighbours.push(id(ix, iy - 1));
            }
            if iy + 1 < ny {
                neighbours.push(id(ix, iy + 1));
            }
            k.push((i, i, neighbours.len() as f64 * c));
            k.extend(neighbours.iter().map(|&j| (i, j, -c)));
            m.push((i, i, 1.0));
        }
    }
    let (k, m) = pencil_from_entries(n, &k, &m);
    let s = |i: usize, cells: usize| {
        (i as f64 * std::f64::consts::PI / (2.0 * cells as f64))
            .sin()
            .powi(2)
    };
    let exact = (0..nx)
        .flat_map(|i| (0..ny).map(move |j| 4.0 * c * (s(i, nx) + s(j, ny))))
        .collect();
    Pencil {
        k,
        m,
        exact_eigenvalues: sorted(exact),
    }
}

/// Bilinear (Q1) finite elements of the Laplacian on an `ex x ey` element rectangle `lx x ly`,
/// consistent mass, tensored with a `dofs x dofs` coupling `I + tridiag(-1, 2, -1)`: a pencil with
/// the sparsity of a 4-node shell mesh (`dofs = 6` unknowns per node, 9-node stencil) and exactly
/// `dofs` zero eigenvalues (the constant field per component).
///
/// Exact eigenvalues: the 1-D linear-element free-free pencil has `mu_i = 6 / h^2 (1 - cos(i pi /
/// e)) / (2 + cos(i pi / e))`, `i = 0..e` (uniform mesh, cosine modes; e.g. Strang & Fix, "An
/// analysis of the finite element method", sec. 6.3); the tensor product gives `(mu_i^x + mu_j^y)
/// c_l` with `c_l = 1 + 4 sin^2(l pi / (2 (dofs + 1)))`, `l = 1..dofs`, the eigenvalues of the
/// coupling.
pub fn q1_vector_laplacian(ex: usize, ey: usize, lx: f64, ly: f64, dofs: usize) -> Pencil {
    let (nx, ny) = (ex + 1, ey + 1);
    let n = nx * ny * dofs;
    let (hx, hy) = (lx / ex as f64, ly / ey as f64);
    // 1-D element matrices: stiffness (1/h)[1 -1; -1 1], mass (h/6)[2 1; 1 2].
    let k1 = |h: f64, a: usize, b: usize| if a == b { 1.0 / h } else { -1.0 / h };
    let m1 = |h: f64, a: usize, b: usize| if a == b { h / 3.0 } else { h / 6.0 };
    let coupling = |a: usize, b: usize| match a.abs_diff(b) {
        0 => 3.0,
        1 => -1.0,
        _ => 0.0,
    };
    let node = |ix: usize, iy: usize| iy * nx + ix;
    let mut k = Vec::new();
    let mut m = Vec::new();
    for ey_i in 0..ey {
        for ex_i in 0..ex {
            for (ax, ay) in corners() {
                for (bx, by) in corners() {
                    let kq = k1(hx, ax, bx) * m1(hy, ay, by) + m1(hx, ax, bx) * k1(hy, ay, by);
                    let mq = m1(hx, ax, bx) * m1(hy, ay, by);
                    let na = node(ex_i + ax, ey_i + ay);
                    let nb = node(ex_i + bx, ey_i + by);
                    for ca in 0..dofs {
                        for cb in 0..dofs {
                            let c = coupling(ca, cb);
                            if c != 0.0 {
                                k.push((na * dofs + ca, nb * dofs + cb, kq * c));
                            }
                        }
                        m.push((na * dofs + ca, nb * dofs + ca, mq));
                    }
                }
            }
        }
    }
    let (k, m) = pencil_from_entries(n, &k, &m);
    let mu = |e: usize, h: f64| -> Vec<f64> {
        (0..=e)
            .map(|i| {
                let c = (i as f64 * std::f64::consts::PI / e as f64).cos();
                6.0 / (h * h) * (1.0 - c) / (2.0 + c)
            })
            .collect()
    };
    let (mux, muy) = (mu(ex, hx), mu(ey, hy));
    let mut exact = Vec::with_capacity(n);
    for l in 1..=dofs {
        let c_l = 1.0
            + 4.0
                * (l as f64 * std::f64::consts::PI / (2.0 * (dofs + 1) as f64))
                    .sin()
                    .powi(2);
        for &x in &mux {
            for &y in &muy {
                exact.push((x + y) * c_l);
            }
        }
    }
    Pencil {
        k,
        m,
        exact_eigenvalues: sorted(exact),
    }
}

/// Null space of [`q1_vector_laplacian`]: one constant field per component.
pub fn q1_vector_null_space(ex: usize, ey: usize, dofs: usize) -> faer::Mat<f64> {
    let n = (ex + 1) * (ey + 1) * dofs;
    faer::Mat::from_fn(n, dofs, |i, c| if i % dofs == c { 1.0 } else { 0.0 })
}

fn corners() -> impl Iterator<Item = (usize, usize)> {
    [(0, 0), (1, 0), (0, 1), (1, 1)].into_iter()
}

/// A random banded SPD pencil (`M` not diagonal), half-bandwidth `band`; spectrum not known in
/// closed form (compare with a dense solution).
pub fn random_banded(n: usize, band: usize, seed: u64) -> Pencil {
    let mut rng = SplitMix64::new(seed);
    let mut k = Vec::new();
    let mut m = Vec::new();
    for i in 0..n {
        for j in i + 1..(i + band + 1).min(n) {
            let (kv, mv) = (rng.next_signed_unit(), 0.3 * rng.next_signed_unit());
            k.extend([(i, j, kv), (j, i, kv)]);
            m.extend([(i, j, mv), (j, i, mv)]);
        }
    }
    // Diagonal dominance makes both positive definite; the random scale spreads the spectrum.
    for i in 0..n {
        let k_diag = 2.0 * band as f64 + 10.0 * (1.0 + rng.next_signed_unit());
        k.push((i, i, k_diag));
        m.push((i, i, 0.6 * band as f64 + 1.0));
    }
    let (k, m) = pencil_from_entries(n, &k, &m);
    Pencil {
        k,
        m,
        exact_eigenvalues: Vec::new(),
    }
}

fn sorted(mut v: Vec<f64>) -> Vec<f64> {
    v.sort_by(f64::total_cmp);
    v
}
