//! `optimizer modes` on a general layout (issue 28): the half model, the variables, the solid
//! written with `--geometry`; and `optimizer optimize`'s budget stop (issue 29 row 1).

mod common;
use common::{assert_success, optimizer, spec_path};

fn layout_fixture(name: &str) -> String {
    format!(
        "{}/../stage-fe/tests/fixtures/layout/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    common::scratch("layout-cli", tag)
}

#[test]
fn modes_of_a_layout_write_its_solid_as_boxes() {
    let dir = temp_dir("boxes");
    let geometry = dir.join("solid.json");
    let spec = layout_fixture("half-symmetric");
    let out = optimizer(&[
        "modes",
        "--spec",
        &spec,
        "--json",
        "--geometry",
        geometry.to_str().unwrap(),
    ]);
    assert_success(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["model"], "half-x");
    assert_eq!(v["variables_mm"]["a"], 70.0);
    let g: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&geometry).unwrap()).unwrap();
    assert_eq!(g["units"], "mm");
    let boxes = g["boxes"].as_array().unwrap();
    let mass: f64 = boxes
        .iter()
        .map(|b| {
            let lo: Vec<f64> = serde_json::from_value(b["min_mm"].clone()).unwrap();
            let hi: Vec<f64> = serde_json::from_value(b["max_mm"].clone()).unwrap();
            let volume: f64 = (0..3).map(|k| (hi[k] - lo[k]) * 1e-3).product();
            b["rho_kg_m3"].as_f64().unwrap() * volume
        })
        .sum();
    let closed_form = v["mass_kg"].as_f64().unwrap();
    assert!(
        (mass - closed_form).abs() < 1e-12 * closed_form,
        "{mass} vs {closed_form}"
    );
    assert!(boxes
        .iter()
        .any(|b| b["material"] == "steel" && b["e_pa"] == 200e9));
    // A layout's --theta is name=value over its variables: the grid family's list is refused by
    // name, an unknown name is named, a known one changes the design.
    let out = optimizer(&["modes", "--spec", &spec, "--theta", "1,1,65,1,12"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("name=value"));
    let out = optimizer(&["modes", "--spec", &spec, "--theta", "nope=3"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("\"nope\", which is not a variable"));
    let out = optimizer(&["modes", "--spec", &spec, "--json", "--theta", "a=60"]);
    assert_success(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["variables_mm"]["a"], 60.0);
}

#[test]
fn a_budget_stop_says_so_and_writes_the_best_design() {
    let dir = temp_dir("budget");
    let spec = dir.join("unreachable.toml");
    let text = std::fs::read_to_string(spec_path("case1-proposed"))
        .unwrap()
        .replace("f_high_hz = 500.0", "f_high_hz = 20000.0")
        .replace("element_size_mm = 4.0", "element_size_mm = 25.0");
    assert!(text.contains("20000"));
    std::fs::write(&spec, text).unwrap();
    let out = optimizer(&[
        "optimize",
        "--spec",
        spec.to_str().unwrap(),
        "--max-evaluations",
        "1",
        "--no-coarse-start",
    ]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("1 of 1 FE evaluations used"), "{err}");
    assert!(
        err.contains("f_2 >= 20000 Hz by") && err.contains("f_3 >= 20000 Hz by"),
        "{err}"
    );
    assert!(
        err.contains("raise --max-evaluations") && !err.contains("infeasible"),
        "{err}"
    );
    let best = dir.join("unreachable.best-design.json");
    assert!(err.contains(best.to_str().unwrap()), "{err}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&best).unwrap()).unwrap();
    assert_eq!(v["theta_mm"].as_array().unwrap().len(), 5);
    assert!(v["margins"][1].as_f64().unwrap() < 0.0);
}

/// The rib ground structure through the whole chain (issue 28): `optimizer study` on the case-1
/// ground-structure study (43 named variables, ribs that vanish) on a coarse mesh optimizes both
/// designs, places, tunes, exports and validates both FMUs, writes each design's solid, and
/// reports the design by its variables with candidates removed.
#[test]
fn a_ground_structure_runs_through_the_whole_chain() {
    let dir = temp_dir("ground-structure-study");
    let study = format!(
        "{}/specs/case1-ground-structure-study.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let out = optimizer(&[
        "study",
        &study,
        "--element-size-mm",
        "10",
        "--json",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert_success(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for role in ["baseline", "proposed"] {
        let d = &v["designs"][role];
        let names = d["variables"].as_array().unwrap();
        let values = d["theta_mm"].as_array().unwrap();
        assert_eq!(names.len(), 43, "{role}");
        assert_eq!(values.len(), 43, "{role}");
        let absent = names
            .iter()
            .zip(values)
            .filter(|(n, h)| n.as_str().unwrap().ends_with("_h") && h.as_f64() == Some(0.0))
            .count();
        assert!(absent >= 10, "{role}: {absent} candidates removed");
        assert_eq!(d["fmu_validated"], true, "{role}");
        assert_eq!(d["sampled_mimo_criterion_met"], true, "{role}");
        let solid: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(dir.join(role).join("geometry.json")).unwrap(),
        )
        .unwrap();
        let mass = solid["mass_kg"].as_f64().unwrap();
        assert!(
            (mass - d["mass_kg"].as_f64().unwrap()).abs() < 1e-9 * mass,
            "{role}: geometry.json carries the design's mass"
        );
    }
    let report = std::fs::read_to_string(dir.join("report.md")).unwrap();
    assert!(
        report.contains("design [mm]: gx0_h"),
        "the report names the variables"
    );
}
