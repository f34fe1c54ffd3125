//! Helpers shared by the FMU tests: the hand-made fixture and FMUs exported from it.
#![allow(dead_code)]

use fmi_host::{write_zip_atomically, TempDir};
use fmu_stage::design_point::DesignPoint;
use optimizer::{fmu_binary, fmu_entries};
use std::path::PathBuf;

/// `tests/fixtures/design-point.json` (derived in tests/fixture.rs).
pub fn fixture() -> DesignPoint {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/design-point.json");
    DesignPoint::from_json(&std::fs::read_to_string(path).expect("fixture exists"))
        .expect("fixture is valid")
}

/// A temporary directory holding FMUs of design points; removed on drop.
pub struct Scratch {
    pub dir: TempDir,
}

impl Scratch {
    pub fn new() -> Scratch {
        Scratch {
            dir: TempDir::new("stage-fmu-test").expect("temporary directory"),
        }
    }

    /// Exports `point` as `<name>.fmu` in the scratch directory.
    pub fn export(&self, point: &DesignPoint, name: &str) -> PathBuf {
        let entries =
            fmu_entries(point, &fmu_binary().expect("FMU binary available")).expect("export");
        self.write(name, &entries)
    }

    /// Writes an archive of arbitrary entries (for corrupt-FMU tests).
    pub fn write(&self, name: &str, entries: &[(String, Vec<u8>)]) -> PathBuf {
        let path = self.dir.path().join(format!("{name}.fmu"));
        write_zip_atomically(&path, entries).expect("write fmu");
        path
    }

    /// The entries of the fixture's FMU, for tests that alter them.
    pub fn fixture_entries() -> Vec<(String, Vec<u8>)> {
        fmu_entries(&fixture(), &fmu_binary().expect("FMU binary available")).expect("export")
    }
}

/// The fixture with another controller sample time (for convergence tests).
pub fn fixture_with_sample_time(sample_time_s: f64) -> DesignPoint {
    let mut point = fixture();
    point.sample_time_s = sample_time_s;
    point
}

use fmi_host::Fmu;
use fmi_host::Instance;

/// Value references of `names`.
pub fn references(fmu: &Fmu, names: &[&str]) -> Vec<u32> {
    names
        .iter()
        .map(|n| fmu.variable(n).expect("variable exists").value_reference)
        .collect()
}

/// Every Real output's value reference, in model-description order.
pub fn output_references(fmu: &Fmu) -> Vec<u32> {
    fmu.variables_with(model_description::Causality::Output)
        .iter()
        .map(|v| v.value_reference)
        .collect()
}

/// An initialized instance with `setpoint.<channel> = amplitude` (others 0).
pub fn started(fmu: &Fmu, name: &str, channel: &str, amplitude: f64) -> Instance {
    let mut instance = fmu.instantiate(name).expect("instantiate");
    instance
        .enter_initialization(0.0, None)
        .expect("enter initialization");
    let setpoint = references(fmu, &[&format!("setpoint.{channel}")]);
    instance
        .set_real(&setpoint, &[amplitude])
        .expect("set setpoint");
    instance.exit_initialization().expect("exit initialization");
    instance
}

/// Steps `instance` through the communication points `points` (starting at points[0]) and
/// returns every output after each step.
pub fn step_through(fmu: &Fmu, instance: &mut Instance, points: &[f64]) -> Vec<Vec<f64>> {
    let outputs = output_references(fmu);
    let mut values = vec![0.0; outputs.len()];
    points
        .windows(2)
        .map(|w| {
            instance.do_step(w[0], w[1] - w[0]).expect("do step");
            instance
                .get_real(&outputs, &mut values)
                .expect("get outputs");
            values.clone()
        })
        .collect()
}

// ---- fmpy (shared by fmpy.rs and cosim_fmpy.rs) ----

use std::path::Path;
use std::process::Command;

/// The Python with fmpy, or `None` when the user explicitly skips (SKIP_FMPY=1).
pub fn fmpy_python() -> Option<PathBuf> {
    if std::env::var("SKIP_FMPY").as_deref() == Ok("1") {
        eprintln!("SKIP_FMPY=1: fmpy checks skipped");
        return None;
    }
    match std::env::var_os("FMPY_PYTHON") {
        Some(python) => Some(PathBuf::from(python)),
        None => panic!(
            "FMPY_PYTHON is not set. Run `bash scripts/ensure-deps.sh` (creates .venv with fmpy) and \
             `export FMPY_PYTHON=$PWD/.venv/bin/python`, or run scripts/test.sh; set SKIP_FMPY=1 to skip \
             the fmpy checks deliberately"
        ),
    }
}

pub fn run_python(python: &Path, args: &[&str]) -> String {
    let output = Command::new(python)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {} (FMPY_PYTHON): {e}", python.display()));
    let stdout = String::from_utf8_lossy(&output.stdout).into_owned();
    assert!(
        output.status.success(),
        "{} {args:?} failed:\n{stdout}\n{}",
        python.display(),
        String::from_utf8_lossy(&output.stderr)
    );
    stdout
}

/// `python -m fmpy validate FMU` prints "No problems found.".
pub fn assert_fmpy_validates(python: &Path, fmu: &Path) {
    let stdout = run_python(python, &["-m", "fmpy", "validate", fmu.to_str().unwrap()]);
    assert!(
        stdout.contains("No problems found."),
        "fmpy validate said:\n{stdout}"
    );
}

/// A CSV of numbers with a header line (the importers' result files).
pub fn parse_csv(text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = text.lines();
    let header = lines
        .next()
        .unwrap()
        .split(',')
        .map(str::to_string)
        .collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    (header, rows)
}

/// A CSV table: column names and rows.
pub type Table = (Vec<String>, Vec<Vec<f64>>);

/// The FMU at `fmu_path` simulated with the setpoint table `input` (CSV) for 20 ms at 0.1 ms
/// communication steps, by fmpy (scripts/fmpy_check.py) and by the Rust importer: (fmpy, ours).
pub fn fmpy_and_rust_tables(
    python: &Path,
    fmu_path: &Path,
    input: &str,
    dir: &Path,
) -> (Table, Table) {
    let input_path = dir.join("input.csv");
    std::fs::write(&input_path, input).unwrap();
    let fmpy_out = dir.join("fmpy.csv");
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scripts/fmpy_check.py");
    run_python(
        python,
        &[
            script.to_str().unwrap(),
            "simulate",
            fmu_path.to_str().unwrap(),
            "--stop-time",
            "0.02",
            "--step",
            "0.0001",
            "--input",
            input_path.to_str().unwrap(),
            "--output",
            fmpy_out.to_str().unwrap(),
        ],
    );
    let fmpy = parse_csv(&std::fs::read_to_string(&fmpy_out).unwrap());
    let fmu = Fmu::open(fmu_path).unwrap();
    let settings = fmi_host::SimulationSettings {
        stop_time_s: 0.02,
        step_s: 1e-4,
        parameters: Vec::new(),
    };
    let ours = fmi_host::simulate(
        &fmu,
        &settings,
        Some(&fmi_host::InputTable::parse_csv(input).unwrap()),
    )
    .unwrap();
    (fmpy, parse_csv(&ours.to_csv()))
}
pub mod pythonfmu;
