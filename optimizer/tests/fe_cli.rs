//! The `optimizer modes` command-line contract (issue #2): JSON fields, errors and exit codes.

mod common;
use common::{assert_success, optimizer, spec_path};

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
    assert_success(&out);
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
    assert_success(&out);
    let text = std::fs::read_to_string(&vtu).unwrap();
    assert!(text.contains("<VTKFile type=\"UnstructuredGrid\"") && text.contains("flex01_"));
    assert!(text.trim_end().ends_with("</VTKFile>"));
    let png = std::fs::read(plots.join("flex01.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(String::from_utf8_lossy(&out.stdout).contains("mode"));
}

/// The reproducers of issue 17 (items 2 and 9): meshes too fine or too coarse to analyze are
/// refused before anything is allocated, with the number that is wrong; a coarse but legal mesh
/// gets a warning with its element count.
#[test]
fn mesh_size_is_bounded_before_anything_is_allocated() {
    let spec = spec_path("case1-proposed");
    let text = std::fs::read_to_string(&spec).unwrap();
    let dir = std::env::temp_dir().join(format!("fe-cli-mesh-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let variant = |name: &str, from: &str, to: &str| {
        assert!(text.contains(from), "{from}");
        let path = dir.join(name);
        std::fs::write(&path, text.replace(from, to)).unwrap();
        path.to_str().unwrap().to_string()
    };
    let refused = [
        (
            variant(
                "fine.toml",
                "element_size_mm = 4.0",
                "element_size_mm = 0.01",
            ),
            "above the limit of 2000000",
        ),
        (
            variant("huge.toml", "plate_side_mm = 300.0", "plate_side_mm = 1e6"),
            "above the limit of 2000000",
        ),
        (
            variant(
                "coarse.toml",
                "element_size_mm = 4.0",
                "element_size_mm = 1e6",
            ),
            "too coarse for the 300 mm plate",
        ),
        (
            variant(
                "tall.toml",
                "min_rib_height_elements = 6",
                "min_rib_height_elements = 1000000",
            ),
            "min_rib_height_elements = 1000000 must lie in [1, 64]",
        ),
    ];
    for (path, needle) in &refused {
        let start = std::time::Instant::now();
        let out = optimizer(&["modes", "--spec", path, "--json"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{path} accepted");
        assert!(err.contains(needle), "{path}: {err}");
        assert!(
            start.elapsed().as_secs() < 30,
            "{path}: refused only after {:?}",
            start.elapsed()
        );
    }
    // The limit is the user's: the default mesh under a 5000-DOF limit is refused with its size.
    let out = optimizer(&["modes", "--spec", &spec, "--max-dofs", "5000", "--json"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success() && err.contains("at least") && err.contains("5000"),
        "{err}"
    );
    // Legal but coarse: analyzed, with a warning that says how coarse.
    let coarse = variant(
        "c40.toml",
        "element_size_mm = 4.0",
        "element_size_mm = 40.0",
    );
    let out = optimizer(&["modes", "--spec", &coarse, "--json"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("warning") && err.contains("7.5 elements across"),
        "{err}"
    );
}

#[test]
fn the_quarter_path_reports_symmetry_classes_and_matches_full() {
    let spec = spec_path("case2-proposed");
    let run = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec!["modes", "--spec", &spec, "--json"];
        args.extend_from_slice(extra);
        let out = optimizer(&args);
        assert_success(&out);
        serde_json::from_slice(&out.stdout).unwrap()
    };
    let quarter = run(&[]);
    let full = run(&["--full"]);
    assert_eq!(quarter["model"], "quarter");
    assert_eq!(full["model"], "full");
    assert!(full.get("flexible_symmetry").is_none());
    let classes = quarter["flexible_symmetry"].as_array().unwrap();
    let hz = |v: &serde_json::Value| -> Vec<f64> {
        serde_json::from_value(v["flexible_hz"].clone()).unwrap()
    };
    assert_eq!(classes.len(), hz(&quarter).len());
    // The case-2 stage's first mode is the twist (odd about both planes).
    assert_eq!(classes[0], "AA");
    for (a, b) in hz(&quarter).iter().zip(hz(&full)) {
        assert!((a - b).abs() < 1e-6 * b, "{a} vs {b}");
    }
    assert_eq!(quarter["dofs"], full["dofs"]);
}
