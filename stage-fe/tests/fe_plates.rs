//! Free-free plates and strips meshed with the stage's hexahedron (Wilson's incompatible modes,
//! `stage_fe::solid`) against classical references (docs/design-notes.md section 4), solved with the
//! independent reference eigen-solver of `fe_support` (the element is under test here).

mod fe_support;

use faer::Mat;
use fe_support::{rel_err, subspace_modes};
use stage_fe::Mesh;
use stage_fe::SolidMaterial;
use stage_fe::{AssemblyPattern, SystemMatrices};
use std::f64::consts::PI;

struct Solved {
    sys: SystemMatrices,
    lambdas: Vec<f64>,
    phi: Mat<f64>,
}

fn solve_block(
    size_m: [f64; 3],
    counts: [usize; 3],
    material: SolidMaterial,
    n_modes: usize,
) -> Solved {
    let mesh = Mesh::block([0.0; 3], size_m, counts, material);
    let sys = AssemblyPattern::new(&mesh).assemble(&mesh);
    let (lambdas, phi) = subspace_modes(&sys, n_modes, -1.0);
    Solved { sys, lambdas, phi }
}

/// Free square plate, side a, thickness h: the non-dimensional Omega = omega a^2 sqrt(rho h / D)
/// of the flexible modes.
/// `n` x `n` elements in plane, `layers` through the thickness.
fn square_plate(h_over_a: f64, nu: f64, n: usize, layers: usize) -> (Solved, Vec<f64>) {
    let a = 1.0;
    let h = h_over_a * a;
    let material = SolidMaterial {
        e_pa: 200e9,
        nu,
        rho_kg_m3: 7800.0,
    };
    let s = solve_block([a, a, h], [n, n, layers], material, 20);
    let d = material.e_pa * h.powi(3) / (12.0 * (1.0 - nu * nu));
    let scale = a * a * (material.rho_kg_m3 * h / d).sqrt();
    let omegas = s.lambdas[6..].iter().map(|l| l.sqrt() * scale).collect();
    (s, omegas)
}

fn assert_within(label: &str, fe: &[f64], reference: &[f64], tol: f64) {
    for (i, (f, r)) in fe.iter().zip(reference).enumerate() {
        println!(
            "{label} mode {}: FE {f:.4} reference {r:.4} ({:+.3}%)",
            i + 1,
            100.0 * (f - r) / r
        );
        assert!(
            rel_err(*f, *r) < tol,
            "{label} mode {}: FE {f} vs reference {r}",
            i + 1
        );
    }
}

#[test]
fn thin_free_square_plate_matches_kirchhoff_nu_030() {
    // docs/design-notes.md section 4: converged Kirchhoff values for nu = 0.30 (they reproduce NAFEMS FV12),
    // first 8 flexible modes within 0.5%; h/a = 1/200, 40 x 40 elements, one through the thickness.
    let (s, om) = square_plate(1.0 / 200.0, 0.30, 40, 1);
    let reference = [
        13.468, 19.596, 24.270, 34.801, 34.801, 61.093, 61.093, 63.686,
    ];
    assert_within("Kirchhoff nu=0.30", &om[..8], &reference, 0.005);
    // The square's double modes are equal to solver precision (symmetry of the structured mesh).
    assert!(
        rel_err(om[3], om[4]) < 1e-8 && rel_err(om[5], om[6]) < 1e-8,
        "{om:?}"
    );
    // Exactly 6 rigid modes: the 7th eigenvalue is far above the 6th (the zero ones come out at
    // the rounding level of the solid plate's stiff through-thickness direction, ~4e-8 of the 7th).
    assert!(
        s.lambdas[5].abs() < 1e-6 * s.lambdas[6],
        "{:?}",
        &s.lambdas[..8]
    );
    // Phi^T M Phi = I.
    let g = s.phi.transpose() * (&s.sys.m * &s.phi);
    for i in 0..g.nrows() {
        for j in 0..g.ncols() {
            let e = if i == j { 1.0 } else { 0.0 };
            assert!(
                (g[(i, j)] - e).abs() < 1e-9,
                "Phi^T M Phi [{i},{j}] = {}",
                g[(i, j)]
            );
        }
    }
}

#[test]
fn thin_free_square_plate_matches_kirchhoff_nu_033() {
    // docs/design-notes.md section 4: converged Kirchhoff values for nu = 0.33, within 0.5%.
    let (_, om) = square_plate(1.0 / 200.0, 0.33, 40, 1);
    let reference = [
        13.196, 19.258, 24.410, 34.286, 34.286, 60.948, 60.948, 62.844,
    ];
    let mut fe = om[..8].to_vec();
    fe.sort_by(f64::total_cmp);
    assert_within("Kirchhoff nu=0.33", &fe, &reference, 0.005);
}

#[test]
fn nafems_fv12_free_thin_square_plate() {
    // NAFEMS FV12 (docs/design-notes.md section 4): 10 m x 10 m x 0.05 m steel plate (E 200 GPa, nu 0.3,
    // rho 8000), free: 1.622, 2.360, 2.922, 4.190, 4.190, 7.356, 7.356, 7.668 Hz; within 0.5%.
    let steel = SolidMaterial {
        e_pa: 200e9,
        nu: 0.3,
        rho_kg_m3: 8000.0,
    };
    let s = solve_block([10.0, 10.0, 0.05], [40, 40, 1], steel, 14);
    let hz: Vec<f64> = s.lambdas[6..]
        .iter()
        .map(|l| l.sqrt() / (2.0 * PI))
        .collect();
    assert_within(
        "NAFEMS FV12",
        &hz[..8],
        &[1.622, 2.360, 2.922, 4.190, 4.190, 7.356, 7.356, 7.668],
        0.005,
    );
}

#[test]
fn thick_free_square_plate_matches_mindlin() {
    // docs/design-notes.md section 4: Mindlin values at h/a = 1/30, nu = 0.33, kappa = 5/6 (distinct
    // frequencies; the 4th and 5th are double modes); 48 x 48 x 2 elements (two through the
    // thickness, so the transverse shear is not constant across it). Within 1%: a 3-D solid is
    // not a Mindlin plate (no shear correction factor, thickness normal stress), and the two
    // differ by a few tenths of a percent at this thickness.
    let (_, om) = square_plate(1.0 / 30.0, 0.33, 48, 2);
    let mut distinct: Vec<f64> = Vec::new();
    for &o in &om {
        if distinct.last().is_none_or(|&l| rel_err(o, l) > 1e-6) {
            distinct.push(o);
        }
    }
    let reference = [
        12.993, 19.179, 24.283, 33.652, 60.145, 61.130, 66.592, 75.333,
    ];
    assert_within("Mindlin h/a=1/30", &distinct[..8], &reference, 0.01);
}

/// Free-free Euler-Bernoulli beam roots beta L (any vibration handbook, e.g. Blevins).
const BEAM_ROOTS: [f64; 4] = [4.730041, 7.853205, 10.995608, 14.137165];

/// Fraction of a mode's kinetic energy in translational DOF `dir` (0 x, 1 y, 2 z).
fn translation_fraction(s: &Solved, mode: usize, dir: usize) -> f64 {
    let v = s.phi.col(mode);
    let mut sel = Mat::zeros(v.nrows(), 1);
    for n in 0..v.nrows() / 3 {
        sel[(3 * n + dir, 0)] = v[3 * n + dir];
    }
    let m_sel = &s.sys.m * &sel;
    (sel.col(0).transpose() * m_sel.col(0)) / (v.transpose() * (&s.sys.m * v))
}

#[test]
fn free_free_strip_out_of_plane_bending_matches_beam() {
    // A plate strip 1 m x 20 mm x 1 mm with nu = 0 (no anticlastic effect: the plate strip is a
    // beam, EI = E b h^3 / 12): omega = (beta L)^2 sqrt(EI / (rho A L^4)), within 0.5%.
    let (l, b, h): (f64, f64, f64) = (1.0, 0.02, 1e-3);
    let alu = SolidMaterial {
        e_pa: 68.9e9,
        nu: 0.0,
        rho_kg_m3: 2700.0,
    };
    let s = solve_block([l, b, h], [100, 2, 1], alu, 10);
    let beam = (alu.e_pa * b * h.powi(3) / 12.0 / (alu.rho_kg_m3 * b * h * l.powi(4))).sqrt();
    let fe: Vec<f64> = (6..10).map(|i| s.lambdas[i].sqrt()).collect();
    let reference: Vec<f64> = BEAM_ROOTS.iter().map(|r| r * r * beam).collect();
    assert_within("strip out-of-plane", &fe, &reference, 0.005);
    for i in 6..10 {
        assert!(
            translation_fraction(&s, i, 2) > 0.99,
            "mode {i} is not out-of-plane"
        );
    }
}

#[test]
fn free_free_strip_in_plane_bending_matches_beam() {
    // A rib-like wall in the xz plane, 1 m long, 5 mm tall, 2.5 mm thick, bending in its own
    // plane: Euler-Bernoulli with I = t H^3 / 12 (H/L = 1/200: shear deformation < 0.1% on the
    // 4th mode); 5 mm x 1.25 mm elements, one through the wall; within 0.5%.
    let (l, hh, t): (f64, f64, f64) = (1.0, 5e-3, 2.5e-3);
    let alu = SolidMaterial {
        e_pa: 68.9e9,
        nu: 0.33,
        rho_kg_m3: 2700.0,
    };
    let s = solve_block([l, t, hh], [200, 1, 4], alu, 30);
    let beam = (alu.e_pa * t * hh.powi(3) / 12.0 / (alu.rho_kg_m3 * t * hh * l.powi(4))).sqrt();
    let in_plane: Vec<f64> = (6..s.lambdas.len())
        .filter(|&i| translation_fraction(&s, i, 2) + translation_fraction(&s, i, 0) > 0.99)
        .map(|i| s.lambdas[i].sqrt())
        .collect();
    let reference: Vec<f64> = BEAM_ROOTS.iter().map(|r| r * r * beam).collect();
    assert!(
        in_plane.len() >= 4,
        "found only {} in-plane modes",
        in_plane.len()
    );
    assert_within("strip in-plane", &in_plane[..4], &reference, 0.005);
}
