//! Broken FMUs and misuse give clear errors naming the problem, never a crash.

mod common;

use common::{fixture, Scratch};
use fmi_host::Binary;
use fmi_host::Fmu;
use fmi_host::{binary_entry, DESIGN_ENTRY, MODEL_DESCRIPTION};
use fmi_host::{simulate, InputTable, SimulationSettings};
use optimizer::{validate_fmu, SteppingSettings};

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
    assert!(
        message.contains("is not an input of the FMU (causality Output)"),
        "{message}"
    );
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
    optimizer::export_fmu(&design, &out).unwrap();
    // validate-fmu: a good FMU passes every check, a broken one fails naming the archive (the
    // command turns a failed report into exit 1, `optimizer/src/commands/validate_fmu.rs`).
    let settings = optimizer::SteppingSettings::default();
    let report = optimizer::validate_fmu(&out, &settings);
    assert!(report.passed(), "{}", report.to_text());
    let junk = scratch.dir.path().join("junk.fmu");
    std::fs::write(&junk, b"junk").unwrap();
    let report = optimizer::validate_fmu(&junk, &settings);
    let text = report.to_text();
    assert!(
        !report.passed() && text.contains("[FAIL] archive"),
        "{text}"
    );
    // export-fmu: the output must be a .fmu; a broken design point is named.
    let message = format!(
        "{:#}",
        optimizer::export_fmu(&design, &scratch.dir.path().join("x.zip")).unwrap_err()
    );
    assert!(message.contains("must end in .fmu"), "{message}");
    let mut broken = fixture();
    broken.t_u.pop();
    std::fs::write(&design, broken.to_json()).unwrap();
    let message = format!("{:#}", optimizer::export_fmu(&design, &out).unwrap_err());
    assert!(message.contains("t_u"), "{message}");
}

/// The fixture's entries with `resources/design.json` replaced by `text`.
fn with_design_text(text: String) -> Vec<(String, Vec<u8>)> {
    let mut entries = Scratch::fixture_entries();
    for (name, bytes) in entries.iter_mut() {
        if name == DESIGN_ENTRY {
            *bytes = text.clone().into_bytes();
        }
    }
    entries
}

// Issue 17 items 1 and 3: an FMU carrying a design point with too many modes (10^6 aborted
// validate-fmu) or sample_time_s = 1e-12 (minutes in validate-fmu and simulate) now fails the
// design point check at once, before any extraction or stepping.
#[test]
fn design_points_past_the_resource_limits_fail_validation_quickly() {
    let scratch = Scratch::new();
    let limit = design_point::MAX_MODES;
    let mut many: serde_json::Value = serde_json::from_str(&fixture().to_json()).unwrap();
    let last = many["modes"].as_array().unwrap().last().unwrap().clone();
    many["modes"] = serde_json::Value::Array(vec![last; limit + 1]);
    let mut tiny = fixture();
    tiny.sample_time_s = 1e-12;
    for (name, text, needle) in [
        ("many-modes", many.to_string(), "MAX_MODES"),
        ("tiny-ts", tiny.to_json(), "MIN_SAMPLE_TIME_S"),
    ] {
        let path = scratch.write(name, &with_design_text(text));
        let started = std::time::Instant::now();
        let report = validate_fmu(&path, &SteppingSettings::default());
        assert!(started.elapsed().as_secs_f64() < 10.0, "{name}");
        let check = report
            .checks
            .iter()
            .find(|c| c.name == "design point")
            .unwrap();
        assert!(!check.passed && check.detail.contains(needle), "{check:?}");
        // The FMU itself refuses to instantiate it, so simulate fails too.
        let fmu = Fmu::open(&path).unwrap();
        let settings = SimulationSettings {
            stop_time_s: 0.01,
            step_s: 1e-3,
            parameters: Vec::new(),
        };
        let err = format!("{:#}", simulate(&fmu, &settings, None).unwrap_err());
        assert!(err.contains(needle), "{name}: {err}");
    }
}

// Issue 17 item 6: simulate ran FMUs that validate-fmu rejects (fmiVersion="1.0", a duplicate
// value reference). Opening an FMU runs the same model-description checks now.
#[test]
fn simulate_refuses_model_descriptions_that_validation_refuses() {
    let scratch = Scratch::new();
    let xml_of = |entries: &[(String, Vec<u8>)]| {
        let (_, bytes) = entries
            .iter()
            .find(|(n, _)| n == MODEL_DESCRIPTION)
            .unwrap();
        String::from_utf8(bytes.clone()).unwrap()
    };
    let entries = Scratch::fixture_entries();
    let xml = xml_of(&entries);
    assert!(xml.contains("fmiVersion=\"2.0\"") && xml.contains("valueReference=\"1\""));
    for (name, patched) in [
        (
            "fmi-1",
            xml.replacen("fmiVersion=\"2.0\"", "fmiVersion=\"1.0\"", 1),
        ),
        (
            "duplicate-vr",
            xml.replacen("valueReference=\"1\"", "valueReference=\"0\"", 1),
        ),
    ] {
        let mut altered = entries.clone();
        for (entry, bytes) in altered.iter_mut() {
            if entry == MODEL_DESCRIPTION {
                *bytes = patched.clone().into_bytes();
            }
        }
        let path = scratch.write(name, &altered);
        let message = open_error(&path);
        assert!(
            message.contains("model description") && message.contains("invalid"),
            "{name}: {message}"
        );
        assert!(!validate_fmu(&path, &SteppingSettings::default()).passed());
    }
}

// Issue 17 item 5, end to end: a symlinked binary was loaded (its constructor ran) and a
// symlinked design.json read an outside file; both are refused by validate-fmu and simulate.
#[test]
fn symlink_entries_are_refused_by_validate_and_simulate() {
    use std::io::Write;
    let scratch = Scratch::new();
    let entries = Scratch::fixture_entries();
    for link in [binary_entry("stage"), DESIGN_ENTRY.to_string()] {
        let path = scratch.dir.path().join("link.fmu");
        let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
        let options = zip::write::SimpleFileOptions::default();
        for (name, bytes) in &entries {
            if *name == link {
                zip.add_symlink(name.as_str(), "/etc/passwd", options)
                    .unwrap();
            } else {
                zip.start_file(name.as_str(), options).unwrap();
                zip.write_all(bytes).unwrap();
            }
        }
        zip.finish().unwrap();
        let message = open_error(&path);
        assert!(message.contains("symbolic link"), "{link}: {message}");
        let report = validate_fmu(&path, &SteppingSettings::default());
        assert!(!report.passed(), "{link}");
        assert!(
            report.to_text().contains("symbolic link"),
            "{}",
            report.to_text()
        );
    }
}

// Issue 17 item 7: export-fmu wrote FMUs its own validation refuses.
#[test]
fn export_refuses_design_points_validation_would_refuse() {
    let binary = optimizer::fmu_binary().unwrap();
    let mut renamed = fixture();
    renamed.channels[0].name = "zz".into();
    let mut doubled = fixture();
    doubled.channels[3].mode = 2;
    let mut damped = fixture();
    damped.modes[3].zeta = 1e6;
    let mut fast = fixture();
    fast.modes[3].omega_rad_s = 1e12;
    for (name, point, needle) in [
        ("zz", renamed, "rigid channel is named"),
        ("two channels", doubled, "one channel per mode"),
        ("zeta", damped, "MAX_ZETA"),
        ("omega", fast, "MAX_OMEGA_RAD_S"),
    ] {
        let err = optimizer::fmu_entries(&point, &binary)
            .err()
            .unwrap_or_else(|| panic!("{name} exported"))
            .to_string();
        assert!(err.contains(needle), "{name}: {err}");
    }
}
