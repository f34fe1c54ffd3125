//! Synthetic plate-like modal results for the placement tests: a uniform square plate of side
//! `side_m` and mass `mass_kg` lumped on an `n x n` node grid, exact rigid modes, and flexible shapes
//! built as products X_a(x) X_b(y) of free-free beam functions (X_0 = 1, X_1 = linear, X_2, X_3 = the
//! first two elastic free-free beam modes, beta L = 4.730041, 7.853205; docs/design-notes.md section 4),
//! mass-normalized on the lumped grid. The frequencies are prescribed (case-1-like: 38 Hz, then
//! >= 500 Hz); only the shapes' symmetries matter to the tests.

use stage_fe::{SurfaceMode, SurfaceModes};

/// Free-free beam function k on xi in [0, 1]: 0 = rigid translation, 1 = rigid rotation,
/// 2, 3 = first two elastic modes.
fn beam(k: usize, xi: f64) -> f64 {
    let mut beta: f64 = match k {
        0 => return 1.0,
        1 => return 2.0 * xi - 1.0,
        2 => 4.730041,
        3 => 7.853205,
        _ => panic!("beam function {k} is not tabulated"),
    };
    // Polish the tabulated root of cosh(b) cos(b) = 1 so the shape is exactly (anti)symmetric.
    for _ in 0..3 {
        let f = beta.cosh() * beta.cos() - 1.0;
        let df = beta.sinh() * beta.cos() - beta.cosh() * beta.sin();
        beta -= f / df;
    }
    let sigma = (beta.cosh() - beta.cos()) / (beta.sinh() - beta.sin());
    let t = beta * xi;
    t.cosh() + t.cos() - sigma * (t.sinh() + t.sin())
}

/// The synthetic modal result; `asymmetry` > 0 skews the shapes (x -> x + asymmetry x^2 / side)
/// to break the plate's mirror symmetry.
pub fn plate_modes(n: usize, side_m: f64, mass_kg: f64, asymmetry: f64) -> SurfaceModes {
    let lines: Vec<f64> = (0..n)
        .map(|i| side_m * (i as f64 / (n - 1) as f64 - 0.5))
        .collect();
    let node_mass = mass_kg / (n * n) as f64;
    let grid: Vec<(f64, f64)> = lines
        .iter()
        .flat_map(|&y| lines.iter().map(move |&x| (x, y)))
        .collect();
    let xi = |v: f64| {
        let skewed = v + asymmetry * v * v / side_m;
        skewed / side_m + 0.5
    };
    let normalized = |label: &str, omega_rad_s: f64, f: &dyn Fn(f64, f64) -> f64| {
        let w: Vec<f64> = grid.iter().map(|&(x, y)| f(x, y)).collect();
        let norm = (node_mass * w.iter().map(|v| v * v).sum::<f64>()).sqrt();
        SurfaceMode {
            label: label.into(),
            omega_rad_s,
            w: w.iter().map(|v| v / norm).collect(),
            symmetry: None,
        }
    };
    let rigid = vec![
        normalized("z", 0.0, &|_, _| 1.0),
        normalized("theta_x", 0.0, &|_, y| y),
        normalized("theta_y", 0.0, &|x, _| -x),
    ];
    // (shape as sum of products, frequency in Hz): twist first, then the saddle/ring pair,
    // bending pairs (double frequencies like the square plate's double modes); each shape is even
    // or odd about both axes, as a real plate mode is.
    type Product = (f64, usize, usize);
    let shapes: [(&[Product], f64); 10] = [
        (&[(1.0, 1, 1)], 38.0),
        (&[(1.0, 2, 0), (-1.0, 0, 2)], 500.0),
        (&[(1.0, 2, 0), (1.0, 0, 2)], 560.0),
        (&[(1.0, 2, 1)], 640.0),
        (&[(1.0, 1, 2)], 640.0),
        (&[(1.0, 3, 0)], 800.0),
        (&[(1.0, 0, 3)], 800.0),
        (&[(1.0, 2, 2)], 950.0),
        (&[(1.0, 3, 1)], 1100.0),
        (&[(1.0, 1, 3)], 1100.0),
    ];
    let flexible = shapes
        .iter()
        .enumerate()
        .map(|(i, (terms, f_hz))| {
            let f = |x: f64, y: f64| {
                terms
                    .iter()
                    .map(|&(c, a, b)| c * beam(a, xi(x)) * beam(b, xi(y)))
                    .sum()
            };
            normalized(
                &format!("flex{}", i + 1),
                2.0 * std::f64::consts::PI * f_hz,
                &f,
            )
        })
        .collect();
    let ixx = grid.iter().map(|&(_, y)| node_mass * y * y).sum();
    SurfaceModes {
        x_m: lines.clone(),
        y_m: lines,
        rigid,
        flexible,
        mass_kg,
        com_m: [0.0; 3],
        ixx_kg_m2: ixx,
        iyy_kg_m2: ixx,
    }
}
