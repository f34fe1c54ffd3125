//! The shipped case-1 ground structure (optimizer/specs/case1-ground-structure.toml): its
//! variables, its quarter model, and what distinct rib heights cost the tensor-grid mesher.

use stage_fe::{Layout, LayoutInstance, MeshTopology, ModalAnalyzer, SolvedModel};
use stage_spec::Spec;

fn shipped(name: &str) -> Spec {
    Spec::load(format!(
        "{}/../optimizer/specs/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// Every candidate present at `HEIGHT_MM` (the first version of the shipped spec's start, at
/// which docs/01 quotes the cost), or with every candidate height different (`spread`:
/// `HEIGHT_MM` + 0.25 (k - 10.5) mm for the k-th of the 20 pairs, nearly the same solid).
const HEIGHT_MM: f64 = 12.74;

/// The design of [`HEIGHT_MM`], `spread` or not; the other variables at the spec's values.
fn design(layout: &Layout, spread: bool) -> Vec<f64> {
    let mut k = 0.0;
    layout
        .names
        .iter()
        .zip(&layout.initial_mm)
        .map(|(name, &v)| {
            if name.starts_with('g') && name.ends_with("_h") {
                k += 1.0;
                HEIGHT_MM + if spread { 0.25 * (k - 10.5) } else { 0.0 }
            } else {
                v
            }
        })
        .collect()
}

#[test]
fn the_case1_ground_structure_has_forty_candidate_variables_and_a_quarter_model() {
    for name in ["case1-ground-structure", "case1-baseline-ground-structure"] {
        let spec = shipped(name);
        let layout = Layout::of_spec(&spec).unwrap();
        // t_b, w_e, h_e and 10 mirror pairs of candidates each way, a height and a width each.
        assert_eq!(layout.names.len(), 3 + 40, "{name}");
        assert_eq!(layout.ribs.len(), 4 + 2 * 19, "{name}");
        for spread in [false, true] {
            let g = layout.instantiate(&design(&layout, spread)).unwrap();
            let topology = MeshTopology::new(&g, &spec.mesh);
            assert_eq!(topology.mirrors(), [true, true], "{name}");
            let (plate, grid) = topology.dof_bounds();
            println!("{name}, heights spread {spread}: DOF bounds plate {plate}, grid {grid}");
        }
    }
}

/// One analysis each of the case-1 ground structure with all candidate heights equal and all
/// different (spread by +-2.4 mm about it): DOFs and time (a measurement, not a check: run with
/// `--ignored --nocapture`).
#[test]
#[ignore]
fn distinct_rib_heights_cost() {
    let spec = shipped("case1-ground-structure");
    let layout = Layout::of_spec(&spec).unwrap();
    for spread in [false, true] {
        let values = design(&layout, spread);
        let a = ModalAnalyzer::new(&spec)
            .analyze_design(&values, None)
            .unwrap();
        assert_eq!(a.model, SolvedModel::Quarter);
        println!(
            "heights spread {spread}: {} DOFs (whole stage), {:.1} s (mesh {:.2}, setup {:.2}, eigen {:.2}), {:.3} kg, f1 {:.1} Hz",
            a.dofs,
            a.seconds,
            a.timings.mesh_s,
            a.timings.setup_s,
            a.timings.eigen_s,
            a.mass_kg,
            a.flexible_hz[0]
        );
    }
}
