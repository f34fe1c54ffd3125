//! The quarter-model path against the whole-stage model on the same mesh: the four symmetry
//! classes' spectra merged are the whole model's (1e-6), the mode shapes span the same spaces
//! (MAC > 0.9999, degenerate pairs compared as subspaces), the rigid modes and mass properties are
//! the same, and a layout that is not mirror-symmetric is solved whole.

use faer::linalg::solvers::Solve;
use faer::Mat;
use stage_fe::spec::{ModelChoice, Spec, ThetaP};
use stage_fe::MeshTopology;
use stage_fe::StageGeometry;
use stage_fe::SurfaceMode;
use stage_fe::{ModalAnalysis, ModalAnalyzer, SolvedModel};

fn spec(name: &str, element_size_mm: f64, model: ModelChoice) -> Spec {
    let mut s = Spec::load(format!(
        "{}/../optimizer/specs/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap();
    s.mesh.element_size_mm = element_size_mm;
    s.modes.model = model;
    s
}

fn analyze(name: &str, size_mm: f64, model: ModelChoice, theta: [f64; 5]) -> ModalAnalysis {
    ModalAnalyzer::new(&spec(name, size_mm, model))
        .analyze(&ThetaP::from_array(theta), None)
        .unwrap()
}

/// Fraction of `w`'s squared norm inside the span of `basis` (least squares).
fn captured(w: &[f64], basis: &[Vec<f64>]) -> f64 {
    let n = basis.len();
    let gram = Mat::from_fn(n, n, |i, j| dot(&basis[i], &basis[j]));
    let rhs = Mat::from_fn(n, 1, |i, _| dot(&basis[i], w));
    let c = gram.llt(faer::Side::Lower).unwrap().solve(&rhs);
    let projected: f64 = (0..n).map(|i| c[(i, 0)] * rhs[(i, 0)]).sum();
    projected / dot(w, w)
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Groups of (nearly) equal frequencies: index ranges.
fn clusters(hz: &[f64]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=hz.len() {
        if i == hz.len() || (hz[i] - hz[i - 1]) > 1e-5 * hz[i] {
            out.push(start..i);
            start = i;
        }
    }
    out
}

fn compare(name: &str, size_mm: f64, theta: [f64; 5]) {
    let full = analyze(name, size_mm, ModelChoice::Full, theta);
    let quarter = analyze(name, size_mm, ModelChoice::Auto, theta);
    assert_eq!(full.model, SolvedModel::Full);
    assert_eq!(quarter.model, SolvedModel::Quarter);
    assert_eq!(full.dofs, quarter.dofs, "{name} {theta:?}: same mesh");
    assert!((full.fe_mass_kg - quarter.fe_mass_kg).abs() < 1e-12 * full.fe_mass_kg);
    let (sf, sq) = (&full.surface, &quarter.surface);
    assert_eq!(sf.x_m.len(), sq.x_m.len());
    assert!(sf
        .x_m
        .iter()
        .zip(&sq.x_m)
        .all(|(a, b)| (a - b).abs() < 1e-15));
    assert!(sf
        .y_m
        .iter()
        .zip(&sq.y_m)
        .all(|(a, b)| (a - b).abs() < 1e-15));
    for (a, b) in [(sf.ixx_kg_m2, sq.ixx_kg_m2), (sf.iyy_kg_m2, sq.iyy_kg_m2)] {
        assert!((a - b).abs() < 1e-10 * a, "{name}: inertia {a} vs {b}");
    }
    for (rf, rq) in sf.rigid.iter().zip(&sq.rigid) {
        let err =
            rf.w.iter()
                .zip(&rq.w)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
        let scale = rf.w.iter().map(|v| v.abs()).fold(0.0, f64::max);
        assert!(
            err < 1e-9 * scale,
            "{name}: rigid {} differs by {err}",
            rf.label
        );
    }
    let mut worst_freq: f64 = 0.0;
    let mut worst_mac: f64 = 1.0;
    for (a, b) in full.flexible_hz.iter().zip(&quarter.flexible_hz) {
        worst_freq = worst_freq.max((a - b).abs() / a);
    }
    let hz = &full.flexible_hz;
    // Mode shapes over every node of the whole stage (the quarter's mirrored), in the full
    // model's node order: the top surface alone does not pin down in-plane modes.
    let (full_view, quarter_view) = (full.full_view(), quarter.full_view());
    let key = |p: [f64; 3]| p.map(|v| (v * 1e9).round() as i64);
    let index: std::collections::HashMap<[i64; 3], usize> = quarter_view
        .mesh
        .nodes_m
        .iter()
        .enumerate()
        .map(|(i, &p)| (key(p), i))
        .collect();
    let order: Vec<usize> = full_view
        .mesh
        .nodes_m
        .iter()
        .map(|&p| index[&key(p)])
        .collect();
    let shape = |view: &stage_fe::FullView<'_>, mode: usize, reorder: bool| -> Vec<f64> {
        let u = view.node_displacements(mode);
        (0..u.len())
            .flat_map(|n| u[if reorder { order[n] } else { n }])
            .collect()
    };
    let all = clusters(hz);
    // The last cluster may be cut by the mode count (half of a double mode is in the list, and
    // which combination of the pair is arbitrary): its frequencies are compared, not its shapes.
    for cluster in &all[..all.len() - 1] {
        let basis: Vec<Vec<f64>> = cluster
            .clone()
            .map(|m| shape(&quarter_view, 6 + m, true))
            .collect();
        for m in cluster.clone() {
            let mac = captured(&shape(&full_view, 6 + m, false), &basis);
            if mac < 0.9999 {
                println!(
                    "mode {m} ({} Hz, cluster {cluster:?}, class {:?}): MAC {mac}",
                    hz[m],
                    quarter.symmetry(6 + m)
                );
            }
            worst_mac = worst_mac.min(mac);
        }
        // Both bases are mass-orthonormal, so the surface norms of the cluster agree.
        let norm = |s: &[SurfaceMode]| -> f64 { s.iter().map(|m| dot(&m.w, &m.w)).sum() };
        let (nf, nq) = (
            norm(&sf.flexible[cluster.clone()]),
            norm(&sq.flexible[cluster.clone()]),
        );
        assert!(
            (nf - nq).abs() < 1e-6 * nf,
            "{name}: normalization {nf} vs {nq}"
        );
    }
    println!(
        "{name} {theta:?} at {size_mm} mm: {} DOFs, f1 {:.3} Hz, worst frequency difference {worst_freq:.1e}, worst MAC {worst_mac:.10}",
        full.dofs, hz[0]
    );
    assert!(worst_freq < 1e-6, "{name} {theta:?}: {worst_freq}");
    assert!(worst_mac > 0.9999, "{name} {theta:?}: MAC {worst_mac}");
    assert!(sq.flexible.iter().all(|m| m.symmetry.is_some()));
    // The whole-stage view of the quarter: every node of the whole mesh, the whole mass.
    let view = quarter.full_view();
    assert_eq!(3 * view.mesh.nodes_m.len(), full.dofs);
    assert_eq!(view.mesh.elements.len(), full.mesh.elements.len());
    assert!((view.mesh.mass_kg() - full.fe_mass_kg).abs() < 1e-12 * full.fe_mass_kg);
}

#[test]
fn quarter_model_matches_the_whole_stage_without_magnets() {
    // The paper's case-1 point (default mesh), the case-1 baseline optimum (wide inner ribs wider
    // than tall), and two corners of the bounds: thick plate with wide deep ribs, thin plate with
    // the inner ribs at their closest.
    compare("case1-proposed", 4.0, [1.0, 1.0, 65.87, 1.0, 12.74]);
    compare("case1-proposed", 6.0, [6.853, 1.028, 20.097, 9.486, 1.0]);
    compare("case1-proposed", 8.0, [12.0, 10.0, 130.0, 10.0, 60.0]);
    compare("case1-proposed", 8.0, [1.0, 10.0, 20.0, 1.0, 30.0]);
}

#[test]
fn quarter_model_matches_the_whole_stage_with_magnets() {
    // The case-2 proposed optimum, its baseline optimum and a thick-plate corner.
    compare("case2-proposed", 6.0, [1.0, 1.0, 64.792, 1.0, 19.488]);
    compare("case2-proposed", 6.0, [7.1, 5.9, 64.0, 5.9, 28.0]);
    compare("case2-proposed", 8.0, [12.0, 10.0, 130.0, 10.0, 1.0]);
}

#[test]
fn a_layout_off_one_mirror_symmetry_is_solved_as_the_other_half() {
    let s = spec("case1-proposed", 8.0, ModelChoice::Auto);
    let theta = ThetaP::from_array([2.0, 2.0, 65.0, 2.0, 12.0]);
    let mut geometry = StageGeometry::new(&s, &theta).unwrap();
    // Move one inner rib 3 mm off its mirror position.
    let rib = geometry
        .ribs
        .iter_mut()
        .find(|r| r.centre_m > 0.01 && r.centre_m < 0.1)
        .unwrap();
    rib.centre_m += 0.003;
    let topology = MeshTopology::new(&geometry, &s.mesh);
    assert!(!topology.is_mirror_symmetric());
    let err = topology.quarter_mesh(&geometry).unwrap_err().to_string();
    assert!(err.contains("not mirror-symmetric"), "{err}");
    let a = ModalAnalyzer::new(&s)
        .analyze_geometry(&geometry, &theta, None)
        .unwrap();
    // Still symmetric about y = 0 (the moved rib runs along y): the half y >= 0 is solved, and
    // it gives the whole model's modes.
    assert_eq!(a.model, SolvedModel::HalfY);
    assert!(a.surface.flexible.iter().all(|m| m.symmetry.is_none()));
    let mut whole = s.clone();
    whole.modes.model = ModelChoice::Full;
    let w = ModalAnalyzer::new(&whole)
        .analyze_geometry(&geometry, &theta, None)
        .unwrap();
    assert_eq!(w.model, SolvedModel::Full);
    for (h, f) in a.flexible_hz.iter().zip(&w.flexible_hz) {
        assert!((h - f).abs() < 1e-7 * f, "half {h} Hz, whole {f} Hz");
    }
    // The symmetric layout is solved as quarters.
    let b = ModalAnalyzer::new(&s).analyze(&theta, None).unwrap();
    assert_eq!(b.model, SolvedModel::Quarter);
    assert!((a.flexible_hz[0] - b.flexible_hz[0]).abs() / b.flexible_hz[0] > 1e-4);
}
