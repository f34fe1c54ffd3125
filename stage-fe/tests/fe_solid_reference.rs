//! The stage model against an independent solid reference: CalculiX (Debian's `calculix-ccx` 2.20)
//! with 20-node hexahedra (C3D20R), magnets as elastic NdFeB blocks bonded under the plate, at 17
//! designs spread over the bounds of both cases (the two case-2 optima of issue 13, the case-1
//! points, deep ribs, thick plates, wide shallow ribs, the bounds' corners and a seeded Latin
//! hypercube), each with a mesh convergence check. The committed values and the script that
//! regenerates them: `scripts/solid-reference/` (`run_reference.py`, about 2 hours).
//!
//! Requirement (issue 13): at the default mesh, the first 6 flexible frequencies within 2% of the
//! solid model at every design, and the FE mass equal to the closed form.

use serde_json::Value;
use stage_fe::ModalAnalyzer;
use stage_spec::{Spec, ThetaP};

const TOLERANCE: f64 = 0.02;
const CHECKED_MODES: usize = 6;

fn reference() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/solid-reference/reference.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

fn spec(magnets: bool) -> Spec {
    // Both cases share the bounds; the magnet spec adds the four corner magnets.
    let name = if magnets {
        "case2-proposed"
    } else {
        "case1-proposed"
    };
    Spec::load(format!(
        "{}/../optimizer/specs/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// Every reference design with or without magnets: returns the worst relative error.
fn check(magnets: bool) -> f64 {
    let reference = reference();
    let designs: Vec<&Value> = reference["designs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| d["magnets"].as_bool() == Some(magnets))
        .collect();
    assert!(designs.len() >= 4, "{} designs", designs.len());
    let spec = spec(magnets);
    let mut worst: f64 = 0.0;
    let mut failures = Vec::new();
    for d in designs {
        let name = d["name"].as_str().unwrap();
        let theta: Vec<f64> = d["theta_p_mm"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let theta = ThetaP::from_array(theta.try_into().unwrap());
        let a = ModalAnalyzer::new(&spec).analyze(&theta, None).unwrap();
        let mass_ref = d["mass_kg"]["closed_form"].as_f64().unwrap();
        assert_mass(name, a.fe_mass_kg, mass_ref);
        worst = worst.max(compare(name, &a, d, &mut failures));
    }
    assert!(failures.is_empty(), "beyond 2%: {failures:?}");
    worst
}

#[track_caller]
fn assert_mass(name: &str, fe_mass_kg: f64, solid_kg: f64) {
    assert!(
        (fe_mass_kg - solid_kg).abs() < 1e-8 * solid_kg,
        "{name}: FE mass {fe_mass_kg} kg vs solid {solid_kg} kg"
    );
}

/// The first `CHECKED_MODES` flexible modes of `a` against the reference design `d`: prints the
/// errors, pushes those beyond the tolerance to `failures`, returns the worst.
fn compare(name: &str, a: &stage_fe::ModalAnalysis, d: &Value, failures: &mut Vec<String>) -> f64 {
    let solid: Vec<f64> = d["flexible_hz"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let errors: Vec<f64> = (0..CHECKED_MODES)
        .map(|i| a.flexible_hz[i] / solid[i] - 1.0)
        .collect();
    let rounded = |v: &[f64], k: f64| v.iter().map(|f| (f * k).round() / k).collect::<Vec<_>>();
    println!(
        "{name:<24} {:?} model, {} DOFs  ours {:?}  solid {:?}  error % {:?}",
        a.model,
        a.dofs,
        rounded(&a.flexible_hz[..CHECKED_MODES], 10.0),
        rounded(&solid[..CHECKED_MODES], 10.0),
        rounded(&errors.iter().map(|e| 100.0 * e).collect::<Vec<_>>(), 100.0)
    );
    let mut worst: f64 = 0.0;
    for (i, e) in errors.iter().enumerate() {
        worst = worst.max(e.abs());
        if e.abs() > TOLERANCE {
            failures.push(format!("{name} mode {}: {:+.2}%", i + 1, 100.0 * e));
        }
    }
    worst
}

#[test]
fn stages_without_magnets_match_the_calculix_solid_within_2_percent() {
    let worst = check(false);
    println!("worst error {:.2}%", 100.0 * worst);
}

#[test]
fn stages_with_elastic_magnets_match_the_calculix_solid_within_2_percent() {
    let worst = check(true);
    println!("worst error {:.2}%", 100.0 * worst);
}

/// Issue 28: general layouts (a rectangular plate; uneven ribs of different heights with a short
/// rib; blocks away from the corners, of two materials) against CalculiX on the solid that
/// `optimizer modes --geometry` writes (`scripts/solid-reference/run_layouts.py`, C3D20R, its own
/// mesher and grading): first 6 flexible modes within 2%, mass exact.
#[test]
fn general_layouts_match_the_calculix_solid_within_2_percent() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/solid-reference/layouts.json"
    );
    let reference: Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    let designs = reference["designs"].as_array().unwrap();
    assert!(designs.len() >= 3, "{} designs", designs.len());
    let mut failures = Vec::new();
    for d in designs {
        let name = d["name"].as_str().unwrap();
        let spec = Spec::load(format!(
            "{}/tests/fixtures/layout/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap();
        let layout = stage_fe::Layout::of_spec(&spec).unwrap();
        let a = ModalAnalyzer::new(&spec)
            .analyze_design(&layout.initial_mm, None)
            .unwrap();
        // The solid's mass as CalculiX's mesh carries it (its own sum of element volumes).
        let mass_ref = d["mass_kg"]["mesh"].as_f64().unwrap();
        assert_mass(name, a.fe_mass_kg, mass_ref);
        compare(name, &a, d, &mut failures);
    }
    assert!(failures.is_empty(), "beyond 2%: {failures:?}");
}
