//! The stage model against an independent solid reference: CalculiX (Debian's `calculix-ccx` 2.20)
//! with 20-node hexahedra (C3D20R), magnets as elastic NdFeB blocks bonded under the plate, at 17
//! designs spread over the bounds of both cases (the two case-2 optima of issue 13, the case-1
//! points, deep ribs, thick plates, wide shallow ribs, the bounds' corners and a seeded Latin
//! hypercube), each with a mesh convergence check. The committed values and the script that
//! regenerates them: `scripts/solid-reference/` (`run_reference.py`, about 2 hours).
//!
//! Requirement (issue 13): at the default mesh, the first 6 flexible frequencies within 2% of the
//! solid model at every design, and the FE mass equal to the closed form.

mod solid_reference;

use solid_reference::{check_designs, designs, reference};
use stage_fe::ModalAnalyzer;
use stage_spec::{Spec, ThetaP};

fn spec(magnets: bool) -> Spec {
    // Both cases share the bounds; the magnet spec adds the four corner magnets.
    let name = if magnets {
        "case2-proposed"
    } else {
        "case1-proposed"
    };
    Spec::load(format!(
        "{}/../optimizer/specs/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// Every reference design with or without magnets (mass exact, first 6 flexible modes within
/// 2%): returns the worst relative error.
fn check(magnets: bool) -> f64 {
    let reference = reference();
    let designs = designs(&reference, |d| d["magnets"].as_bool() == Some(magnets));
    assert!(designs.len() >= 4, "{} designs", designs.len());
    let spec = spec(magnets);
    check_designs(&designs, |d| {
        let theta: Vec<f64> = serde_json::from_value(d["theta_p_mm"].clone()).unwrap();
        let theta = ThetaP::from_array(theta.try_into().unwrap());
        ModalAnalyzer::new(&spec).analyze(&theta, None).unwrap()
    })
}

#[test]
fn stages_without_magnets_match_the_calculix_solid_within_2_percent() {
    check(false);
}

#[test]
fn stages_with_elastic_magnets_match_the_calculix_solid_within_2_percent() {
    check(true);
}
