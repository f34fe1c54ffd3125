//! The MITC4 shell element (Dvorkin-Bathe assumed transverse shear) with an enhanced membrane, drilling stiffness and consistent mass.
//!
//! A flat 4-node quadrilateral in arbitrary orientation, 6 DOF per node (u, v, w, theta_x, theta_y,
//! theta_z in global axes, rotations as rotation-vector components):
//! - bending: Reissner-Mindlin plate, curvatures from the bilinear rotations, 2x2 Gauss;
//! - transverse shear: MITC4 (Dvorkin & Bathe 1984; Bathe, *Finite Element Procedures*, sec. 5.4):
//!   covariant shear strains tied at the four edge midpoints, which removes shear locking;
//! - membrane: bilinear plus Taylor-Beresford-Wilson incompatible modes (QM6) condensed per element,
//!   exact in in-plane bending of a rectangle (the ribs bend in their plane);
//! - drilling: a small Hughes-Brezzi penalty gamma G t on (theta_normal - in-plane rotation of the
//!   membrane field), 2x2 Gauss; relative, so rigid rotations remain strain-free;
//! - consistent mass: translations rho t, bending rotations rho t^3 / 12; no drilling inertia, so the
//!   element's rigid-body inertia equals the solid's exactly.

/// 24 x 24 element matrix; DOF `6 * node + d`, d = u, v, w, theta_x, theta_y, theta_z.
pub type ElementMatrix = [[f64; 24]; 24];

/// Drilling penalty relative to G t (per unit area).
pub const DRILLING_PENALTY: f64 = 1e-3;

/// Transverse shear correction factor of a homogeneous plate.
pub const SHEAR_CORRECTION: f64 = 5.0 / 6.0;

/// Material and thickness of one element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ShellSection {
    pub thickness_m: f64,
    pub e_pa: f64,
    pub nu: f64,
    pub rho_kg_m3: f64,
}

/// Stiffness and mass of one element in global axes.
pub struct ShellMatrices {
    pub k: ElementMatrix,
    pub m: ElementMatrix,
}

const GAUSS: f64 = 0.577_350_269_189_625_8;
const NODE_XI: [[f64; 2]; 4] = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];
const GAUSS_POINTS: [[f64; 2]; 4] = [
    [-GAUSS, -GAUSS],
    [GAUSS, -GAUSS],
    [GAUSS, GAUSS],
    [-GAUSS, GAUSS],
];

/// Stiffness and consistent mass of a flat MITC4 element with nodes `x` (counter-clockwise seen
/// from the element normal), in global axes.
pub fn mitc4(x: &[[f64; 3]; 4], section: &ShellSection) -> ShellMatrices {
    let frame = LocalFrame::new(x);
    let k_local = local_stiffness(&frame.xy, section);
    let m_local = local_mass(&frame.xy, section);
    ShellMatrices {
        k: frame.to_global(&k_local),
        m: frame.to_global(&m_local),
    }
}

/// The element's orthonormal frame (e1 along the xi direction, e3 the normal) and local node
/// coordinates in the element plane.
struct LocalFrame {
    rows: [[f64; 3]; 3],
    xy: [[f64; 2]; 4],
}

impl LocalFrame {
    fn new(x: &[[f64; 3]; 4]) -> Self {
        let g1: [f64; 3] = std::array::from_fn(|i| 0.5 * (x[1][i] + x[2][i] - x[0][i] - x[3][i]));
        let g2: [f64; 3] = std::array::from_fn(|i| 0.5 * (x[2][i] + x[3][i] - x[0][i] - x[1][i]));
        let e3 = normalize(cross(g1, g2));
        let g1n = dot(g1, e3);
        let e1 = normalize(std::array::from_fn(|i| g1[i] - g1n * e3[i]));
        let e2 = cross(e3, e1);
        let c: [f64; 3] = std::array::from_fn(|i| 0.25 * (x[0][i] + x[1][i] + x[2][i] + x[3][i]));
        let xy = std::array::from_fn(|a| {
            let d: [f64; 3] = std::array::from_fn(|i| x[a][i] - c[i]);
            [dot(d, e1), dot(d, e2)]
        });
        LocalFrame {
            rows: [e1, e2, e3],
            xy,
        }
    }

    /// T^T A T with T = blockdiag(R) (local = R global) over the 8 translation/rotation triples.
    fn to_global(&self, a: &ElementMatrix) -> ElementMatrix {
        let r = &self.rows;
        let mut tmp = [[0.0; 24]; 24];
        // tmp = A T: column block jb of T is R.
        for i in 0..24 {
            for jb in 0..8 {
                for j in 0..3 {
                    tmp[i][3 * jb + j] = (0..3).map(|k| a[i][3 * jb + k] * r[k][j]).sum();
                }
            }
        }
        let mut out = [[0.0; 24]; 24];
        for ib in 0..8 {
            for i in 0..3 {
                for j in 0..24 {
                    out[3 * ib + i][j] = (0..3).map(|k| r[k][i] * tmp[3 * ib + k][j]).sum();
                }
            }
        }
        out
    }
}

/// Shape functions and derivatives at (xi, eta) for local node coordinates `xy`.
struct ShapeAt {
    n: [f64; 4],
    dxi: [f64; 4],
    deta: [f64; 4],
    /// Jacobian rows: d(x, y)/d xi, d(x, y)/d eta.
    jac: [[f64; 2]; 2],
    det: f64,
    /// Cartesian derivatives dN/dx, dN/dy.
    dx: [f64; 4],
    dy: [f64; 4],
}

impl ShapeAt {
    fn new(xy: &[[f64; 2]; 4], xi: f64, eta: f64) -> Self {
        let n = std::array::from_fn(|a| {
            0.25 * (1.0 + NODE_XI[a][0] * xi) * (1.0 + NODE_XI[a][1] * eta)
        });
        let dxi: [f64; 4] =
            std::array::from_fn(|a| 0.25 * NODE_XI[a][0] * (1.0 + NODE_XI[a][1] * eta));
        let deta: [f64; 4] =
            std::array::from_fn(|a| 0.25 * NODE_XI[a][1] * (1.0 + NODE_XI[a][0] * xi));
        let jac = [
            [
                (0..4).map(|a| dxi[a] * xy[a][0]).sum(),
                (0..4).map(|a| dxi[a] * xy[a][1]).sum(),
            ],
            [
                (0..4).map(|a| deta[a] * xy[a][0]).sum(),
                (0..4).map(|a| deta[a] * xy[a][1]).sum(),
            ],
        ];
        let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
        let inv = inverse2(jac, det);
        let dx = std::array::from_fn(|a| inv[0][0] * dxi[a] + inv[0][1] * deta[a]);
        let dy = std::array::from_fn(|a| inv[1][0] * dxi[a] + inv[1][1] * deta[a]);
        ShapeAt {
            n,
            dxi,
            deta,
            jac,
            det,
            dx,
            dy,
        }
    }
}

fn inverse2(m: [[f64; 2]; 2], det: f64) -> [[f64; 2]; 2] {
    [
        [m[1][1] / det, -m[0][1] / det],
        [-m[1][0] / det, m[0][0] / det],
    ]
}

/// Plane-stress elasticity matrix times `scale` (E t for membrane, E t^3 / 12 for bending).
fn plane_stress(section: &ShellSection, scale: f64) -> [[f64; 3]; 3] {
    let nu = section.nu;
    let c = scale / (1.0 - nu * nu);
    [
        [c, c * nu, 0.0],
        [c * nu, c, 0.0],
        [0.0, 0.0, c * 0.5 * (1.0 - nu)],
    ]
}

fn local_stiffness(xy: &[[f64; 2]; 4], section: &ShellSection) -> ElementMatrix {
    let mut k = [[0.0; 24]; 24];
    add_membrane(&mut k, xy, section);
    add_drilling(&mut k, xy, section);
    add_bending(&mut k, xy, section);
    add_mitc_shear(&mut k, xy, section);
    k
}

/// k += w * b^T D b for strain rows `b` (each a 24-vector) and material matrix `d`.
fn add_btdb<const R: usize>(k: &mut ElementMatrix, b: &[[f64; 24]; R], d: &[[f64; R]; R], w: f64) {
    let mut db = [[0.0; 24]; R];
    for i in 0..R {
        for j in 0..R {
            if d[i][j] != 0.0 {
                for c in 0..24 {
                    db[i][c] += d[i][j] * b[j][c];
                }
            }
        }
    }
    for i in 0..R {
        for r in 0..24 {
            let bir = b[i][r];
            if bir == 0.0 {
                continue;
            }
            for c in 0..24 {
                k[r][c] += w * bir * db[i][c];
            }
        }
    }
}

/// Bilinear membrane plus QM6 incompatible modes, condensed.
fn add_membrane(k: &mut ElementMatrix, xy: &[[f64; 2]; 4], section: &ShellSection) {
    let d = plane_stress(section, section.e_pa * section.thickness_m);
    let centre = ShapeAt::new(xy, 0.0, 0.0);
    let inv0 = inverse2(centre.jac, centre.det);
    // Compatible (u_a, v_a: 8) and incompatible (4) strain-displacement parts.
    let mut kcc = [[0.0; 8]; 8];
    let mut kci = [[0.0; 4]; 8];
    let mut kii = [[0.0; 4]; 4];
    for &[xi, eta] in &GAUSS_POINTS {
        let s = ShapeAt::new(xy, xi, eta);
        let mut bc = [[0.0; 8]; 3];
        for a in 0..4 {
            bc[0][2 * a] = s.dx[a];
            bc[1][2 * a + 1] = s.dy[a];
            bc[2][2 * a] = s.dy[a];
            bc[2][2 * a + 1] = s.dx[a];
        }
        // P1 = 1 - xi^2, P2 = 1 - eta^2, derivatives through the centre Jacobian scaled by
        // det J0 / det J (Taylor's correction: the incompatible strains integrate to zero, so the
        // element passes the patch test when distorted).
        let scale = centre.det / s.det;
        let p = [[-2.0 * xi, 0.0], [0.0, -2.0 * eta]];
        let pd: [[f64; 2]; 2] = std::array::from_fn(|m| {
            [
                scale * (inv0[0][0] * p[m][0] + inv0[0][1] * p[m][1]),
                scale * (inv0[1][0] * p[m][0] + inv0[1][1] * p[m][1]),
            ]
        });
        let mut bi = [[0.0; 4]; 3];
        for m in 0..2 {
            bi[0][m] = pd[m][0];
            bi[2][m] = pd[m][1];
            bi[1][2 + m] = pd[m][1];
            bi[2][2 + m] = pd[m][0];
        }
        let w = s.det;
        let dbc = mat3x(&d, &bc);
        let dbi = mat3x(&d, &bi);
        for r in 0..8 {
            for c in 0..8 {
                kcc[r][c] += w * (0..3).map(|i| bc[i][r] * dbc[i][c]).sum::<f64>();
            }
            for c in 0..4 {
                kci[r][c] += w * (0..3).map(|i| bc[i][r] * dbi[i][c]).sum::<f64>();
            }
        }
        for r in 0..4 {
            for c in 0..4 {
                kii[r][c] += w * (0..3).map(|i| bi[i][r] * dbi[i][c]).sum::<f64>();
            }
        }
    }
    // Static condensation: K = Kcc - Kci Kii^-1 Kic.
    let x = solve_spd4(kii, &kci);
    for r in 0..8 {
        for c in 0..8 {
            let kc = kcc[r][c] - (0..4).map(|i| kci[r][i] * x[c][i]).sum::<f64>();
            k[6 * (r / 2) + r % 2][6 * (c / 2) + c % 2] += kc;
        }
    }
}

fn mat3x<const C: usize>(d: &[[f64; 3]; 3], b: &[[f64; C]; 3]) -> [[f64; C]; 3] {
    std::array::from_fn(|i| std::array::from_fn(|c| (0..3).map(|j| d[i][j] * b[j][c]).sum()))
}

/// Solves Kii x_r = Kci[r] for each of the 8 rows r (Kii symmetric positive definite, 4 x 4).
#[allow(clippy::needless_range_loop)] // index loops mirror the textbook Cholesky
fn solve_spd4(mut a: [[f64; 4]; 4], rhs: &[[f64; 4]; 8]) -> [[f64; 4]; 8] {
    // Cholesky a = L L^T in place (lower triangle).
    for j in 0..4 {
        let mut s = a[j][j];
        for k in 0..j {
            s -= a[j][k] * a[j][k];
        }
        a[j][j] = s.sqrt();
        for i in j + 1..4 {
            let mut s = a[i][j];
            for k in 0..j {
                s -= a[i][k] * a[j][k];
            }
            a[i][j] = s / a[j][j];
        }
    }
    rhs.map(|b| {
        let mut y = b;
        for i in 0..4 {
            for k in 0..i {
                y[i] -= a[i][k] * y[k];
            }
            y[i] /= a[i][i];
        }
        for i in (0..4).rev() {
            for k in i + 1..4 {
                y[i] -= a[k][i] * y[k];
            }
            y[i] /= a[i][i];
        }
        y
    })
}

/// Hughes-Brezzi drilling penalty on theta_z - (dv/dx - du/dy) / 2, 2x2 Gauss (four constraints
/// per element, so no spurious zero-energy drilling patterns).
fn add_drilling(k: &mut ElementMatrix, xy: &[[f64; 2]; 4], section: &ShellSection) {
    let g = section.e_pa / (2.0 * (1.0 + section.nu));
    let penalty = DRILLING_PENALTY * g * section.thickness_m;
    for &[xi, eta] in &GAUSS_POINTS {
        let s = ShapeAt::new(xy, xi, eta);
        let mut b = [[0.0; 24]; 1];
        for a in 0..4 {
            b[0][6 * a + 5] = s.n[a];
            b[0][6 * a] = 0.5 * s.dy[a];
            b[0][6 * a + 1] = -0.5 * s.dx[a];
        }
        add_btdb(k, &b, &[[penalty]], s.det);
    }
}

/// Bending: beta_x = theta_y, beta_y = -theta_x; curvatures of the bilinear rotation field.
fn add_bending(k: &mut ElementMatrix, xy: &[[f64; 2]; 4], section: &ShellSection) {
    let d = plane_stress(section, section.e_pa * section.thickness_m.powi(3) / 12.0);
    for &[xi, eta] in &GAUSS_POINTS {
        let s = ShapeAt::new(xy, xi, eta);
        let mut b = [[0.0; 24]; 3];
        for a in 0..4 {
            b[0][6 * a + 4] = s.dx[a];
            b[1][6 * a + 3] = -s.dy[a];
            b[2][6 * a + 4] = s.dy[a];
            b[2][6 * a + 3] = -s.dx[a];
        }
        add_btdb(k, &b, &d, s.det);
    }
}

/// Covariant transverse shear strain g_dir . (grad w + beta) at (xi, eta) along the natural
/// direction `dir` (0: xi, 1: eta), as a row over the 24 element DOFs.
fn covariant_shear_row(xy: &[[f64; 2]; 4], xi: f64, eta: f64, dir: usize) -> [f64; 24] {
    let s = ShapeAt::new(xy, xi, eta);
    let (dn, g) = if dir == 0 {
        (&s.dxi, s.jac[0])
    } else {
        (&s.deta, s.jac[1])
    };
    let mut row = [0.0; 24];
    for a in 0..4 {
        row[6 * a + 2] = dn[a];
        row[6 * a + 4] = s.n[a] * g[0];
        row[6 * a + 3] = -s.n[a] * g[1];
    }
    row
}

/// MITC4 transverse shear: gamma_xi tied at (0, -1), (0, 1); gamma_eta at (-1, 0), (1, 0).
fn add_mitc_shear(k: &mut ElementMatrix, xy: &[[f64; 2]; 4], section: &ShellSection) {
    let g = section.e_pa / (2.0 * (1.0 + section.nu));
    let ds = SHEAR_CORRECTION * g * section.thickness_m;
    let xi_b = covariant_shear_row(xy, 0.0, -1.0, 0);
    let xi_t = covariant_shear_row(xy, 0.0, 1.0, 0);
    let eta_l = covariant_shear_row(xy, -1.0, 0.0, 1);
    let eta_r = covariant_shear_row(xy, 1.0, 0.0, 1);
    for &[xi, eta] in &GAUSS_POINTS {
        let s = ShapeAt::new(xy, xi, eta);
        let inv = inverse2(s.jac, s.det);
        let mut gxi = [0.0; 24];
        let mut geta = [0.0; 24];
        for c in 0..24 {
            gxi[c] = 0.5 * (1.0 - eta) * xi_b[c] + 0.5 * (1.0 + eta) * xi_t[c];
            geta[c] = 0.5 * (1.0 - xi) * eta_l[c] + 0.5 * (1.0 + xi) * eta_r[c];
        }
        // Cartesian shear strains: [gamma_x, gamma_y] = J^-1 [gamma_xi, gamma_eta].
        let mut b = [[0.0; 24]; 2];
        for c in 0..24 {
            b[0][c] = inv[0][0] * gxi[c] + inv[0][1] * geta[c];
            b[1][c] = inv[1][0] * gxi[c] + inv[1][1] * geta[c];
        }
        add_btdb(k, &b, &[[ds, 0.0], [0.0, ds]], s.det);
    }
}

/// Consistent mass (2x2 Gauss, exact for the bilinear fields of a parallelogram).
fn local_mass(xy: &[[f64; 2]; 4], section: &ShellSection) -> ElementMatrix {
    let t = section.thickness_m;
    let rho = section.rho_kg_m3;
    let inertia = [
        rho * t,
        rho * t,
        rho * t,
        rho * t.powi(3) / 12.0,
        rho * t.powi(3) / 12.0,
        0.0,
    ];
    let mut m = [[0.0; 24]; 24];
    for &[xi, eta] in &GAUSS_POINTS {
        let s = ShapeAt::new(xy, xi, eta);
        for a in 0..4 {
            for b in 0..4 {
                let nn = s.det * s.n[a] * s.n[b];
                for (d, &mass) in inertia.iter().enumerate() {
                    m[6 * a + d][6 * b + d] += nn * mass;
                }
            }
        }
    }
    m
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    let n = dot(a, a).sqrt();
    a.map(|v| v / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use faer::Mat;

    fn aluminium(t: f64) -> ShellSection {
        ShellSection {
            thickness_m: t,
            e_pa: 68.9e9,
            nu: 0.33,
            rho_kg_m3: 2700.0,
        }
    }

    /// A distorted quad, tilted out of the coordinate planes.
    fn tilted_distorted() -> [[f64; 3]; 4] {
        let xy = [[0.0, 0.0], [2.0, 0.3], [2.4, 1.7], [0.2, 1.2]];
        let (e1, e2) = ([0.6, 0.0, 0.8], [0.0, 1.0, 0.0]);
        xy.map(|[x, y]| {
            std::array::from_fn(|k| 0.01 * (x * e1[k] + y * e2[k]) + [0.1, 0.2, 0.3][k])
        })
    }

    fn eigenvalues(a: &ElementMatrix) -> Vec<f64> {
        let m = Mat::from_fn(24, 24, |i, j| a[i][j]);
        m.self_adjoint_eigenvalues(faer::Side::Lower).unwrap()
    }

    fn energy(k: &ElementMatrix, u: &[f64; 24]) -> f64 {
        (0..24)
            .map(|i| (0..24).map(|j| u[i] * k[i][j] * u[j]).sum::<f64>())
            .sum::<f64>()
    }

    /// u^T K u equals the exact energy strain^T D strain x area of a constant strain state.
    fn assert_energy_exact(
        k: &ElementMatrix,
        u: &[f64; 24],
        d: &[[f64; 3]; 3],
        strain: [f64; 3],
        x: &[[f64; 3]; 4],
    ) {
        let exact: f64 = (0..3)
            .map(|i| (0..3).map(|j| strain[i] * d[i][j] * strain[j]).sum::<f64>())
            .sum::<f64>()
            * crate::mesh::quad_area(x);
        let fe = energy(k, u);
        assert!((fe - exact).abs() < 1e-9 * exact, "fe {fe} exact {exact}");
    }

    #[test]
    fn single_element_has_exactly_six_rigid_modes() {
        // A free element's stiffness has a 6-dimensional null space (rigid motions) and no other
        // zero-energy mode (MITC4 with 2x2 Gauss is free of spurious modes; Bathe sec. 5.4).
        for t in [1e-3, 1e-2] {
            let e = mitc4(&tilted_distorted(), &aluminium(t));
            let ev = eigenvalues(&e.k);
            let max = ev[23];
            let zeros = ev.iter().filter(|&&v| v.abs() < 1e-10 * max).count();
            assert_eq!(zeros, 6, "t = {t}: eigenvalues {ev:?}");
            assert!(ev[6] > 1e-9 * max, "seventh eigenvalue {} too small", ev[6]);
        }
    }

    #[test]
    fn rigid_rotation_is_strain_free_and_mass_is_exact() {
        let x = tilted_distorted();
        let e = mitc4(&x, &aluminium(2e-3));
        let omega = [0.3, -0.7, 0.5];
        let mut u = [0.0; 24];
        for a in 0..4 {
            let w = [
                omega[1] * x[a][2] - omega[2] * x[a][1],
                omega[2] * x[a][0] - omega[0] * x[a][2],
                omega[0] * x[a][1] - omega[1] * x[a][0],
            ];
            u[6 * a..6 * a + 3].copy_from_slice(&w);
            u[6 * a + 3..6 * a + 6].copy_from_slice(&omega);
        }
        let scale = (0..24).map(|i| e.k[i][i]).fold(0.0, f64::max) * 1e-4;
        assert!(energy(&e.k, &u) < 1e-10 * scale);
        // Translational mass: rho t A (closed form area of the quad).
        let mut ux = [0.0; 24];
        for a in 0..4 {
            ux[6 * a + 2] = 1.0;
        }
        let area = crate::mesh::quad_area(&x);
        assert!((energy(&e.m, &ux) - 2700.0 * 2e-3 * area).abs() < 1e-12 * 2700.0 * area);
    }

    #[test]
    fn constant_membrane_strain_patch_energy_is_exact() {
        // Patch test (MacNeal & Harder 1985): a linear displacement field gives the exact strain
        // energy of the constant strain state on a distorted element (QM6 passes it, Q6 does not).
        let x = tilted_distorted();
        let sec = aluminium(1e-3);
        let e = mitc4(&x, &sec);
        let frame = LocalFrame::new(&x);
        let (ex, ey, gxy) = (1e-3, -4e-4, 6e-4);
        let mut u = [0.0; 24];
        for a in 0..4 {
            let [lx, ly] = frame.xy[a];
            let (ul, vl) = (ex * lx + 0.5 * gxy * ly, ey * ly + 0.5 * gxy * lx);
            for k in 0..3 {
                u[6 * a + k] = ul * frame.rows[0][k] + vl * frame.rows[1][k];
            }
        }
        let d = plane_stress(&sec, sec.e_pa * sec.thickness_m);
        assert_energy_exact(&e.k, &u, &d, [ex, ey, gxy], &x);
    }

    #[test]
    fn constant_curvature_patch_energy_is_exact() {
        // Pure bending w = -(kx x^2 + ky y^2 + kxy x y)/2 with shear-free rotations on a
        // parallelogram: the exact energy D kappa^T C kappa A (MITC4 passes the bending patch test).
        let x = [
            [0.0, 0.0, 0.0],
            [0.02, 0.0, 0.0],
            [0.026, 0.012, 0.0],
            [0.006, 0.012, 0.0],
        ];
        let sec = aluminium(1e-3);
        let e = mitc4(&x, &sec);
        let (kx, ky, kxy) = (0.7, -0.3, 0.4);
        let mut u = [0.0; 24];
        for a in 0..4 {
            let (px, py) = (x[a][0] - 0.013, x[a][1] - 0.006);
            u[6 * a + 2] = -0.5 * (kx * px * px + ky * py * py + kxy * px * py);
            let beta_x = kx * px + 0.5 * kxy * py; // = -dw/dx
            let beta_y = ky * py + 0.5 * kxy * px; // = -dw/dy
            u[6 * a + 4] = beta_x;
            u[6 * a + 3] = -beta_y;
        }
        let d = plane_stress(&sec, sec.e_pa * sec.thickness_m.powi(3) / 12.0);
        assert_energy_exact(&e.k, &u, &d, [kx, ky, kxy], &x);
    }
}
