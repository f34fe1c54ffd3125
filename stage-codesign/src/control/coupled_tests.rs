use super::*;

const TWO_PI: f64 = 2.0 * PI;

/// Two unit-mass rigid bodies with output = I and input [[1, c], [c, 1]]: G = P M with
/// P = 1/s^2 and M symmetric, eigenvalues 1 +- c on the eigenvectors [1, +-1]/sqrt(2).
fn coupled_rigid_pair(c: f64) -> ModalPlant {
    ModalPlant {
        omega_rad_s: vec![0.0, 0.0],
        zeta: vec![0.0, 0.0],
        input: DMatrix::from_row_slice(2, 2, &[1.0, c, c, 1.0]),
        output: DMatrix::identity(2, 2),
    }
}

#[test]
fn sampled_mimo_peak_equals_the_hand_computed_2x2_value() {
    // Reference by hand: with the same controller K on both channels, S = (I + P K M)^-1 is
    // symmetric with eigenvalues 1/(1 + (1 +- c) P K), so sigma_max(S) is the larger of their
    // moduli. At z = e^{jwT}: the ZOH of 1/s^2 is P_d(z) = T^2 (z + 1) / (2 (z - 1)^2)
    // (Franklin, Powell, Workman, Digital Control of Dynamic Systems, table of z-transforms),
    // and the Tustin controller is C(s) at s = (2/T)(z - 1)/(z + 1) exactly. The peak is taken
    // on a dense uniform grid of 200 000 points below Nyquist.
    let c = 0.4;
    let plant = coupled_rigid_pair(c);
    let settings = ControlSettings::default();
    let dt = settings.sample_time_s;
    let ctrl = tune_channel(&plant.channel(0), TWO_PI * 100.0, &settings).unwrap();
    let report = analyze_sampled_mimo(&plant, &[ctrl, ctrl], &settings).unwrap();
    let hand = |w: f64| {
        let z = Complex::new(0.0, w * dt).exp();
        let one = Complex::new(1.0, 0.0);
        let p = (z + one) * (dt * dt) / ((z - one) * (z - one) * 2.0);
        let s = (z - one) / (z + one) * (2.0 / dt);
        let (re, im) = realization::response(&ctrl, (s.re, s.im));
        let k = Complex::new(re, im);
        [1.0 + c, 1.0 - c]
            .iter()
            .map(|&l| 1.0 / (one + p * k * l).norm())
            .fold(0.0, f64::max)
    };
    let n = 200_000;
    let nyquist = PI / dt;
    let (w_ref, s_ref) = (1..n)
        .map(|i| {
            let w = nyquist * i as f64 / n as f64;
            (w, hand(w))
        })
        .fold((0.0, 0.0), |best, p| if p.1 > best.1 { p } else { best });
    assert!(
        (report.max_sensitivity / s_ref - 1.0).abs() < 1e-4,
        "{} vs {s_ref}",
        report.max_sensitivity
    );
    assert!((report.max_sensitivity_hz / hz(w_ref) - 1.0).abs() < 2e-3);
    // The stronger eigen-channel (1 + c) is a rigid body at sqrt(1.4) x the gain: stable.
    assert!(report.stable && report.spectral_radius < 1.0);
}

#[test]
fn the_analyzed_sampled_loop_is_the_loop_the_fmu_steps() {
    // The design point's discrete closed loop (zoh_plant, discrete_controller without delay,
    // closed_loop_matrix) iterated from rest under a setpoint step must give the positions the
    // FMU model (fmu_stage::Model, which the exported FMU runs) reports at the ticks, to
    // rounding: the analysis sees the sample grid, the hold and the feedthrough as the FMU has them.
    let point =
        DesignPoint::from_json(include_str!("../../../tests/fixtures/design-point.json")).unwrap();
    let plant = ModalPlant::from_design_point(&point).unwrap();
    let dt = point.sample_time_s;
    let plant_d = zoh_plant(&plant, dt);
    let ctrl_d: Vec<SisoSs> = point
        .channels
        .iter()
        .map(|c| discrete_controller(&c.controller, dt, false))
        .collect();
    let a = closed_loop_matrix(&plant_d, &ctrl_d);
    // The reference r on channel 0 enters as +e: plant through Bd Dd, controller 0 through Bc.
    let (channel, amplitude) = (0, 1e-6);
    let r = amplitude / point.channels[channel].to_physical;
    let np = plant_d.a.nrows();
    let mut b_r = nalgebra::DVector::zeros(a.nrows());
    for p in 0..np {
        b_r[p] = plant_d.b[(p, channel)] * ctrl_d[channel].d * r;
    }
    for (i, bc) in ctrl_d[channel].b.iter().enumerate() {
        b_r[np + i] = bc * r;
    }
    let mut model = fmu_stage::Model::new(&point);
    let vars = model.variables().clone();
    let name = &point.channels[channel].name;
    let setpoint = vars.real_vr(&format!("setpoint.{name}")).unwrap();
    let position = vars.real_vr(&format!("position.{name}")).unwrap();
    model.set_real(setpoint, amplitude).unwrap();
    let mut x = nalgebra::DVector::zeros(a.nrows());
    let mut largest: f64 = 0.0;
    for k in 1..=2000 {
        x = &a * &x + &b_r;
        model.do_step(k as f64 * dt).unwrap();
        let y: f64 = (0..np).map(|p| plant_d.c[(channel, p)] * x[p]).sum();
        let analyzed = y * point.channels[channel].to_physical;
        let stepped = model.get_real(position).unwrap();
        largest = largest.max(stepped.abs());
        assert!(
            (analyzed - stepped).abs() < 1e-9 * amplitude,
            "tick {k}: {analyzed} vs {stepped}"
        );
    }
    assert!(largest > 0.5 * amplitude, "the step moved the stage");
}

#[test]
fn damping_of_discrete_poles_maps_through_the_logarithm() {
    // z = exp(s T) for s = -zeta w + j w sqrt(1 - zeta^2): the damping comes back.
    let dt = 5e-5;
    let (zeta, w) = (0.02, TWO_PI * 250.0);
    let s = Complex::new(-zeta * w, w * (1.0 - zeta * zeta).sqrt());
    let (d, f) = discrete_pole_damping((s * dt).exp(), dt);
    assert!(
        (d - zeta).abs() < 1e-12 && (f - 250.0).abs() < 1e-9,
        "{d} {f}"
    );
    // An unstable pole has negative damping; the origin counts as fully damped.
    assert!(discrete_pole_damping(Complex::new(1.0001, 0.01), dt).0 < 0.0);
    assert_eq!(discrete_pole_damping(Complex::new(0.0, 0.0), dt).0, 1.0);
}
