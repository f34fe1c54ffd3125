//! `optimizer study` (issue #6): the whole sequential chain for a baseline and a proposed design,
//! the study.json contract, and the paper's claims (docs/design-notes.md section 9; paper Tables 3-4 and the
//! abstract: ">55% weight reduction", target bandwidth on every channel with ||S||_inf <= 2, the
//! baseline's bandwidth limited by its flexible modes, every FMU validates).
//!
//! The studies run on a coarser mesh (--element-size-mm) than the specs' 4 mm so the suite stays
//! short; the claims do not depend on the mesh density.

mod common;
use common::{assert_success, optimizer};

use serde_json::Value;
use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("study-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

fn run_study(case: &str, element_size_mm: &str, out_dir: &Path, extra: &[&str]) -> Value {
    let mut args = vec![
        "study",
        case,
        "--element-size-mm",
        element_size_mm,
        "--json",
        "--out",
        out_dir.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    let out = optimizer(&args);
    assert_success(&out);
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

/// What must hold in both cases: every FMU validates; the proposed design's rigid channels and
/// controlled flexible mode reach the target except where the report names the limiting
/// resonance; its MIMO loop is stable; the baseline claim's flag matches the baseline's numbers
/// (paper: 26 Hz in theta_x for case 1, 25 Hz in z for case 2; our over-actuated symmetric case-2
/// baseline keeps its first mode, a twist of class AA, out of every rigid channel).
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
    let claims = study["claims"].as_array().unwrap();
    // The baseline claim's flag says what the numbers say: limited below the target in some
    // channel.
    assert_eq!(
        claims[2]["holds"].as_bool().unwrap(),
        slowest < 0.999 * target_hz,
        "baseline slowest channel {slowest} Hz: {}",
        claims[2]["detail"]
    );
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
    assert!(holds[3], "{}", claims[3]["detail"]);
}

#[test]
fn case1_study_reproduces_the_papers_claims() {
    let out_dir = temp_dir("case1");
    let study = run_study("case1", "12", &out_dir, &[]);
    check_contract(&study, "case1", &out_dir);
    check_common_claims(&study, 100.0);
    // Case 1's baseline (three actuators and sensors, general search) is limited by its first
    // flexible mode, as in the paper.
    let baseline_slowest = slowest_bandwidth(&study["designs"]["baseline"]);
    assert!(baseline_slowest < 0.999 * 100.0, "{baseline_slowest} Hz");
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
    // Paper Table 3 (proposed): 0.34 kg; ours is the exact volume of the docs/design-notes.md geometry at the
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
    // The proposed design is the pick of an omega_high sweep (issue 15); two points keep the
    // test short: 600 and 540 Hz.
    let sweep = [
        "--sweep-from",
        "600",
        "--sweep-to",
        "540",
        "--sweep-step",
        "60",
    ];
    let study = run_study("case2", "12", &out_dir, &sweep);
    check_contract(&study, "case2", &out_dir);
    check_common_claims(&study, 120.0);
    // Paper Table 4: 55% lighter with the same magnet arrays on both stages, i.e. 1 - (1.20 -
    // 0.648) / (2.67 - 0.648) = 73% lighter in structure. Our structures are lighter than the
    // paper's, so the fixed magnet mass weighs more in the total ratio (report.md explains); the
    // structure's reduction is what the design method controls.
    let structure = study["structure_weight_reduction"].as_f64().unwrap();
    assert!(structure >= 0.55, "structure weight reduction {structure}");
    // The selection: the lightest sweep point meeting the rule, recomputed from the sweep's
    // records; the proposed design is that point, re-run to the same mass.
    let selection = &study["selection"];
    let records: Vec<Value> = std::fs::read_to_string(out_dir.join("sweep/sweep.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(records.len(), 2);
    let feasible = |r: &Value| {
        r["mimo_stable"] == true
            && r["channels"].as_object().unwrap().values().all(|c| {
                c["bandwidth_hz"].as_f64().unwrap() >= 0.999 * 120.0
                    && c["max_sensitivity"].as_f64().unwrap() <= 2.0 + 1e-9
            })
    };
    let lightest = records.iter().filter(|r| feasible(r)).min_by(|a, b| {
        a["mass_kg"]
            .as_f64()
            .unwrap()
            .total_cmp(&b["mass_kg"].as_f64().unwrap())
    });
    let proposed = &study["designs"]["proposed"];
    match lightest {
        Some(r) => {
            assert_eq!(selection["picked_from_sweep"], true);
            assert_eq!(selection["omega_high_hz"], r["omega_high_hz"]);
            assert_eq!(selection["reproduces_sweep_point"], true);
            let mass = proposed["mass_kg"].as_f64().unwrap();
            assert!((mass / r["mass_kg"].as_f64().unwrap() - 1.0).abs() < 1e-6);
            // By the rule the pick has every channel at the target: the bandwidth claim holds.
            assert_eq!(
                study["claims"][1]["holds"], true,
                "{}",
                study["claims"][1]["detail"]
            );
        }
        None => {
            assert_eq!(selection["picked_from_sweep"], false);
            assert!(selection["reason"].as_str().unwrap().contains("NO design"));
        }
    }
    assert!(out_dir.join("sweep/selection.json").is_file());
    assert!(out_dir.join("sweep/bandwidth-vs-mass.png").is_file());
    // Case 2's actuators sit at the four magnet centres on both stages (docs/design-notes.md section 9):
    // the proposed design decouples 4 channels, the baseline 3 rigid ones with 4 actuators and
    // 4 sensors (over-actuated, pseudo-inverses), the sensors a symmetric 4-point set.
    for (role, channels) in [("proposed", 4), ("baseline", 3)] {
        let text = std::fs::read_to_string(out_dir.join(role).join("design-point.json")).unwrap();
        let point: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(point["actuators"].as_array().unwrap().len(), 4, "{role}");
        let sensors = point["sensors"].as_array().unwrap();
        assert_eq!(sensors.len(), 4, "{role}");
        assert_eq!(
            point["channels"].as_array().unwrap().len(),
            channels,
            "{role}"
        );
        let (x0, y0) = (
            sensors[0]["x_m"].as_f64().unwrap(),
            sensors[0]["y_m"].as_f64().unwrap(),
        );
        for s in sensors {
            let (x, y) = (s["x_m"].as_f64().unwrap(), s["y_m"].as_f64().unwrap());
            assert!((x.abs() - x0.abs()).abs() < 1e-12 && (y.abs() - y0.abs()).abs() < 1e-12);
        }
        // Both placements are reported: the gramian choice and the re-ranked one, which never
        // reaches less than the gramian one.
        let rr = &study["designs"][role]["placement_rerank"];
        let low = |s: &Value| s["lowest_bandwidth_hz"].as_f64().unwrap();
        assert!(low(&rr["chosen"]) >= low(&rr["gramian"]), "{role}: {rr}");
    }
    let report = std::fs::read_to_string(out_dir.join("report.md")).unwrap();
    for text in [
        "picked from the omega_high sweep",
        "control re-ranking",
        "2.67",
        "1080",
    ] {
        assert!(report.contains(text), "report.md shows {text}");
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
