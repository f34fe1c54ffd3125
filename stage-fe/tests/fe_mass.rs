//! FE mass against the closed-form solid (geometry) and the closed form against hand computations.

use faer::Mat;
use stage_fe::AssemblyPattern;
use stage_fe::MeshTopology;
use stage_fe::StageGeometry;
use stage_spec::{Spec, ThetaP};

fn spec(name: &str) -> Spec {
    Spec::load(format!(
        "{}/../optimizer/specs/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

/// x^T M y of the assembled model.
fn m_inner(
    m: &faer::sparse::SparseColMat<usize, f64>,
    x: faer::ColRef<f64>,
    y: faer::ColRef<f64>,
) -> f64 {
    let my: Mat<f64> = m * y.as_mat();
    (x.transpose() * my.col(0)).to_owned()
}

#[test]
fn case1_point_closed_form_mass_matches_hand_computation() {
    // theta_p = [1, 1, 65.87, 1, 12.74] mm (the paper's case-1 optimum). By hand: plate
    // 300^2 x 1 mm^3; rib footprint = perimeter 300^2 - 298^2 = 1196 mm^2, inner ribs
    // 2 x 3 x 298 x 1 mm^2 less 9 crossings of 1 mm^2 = 1779 mm^2; ribs 2975 mm^2 x 12.74 mm.
    let s = spec("case1-proposed");
    let g = StageGeometry::new(&s, &ThetaP::from_array([1.0, 1.0, 65.87, 1.0, 12.74])).unwrap();
    let hand = 2700.0 * (300.0 * 300.0 * 1.0 + 2975.0 * 12.74) * 1e-9;
    let p = g.mass_properties();
    assert!((p.mass_kg - hand).abs() < 1e-12, "{} vs {hand}", p.mass_kg);
    // Symmetric stage: centre of mass on the z axis, below the top surface.
    assert!(p.com_m[0].abs() < 1e-15 && p.com_m[1].abs() < 1e-15 && p.com_m[2] < 0.0);
    println!(
        "case-1 point: closed-form mass {:.4} kg (paper: 0.34 kg)",
        p.mass_kg
    );
}

#[test]
fn case2_closed_form_mass_matches_hand_computation() {
    // theta_p = [2, 2, 65, 2, 15] mm with four 60 x 60 x 6 mm magnets (rho 7500). By hand:
    // plate 300^2 x 2; rib footprint 300^2 - 296^2 + 2 x 3 x 296 x 2 - 9 x 4 = 5900 mm^2 x 15 mm;
    // the magnets replace the perimeter ribs under each corner: (2 x 60 x 2 - 4) mm^2 x 6 mm;
    // magnets 4 x 60 x 60 x 6 mm^3.
    let s = spec("case2-proposed");
    let g = StageGeometry::new(&s, &ThetaP::from_array([2.0, 2.0, 65.0, 2.0, 15.0])).unwrap();
    let al = 300.0 * 300.0 * 2.0 + 5900.0 * 15.0 - 4.0 * 236.0 * 6.0;
    let hand = (2700.0 * al + 7500.0 * 4.0 * 60.0 * 60.0 * 6.0) * 1e-9;
    let p = g.mass_properties();
    assert!((p.mass_kg - hand).abs() < 1e-12, "{} vs {hand}", p.mass_kg);
}

#[test]
fn fe_mass_equals_closed_form_mass_and_inertia() {
    // FE total mass (the hexahedra of the plate, ribs and magnets) equals the exact solid mass, with and
    // without magnets, including designs whose +-s ribs run under the magnets, and ribs shorter
    // than the magnets; the FE rigid-body inertia agrees with the closed-form tensor.
    let designs = [
        [1.0, 1.0, 65.87, 1.0, 12.74],
        [3.0, 6.0, 110.0, 4.0, 40.0],
        [12.0, 10.0, 20.0, 10.0, 1.0],
        [2.0, 2.0, 88.0, 5.0, 4.0],
        [1.5, 3.0, 130.0, 10.0, 60.0],
    ];
    for name in ["case1-proposed", "case2-proposed"] {
        let s = spec(name);
        for d in designs {
            let g = StageGeometry::new(&s, &ThetaP::from_array(d)).unwrap();
            let p = g.mass_properties();
            let mesh = MeshTopology::new(&g, &s.mesh).mesh(&g).unwrap();
            let fe = mesh.mass_kg();
            assert!(
                (fe - p.mass_kg).abs() < 1e-12 * p.mass_kg,
                "{name} {d:?}: FE {fe} vs {}",
                p.mass_kg
            );
            let pattern = AssemblyPattern::new(&mesh);
            let sys = pattern.assemble(&mesh);
            let r = pattern.rigid_body_modes(&mesh, p.com_m);
            let m_tz = m_inner(&sys.m, r.col(2), r.col(2));
            assert!(
                (m_tz - p.mass_kg).abs() < 1e-10 * p.mass_kg,
                "{name} {d:?}: t^T M t {m_tz}"
            );
            for axis in 0..3 {
                let i_fe = m_inner(&sys.m, r.col(3 + axis), r.col(3 + axis));
                let i_cf = p.inertia_kg_m2[axis][axis];
                // The consistent mass of a box represents every linear field exactly, so the
                // rigid rotations carry the solid's exact inertia.
                assert!(
                    (i_fe - i_cf).abs() < 1e-10 * i_cf,
                    "{name} {d:?} axis {axis}: {i_fe} vs {i_cf}"
                );
            }
        }
    }
}

#[test]
fn topology_is_reused_while_features_keep_their_order() {
    let s = spec("case2-proposed");
    let g0 = StageGeometry::new(&s, &ThetaP::from_array([2.0, 2.0, 65.0, 2.0, 15.0])).unwrap();
    let topo = MeshTopology::new(&g0, &s.mesh);
    let g1 = StageGeometry::new(&s, &ThetaP::from_array([2.3, 2.5, 70.0, 1.5, 18.0])).unwrap();
    assert!(topo.matches(&g1));
    let (m0, m1) = (topo.mesh(&g0).unwrap(), topo.mesh(&g1).unwrap());
    assert_eq!(m0.nodes_m.len(), m1.nodes_m.len());
    assert!(m0
        .elements
        .iter()
        .zip(&m1.elements)
        .all(|(a, b)| a.nodes == b.nodes));
    // Ribs at s = 100 mm run under the magnets: a different topology.
    let g2 = StageGeometry::new(&s, &ThetaP::from_array([2.0, 2.0, 100.0, 2.0, 15.0])).unwrap();
    assert!(!topo.matches(&g2));
    assert!(topo.mesh(&g2).is_err());
}

#[test]
fn size_gradient_forms_satisfy_euler_against_the_assembled_products() {
    // Reference: phi^T K phi and phi^T M phi with the assembled matrices. An element's K scales
    // with its length and M with its volume, so by Euler's theorem the size derivatives weighted
    // by the sizes sum to phi^T K phi and 3 phi^T M phi; checked for the rigid motions (K-products
    // 0) and smooth non-rigid fields, on the whole stage and on a pattern with fixed DOFs (a
    // symmetry class's mirror conditions).
    let s = spec("case2-proposed");
    let g = StageGeometry::new(&s, &ThetaP::from_array([2.0, 3.0, 70.0, 2.5, 14.0])).unwrap();
    let p = g.mass_properties();
    let mesh = MeshTopology::new(&g, &s.mesh).mesh(&g).unwrap();
    let fix_x_on_mirror = |n: usize| [mesh.nodes_m[n][0].abs() < 1e-12, false, false];
    for pattern in [
        AssemblyPattern::new(&mesh),
        AssemblyPattern::with_fixed(&mesh, fix_x_on_mirror),
    ] {
        let sys = pattern.assemble(&mesh);
        let rigid = pattern.rigid_body_modes(&mesh, p.com_m);
        let n = pattern.dofs();
        let wave = Mat::from_fn(n, 2, |i, j| ((i as f64) * 0.37 * (j + 1) as f64).sin());
        let vectors = [rigid.col(2), rigid.col(4), wave.col(0), wave.col(1)];
        let forms = pattern.size_gradient_forms(&mesh, &vectors);
        let k_scale = m_inner(&sys.k, wave.col(0), wave.col(0));
        for (v, per_element) in vectors.iter().zip(&forms) {
            let (k, m) =
                mesh.elements
                    .iter()
                    .zip(per_element)
                    .fold((0.0, 0.0), |(k, m), (el, terms)| {
                        let size = mesh.element_size_m(el);
                        (0..3).fold((k, m), |(k, m), d| {
                            (k + size[d] * terms[d].0, m + size[d] * terms[d].1)
                        })
                    });
            let (k_ref, m_ref) = (m_inner(&sys.k, *v, *v), m_inner(&sys.m, *v, *v));
            assert!(
                (m - 3.0 * m_ref).abs() <= 1e-10 * m_ref.abs(),
                "M: {m} vs 3 x {m_ref}"
            );
            assert!((k - k_ref).abs() <= 1e-10 * k_scale, "K: {k} vs {k_ref}");
        }
    }
}
