//! The coupled sampled loop against python-control (PyPI `control`), an independent reference:
//! scripts/python_control_check.py builds the loop the stage FMU runs from a design point (ZOH
//! plant with every mode, Tustin controllers, all channels closed) and reports its discrete
//! spectral radius and peak sigma_max(S(e^{jwT})). Our `discrete_loop_check` (what `validate-fmu`
//! and the co-design check) must agree: the case-1 baseline delivered before issue 25 is unstable
//! (python-control: spectral radius 1.0000177, the figure), the re-run one is stable with
//! its peak within the bound of 2.
//!
//! python-control runs in the Python named by `FMPY_PYTHON` (the venv of scripts/ensure-deps.sh).

mod common;

use common::{fmpy_python, run_python};
use serde_json::Value;

fn reference(python: &std::path::Path, fixture: &str) -> (f64, f64) {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let out = run_python(
        python,
        &[
            &format!("{root}/scripts/python_control_check.py"),
            &format!("{root}/tests/fixtures/{fixture}"),
        ],
    );
    let v: Value = serde_json::from_str(out.trim()).expect("one JSON object");
    (
        v["spectral_radius"].as_f64().unwrap(),
        v["peak_sigma_max_s"].as_f64().unwrap(),
    )
}

fn ours(fixture: &str) -> optimizer::DiscreteLoopReport {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/").to_string() + fixture;
    let point = design_point::DesignPoint::from_json(&std::fs::read_to_string(path).unwrap())
        .expect("a design point");
    optimizer::discrete_loop_check(&point, 2.0).expect("the loop builds")
}

#[test]
fn the_sampled_loop_agrees_with_python_control() {
    let Some(python) = fmpy_python() else { return };
    for (fixture, stable) in [
        ("case1-baseline-old-design-point.json", false),
        ("case1-baseline-design-point.json", true),
    ] {
        let (radius, peak) = reference(&python, fixture);
        let report = ours(fixture);
        let r = &report.report;
        // The eigenvalues of the same discrete closed loop: equal to rounding.
        assert!(
            (r.spectral_radius - radius).abs() < 1e-9,
            "{fixture}: spectral radius {} vs python-control {radius}",
            r.spectral_radius
        );
        assert_eq!(r.stable, stable, "{fixture}");
        assert_eq!(report.passed(), stable, "{fixture}");
        if stable {
            // Peaks on two different frequency grids: ours brackets the resonances, the
            // reference is a dense uniform grid, so ours is the same or slightly higher.
            assert!(
                (r.max_sensitivity - peak).abs() < 0.01 * peak && peak <= 2.0,
                "{fixture}: peak {} vs python-control {peak}",
                r.max_sensitivity
            );
        }
    }
}
