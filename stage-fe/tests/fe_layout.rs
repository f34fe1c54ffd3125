//! The general stage description (`family = "layout"`): the paper's grid written in it gives the
//! grid family's modes; symmetry is read from the instantiated solid per mirror plane, and a half
//! model gives the whole model's modes.

use stage_fe::{Layout, LayoutInstance, ModalAnalyzer, SolvedModel};
use stage_spec::{ModelChoice, Spec};

fn fixture(name: &str) -> Spec {
    Spec::load(format!(
        "{}/tests/fixtures/layout/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

fn shipped(name: &str) -> Spec {
    Spec::load(format!(
        "{}/../optimizer/specs/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

fn max_relative(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs() / x.abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_grid_written_as_a_layout_gives_the_grid_family_modes() {
    let grid = shipped("case2-proposed");
    let layout = fixture("case2-as-layout");
    let theta = grid.geometry.theta_p.to_array();
    let compiled = Layout::of_spec(&layout).unwrap();
    // Same variables, same values, so the same design vector.
    assert_eq!(
        compiled.names,
        ["h_r_mm", "s_mm", "t_b_mm", "w_e_mm", "w_i_mm"]
    );
    let values: Vec<f64> = compiled
        .names
        .iter()
        .map(|n| theta[stage_spec::THETA_NAMES.iter().position(|t| t == n).unwrap()])
        .collect();
    let a = ModalAnalyzer::new(&grid)
        .analyze_design(&theta, None)
        .unwrap();
    let b = ModalAnalyzer::new(&layout)
        .analyze_design(&values, None)
        .unwrap();
    assert_eq!(a.dofs, b.dofs);
    assert_eq!(b.model, SolvedModel::Quarter);
    assert!((a.mass_kg - b.mass_kg).abs() < 1e-12 * a.mass_kg);
    let err = max_relative(&a.flexible_hz, &b.flexible_hz);
    println!("grid vs layout: worst flexible-mode difference {err:.2e}");
    assert!(err < 1e-9, "{err}");
    // The grid analysis through the five-parameter entry point is the same model.
    let c = ModalAnalyzer::new(&grid)
        .analyze(&grid.geometry.theta_p, None)
        .unwrap();
    assert_eq!(a.flexible_hz, c.flexible_hz);
}

#[test]
fn a_stage_symmetric_about_one_plane_is_solved_as_its_half() {
    let spec = fixture("half-symmetric");
    let layout = Layout::of_spec(&spec).unwrap();
    let geometry = layout.instantiate(&layout.initial_mm).unwrap();
    assert!(geometry.is_mirror_symmetric(0));
    assert!(!geometry.is_mirror_symmetric(1));
    let half = ModalAnalyzer::new(&spec)
        .analyze_design(&layout.initial_mm, None)
        .unwrap();
    assert_eq!(half.model, SolvedModel::HalfX);
    let mut whole_spec = spec.clone();
    whole_spec.modes.model = ModelChoice::Full;
    let whole = ModalAnalyzer::new(&whole_spec)
        .analyze_design(&layout.initial_mm, None)
        .unwrap();
    assert_eq!(whole.model, SolvedModel::Full);
    assert_eq!(half.dofs, whole.dofs);
    let err = max_relative(&whole.flexible_hz, &half.flexible_hz);
    println!("half vs whole model: worst flexible-mode difference {err:.2e}");
    assert!(err < 1e-7, "{err}");
    // The FE mass is the closed-form solid's, and the boxes written out carry it too.
    assert!((half.fe_mass_kg - half.mass_kg).abs() < 1e-12 * half.mass_kg);
    let boxes: f64 = geometry
        .solid_boxes()
        .iter()
        .map(|b| {
            b.rho_kg_m3
                * (0..3)
                    .map(|k| (b.max_mm[k] - b.min_mm[k]) * 1e-3)
                    .product::<f64>()
        })
        .sum();
    assert!((boxes - half.mass_kg).abs() < 1e-12 * half.mass_kg);
    // The mode surface covers the whole plate.
    assert_eq!(half.surface.x_m.len(), whole.surface.x_m.len());
    assert_eq!(half.surface.y_m, whole.surface.y_m);
}

#[test]
fn an_asymmetric_instance_runs_the_whole_model() {
    let mut spec = fixture("half-symmetric");
    // Move one side rib: the instance loses its x = 0 symmetry as well.
    let l = spec.geometry.layout.as_mut().unwrap();
    l.ribs[1].centre_mm = stage_spec::layout::Dim::Expr("a - 7".into());
    let layout = Layout::of_spec(&spec).unwrap();
    let a = ModalAnalyzer::new(&spec)
        .analyze_design(&layout.initial_mm, None)
        .unwrap();
    assert_eq!(a.model, SolvedModel::Full);
    // A rib height that differs between mirror images breaks the symmetry too, though every
    // feature line stays where its image is.
    let mut spec = fixture("half-symmetric");
    let l = spec.geometry.layout.as_mut().unwrap();
    l.ribs[1].height_mm = stage_spec::layout::Dim::Expr("h_side + 1".into());
    let layout = Layout::of_spec(&spec).unwrap();
    let g = layout.instantiate(&layout.initial_mm).unwrap();
    assert!(!g.is_mirror_symmetric(0));
    let a = ModalAnalyzer::new(&spec)
        .analyze_design(&layout.initial_mm, None)
        .unwrap();
    assert_eq!(a.model, SolvedModel::Full);
}

#[test]
fn layout_spec_mistakes_are_named() {
    let path = format!(
        "{}/tests/fixtures/layout/half-symmetric.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(path).unwrap();
    let bad = |from: &str, to: &str| {
        assert!(text.contains(from), "{from}");
        format!(
            "{:#}",
            Spec::from_toml_str(&text.replace(from, to)).unwrap_err()
        )
    };
    let err = bad(
        "a = { value = 70.0, bounds = [30.0, 100.0] }",
        "a = { value = 70.0, bounds = [30.0, 120.0] }",
    );
    assert!(
        err.contains("off the plate") && err.contains("variables.a.bounds"),
        "{err}"
    );
    let err = bad("w = { value = 4.0,", "w = { value = 14.0,");
    assert!(err.contains("w = 14") && err.contains("bounds"), "{err}");
    let err = bad("h_side = { value = 12.0,", "h_side = { value = 3.0,");
    assert!(err.contains("\"w <= h_side\""), "{err}");
    let err = bad(
        "family = \"layout\"",
        "family = \"layout\"\nplate_side_mm = 300",
    );
    assert!(err.contains("grid family"), "{err}");
    let err = bad("along = \"x\"", "along = \"z\"");
    assert!(err.contains("along") || err.contains("variant"), "{err}");
}
