//! Geometry optimization over a layout's named variables (docs/07-geometry-optimization.md): the
//! sensitivities of a rib ground structure against finite differences of full re-analyses (the
//! independent reference: two eigen-solves per variable), the user's linear constraints in the
//! SLP, and a ground-structure optimization whose ribs vanish.

use stage_codesign::{eigenvalue_sensitivities_with, optimize_geometry, Method, OptimizeSettings};
use stage_fe::{sparse_solver, Layout, LayoutInstance, MeshTopology, ModalAnalyzer};
use stage_spec::Spec;

/// A 200 x 160 x `t_b` aluminium plate, a perimeter rib (w_e, h_e) and a ground structure with
/// candidates at 0 and +-40 mm (along y) and 0, +-40 (along x), on a coarse mesh; `extra` adds
/// TOML at the end of the layout table (e.g. `values`).
fn ground_structure_spec(values: &str, optimization: &str) -> Spec {
    Spec::from_toml_str(&format!(
        r#"
        name = "small-ground-structure"
        [geometry]
        family = "layout"
        [geometry.layout]
        plate = {{ size_mm = [200, 160], thickness_mm = "t_b" }}
        [geometry.layout.variables]
        t_b = {{ value = 2.0, bounds = [1.0, 6.0] }}
        w_e = {{ value = 3.0, bounds = [1.0, 8.0] }}
        h_e = {{ value = 10.0, bounds = [1.0, 30.0] }}
        [[geometry.layout.ribs]]
        along = "y"
        centre_mm = "-(100 - 0.5*w_e)"
        width_mm = "w_e"
        height_mm = "h_e"
        [[geometry.layout.ribs]]
        along = "y"
        centre_mm = "100 - 0.5*w_e"
        width_mm = "w_e"
        height_mm = "h_e"
        [[geometry.layout.ribs]]
        along = "x"
        centre_mm = "-(80 - 0.5*w_e)"
        width_mm = "w_e"
        height_mm = "h_e"
        [[geometry.layout.ribs]]
        along = "x"
        centre_mm = "80 - 0.5*w_e"
        width_mm = "w_e"
        height_mm = "h_e"
        [geometry.layout.ground_structure]
        pitch_mm = [40, 40]
        margin_mm = 30
        height_mm = {{ value = 0.0, bounds = [0.0, 30.0] }}
        width_mm = {{ value = 3.0, bounds = [1.0, 8.0] }}
        {values}
        [material]
        name = "al"
        e_pa = 68.9e9
        nu = 0.33
        rho_kg_m3 = 2700.0
        [mesh]
        element_size_mm = 10.0
        min_rib_height_elements = 2
        [modes]
        flexible_modes = 12
        {optimization}
        "#
    ))
    .unwrap()
}

/// Semi-analytic sensitivities of the first three flexible modes against central differences of
/// re-analyses (forward differences from an absent rib, which has no negative side), for every
/// variable of a ground structure with ribs of distinct heights (node-line motion, exact for the
/// discrete model), of equal heights sharing a bottom line (the bottom faces' shape derivative)
/// and absent ones (the plate-bottom layer).
#[test]
fn ground_structure_sensitivities_match_finite_differences_of_reanalysis() {
    // gx0 and gy0 share their bottom line with the perimeter (10 mm); gx40 is 7 mm; gy40 absent.
    let s = ground_structure_spec(
        "values = { gx0_h = 10.0, gy0_h = 10.0, gx40_h = 7.0, gx40_w = 4.0 }",
        "",
    );
    let layout = Layout::of_spec(&s).unwrap();
    assert_eq!(layout.names.len(), 3 + 8, "{:?}", layout.names);
    let design = layout.initial_mm.clone();
    let mut an = ModalAnalyzer::with_solver(&s, sparse_solver);
    let base = an.analyze_design(&design, None).unwrap();
    let topology = MeshTopology::new(&layout.instantiate(&design).unwrap(), &s.mesh);
    let modes = [0, 1, 2];
    let step_mm: Vec<f64> = layout
        .bounds_mm
        .iter()
        .map(|[lo, hi]| 1e-4 * (hi - lo))
        .collect();
    let semi = eigenvalue_sensitivities_with(&layout, &topology, &base, &modes, &step_mm).unwrap();
    let h_mm = 0.02;
    for (k, name) in layout.names.iter().enumerate() {
        let mut at = |dv: f64| {
            let mut v = design.clone();
            v[k] += dv;
            an.analyze_design(&v, None).unwrap()
        };
        let absent_growth = design[k] == 0.0;
        let (plus, minus, span) = if absent_growth {
            // A new rib's bottom line changes the element layers of every rib (their z counts
            // share it), so lambda(h) jumps from lambda(0) by the re-discretization: difference
            // two heights that both have the line.
            (at(2.0 * h_mm), at(h_mm), h_mm)
        } else {
            (at(h_mm), at(-h_mm), 2.0 * h_mm)
        };
        // Node-line motion: the FE's own derivative (the differences' O(h^2) error only). Shared
        // bottom lines and absent ribs: a shape derivative of the continuum evaluated on the FE
        // mode, against the FE's difference quotient (the discretization shows, and a forward
        // difference keeps its O(h) term); what the SLP needs is the direction.
        let shared = ["gx0_h", "gy0_h", "h_e"].contains(&name.as_str());
        // An absent rib's rate (measured: within 6% of the largest component here) is exact in
        // the limit (stage-fe/tests/fe_added_layer.rs: 1% on aligned meshes); on this 10 mm mesh
        // the 3 mm footprint cuts the elements, so modes it barely moves are off relatively.
        let tol = if absent_growth || shared { 0.1 } else { 2e-3 };
        for (j, &mode) in modes.iter().enumerate() {
            let fd = (plus.eigenvalues[6 + mode] - minus.eigenvalues[6 + mode]) / span;
            let scale = semi[j].iter().fold(0.0_f64, |a, v| a.max(v.abs()));
            let err = (semi[j][k] - fd).abs() / scale;
            println!(
                "{name:>7} mode {}: semi-analytic {:+.6e} finite difference {fd:+.6e} ({:.2e} of the gradient)",
                mode + 1,
                semi[j][k],
                err
            );
            assert!(
                err <= tol,
                "{name}, mode {}: semi-analytic {} vs finite difference {fd}",
                mode + 1,
                semi[j][k]
            );
        }
    }
}

/// A linear constraint between variables the user writes holds at the optimum, and binds: the
/// unconstrained optimum violates it, so the LP (not luck) kept it. (The masses are not
/// compared: the problem is not convex, and the two runs end at different local optima.)
#[test]
fn the_users_linear_constraints_hold_at_the_optimum() {
    let optimization = "[optimization]\nlow_modes = 0\nf_high_hz = 300.0\nhigh_modes = 1\nmax_evaluations = 40\ncoarse_start = false";
    let free = ground_structure_spec("values = { gx0_h = 10.0, gy0_h = 10.0 }", optimization);
    let mut bound = free.clone();
    let text = "h_e >= 2*w_e + 4";
    bound
        .geometry
        .layout
        .as_mut()
        .unwrap()
        .constraints
        .push(text.into());
    let settings = |s: &Spec| {
        OptimizeSettings::from_spec(s.optimization.as_ref().unwrap()).method(Method::Slp)
    };
    let layout = Layout::of_spec(&bound).unwrap();
    let lhs = |design: &[f64]| layout.constraints[0].lhs.eval_mm(design);
    let unconstrained = optimize_geometry(&free, sparse_solver, &settings(&free)).unwrap();
    let constrained = optimize_geometry(&bound, sparse_solver, &settings(&bound)).unwrap();
    println!(
        "unconstrained {:.4} kg, h_e - 2 w_e - 4 = {:+.3} mm; constrained {:.4} kg, {:+.3} mm",
        unconstrained.optimum.mass_kg,
        -lhs(&unconstrained.optimum.theta_mm),
        constrained.optimum.mass_kg,
        -lhs(&constrained.optimum.theta_mm)
    );
    assert!(
        lhs(&unconstrained.optimum.theta_mm) > 0.1,
        "the test needs a binding constraint"
    );
    assert!(lhs(&constrained.optimum.theta_mm) <= 1e-6);
    assert!(constrained.optimum.is_feasible(1e-3));
}

/// COBYLA takes the same constraint list (frequencies and the user's linear constraints).
#[test]
fn cobyla_keeps_the_users_linear_constraints() {
    let optimization = "[optimization]\nlow_modes = 0\nf_high_hz = 300.0\nhigh_modes = 1\nmax_evaluations = 60\ncoarse_start = false\nmethod = \"cobyla\"";
    let mut s = ground_structure_spec("values = { gx0_h = 10.0, gy0_h = 10.0 }", optimization);
    s.geometry
        .layout
        .as_mut()
        .unwrap()
        .constraints
        .push("h_e >= 2*w_e + 4".into());
    let layout = Layout::of_spec(&s).unwrap();
    let settings = OptimizeSettings::from_spec(s.optimization.as_ref().unwrap());
    let r = optimize_geometry(&s, sparse_solver, &settings).unwrap();
    assert!(layout.constraints[0].lhs.eval_mm(&r.optimum.theta_mm) <= 1e-6);
}
