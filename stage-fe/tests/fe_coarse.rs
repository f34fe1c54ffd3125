//! The production eigen-solver on coarse stage meshes, as the geometry-optimization tests use them
//! (50 mm elements, one row through the rib: 1 mm x 50 mm x 50 mm plate elements, so K - sigma M is
//! badly conditioned), cold and warm-started after tiny design changes.
//!
//! Regression: a warm start from the previous design's modes once stalled at relative residuals
//! 3e-2 after 60 block steps (COBYLA on case 1), while its Lanczos estimates read 1e-20.

use stage_fe::{ModalAnalysis, ModalAnalyzer};
use stage_spec::{Spec, ThetaP};

fn coarse_spec(name: &str) -> Spec {
    let mut s = Spec::load(format!(
        "{}/../optimizer/specs/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    s.mesh.element_size_mm = 50.0;
    s.mesh.min_rib_height_elements = 1;
    s.modes.flexible_modes = 12;
    s
}

/// Largest relative difference of the flexible frequencies.
fn max_relative_difference(a: &ModalAnalysis, b: &ModalAnalysis) -> f64 {
    a.flexible_hz
        .iter()
        .zip(&b.flexible_hz)
        .map(|(x, y)| (x - y).abs() / y)
        .fold(0.0, f64::max)
}

/// The pair of consecutive COBYLA designs that broke the solver.
#[test]
fn warm_start_after_a_tiny_design_change_converges() {
    let s = coarse_spec("case1-proposed");
    let previous = ThetaP::from_array([
        1.0000530337424964,
        1.0001714005496447,
        68.53423617573692,
        1.0000254236280393,
        12.395381731640777,
    ]);
    let theta = ThetaP::from_array([
        1.0000389255527953,
        1.0001563450534807,
        68.53434798047772,
        1.0000142585731473,
        12.395376393673015,
    ]);
    let mut analyzer = ModalAnalyzer::new(&s);
    let before = analyzer.analyze(&previous, None).unwrap();
    let warm = analyzer.analyze(&theta, Some(&before)).unwrap();
    let cold = ModalAnalyzer::new(&s).analyze(&theta, None).unwrap();
    // Reference: the cold solve (random start) of the same design; both converge to a relative
    // residual of 1e-6 (EigenSettings::tol), so their Rayleigh quotients agree to about the
    // residual squared times the spectral spread: 5e-8 on the frequencies leaves room for it
    // (seen: 1.5e-8 on the hexahedral mesh).
    let diff = max_relative_difference(&warm, &cold);
    assert!(diff < 5e-8, "warm vs cold frequencies differ by {diff:e}");
}

/// A chain of warm-started analyses stepping every variable up and down (the pattern of an
/// optimizer's finite differences and line searches), and cold solves at the corners of the bounds.
#[test]
fn warm_chain_and_bound_corners_converge() {
    for name in ["case1-proposed", "case2-proposed"] {
        let s = coarse_spec(name);
        let [lo, hi] = [s.geometry.bounds.lower(), s.geometry.bounds.upper()];
        for corner in [lo, hi] {
            let a = ModalAnalyzer::new(&s)
                .analyze(&ThetaP::from_array(corner), None)
                .unwrap();
            assert_eq!(a.flexible_hz.len(), 12, "{name} at {corner:?}");
        }
        let start = s.geometry.theta_p.to_array();
        let mut analyzer = ModalAnalyzer::new(&s);
        let mut previous = analyzer.analyze(&s.geometry.theta_p, None).unwrap();
        for k in 0..5 {
            for step in [1e-4, -2e-4, 3e-2] {
                let mut t = start;
                t[k] = (t[k] + step * (hi[k] - lo[k])).clamp(lo[k], hi[k]);
                let theta = ThetaP::from_array(t);
                let warm = analyzer.analyze(&theta, Some(&previous)).unwrap();
                let cold = ModalAnalyzer::new(&s).analyze(&theta, None).unwrap();
                // Reference: the cold solve of the same design (see above).
                let diff = max_relative_difference(&warm, &cold);
                assert!(diff < 5e-8, "{name} {t:?}: warm vs cold differ by {diff:e}");
                previous = warm;
            }
        }
    }
}

/// A reused assembly pattern (one mesh topology) must keep the rigid modes exact when theta_p moves
/// the nodes (with the earlier rigid magnets, frozen lever arms once raised two rigid rotations
/// of case 2 to 0.12 Hz after t_b changed by 1 micrometre; the elastic magnets keep the check).
#[test]
fn reused_pattern_keeps_the_rigid_modes_of_the_magnets_exact() {
    let s = coarse_spec("case2-proposed");
    let mut t = s.geometry.theta_p.to_array();
    let mut analyzer = ModalAnalyzer::new(&s);
    analyzer.analyze(&s.geometry.theta_p, None).unwrap();
    t[0] += 0.5;
    let theta = ThetaP::from_array(t);
    let reused = analyzer.analyze(&theta, None).unwrap();
    let fresh = ModalAnalyzer::new(&s).analyze(&theta, None).unwrap();
    // Reference: the exact null space of a free body, omega = 0 (rounding: about 1e-3 Hz here,
    // the fresh analyzer's values); and the fresh analyzer's flexible modes (same mesh).
    let worst_rigid_hz = reused.rigid_hz.iter().fold(0.0_f64, |a, &f| a.max(f));
    assert!(
        worst_rigid_hz < 1e-2,
        "rigid modes {:?} Hz",
        reused.rigid_hz
    );
    let diff = max_relative_difference(&reused, &fresh);
    assert!(diff < 1e-8, "reused vs fresh pattern: {diff:e}");
}
