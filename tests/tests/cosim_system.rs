//! The co-simulation of the stage FMU (external actuation) with four voice-coil drive FMUs,
//! through `optimizer::cosim`: against the stage alone, against the monolithic linear reference
//! (convergence in the communication step, LTI prediction of the current-loop lag), the drive
//! limits, and malformed SSP files.

mod common;

use common::{fixture, Scratch};
use fmi_host::ssp::SSD_ENTRY;
use fmi_host::write_zip_atomically;
use fmi_host::Fmu;
use fmi_host::{simulate, InputTable, SimulationResult, SimulationSettings};
use fmi_host::{CosimSettings, Scheme, System};
use optimizer::cosim::example::{example_entries, ExampleOptions};
use optimizer::cosim::reference::{monolithic_response, DriveModel};
use std::path::PathBuf;

/// The fixture's controller sample time (tests/fixtures/design-point.json).
const TS: f64 = 5e-5;
/// A 1 um z step (the example's default setpoint).
const Z_STEP_M: f64 = 1e-6;
const DRIVES_FIRST: [&str; 5] = ["drive1", "drive2", "drive3", "drive4", "stage"];

fn write_ssp(scratch: &Scratch, name: &str, entries: &[(String, Vec<u8>)]) -> PathBuf {
    let path = scratch.dir.path().join(format!("{name}.ssp"));
    write_zip_atomically(&path, entries).expect("write ssp");
    path
}

fn example(scratch: &Scratch, name: &str, options: &ExampleOptions) -> System {
    let entries = example_entries(&fixture(), options).expect("example entries");
    System::open(&write_ssp(scratch, name, &entries)).expect("open the example")
}

fn with_bandwidth(hz: f64) -> ExampleOptions {
    let mut options = ExampleOptions::default();
    options.drive.bandwidth_hz = hz;
    options
}

/// `column` at the controller ticks k Ts of a result sampled every `step_s`.
fn at_ticks(result: &SimulationResult, column: &str, step_s: f64) -> Vec<f64> {
    let every = (TS / step_s).round() as usize;
    result
        .column(column)
        .unwrap()
        .into_iter()
        .step_by(every)
        .collect()
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

fn max_difference(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).fold(0.0, |m, (x, y)| m.max((x - y).abs()))
}

/// Peak overshoot of a step response that settles at `target`: max / target - 1.
fn overshoot(response: &[f64], target: f64) -> f64 {
    response.iter().fold(f64::MIN, |m, &x| m.max(x)) / target - 1.0
}

#[test]
fn ideal_drives_reproduce_the_stage_with_internal_actuation() {
    let scratch = Scratch::new();
    let options = ExampleOptions {
        ideal_drives: true,
        ..Default::default()
    };
    let system = example(&scratch, "ideal", &options);
    let stop = 0.01;
    // Gauss-Seidel, drives first: each drive passes force_cmd(t_k), the command the stage holds
    // over [t_k, t_k+1), to force_ext before the stage steps, which is internal actuation exactly.
    let settings = CosimSettings::new(stop, TS)
        .scheme(Scheme::GaussSeidel)
        .order(&DRIVES_FIRST)
        .record(&["stage.position.z", "stage.position.theta_x"]);
    let cosim = system.simulate(&settings).unwrap();

    let stage = Fmu::open(&scratch.export(&fixture(), "stage")).unwrap();
    let table = InputTable {
        names: vec!["setpoint.z".into()],
        rows: vec![(0.0, vec![Z_STEP_M])],
    };
    let alone = simulate(
        &stage,
        &SimulationSettings {
            stop_time_s: stop,
            step_s: TS,
            parameters: vec![],
        },
        Some(&table),
    )
    .unwrap();
    for (ours, theirs) in [
        ("stage.position.z", "position.z"),
        ("stage.position.theta_x", "position.theta_x"),
        ("stage.force_cmd[1]", "force_cmd[1]"),
        ("stage.force_cmd[4]", "force_cmd[4]"),
        ("stage.velocity[2]", "velocity[2]"),
    ] {
        let (a, b) = (cosim.column(ours).unwrap(), alone.column(theirs).unwrap());
        // Same arithmetic in another order at most: agreement to rounding.
        let tolerance = 1e-12 * max_abs(&b).max(1e-30);
        eprintln!(
            "{ours}: max difference {:e} of max {:e}",
            max_difference(&a, &b),
            max_abs(&b)
        );
        assert!(
            max_difference(&a, &b) <= tolerance,
            "{ours}: {} > {tolerance}",
            max_difference(&a, &b)
        );
    }
    let z = alone.column("position.z").unwrap();
    assert!(max_abs(&z) > 0.9 * Z_STEP_M, "the z step is followed");
}

#[test]
fn cosimulation_converges_to_the_monolithic_reference_at_first_order() {
    let scratch = Scratch::new();
    let options = with_bandwidth(200.0);
    let system = example(&scratch, "coil", &options);
    let stop = 0.01;
    let setpoints = vec![("z".to_string(), Z_STEP_M)];
    let reference = monolithic_response(
        &fixture(),
        &DriveModel::Coil(options.drive),
        &setpoints,
        stop,
        200,
    )
    .unwrap();
    let z_ref = reference.column("position.z").unwrap();
    for scheme in [Scheme::Jacobi, Scheme::GaussSeidel] {
        let mut errors = Vec::new();
        for divisor in [1, 2, 4, 8] {
            let h = TS / divisor as f64;
            let settings = CosimSettings::new(stop, h)
                .scheme(scheme)
                .order(&DRIVES_FIRST)
                .record(&["stage.position.z"]);
            let result = system.simulate(&settings).unwrap();
            let z = at_ticks(&result, "stage.position.z", h);
            errors.push(max_difference(&z, &z_ref) / max_abs(&z_ref));
        }
        let orders: Vec<f64> = errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect();
        eprintln!("{scheme:?}: relative errors {errors:?}, observed orders {orders:.3?}");
        // Zero-order-hold coupling of a smooth signal: the coupling error is O(h) (first order),
        // so every halving of the step halves the error (observed order near 1).
        for order in &orders {
            assert!(*order > 0.8 && *order < 1.3, "{scheme:?}: order {order}");
        }
        assert!(errors[3] < 2e-2, "{scheme:?}: {errors:?}");
    }
}

/// Overshoot of the z step of the example system with `options` (Gauss-Seidel, drives first,
/// step Ts/5), and of the monolithic references with the ideal drive and with `drive`.
fn overshoots(options: &ExampleOptions, drive: DriveModel, stop: f64) -> (f64, f64, f64) {
    let scratch = Scratch::new();
    let system = example(&scratch, "overshoot", options);
    let h = TS / 5.0;
    let settings = CosimSettings::new(stop, h)
        .scheme(Scheme::GaussSeidel)
        .order(&DRIVES_FIRST)
        .record(&["stage.position.z"]);
    let measured = overshoot(
        &at_ticks(&system.simulate(&settings).unwrap(), "stage.position.z", h),
        Z_STEP_M,
    );
    let setpoints = vec![("z".to_string(), Z_STEP_M)];
    let response = |drive: &DriveModel| {
        let r = monolithic_response(&fixture(), drive, &setpoints, stop, 100).unwrap();
        overshoot(&r.column("position.z").unwrap(), Z_STEP_M)
    };
    (response(&DriveModel::Ideal), response(&drive), measured)
}

#[test]
fn a_slow_current_loop_degrades_the_loop_as_the_lti_analysis_predicts() {
    let hz = 100.0;
    let lag = DriveModel::FirstOrderLag {
        bandwidth_rad_s: 2.0 * std::f64::consts::PI * hz,
    };
    // A weak force constant (1 N/A = 1 V s/m) makes the back-EMF negligible: the drive is its
    // current loop, which the LTI analysis models as the first-order lag w_c / (s + w_c) of its
    // bandwidth (pole-zero cancelling PI, see fmu_drive::parameters) in series with the plant.
    let mut options = with_bandwidth(hz);
    options.drive.force_constant_n_per_a = 1.0;
    let (ideal, predicted, measured) = overshoots(&options, lag.clone(), 0.03);
    eprintln!("k_f 1 N/A: overshoot ideal {ideal:.4}, lag prediction {predicted:.4}, co-simulation {measured:.4}");
    // Direction: the lag costs phase margin, the step overshoots more.
    assert!(predicted > ideal && measured > ideal);
    // Amount: the measured degradation is the predicted one within 10 %.
    let (d_pred, d_meas) = (predicted - ideal, measured - ideal);
    assert!(
        (d_meas - d_pred).abs() <= 0.1 * d_pred,
        "degradation: predicted {d_pred}, measured {d_meas}"
    );

    // With the default 10 N/A the back-EMF k_f w enters the coil: the linear drive model
    // F = w_c/(s+w_c) F_cmd - k_f^2 s / ((L s + R)(s + w_c)) w adds velocity damping that the lag
    // model lacks. The LTI analysis with it (DriveModel::Coil) predicts the co-simulation; the
    // lag alone over-predicts the degradation.
    let options = with_bandwidth(hz);
    let (ideal, coil, measured) = overshoots(&options, DriveModel::Coil(options.drive), 0.03);
    let (_, lag_only, _) = overshoots(&options, lag, 0.03);
    eprintln!("k_f 10 N/A: overshoot ideal {ideal:.4}, coil prediction {coil:.4}, lag only {lag_only:.4}, co-simulation {measured:.4}");
    let (d_coil, d_meas, d_lag) = (coil - ideal, measured - ideal, lag_only - ideal);
    assert!(
        d_meas > 0.0 && (d_meas - d_coil).abs() <= 0.05 * d_coil,
        "{d_coil} vs {d_meas}"
    );
    assert!(
        d_lag > 1.2 * d_meas,
        "the back-EMF damping matters here: {d_lag} vs {d_meas}"
    );
}

#[test]
fn drive_limits_hold_in_the_closed_loop() {
    let scratch = Scratch::new();
    // A 1 cm z step asks for hundreds of newtons per actuator: the drives run into their limits.
    // With the default 48 V supply the current limit (5 A) binds; with 8 V the supply does
    // (R i_max = 10 V > 8 V).
    for v_max in [48.0, 8.0] {
        let mut options = ExampleOptions {
            setpoints: vec![("z".into(), 1e-2)],
            ..Default::default()
        };
        options.drive.voltage_max_v = v_max;
        let p = options.drive;
        let system = example(&scratch, &format!("limits-{v_max}"), &options);
        let settings = CosimSettings::new(0.01, TS / 5.0).record(&[
            "drive1.current",
            "drive1.voltage",
            "drive3.current",
            "drive3.voltage",
        ]);
        let result = system.simulate(&settings).unwrap();
        let peak = |name: &str| max_abs(&result.column(name).unwrap());
        let commanded = peak("stage.force_cmd[1]");
        assert!(commanded > 2.0 * p.force_constant_n_per_a * p.current_max_a);
        for j in [1, 3] {
            let current = peak(&format!("drive{j}.current"));
            let voltage = peak(&format!("drive{j}.voltage"));
            let force = peak(&format!("drive{j}.force"));
            eprintln!("v_max {v_max} V, drive{j}: peak current {current} A, voltage {voltage} V, force {force} N");
            assert!(voltage <= v_max, "voltage {voltage} > {v_max}");
            // The current reference is clamped at i_max and the pole-zero cancelling PI tracks
            // it without overshoot (a first-order lag); the back-EMF transient is small.
            assert!(current <= 1.02 * p.current_max_a, "current {current}");
            assert!(force <= 1.02 * p.force_constant_n_per_a * p.current_max_a);
            if v_max == 48.0 {
                assert!(
                    current >= 0.98 * p.current_max_a,
                    "the current limit binds: {current}"
                );
            } else {
                assert_eq!(voltage, v_max, "the supply limit binds");
                // Steady coil current under the full supply: v_max / R (plus back-EMF effects).
                assert!(
                    current <= 1.05 * v_max / p.resistance_ohm,
                    "current {current}"
                );
            }
        }
    }
}

#[test]
fn malformed_systems_are_clear_errors() {
    let scratch = Scratch::new();
    let entries = example_entries(&fixture(), &ExampleOptions::default()).unwrap();
    let ssd = String::from_utf8(entries[0].1.clone()).unwrap();
    assert_eq!(entries[0].0, SSD_ENTRY);
    let cases = [
        (
            ssd.replace(
                r#"startElement="drive2" startConnector="force""#,
                r#"startElement="drive9" startConnector="force""#,
            ),
            "there is no component named \"drive9\"",
        ),
        (
            ssd.replace(
                r#"endElement="drive1" endConnector="velocity""#,
                r#"endElement="drive1" endConnector="speed""#,
            ),
            "component \"drive1\" declares no connector \"speed\"",
        ),
        (
            ssd.replacen(
                r#"<ssd:Connector name="force" kind="output"><ssc:Real/>"#,
                r#"<ssd:Connector name="force" kind="output"><ssc:Boolean/>"#,
                1,
            ),
            "type mismatch: connector drive1.force is declared Boolean but the FMU variable is Real",
        ),
        (
            ssd.replacen(
                r#"<ssd:Connector name="force" kind="output"><ssc:Real/></ssd:Connector>"#,
                r#"<ssd:Connector name="force" kind="output"><ssc:Real/></ssd:Connector><ssd:Connector name="torque" kind="output"><ssc:Real/></ssd:Connector>"#,
                1,
            ),
            "the FMU has no variable \"torque\"",
        ),
        (
            ssd.replacen(r#"source="resources/drive.fmu""#, r#"source="resources/motor.fmu""#, 1),
            "its source \"resources/motor.fmu\" is not in the SSP archive",
        ),
        (
            ssd.replace(
                r#"<ssv:Parameter name="stage.internal_actuation"><ssv:Boolean value="false"/>"#,
                r#"<ssv:Parameter name="stage.internal_actuation"><ssv:Real value="0"/>"#,
            ),
            "type mismatch: parameter stage.internal_actuation has a Real value but the FMU variable is Boolean",
        ),
        (
            ssd.replace(
                r#"endElement="stage" endConnector="force_ext[3]""#,
                r#"endElement="stage" endConnector="force_ext[1]""#,
            ),
            "the input is already driven by",
        ),
    ];
    for (i, (text, needle)) in cases.iter().enumerate() {
        assert_ne!(text, &ssd, "case {i} changes the SSD");
        let mut broken = entries.clone();
        broken[0].1 = text.clone().into_bytes();
        let path = write_ssp(&scratch, &format!("broken{i}"), &broken);
        let err = format!("{:#}", System::open(&path).err().expect("refused"));
        assert!(
            err.contains(needle),
            "case {i}: expected {needle:?} in: {err}"
        );
    }
    let path = write_ssp(&scratch, "no-ssd", &entries[1..]);
    let err = format!("{:#}", System::open(&path).err().expect("refused"));
    assert!(err.contains("SystemStructure.ssd"), "{err}");
}
