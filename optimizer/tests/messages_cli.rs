//! What a user sees when a command is given a plausible mistake, and what it says when it
//! succeeds (issue #29): each test checks the message itself, not only the exit status.

mod common;
use common::{optimizer, stderr, stdout};

use std::path::{Path, PathBuf};

/// The design point every FMU test uses (tests/fixtures, written by the tests crate).
fn fixture() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/fixtures/design-point.json")
}

fn scratch(name: &str) -> PathBuf {
    common::scratch("messages", name)
}

fn s(path: &Path) -> &str {
    path.to_str().unwrap()
}

/// The fixture's FMU in `dir`, through `export-fmu`, which reports what it wrote.
fn exported(dir: &Path) -> PathBuf {
    let fmu = dir.join("stage.fmu");
    let out = optimizer(&["export-fmu", s(&fixture()), "-o", s(&fmu)]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(
        stdout(&out).trim(),
        format!(
            "wrote {} (stage \"hand-made rigid 3-DOF stage with one 40 Hz saddle mode\": 4 modes, 4 channels, 4 actuators, 4 sensors)",
            fmu.display()
        )
    );
    fmu
}

#[test]
fn export_fmu_names_what_it_wrote_and_what_it_was_given_instead_of_a_design_point() {
    let dir = scratch("export");
    let fmu = exported(&dir);
    // A control report next to a design point: the message names the file to pass.
    let control = dir.join("control.json");
    std::fs::write(&control, r#"{"channels": {}, "mimo_stable": true}"#).unwrap();
    std::fs::copy(fixture(), dir.join("design-point.json")).unwrap();
    let out = optimizer(&["export-fmu", s(&control), "-o", s(&dir.join("x.fmu"))]);
    assert!(!out.status.success());
    assert_eq!(
        stderr(&out).trim(),
        format!(
            "error: {} is a control report (control.json), not a design point; pass {}",
            control.display(),
            dir.join("design-point.json").display()
        )
    );
    // An FMU where the design point belongs.
    let out = optimizer(&["export-fmu", s(&fmu), "-o", s(&dir.join("y.fmu"))]);
    assert!(
        stderr(&out).contains("is a zip archive (an FMU or an SSP), not a design point"),
        "{}",
        stderr(&out)
    );
    // No source at all: clap names both.
    let out = optimizer(&["export-fmu", "-o", "x.fmu"]);
    assert!(
        stderr(&out).contains("<DESIGN|--modes <MODES>>"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn output_into_a_missing_folder_names_the_folder() {
    let dir = scratch("nodir");
    let fmu = exported(&dir);
    let missing = dir.join("nodir");
    let out = optimizer(&["export-fmu", s(&fixture()), "-o", s(&missing.join("x.fmu"))]);
    let expected = |file: &str| {
        format!(
            "error: cannot write {}: the folder {} does not exist (create it first, or choose \
             another path)",
            missing.join(file).display(),
            missing.display()
        )
    };
    assert_eq!(stderr(&out).trim(), expected("x.fmu"));
    let csv = missing.join("x.csv");
    let out = optimizer(&[
        "simulate",
        s(&fmu),
        "--stop-time",
        "0.001",
        "--step",
        "1e-4",
        "--output",
        s(&csv),
    ]);
    assert_eq!(stderr(&out).trim(), expected("x.csv"));
    assert!(!missing.exists(), "no folder is created");
}

#[test]
fn a_negative_step_gets_a_range_error_and_times_print_as_decimals() {
    let dir = scratch("step");
    let fmu = exported(&dir);
    let out = optimizer(&[
        "simulate",
        s(&fmu),
        "--stop-time",
        "0.01",
        "--step",
        "-1e-4",
    ]);
    assert_eq!(
        stderr(&out).trim(),
        "error: --step -0.0001: the communication step must be a positive number of seconds"
    );
    let out = optimizer(&["simulate", s(&fmu), "--stop-time", "0.01", "--step", "1e-3"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let times: Vec<String> = stdout(&out)
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().to_string())
        .collect();
    // 9 * 0.001 is 0.009000000000000001 in binary floating point; the CSV says what was meant.
    assert_eq!(
        times,
        [
            "0", "0.001", "0.002", "0.003", "0.004", "0.005", "0.006", "0.007", "0.008", "0.009",
            "0.01"
        ]
    );
}

#[test]
fn place_and_control_without_a_source_name_both_flags() {
    for command in ["place", "control"] {
        let out = optimizer(&[command]);
        assert!(!out.status.success(), "{command}");
        assert!(
            stderr(&out).contains("<--spec <SPEC>|--modes <MODES>>"),
            "{command}: {}",
            stderr(&out)
        );
    }
}

#[test]
fn modes_plot_at_a_file_says_it_names_a_folder() {
    let dir = scratch("plot");
    let file = dir.join("pictures");
    std::fs::write(&file, "").unwrap();
    let spec = format!("{}/specs/case1-proposed.toml", env!("CARGO_MANIFEST_DIR"));
    let out = optimizer(&["modes", "--spec", &spec, "--plot", s(&file)]);
    assert_eq!(
        stderr(&out).trim(),
        format!(
            "error: --plot {}: that is a file; --plot names a folder for the mode pictures \
             (flex01.png, flex02.png, ...), created when missing",
            file.display()
        )
    );
}

#[test]
fn cosim_refuses_a_step_beyond_the_stop_time_and_warns_when_the_step_detunes_the_loop() {
    let dir = scratch("cosim");
    let out = optimizer(&["cosim", "--example", s(&dir), "--design", s(&fixture())]);
    assert!(out.status.success(), "{}", stderr(&out));
    let (ssp, csv) = (dir.join("system.ssp"), dir.join("c.csv"));
    let run = |extra: &[&str]| {
        let mut args = vec!["cosim", s(&ssp), "--output", s(&csv)];
        args.extend_from_slice(extra);
        optimizer(&args)
    };
    let out = run(&["--step", "-1e-4"]);
    assert_eq!(
        stderr(&out).trim(),
        "error: --step -0.0001: the communication step must be a positive number of seconds"
    );
    let out = run(&["--step", "0.1", "--stop-time", "0.01"]);
    assert_eq!(
        stderr(&out).trim(),
        "error: --step 0.1 s is longer than the stop time 0.01 s: the co-simulation would \
         exchange no signal before it ends (use a step of at most 0.01 s)"
    );
    // At the FMUs' default step the coupled loop follows the monolithic reference: no warning.
    let out = run(&[]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert!(!stderr(&out).contains("warning"), "{}", stderr(&out));
    // A step ten controller ticks long detunes the loop: both warnings, the run still writes.
    let out = run(&["--step", "5e-4"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let err = stderr(&out);
    assert!(
        err.contains("warning: --step 0.0005 s is above the FMUs' default step"),
        "{err}"
    );
    assert!(
        err.contains("warning: with a communication step of 0.0005 s the co-simulation ends at stage.position.z ="),
        "{err}"
    );
    assert!(err.contains("the monolithic reference"), "{err}");
    // The positions recorded for the check stay out of the CSV unless asked for.
    let header = std::fs::read_to_string(dir.join("c.csv")).unwrap();
    assert!(!header.lines().next().unwrap().contains("stage.position.z"));
}

/// case1-proposed under another name in `dir/file`: `name = "..."`, or no name at all.
fn renamed_spec(dir: &Path, file: &str, name: Option<&str>) -> PathBuf {
    let spec = format!("{}/specs/case1-proposed.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(spec).unwrap();
    let line = match name {
        Some(n) => format!("name = \"{n}\""),
        None => String::new(),
    };
    let text = text.replace("name = \"case1-proposed\"", &line);
    assert!(
        !text.contains("case1-proposed\""),
        "the spec's name line moved"
    );
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    path
}

#[test]
fn the_spec_name_names_the_design_point_the_fmu_and_the_reports() {
    let dir = scratch("names");
    let spec = renamed_spec(&dir, "my.toml", Some("my-steel-250"));
    let out_dir = dir.join("control");
    let out = optimizer(&["control", "--spec", s(&spec), "--out", s(&out_dir)]);
    assert!(out.status.success(), "{}", stderr(&out));
    let design = out_dir.join("design-point.json");
    let point: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&design).unwrap()).unwrap();
    assert_eq!(point["name"], "my-steel-250");
    let fmu = dir.join("my.fmu");
    let out = optimizer(&["export-fmu", s(&design), "-o", s(&fmu)]);
    assert!(
        stdout(&out).starts_with(&format!(
            "wrote {} (stage \"my-steel-250\": ",
            fmu.display()
        )),
        "{}",
        stdout(&out)
    );
    // Without a name the file's stem names the design.
    let unnamed = renamed_spec(&dir, "plain-steel.toml", None);
    let out = optimizer(&["modes", "--spec", s(&unnamed), "--json"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["spec"], "plain-steel");
}

#[test]
fn a_modulus_in_gpa_is_named_as_the_unit_slip_before_any_fe_work() {
    let dir = scratch("material");
    let spec = format!("{}/specs/case1-proposed.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(spec).unwrap();
    for (written, slip, write) in [
        (
            "e_pa = 210",
            "it looks like GPa",
            "write material.e_pa = 2.1e11",
        ),
        (
            "e_pa = 210e6",
            "an exponent slip (e6 for e9)",
            "write material.e_pa = 2.1e11",
        ),
    ] {
        let path = dir.join("slip.toml");
        std::fs::write(&path, text.replace("e_pa = 68.9e9", written)).unwrap();
        let out = optimizer(&["modes", "--spec", s(&path)]);
        assert!(!out.status.success());
        let err = stderr(&out);
        assert!(
            err.contains("material.e_pa = ") && err.contains(slip) && err.contains(write),
            "{written}: {err}"
        );
    }
}

#[test]
fn study_without_a_source_names_every_way_to_give_one() {
    let out = optimizer(&["study"]);
    assert!(!out.status.success());
    assert_eq!(
        stderr(&out).trim(),
        "error: study needs a source: case1 or case2 (the paper's case studies), a study TOML \
         file naming two specs (e.g. optimizer/specs/case1-study.toml), or --modes FILE (a modal \
         model of an external FE tool: .toml, .frd or .vtu)"
    );
}

#[test]
fn control_compare_with_a_control_report_names_it_and_what_compare_expects() {
    let dir = scratch("compare");
    let control = dir.join("control.json");
    std::fs::write(&control, r#"{"channels": {}, "mimo_stable": true}"#).unwrap();
    std::fs::copy(fixture(), dir.join("design-point.json")).unwrap();
    let spec = format!("{}/specs/case1-proposed.toml", env!("CARGO_MANIFEST_DIR"));
    let out_dir = dir.join("out");
    let args = ["control", "--spec", &spec, "--out", s(&out_dir)];
    let out = optimizer(&[&args[..], &["--compare", s(&control)]].concat());
    assert!(!out.status.success());
    assert_eq!(
        stderr(&out).trim(),
        format!(
            "error: --compare expects the design point (design-point.json) of the design to \
             overlay: {} is a control report (control.json), not a design point; pass {}",
            control.display(),
            dir.join("design-point.json").display()
        )
    );
    // Refused before any work: nothing was written.
    assert!(!out_dir.exists());
}

#[test]
fn validate_fmu_help_says_what_it_checks_and_what_it_takes() {
    let out = optimizer(&["validate-fmu", "--help"]);
    assert!(out.status.success(), "{}", stderr(&out));
    let help = stdout(&out);
    for needle in [
        "Check an FMU",
        "Every FMI 2.0 Co-Simulation FMU gets the general checks",
        "A stage FMU (written by `export-fmu`",
        "any other FMU a short run",
        "The FMU to check (.fmu)",
        "--mimo-max-sensitivity",
        "--json",
    ] {
        assert!(help.contains(needle), "{needle:?} not in:\n{help}");
    }
}
