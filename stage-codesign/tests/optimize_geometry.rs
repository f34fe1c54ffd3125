//! Geometry optimization (paper eq. 2, docs/design-notes.md section 9) on a coarse mesh with the
//! production sparse eigen-solver (the sensitivities are checked against its full re-analyses).

use stage_codesign::{eigenvalue_sensitivities_with, optimize_geometry, Method, OptimizeSettings};
use stage_codesign::{optimize_geometry_from, OptimizationResult, OptimizeError};
use stage_fe::MeshTopology;
use stage_fe::StageGeometry;
use stage_fe::{sparse_solver, ModalAnalyzer};
use stage_spec::{Spec, ThetaP};

/// A case spec on a coarse mesh (seconds per analysis in the dev profile).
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

fn settings(s: &Spec, method: Method) -> OptimizeSettings {
    OptimizeSettings::from_spec(s.optimization.as_ref().unwrap()).method(method)
}

/// The semi-analytic sensitivities (no re-solve) against central finite differences of full
/// re-analyses (independent: two eigen-solves per variable).
#[test]
fn eigenvalue_sensitivities_match_finite_differences_of_reanalysis() {
    let s = coarse_spec("case1-proposed");
    let theta = ThetaP::from_array([2.0, 2.0, 70.0, 2.0, 15.0]);
    // Both are O(h^2) accurate; 1 % of the largest component of the mode's gradient.
    assert_sensitivities_match(&s, theta, [0.02, 0.02, 0.2, 0.02, 0.1], 1e-2);
}

#[test]
fn eigenvalue_sensitivities_hold_next_to_a_sliver() {
    // Ribs 0.01 mm short of or beyond the magnets' 6 mm: a layer of elements 0.01 mm thin
    // across the stage (the case-2 baseline's optimum region). Differences of the element
    // matrices at the optimizer's step gave an h_r derivative with the wrong sign here; the
    // exact element-size derivatives agree with re-analyses (steps 1e-3 mm, far inside the
    // sliver) to 1e-3 of each gradient.
    let mut s = coarse_spec("case2-baseline");
    s.mesh.element_size_mm = 8.0;
    s.mesh.min_rib_height_elements = 3;
    for h_r_mm in [5.99, 6.01] {
        let theta = ThetaP::from_array([7.95, 4.61, 20.69, 9.56, h_r_mm]);
        assert_sensitivities_match(&s, theta, [1e-3; 5], 1e-3);
    }
}

/// `eigenvalue_sensitivities_with` at the optimizer's step (1e-4 of each bound span) against
/// central differences of re-analyses with steps `h_mm`, for the first three flexible modes:
/// within `tol` of the largest component of each mode's gradient.
fn assert_sensitivities_match(s: &Spec, theta: ThetaP, h_mm: [f64; 5], tol: f64) {
    let mut an = ModalAnalyzer::with_solver(s, sparse_solver);
    let base = an.analyze(&theta, None).unwrap();
    let topology = MeshTopology::new(&StageGeometry::new(s, &theta).unwrap(), &s.mesh);
    let modes = [0, 1, 2];
    let step_mm: Vec<f64> = s
        .geometry
        .bounds
        .to_array()
        .iter()
        .map(|[lo, hi]| 1e-4 * (hi - lo))
        .collect();
    let layout = stage_fe::Layout::of_spec(s).unwrap();
    let semi = eigenvalue_sensitivities_with(&layout, &topology, &base, &modes, &step_mm).unwrap();
    for k in 0..5 {
        let mut plus = theta.to_array();
        let mut minus = theta.to_array();
        plus[k] += h_mm[k];
        minus[k] -= h_mm[k];
        let ap = an.analyze(&ThetaP::from_array(plus), Some(&base)).unwrap();
        let am = an.analyze(&ThetaP::from_array(minus), Some(&base)).unwrap();
        for (j, &mode) in modes.iter().enumerate() {
            let fd = (ap.eigenvalues[6 + mode] - am.eigenvalues[6 + mode]) / (2.0 * h_mm[k]);
            let scale = semi[j].iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            assert!(
                (semi[j][k] - fd).abs() <= tol * scale,
                "theta {:?}, mode {} variable {k}: semi-analytic {} vs finite difference {fd}",
                theta.to_array(),
                mode + 1,
                semi[j][k]
            );
        }
    }
}

/// SLP and COBYLA on case 1 (proposed): the optimum is feasible, no small mass-reducing probe is
/// feasible, and the two methods agree.
#[test]
fn slp_optimum_is_feasible_locally_optimal_and_matches_cobyla() {
    let s = coarse_spec("case1-proposed");
    let slp = optimize_geometry(&s, sparse_solver, &settings(&s, Method::Slp)).unwrap();
    let tol = 1e-3;
    assert!(slp.optimum.is_feasible(tol), "{:?}", slp.optimum.margins);
    // Mass does not depend on s (the inner ribs span the plate whatever their offset), and falls
    // with every other variable; t_b, w_e, w_i sit at their lower bounds, so the mass-reducing
    // directions left are -h_r, alone or with a change of s. Each must break a constraint.
    let [lo, hi] = [s.geometry.bounds.lower(), s.geometry.bounds.upper()];
    let mut an = ModalAnalyzer::with_solver(&s, sparse_solver);
    for ds in [0.0, 1.0, -1.0] {
        let mut t = theta_array(&slp.optimum.theta_mm);
        t[4] -= 0.02 * (hi[4] - lo[4]);
        t[2] = (t[2] + ds * 0.02 * (hi[2] - lo[2])).clamp(lo[2], hi[2]);
        let a = an.analyze(&ThetaP::from_array(t), None).unwrap();
        assert!(a.mass_kg < slp.optimum.mass_kg);
        // f_2 >= 500 Hz (the case-1 constraint) must fail at a lighter neighbour.
        assert!(
            a.flexible_hz[1] < 500.0 * (1.0 - tol),
            "feasible lighter probe {t:?}: {:?}",
            &a.flexible_hz[..3]
        );
    }
    let cobyla = optimize_geometry(&s, sparse_solver, &settings(&s, Method::Cobyla)).unwrap();
    assert!(
        cobyla.optimum.is_feasible(tol),
        "{:?}",
        cobyla.optimum.margins
    );
    println!(
        "slp: {} FE evaluations, {:.1} s, {:.4} kg {:?}\ncobyla: {} FE evaluations, {:.1} s, {:.4} kg {:?}",
        slp.fe_evaluations,
        slp.seconds,
        slp.optimum.mass_kg,
        slp.optimum.theta_mm,
        cobyla.fe_evaluations,
        cobyla.seconds,
        cobyla.optimum.mass_kg,
        cobyla.optimum.theta_mm
    );
    // Same optimum: masses within 0.5 %, rib height within 0.2 mm.
    let rel = (slp.optimum.mass_kg - cobyla.optimum.mass_kg).abs() / slp.optimum.mass_kg;
    assert!(
        rel < 5e-3,
        "slp {} kg vs cobyla {} kg",
        slp.optimum.mass_kg,
        cobyla.optimum.mass_kg
    );
    assert!((slp.optimum.theta_mm[4] - cobyla.optimum.theta_mm[4]).abs() < 0.2);
}

/// An unreachable bound ends with an error naming the violated constraint and the best design.
#[test]
fn infeasible_spec_names_the_violated_constraint() {
    let mut s = coarse_spec("case1-proposed");
    let opt = s.optimization.as_mut().unwrap();
    opt.f_high_hz = 20000.0;
    opt.max_evaluations = 60;
    let err = optimize_geometry(&s, sparse_solver, &settings(&s, Method::Slp)).unwrap_err();
    assert!(matches!(err, OptimizeError::Infeasible { .. }), "{err}");
    assert!(err.best_design().is_some());
    let err = err.to_string();
    assert!(
        err.contains("infeasible: no design satisfies f_2 >= 20000 Hz"),
        "{err}"
    );
    assert!(err.contains("converged at theta_p"), "{err}");
}

/// A budget stop says so, names every violated constraint with its shortfall, and is not
/// reported as infeasibility (#29 row 1).
#[test]
fn a_budget_stop_names_every_violated_constraint() {
    let mut s = coarse_spec("case1-proposed");
    let opt = s.optimization.as_mut().unwrap();
    opt.f_low_hz = Some(5.0);
    opt.f_high_hz = 20000.0;
    opt.max_evaluations = 2;
    let err = optimize_geometry(&s, sparse_solver, &settings(&s, Method::Slp)).unwrap_err();
    let OptimizeError::BudgetExhausted {
        used,
        budget,
        violations,
        ..
    } = &err
    else {
        panic!("expected a budget stop: {err}");
    };
    assert_eq!((*used, *budget), (2, 2));
    // f_1 <= 5 Hz, f_2 and f_3 >= 20000 Hz: all three missed, all three named.
    assert_eq!(violations.len(), 3);
    let text = err.to_string();
    assert!(text.starts_with("2 of 2 FE evaluations used"), "{text}");
    for c in ["f_1 <= 5 Hz by", "f_2 >= 20000 Hz by", "f_3 >= 20000 Hz by"] {
        assert!(text.contains(c), "{c}: {text}");
    }
    assert!(
        text.contains("raise --max-evaluations") && !text.contains("infeasible"),
        "{text}"
    );
    // The shortfall is relative to the bound: f_2 misses 20000 Hz by (20000 - f_2) / 20000.
    let best = err.best_design().unwrap();
    let f2 = best.flexible_hz[1];
    let v = violations
        .iter()
        .find(|v| v.constraint.starts_with("f_2"))
        .unwrap();
    assert!((v.relative - (1.0 - f2 / 20000.0)).abs() < 1e-12);
}

#[test]
fn optimization_table_is_validated() {
    let mut s = coarse_spec("case1-proposed");
    s.optimization.as_mut().unwrap().f_low_hz = Some(600.0);
    let err = optimize_geometry(&s, sparse_solver, &settings(&s, Method::Slp))
        .unwrap_err()
        .to_string();
    assert!(err.contains("optimization.f_low_hz"), "{err}");
    let mut s = coarse_spec("case1-proposed");
    let settings = settings(&s, Method::Slp);
    s.optimization = None;
    let err = optimize_geometry(&s, sparse_solver, &settings);
    assert!(err.unwrap_err().to_string().contains("[optimization]"));
}

#[test]
fn restart_at_the_optimum_reuses_its_analysis_and_matches_a_fresh_one() {
    // A sweep point starts at the previous optimum; when the optimizer's mesh is the optimum's own
    // mesh, the optimum's analysis is handed back instead of re-analyzed. Reference: a fresh
    // analyzer's cold analysis of the returned optimum (what every run did before).
    let s = coarse_spec("case1-proposed");
    let first = optimize_geometry(&s, sparse_solver, &settings(&s, Method::Slp)).unwrap();
    let mut restarted = s.clone();
    restarted.geometry.theta_p = ThetaP::from_array(theta_array(&first.optimum.theta_mm));
    let second = optimize_geometry(&restarted, sparse_solver, &settings(&s, Method::Slp)).unwrap();
    let rel = (second.optimum.mass_kg - first.optimum.mass_kg).abs() / first.optimum.mass_kg;
    assert!(
        rel < 1e-3,
        "{} vs {} kg",
        second.optimum.mass_kg,
        first.optimum.mass_kg
    );
    let theta = ThetaP::from_array(theta_array(&second.optimum.theta_mm));
    let fresh = ModalAnalyzer::with_solver(&s, sparse_solver)
        .analyze(&theta, None)
        .unwrap();
    for (i, (a, b)) in second
        .optimum
        .flexible_hz
        .iter()
        .zip(&fresh.flexible_hz)
        .enumerate()
    {
        assert!(
            (a - b).abs() <= 1e-8 * b,
            "mode {}: {a} vs fresh {b}",
            i + 1
        );
    }
    // The restart's mesh is the optimum's own from the start, so its optimum analysis is the
    // optimizer's (the first run's may or may not be: on this 50 mm mesh the element counts of
    // the initial design and the optimum happen to agree).
    println!(
        "first run {} FE evaluations (re-analyzed: {}), restart {} (re-analyzed: {})",
        first.fe_evaluations,
        first.optimum_reanalyzed,
        second.fe_evaluations,
        second.optimum_reanalyzed
    );
    assert!(!second.optimum_reanalyzed);
}

#[test]
fn a_handed_over_analyzer_saves_the_start_analysis_and_changes_no_result() {
    // A sweep's next point (f_2 bound 10 Hz lower) starts at the previous optimum. Reference: the
    // same optimization from a cold start there (a fresh analyzer analyzes the start first), which
    // the handed-over analyzer must reproduce with one FE evaluation fewer.
    // On the 50 mm mesh f_1 <= 50 Hz is out of reach with the magnets; the sweep test's 20 mm is not.
    let mut s = coarse_spec("case2-proposed");
    s.mesh.element_size_mm = 20.0;
    let slp = settings(&s, Method::Slp);
    let (first, handover) = optimize_geometry_from(&s, sparse_solver, &slp, None, None).unwrap();
    let handover = handover.expect("the optimum is re-analyzed on its own (graded) mesh");
    assert_eq!(handover.design_mm(), first.optimum.theta_mm);
    let mut next = s.clone();
    next.geometry.theta_p = ThetaP::from_array(theta_array(handover.design_mm()));
    let table = next.optimization.as_mut().unwrap();
    table.f_high_hz -= 10.0;
    // What may take it over: the same FE model, starting exactly there.
    assert!(handover.fits(&next, &start_of(&next)));
    let mut elsewhere = next.clone();
    elsewhere.geometry.theta_p.s_mm += 1e-9;
    let mut other_mesh = next.clone();
    other_mesh.mesh.element_size_mm = 25.0;
    let mut bare = next.clone();
    bare.magnets = None;
    for (what, other) in [
        ("start", &elsewhere),
        ("mesh", &other_mesh),
        ("magnets", &bare),
    ] {
        assert!(
            !handover.fits(other, &start_of(other)),
            "another {what} must not fit"
        );
    }
    let (cold, _) = optimize_geometry_from(&next, sparse_solver, &slp, None, None).unwrap();
    let (warm, _) =
        optimize_geometry_from(&next, sparse_solver, &slp, None, Some(handover)).unwrap();
    assert!(warm.start_adopted && !cold.start_adopted);
    assert_eq!(warm.fe_evaluations + 1, cold.fe_evaluations);
    assert_same_optimum(&warm, &cold);
    // One that does not fit is dropped: the optimization runs cold.
    let (_, handover) = optimize_geometry_from(&s, sparse_solver, &slp, None, None).unwrap();
    let (dropped, _) =
        optimize_geometry_from(&other_mesh, sparse_solver, &slp, None, handover).unwrap();
    assert!(!dropped.start_adopted);
}

/// The same optimum to rounding: design, mass, frequencies, status.
fn assert_same_optimum(a: &OptimizationResult, b: &OptimizationResult) {
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-12 * y.abs().max(1.0);
    assert_eq!(a.status, b.status);
    for (x, y) in a.optimum.theta_mm.iter().zip(&b.optimum.theta_mm) {
        assert!(
            close(*x, *y),
            "theta {:?} vs {:?}",
            a.optimum.theta_mm,
            b.optimum.theta_mm
        );
    }
    assert!(close(a.optimum.mass_kg, b.optimum.mass_kg));
    for (x, y) in a.optimum.flexible_hz.iter().zip(&b.optimum.flexible_hz) {
        assert!(close(*x, *y), "{x} vs {y} Hz");
    }
}

#[test]
fn coarse_start_reaches_the_optimum_for_fewer_fine_evaluations() {
    // Reference: the same SLP on the spec's mesh alone from the same far start (the case-1
    // baseline's 2.6 kg design). The coarse start runs most of the way on a mesh twice as coarse
    // (15 mm, 2 elements over the rib height) and must end at an optimum of the spec's 7.5 mm
    // mesh with fewer evaluations there.
    let mut s = coarse_spec("case1-baseline");
    s.mesh.element_size_mm = 7.5;
    s.mesh.min_rib_height_elements = 4;
    let single = optimize_geometry(
        &s,
        sparse_solver,
        &settings(&s, Method::Slp).coarse_start(false),
    )
    .unwrap();
    let staged = optimize_geometry(
        &s,
        sparse_solver,
        &settings(&s, Method::Slp).coarse_start(true),
    )
    .unwrap();
    assert!(single.coarse.is_none());
    let phase = staged.coarse.as_ref().expect("a coarse phase");
    assert_eq!(
        (phase.element_size_mm, phase.min_rib_height_elements),
        (15.0, 2)
    );
    let tol = 1e-3;
    assert!(single.optimizer_view.is_feasible(tol));
    assert!(
        staged.optimizer_view.is_feasible(tol),
        "{:?}",
        staged.optimizer_view
    );
    // The single level morphs the initial design's mesh (30 mm ribs 75 mm apart) all the way, and
    // its optimum is 2% infeasible on its own mesh (f_1 244.6 Hz; 0.631 kg); the coarse start
    // ends on a mesh close to its optimum's own (0.639 kg, f_1 249.7 Hz on its own mesh). So: the
    // coarse start is feasible on its own mesh and within 1.5% of the single level's mass.
    assert!(
        staged.optimum.is_feasible(2e-3),
        "{:?}",
        staged.optimum.margins
    );
    let rel = (staged.optimum.mass_kg - single.optimum.mass_kg).abs() / single.optimum.mass_kg;
    assert!(
        rel < 0.015,
        "coarse start {} kg vs single level {} kg",
        staged.optimum.mass_kg,
        single.optimum.mass_kg
    );
    let fine_evaluations = staged.fe_evaluations - phase.fe_evaluations;
    println!(
        "single level: {} evaluations; coarse start: {} coarse + {fine_evaluations} fine",
        single.fe_evaluations, phase.fe_evaluations
    );
    assert!(fine_evaluations < single.fe_evaluations);
    // The optimum reported is the spec's mesh's: a fresh analysis gives its frequencies.
    let theta = ThetaP::from_array(theta_array(&staged.optimum.theta_mm));
    let fresh = ModalAnalyzer::with_solver(&s, sparse_solver)
        .analyze(&theta, None)
        .unwrap();
    for (a, b) in staged.optimum.flexible_hz.iter().zip(&fresh.flexible_hz) {
        assert!((a - b).abs() <= 1e-8 * b, "{a} vs fresh {b}");
    }
}

/// A grid-family design vector as theta_p's array.
fn theta_array(design_mm: &[f64]) -> [f64; 5] {
    design_mm
        .try_into()
        .expect("the grid family has five variables")
}

/// The spec's own start design.
fn start_of(s: &Spec) -> Vec<f64> {
    s.geometry.theta_p.to_array().to_vec()
}
