//! The ribbed stage against the paper's case-1 point (DESIGN.md section 3).

mod fe_support;

use optimizer::modes::ModalAnalyzer;
use optimizer::spec::{Spec, ThetaP};

fn spec(name: &str) -> Spec {
    Spec::load(format!("{}/specs/{name}.toml", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

#[test]
fn probe_case1_point() {
    let s = spec("case1-proposed");
    let mut an = ModalAnalyzer::with_solver(&s, fe_support::reference_factory);
    let r = an
        .analyze(&ThetaP::from_array([1.0, 1.0, 65.87, 1.0, 12.74]), None)
        .unwrap();
    println!(
        "dofs {} mass {} fe {} rigid {:?}\nflex {:?}\n{:?}",
        r.dofs, r.mass_kg, r.fe_mass_kg, r.rigid_hz, r.flexible_hz, r.timings
    );
}
