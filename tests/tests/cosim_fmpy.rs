//! External checks of the co-simulation with fmpy (PyPI): `fmpy validate` accepts the drive FMU,
//! and fmpy's SSP master (`fmpy.ssp.simulation.simulate_ssp`, Jacobi) run on the example `.ssp`
//! gives the same signals as `optimizer::cosim` with the same scheme and step.
//!
//! fmpy runs in the Python named by `FMPY_PYTHON` (see tests/fmpy.rs); `SKIP_FMPY=1` skips.

mod common;

use common::{assert_fmpy_validates, fixture, fmpy_python, parse_csv, run_python, Scratch};
use fmi_host::write_zip_atomically;
use fmi_host::{CosimSettings, Scheme, System};
use optimizer::cosim::example::{drive_binary, drive_fmu_entries, example_entries, ExampleOptions};
use std::path::PathBuf;

#[test]
fn fmpy_validate_accepts_the_drive_fmu() {
    let Some(python) = fmpy_python() else { return };
    let scratch = Scratch::new();
    let path = scratch.write(
        "drive",
        &drive_fmu_entries(&drive_binary().unwrap()).unwrap(),
    );
    assert_fmpy_validates(&python, &path);
}

#[test]
fn fmpy_simulate_ssp_equals_our_jacobi_master() {
    let Some(python) = fmpy_python() else { return };
    let scratch = Scratch::new();
    let ssp = scratch.dir.path().join("system.ssp");
    let options = ExampleOptions::default();
    write_zip_atomically(&ssp, &example_entries(&fixture(), &options).unwrap()).unwrap();
    let (stop, step) = (0.005, 1e-5);
    let out = scratch.dir.path().join("fmpy.csv");
    let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../scripts/fmpy_ssp.py");
    run_python(
        &python,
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
    let (fmpy_names, fmpy_rows) = parse_csv(&std::fs::read_to_string(&out).unwrap());

    // fmpy's scheme: Jacobi, every signal 0 until the first exchange after the first step.
    let settings = CosimSettings::new(stop, step)
        .scheme(Scheme::Jacobi)
        .initial_exchange(false);
    let ours = System::open(&ssp).unwrap().simulate(&settings).unwrap();
    let (our_names, our_rows) = parse_csv(&ours.to_csv());
    assert_eq!(fmpy_names, our_names, "same signals in the same order");
    // fmpy has no row for t = 0 (its rows are the results of each step).
    let our_rows = &our_rows[1..];
    assert_eq!(fmpy_rows.len(), our_rows.len());
    for column in 1..our_names.len() {
        let scale = our_rows.iter().fold(0.0f64, |m, r| m.max(r[column].abs()));
        let worst = fmpy_rows
            .iter()
            .zip(our_rows)
            .map(|(a, b)| {
                assert!((a[0] - b[0]).abs() < 1e-12, "time {} vs {}", a[0], b[0]);
                (a[column] - b[column]).abs()
            })
            .fold(0.0, f64::max);
        // Same binaries, same scheme; fmpy accumulates its time (t += h), which moves the
        // stage's intra-sample plant steps by ulps: agreement to ~1e-12 relative, 1e-9 allowed.
        eprintln!(
            "{}: max |fmpy - ours| / max |ours| = {:e}",
            our_names[column],
            worst / scale
        );
        assert!(
            worst <= 1e-9 * scale,
            "{}: max difference {worst:e} (scale {scale:e})",
            our_names[column]
        );
    }
    let force = ours.column("drive1.force").unwrap();
    assert!(force.iter().any(|f| f.abs() > 1e-3), "the drives act");
}
