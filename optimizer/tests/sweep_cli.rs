//! `optimizer sweep` end to end with the real design chain on a coarse mesh (20 mm elements, three
//! points 500, 400, 300 Hz): SIGKILL mid-sweep then `--resume` loses and duplicates no point;
//! a finished sweep resumes to nothing; existing results are never overwritten without --resume;
//! the mass does not increase as omega_high falls.

mod common;
use common::{lines, optimizer_command as optimizer, wait_for_first_line};

use std::path::{Path, PathBuf};
use std::process::Stdio;
use std::time::Duration;

/// case2-proposed on a coarse mesh, swept 500 -> 300 Hz in 100 Hz steps.
fn fixture(dir: &Path) -> PathBuf {
    common::coarse_case2_spec(dir, 500.0, 300.0, 100.0)
}

/// Runs `optimizer sweep --spec SPEC --out OUT EXTRA..` to completion.
fn sweep(spec: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    optimizer()
        .args(["sweep", "--spec"])
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .unwrap()
}

#[test]
fn sigkill_mid_sweep_then_resume_loses_and_duplicates_nothing() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("sweep-cli-kill");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = fixture(&dir);
    let out = dir.join("out");
    let results = out.join("sweep.jsonl");
    let mut child = optimizer()
        .args(["sweep", "--spec"])
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    // Kill (SIGKILL) as soon as the first point is stored.
    wait_for_first_line(&mut child, &results, Duration::from_secs(300));
    child.kill().unwrap();
    child.wait().unwrap();
    let before_resume = lines(&results);
    assert!(
        !before_resume.is_empty() && before_resume.len() < 3,
        "killed mid-sweep: {} of 3 points stored",
        before_resume.len()
    );

    // Without --resume the stored points are never overwritten.
    let refused = sweep(&spec, &out, &[]);
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("--resume"));

    let resumed = sweep(&spec, &out, &["--resume"]);
    assert!(
        resumed.status.success(),
        "{}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    let after = lines(&results);
    // The killed run's complete lines are kept as they were; the rest is appended.
    assert_eq!(&after[..before_resume.len()], &before_resume[..]);
    let records: Vec<serde_json::Value> = after
        .iter()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let mut omegas: Vec<f64> = records
        .iter()
        .map(|r| r["omega_high_hz"].as_f64().unwrap())
        .collect();
    omegas.sort_by(|a, b| b.total_cmp(a));
    assert_eq!(omegas, [500.0, 400.0, 300.0], "each point exactly once");
    for r in &records {
        assert!(r.get("error").is_none(), "point failed: {r}");
        assert!(out.join(r["fmu"].as_str().unwrap()).is_file());
        assert!(out.join(r["design_point"].as_str().unwrap()).is_file());
    }
    // Each point started at the previous point's optimum, across the kill too.
    let mut by_index = records.clone();
    by_index.sort_by_key(|r| r["index"].as_u64());
    for pair in by_index.windows(2) {
        assert_eq!(pair[1]["start_theta_mm"], pair[0]["theta_mm"]);
        assert_eq!(pair[1]["warm_started"], true);
    }
    // A larger feasible set cannot cost mass: omega_high falling, mass non-increasing (issue #7;
    // each point starts at the previous optimum, which stays feasible as the bound relaxes).
    let mut by_omega: Vec<(f64, f64)> = records
        .iter()
        .map(|r| {
            (
                r["omega_high_hz"].as_f64().unwrap(),
                r["mass_kg"].as_f64().unwrap(),
            )
        })
        .collect();
    by_omega.sort_by(|a, b| b.0.total_cmp(&a.0));
    for pair in by_omega.windows(2) {
        assert!(
            pair[1].1 <= pair[0].1 * (1.0 + 1e-9),
            "mass rose from {} kg at {} Hz to {} kg at {} Hz",
            pair[0].1,
            pair[0].0,
            pair[1].1,
            pair[1].0
        );
    }
    // The design selection (issue 15): selection.json picks the lightest point whose channels
    // all reach the target with ||S|| <= 2 and a stable MIMO loop, recomputed here from the
    // records; the summary says what was picked (or that nothing qualifies).
    let selection: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("selection.json")).unwrap())
            .unwrap();
    let feasible = |r: &serde_json::Value| {
        let target = r["target_bandwidth_hz"].as_f64().unwrap();
        r["mimo_stable"] == true
            && r["channels"].as_object().unwrap().values().all(|c| {
                c["bandwidth_hz"].as_f64().unwrap() >= 0.999 * target
                    && c["max_sensitivity"].as_f64().unwrap() <= 2.0 + 1e-9
            })
    };
    let lightest = records
        .iter()
        .filter(|r| feasible(r))
        .map(|r| {
            (
                r["mass_kg"].as_f64().unwrap(),
                r["omega_high_hz"].as_f64().unwrap(),
            )
        })
        .min_by(|a, b| a.0.total_cmp(&b.0));
    match lightest {
        Some((_, omega)) => assert_eq!(selection["pick"]["omega_high_hz"], omega),
        None => assert!(selection["pick"].is_null(), "{selection}"),
    }
    assert_eq!(selection["points"].as_array().unwrap().len(), records.len());
    assert!(out.join("bandwidth-vs-mass.png").is_file());
    // Resuming a finished sweep computes nothing and leaves the results as they are.
    let again = sweep(&spec, &out, &["--resume"]);
    assert!(again.status.success());
    let stdout = String::from_utf8_lossy(&again.stdout);
    assert!(stdout.contains("0 point(s) computed"));
    assert!(stdout.contains("selection: "), "{stdout}");
    assert_eq!(lines(&results), after);
}
