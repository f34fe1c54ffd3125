use super::*;
use stage_spec::layout::{LayoutSpec, RibPlane};
use stage_spec::Material;

fn structure() -> Material {
    Material {
        name: "al".into(),
        e_pa: 70e9,
        nu: 0.33,
        rho_kg_m3: 2700.0,
    }
}

fn layout(text: &str) -> Result<Layout> {
    let spec: LayoutSpec = toml::from_str(text)?;
    spec.compile(&structure())
}

const BASE: &str = r#"
    plate = { size_mm = [400, 250], thickness_mm = "t" }
    constraints = ["w <= h"]
    [variables]
    t = { value = 2, bounds = [1, 10] }
    w = { value = 3, bounds = [1, 8] }
    h = { value = 10, bounds = [2, 40] }
    s = { value = 60, bounds = [20, 100] }
    [[ribs]]
    along = "y"
    centre_mm = "-s"
    width_mm = "w"
    height_mm = "h"
    [[ribs]]
    along = "x"
    centre_mm = 0
    width_mm = 2
    height_mm = "h + 5"
    extent_mm = ["-s", "s"]
    [[blocks]]
    centre_mm = [150, -80]
    size_mm = [40, 30, 6]
    material = "ndfeb"
    actuator = true
    [materials.ndfeb]
    e_pa = 160e9
    nu = 0.24
    rho_kg_m3 = 7500
"#;

#[test]
fn a_layout_instantiates_its_ribs_and_blocks() {
    let l = layout(BASE).unwrap();
    assert_eq!(l.names, ["h", "s", "t", "w"]);
    let g = l.instantiate(&l.initial_mm).unwrap();
    assert_eq!(g.half_m, [0.2, 0.125]);
    assert_eq!(g.t_b_m, 2e-3);
    assert_eq!(g.ribs[0].plane, RibPlane::X);
    assert!((g.ribs[0].centre_m + 0.06).abs() < 1e-15);
    assert!((g.ribs[1].height_m - 0.015).abs() < 1e-15);
    let [a, b] = g.ribs[1].extent_m.unwrap();
    assert!((a + 0.06).abs() < 1e-15 && (b - 0.06).abs() < 1e-15);
    let blk = &g.blocks[0];
    assert!(blk.actuator && blk.material.rho_kg_m3 == 7500.0);
    assert!((blk.min_m[0] - 0.13).abs() < 1e-15 && (blk.max_m[1] + 0.065).abs() < 1e-15);
    assert!((blk.min_m[2] + 0.008).abs() < 1e-15);
}

#[test]
fn constraints_and_bounds_are_checked_by_name() {
    let l = layout(BASE).unwrap();
    // h, s, t, w: w = 12 > h = 10 breaks "w <= h" (and w's bound).
    let err = l.check(&[10.0, 60.0, 2.0, 9.0]).unwrap_err().to_string();
    assert!(err.contains("w = 9") && err.contains("bounds"), "{err}");
    let err = l.check(&[5.0, 60.0, 2.0, 7.0]).unwrap_err().to_string();
    assert!(err.contains("\"w <= h\"") && err.contains("by 2"), "{err}");
}

#[test]
fn a_rib_that_can_leave_the_plate_is_refused_with_the_numbers() {
    let text = BASE.replace(
        "s = { value = 60, bounds = [20, 100] }",
        "s = { value = 60, bounds = [20, 198] }",
    );
    let err = format!("{:#}", layout(&text).unwrap_err());
    // -s - w/2 reaches -198 - 4 = -202 < -200.
    assert!(
        err.contains("ribs[0] low face") && err.contains("-202"),
        "{err}"
    );
    assert!(err.contains("variables.s.bounds"), "{err}");
    let text = BASE.replace("\"-s\"", "\"-q\"");
    let err = format!("{:#}", layout(&text).unwrap_err());
    assert!(
        err.contains("ribs[0].centre_mm") && err.contains("unknown variable 'q'"),
        "{err}"
    );
    let text = BASE.replace("material = \"ndfeb\"", "material = \"steel\"");
    let err = format!("{:#}", layout(&text).unwrap_err());
    assert!(err.contains("\"steel\"") && err.contains("ndfeb"), "{err}");
}

#[test]
fn the_solid_boxes_are_disjoint_and_carry_the_mass() {
    let l = layout(BASE).unwrap();
    let g = l.instantiate(&l.initial_mm).unwrap();
    let boxes = g.solid_boxes();
    let mass: f64 = boxes
        .iter()
        .map(|b| {
            b.rho_kg_m3
                * (0..3)
                    .map(|k| (b.max_mm[k] - b.min_mm[k]) * 1e-3)
                    .product::<f64>()
        })
        .sum();
    let p = g.mass_properties();
    // By hand: plate 400 x 250 x 2, rib 0: 3 x 250 x 10, rib 1: 120 x 2 x 15 less the crossing
    // 3 x 2 x 10 (rib 0 at x = -60 mm crosses rib 1's span [-60, 60] only over [-61.5, -60]:
    // 1.5 x 2 x 10), block 40 x 30 x 6 of NdFeB.
    let al = 400.0 * 250.0 * 2.0 + 3.0 * 250.0 * 10.0 + 120.0 * 2.0 * 15.0 - 1.5 * 2.0 * 10.0;
    let hand = (2700.0 * al + 7500.0 * 40.0 * 30.0 * 6.0) * 1e-9;
    assert!(
        (p.mass_kg - hand).abs() < 1e-12 * hand,
        "{} vs {hand}",
        p.mass_kg
    );
    assert!((mass - hand).abs() < 1e-12 * hand, "{mass} vs {hand}");
    assert!(boxes
        .iter()
        .any(|b| b.material == "ndfeb" && b.rho_kg_m3 == 7500.0));
    assert!(boxes
        .iter()
        .all(|b| (0..3).all(|k| b.max_mm[k] > b.min_mm[k])));
}

/// `BASE` with a third rib along x at y = 40 mm of height `height` (a variable `g` in [0, 5]).
fn with_candidate(height: &str) -> String {
    BASE.replace(
        "    [[blocks]]",
        &format!(
            "    [[ribs]]\n    along = \"x\"\n    centre_mm = 40\n    width_mm = 3\n    height_mm = \"{height}\"\n    [[blocks]]"
        ),
    )
    .replace(
        "    [variables]\n",
        "    [variables]\n    g = { value = 0, bounds = [0, 5] }\n",
    )
}

#[test]
fn a_rib_at_height_zero_is_absent_from_the_solid_and_the_mesh() {
    use crate::mesh::MeshTopology;
    let without = layout(BASE).unwrap();
    let plain = without.instantiate(&without.initial_mm).unwrap();
    let with = layout(&with_candidate("g")).unwrap();
    // g first by name: g, h, s, t, w.
    assert_eq!(with.names[0], "g");
    let mut values = with.initial_mm.clone();
    let absent = with.instantiate(&values).unwrap();
    assert!(with.rib_is_absent(2, &values));
    assert_eq!(absent, plain);
    let spec = stage_spec::MeshSpec::default();
    let mesh = |g: &crate::geometry::StageGeometry| MeshTopology::new(g, &spec).mesh(g).unwrap();
    let (a, b) = (mesh(&absent), mesh(&plain));
    assert_eq!(a.nodes_m, b.nodes_m);
    assert_eq!(a.elements, b.elements);
    assert_eq!(absent.solid_boxes(), plain.solid_boxes());
    assert_eq!(absent.mass_properties(), plain.mass_properties());
    // Below the mesher's merge tolerance it is absent too (its bottom would merge with the
    // plate bottom); just above, it is there: 3 x 400 mm of footprint at 1 um.
    values[0] = 0.5 * crate::layout::VANISHED_RIB_MM;
    assert_eq!(with.instantiate(&values).unwrap(), plain);
    values[0] = 1e-3;
    let present = with.instantiate(&values).unwrap();
    assert_eq!(present.ribs.len(), 3);
    let dm = present.mass_properties().mass_kg - plain.mass_properties().mass_kg;
    // Less the crossing with rib 0 (3 x 3 mm).
    let hand = 2700.0 * (400.0 * 3.0 - 3.0 * 3.0) * 1e-3 * 1e-9;
    assert!((dm - hand).abs() < 1e-9 * hand, "{dm} vs {hand}");
    let footprint = with.rib_footprint_m(2, &values);
    let expected = [[-0.2, 0.2], [0.0385, 0.0415]];
    assert!(
        (0..2).all(|a| (0..2).all(|k| (footprint[a][k] - expected[a][k]).abs() < 1e-15)),
        "{footprint:?}"
    );
}

#[test]
fn a_ground_structure_links_mirror_images_so_the_instance_is_doubly_symmetric() {
    let spec: LayoutSpec = toml::from_str(
        r#"
        plate = { size_mm = [300, 200], thickness_mm = 2 }
        [ground_structure]
        pitch_mm = [20, 25]
        margin_mm = 10
        height_mm = { value = 8, bounds = [0, 40] }
        width_mm = { value = 3, bounds = [1, 10] }
        "#,
    )
    .unwrap();
    let l = spec.compile(&structure()).unwrap();
    // x = 0, +-20, ..., +-140: 8 pairs; y = 0, +-25, ..., +-75: 4 pairs.
    assert_eq!(l.names.len(), 2 * (8 + 4));
    // Every pair its own height and width, some absent.
    let values: Vec<f64> = l
        .names
        .iter()
        .enumerate()
        .map(|(i, n)| match (n.ends_with("_h"), i % 3) {
            (true, 0) => 0.0,
            (true, _) => 4.0 + i as f64,
            (false, _) => 1.0 + 0.25 * i as f64,
        })
        .collect();
    let g = l.instantiate(&values).unwrap();
    assert!(g.ribs.len() < l.ribs.len());
    assert!(g.is_mirror_symmetric(0) && g.is_mirror_symmetric(1));
    let topology = crate::mesh::MeshTopology::new(&g, &stage_spec::MeshSpec::default());
    assert_eq!(topology.mirrors(), [true, true]);
    // Unlinked, one line's own height breaks the symmetry about its mirror plane only.
    let mut unlinked = spec.clone();
    unlinked.ground_structure.as_mut().unwrap().mirror = false;
    let l = unlinked.compile(&structure()).unwrap();
    let mut values = l.initial_mm.clone();
    values[l.names.iter().position(|n| n == "gxm40_h").unwrap()] = 12.0;
    let g = l.instantiate(&values).unwrap();
    assert!(!g.is_mirror_symmetric(0) && g.is_mirror_symmetric(1));
}
