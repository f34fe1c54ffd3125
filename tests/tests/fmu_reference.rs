//! The FMU's step responses (through the Rust importer) against the independent continuous-time
//! closed loop of `optimizer::stepping_check` (nalgebra matrix exponential of all modes + the
//! continuous controllers).

mod common;

use common::{fixture, fixture_with_sample_time, Scratch};
use fmi_host::setpoint_step;
use fmi_host::Fmu;
use optimizer::{stepping_check, ClosedLoop, SteppingSettings};

fn z_error(scratch: &Scratch, sample_time_s: f64) -> f64 {
    let point = fixture_with_sample_time(sample_time_s);
    let fmu = Fmu::open(&scratch.export(&point, &format!("ts{sample_time_s}"))).unwrap();
    let report = stepping_check(&fmu, &point, &SteppingSettings::default()).unwrap();
    report
        .channels
        .iter()
        .find(|c| c.channel == "z")
        .unwrap()
        .relative_error
}

#[test]
fn step_responses_match_the_continuous_closed_loop_at_20_khz() {
    let scratch = Scratch::new();
    let point = fixture();
    let fmu = Fmu::open(&scratch.export(&point, "stage")).unwrap();
    let report = stepping_check(&fmu, &point, &SteppingSettings::default()).unwrap();
    assert!(
        report.closed_loop_stable,
        "max Re(pole) {}",
        report.spectral_abscissa
    );
    assert_eq!(report.channels.len(), 3, "z, theta_x, theta_y");
    for c in &report.channels {
        // Sample-and-hold effect: a ZOH acts like a delay of Ts/2, so the sampled response lags
        // the continuous one by about Ts/2; its deviation is bounded by the one-sample time shift
        // Ts max|dy/dt| (validation::hold_bound), here about 5e-5 s * 1.5/1.6 ms ~ 5 % of the
        // step. Measured: 1.6 % of the step at 20 kHz (about half the bound: the Ts/2 delay).
        assert!(
            c.passed,
            "{}: max|err| {:e} > allowed {:e}",
            c.channel, c.max_abs_error, c.allowed_abs_error
        );
        assert!(
            c.relative_error < 0.02,
            "{}: relative error {}",
            c.channel,
            c.relative_error
        );
        // The fixture is exactly decoupled (T_y C = I, B T_u = I): no cross-talk beyond rounding.
        assert!(
            c.cross_talk < 1e-9,
            "{}: cross-talk {}",
            c.channel,
            c.cross_talk
        );
        // Same step-response figures as the continuous loop to within the hold effect.
        // The hold's Ts/2 delay costs w_c Ts/2 = 0.9 deg of phase margin at 100 Hz, which raises
        // the overshoot by about 1.4 points (measured: 38.7 % vs 37.3 %).
        assert!(
            (c.fmu.overshoot_percent - c.reference.overshoot_percent).abs() < 3.0,
            "{c:?}"
        );
        let (ts_fmu, ts_ref) = (
            c.fmu.settling_time_s.unwrap(),
            c.reference.settling_time_s.unwrap(),
        );
        assert!(
            (ts_fmu - ts_ref).abs() < 0.1 * ts_ref + 2e-4,
            "{}: settling {ts_fmu} vs {ts_ref}",
            c.channel
        );
    }
}

#[test]
fn deviation_from_the_continuous_loop_shrinks_linearly_with_the_sample_time() {
    // ZOH + Tustin differ from the continuous loop by O(Ts) (the ZOH's Ts/2 delay dominates):
    // halving Ts halves the deviation.
    let scratch = Scratch::new();
    let errors: Vec<f64> = [1e-4, 5e-5, 2.5e-5]
        .iter()
        .map(|&ts| z_error(&scratch, ts))
        .collect();
    for pair in errors.windows(2) {
        let ratio = pair[0] / pair[1];
        assert!(
            (1.7..2.3).contains(&ratio),
            "errors {errors:?}, ratio {ratio}"
        );
    }
}

#[test]
fn the_deviation_is_the_sample_and_hold_effect() {
    // Where the O(Ts) deviation comes from (Franklin, Powell & Workman, Digital Control of Dynamic
    // Systems, sections 6.3 and 6.4): the zero-order hold acts like a delay of Ts/2 in the loop,
    // and the Tustin controller, which treats its input as linear between samples, sees the
    // setpoint step as a ramp over [-Ts, 0], i.e. a step at -Ts/2. The continuous loop with a
    // Ts/2 delay (first-order Pade) after each controller, stepped Ts/2 early, matches the FMU two
    // orders of magnitude better than the plain continuous loop: what remains is O(Ts^2).
    let scratch = Scratch::new();
    let point = fixture();
    let fmu = Fmu::open(&scratch.export(&point, "stage")).unwrap();
    let ts = point.sample_time_s;
    let plain_loop = ClosedLoop::new(&point);
    let held_loop = ClosedLoop::with_loop_delay(&point, ts / 2.0);
    let (h, n) = (2.0 * ts, 250);
    for (k, channel) in ["z", "theta_x", "theta_y"].iter().enumerate() {
        let amplitude = 1e-6;
        let y_fmu = setpoint_step(&fmu, channel, amplitude, h, n)
            .unwrap()
            .column(&format!("position.{channel}"))
            .unwrap();
        let plain_ref = plain_loop.step_response(k, amplitude, h, n);
        let plain = (0..=n)
            .map(|i| (y_fmu[i] - plain_ref.positions[i][k]).abs())
            .fold(0.0, f64::max);
        // On the Ts/2 grid sample 4 i + 1 is t_i + Ts/2: the response to a step at -Ts/2.
        let held_ref = held_loop.step_response(k, amplitude, ts / 2.0, 4 * n + 1);
        let held = (0..=n)
            .map(|i| (y_fmu[i] - held_ref.positions[4 * i + 1][k]).abs())
            .fold(0.0, f64::max);
        // Measured for z: 1.6e-2 of the step plain, 1.5e-4 with the hold modelled.
        assert!(
            held < 0.02 * plain,
            "{channel}: hold modelled {held:e}, plain {plain:e}"
        );
        assert!(held < 5e-4 * amplitude, "{channel}: {held:e}");
    }
}
