//! Synthetic modal data for the tests of this crate and of the crates downstream of it (the
//! pictures and commands of `optimizer`): small, closed-form, and independent of the FE model.
//! Not part of the API.

use crate::reduced::{ReducedModel, ReducedSettings};
use design_point::Point;
use stage_fe::{SurfaceMode, SurfaceModes};

pub use crate::placement::synthetic::plate_modes;

/// Free-free beam function on [-L/2, L/2] for beta L = 4.730041 (docs/design-notes.md section 4), with
/// the rigid functions 1 and x for the first two indices.
fn beam_function(index: usize, x: f64, length: f64) -> f64 {
    let xi = x / length + 0.5; // 0..1
    match index {
        0 => 1.0,
        1 => 2.0 * x / length,
        _ => {
            let bl: f64 = [4.730041, 7.853205][index - 2];
            let sigma = (bl.cosh() - bl.cos()) / (bl.sinh() - bl.sin());
            let t = bl * xi;
            t.cosh() + t.cos() - sigma * (t.sinh() + t.sin())
        }
    }
}

/// A synthetic 0.3 m square plate of mass 1 kg: the 3 rigid modes (uniform density) and
/// products of free-free beam functions as flexible shapes on a 31 x 31 grid.
pub fn synthetic_surface() -> SurfaceModes {
    let length = 0.3;
    let n = 31;
    let lines: Vec<f64> = (0..n)
        .map(|i| -0.5 * length + length * i as f64 / (n - 1) as f64)
        .collect();
    let mass_kg = 1.0;
    let inertia = mass_kg * length * length / 12.0;
    let field = |f: &dyn Fn(f64, f64) -> f64| -> Vec<f64> {
        lines
            .iter()
            .flat_map(|&y| lines.iter().map(move |&x| (x, y)))
            .map(|(x, y)| f(x, y))
            .collect()
    };
    let mode = |label: &str, omega: f64, w: Vec<f64>| SurfaceMode {
        label: label.into(),
        omega_rad_s: omega,
        w,
        symmetry: None,
    };
    let rigid = vec![
        mode("z", 0.0, field(&|_, _| 1.0 / mass_kg.sqrt())),
        mode("theta_x", 0.0, field(&|_, y| y / inertia.sqrt())),
        mode("theta_y", 0.0, field(&|x, _| -x / inertia.sqrt())),
    ];
    // (index_x, index_y, frequency Hz): twist, two bending-like shapes, higher products.
    let shapes = [
        (1, 1, 40.0),
        (2, 0, 500.0),
        (0, 2, 510.0),
        (2, 1, 700.0),
        (3, 0, 900.0),
    ];
    let flexible = shapes
        .iter()
        .enumerate()
        .map(|(k, &(ix, iy, f_hz))| {
            let w = field(&|x, y| beam_function(ix, x, length) * beam_function(iy, y, length));
            mode(
                &format!("flex{}", k + 1),
                2.0 * std::f64::consts::PI * f_hz,
                w,
            )
        })
        .collect();
    SurfaceModes {
        x_m: lines.clone(),
        y_m: lines,
        rigid,
        flexible,
        mass_kg,
        com_m: [0.0; 3],
        ixx_kg_m2: inertia,
        iyy_kg_m2: inertia,
    }
}

pub fn corner_points(a_m: f64, b_m: f64) -> Vec<Point> {
    [(a_m, b_m), (-a_m, b_m), (-a_m, -b_m), (a_m, -b_m)]
        .iter()
        .map(|&(x_m, y_m)| Point { x_m, y_m })
        .collect()
}

/// Four sensors, non-collocated and not symmetric on purpose: symmetric points would confine
/// each uncontrolled mode to the channel of its own symmetry class.
pub fn skewed_sensors() -> Vec<Point> {
    [(0.12, 0.11), (-0.10, 0.12), (-0.11, -0.13), (0.13, -0.09)]
        .iter()
        .map(|&(x_m, y_m)| Point { x_m, y_m })
        .collect()
}

/// The over-actuated, over-sensed layout of the case-2 baseline on the synthetic surface: four
/// actuators at the corners, the four skewed sensors, three rigid channels.
pub fn over_actuated_model() -> ReducedModel {
    ReducedModel::from_surface_modes(
        &synthetic_surface(),
        &corner_points(0.12, 0.12),
        &skewed_sensors(),
        &ReducedSettings::default()
            .with_n_flexible(5)
            .with_n_controlled_flexible(0),
    )
    .unwrap()
}

pub fn synthetic_model() -> ReducedModel {
    let surface = synthetic_surface();
    let settings = ReducedSettings::default().with_n_flexible(5);
    ReducedModel::from_surface_modes(
        &surface,
        &corner_points(0.12, 0.11),
        &skewed_sensors(),
        &settings,
    )
    .unwrap()
}
