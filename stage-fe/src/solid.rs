//! The 8-node hexahedron with Wilson's incompatible modes (Wilson, Taylor, Doherty & Ghaboussi 1973),
//! for axis-aligned boxes, with consistent mass.
//!
//! Why a solid element: the stage is a union of axis-aligned boxes (plate, ribs, magnets), so a
//! structured hexahedral mesh represents it exactly, with every rib-plate junction, wide rib and
//! bonded magnet carried by 3-D elasticity instead of by shell-theory approximations (a vertical
//! shell strip misses the torsion of the rib-plate T junction, and a rib wider than tall is no strip).
//! One element through a 1 mm wall must still bend correctly: the trilinear hexahedron is far too
//! stiff in bending (parasitic shear), so each displacement component gets the three bubble modes
//! 1 - xi^2, 1 - eta^2, 1 - zeta^2 (9 internal DOFs, condensed per element). On a box (constant
//! Jacobian) the element passes the patch test and is exact in pure bending in every direction, and
//! the zeta bubble of w lets the thickness strain follow Poisson's ratio (no thickness locking).
//!
//! DOFs: 3 translations per node, `3 * node + d`. Node order (VTK_HEXAHEDRON): the face z = z_lo
//! counter-clockwise from (x_lo, y_lo), then the face z = z_hi in the same order.

/// 24 x 24 element matrix; DOF `3 * node + d`, d = u_x, u_y, u_z.
pub type ElementMatrix = [[f64; 24]; 24];

/// An isotropic linear-elastic material.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SolidMaterial {
    pub e_pa: f64,
    pub nu: f64,
    pub rho_kg_m3: f64,
}

/// Stiffness and consistent mass of one element.
pub struct SolidMatrices {
    pub k: ElementMatrix,
    pub m: ElementMatrix,
}

/// Natural coordinates of the 8 nodes.
pub const NODE_XI: [[f64; 3]; 8] = [
    [-1.0, -1.0, -1.0],
    [1.0, -1.0, -1.0],
    [1.0, 1.0, -1.0],
    [-1.0, 1.0, -1.0],
    [-1.0, -1.0, 1.0],
    [1.0, -1.0, 1.0],
    [1.0, 1.0, 1.0],
    [-1.0, 1.0, 1.0],
];

const GAUSS: f64 = 0.577_350_269_189_625_8;
/// Incompatible (internal) DOFs: 3 bubbles x 3 displacement components.
const N_INTERNAL: usize = 9;

/// Stiffness (internal modes condensed) and consistent mass of the box with edge lengths
/// `size_m` = [dx, dy, dz].
pub fn hex8_incompatible(size_m: [f64; 3], material: &SolidMaterial) -> SolidMatrices {
    let blocks = StiffnessBlocks::of_box(size_m, material, |_, _| {});
    SolidMatrices {
        k: condense(blocks.k_cc, &blocks.k_ci, blocks.k_ii),
        m: consistent_mass(blocks.det_j, material.rho_kg_m3),
    }
}

/// The uncondensed stiffness of a box: nodal-nodal, nodal-internal and internal-internal blocks.
struct StiffnessBlocks {
    k_cc: [[f64; 24]; 24],
    k_ci: [[f64; N_INTERNAL]; 24],
    k_ii: [[f64; N_INTERNAL]; N_INTERNAL],
    det_j: f64,
}

/// D times the strain matrices at one Gauss point (the stresses of unit nodal and internal
/// displacements).
struct StressMatrices {
    db_c: [[f64; 24]; 6],
    db_i: [[f64; N_INTERNAL]; 6],
}

impl StiffnessBlocks {
    /// The blocks of the box `size_m`, with `visit` called at each Gauss point (its natural
    /// coordinates and stress matrices) for quantities integrated alongside.
    fn of_box(
        size_m: [f64; 3],
        material: &SolidMaterial,
        mut visit: impl FnMut([f64; 3], &StressMatrices),
    ) -> Self {
        let d = elasticity(material);
        // d(xi)/dx per direction: the Jacobian of a box is diagonal and constant.
        let inv_j: [f64; 3] = std::array::from_fn(|k| 2.0 / size_m[k]);
        let det_j = size_m.iter().product::<f64>() / 8.0;
        let mut blocks = StiffnessBlocks {
            k_cc: [[0.0; 24]; 24],
            k_ci: [[0.0; N_INTERNAL]; 24],
            k_ii: [[0.0; N_INTERNAL]; N_INTERNAL],
            det_j,
        };
        for gp in gauss_points() {
            let (b_c, b_i) = strain_matrices(gp, inv_j);
            let (db_c, db_i) = (mat_mul_6(&d, &b_c), mat_mul_6(&d, &b_i));
            accumulate(&mut blocks.k_cc, &b_c, &db_c, det_j);
            accumulate(&mut blocks.k_ci, &b_c, &db_i, det_j);
            accumulate(&mut blocks.k_ii, &b_i, &db_i, det_j);
            visit(gp, &StressMatrices { db_c, db_i });
        }
        blocks
    }
}

/// The consistent mass matrix of a box with Jacobian determinant `det_j`.
fn consistent_mass(det_j: f64, rho_kg_m3: f64) -> ElementMatrix {
    let mut m = [[0.0; 24]; 24];
    for gp in gauss_points() {
        let n = shape_functions(gp);
        for a in 0..8 {
            for b in 0..8 {
                let mab = rho_kg_m3 * n[a] * n[b] * det_j;
                for c in 0..3 {
                    m[3 * a + c][3 * b + c] += mab;
                }
            }
        }
    }
    m
}

/// The derivatives of [`hex8_incompatible`]'s stiffness and mass with respect to each box edge
/// length d = x, y, z, exact (no differencing: an element a hundredth of a millimetre thin
/// differentiates as accurately as any other).
///
/// With a = 2 / size and the strain matrices linear in a, B = sum_k a_k B_k, so dB/ds_d =
/// -(a_d B_d) / s_d and d(det J)/ds_d = det J / s_d. Each block K_xy = sum det J B_x^T D B_y
/// thus has dK_xy/ds_d = (K_xy - P_xy - P_yx^T) / s_d with P_xy = sum det J (a_d B_d)_x^T D B_y
/// (cheap: a_d B_d has one direction's entries only), and the condensed K = K_cc - K_ci X
/// (X = K_ii^-1 K_ic) has dK = dK_cc - dK_ci X - X^T dK_ic + X^T dK_ii X. The mass is linear in
/// each edge: dM/ds_d = M / s_d.
pub fn hex8_incompatible_size_gradients(
    size_m: [f64; 3],
    material: &SolidMaterial,
) -> [SolidMatrices; 3] {
    let inv_j: [f64; 3] = std::array::from_fn(|k| 2.0 / size_m[k]);
    let det_j = size_m.iter().product::<f64>() / 8.0;
    let mut p_cc = [[[0.0; 24]; 24]; 3];
    let mut p_ci = [[[0.0; N_INTERNAL]; 24]; 3];
    let mut p_ic = [[[0.0; 24]; N_INTERNAL]; 3];
    let mut p_ii = [[[0.0; N_INTERNAL]; N_INTERNAL]; 3];
    let blocks = StiffnessBlocks::of_box(size_m, material, |gp, g| {
        for dim in 0..3 {
            let mut along = [0.0; 3];
            along[dim] = inv_j[dim];
            // a_d B_d: the part of the strain matrices that scales with 1 / s_d.
            let (bd_c, bd_i) = strain_matrices(gp, along);
            accumulate(&mut p_cc[dim], &bd_c, &g.db_c, det_j);
            accumulate(&mut p_ci[dim], &bd_c, &g.db_i, det_j);
            accumulate(&mut p_ic[dim], &bd_i, &g.db_c, det_j);
            accumulate(&mut p_ii[dim], &bd_i, &g.db_i, det_j);
        }
    });
    let StiffnessBlocks {
        k_cc, k_ci, k_ii, ..
    } = blocks;
    let l = cholesky(k_ii);
    // Row r of X^T, i.e. K_ii^-1 (K_ic column r).
    let x: [[f64; N_INTERNAL]; 24] = std::array::from_fn(|r| cholesky_solve(&l, k_ci[r]));
    let mass = consistent_mass(det_j, material.rho_kg_m3);
    std::array::from_fn(|dim| {
        let s_d = size_m[dim];
        let (pcc, pci, pic, pii) = (&p_cc[dim], &p_ci[dim], &p_ic[dim], &p_ii[dim]);
        let dci: [[f64; N_INTERNAL]; 24] = std::array::from_fn(|r| {
            std::array::from_fn(|i| (k_ci[r][i] - pci[r][i] - pic[i][r]) / s_d)
        });
        let dii: [[f64; N_INTERNAL]; N_INTERNAL] = std::array::from_fn(|i| {
            std::array::from_fn(|j| (k_ii[i][j] - pii[i][j] - pii[j][i]) / s_d)
        });
        // X^T dK_ii, row r.
        let xd: [[f64; N_INTERNAL]; 24] = std::array::from_fn(|r| {
            std::array::from_fn(|j| (0..N_INTERNAL).map(|i| x[r][i] * dii[i][j]).sum())
        });
        let k = std::array::from_fn(|r| {
            std::array::from_fn(|c| {
                let mut v = (k_cc[r][c] - pcc[r][c] - pcc[c][r]) / s_d;
                for i in 0..N_INTERNAL {
                    v += xd[r][i] * x[c][i] - dci[r][i] * x[c][i] - x[r][i] * dci[c][i];
                }
                v
            })
        });
        let m = mass.map(|row| row.map(|v| v / s_d));
        SolidMatrices { k, m }
    })
}

/// The isotropic elasticity matrix, strains [e_xx, e_yy, e_zz, g_xy, g_yz, g_zx].
fn elasticity(material: &SolidMaterial) -> [[f64; 6]; 6] {
    let (e, nu) = (material.e_pa, material.nu);
    let lambda = e * nu / ((1.0 + nu) * (1.0 - 2.0 * nu));
    let mu = e / (2.0 * (1.0 + nu));
    let mut d = [[0.0; 6]; 6];
    for i in 0..3 {
        d[i][..3].fill(lambda);
        d[i][i] = lambda + 2.0 * mu;
        d[3 + i][3 + i] = mu;
    }
    d
}

fn gauss_points() -> impl Iterator<Item = [f64; 3]> {
    NODE_XI
        .iter()
        .map(|xi| std::array::from_fn(|k| GAUSS * xi[k]))
}

/// Trilinear shape functions at `xi`.
pub fn shape_functions(xi: [f64; 3]) -> [f64; 8] {
    std::array::from_fn(|a| {
        (0..3)
            .map(|k| 0.5 * (1.0 + NODE_XI[a][k] * xi[k]))
            .product()
    })
}

/// Strain-displacement matrices at `xi`: nodal (6 x 24) and internal bubbles (6 x 9, internal DOF
/// `3 * component + bubble`).
fn strain_matrices(xi: [f64; 3], inv_j: [f64; 3]) -> ([[f64; 24]; 6], [[f64; N_INTERNAL]; 6]) {
    let mut b_c = [[0.0; 24]; 6];
    for (a, node) in NODE_XI.iter().enumerate() {
        let grad: [f64; 3] = std::array::from_fn(|k| {
            let mut g = 0.5 * node[k] * inv_j[k];
            for l in (0..3).filter(|&l| l != k) {
                g *= 0.5 * (1.0 + node[l] * xi[l]);
            }
            g
        });
        fill_strain_columns(&mut b_c, 3 * a, grad);
    }
    let mut b_i = [[0.0; N_INTERNAL]; 6];
    for component in 0..3 {
        for bubble in 0..3 {
            // d/dx_k (1 - xi_bubble^2) = -2 xi_bubble (d xi_bubble / dx_k), nonzero for k = bubble.
            let mut grad = [0.0; 3];
            grad[bubble] = -2.0 * xi[bubble] * inv_j[bubble];
            let col = 3 * component + bubble;
            let mut cols = [[0.0; 3]; 6];
            fill_strain_columns(&mut cols, 0, grad);
            for r in 0..6 {
                b_i[r][col] = cols[r][component];
            }
        }
    }
    (b_c, b_i)
}

/// Writes the strain columns of a scalar field with gradient `grad` driving u_x, u_y, u_z into
/// columns `first..first + 3` of `b`.
fn fill_strain_columns<const N: usize>(b: &mut [[f64; N]; 6], first: usize, grad: [f64; 3]) {
    let [gx, gy, gz] = grad;
    let (u, v, w) = (first, first + 1, first + 2);
    b[0][u] = gx;
    b[1][v] = gy;
    b[2][w] = gz;
    b[3][u] = gy;
    b[3][v] = gx;
    b[4][v] = gz;
    b[4][w] = gy;
    b[5][w] = gx;
    b[5][u] = gz;
}

fn mat_mul_6<const N: usize>(d: &[[f64; 6]; 6], b: &[[f64; N]; 6]) -> [[f64; N]; 6] {
    let mut out = [[0.0; N]; 6];
    for i in 0..6 {
        for k in 0..6 {
            if d[i][k] != 0.0 {
                for j in 0..N {
                    out[i][j] += d[i][k] * b[k][j];
                }
            }
        }
    }
    out
}

/// `target += w * a^T db`.
fn accumulate<const R: usize, const C: usize>(
    target: &mut [[f64; C]; R],
    a: &[[f64; R]; 6],
    db: &[[f64; C]; 6],
    w: f64,
) {
    for r in 0..R {
        for s in 0..6 {
            let a_sr = a[s][r];
            if a_sr != 0.0 {
                for c in 0..C {
                    target[r][c] += w * a_sr * db[s][c];
                }
            }
        }
    }
}

/// K_cc - K_ci K_ii^-1 K_ic (static condensation of the internal modes).
fn condense(
    mut k_cc: [[f64; 24]; 24],
    k_ci: &[[f64; N_INTERNAL]; 24],
    k_ii: [[f64; N_INTERNAL]; N_INTERNAL],
) -> ElementMatrix {
    // K_ii is symmetric positive definite (the bubbles have no rigid motion): X = K_ii^-1 K_ic by
    // Cholesky.
    let l = cholesky(k_ii);
    for r in 0..24 {
        let x = cholesky_solve(&l, k_ci[r]);
        for c in r..24 {
            let v: f64 = (0..N_INTERNAL).map(|j| k_ci[c][j] * x[j]).sum();
            k_cc[r][c] -= v;
            if c != r {
                k_cc[c][r] -= v;
            }
        }
    }
    k_cc
}

fn cholesky<const N: usize>(a: [[f64; N]; N]) -> [[f64; N]; N] {
    let mut l = [[0.0; N]; N];
    for j in 0..N {
        let d = a[j][j] - (0..j).map(|k| l[j][k] * l[j][k]).sum::<f64>();
        l[j][j] = d.sqrt();
        for i in j + 1..N {
            let s = a[i][j] - (0..j).map(|k| l[i][k] * l[j][k]).sum::<f64>();
            l[i][j] = s / l[j][j];
        }
    }
    l
}

fn cholesky_solve<const N: usize>(l: &[[f64; N]; N], b: [f64; N]) -> [f64; N] {
    let mut y = b;
    for i in 0..N {
        y[i] = (y[i] - (0..i).map(|k| l[i][k] * y[k]).sum::<f64>()) / l[i][i];
    }
    for i in (0..N).rev() {
        y[i] = (y[i] - (i + 1..N).map(|k| l[k][i] * y[k]).sum::<f64>()) / l[i][i];
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    const ALU: SolidMaterial = SolidMaterial {
        e_pa: 68.9e9,
        nu: 0.33,
        rho_kg_m3: 2700.0,
    };

    #[test]
    fn size_gradients_match_differences_and_euler_identities() {
        // References: central differences of the element matrices (a regular box, relative step
        // 1e-5, where they are accurate to ~1e-9), and Euler's theorem for homogeneous
        // functions (K scales with length, M with length^3: sum_d s_d dK/ds_d = K and
        // sum_d s_d dM/ds_d = 3 M), which also holds for a sliver 1/800 of its width thin.
        for size in [[4e-3, 3e-3, 2e-3], [8e-3, 8e-3, 1e-5]] {
            let e = hex8_incompatible(size, &ALU);
            let g = hex8_incompatible_size_gradients(size, &ALU);
            let k_scale = e.k.iter().flatten().fold(0.0_f64, |a, v| a.max(v.abs()));
            let m_scale = e.m.iter().flatten().fold(0.0_f64, |a, v| a.max(v.abs()));
            for r in 0..24 {
                for c in 0..24 {
                    let euler_k: f64 = (0..3).map(|d| size[d] * g[d].k[r][c]).sum();
                    let euler_m: f64 = (0..3).map(|d| size[d] * g[d].m[r][c]).sum();
                    assert!(
                        (euler_k - e.k[r][c]).abs() <= 1e-10 * k_scale,
                        "K[{r}][{c}]"
                    );
                    assert!((euler_m - 3.0 * e.m[r][c]).abs() <= 1e-12 * m_scale);
                }
            }
            if size[2] < 1e-4 {
                continue;
            }
            for dim in 0..3 {
                let h = 1e-5 * size[dim];
                let at = |sign: f64| {
                    let mut s = size;
                    s[dim] += sign * h;
                    hex8_incompatible(s, &ALU)
                };
                let (p, m) = (at(1.0), at(-1.0));
                let scale = k_scale / size[dim];
                for r in 0..24 {
                    for c in 0..24 {
                        let fd = (p.k[r][c] - m.k[r][c]) / (2.0 * h);
                        assert!(
                            (g[dim].k[r][c] - fd).abs() <= 1e-7 * scale,
                            "dK/ds_{dim}[{r}][{c}]: {} vs {fd}",
                            g[dim].k[r][c]
                        );
                        let fd_m = (p.m[r][c] - m.m[r][c]) / (2.0 * h);
                        assert!((g[dim].m[r][c] - fd_m).abs() <= 1e-7 * m_scale / size[dim]);
                    }
                }
            }
        }
    }

    fn nodes(size: [f64; 3]) -> [[f64; 3]; 8] {
        NODE_XI.map(|xi| std::array::from_fn(|k| 0.5 * (1.0 + xi[k]) * size[k]))
    }

    fn energy(k: &ElementMatrix, u: &[f64; 24]) -> f64 {
        0.5 * (0..24)
            .map(|i| u[i] * (0..24).map(|j| k[i][j] * u[j]).sum::<f64>())
            .sum::<f64>()
    }

    #[test]
    fn rigid_motions_are_strain_free_and_the_matrices_symmetric() {
        let size = [4e-3, 3e-3, 1e-3];
        let e = hex8_incompatible(size, &ALU);
        let x = nodes(size);
        let scale = e.k[0][0];
        for motion in 0..6 {
            let u: [f64; 24] = std::array::from_fn(|i| {
                let (a, d) = (i / 3, i % 3);
                if motion < 3 {
                    f64::from(u8::from(d == motion))
                } else {
                    // Rotation about axis (motion - 3): u = e_k x x_a.
                    let k = motion - 3;
                    let p = x[a];
                    let r = [[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]];
                    r[k][d]
                }
            });
            for row in &e.k {
                let f: f64 = (0..24).map(|j| row[j] * u[j]).sum();
                assert!(f.abs() < 1e-12 * scale, "motion {motion}: force {f}");
            }
        }
        for i in 0..24 {
            for j in 0..24 {
                assert!((e.k[i][j] - e.k[j][i]).abs() <= 1e-12 * scale);
                assert!((e.m[i][j] - e.m[j][i]).abs() <= 1e-15 * e.m[0][0]);
            }
        }
    }

    #[test]
    fn mass_matrix_carries_the_box_mass_in_each_direction() {
        let size = [4e-3, 3e-3, 1e-3];
        let e = hex8_incompatible(size, &ALU);
        let mass = ALU.rho_kg_m3 * size.iter().product::<f64>();
        for d in 0..3 {
            let total: f64 = (0..8)
                .flat_map(|a| (0..8).map(move |b| (a, b)))
                .map(|(a, b)| e.m[3 * a + d][3 * b + d])
                .sum();
            assert!((total - mass).abs() < 1e-12 * mass);
        }
    }

    #[test]
    fn pure_bending_energy_is_exact_with_one_element_through_the_thickness() {
        // Beam-like box, length a along x, thickness h along z, curvature kappa about y:
        // u_x = -kappa x z, u_z = kappa x^2 / 2 (zero transverse shear; with nu = 0 no
        // anticlastic coupling). The quadratic part of u_z is the element's xi bubble, so with the
        // bubbles condensed the energy must be the beam's E I kappa^2 a / 2 whatever the aspect
        // ratio (a plain trilinear hexahedron locks in shear here).
        let material = SolidMaterial { nu: 0.0, ..ALU };
        for size in [[4e-3, 4e-3, 1e-3], [20e-3, 2e-3, 1e-3], [1e-3, 1e-3, 1e-3]] {
            let e = hex8_incompatible(size, &material);
            let x = nodes(size);
            let kappa = 0.3;
            let u: [f64; 24] = std::array::from_fn(|i| {
                let (a, d) = (i / 3, i % 3);
                let (xa, za) = (x[a][0] - 0.5 * size[0], x[a][2] - 0.5 * size[2]);
                match d {
                    0 => -kappa * za * xa,
                    2 => 0.5 * kappa * xa * xa,
                    _ => 0.0,
                }
            });
            let i_y = size[1] * size[2].powi(3) / 12.0;
            let exact = 0.5 * material.e_pa * i_y * kappa * kappa * size[0];
            let fe = energy(&e.k, &u);
            assert!(
                (fe - exact).abs() < 1e-9 * exact,
                "{size:?}: FE {fe} exact {exact}"
            );
        }
    }

    #[test]
    fn constant_strain_energy_is_exact() {
        // Patch-test ingredient: a linear displacement field is reproduced exactly (the bubbles
        // stay at zero), so the energy is V eps^T D eps / 2.
        let size = [4e-3, 3e-3, 1.5e-3];
        let e = hex8_incompatible(size, &ALU);
        let x = nodes(size);
        let grad = [
            [1e-3, 2e-4, -3e-4],
            [5e-4, -2e-3, 1e-4],
            [-4e-4, 3e-4, 7e-4],
        ];
        let u: [f64; 24] = std::array::from_fn(|i| {
            let (a, d) = (i / 3, i % 3);
            (0..3).map(|k| grad[d][k] * x[a][k]).sum()
        });
        let eps = [
            grad[0][0],
            grad[1][1],
            grad[2][2],
            grad[0][1] + grad[1][0],
            grad[1][2] + grad[2][1],
            grad[2][0] + grad[0][2],
        ];
        let d = elasticity(&ALU);
        let volume: f64 = size.iter().product();
        let exact = 0.5
            * volume
            * (0..6)
                .map(|i| eps[i] * (0..6).map(|j| d[i][j] * eps[j]).sum::<f64>())
                .sum::<f64>();
        let fe = energy(&e.k, &u);
        assert!((fe - exact).abs() < 1e-9 * exact, "FE {fe} exact {exact}");
    }
}
