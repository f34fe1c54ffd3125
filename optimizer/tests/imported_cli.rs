//! `place`, `control`, `export-fmu`, `study` with `--modes` (a modal model of an external FE tool):
//! the CalculiX ribbed-plate fixture through the command line, polygon placement domains, and
//! clear errors for bad modal models.

mod common;
use common::{assert_failure as failure, assert_success as ok, optimizer, Scratch};

use design_point::DesignPoint;
use serde_json::Value;
use std::path::{Path, PathBuf};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../modal-import/tests/fixtures/ribbed-plate")
        .join(name)
}

fn points(v: &Value) -> Vec<(f64, f64)> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|p| (p["x_m"].as_f64().unwrap(), p["y_m"].as_f64().unwrap()))
        .collect()
}

/// A modal-model TOML in the scratch dir on the fixture's .frd with extra lines.
fn model_toml(scratch: &Scratch, name: &str, extra: &str) -> String {
    let text = format!(
        "modes_file = {:?}\nname = \"plate\"\n[units]\nlength = \"mm\"\nmass = \"t\"\n[surface]\nz_top = 0.0\ntolerance = 1e-3\n{extra}",
        fixture("ribbed_plate.frd").display().to_string()
    );
    std::fs::write(scratch.path(name), text).unwrap();
    scratch.s(name)
}

#[test]
fn place_control_export_and_study_run_on_the_calculix_model() {
    let scratch = Scratch::new("imported-cli-chain");
    let toml = fixture("ribbed_plate.toml").display().to_string();
    // place: the symmetric search with the file's settings; the same through the bare .frd (its
    // .toml of the same stem is picked up).
    let v: Value = serde_json::from_str(&ok(&optimizer(&[
        "place",
        "--modes",
        &toml,
        "--json",
        "--out",
        &scratch.s("place"),
    ])))
    .unwrap();
    let act = points(&v["actuators"]);
    assert_eq!(act.len(), 4);
    assert_eq!(points(&v["sensors"]), act);
    let frd = fixture("ribbed_plate.frd").display().to_string();
    let w: Value =
        serde_json::from_str(&ok(&optimizer(&["place", "--modes", &frd, "--json"]))).unwrap();
    assert_eq!(points(&w["actuators"]), act);
    for f in ["placement.json", "placement.png", "placement_bode.png"] {
        assert!(scratch.path("place").join(f).is_file(), "{f}");
    }
    // The general search with the certified bound.
    let g: Value = serde_json::from_str(&ok(&optimizer(&[
        "place",
        "--modes",
        &toml,
        "--json",
        "--general",
    ])))
    .unwrap();
    assert!(g["bound"].as_f64().unwrap() >= g["objective"].as_f64().unwrap());

    // control: the design point and the report.
    let out = scratch.s("control");
    let text = ok(&optimizer(&["control", "--modes", &toml, "--out", &out]));
    assert!(text.contains("q1"), "{text}");
    let point = DesignPoint::from_json(
        &std::fs::read_to_string(scratch.path("control").join("design-point.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(point.name, "ribbed-plate");
    assert_eq!(point.n_channels(), 4);
    assert!(point.provenance.spec.starts_with("imported:"));
    for f in [
        "control.json",
        "loop-gains.png",
        "import.json",
        "placement.png",
        "modes/flex01.png",
    ] {
        assert!(scratch.path("control").join(f).is_file(), "{f}");
    }
    // export-fmu straight from the modal model gives the FMU of the same design point, which
    // validates by stepping.
    let fmu = scratch.s("plate.fmu");
    ok(&optimizer(&["export-fmu", "--modes", &toml, "-o", &fmu]));
    ok(&optimizer(&["validate-fmu", &fmu]));
    let from_point = scratch.s("from-point.fmu");
    ok(&optimizer(&[
        "export-fmu",
        &scratch
            .path("control")
            .join("design-point.json")
            .display()
            .to_string(),
        "-o",
        &from_point,
    ]));
    // study: the chain without geometry optimization, FMU validated.
    let s: Value = serde_json::from_str(&ok(&optimizer(&[
        "study",
        "--modes",
        &toml,
        "--out",
        &scratch.s("study"),
        "--json",
    ])))
    .unwrap();
    assert_eq!(s["fmu_validated"], Value::Bool(true));
    assert!(scratch.path("study").join("ribbed-plate.fmu").is_file());
    assert!((s["import"]["mass_kg"].as_f64().unwrap() - 1.1356875).abs() < 1e-4);
}

#[test]
fn polygon_domains_restrict_the_candidates() {
    let scratch = Scratch::new("imported-cli-domains");
    let placement = "[placement]\ngamma = 50.0\n[control]\ntarget_bandwidth_hz = 100.0\n";
    // Unrestricted, the symmetric search puts the points at |y| = 79 mm; a centred band
    // |y| <= 60 mm moves them inside it.
    let band = model_toml(
        &scratch,
        "band.toml",
        &format!("[domains]\nactuators = [[[-200, -60], [200, -60], [200, 60], [-200, 60]]]\nsensors = [[[-200, -60], [200, -60], [200, 60], [-200, 60]]]\n{placement}"),
    );
    let v: Value =
        serde_json::from_str(&ok(&optimizer(&["place", "--modes", &band, "--json"]))).unwrap();
    let act = points(&v["actuators"]);
    assert_eq!(act.len(), 4);
    assert!(
        act.iter()
            .all(|&(x, y)| x.abs() <= 0.2 + 1e-9 && y.abs() <= 0.06 + 1e-9),
        "{act:?}"
    );
    assert_eq!(points(&v["sensors"]), act);
    // A triangle (not mirror symmetric) with the general search: every point inside it.
    let tri = model_toml(
        &scratch,
        "tri.toml",
        "[domains]\nactuators = [[[-200, -125], [200, -125], [0, 125]]]\nsensors = [[[-200, -125], [200, -125], [0, 125]]]\n[placement]\ngamma = 50.0\nsearch = \"general\"\n",
    );
    let v: Value =
        serde_json::from_str(&ok(&optimizer(&["place", "--modes", &tri, "--json"]))).unwrap();
    let inside = |(x, y): (f64, f64)| {
        // below both slanted edges through (+-0.2, -0.125) and (0, 0.125)
        let edge = |x: f64| 0.125 - 1.25 * x.abs();
        y <= edge(x) + 1e-9 && y >= -0.125 - 1e-9
    };
    for side in ["actuators", "sensors"] {
        let p = points(&v[side]);
        assert_eq!(p.len(), 4);
        assert!(p.iter().all(|&q| inside(q)), "{side}: {p:?}");
    }
    // The symmetric search refuses a domain that is not mirror symmetric.
    let skew = model_toml(
        &scratch,
        "skew.toml",
        &format!("[domains]\nactuators = [[[-200, -125], [200, -125], [0, 125]]]\n{placement}"),
    );
    let e = failure(&optimizer(&["place", "--modes", &skew]));
    assert!(e.contains("not symmetric about x = 0 and y = 0"), "{e}");
}

#[test]
fn bad_modal_models_fail_with_a_message() {
    let scratch = Scratch::new("imported-cli-errors");
    let e = failure(&optimizer(&["place", "--modes", &scratch.s("nothing.vtu")]));
    assert!(e.contains("nothing.vtu"), "{e}");
    let bad = model_toml(&scratch, "bad.toml", "[surface2]\nx = 1\n");
    let e = failure(&optimizer(&[
        "control",
        "--modes",
        &bad,
        "--out",
        &scratch.s("out"),
    ]));
    assert!(e.contains("surface2"), "{e}");
    let few = model_toml(&scratch, "few.toml", "");
    let text = std::fs::read_to_string(&few).unwrap();
    std::fs::write(&few, format!("flexible_modes = 30\n{text}")).unwrap();
    let e = failure(&optimizer(&[
        "export-fmu",
        "--modes",
        &few,
        "-o",
        &scratch.s("x.fmu"),
    ]));
    assert!(e.contains("fewer modes than asked"), "{e}");
    // --modes and --spec exclude each other.
    let e = failure(&optimizer(&[
        "control", "--modes", &few, "--spec", "x.toml",
    ]));
    assert!(e.contains("cannot be used with"), "{e}");
}
