//! Cost of one SLP iteration's sensitivities against the number of design variables (issue 28):
//! the case-1 ground structure (optimizer/specs/case1-ground-structure.toml, 43 variables) with
//! all variables free against the same stage with only five free (t_b, w_e, h_e and the centre
//! ribs' heights; the others fixed by bounds lo = hi), on the same analysis, interleaved.
//!
//!   cargo bench -p stage-codesign --bench layout_variables   (or scripts/bench-layout-variables.sh)

use stage_codesign::eigenvalue_sensitivities_with;
use stage_fe::{sparse_solver, Layout, LayoutInstance, MeshTopology, ModalAnalyzer};
use stage_spec::Spec;
use std::time::Instant;

const FREE_IN_FIVE: [&str; 5] = ["t_b_mm", "w_e_mm", "h_e_mm", "gx0_h", "gy0_h"];

fn main() {
    let path = format!(
        "{}/../optimizer/specs/case1-ground-structure.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let mut spec = Spec::load(&path).expect("the case-1 ground-structure spec");
    if let Ok(size) = std::env::var("ELEMENT_SIZE_MM") {
        spec.mesh.element_size_mm = size.parse().expect("ELEMENT_SIZE_MM is a number");
    }
    let all = Layout::of_spec(&spec).expect("compiles");
    // Distinct rib heights (the node-line path of every height, as after a few SLP steps).
    let mut design = all.initial_mm.clone();
    for (k, name) in all.names.iter().enumerate() {
        if name.ends_with("_h") {
            design[k] = 6.0 + 0.25 * k as f64;
        }
    }
    let mut five = all.clone();
    for (k, name) in five.names.iter().enumerate() {
        if !FREE_IN_FIVE.contains(&name.as_str()) {
            five.bounds_mm[k] = [design[k], design[k]];
        }
    }
    let mut analyzer = ModalAnalyzer::with_solver(&spec, sparse_solver);
    let t = Instant::now();
    let analysis = analyzer.analyze_design(&design, None).expect("analysis");
    let analysis_s = t.elapsed().as_secs_f64();
    let topology = MeshTopology::new(&all.instantiate(&design).unwrap(), &spec.mesh);
    let modes = [0, 1, 2];
    let steps = |layout: &Layout| -> Vec<f64> {
        layout
            .bounds_mm
            .iter()
            .map(|[lo, hi]| 1e-4 * (hi - lo))
            .collect()
    };
    println!(
        "machine: {} cores, load {}",
        std::thread::available_parallelism().map_or(1, |n| n.get()),
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    println!(
        "stage: {} ({} DOFs, {:?}), one FE analysis {analysis_s:.2} s",
        spec.name, analysis.dofs, analysis.model
    );
    let mut seconds = [Vec::new(), Vec::new()];
    for _ in 0..3 {
        for (slot, layout) in [&five, &all].into_iter().enumerate() {
            let t = Instant::now();
            eigenvalue_sensitivities_with(layout, &topology, &analysis, &modes, &steps(layout))
                .expect("sensitivities");
            seconds[slot].push(t.elapsed().as_secs_f64());
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (s5, s43) = (median(&mut seconds[0]), median(&mut seconds[1]));
    println!("sensitivities,  5 free variables: {s5:.3} s (median of 3)");
    println!(
        "sensitivities, {} free variables: {s43:.3} s (median of 3)",
        all.names.len()
    );
    println!(
        "ratio {:.2} for {:.1}x the variables; per SLP iteration (analysis + sensitivities) {:.2}",
        s43 / s5,
        all.names.len() as f64 / 5.0,
        (analysis_s + s43) / (analysis_s + s5)
    );
}
