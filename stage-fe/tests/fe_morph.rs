//! A modal analyzer reuses the mesh topology, assembly pattern and symbolic factorization of its
//! first design for later designs (the optimizer's inner loop). Reference: a fresh analyzer of the
//! same design, whose mesh is built from scratch. When the element counts coincide the two meshes
//! are identical, so the frequencies must agree to solver tolerance; with magnets, whose z lines
//! move with t_b.

use stage_fe::ModalAnalyzer;
use stage_spec::{Spec, ThetaP};

fn coarse_case2_baseline() -> Spec {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../optimizer/specs/case2-baseline.toml"
    ))
    .unwrap();
    Spec::from_toml_str(&text.replace("element_size_mm = 4.0", "element_size_mm = 12.0")).unwrap()
}

#[test]
fn a_morphed_mesh_with_magnets_gives_the_fresh_analysis() {
    let spec = coarse_case2_baseline();
    let first = ThetaP::from_array([6.0, 5.0, 75.0, 5.0, 30.0]);
    // Plate and rib height change (the magnets' nodes move in z), counts do not.
    let second = ThetaP::from_array([5.5, 5.0, 75.0, 5.0, 29.0]);
    let mut reused = ModalAnalyzer::new(&spec);
    reused.analyze(&first, None).unwrap();
    let morphed = reused.analyze(&second, None).unwrap();
    let fresh = ModalAnalyzer::new(&spec).analyze(&second, None).unwrap();
    assert_eq!(morphed.dofs, fresh.dofs);
    for (i, (a, b)) in morphed
        .flexible_hz
        .iter()
        .zip(&fresh.flexible_hz)
        .enumerate()
    {
        assert!(
            (a / b - 1.0).abs() < 1e-6,
            "flexible mode {}: morphed {a} Hz vs fresh {b} Hz",
            i + 1
        );
    }
}
