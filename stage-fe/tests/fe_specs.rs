//! Every shipped spec analyzes at its initial design on its own (default) mesh: the four case
//! specs are what users and the studies start from. References: the solver's own definition of
//! convergence (relative residual below tolerance, exactly 6 rigid modes) and the contract of
//! `optimizer modes` (>= 12 flexible modes, ascending). This caught a stalled eigen-solve of the
//! case-2 baseline at 4 mm (the last wanted pair at 3e-6 > 1e-6 after 60 block steps).

use stage_fe::ModalAnalyzer;
use stage_spec::Spec;

#[test]
fn every_shipped_spec_analyzes_at_its_initial_design() {
    for name in [
        "case1-proposed",
        "case1-baseline",
        "case2-proposed",
        "case2-baseline",
    ] {
        let path = format!(
            "{}/../optimizer/specs/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        let spec = Spec::load(&path).unwrap();
        let analysis = ModalAnalyzer::new(&spec)
            .analyze(&spec.geometry.theta_p, None)
            .unwrap_or_else(|e| panic!("{name}: {e:#}"));
        assert!(analysis.flexible_hz.len() >= 12, "{name}");
        assert!(
            analysis.flexible_hz.windows(2).all(|w| w[0] <= w[1]),
            "{name}: ascending"
        );
        assert!(
            analysis.rigid_hz.iter().all(|f| *f < 1.0),
            "{name}: rigid modes"
        );
        assert!(analysis.flexible_hz[0] > 1.0, "{name}: no mechanism");
    }
}
