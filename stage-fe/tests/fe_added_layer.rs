//! The eigenvalue derivative across the topology change of a vanishing rib
//! (`ModalAnalysis::added_layer_rates`) against finite differences of the FE eigenvalues: the
//! stage analyzed without the rib (height 0, absent) and with it at small heights h.
//!
//! The stage is chosen so that the meshes with and without the rib differ only by the rib's
//! elements: the rib's faces lie on the plate's 4 mm node lines and its width (16 mm) gets 4 mm
//! elements, and there is nothing else below the plate (so the rib's z line splits no other
//! member). The difference quotient is then the FE's own: its error is the second-order term,
//! removed by Richardson extrapolation over h and 2h. The rates and the extrapolated quotient
//! agree within 0.6% on every mode checked but one (see the centred rib), so 1% bounds them.

use stage_fe::{Layout, LayoutInstance, ModalAnalyzer, SolvedModel};
use stage_spec::Spec;

/// A 120 x 96 x 2 mm aluminium plate with the ribs `ribs` (TOML), height "h".
fn spec(ribs: &str, full: bool) -> Spec {
    let model = if full { "model = \"full\"" } else { "" };
    Spec::from_toml_str(&format!(
        r#"
        name = "added-layer"
        [geometry]
        family = "layout"
        [geometry.layout]
        plate = {{ size_mm = [120, 96], thickness_mm = 2 }}
        variables = {{ h = {{ value = 0, bounds = [0, 5] }} }}
        {ribs}
        [material]
        name = "al"
        e_pa = 68.9e9
        nu = 0.33
        rho_kg_m3 = 2700.0
        [mesh]
        element_size_mm = {size}
        [modes]
        flexible_modes = 12
        {model}
        "#,
        size = std::env::var("SIZE_MM").unwrap_or("4.0".into())
    ))
    .unwrap()
}

fn rib(along: &str, centre: f64) -> String {
    format!(
        "[[geometry.layout.ribs]]\nalong = \"{along}\"\ncentre_mm = {centre}\nwidth_mm = 16\nheight_mm = \"h\"\n"
    )
}

/// Worst relative error of the rate combination dK - lambda dM against the extrapolated finite
/// difference over the first 8 flexible modes (`H_MM`, `SIZE_MM` in the environment change the
/// step and the mesh for studies).
fn check(ribs: &[(&str, f64)], full: bool, model: SolvedModel) -> f64 {
    check_each(ribs, full, model)
        .into_iter()
        .fold(0.0, f64::max)
}

/// The relative errors of [`check`], per mode.
fn check_each(ribs: &[(&str, f64)], full: bool, model: SolvedModel) -> Vec<f64> {
    let text: String = ribs.iter().map(|(a, c)| rib(a, *c)).collect();
    let spec = spec(&text, full);
    let layout = Layout::of_spec(&spec).unwrap();
    let analyze = |h: f64| {
        ModalAnalyzer::new(&spec)
            .analyze_design(&[h], None)
            .unwrap()
    };
    let base = analyze(0.0);
    assert_eq!(base.model, model);
    // The absent rib leaves the bare plate.
    assert!(layout.instantiate(&[0.0]).unwrap().ribs.is_empty());
    let h_mm: f64 = std::env::var("H_MM")
        .map(|v| v.parse().unwrap())
        .unwrap_or(0.05);
    let (one, two) = (analyze(h_mm), analyze(2.0 * h_mm));
    assert_eq!(one.model, model);
    let modes: Vec<usize> = (0..8).collect();
    let mut rates = vec![(0.0, 0.0); modes.len()];
    for i in 0..layout.ribs.len() {
        let footprint = layout.rib_footprint_m(i, &[0.0]);
        let r = base.added_layer_rates(&modes, footprint, &spec.material);
        for (acc, (k, m)) in rates.iter_mut().zip(r) {
            acc.0 += k;
            acc.1 += m;
        }
    }
    let lambda0 = &base.eigenvalues[6..];
    let mut errors = Vec::new();
    for (f, &(dk, dm)) in modes.iter().zip(&rates) {
        let l0 = lambda0[*f];
        let d1 = (one.eigenvalues[6 + f] - l0) / (h_mm * 1e-3);
        let d2 = (two.eigenvalues[6 + f] - l0) / (2.0 * h_mm * 1e-3);
        let fd = 2.0 * d1 - d2;
        let rate = dk - l0 * dm;
        println!("  dK {dk:.5e} lambda dM {:.5e}", l0 * dm);
        // Relative to the larger of the derivative and its mass term: a derivative from nearly
        // cancelling terms is only as accurate as the terms.
        let err = (rate - fd).abs() / fd.abs().max(l0 * dm);
        println!(
            "mode {f}: {:.2} Hz, d lambda/dh: rates {rate:.5e}, FD {fd:.5e} (h: {d1:.5e}, 2h: {d2:.5e}), rel. err {err:.2e}",
            base.flexible_hz[*f]
        );
        errors.push(err);
    }
    errors
}

#[test]
fn a_rib_along_x_on_the_whole_model() {
    let err = check(&[("x", 20.0)], true, SolvedModel::Full);
    assert!(err < 1e-2, "{err}");
}

#[test]
fn a_rib_along_y_on_the_whole_model() {
    let err = check(&[("y", -20.0)], true, SolvedModel::Full);
    assert!(err < 1e-2, "{err}");
}

/// A mirror pair on the quarter model: the rib at -20 mm lies outside the solved quarter (its
/// clipped footprint adds nothing), the one at +20 mm gives the pair's derivative.
#[test]
fn a_mirror_pair_along_x_on_the_quarter_model() {
    let err = check(&[("x", -20.0), ("x", 20.0)], false, SolvedModel::Quarter);
    assert!(err < 1e-2, "{err}");
}

#[test]
fn a_mirror_pair_along_y_on_the_quarter_model() {
    let err = check(&[("y", -20.0), ("y", 20.0)], false, SolvedModel::Quarter);
    assert!(err < 1e-2, "{err}");
}

/// A rib centred on the mirror plane x = 0 is clipped to its half x >= 0 in the quarter model.
/// One mode (the 6th, odd about x = 0: the rib lies on its nodal line and feels its twist only)
/// is the exception to the 1% agreement: the FE's own difference quotient on the 4 mm mesh is 20%
/// below the rate, 3.6% on a 2 mm mesh (where the rate moves by 5%): the 4 mm FE, not the rate,
/// is unconverged there, so this test bounds that mode at 25% and the others at 1%.
#[test]
fn a_centred_rib_along_y_on_the_quarter_model() {
    let errors = check_each(&[("y", 0.0)], false, SolvedModel::Quarter);
    let mut sorted = errors.clone();
    sorted.sort_by(f64::total_cmp);
    assert!(sorted[sorted.len() - 2] < 1e-2, "{errors:?}");
    assert!(sorted[sorted.len() - 1] < 0.25, "{errors:?}");
}

/// A rib grown deeper than the crossing rib whose bottom z line it shares: the shared line
/// splits (a topology change like a rib appearing) and a layer grows under the rib's bottom face
/// (`added_layer_rates_at`). Both ribs are 3.9 mm tall, two element layers each, and stay so;
/// the new z line adds one thin layer under the grown rib and changes nothing else.
#[test]
fn a_rib_grown_below_a_shared_bottom_line_adds_a_layer_under_its_bottom_face() {
    let ribs = "[[geometry.layout.ribs]]\nalong = \"x\"\ncentre_mm = 20\nwidth_mm = 16\nheight_mm = 3.9\n\
                [[geometry.layout.ribs]]\nalong = \"y\"\ncentre_mm = -20\nwidth_mm = 16\nheight_mm = \"3.9 + h\"\n";
    let spec = spec(ribs, true);
    let layout = Layout::of_spec(&spec).unwrap();
    let analyze = |h: f64| {
        ModalAnalyzer::new(&spec)
            .analyze_design(&[h], None)
            .unwrap()
    };
    let h_mm = 0.05;
    let (base, one, two) = (analyze(0.0), analyze(h_mm), analyze(2.0 * h_mm));
    // The grown rib's footprint (25 x 5 nodes on the 4 mm lines across 96 mm) gets a node layer.
    assert_eq!(one.dofs, base.dofs + 3 * 25 * 5);
    let modes: Vec<usize> = (0..8).collect();
    let footprint = layout.rib_footprint_m(1, &[0.0]);
    let rates = base.added_layer_rates_at(&modes, footprint, Some(-5.9e-3), &spec.material);
    // The plate bottom under the rib is covered: nothing grows there.
    let covered = base.added_layer_rates(&modes, footprint, &spec.material);
    assert!(covered.iter().all(|&(k, m)| k == 0.0 && m == 0.0));
    for (f, &(dk, dm)) in modes.iter().zip(&rates) {
        let l0 = base.eigenvalues[6 + f];
        let d1 = (one.eigenvalues[6 + f] - l0) / (h_mm * 1e-3);
        let d2 = (two.eigenvalues[6 + f] - l0) / (2.0 * h_mm * 1e-3);
        let fd = 2.0 * d1 - d2;
        let rate = dk - l0 * dm;
        let err = (rate - fd).abs() / fd.abs().max(l0 * dm);
        println!("mode {f}: rates {rate:.5e}, FD {fd:.5e}, rel. err {err:.2e}");
        assert!(err < 1e-2, "mode {f}: {err}");
    }
}
