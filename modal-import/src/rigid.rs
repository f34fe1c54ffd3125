//! The three out-of-plane rigid-body modes of the reduced model (z translation, rotations theta_x,
//! theta_y about axes through the centre of mass, mass-normalized), from the file's rigid-body modes
//! or from given mass properties.
//!
//! From the file: its six rigid modes Phi_r (mass-normalized, Phi_r^T M Phi_r = I) span the rigid
//! motions, so every rigid motion r is Phi_r a with r^T M r = |a|^2. A least-squares fit of the unit
//! translations and of the rotations about the coordinate axes gives the mass (|a_z|^2), the first
//! moments (a_z . a_rot), hence the centre of mass, and the moments of inertia, without the mass
//! matrix. The fit's residual says whether those modes really are rigid motions; the mass it gives
//! is the check of the file's mass normalization (a file that is not unit-modal-mass normalized
//! gives a wrong mass, which the import reports).

use crate::error::{ImportError, Result};
use nalgebra::{DMatrix, DVector};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Rigid-body mass properties (SI; centre of mass in file coordinates, metres).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MassProperties {
    pub mass_kg: f64,
    pub com_m: [f64; 3],
    /// About the x axis through the centre of mass (integral of rho (y'^2 + z'^2)).
    pub ixx_kg_m2: f64,
    /// About the y axis through the centre of mass.
    pub iyy_kg_m2: f64,
}

/// What the fit of the file's rigid modes found, with its quality.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RigidFit {
    pub properties: MassProperties,
    /// Largest relative residual of the fitted rigid motions (0 for exact rigid modes).
    pub residual: f64,
    /// Nodes the fit used.
    pub nodes: usize,
}

/// Fits unit rigid motions with the file's rigid modes.
///
/// `coords_m[n]` are node coordinates in metres (file frame), `modes[k][n]` the displacement of
/// rigid mode k at node n in SI mass-normalized units (1/sqrt(kg)); nodes without values in any
/// mode are skipped.
pub fn fit_rigid_modes(
    path: &Path,
    coords_m: &[[f64; 3]],
    modes: &[Vec<Option<[f64; 3]>>],
) -> Result<RigidFit> {
    let missing = |what: String| ImportError::Missing {
        path: path.to_path_buf(),
        what,
    };
    if modes.len() != 6 {
        return Err(missing(format!(
            "{} rigid-body modes (below the rigid limit) in the file, 6 are needed to derive the mass properties; or give them in the modal-model TOML's [mass] table",
            modes.len()
        )));
    }
    let used: Vec<usize> = (0..coords_m.len())
        .filter(|&n| modes.iter().all(|m| m[n].is_some()))
        .collect();
    if used.len() < 3 {
        return Err(missing(
            "the rigid-body modes have displacements at fewer than 3 nodes".into(),
        ));
    }
    // Scale the rotations by a length so the least-squares problem is balanced.
    let a = DMatrix::from_fn(3 * used.len(), 6, |row, k| {
        modes[k][used[row / 3]].expect("filtered")[row % 3]
    });
    let target = |f: &dyn Fn([f64; 3]) -> [f64; 3]| {
        DVector::from_iterator(3 * used.len(), used.iter().flat_map(|&n| f(coords_m[n])))
    };
    // Unit translations and unit rotations about the x and y axes through the file's origin.
    let tx = target(&|_| [1.0, 0.0, 0.0]);
    let tz = target(&|_| [0.0, 0.0, 1.0]);
    let rx = target(&|p| [0.0, -p[2], p[1]]);
    let ry = target(&|p| [p[2], 0.0, -p[0]]);
    let svd = a.clone().svd(true, true);
    let mut residual: f64 = 0.0;
    let mut solve = |r: &DVector<f64>| -> Result<DVector<f64>> {
        let c = svd
            .solve(r, 1e-12 * svd.singular_values.max())
            .map_err(|e| missing(format!("rigid-mode fit failed: {e}")))?;
        let res = (&a * &c - r).norm() / r.norm().max(f64::MIN_POSITIVE);
        residual = residual.max(res);
        Ok(c)
    };
    let (ax, az, arx, ary) = (solve(&tx)?, solve(&tz)?, solve(&rx)?, solve(&ry)?);
    let mass = az.norm_squared();
    // t_z^T M r_x = int rho y; t_z^T M r_y = -int rho x; t_x^T M r_y = int rho z.
    let com = [
        -az.dot(&ary) / mass,
        az.dot(&arx) / mass,
        ax.dot(&ary) / mass,
    ];
    let ixx = arx.norm_squared() - mass * (com[1] * com[1] + com[2] * com[2]);
    let iyy = ary.norm_squared() - mass * (com[0] * com[0] + com[2] * com[2]);
    if residual > 1e-3 {
        return Err(ImportError::Format {
            path: path.to_path_buf(),
            what: format!(
                "the 6 lowest modes are not rigid-body motions (fit residual {residual:.2e}): is the model free-free, and rigid_limit_hz right?"
            ),
        });
    }
    Ok(RigidFit {
        properties: MassProperties {
            mass_kg: mass,
            com_m: com,
            ixx_kg_m2: ixx,
            iyy_kg_m2: iyy,
        },
        residual,
        nodes: used.len(),
    })
}

impl MassProperties {
    /// Range checks; the message names the key.
    pub fn validate(&self, path: &Path) -> Result<()> {
        let bad = |key: &str, v: f64| ImportError::Spec {
            path: path.to_path_buf(),
            what: format!("mass.{key} = {v} must be a positive finite number"),
        };
        for (key, v) in [
            ("mass_kg", self.mass_kg),
            ("ixx_kg_m2", self.ixx_kg_m2),
            ("iyy_kg_m2", self.iyy_kg_m2),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(key, v));
            }
        }
        if let Some(v) = self.com_m.iter().find(|v| !v.is_finite()) {
            return Err(ImportError::NotFinite {
                path: path.to_path_buf(),
                what: format!("mass.com ({v})"),
            });
        }
        Ok(())
    }

    /// Vertical displacement of the three mass-normalized out-of-plane rigid modes (z, theta_x,
    /// theta_y) at in-plane point (x, y) (metres, the same frame as `com_m`): w_z = 1/sqrt(m),
    /// w_theta_x = (y - y_c)/sqrt(I_xx), w_theta_y = -(x - x_c)/sqrt(I_yy) (rotation about +y lowers
    /// +x), the convention of the stage FE.
    pub fn rigid_w(&self, x: f64, y: f64) -> [f64; 3] {
        [
            1.0 / self.mass_kg.sqrt(),
            (y - self.com_m[1]) / self.ixx_kg_m2.sqrt(),
            -(x - self.com_m[0]) / self.iyy_kg_m2.sqrt(),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Point masses on a box: the M-orthonormal rigid modes, rotated by an arbitrary orthogonal
    /// matrix (as an eigen-solver returns them), give back mass, centre and inertia.
    #[test]
    fn fit_recovers_point_mass_properties() {
        let pts: Vec<([f64; 3], f64)> = (0..12)
            .map(|k| {
                let k = k as f64;
                (
                    [
                        0.1 * (k * 0.7).sin() + 0.02,
                        0.05 * (k * 1.3).cos(),
                        0.01 * k - 0.03,
                    ],
                    0.1 + 0.01 * k,
                )
            })
            .collect();
        let n = pts.len();
        // Rigid basis R (3n x 6), mass matrix diagonal.
        let r = DMatrix::from_fn(3 * n, 6, |row, k| {
            let p = pts[row / 3].0;
            let d = row % 3;
            match k {
                0..=2 => f64::from(d == k),
                3 => [0.0, -p[2], p[1]][d],
                4 => [p[2], 0.0, -p[0]][d],
                _ => [-p[1], p[0], 0.0][d],
            }
        });
        let m = DMatrix::from_fn(3 * n, 3 * n, |i, j| if i == j { pts[i / 3].1 } else { 0.0 });
        // M-orthonormalize: R (R^T M R)^{-1/2}, then mix by an orthogonal matrix.
        let g = r.transpose() * &m * &r;
        let eig = g.symmetric_eigen();
        let inv_sqrt = &eig.eigenvectors
            * DMatrix::from_diagonal(&eig.eigenvalues.map(|l| 1.0 / l.sqrt()))
            * eig.eigenvectors.transpose();
        let q = DMatrix::from_fn(6, 6, |i, j| ((i * 7 + j * 3) as f64).sin())
            .qr()
            .q();
        let phi = &r * inv_sqrt * q;
        let check = phi.transpose() * &m * &phi;
        assert!((check - DMatrix::identity(6, 6)).norm() < 1e-10);
        let modes: Vec<Vec<Option<[f64; 3]>>> = (0..6)
            .map(|k| {
                (0..n)
                    .map(|i| Some([phi[(3 * i, k)], phi[(3 * i + 1, k)], phi[(3 * i + 2, k)]]))
                    .collect()
            })
            .collect();
        let coords: Vec<[f64; 3]> = pts.iter().map(|p| p.0).collect();
        let fit = fit_rigid_modes(Path::new("t"), &coords, &modes).unwrap();
        let mass: f64 = pts.iter().map(|p| p.1).sum();
        let com: Vec<f64> = (0..3)
            .map(|d| pts.iter().map(|p| p.1 * p.0[d]).sum::<f64>() / mass)
            .collect();
        let ixx: f64 = pts
            .iter()
            .map(|(p, w)| w * ((p[1] - com[1]).powi(2) + (p[2] - com[2]).powi(2)))
            .sum();
        let iyy: f64 = pts
            .iter()
            .map(|(p, w)| w * ((p[0] - com[0]).powi(2) + (p[2] - com[2]).powi(2)))
            .sum();
        let f = fit.properties;
        assert!((f.mass_kg - mass).abs() < 1e-12 * mass);
        for (d, c) in com.iter().enumerate() {
            assert!((f.com_m[d] - c).abs() < 1e-12, "{d}");
        }
        assert!((f.ixx_kg_m2 - ixx).abs() < 1e-10 * ixx);
        assert!((f.iyy_kg_m2 - iyy).abs() < 1e-10 * iyy);
        assert!(fit.residual < 1e-10);
        // A flexible-looking "rigid" mode is refused.
        let mut bent = modes.clone();
        bent[2][0] = Some([0.0, 0.0, 5.0]);
        let e = fit_rigid_modes(Path::new("t"), &coords, &bent)
            .unwrap_err()
            .to_string();
        assert!(e.contains("not rigid-body motions"), "{e}");
        let e = fit_rigid_modes(Path::new("t"), &coords, &modes[..5])
            .unwrap_err()
            .to_string();
        assert!(e.contains("5 rigid-body modes"), "{e}");
    }
}
