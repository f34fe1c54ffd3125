//! Broken FMUs and misuse give clear errors naming the problem, never a crash.

mod common;

use common::{fixture, Scratch};
use fmi_host::archive::{binary_entry, DESIGN_ENTRY, MODEL_DESCRIPTION};
use fmi_host::binary::Binary;
use fmi_host::import::Fmu;
use fmi_host::simulate::{simulate, InputTable, SimulationSettings};
use optimizer::validation::{validate_fmu, SteppingSettings};

fn open_error(path: &std::path::Path) -> String {
    format!("{:#}", Fmu::open(path).err().expect("opening must fail"))
}

fn without(entries: &[(String, Vec<u8>)], name: &str) -> Vec<(String, Vec<u8>)> {
    entries.iter().filter(|(n, _)| n != name).cloned().collect()
}

#[test]
fn a_file_that_is_no_zip_is_refused() {
    let scratch = Scratch::new();
    let path = scratch.dir.path().join("garbage.fmu");
    std::fs::write(&path, b"PK\x03\x04 this is not really a zip").unwrap();
    assert!(open_error(&path).contains("is not an FMU: not a readable zip archive"));
    let report = validate_fmu(&path, &SteppingSettings::default());
    assert!(!report.passed());
    assert!(report.to_text().contains("FAIL"));
}

#[test]
fn a_truncated_fmu_is_refused() {
    let scratch = Scratch::new();
    let good = scratch.export(&fixture(), "good");
    let bytes = std::fs::read(&good).unwrap();
    let cut = scratch.dir.path().join("cut.fmu");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    assert!(open_error(&cut).contains("not a readable zip archive"));
}

#[test]
fn missing_entries_are_named() {
    let scratch = Scratch::new();
    let entries = Scratch::fixture_entries();
    let no_md = scratch.write("no-md", &without(&entries, MODEL_DESCRIPTION));
    assert!(
        open_error(&no_md).contains("has no modelDescription.xml"),
        "{}",
        open_error(&no_md)
    );
    let binary = binary_entry("stage");
    let no_binary = scratch.write("no-binary", &without(&entries, &binary));
    let message = open_error(&no_binary);
    assert!(
        message.contains("has no binaries/linux64/") && message.contains(".so"),
        "{message}"
    );
    let no_design = scratch.write("no-design", &without(&entries, DESIGN_ENTRY));
    let report = validate_fmu(&no_design, &SteppingSettings::default());
    assert!(!report.passed());
    let archive = report.checks.iter().find(|c| c.name == "archive").unwrap();
    assert!(
        !archive.passed && archive.detail.contains(DESIGN_ENTRY),
        "{archive:?}"
    );
}

#[test]
fn a_guid_that_does_not_match_the_design_point_fails_validation() {
    let scratch = Scratch::new();
    let mut entries = Scratch::fixture_entries();
    let mut other = fixture();
    other.channels[0].controller.kp *= 1.5;
    for (name, bytes) in entries.iter_mut() {
        if name == DESIGN_ENTRY {
            *bytes = other.to_json().into_bytes();
        }
    }
    let path = scratch.write("swapped-design", &entries);
    let report = validate_fmu(&path, &SteppingSettings::default());
    let guid = report.checks.iter().find(|c| c.name == "GUID").unwrap();
    assert!(
        !guid.passed && guid.detail.contains("resources/design.json gives"),
        "{guid:?}"
    );
    assert!(!report.passed());
}

#[test]
fn a_wrong_guid_at_instantiation_is_refused_by_the_fmu() {
    let scratch = Scratch::new();
    let fmu = Fmu::open(&scratch.export(&fixture(), "stage")).unwrap();
    let message = format!(
        "{:#}",
        fmu.instantiate_with_guid("wrong", "{00000000-0000-0000-0000-000000000000}")
            .err()
            .unwrap()
    );
    assert!(message.contains("fmi2Instantiate"), "{message}");
}

#[test]
fn a_binary_missing_an_fmi_function_is_refused_by_name() {
    // libm is a shared library without any fmi2 function.
    let message = Binary::load(std::path::Path::new("libm.so.6"))
        .err()
        .unwrap()
        .to_string();
    assert!(
        message.contains("does not export fmi2GetTypesPlatform"),
        "{message}"
    );
}

#[test]
fn a_binary_the_loader_refuses_carries_the_loader_reason() {
    // The loader's own text (glibc: "<path>: invalid ELF header") is the error's source, so the
    // CLI's `{:#}` shows why, not just "dlopen failed".
    let scratch = Scratch::new();
    let path = scratch.dir.path().join("junk.so");
    std::fs::write(&path, b"not a shared library").unwrap();
    let error = Binary::load(&path).err().unwrap();
    let reason = std::error::Error::source(&error)
        .and_then(std::error::Error::source)
        .map(|s| s.to_string())
        .unwrap_or_default();
    assert!(reason.contains("junk.so"), "{error:?}");
    let shown = format!("{:#}", anyhow::Error::from(error));
    assert!(
        shown.contains("dlopen failed: ") && shown.contains("junk.so"),
        "{shown}"
    );
}

#[test]
fn unknown_input_names_are_refused() {
    let scratch = Scratch::new();
    let fmu = Fmu::open(&scratch.export(&fixture(), "stage")).unwrap();
    let table = InputTable::parse_csv("time,setpoint.w\n0,1\n").unwrap();
    let settings = SimulationSettings {
        stop_time_s: 1e-3,
        step_s: 1e-4,
        parameters: Vec::new(),
    };
    let message = format!("{:#}", simulate(&fmu, &settings, Some(&table)).unwrap_err());
    assert!(
        message.contains("setpoint.w") && message.contains("has no variable"),
        "{message}"
    );
    let output_as_input = InputTable::parse_csv("time,position.z\n0,1\n").unwrap();
    let message = format!(
        "{:#}",
        simulate(&fmu, &settings, Some(&output_as_input)).unwrap_err()
    );
    assert!(message.contains("is not a Real input"), "{message}");
    let bad_param = SimulationSettings {
        parameters: vec![("internal_actuation".into(), "maybe".into())],
        ..settings
    };
    let message = format!("{:#}", simulate(&fmu, &bad_param, None).unwrap_err());
    assert!(message.contains("use true/false"), "{message}");
}

#[test]
fn export_and_validate_cli_report_failures() {
    let scratch = Scratch::new();
    let design = scratch.dir.path().join("design.json");
    std::fs::write(&design, fixture().to_json()).unwrap();
    let out = scratch.dir.path().join("stage.fmu");
    optimizer::export::export_fmu(&design, &out).unwrap();
    // validate-fmu: success returns Ok (exit 0), a broken FMU an error (exit 1).
    optimizer::validation::run_cli(&out, true).unwrap();
    let junk = scratch.dir.path().join("junk.fmu");
    std::fs::write(&junk, b"junk").unwrap();
    let message = format!(
        "{:#}",
        optimizer::validation::run_cli(&junk, false).unwrap_err()
    );
    assert!(message.contains("failed validation"), "{message}");
    // export-fmu: the output must be a .fmu; a broken design point is named.
    let message = format!(
        "{:#}",
        optimizer::export::export_fmu(&design, &scratch.dir.path().join("x.zip")).unwrap_err()
    );
    assert!(message.contains("must end in .fmu"), "{message}");
    let mut broken = fixture();
    broken.t_u.pop();
    std::fs::write(&design, broken.to_json()).unwrap();
    let message = format!(
        "{:#}",
        optimizer::export::export_fmu(&design, &out).unwrap_err()
    );
    assert!(message.contains("t_u"), "{message}");
}
