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
fn backoff_finds_the_largest_stable_common_factor() {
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

    let factor = mimo_backoff(&plant, &mut controllers, &settings).unwrap();
    println!("back-off factor {factor}");
    assert!(factor > MIN_BACKOFF && factor < 1.0, "factor {factor}");
    assert!(mimo_loop_stable(&plant, &controllers).unwrap());
    for ctrl in &controllers {
        let w = tuned_bandwidth_rad_s(ctrl);
        assert!((w / (factor * target_rad_s) - 1.0).abs() < 1e-9, "{w}");
        assert!(reference_stable(ctrl, &settings));
    }
    // Largest within the search's 1%: 2% more bandwidth is unstable by the reference.
    let above = tune_channel(&plant.channel(0), 1.02 * factor * target_rad_s, &settings).unwrap();
    assert!(!reference_stable(&above, &settings));
}

#[test]
fn stable_siso_designs_are_left_alone() {
    let settings = ControlSettings::default();
    let mut plant = cross_coupled_plant();
    plant.input[(2, 0)] = 0.05;
    plant.input[(3, 1)] = 0.05;
    let mut controllers: Vec<Controller> = (0..2)
        .map(|k| tune_channel(&plant.channel(k), TWO_PI * 100.0, &settings).unwrap())
        .collect();
    let before = controllers.clone();
    assert_eq!(
        mimo_backoff(&plant, &mut controllers, &settings).unwrap(),
        1.0
    );
    assert_eq!(controllers, before);
}
