//! Mode shapes at points: the modal input and output matrices of actuator and sensor points.
//! A trait on the FE crate's [`SurfaceModes`], since B and C are the reduced model's.

use design_point::Point;
use stage_fe::{SurfaceMode, SurfaceModes};

/// The vertical displacement of mode shapes at surface points.
pub trait ShapeMatrix {
    /// The matrix `[mode][point]` of vertical displacements of `modes` at `points`: the modal
    /// input matrix B (modes x actuators) for actuator points, or C^T for sensor points.
    /// Fails with the offending point when a point lies outside the plate.
    fn shape_matrix(
        &self,
        modes: &[&SurfaceMode],
        points: &[Point],
    ) -> Result<Vec<Vec<f64>>, String>;
}

impl ShapeMatrix for SurfaceModes {
    fn shape_matrix(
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
