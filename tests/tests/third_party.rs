//! Third-party FMUs: a corpus built in the test run with pythonfmu (PyPI, installed into the venv
//! by scripts/ensure-deps.sh) from small Python models (tests/fixtures/pythonfmu/), run by our importer and
//! master and by fmpy (the reference: `simulate_fmu` through scripts/fmpy_check.py,
//! `simulate_ssp` through scripts/fmpy_ssp.py), results equal to 1e-9.
//!
//! pythonfmu 0.7 FMUs have two traits a third-party corpus should have: a conformance gap (every
//! output is missing from ModelStructure/InitialUnknowns: `fmpy validate` reports it, fmpy's
//! simulation runs them) and a binary that calls the Python C API without linking libpython (it
//! expects a Python host). Both are run here as a user runs them: no LD_PRELOAD, nothing set.
//!
//! The corpus (tests/tests/common/pythonfmu.rs, models in tests/fixtures/pythonfmu/) is built
//! once per test binary.
//! fmpy and pythonfmu run in the Python named by `FMPY_PYTHON` (see tests/fmpy.rs);
//! `SKIP_FMPY=1` skips these tests with the other fmpy checks.

mod common;

use common::pythonfmu::{corpus, Corpus};
use common::{fixture, parse_csv, run_python, Scratch, Table};
use fmi_host::ssp::{
    write_ssd, Component, Connection, Connector, Kind, Parameter, ParameterValue, SignalType,
    SystemStructure, SSD_ENTRY,
};
use fmi_host::{write_zip_atomically, CosimSettings, Fmu, InputTable, Scheme, System};
use model_description::Rule;
use std::path::PathBuf;

/// Every column of `ours` equals `reference`'s to 1e-9 of the column's largest magnitude.
fn assert_same_tables(reference: &Table, ours: &Table, what: &str) {
    assert_eq!(reference.0, ours.0, "{what}: same columns");
    assert_eq!(reference.1.len(), ours.1.len(), "{what}: same rows");
    for column in 0..ours.0.len() {
        let scale = ours.1.iter().fold(0.0f64, |m, r| m.max(r[column].abs()));
        let worst = reference
            .1
            .iter()
            .zip(&ours.1)
            .map(|(a, b)| (a[column] - b[column]).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "{what} {}: max |fmpy - ours| = {worst:e} (scale {scale:e})",
            ours.0[column]
        );
        assert!(
            worst <= 1e-9 * scale,
            "{what} {}: max difference {worst:e} (scale {scale:e})",
            ours.0[column]
        );
    }
}

/// A force command that steps at 2 ms and again at 6 ms (piecewise constant in both importers:
/// values change only at repeated times, see scripts/fmpy_check.py).
const FORCE_CMD: &str =
    "time,force_cmd\n0,0\n0.002,0\n0.002,1.5\n0.006,1.5\n0.006,-0.5\n0.01,-0.5\n";

#[test]
fn each_corpus_fmu_runs_alone_as_in_fmpy_simulate_fmu() {
    let Some(corpus) = corpus() else { return };
    let scratch = Scratch::new();
    let input_path = scratch.dir.path().join("input.csv");
    std::fs::write(&input_path, FORCE_CMD).unwrap();
    let input = InputTable::parse_csv(FORCE_CMD).unwrap();
    let cases: [(&str, &[(&str, &str)]); 4] = [
        ("lag", &[("tau", "3e-4")]),
        ("lag", &[]),
        ("feedthrough", &[]),
        ("intbool", &[("percent", "80"), ("enabled", "true")]),
    ];
    for (name, parameters) in cases {
        let path = corpus.fmu(name);
        let out = scratch.dir.path().join(format!("{name}-fmpy.csv"));
        let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scripts/fmpy_check.py");
        let mut args: Vec<String> = [
            script.to_str().unwrap(),
            "simulate",
            path.to_str().unwrap(),
            "--stop-time",
            "0.01",
            "--step",
            "1e-4",
            "--input",
            input_path.to_str().unwrap(),
            "--output",
            out.to_str().unwrap(),
        ]
        .map(String::from)
        .to_vec();
        for (n, v) in parameters {
            args.push(format!("--param={n}={v}"));
        }
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        run_python(&corpus.python, &args);
        let fmpy = parse_csv(&std::fs::read_to_string(&out).unwrap());

        // What `optimizer simulate FMU --input ... --param ...` runs.
        let fmu = Fmu::open(path).unwrap();
        let settings = fmi_host::SimulationSettings {
            stop_time_s: 0.01,
            step_s: 1e-4,
            parameters: parameters
                .iter()
                .map(|(n, v)| (n.to_string(), v.to_string()))
                .collect(),
        };
        let ours = fmi_host::simulate(&fmu, &settings, Some(&input)).unwrap();
        let ours = parse_csv(&ours.to_csv());
        assert_same_tables(&fmpy, &ours, &format!("{name} {parameters:?}"));
        let force = ours.0.iter().position(|n| n == "force").unwrap();
        assert!(
            ours.1.iter().any(|r| r[force].abs() > 0.1),
            "{name}: the force follows the command"
        );
    }
}

/// The stage of the fixture with one corpus FMU per actuator: lag (twice, with different time
/// constants: one FMU file, two components), feed-through, integer/boolean drive.
fn corpus_system(corpus: &Corpus) -> (Vec<(String, Vec<u8>)>, SystemStructure) {
    let point = fixture();
    let stage = Scratch::fixture_entries();
    let drives = ["lag", "feedthrough", "intbool", "lag"];
    assert_eq!(point.n_actuators(), drives.len());
    let real = |name: String, kind: Kind| Connector {
        name,
        kind,
        signal_type: Some(SignalType::Real),
    };
    let connection = |a: (&str, &str), b: (&str, &str)| Connection {
        start_element: a.0.into(),
        start_connector: a.1.into(),
        end_element: b.0.into(),
        end_connector: b.1.into(),
    };
    let parameter = |component: &str, variable: &str, value| Parameter {
        component: component.into(),
        variable: variable.into(),
        value,
    };
    let mut system = SystemStructure {
        name: "stage-with-pythonfmu-drives".into(),
        stop_time_s: Some(0.005),
        start_time_s: Some(0.0),
        parameters: vec![
            parameter(
                "stage",
                "internal_actuation",
                ParameterValue::Boolean(false),
            ),
            parameter("stage", "setpoint.z", ParameterValue::Real(1e-6)),
            parameter("drive1", "tau", ParameterValue::Real(5e-5)),
            parameter("drive4", "tau", ParameterValue::Real(1e-4)),
            parameter("drive3", "percent", ParameterValue::Integer(90)),
            parameter("drive3", "enabled", ParameterValue::Boolean(true)),
        ],
        ..Default::default()
    };
    let mut stage_connectors = Vec::new();
    for (j, model) in drives.iter().enumerate() {
        let drive = format!("drive{}", j + 1);
        let (cmd, ext) = (
            format!("force_cmd[{}]", j + 1),
            format!("force_ext[{}]", j + 1),
        );
        stage_connectors.push(real(ext.clone(), Kind::Input));
        stage_connectors.push(real(cmd.clone(), Kind::Output));
        system.components.push(Component {
            name: drive.clone(),
            source: format!("resources/{model}.fmu"),
            connectors: vec![
                real("force_cmd".into(), Kind::Input),
                real("force".into(), Kind::Output),
            ],
        });
        system
            .connections
            .push(connection(("stage", &cmd), (&drive, "force_cmd")));
        system
            .connections
            .push(connection((&drive, "force"), ("stage", &ext)));
    }
    system.components.insert(
        0,
        Component {
            name: "stage".into(),
            source: "resources/stage.fmu".into(),
            connectors: stage_connectors,
        },
    );
    let mut entries = vec![
        (
            SSD_ENTRY.to_string(),
            write_ssd(&system, "tests").into_bytes(),
        ),
        ("resources/stage.fmu".to_string(), zip_bytes(&stage)),
    ];
    for model in ["lag", "feedthrough", "intbool"] {
        entries.push((
            format!("resources/{model}.fmu"),
            std::fs::read(corpus.fmu(model)).unwrap(),
        ));
    }
    (entries, system)
}

fn zip_bytes(entries: &[(String, Vec<u8>)]) -> Vec<u8> {
    let scratch = Scratch::new();
    let path = scratch.write("inner", entries);
    std::fs::read(path).unwrap()
}

#[test]
fn the_stage_with_pythonfmu_drives_runs_as_in_fmpy_simulate_ssp() {
    let Some(corpus) = corpus() else { return };
    assert!(
        std::env::var_os("LD_PRELOAD").is_none(),
        "this test shows that no LD_PRELOAD is needed: run it without one"
    );
    let scratch = Scratch::new();
    let ssp = scratch.dir.path().join("system.ssp");
    write_zip_atomically(&ssp, &corpus_system(corpus).0).unwrap();
    let (stop, step) = (0.005, 1e-5);
    let out = scratch.dir.path().join("fmpy.csv");
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scripts/fmpy_ssp.py");
    run_python(
        &corpus.python,
        &[
            script.to_str().unwrap(),
            ssp.to_str().unwrap(),
            "--stop-time",
            &stop.to_string(),
            "--step",
            &step.to_string(),
            "--output",
            out.to_str().unwrap(),
        ],
    );
    let fmpy = parse_csv(&std::fs::read_to_string(&out).unwrap());

    // What `optimizer cosim SYSTEM.ssp --scheme jacobi --no-initial-exchange` runs.
    let system = System::open(&ssp).unwrap();
    let warned: Vec<(String, Vec<&str>)> = system
        .warnings()
        .into_iter()
        .map(|(source, components, warnings)| {
            assert!(
                warnings
                    .iter()
                    .all(|w| w.rule == Rule::InitialUnknownsListed),
                "{warnings:?}"
            );
            (source, components)
        })
        .collect();
    assert_eq!(
        warned,
        [
            ("resources/lag.fmu".to_string(), vec!["drive1", "drive4"]),
            ("resources/feedthrough.fmu".to_string(), vec!["drive2"]),
            ("resources/intbool.fmu".to_string(), vec!["drive3"]),
        ],
        "warnings once per FMU file, the stage FMU has none"
    );
    let settings = CosimSettings::new(stop, step)
        .scheme(Scheme::Jacobi)
        .initial_exchange(false);
    let ours = system.simulate(&settings).unwrap();
    let (names, rows) = parse_csv(&ours.to_csv());
    // fmpy has no row for t = 0 (its rows are the results of each step).
    assert_same_tables(&fmpy, &(names, rows[1..].to_vec()), "SSP");
    for j in 1..=4 {
        let force = ours.column(&format!("drive{j}.force")).unwrap();
        assert!(force.iter().any(|f| f.abs() > 1e-3), "drive{j} acts");
    }
    let (_, library) = fmi_host::loaded_python_runtime().expect("libpython was loaded");
    assert!(
        library.to_string_lossy().contains("libpython3"),
        "{}",
        library.display()
    );
}

#[test]
fn strict_refuses_the_corpus_and_validate_fmu_fails_it_with_the_rule() {
    let Some(corpus) = corpus() else { return };
    let lag = corpus.fmu("lag");
    let refused = format!("{:#}", Fmu::open_checked(lag, true).err().unwrap());
    assert!(
        refused.contains("--strict") && refused.contains("[initial-unknowns-listed]"),
        "{refused}"
    );
    let lenient = Fmu::open(lag).unwrap();
    assert_eq!(lenient.warnings().len(), 1, "{:?}", lenient.warnings());

    let scratch = Scratch::new();
    let ssp = scratch.dir.path().join("system.ssp");
    write_zip_atomically(&ssp, &corpus_system(corpus).0).unwrap();
    let refused = format!("{:#}", System::open_checked(&ssp, true).err().unwrap());
    assert!(
        refused.contains("component \"drive1\"") && refused.contains("initial-unknowns-listed"),
        "{refused}"
    );

    for (name, path) in &corpus.fmus {
        let report = optimizer::validate_fmu(path, &optimizer::SteppingSettings::default());
        let text = report.to_text();
        assert!(!report.passed(), "{text}");
        assert_eq!(report.kind, optimizer::FmuKind::Other, "{name}");
        let check = |n: &str| report.checks.iter().find(|c| c.name == n).unwrap();
        let md = check("modelDescription");
        assert!(
            !md.passed
                && md
                    .detail
                    .contains("warning [initial-unknowns-listed]: variable \"force\""),
            "{text}"
        );
        // The warning fails the report; the binary and a short run are still checked.
        assert!(check("binary").passed && check("run").passed, "{text}");
        assert!(!text.contains("design.json"), "{text}");
    }
}

#[test]
fn our_own_fmus_are_warning_free() {
    use optimizer::cosim::example::{drive_binary, drive_fmu_entries, example_entries};
    let scratch = Scratch::new();
    let stage = scratch.export(&fixture(), "stage");
    let drive = scratch.write(
        "drive",
        &drive_fmu_entries(&drive_binary().unwrap()).unwrap(),
    );
    for path in [&stage, &drive] {
        let fmu = Fmu::open_checked(path, true).expect("strict accepts our FMUs");
        assert!(fmu.warnings().is_empty());
        assert_eq!(fmu.description().problems(), vec![]);
    }
    let ssp = scratch.dir.path().join("example.ssp");
    let options = optimizer::cosim::example::ExampleOptions::default();
    write_zip_atomically(&ssp, &example_entries(&fixture(), &options).unwrap()).unwrap();
    let system = System::open_checked(&ssp, true).expect("strict accepts the example");
    assert!(system.warnings().is_empty());
}

#[test]
fn validate_fmu_runs_the_general_checks_on_the_drive_fmu() {
    // Issue #29 row 6: the drive FMU of `cosim --example` has no design point, and needs none.
    use optimizer::cosim::example::{drive_binary, drive_fmu_entries};
    let scratch = Scratch::new();
    let drive = scratch.write(
        "drive",
        &drive_fmu_entries(&drive_binary().unwrap()).unwrap(),
    );
    let report = optimizer::validate_fmu(&drive, &optimizer::SteppingSettings::default());
    let text = report.to_text();
    assert!(report.passed(), "{text}");
    assert_eq!(report.kind, optimizer::FmuKind::Other);
    let names: Vec<&str> = report.checks.iter().map(|c| c.name).collect();
    assert_eq!(
        names,
        ["archive", "modelDescription", "binary", "run"],
        "{text}"
    );
    assert!(text.contains("(FMU: general FMI checks)"), "{text}");
    // A stage FMU that lost its design point is still checked as a stage FMU.
    let mut entries = Scratch::fixture_entries();
    entries.retain(|(name, _)| name != fmi_host::DESIGN_ENTRY);
    let stripped = scratch.write("stripped", &entries);
    let report = optimizer::validate_fmu(&stripped, &optimizer::SteppingSettings::default());
    assert_eq!(report.kind, optimizer::FmuKind::Stage);
    assert!(!report.passed());
    assert!(report.to_text().contains("missing resources/design.json"));
}

#[test]
fn a_directory_is_named_as_one_not_as_a_broken_fmu() {
    // Issue #29 row 11: `cosim DIR` said "is not an FMU".
    let scratch = Scratch::new();
    let dir = scratch.dir.path();
    let cosim = format!("{:#}", System::open(dir).err().unwrap());
    assert!(
        cosim.contains("is a directory; cosim runs an .ssp file") && cosim.contains("--example"),
        "{cosim}"
    );
    let simulate = format!("{:#}", Fmu::open(dir).err().unwrap());
    assert!(
        simulate.contains("is a directory, not an FMU file"),
        "{simulate}"
    );
}
