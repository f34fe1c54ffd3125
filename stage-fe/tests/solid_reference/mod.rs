//! Shared by the CalculiX solid-reference tests (`fe_solid_reference.rs`, five-parameter stages;
//! `fe_solid_reference_general.rs`, stages given as boxes): the committed reference
//! (`tests/fixtures/solid-reference/reference.json`, written by `scripts/solid-reference/run_reference.py`)
//! and the one comparison of our FE model with it.

use serde_json::Value;
use stage_fe::ModalAnalysis;

/// Relative error allowed on each checked flexible frequency (issues 13 and 28).
pub const TOLERANCE: f64 = 0.02;
/// The first flexible modes checked.
pub const CHECKED_MODES: usize = 6;
/// Relative difference allowed between the FE mass and the reference's closed-form mass.
pub const MASS_TOLERANCE: f64 = 1e-9;

pub fn reference() -> Value {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/fixtures/solid-reference/reference.json"
    );
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// The reference designs that `keep` selects.
pub fn designs(reference: &Value, keep: impl Fn(&Value) -> bool) -> Vec<&Value> {
    reference["designs"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|d| keep(d))
        .collect()
}

pub fn name(d: &Value) -> &str {
    d["name"].as_str().unwrap()
}

pub fn closed_form_kg(d: &Value) -> f64 {
    d["mass_kg"]["closed_form"].as_f64().unwrap()
}

/// Every design analyzed by `analyze` against the solid: FE mass = closed form
/// (`MASS_TOLERANCE`), the first `CHECKED_MODES` flexible modes within `TOLERANCE` (all failures
/// named at once). Prints each design's comparison and returns the worst relative error.
pub fn check_designs(designs: &[&Value], analyze: impl Fn(&Value) -> ModalAnalysis) -> f64 {
    let mut worst: f64 = 0.0;
    let mut failures = Vec::new();
    for d in designs {
        let name = name(d);
        let a = analyze(d);
        let closed = closed_form_kg(d);
        assert!(
            (a.fe_mass_kg - closed).abs() < MASS_TOLERANCE * closed,
            "{name}: FE mass {} kg vs closed form {closed} kg",
            a.fe_mass_kg
        );
        worst = worst.max(compare(name, &a, d, &mut failures));
    }
    assert!(failures.is_empty(), "beyond 2%: {failures:?}");
    println!("worst error {:.2}%", 100.0 * worst);
    worst
}

/// The first `CHECKED_MODES` flexible modes of `a` against the reference design `d`: prints the
/// errors, pushes those beyond the tolerance to `failures`, returns the worst.
fn compare(name: &str, a: &ModalAnalysis, d: &Value, failures: &mut Vec<String>) -> f64 {
    let solid: Vec<f64> = serde_json::from_value(d["flexible_hz"].clone()).unwrap();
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
