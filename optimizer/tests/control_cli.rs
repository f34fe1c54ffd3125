//! The `optimizer control` command (issue #5 item 7): spec -> FE modes -> placement -> control ->
//! `design-point.json` + `control.json`, and what the paper claims for the case-1 proposed stage.

mod common;
use common::{assert_success, spec_path};

use design_point::DesignPoint;
use std::process::Command;

#[test]
fn control_writes_a_valid_design_point_and_the_report_contract() {
    let out_dir = std::env::temp_dir().join(format!("control-cli-{}", std::process::id()));
    let out = Command::new(env!("CARGO_BIN_EXE_optimizer"))
        .args(["control", "--spec", &spec_path("case1-proposed"), "--out"])
        .arg(&out_dir)
        // Overlay with the hand-made fixture design point (proposed vs another design).
        .arg("--compare")
        .arg(format!(
            "{}/../tests/fixtures/design-point.json",
            env!("CARGO_MANIFEST_DIR")
        ))
        .output()
        .unwrap();
    assert_success(&out);

    let text = std::fs::read_to_string(out_dir.join("design-point.json")).unwrap();
    let point = DesignPoint::from_json(&text).expect("the written design point validates");
    // Case 1 proposed: 4 collocated actuator/sensor pairs for z, theta_x, theta_y and q1
    // (docs/design-notes.md section 9), 3 rigid + 10 flexible retained modes (section 5).
    assert_eq!(point.n_actuators(), 4);
    assert_eq!(point.actuators, point.sensors, "paper Remark 2: collocated");
    assert_eq!(point.n_modes(), 13);
    assert_eq!(point.n_channels(), 4);

    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("control.json")).unwrap())
            .unwrap();
    // The paper's claim (Table 3): every channel reaches the 100 Hz target with ||S|| <= 2 and
    // the MIMO loop on the full coupled plant is stable.
    for name in ["z", "theta_x", "theta_y", "q1"] {
        let ch = &report["channels"][name];
        let bw = ch["bandwidth_hz"].as_f64().unwrap();
        let s = ch["max_sensitivity"].as_f64().unwrap();
        assert!((bw - 100.0).abs() < 0.5, "{name}: bandwidth {bw} Hz");
        assert!(s <= 2.0 + 1e-9, "{name}: ||S|| = {s}");
        assert_eq!(ch["stable"], serde_json::Value::Bool(true), "{name}");
    }
    assert_eq!(report["mimo_stable"], serde_json::Value::Bool(true));
    assert!(report["mimo_max_sensitivity"].as_f64().unwrap() <= 2.0);
    // The controlled flexible mode is actively damped far above its open-loop zeta = 0.01
    // (the paper reports 0.37 for its case 1).
    let damping = report["flexible_damping"]["flex1"].as_f64().unwrap();
    assert!(damping > 0.2, "closed-loop damping of flex1: {damping}");
    assert!(out_dir.join("loop-gains.png").exists());
    assert!(out_dir.join("loop-gains-compare.png").exists());
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn control_rejects_a_bad_control_section_naming_the_key() {
    let dir = std::env::temp_dir().join(format!("control-cli-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let text = std::fs::read_to_string(spec_path("case1-proposed")).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        text.replace("target_bandwidth_hz = 100.0", "target_bandwidth_hz = -5.0"),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_optimizer"))
        .args(["control", "--spec"])
        .arg(&bad)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("control.target_bandwidth_hz"),
        "error names the key: {stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
