//! External checks with fmpy (PyPI), the reference FMI importer: `fmpy validate` accepts the FMU
//! and fmpy's Co-Simulation of a setpoint step gives the same outputs as the Rust importer.
//!
//! fmpy runs in the Python named by `FMPY_PYTHON` (scripts/test.sh sets it to the venv that
//! scripts/ensure-deps.sh creates). Without it these tests fail, unless `SKIP_FMPY=1` is set.

mod common;

use common::{assert_fmpy_validates, fixture, fmpy_and_rust_tables, fmpy_python, Scratch};

#[test]
fn fmpy_validate_finds_no_problems() {
    let Some(python) = fmpy_python() else { return };
    let scratch = Scratch::new();
    let path = scratch.export(&fixture(), "stage");
    assert_fmpy_validates(&python, &path);
}

#[test]
fn fmpy_simulation_of_a_setpoint_step_equals_the_rust_importer() {
    let Some(python) = fmpy_python() else { return };
    let scratch = Scratch::new();
    let path = scratch.export(&fixture(), "stage");
    // A z step at 2 ms and a theta_x step at 5 ms, each a repeated time on the communication grid;
    // values change only at repeated times, so fmpy's linear interpolation holds them constant
    // and both importers feed identical inputs (see scripts/fmpy_check.py).
    let input = "time,setpoint.z,setpoint.theta_x\n\
                 0,0,0\n0.002,0,0\n0.002,1e-6,0\n0.005,1e-6,0\n0.005,1e-6,2e-5\n0.02,1e-6,2e-5\n";
    let ((fmpy_names, fmpy_rows), (our_names, our_rows)) =
        fmpy_and_rust_tables(&python, &path, input, scratch.dir.path());

    assert_eq!(fmpy_names, our_names, "same columns in the same order");
    assert_eq!(fmpy_rows.len(), our_rows.len(), "same communication points");
    let n_cols = our_names.len();
    let scale: Vec<f64> = (0..n_cols)
        .map(|j| our_rows.iter().fold(0.0_f64, |m, r| m.max(r[j].abs())))
        .collect();
    assert!(
        scale[our_names.iter().position(|n| n == "position.z").unwrap()] > 5e-7,
        "the step moved the stage"
    );
    for (a, b) in our_rows.iter().zip(&fmpy_rows) {
        for j in 0..n_cols {
            // Requirement (issue #3): equal to 1e-9 relative (to each signal's peak). Not bitwise:
            // fmpy interpolates a held input as w0 v0 + w1 v1, which can be 1 ulp off v; measured
            // max deviation 9e-17 on signals of 1e-6..1e-1 (about 1e-10 relative).
            assert!(
                (a[j] - b[j]).abs() <= 1e-9 * scale[j],
                "t = {}, {}: rust {} vs fmpy {}",
                a[0],
                our_names[j],
                a[j],
                b[j]
            );
        }
    }
}
