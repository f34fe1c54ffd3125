use super::*;

const TWO_PI: f64 = 2.0 * PI;

/// A plant of modal terms residue_i / (s^2 + 2 zeta_i w_i s + w_i^2) on one channel.
fn siso(terms: &[(f64, f64, f64)]) -> ModalPlant {
    ModalPlant {
        omega_rad_s: terms.iter().map(|t| t.0).collect(),
        zeta: terms.iter().map(|t| t.1).collect(),
        input: DMatrix::from_fn(terms.len(), 1, |i, _| terms[i].2),
        output: DMatrix::from_element(1, terms.len(), 1.0),
    }
}

fn rigid_body(mass_kg: f64) -> ModalPlant {
    siso(&[(0.0, 0.0, 1.0 / mass_kg)])
}

#[test]
fn rigid_body_reference_numbers() {
    // docs/design-notes.md section 7, and by hand: at w = w_bw with alpha = 0.3 the controller factors are
    // |PI| = sqrt(1 + 0.09^2) = 1.00404 (phase -5.14 deg), |lead| = sqrt(1 + (1/0.3)^2) = 3.4801
    // (+73.30 deg), |lowpass| = 11.111/|10.111 + 4.667j| = 0.99778 (-24.77 deg), so
    // K_p = m w_bw^2 / 3.4864 = 0.28683 m w_bw^2 and the phase is -180 - 5.14 + 73.30 - 24.77
    // = -136.61 deg: PM = 43.39 deg. ||S||_inf = 1.6307 at 172.9 Hz (dense 1e5-point scan).
    let mass = 1.0;
    let plant = rigid_body(mass);
    let settings = ControlSettings::default();
    let w_bw = TWO_PI * 100.0;
    let ctrl = tune_channel(&plant, w_bw, &settings).unwrap();
    let kp_ratio = ctrl.kp / (mass * w_bw * w_bw);
    assert!(
        (kp_ratio / 0.2868 - 1.0).abs() < 1e-3,
        "K_p / (m w_bw^2) = {kp_ratio}"
    );
    let a = analyze_channel(&plant, &ctrl, &settings).unwrap();
    assert!(a.stable);
    let m = a.margins;
    assert!((m.phase_margin_deg.unwrap() - 43.4).abs() < 0.05, "{m:?}");
    assert!((m.crossover_hz.unwrap() - 100.0).abs() < 0.05, "{m:?}");
    assert!((m.max_sensitivity - 1.631).abs() < 1e-3, "{m:?}");
    assert!((m.max_sensitivity_hz - 173.0).abs() < 1.0, "{m:?}");
    // Scale invariance of 1/(m s^2) under this rule: the mass only scales K_p.
    let heavy = tune_channel(&rigid_body(7.0), w_bw, &settings).unwrap();
    assert!((heavy.kp / ctrl.kp - 7.0).abs() < 1e-9);
}

#[test]
fn paper_literal_table_is_unstable_despite_a_small_grid_sensitivity() {
    // docs/design-notes.md section 7: with w_i = w_bw/alpha^2, w_d = w_bw/alpha, w_lp = alpha w_bw the
    // phase at crossover is about -400 deg, so the loop is unstable for every gain; a
    // frequency grid alone does not show it.
    let plant = rigid_body(1.0);
    let settings = ControlSettings::default().with_rule(TuningRule::PaperLiteral);
    let ctrl = tune_channel(&plant, TWO_PI * 100.0, &settings).unwrap();
    let a = analyze_channel(&plant, &ctrl, &settings).unwrap();
    assert!(!a.stable);
    // The grid alone reports a perfect-looking loop (||S|| = 1.00, "phase margin" 136.6 deg,
    // the mirror image of the correct design's 43.4 deg).
    assert!(a.margins.max_sensitivity < 2.0, "{:?}", a.margins);
    assert!(a.poles.iter().any(|p| p.re > 0.0));
    assert!(!is_robust(&plant, TWO_PI * 100.0, &settings).unwrap());
}

#[test]
fn resonance_above_crossover_limits_the_bandwidth_where_hand_calculation_says() {
    // Plant: 1/(m s^2) + r/(s^2 + 2 zeta w_f s + w_f^2), m = 1, r = 10, zeta = 0.01,
    // w_f = 2 pi 2000. Far above w_lp the controller is C(jw) ~ K_p w_lp^2/(w_d j w)
    // = K_p w_bw/(alpha^3 j w) with K_p = 0.2868 m w_bw^2 (rigid body dominates at
    // crossover); at the resonance G ~ r/(j 2 zeta w_f^2), so L(j w_f) ~ -X with
    // X = 0.2868 m r w_bw^3 / (2 zeta alpha^3 w_f^3) on the negative real axis.
    // |S| = 1/|1 - X| <= 2 needs X <= 1/2, i.e.
    // w_bw <= w_f alpha (zeta / (0.2868 m r))^(1/3) = 0.04551 w_f = 91.0 Hz.
    // Corrections (the 11 deg residual phase of C at w_f, the 2% static share of the mode in
    // K_p) move this by < 1.5%.
    let w_f = TWO_PI * 2000.0;
    let plant = siso(&[(0.0, 0.0, 1.0), (w_f, 0.01, 10.0)]);
    let settings = ControlSettings::default();
    let search = max_bandwidth(&plant, TWO_PI * 300.0, &settings).unwrap();
    let limit_hz = search.capped_rad_s.unwrap() / TWO_PI;
    assert!((limit_hz / 91.0 - 1.0).abs() < 0.015, "limit {limit_hz} Hz");
    // Just below the limit the peak of |S| sits at the resonance and is close to 2.
    let ctrl = tune_channel(&plant, 0.999 * search.capped_rad_s.unwrap(), &settings).unwrap();
    let m = analyze_channel(&plant, &ctrl, &settings).unwrap().margins;
    assert!((m.max_sensitivity - 2.0).abs() < 0.01, "{m:?}");
    assert!((m.max_sensitivity_hz / 2000.0 - 1.0).abs() < 0.02, "{m:?}");
    // Without the resonance nothing limits the bandwidth inside the scan range.
    let free = max_bandwidth(&rigid_body(1.0), TWO_PI * 300.0, &settings).unwrap();
    assert!((free.capped_rad_s.unwrap() / (TWO_PI * 300.0) - 1.0).abs() < 1e-12);
    assert!(free.uncapped_at_scan_limit);
}

/// Two channels without coupling: channel 0 a rigid body plus an uncontrolled 500 Hz mode,
/// channel 1 a 38 Hz flexible mode (the paper's case-1 numbers).
fn uncoupled_pair() -> (ModalPlant, Vec<Controller>) {
    let settings = ControlSettings::default();
    let plant = ModalPlant {
        omega_rad_s: vec![0.0, TWO_PI * 38.0, TWO_PI * 500.0],
        zeta: vec![0.0, 0.01, 0.01],
        input: DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 0.3, 0.0]),
        output: DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 1.0, 0.0, 1.0, 0.0]),
    };
    let controllers = (0..2)
        .map(|k| tune_channel(&plant.channel(k), TWO_PI * 100.0, &settings).unwrap())
        .collect();
    (plant, controllers)
}

#[test]
fn mimo_equals_siso_without_coupling() {
    // With a diagonal plant sigma_max(S) = max_k |S_k| at every frequency and the closed-loop
    // poles are the union of the channels' poles (block-diagonal closed-loop matrix).
    let settings = ControlSettings::default();
    let (plant, controllers) = uncoupled_pair();
    let mimo = analyze_mimo(&plant, &controllers, &settings).unwrap();
    let siso: Vec<LoopAnalysis> = (0..2)
        .map(|k| analyze_channel(&plant.channel(k), &controllers[k], &settings).unwrap())
        .collect();
    let siso_peak = siso
        .iter()
        .map(|a| a.margins.max_sensitivity)
        .fold(0.0, f64::max);
    assert!(
        (mimo.max_sensitivity / siso_peak - 1.0).abs() < 1e-6,
        "{} vs {siso_peak}",
        mimo.max_sensitivity
    );
    assert!(mimo.stable && siso.iter().all(|a| a.stable));
    assert_eq!(
        mimo.poles.len(),
        siso.iter().map(|a| a.poles.len()).sum::<usize>()
    );
    let (w_f, zeta) = (TWO_PI * 38.0, 0.01);
    let tracked_mimo =
        track_closed_loop_mode(&plant.state_space(), &controllers, w_f, zeta).unwrap();
    let tracked_siso = track_closed_loop_mode(
        &plant.channel(1).state_space(),
        &controllers[1..],
        w_f,
        zeta,
    )
    .unwrap();
    assert!((tracked_mimo - tracked_siso).norm() < 1e-6 * tracked_siso.norm());
    assert!(siso[1]
        .poles
        .iter()
        .any(|p| (p - tracked_siso).norm() < 1e-6 * tracked_siso.norm()));
    // Coupling changes the MIMO answer (the test above can fail).
    let mut coupled = plant.clone();
    coupled.output[(1, 2)] = 0.5;
    let mimo_coupled = analyze_mimo(&coupled, &controllers, &settings).unwrap();
    assert!((mimo_coupled.max_sensitivity / siso_peak - 1.0).abs() > 1e-3);
}

#[test]
fn sampled_loop_converges_to_the_continuous_loop() {
    // A sampled loop differs from the continuous one by the ZOH's half-sample lag
    // (w Ts / 2 rad) and Tustin's frequency warping, both O(w Ts): at 100 Hz crossover that
    // is 18 deg at Ts = 1e-3, 1.8 deg at 1e-4, 0.18 deg at 1e-5, so the errors must shrink
    // about tenfold per step.
    let plant = rigid_body(1.0);
    let base = ControlSettings::default();
    let ctrl = tune_channel(&plant, TWO_PI * 100.0, &base).unwrap();
    let reference = analyze_channel(&plant, &ctrl, &base).unwrap().margins;
    let mut previous = (f64::INFINITY, f64::INFINITY);
    for (dt, tol_s, tol_hz) in [(1e-3, 2.0, 10.0), (1e-4, 0.1, 0.5), (1e-5, 0.01, 0.05)] {
        let s = base.clone().with_sample_time_s(dt);
        let a = analyze_sampled_channel(&plant, &ctrl, &s).unwrap();
        assert!(a.stable, "dt {dt}");
        let ds = (a.margins.max_sensitivity - reference.max_sensitivity).abs();
        let dc = (a.margins.crossover_hz.unwrap() - reference.crossover_hz.unwrap()).abs();
        eprintln!(
            "dt {dt}: dS {ds} dcross {dc} pm {:?}",
            a.margins.phase_margin_deg
        );
        assert!(
            ds < tol_s && dc < tol_hz,
            "dt {dt}: dS {ds}, dcrossover {dc} Hz"
        );
        assert!(
            ds < 0.3 * previous.0 && dc < 0.3 * previous.1,
            "dt {dt} did not converge"
        );
        previous = (ds, dc);
    }
}

#[test]
fn computation_delay_costs_w_c_ts_of_phase() {
    // One sample of delay is z^-1 = e^{-j w Ts}: at the crossover it removes w_c Ts rad of
    // phase margin (w_c moves slightly, hence the 0.1 deg tolerance).
    let plant = rigid_body(1.0);
    let dt = 1e-4;
    let s = ControlSettings::default().with_sample_time_s(dt);
    let ctrl = tune_channel(&plant, TWO_PI * 100.0, &s).unwrap();
    let plain = analyze_sampled_channel(&plant, &ctrl, &s).unwrap().margins;
    let delayed = analyze_sampled_channel(&plant, &ctrl, &s.clone().with_computation_delay(true))
        .unwrap()
        .margins;
    let expected = (TWO_PI * plain.crossover_hz.unwrap() * dt).to_degrees();
    let lost = plain.phase_margin_deg.unwrap() - delayed.phase_margin_deg.unwrap();
    assert!(
        (lost - expected).abs() < 0.1,
        "lost {lost} deg, expected {expected}"
    );
}

#[test]
fn zoh_matches_the_closed_form_of_a_rigid_body_and_an_oscillator() {
    // ZOH of 1/s^2: Phi = [[1, T], [0, 1]], Gamma = [T^2/2, T] (Franklin, Powell & Workman,
    // Digital Control, sec. 4.3). For an undamped oscillator in scaled states (w q, q'):
    // Phi = [[cos wT, sin wT], [-sin wT, cos wT]], Gamma = [(1 - cos wT)/w, sin(wT)/w].
    let dt = 1e-3;
    let w = 300.0;
    let plant = ModalPlant {
        omega_rad_s: vec![0.0, w],
        zeta: vec![0.0, 0.0],
        input: DMatrix::from_element(2, 1, 1.0),
        output: DMatrix::from_element(1, 2, 1.0),
    };
    let d = zoh_plant(&plant, dt);
    let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
    assert!(close(d.a[(0, 0)], 1.0) && close(d.a[(0, 1)], dt) && close(d.a[(1, 1)], 1.0));
    assert!(close(d.b[(0, 0)], dt * dt / 2.0) && close(d.b[(1, 0)], dt));
    let (c, s) = ((w * dt).cos(), (w * dt).sin());
    assert!(close(d.a[(2, 2)], c) && close(d.a[(2, 3)], s) && close(d.a[(3, 2)], -s));
    assert!(close(d.b[(2, 0)], (1.0 - c) / w) && close(d.b[(3, 0)], s / w));
}

#[test]
fn robust_bandwidths_need_not_form_an_interval() {
    // The same collocated plant with the resonance at 200 Hz: by the hand limit above the
    // loop is robust up to 0.0455 * 200 = 9.1 Hz; far above the mode (w_bw >> w_f) the plant
    // looks like a rigid body of modal mass 1/(1 + r) and the loop is robust again, so the
    // uncapped maximum lies kHz above while the 50 Hz cap gives ~9.1 Hz. Robustness returns
    // only once |L| stays above 1 through the antiresonance at w_f/sqrt(1 + r) = 60.3 Hz,
    // i.e. for w_bw of a few kHz (at 1 and 2 kHz the antiresonance still makes a crossing).
    let plant = siso(&[(0.0, 0.0, 1.0), (TWO_PI * 200.0, 0.01, 10.0)]);
    let settings = ControlSettings::default().with_bandwidth_range_hz(1.0, 10_000.0);
    let search = max_bandwidth(&plant, TWO_PI * 50.0, &settings).unwrap();
    let capped_hz = search.capped_rad_s.unwrap() / TWO_PI;
    assert!(
        (capped_hz / 9.1 - 1.0).abs() < 0.015,
        "capped {capped_hz} Hz"
    );
    assert!(!is_robust(&plant, TWO_PI * 50.0, &settings).unwrap());
    assert!(
        search.uncapped_rad_s.unwrap() / TWO_PI > 2000.0,
        "{search:?}"
    );
    assert!(is_robust(&plant, TWO_PI * 5000.0, &settings).unwrap());
}

#[test]
fn closed_loop_poles_scale_exactly_with_the_bandwidth() {
    // 1/s^2 with this controller family is scale invariant: the closed-loop poles at w_bw are
    // (w_bw / w_ref) times those at w_ref. The controller's canonical realization has
    // coefficients ~ kp w_lp^2 w_i ~ 1e18 at 1 kHz; without (correct) balancing of the
    // closed-loop matrix the eigenvalues were wrong by O(1) there.
    let plant = rigid_body(1.0);
    let settings = ControlSettings::default();
    let poles_at = |f_hz: f64| {
        let ctrl = tune_channel(&plant, TWO_PI * f_hz, &settings).unwrap();
        let mut poles = analyze_channel(&plant, &ctrl, &settings).unwrap().poles;
        poles.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        poles
    };
    let reference = poles_at(1.0);
    for f_hz in [100.0, 1000.0, 5000.0] {
        for (p, r) in poles_at(f_hz).iter().zip(&reference) {
            let scaled = r * f_hz;
            assert!(
                (p - scaled).norm() < 1e-8 * scaled.norm(),
                "{f_hz} Hz: {p} vs {scaled}"
            );
        }
    }
}

#[test]
fn tracked_closed_loop_pole_solves_the_characteristic_equation() {
    // Closed-loop poles are the roots of 1 + G(s) C(s) = 0; check the state-space/root-locus
    // answer against the transfer-function formulas at the complex pole itself.
    let w_f = TWO_PI * 38.0;
    let plant = siso(&[(w_f, 0.01, 1.0)]);
    let settings = ControlSettings::default();
    let ctrl = tune_channel(&plant, TWO_PI * 100.0, &settings).unwrap();
    let p = track_closed_loop_mode(&plant.state_space(), &[ctrl], w_f, 0.01).unwrap();
    let (re, im) = realization::response(&ctrl, (p.re, p.im));
    let l = plant.response(p)[(0, 0)] * Complex::new(re, im);
    assert!((l + 1.0).norm() < 1e-6 * l.norm(), "1 + L(p) = {}", l + 1.0);
    // The mode moves up and gets well damped (0.60 at 83 Hz for this 38 Hz mode under a
    // 100 Hz loop; the paper reports 0.37 for its case 1 without defining the measure).
    let (damping, f_hz) = pole_damping(p);
    assert!(damping > 0.3 && f_hz > 38.0, "{damping} at {f_hz} Hz");
}

#[test]
fn sampled_loop_pieces_match_their_closed_forms() {
    // ZOH equivalent of 1/s^2: G(z) = T^2 (z + 1) / (2 (z - 1)^2) (Franklin, Powell &
    // Workman, Digital Control, table of ZOH equivalents). Tustin maps C(s) to
    // C_d(z) = C(s) at s = (2/T)(z - 1)/(z + 1) exactly; with one sample of delay it is
    // multiplied by z^-1.
    let dt = 2e-4;
    let plant = rigid_body(1.0);
    let plant_d = zoh_plant(&plant, dt);
    let ctrl = tune_channel(&plant, TWO_PI * 100.0, &ControlSettings::default()).unwrap();
    for w in [10.0, 600.0, 4000.0] {
        let z = Complex::new(0.0, w * dt).exp();
        let g = modal_discrete_matrix(&plant_d, z)[(0, 0)];
        let g_ref = (z + 1.0) * (dt * dt) / ((z - 1.0) * (z - 1.0) * 2.0);
        assert!(
            (g - g_ref).norm() < 1e-9 * g_ref.norm(),
            "w {w}: {g} vs {g_ref}"
        );
        let s = (z - 1.0) / (z + 1.0) * (2.0 / dt);
        let (re, im) = realization::response(&ctrl, (s.re, s.im));
        let c_ref = Complex::new(re, im);
        let c = siso_response(&discrete_controller(&ctrl, dt, false), z);
        assert!(
            (c - c_ref).norm() < 1e-9 * c_ref.norm(),
            "w {w}: {c} vs {c_ref}"
        );
        let delayed = siso_response(&discrete_controller(&ctrl, dt, true), z);
        assert!((delayed - c_ref / z).norm() < 1e-9 * c_ref.norm());
    }
}

#[test]
fn sensitivity_peak_is_resolved_at_a_lightly_damped_resonance() {
    // Reference: a brute-force scan with 2e5 points across the resonance band. The refined
    // peak must match it to 1e-6; a plain 50-points-per-decade grid misses part of the zeta = 0.01
    // peak (the assert on `plain` shows the refinement is doing the work).
    let w_f = TWO_PI * 2003.0;
    let plant = siso(&[(0.0, 0.0, 1.0), (w_f, 0.01, 10.0)]);
    let ctrl = tune_channel(&plant, TWO_PI * 90.0, &ControlSettings::default()).unwrap();
    let sensitivity = |w: f64| {
        let l = plant.response(Complex::new(0.0, w))[(0, 0)] * controller_response(&ctrl, w);
        1.0 / (l + 1.0).norm()
    };
    let brute = (0..200_000)
        .map(|i| sensitivity(w_f * (0.9 + 0.2 * i as f64 / 200_000.0)))
        .fold(0.0, f64::max);
    let grid = frequency_grid(&plant, TWO_PI * 90.0, None, 200);
    let (_, refined) = refined_peak(&sensitivity, &grid);
    assert!((refined / brute - 1.0).abs() < 1e-6, "{refined} vs {brute}");
    let plain = log_grid(TWO_PI * 0.09, TWO_PI * 9000.0, 50)
        .into_iter()
        .map(sensitivity)
        .fold(0.0, f64::max);
    assert!(plain < 0.99 * brute, "plain grid {plain} vs {brute}");
}

/// The robustness test's shortcuts give the full computation's answers: the SISO response sum
/// equals `ModalPlant::response` to the bit, and `refined_peak_exceeds` equals
/// `refined_peak(..).1 > limit` for limits around, at and away from the peak, on lightly damped
/// multi-mode loops over a range of bandwidths (robust and not).
#[test]
fn robustness_shortcuts_equal_the_full_computation() {
    let plant = siso(&[
        (0.0, 0.0, 1.0),
        (TWO_PI * 180.0, 0.01, -0.4),
        (TWO_PI * 420.0, 0.005, 0.7),
        (TWO_PI * 900.0, 0.02, -1.3),
    ]);
    let settings = ControlSettings::default();
    let (mut above, mut below) = (0, 0);
    for w_hz in [5.0, 20.0, 60.0, 110.0, 170.0, 250.0, 400.0] {
        let w_bw = TWO_PI * w_hz;
        let ctrl = tune_channel(&plant, w_bw, &settings).unwrap();
        let grid = frequency_grid(&plant, w_bw, None, settings.grid_points_per_decade);
        for &w in grid.iter().step_by(37) {
            let s = Complex::new(0.0, w);
            assert_eq!(
                search::channel_response(&plant, s),
                plant.response(s)[(0, 0)]
            );
        }
        let sensitivity = |w: f64| {
            let l = plant.response(Complex::new(0.0, w))[(0, 0)] * controller_response(&ctrl, w);
            1.0 / (l + 1.0).norm()
        };
        let peak = refined_peak(&sensitivity, &grid).1;
        let grid_max = grid.iter().map(|&w| sensitivity(w)).fold(0.0, f64::max);
        for limit in [
            1.1,
            1.5,
            2.0,
            3.0,
            20.0,
            peak,
            grid_max,
            0.5 * (peak + grid_max),
        ] {
            let full = peak > limit;
            assert_eq!(
                refined_peak_exceeds(&sensitivity, &grid, limit),
                full,
                "{w_hz} Hz, limit {limit}"
            );
            above += usize::from(full);
            below += usize::from(!full);
        }
    }
    assert!(above > 10 && below > 10, "{above} {below}");
}
