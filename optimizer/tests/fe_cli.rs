//! The `optimizer modes` command-line contract (issue #2): JSON fields, errors and exit codes.

use std::process::Command;

fn optimizer(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_optimizer"))
        .args(args)
        .output()
        .unwrap()
}

fn spec_path(name: &str) -> String {
    format!("{}/specs/{name}.toml", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn json_has_the_contract_fields() {
    let spec = spec_path("case1-proposed");
    let out = optimizer(&[
        "modes",
        "--spec",
        &spec,
        "--theta",
        "1,1,65.87,1,12.74",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        text.trim().lines().count(),
        1,
        "exactly one JSON object: {text}"
    );
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let hz: Vec<f64> = serde_json::from_value(v["flexible_hz"].clone()).unwrap();
    assert!(hz.len() >= 12 && hz.windows(2).all(|w| w[0] <= w[1]));
    assert_eq!(v["rigid_hz"].as_array().unwrap().len(), 6);
    for key in ["mass_kg", "fe_mass_kg", "seconds"] {
        assert!(v[key].as_f64().unwrap() > 0.0, "{key}");
    }
    assert!(v["dofs"].as_u64().unwrap() > 1000);
}

#[test]
fn bad_input_fails_with_a_message() {
    let spec = spec_path("case1-proposed");
    for (theta, needle) in [
        ("1,1,200,1,12", "s_mm"),
        ("1,1,nan,1,12", "s_mm"),
        ("1,1,65", "5 values"),
    ] {
        let out = optimizer(&["modes", "--spec", &spec, "--theta", theta, "--json"]);
        assert!(!out.status.success(), "{theta} accepted");
        assert!(out.stdout.is_empty());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{theta}: {err}");
    }
    let dir = std::env::temp_dir().join(format!("fe-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    let text = std::fs::read_to_string(&spec)
        .unwrap()
        .replace("nu = 0.33", "nu = 0.33\nyoung = 1");
    std::fs::write(&bad, text).unwrap();
    let out = optimizer(&["modes", "--spec", bad.to_str().unwrap(), "--json"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("young"));
}

#[test]
fn vtk_and_plots_are_written() {
    let dir = std::env::temp_dir().join(format!("fe-cli-out-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let vtu = dir.join("stage.vtu");
    let plots = dir.join("plots");
    let spec = spec_path("case2-proposed");
    let out = optimizer(&[
        "modes",
        "--spec",
        &spec,
        "--vtk",
        vtu.to_str().unwrap(),
        "--plot",
        plots.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = std::fs::read_to_string(&vtu).unwrap();
    assert!(text.contains("<VTKFile type=\"UnstructuredGrid\"") && text.contains("flex01_"));
    assert!(text.trim_end().ends_with("</VTKFile>"));
    let png = std::fs::read(plots.join("flex01.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(String::from_utf8_lossy(&out.stdout).contains("mode"));
}
