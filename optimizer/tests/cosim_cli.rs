//! `optimizer cosim` end to end through the binary: the example system is written, runs with
//! either scheme and writes the CSV; bad arguments are clear errors.

mod common;
use common::{optimizer, stderr, stdout};

use std::path::{Path, PathBuf};

fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/design-point.json")
}

#[test]
fn example_is_written_and_runs_with_both_schemes() {
    let dir = fmi_host::TempDir::new("cosim-cli").unwrap();
    let out = dir.path().to_str().unwrap();
    let design = fixture();
    let written = optimizer(&[
        "cosim",
        "--example",
        out,
        "--design",
        design.to_str().unwrap(),
        "--bandwidth",
        "500",
    ]);
    assert!(written.status.success(), "{}", stderr(&written));
    let ssp = dir.path().join("system.ssp");
    assert!(stdout(&written).contains("4 drives"));
    for (scheme, extra) in [
        ("jacobi", vec![]),
        (
            "gauss-seidel",
            vec!["--order", "drive1,drive2,drive3,drive4,stage"],
        ),
    ] {
        let csv = dir.path().join(format!("{scheme}.csv"));
        let mut args = vec![
            "cosim",
            ssp.to_str().unwrap(),
            "--stop-time",
            "0.002",
            "--step",
            "1e-5",
            "--scheme",
            scheme,
            "--record",
            "stage.position.z",
            "--output",
            csv.to_str().unwrap(),
        ];
        args.extend(extra);
        let run = optimizer(&args);
        assert!(run.status.success(), "{scheme}: {}", stderr(&run));
        assert!(
            stderr(&run).contains("13 signals x 201 points"),
            "{}",
            stderr(&run)
        );
        let table = std::fs::read_to_string(&csv).unwrap();
        let header = table.lines().next().unwrap();
        assert!(
            header.starts_with("time,stage.force_cmd[1],stage.velocity[1],drive1.force,"),
            "{header}"
        );
        assert!(
            header.ends_with(",drive4.force,stage.position.z"),
            "{header}"
        );
        assert_eq!(table.lines().count(), 202);
        // The z step moves the stage up within 2 ms.
        let last = table.lines().last().unwrap();
        let z: f64 = last.rsplit(',').next().unwrap().parse().unwrap();
        assert!(z > 1e-8, "{scheme}: z = {z}");
    }
    let bad = optimizer(&[
        "cosim",
        ssp.to_str().unwrap(),
        "--scheme",
        "gauss-seidel",
        "--order",
        "stage,drive7",
    ]);
    assert!(!bad.status.success());
    assert!(
        stderr(&bad).contains("there is no component named \"drive7\""),
        "{}",
        stderr(&bad)
    );
}
