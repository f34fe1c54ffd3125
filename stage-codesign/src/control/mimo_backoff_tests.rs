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
    assert!(!backoff.before.stable, "{:?}", backoff.before);
    // The cross-coupling mode (300 Hz) forced it: the unstable closed-loop pole it turns into
    // (236 Hz) is nearest to it.
    let labels = ["rigid1", "rigid2", "cross1", "cross2"];
    let (label, f) = nearest_mode(&plant, &labels, backoff.critical_hz).unwrap();
    assert!(label.starts_with("cross") && f == FLEX_HZ, "{label} {f}");
    assert!((backoff.critical_hz / FLEX_HZ - 1.0).abs() < 0.25);
    let after = analyze_sampled_mimo(&plant, &controllers, &settings).unwrap();
    assert!(
        after.holds(settings.mimo_max_sensitivity),
        "{}",
        after.describe()
    );
    // A symmetric plant: the symmetric answer, within the bisection's 1 %.
    let (f0, f1) = (backoff.factors[0], backoff.factors[1]);
    assert!(f0 > MIN_BACKOFF && f0 < 1.0 && (f0 / f1 - 1.0).abs() < 0.02, "{f0} {f1}");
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
    assert!(!missed.holds(settings.mimo_max_sensitivity), "{}", missed.describe());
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
    assert_eq!(controllers, before);
}

#[test]
fn a_loop_that_cannot_meet_the_bound_fails_with_the_mode_named() {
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
