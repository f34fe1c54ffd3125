//! `optimizer study optimizer/specs/long-stage-study.toml` (issue #28 item 5): a stage that is not
//! the paper's, end to end. A 450 x 300 mm plate with six magnet arrays along its long edges, in
//! the layout family over eight named variables, with no paper table: both designs optimize
//! feasibly under their own frequency bounds, both FMUs validate, and report.md shows our two
//! columns and the named variables (no "paper" columns).
//!
//! Runs on a 12 mm mesh (--element-size-mm) instead of the specs' 4 mm so the suite stays short,
//! as tests/study_cli.rs does for the paper's cases.

mod common;
use common::{assert_success, optimizer, scratch};

use serde_json::Value;

/// The six 60 x 40 x 6 mm NdFeB arrays (7500 kg/m^3) of the specs, closed form.
const MAGNETS_KG: f64 = 6.0 * 0.060 * 0.040 * 0.006 * 7500.0;

fn flexible_hz(design: &Value, i: usize) -> f64 {
    design["flexible_hz"][i].as_f64().unwrap()
}

#[test]
fn long_stage_study_runs_end_to_end_without_a_paper_table() {
    let out_dir = scratch("long_stage_cli", "study");
    let study_file = format!("{}/specs/long-stage-study.toml", env!("CARGO_MANIFEST_DIR"));
    let out = optimizer(&[
        "study",
        &study_file,
        "--element-size-mm",
        "12",
        "--json",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert_success(&out);
    let study: Value = serde_json::from_slice(&out.stdout).expect("--json prints study.json");
    assert_eq!(study["case"], "long-stage");
    assert!(study["paper"].is_null());
    let names = ["h_c", "h_e", "h_y", "s", "t_b", "w_c", "w_e", "w_y"];
    for role in ["baseline", "proposed"] {
        let d = &study["designs"][role];
        let variables: Vec<&str> = d["variables"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_str().unwrap())
            .collect();
        assert_eq!(
            variables, names,
            "{role}: the spec's named variables, by name"
        );
        assert_eq!(d["theta_mm"].as_array().unwrap().len(), names.len());
        let magnets_kg = d["magnet_mass_kg"].as_f64().unwrap();
        assert!(
            (magnets_kg / MAGNETS_KG - 1.0).abs() < 1e-9,
            "{role}: {magnets_kg} kg"
        );
        assert_eq!(d["fmu_validated"], true, "{role}: FMU validation");
        for key in ["design_point", "fmu"] {
            let path = out_dir.join(d[key].as_str().unwrap());
            assert!(path.is_file(), "{role}: {key} {} exists", path.display());
        }
        assert!(out_dir.join(role).join("geometry.json").is_file());
    }
    // Each design meets its own frequency bounds (eq. 2; 0.5% for the optimizer's tolerance):
    // the baseline's flexible modes all at or above 250 Hz, the proposed design's first at or
    // below 50 Hz and its second and third at or above 450 Hz.
    let (baseline, proposed) = (&study["designs"]["baseline"], &study["designs"]["proposed"]);
    assert!(flexible_hz(baseline, 0) >= 250.0 * 0.995, "{baseline}");
    assert!(flexible_hz(proposed, 0) <= 50.0 * 1.005);
    assert!(flexible_hz(proposed, 1) >= 450.0 * 0.995);
    assert!(flexible_hz(proposed, 2) >= 450.0 * 0.995);
    // The proposed design controls its one flexible mode with the six magnet actuators.
    assert_eq!(proposed["flexible_damping"].as_object().unwrap().len(), 1);
    let reduction = study["weight_reduction"].as_f64().unwrap();
    let masses = [baseline, proposed].map(|d| d["mass_kg"].as_f64().unwrap());
    assert!((reduction - (1.0 - masses[1] / masses[0])).abs() < 1e-12);
    assert!(
        reduction > 0.0,
        "the proposed design is lighter: {masses:?}"
    );
    // report.md reads for a stage without a paper table: our two columns, the named design.
    let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    assert!(report.contains("| | baseline | proposed |"), "{report}");
    assert!(!report.contains("(paper)"), "{report}");
    assert!(
        !report.contains("Where we differ from the paper"),
        "{report}"
    );
    assert!(report.contains("t_b"), "{report}");
    let _ = std::fs::remove_dir_all(&out_dir);
}
