use super::*;

const TWO_PI: f64 = 2.0 * PI;
/// Cross-coupling modes: 300 Hz, 2% damping, residue relative to the rigid body's 1/m.
const FLEX_HZ: f64 = 300.0;
const FLEX_ZETA: f64 = 0.02;
const CROSS_RESIDUE: f64 = 1.5;

/// Two channels, each a unit-mass rigid body, coupled only through two flexible modes: one
/// driven by input 1 and seen by output 2, the other driven by input 2 and seen by output 1.
/// Each channel's own (diagonal) plant is the bare rigid body, so the SISO designs do not see
/// the coupling: G = [[P, F], [F, P]] with P = 1/s^2, F = r / (s^2 + 2 zeta w s + w^2).
fn cross_coupled_plant() -> ModalPlant {
    let w = TWO_PI * FLEX_HZ;
    ModalPlant {
        omega_rad_s: vec![0.0, 0.0, w, w],
        zeta: vec![0.0, 0.0, FLEX_ZETA, FLEX_ZETA],
        input: DMatrix::from_row_slice(
            4,
            2,
            &[1.0, 0.0, 0.0, 1.0, CROSS_RESIDUE, 0.0, 0.0, CROSS_RESIDUE],
        ),
        output: DMatrix::from_row_slice(2, 4, &[1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0]),
    }
}

/// The SISO plant P + sign F: with the same controller C on both channels, the MIMO loop of
/// [[P, F], [F, P]] is stable exactly when the SISO loops of C (P + F) and C (P - F) both are
/// (the eigenvectors [1, 1] and [1, -1] decouple it). This is the reference.
fn eigen_channel(sign: f64) -> ModalPlant {
    let w = TWO_PI * FLEX_HZ;
    ModalPlant {
        omega_rad_s: vec![0.0, w],
        zeta: vec![0.0, FLEX_ZETA],
        input: DMatrix::from_row_slice(2, 1, &[1.0, sign * CROSS_RESIDUE]),
        output: DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
    }
}

fn reference_stable(ctrl: &Controller, settings: &ControlSettings) -> bool {
    [1.0, -1.0].iter().all(|&sign| {
        analyze_channel(&eigen_channel(sign), ctrl, settings)
            .unwrap()
            .stable
    })
}

#[test]
fn backoff_meets_the_sampled_mimo_bound_and_not_more() {
    let settings = ControlSettings::default();
    let plant = cross_coupled_plant();
    let target_rad_s = TWO_PI * 100.0;
    let mut controllers: Vec<Controller> = (0..2)
        .map(|k| tune_channel(&plant.channel(k), target_rad_s, &settings).unwrap())
        .collect();
    // Each channel alone is a rigid body tuned at 100 Hz: stable with the textbook margins.
    for (k, ctrl) in controllers.iter().enumerate() {
        assert!(
            analyze_channel(&plant.channel(k), ctrl, &settings)
                .unwrap()
                .stable
        );
    }
    // The coupled loop is not, by the MIMO poles and by the eigen-channel reference.
    assert!(!mimo_loop_stable(&plant, &controllers).unwrap());
    assert!(!reference_stable(&controllers[0], &settings));

    let backoff = mimo_backoff(&plant, &mut controllers, &[true, true], &settings).unwrap();
    assert!(backoff.met);
    let before = backoff.before.clone().unwrap();
    assert!(!before.stable, "{before:?}");
    // The cross-coupling mode (300 Hz) forced it: the unstable closed-loop pole it turns into
    // (236 Hz) is nearest to it.
    let labels = ["rigid1", "rigid2", "cross1", "cross2"];
    let (label, f) = nearest_mode(&plant, &labels, before.critical_hz()).unwrap();
    assert!(label.starts_with("cross") && f == FLEX_HZ, "{label} {f}");
    assert!((before.critical_hz() / FLEX_HZ - 1.0).abs() < 0.25);
    let after = analyze_sampled_mimo(&plant, &controllers, &settings).unwrap();
    assert!(
        after.holds(settings.mimo_max_sensitivity),
        "{}",
        after.describe()
    );
    // A symmetric plant: the symmetric answer, within the bisection's 1 %.
    let (f0, f1) = (backoff.factors[0], backoff.factors[1]);
    assert!(
        f0 > MIN_BACKOFF && f0 < 1.0 && (f0 / f1 - 1.0).abs() < 0.02,
        "{f0} {f1}"
    );
    for ctrl in &controllers {
        assert!(reference_stable(ctrl, &settings));
    }
    // Not more than needed: 2 % more bandwidth on both channels misses the bound (the
    // bisection stops within 1 % of its failing end).
    let above: Vec<Controller> = (0..2)
        .map(|k| {
            tune_channel(
                &plant.channel(k),
                1.02 * backoff.factors[k] * target_rad_s,
                &settings,
            )
            .unwrap()
        })
        .collect();
    let missed = analyze_sampled_mimo(&plant, &above, &settings).unwrap();
    assert!(
        !missed.holds(settings.mimo_max_sensitivity),
        "{}",
        missed.describe()
    );
    // Never on the stability boundary: the delivered loop keeps the damping margin.
    assert!(after.min_damping >= damping_margin(&plant));
}

#[test]
fn designs_that_meet_the_bound_are_left_alone() {
    let settings = ControlSettings::default();
    let mut plant = cross_coupled_plant();
    plant.input[(2, 0)] = 0.05;
    plant.input[(3, 1)] = 0.05;
    let mut controllers: Vec<Controller> = (0..2)
        .map(|k| tune_channel(&plant.channel(k), TWO_PI * 100.0, &settings).unwrap())
        .collect();
    let before = controllers.clone();
    let backoff = mimo_backoff(&plant, &mut controllers, &[true, true], &settings).unwrap();
    assert!(backoff.met);
    assert_eq!(backoff.factors, vec![1.0, 1.0]);
    assert!(backoff.before.is_none());
    assert_eq!(controllers, before);
}

#[test]
fn an_impossible_bound_is_reported_unmet_and_changes_nothing() {
    // An impossible bound below 1.2 on a loop whose rigid channels alone peak at 1.63.
    let settings = ControlSettings::default().with_mimo_max_sensitivity(1.2);
    let plant = cross_coupled_plant();
    let mut controllers: Vec<Controller> = (0..2)
        .map(|k| tune_channel(&plant.channel(k), TWO_PI * 100.0, &settings).unwrap())
        .collect();
    let before = controllers.clone();
    let backoff = mimo_backoff(&plant, &mut controllers, &[true, true], &settings).unwrap();
    assert!(!backoff.met);
    assert_eq!(controllers, before);
}

#[test]
fn per_channel_factors_reach_the_bound_where_no_common_factor_does() {
    // Channel 2 is the collocated plant of `robust_bandwidths_need_not_form_an_interval`
    // (rigid body + a 200 Hz mode of residue 10, here 5 % damped): robust up to ~9 Hz and again
    // only from about 2 kHz on, so at its 2 kHz design every common factor down to MIN_BACKOFF
    // (40 Hz) puts it in the hole. Channel 1, a rigid body at 100 Hz, couples to it through the two 300 Hz cross
    // modes; with channel 2's high gain the coupled loop of channel 1 sees G11 - G12 G21 / G22,
    // whose 300 Hz resonance only a lower channel-1 bandwidth can live with (cross residue 0.3).
    // So no common factor meets the criterion, and backing off channel 1 alone does.
    let settings = ControlSettings::default()
        .with_sample_time_s(1e-6)
        .with_bandwidth_range_hz(1.0, 10_000.0);
    let w = TWO_PI * FLEX_HZ;
    let w2 = TWO_PI * 200.0;
    let plant = ModalPlant {
        omega_rad_s: vec![0.0, 0.0, w, w, w2],
        zeta: vec![0.0, 0.0, FLEX_ZETA, FLEX_ZETA, 0.05],
        input: DMatrix::from_row_slice(5, 2, &[1.0, 0.0, 0.0, 1.0, 0.3, 0.0, 0.0, 0.3, 0.0, 10.0]),
        output: DMatrix::from_row_slice(2, 5, &[1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 1.0, 0.0, 1.0]),
    };
    let targets_rad_s = [TWO_PI * 100.0, TWO_PI * 2000.0];
    for (k, &target) in targets_rad_s.iter().enumerate() {
        assert!(
            is_robust(&plant.channel(k), target, &settings).unwrap(),
            "channel {k}"
        );
    }
    assert!(!is_robust(&plant.channel(1), MIN_BACKOFF * targets_rad_s[1], &settings).unwrap());
    let mut controllers: Vec<Controller> = (0..2)
        .map(|k| tune_channel(&plant.channel(k), targets_rad_s[k], &settings).unwrap())
        .collect();
    let backoff = mimo_backoff(&plant, &mut controllers, &[true, true], &settings).unwrap();
    assert!(!backoff.before.unwrap().holds(settings.mimo_max_sensitivity));
    assert_eq!(backoff.common_factor, None);
    assert!(backoff.met);
    assert_eq!(backoff.factors[1], 1.0);
    assert!(backoff.factors[0] < 1.0);
    let after = analyze_sampled_mimo(&plant, &controllers, &settings).unwrap();
    assert!(
        after.holds(settings.mimo_max_sensitivity),
        "{}",
        after.describe()
    );
    assert!(is_robust(
        &plant.channel(0),
        tuned_bandwidth_rad_s(&controllers[0]),
        &settings
    )
    .unwrap());
}
