//! The drive's dynamics against closed forms, its limits, and its FMI 2.0 calls through the
//! generic wrapper (`fmi2_cs::fmi2X::<Drive>`, what the exported symbols forward to).

use fmi2_cs::Phase::Instantiated;
use fmu_drive::variables::{variables, Role, GUID, IDEAL_VR};
use fmu_drive::{Drive, DriveParameters};
use std::ffi::CString;

fn vr(name: &str) -> u32 {
    variables().iter().position(|v| v.name == name).unwrap() as u32
}

/// A drive with `force_cmd_n` and `velocity_m_s` applied, stepped to each of `times_s`.
fn run(drive: &mut Drive, force_cmd_n: f64, velocity_m_s: f64, times_s: &[f64]) -> Vec<[f64; 3]> {
    drive
        .set(vr("force_cmd"), force_cmd_n, Instantiated)
        .unwrap();
    drive
        .set(vr("velocity"), velocity_m_s, Instantiated)
        .unwrap();
    times_s
        .iter()
        .map(|&t| {
            drive.advance(t).unwrap();
            [
                drive.value(Role::Force),
                drive.value(Role::Current),
                drive.value(Role::Voltage),
            ]
        })
        .collect()
}

#[test]
fn unsaturated_current_step_is_the_first_order_lag_of_the_loop_bandwidth() {
    // 20 N with k_f = 10 N/A: i_ref = 2 A; v_pi(0) = k_p i_ref = 25 V < 48 V (no saturation).
    let mut drive = Drive::default();
    let p = *drive.parameters();
    let times: Vec<f64> = (1..=40).map(|k| k as f64 * 1e-5).collect();
    let out = run(&mut drive, 20.0, 0.0, &times);
    let w_c = p.bandwidth_rad_s();
    for (t, [force, current, _]) in times.iter().zip(&out) {
        // Pole-zero cancellation: i / i_ref = w_c / (s + w_c) (see fmu_drive::parameters).
        let exact = 2.0 * (1.0 - (-w_c * t).exp());
        assert!(
            (current - exact).abs() < 1e-9,
            "t = {t}: {current} vs {exact}"
        );
        assert!((force - 10.0 * current).abs() < 1e-12);
    }
}

#[test]
fn the_integrator_rejects_the_back_emf_and_the_voltage_carries_it() {
    // Constant velocity 0.5 m/s: back-EMF k_f w = 5 V, a constant disturbance the PI rejects;
    // its transient decays with the coil pole R/L = 2000 1/s (the cancelled pole), e^-40 at 20 ms.
    let mut drive = Drive::default();
    let out = run(&mut drive, 20.0, 0.5, &[2e-2]);
    let [force, current, voltage] = out[0];
    assert!((current - 2.0).abs() < 1e-6, "{current}");
    assert!((force - 20.0).abs() < 1e-5);
    // Steady state L di/dt = 0: v = R i + k_f w = 4 + 5 V.
    assert!((voltage - 9.0).abs() < 1e-5, "{voltage}");
}

#[test]
fn current_and_voltage_limits_hold() {
    // 200 N asks for 20 A: the reference clamps at i_max = 5 A; k_p * 5 A = 62.8 V > 48 V, so
    // the voltage saturates first and the current rises at (v_max - R i) / L.
    let mut drive = Drive::default();
    let p = *drive.parameters();
    let mut times: Vec<f64> = (1..=200).map(|k| k as f64 * 1e-5).collect();
    times.push(2e-2);
    let out = run(&mut drive, 200.0, 0.0, &times);
    let first = out[0];
    assert_eq!(first[2], p.voltage_max_v, "saturated at the start");
    // Saturated L-R charge: i(t) = v_max / R (1 - exp(-R t / L)) while v is clamped.
    let exact = p.voltage_max_v / p.resistance_ohm
        * (1.0 - (-1e-5 * p.resistance_ohm / p.inductance_h).exp());
    assert!((first[1] - exact).abs() < 1e-9, "{} vs {exact}", first[1]);
    for [_, current, voltage] in &out {
        assert!(voltage.abs() <= p.voltage_max_v);
        assert!(*current <= p.current_max_a * (1.0 + 1e-6), "{current}");
    }
    let [force, current, _] = *out.last().unwrap();
    assert!(
        (current - p.current_max_a).abs() < 1e-6,
        "settles at the limit: {current}"
    );
    assert!((force - 50.0).abs() < 1e-5);
}

#[test]
fn ideal_drive_is_unity_without_lag() {
    let mut drive = Drive::default();
    drive.set_ideal(true);
    let out = run(&mut drive, 123.0, 0.1, &[1e-6]);
    assert_eq!(out[0][0], 123.0);
    assert_eq!(out[0][1], 12.3);
}

#[test]
fn parameters_are_fixed_and_checked() {
    let mut drive = Drive::default();
    let r = vr("R");
    assert!(drive
        .set(r, -1.0, Instantiated)
        .unwrap_err()
        .contains("R = -1"));
    drive.set(r, 4.0, Instantiated).unwrap();
    assert_eq!(drive.parameters().resistance_ohm, 4.0);
    let err = drive.set(r, 3.0, fmi2_cs::Phase::Stepping).unwrap_err();
    assert!(err.contains("fixed parameter"), "{err}");
    let err = drive.set(vr("force"), 1.0, Instantiated).unwrap_err();
    assert!(err.contains("output"), "{err}");
    assert!(DriveParameters::default().validate().is_ok());
}

#[test]
fn fmi_calls_through_the_wrapper_and_state_round_trip() {
    use fmi2_cs::*;
    let functions = fmi2CallbackFunctions {
        logger: None,
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: std::ptr::null_mut(),
    };
    let (name, guid, uri) = (
        CString::new("drive1").unwrap(),
        CString::new(GUID).unwrap(),
        CString::new("file:///nonexistent/resources").unwrap(),
    );
    let wrong = CString::new("{not-the-drive}").unwrap();
    unsafe {
        let bad = fmi2Instantiate::<Drive>(
            name.as_ptr(),
            1,
            wrong.as_ptr(),
            uri.as_ptr(),
            &functions,
            0,
            0,
        );
        assert!(bad.is_null(), "a wrong GUID is refused");
        let c = fmi2Instantiate::<Drive>(
            name.as_ptr(),
            1,
            guid.as_ptr(),
            uri.as_ptr(),
            &functions,
            0,
            0,
        );
        assert!(!c.is_null());
        let ok = fmi2Status::fmi2OK;
        assert_eq!(fmi2SetupExperiment::<Drive>(c, 0, 0.0, 0.0, 0, 0.0), ok);
        let bw = [vr("bandwidth")];
        assert_eq!(
            fmi2SetReal::<Drive>(c, bw.as_ptr(), 1, [500.0].as_ptr()),
            ok
        );
        assert_eq!(fmi2EnterInitializationMode::<Drive>(c), ok);
        assert_eq!(fmi2ExitInitializationMode::<Drive>(c), ok);
        let ideal = [IDEAL_VR];
        assert_eq!(
            fmi2SetBoolean::<Drive>(c, ideal.as_ptr(), 1, [1].as_ptr()),
            fmi2Status::fmi2Error,
            "fixed after initialization"
        );
        let inputs = [vr("force_cmd")];
        let outputs = [vr("current")];
        // The error above put the instance into the error state; start again.
        assert_eq!(fmi2Reset::<Drive>(c), ok);
        assert_eq!(fmi2EnterInitializationMode::<Drive>(c), ok);
        assert_eq!(fmi2ExitInitializationMode::<Drive>(c), ok);
        assert_eq!(
            fmi2SetReal::<Drive>(c, inputs.as_ptr(), 1, [10.0].as_ptr()),
            ok
        );
        assert_eq!(fmi2DoStep::<Drive>(c, 0.0, 1e-4, 1), ok);
        let mut state: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(fmi2GetFMUstate::<Drive>(c, &mut state), ok);
        let mut size = 0usize;
        assert_eq!(fmi2SerializedFMUstateSize::<Drive>(c, state, &mut size), ok);
        let mut bytes = vec![0 as fmi2Byte; size];
        assert_eq!(
            fmi2SerializeFMUstate::<Drive>(c, state, bytes.as_mut_ptr(), size),
            ok
        );
        let mut first = [0.0];
        assert_eq!(fmi2DoStep::<Drive>(c, 1e-4, 1e-4, 1), ok);
        assert_eq!(
            fmi2GetReal::<Drive>(c, outputs.as_ptr(), 1, first.as_mut_ptr()),
            ok
        );
        let mut restored: fmi2FMUstate = std::ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate::<Drive>(c, bytes.as_ptr(), size, &mut restored),
            ok
        );
        assert_eq!(fmi2SetFMUstate::<Drive>(c, restored), ok);
        let mut again = [0.0];
        assert_eq!(fmi2DoStep::<Drive>(c, 1e-4, 1e-4, 1), ok);
        assert_eq!(
            fmi2GetReal::<Drive>(c, outputs.as_ptr(), 1, again.as_mut_ptr()),
            ok
        );
        assert_eq!(
            first, again,
            "a restored state reproduces the step bit for bit"
        );
        // Reset restored the default bandwidth (2 kHz): 1 A reference after 0.2 ms.
        let exact = 1.0 - (-2.0 * std::f64::consts::PI * 2000.0 * 2e-4f64).exp();
        assert!((first[0] - exact).abs() < 1e-9, "{} vs {exact}", first[0]);
        assert_eq!(fmi2FreeFMUstate::<Drive>(c, &mut state), ok);
        assert_eq!(fmi2FreeFMUstate::<Drive>(c, &mut restored), ok);
        assert_eq!(fmi2Terminate::<Drive>(c), ok);
        fmi2FreeInstance::<Drive>(c);
    }
}
