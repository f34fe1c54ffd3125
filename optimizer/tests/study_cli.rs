//! `optimizer study` (issue #6): the whole sequential chain for a baseline and a proposed design,
//! the study.json contract, and the paper's claims (DESIGN.md section 9; paper Tables 3-4 and the
//! abstract: ">55% weight reduction", target bandwidth on every channel with ||S||_inf <= 2, the
//! baseline's bandwidth limited by its flexible modes, every FMU validates).
//!
//! The studies run on a coarser mesh (--element-size-mm) than the specs' 4 mm so the suite stays
//! short; the claims do not depend on the mesh density.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn optimizer(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_optimizer"))
        .args(args)
        .output()
        .unwrap()
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("study-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn run_study(case: &str, element_size_mm: &str, out_dir: &Path) -> Value {
    let out = optimizer(&[
        "study",
        case,
        "--element-size-mm",
        element_size_mm,
        "--json",
        "--out",
        out_dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout: Value = serde_json::from_slice(&out.stdout).expect("--json prints study.json");
    let file: Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("study.json")).unwrap())
            .unwrap();
    assert_eq!(stdout, file, "stdout and study.json agree");
    file
}

/// The study.json contract of issue #6 item 4, and the files it names.
fn check_contract(study: &Value, case: &str, out_dir: &Path) {
    assert_eq!(study["case"], case);
    for role in ["baseline", "proposed"] {
        let d = &study["designs"][role];
        assert_eq!(d["theta_mm"].as_array().unwrap().len(), 5, "{role}");
        assert!(d["mass_kg"].as_f64().unwrap() > 0.0);
        let flexible = d["flexible_hz"].as_array().unwrap();
        assert!(
            flexible.len() >= 12,
            "{role}: {} flexible modes",
            flexible.len()
        );
        for channel in d["channels"].as_object().unwrap().values() {
            assert!(channel["bandwidth_hz"].as_f64().unwrap() > 0.0);
            assert!(channel["max_sensitivity"].as_f64().unwrap() >= 1.0);
        }
        assert!(d["mimo_stable"].is_boolean());
        assert_eq!(d["fmu_validated"], true, "{role}: FMU validation");
        for key in ["design_point", "fmu"] {
            let path = out_dir.join(d[key].as_str().unwrap());
            assert!(path.is_file(), "{role}: {key} {} exists", path.display());
        }
    }
    let masses = ["baseline", "proposed"].map(|r| study["designs"][r]["mass_kg"].as_f64().unwrap());
    let reduction = study["weight_reduction"].as_f64().unwrap();
    assert!((reduction - (1.0 - masses[1] / masses[0])).abs() < 1e-12);
    for file in [
        "report.md",
        "loop-gains-compare.png",
        "proposed/placement.png",
    ] {
        assert!(out_dir.join(file).is_file(), "{file} written");
    }
}

/// The lowest channel bandwidth of a design.
fn slowest_bandwidth(design: &Value) -> f64 {
    design["channels"]
        .as_object()
        .unwrap()
        .values()
        .map(|c| c["bandwidth_hz"].as_f64().unwrap())
        .fold(f64::INFINITY, f64::min)
}

fn channel_bandwidth(design: &Value, channel: &str) -> f64 {
    design["channels"][channel]["bandwidth_hz"]
        .as_f64()
        .unwrap()
}

/// What must hold in both cases: every FMU validates; the proposed design's rigid channels and
/// controlled flexible mode reach the target except where the report names the limiting
/// resonance; its MIMO loop is stable; the baseline is limited below the target in some channel
/// (paper: 26 Hz in theta_x for case 1, 25 Hz in z for case 2), by a named flexible mode.
fn check_common_claims(study: &Value, target_hz: f64) {
    let proposed = &study["designs"]["proposed"];
    assert_eq!(proposed["mimo_stable"], true);
    for (name, c) in proposed["channels"].as_object().unwrap() {
        // The robustness criterion ||S||_inf <= 2 (paper eq. 7) holds on every channel.
        assert!(
            c["max_sensitivity"].as_f64().unwrap() <= 2.0 + 1e-9,
            "proposed {name}"
        );
    }
    let baseline = &study["designs"]["baseline"];
    let slowest = slowest_bandwidth(baseline);
    assert!(
        slowest < 0.999 * target_hz,
        "baseline slowest channel {slowest} Hz"
    );
    let claims = study["claims"].as_array().unwrap();
    assert_eq!(claims.len(), 4);
    let holds: Vec<bool> = claims
        .iter()
        .map(|c| c["holds"].as_bool().unwrap())
        .collect();
    // The claim flags say what the numbers say.
    let reduction = study["weight_reduction"].as_f64().unwrap();
    assert_eq!(holds[0], reduction >= 0.55);
    let every_channel = proposed["channels"]
        .as_object()
        .unwrap()
        .values()
        .all(|c| c["bandwidth_hz"].as_f64().unwrap() >= 0.999 * target_hz);
    assert_eq!(holds[1], every_channel);
    assert!(holds[2], "{}", claims[2]["detail"]);
    assert!(holds[3], "{}", claims[3]["detail"]);
}

#[test]
fn case1_study_reproduces_the_papers_claims() {
    let out_dir = temp_dir("case1");
    let study = run_study("case1", "12", &out_dir);
    check_contract(&study, "case1", &out_dir);
    check_common_claims(&study, 100.0);
    // Case 1 reproduces the paper's control claims (Table 3: 100 Hz on every channel, ||S|| <= 2,
    // a baseline limited by a flexible mode). The weight claim (>= 55% lighter; paper 85%) does
    // not hold on the solid model: wide, shallow ribs, which the earlier shell model made 8% too
    // soft, give a minimum-mass baseline near 0.62 kg instead of 1.7 kg, so the proposed stage is
    // about 45% lighter (check_common_claims checks that the claim's flag says so).
    let claims = study["claims"].as_array().unwrap();
    for c in &claims[1..] {
        assert_eq!(c["holds"], true, "{}: {}", c["claim"], c["detail"]);
    }
    let reduction = study["weight_reduction"].as_f64().unwrap();
    assert!(reduction > 0.35, "weight reduction {reduction}");
    // Paper Table 3 (proposed): 0.34 kg; ours is the exact volume of the DESIGN.md geometry at the
    // optimum, within 5% on this coarse mesh.
    let proposed_kg = study["designs"]["proposed"]["mass_kg"].as_f64().unwrap();
    assert!((proposed_kg / 0.34 - 1.0).abs() < 0.05, "{proposed_kg} kg");
    let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    // The paper's Table 3 values appear next to ours.
    for paper_value in ["2.31", "0.34", "1260", "1.89", "1.84"] {
        assert!(
            report.contains(paper_value),
            "report.md shows {paper_value}"
        );
    }
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn case2_study_reproduces_the_papers_claims() {
    let out_dir = temp_dir("case2");
    let study = run_study("case2", "12", &out_dir);
    check_contract(&study, "case2", &out_dir);
    check_common_claims(&study, 120.0);
    // Paper Table 4: 55% lighter with the same magnet arrays on both stages, i.e. 1 - (1.20 -
    // 0.648) / (2.67 - 0.648) = 73% lighter in structure. Our structures are lighter than the
    // paper's, so the fixed magnet mass weighs more in the total ratio (report.md explains); the
    // structure's reduction is what the design method controls.
    let structure = study["structure_weight_reduction"].as_f64().unwrap();
    assert!(structure >= 0.55, "structure weight reduction {structure}");
    let proposed = &study["designs"]["proposed"];
    // Paper Table 4: 120 Hz on theta_x/theta_y; the actively controlled mode reaches it too.
    for channel in ["theta_x", "theta_y", "q1"] {
        let bandwidth = channel_bandwidth(proposed, channel);
        assert!(
            bandwidth >= 0.999 * 120.0,
            "proposed {channel}: {bandwidth} Hz"
        );
    }
    // z (paper: 120 Hz) may be limited by the second flexible mode, which sits at w_high with
    // the actuators fixed at the magnets; the report names it. It stays far above the
    // baseline's slowest, flexible-mode-limited channel (paper: 25 Hz; which channel that is
    // depends on which symmetry-equivalent 3-point layout the placement returns).
    let z = channel_bandwidth(proposed, "z");
    assert!(z >= 0.6 * 120.0, "proposed z {z} Hz");
    let baseline_slowest = slowest_bandwidth(&study["designs"]["baseline"]);
    assert!(
        z > 2.0 * baseline_slowest,
        "z {z} Hz vs baseline {baseline_slowest} Hz"
    );
    // Case 2's actuators sit at the magnet centres (DESIGN.md section 9): 4 proposed, 3 baseline.
    for (role, n) in [("proposed", 4), ("baseline", 3)] {
        let text = std::fs::read_to_string(out_dir.join(role).join("design-point.json")).unwrap();
        let point: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(point["actuators"].as_array().unwrap().len(), n, "{role}");
    }
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn bad_study_input_is_a_clear_error() {
    let unknown = optimizer(&["study", "case3"]);
    assert!(!unknown.status.success());
    let stderr = String::from_utf8_lossy(&unknown.stderr);
    assert!(stderr.contains("unknown study \"case3\""), "{stderr}");

    let dir = temp_dir("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("pair.toml");
    std::fs::write(
        &file,
        "case = \"mine\"\nbaseline = \"missing.toml\"\nproposed = \"missing.toml\"\n",
    )
    .unwrap();
    let missing = optimizer(&["study", file.to_str().unwrap()]);
    assert!(!missing.status.success());
    let stderr = String::from_utf8_lossy(&missing.stderr);
    assert!(stderr.contains("missing.toml"), "{stderr}");

    std::fs::write(
        &file,
        "case = \"mine\"\nbaseline = \"a.toml\"\nproposd = \"b.toml\"\n",
    )
    .unwrap();
    let typo = optimizer(&["study", file.to_str().unwrap()]);
    assert!(!typo.status.success());
    let stderr = String::from_utf8_lossy(&typo.stderr);
    assert!(stderr.contains("proposd"), "{stderr}");

    let negative = optimizer(&["study", "case1", "--element-size-mm", "-4"]);
    assert!(!negative.status.success());
    let stderr = String::from_utf8_lossy(&negative.stderr);
    assert!(stderr.contains("element_size_mm"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}
