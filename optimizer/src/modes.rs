//! Modal analysis of a stage design: spec + theta_p -> mesh -> FE matrices -> eigenpairs, and the
//! plain-data result the later stages (placement, reduced model, control) use.

use fmu_stage::design_point::Point;
use serde::{Deserialize, Serialize};

/// A mode's vertical (z) displacement sampled on the top surface of the stage.
///
/// The top surface is the tensor grid `x_m` x `y_m` of the plate mesh's node lines; `w[iy * nx + ix]`
/// is the mass-normalized mode's vertical displacement at `(x_m[ix], y_m[iy])`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfaceMode {
    /// "z", "theta_x", "theta_y" for the rigid modes; "flex1", "flex2", ... for flexible modes.
    pub label: String,
    /// Natural frequency (0 for the rigid modes).
    pub omega_rad_s: f64,
    pub w: Vec<f64>,
}

/// The top-surface view of a modal analysis: what placement and the reduced model need.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfaceModes {
    /// Grid lines of the top surface (ascending, metres, origin at the plate centre).
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    /// The three out-of-plane rigid modes, mass-normalized: z translation, rotation theta_x about
    /// the x axis and theta_y about the y axis, both through the centre of mass.
    pub rigid: Vec<SurfaceMode>,
    /// Flexible modes, ascending frequency.
    pub flexible: Vec<SurfaceMode>,
    /// Total mass of the FE model and its centre of mass.
    pub mass_kg: f64,
    pub com_m: [f64; 3],
    /// Moments of inertia about the axes x and y through the centre of mass.
    pub ixx_kg_m2: f64,
    pub iyy_kg_m2: f64,
}

impl SurfaceModes {
    pub fn nx(&self) -> usize {
        self.x_m.len()
    }

    pub fn ny(&self) -> usize {
        self.y_m.len()
    }

    /// All top-surface grid nodes as (x_m, y_m), in the order of `SurfaceMode::w`.
    pub fn grid_points(&self) -> Vec<(f64, f64)> {
        self.y_m
            .iter()
            .flat_map(|&y| self.x_m.iter().map(move |&x| (x, y)))
            .collect()
    }

    /// Vertical displacement of `mode` at an arbitrary top-surface point, by bilinear interpolation
    /// in the grid cell that contains it (the shell element's own interpolation of w on the plate).
    /// Returns `None` outside the plate.
    pub fn w_at(&self, mode: &SurfaceMode, x_m: f64, y_m: f64) -> Option<f64> {
        let (ix, tx) = locate(&self.x_m, x_m)?;
        let (iy, ty) = locate(&self.y_m, y_m)?;
        let nx = self.nx();
        let w = |i: usize, j: usize| mode.w[j * nx + i];
        let (i1, j1) = ((ix + 1).min(nx - 1), (iy + 1).min(self.ny() - 1));
        Some(
            (1.0 - tx) * (1.0 - ty) * w(ix, iy)
                + tx * (1.0 - ty) * w(i1, iy)
                + (1.0 - tx) * ty * w(ix, j1)
                + tx * ty * w(i1, j1),
        )
    }
}

impl SurfaceModes {
    /// The matrix `[mode][point]` of vertical displacements of `modes` at `points`: the modal
    /// input matrix B (modes x actuators) for actuator points, or C^T for sensor points.
    /// Fails with the offending point when a point lies outside the plate.
    pub fn shape_matrix(
        &self,
        modes: &[&SurfaceMode],
        points: &[Point],
    ) -> Result<Vec<Vec<f64>>, String> {
        modes
            .iter()
            .map(|mode| {
                points
                    .iter()
                    .map(|p| {
                        self.w_at(mode, p.x_m, p.y_m).ok_or_else(|| {
                            format!("point ({} m, {} m) lies outside the plate", p.x_m, p.y_m)
                        })
                    })
                    .collect()
            })
            .collect()
    }
}

/// Index of the grid interval containing `v` and the local coordinate in [0, 1].
fn locate(lines: &[f64], v: f64) -> Option<(usize, f64)> {
    let (first, last) = (*lines.first()?, *lines.last()?);
    let tol = 1e-9 * (last - first).abs().max(1.0);
    if !(v >= first - tol && v <= last + tol) {
        return None;
    }
    if lines.len() == 1 {
        return Some((0, 0.0));
    }
    let i = lines.partition_point(|&l| l <= v).clamp(1, lines.len() - 1) - 1;
    let t = ((v - lines[i]) / (lines[i + 1] - lines[i])).clamp(0.0, 1.0);
    Some((i, t))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_interpolation_reproduces_a_bilinear_field() {
        let x_m = vec![-1.0, 0.0, 0.5, 1.0];
        let y_m = vec![-1.0, 1.0];
        let f = |x: f64, y: f64| 1.0 + 2.0 * x - 3.0 * y + 0.5 * x * y;
        let w = y_m
            .iter()
            .flat_map(|&y| x_m.iter().map(move |&x| f(x, y)))
            .collect();
        let mode = SurfaceMode {
            label: "t".into(),
            omega_rad_s: 1.0,
            w,
        };
        let s = SurfaceModes {
            x_m,
            y_m,
            rigid: vec![],
            flexible: vec![mode.clone()],
            mass_kg: 1.0,
            com_m: [0.0; 3],
            ixx_kg_m2: 1.0,
            iyy_kg_m2: 1.0,
        };
        for (x, y) in [(0.25, 0.3), (-0.7, -0.9), (1.0, 1.0), (0.5, 0.0)] {
            assert!((s.w_at(&mode, x, y).unwrap() - f(x, y)).abs() < 1e-12);
        }
        assert!(s.w_at(&mode, 1.5, 0.0).is_none());
    }
}
