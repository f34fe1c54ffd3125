//! Cross-check of the import on our own family: the FE modes of a grid design written to the
//! neutral .vtu and read back give the same surface modes and the same design point (1e-12) as
//! the FE path; with the file's six rigid modes instead of a mass table the fitted mass properties
//! agree with the FE's to 1e-12.

mod common;
use common::Scratch;

use modal_import::model::{MassSpec, ModalModelSpec, SurfaceSpec, Units};
use modal_import::vtu::{self, ModeOut};
use modal_import::{Cell, CellKind};
use optimizer::imported::{control_request, place_imported, place_on_admissible};
use optimizer::resolve_placement;
use optimizer::{run_control, ControlRequest};
use stage_codesign::control::ControlSettings;
use stage_codesign::placement::place;
use stage_codesign::ReducedSettings;
use stage_fe::{ModalAnalysis, ModalAnalyzer};
use stage_spec::Spec;
use std::path::{Path, PathBuf};

fn case1_spec() -> Spec {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/case1-proposed.toml");
    let text = std::fs::read_to_string(path).unwrap();
    Spec::from_toml_str(&text.replace("element_size_mm = 4.0", "element_size_mm = 15.0")).unwrap()
}

/// Writes the analysis as the neutral format: every mesh node, the hexahedra, the flexible modes
/// (and the six rigid ones when `rigid`), unit modal masses.
fn write_neutral(path: &Path, a: &ModalAnalysis, rigid: bool) {
    // The whole stage's mesh and modes (a quarter-model analysis mirrored into all four quarters).
    let view = a.full_view();
    let cells: Vec<Cell> = view
        .mesh
        .elements
        .iter()
        .map(|e| Cell {
            kind: CellKind::Hexahedron,
            nodes: e.nodes.to_vec(),
        })
        .collect();
    let first = if rigid { 0 } else { 6 };
    let shapes: Vec<Vec<[f64; 3]>> = (first..a.eigenvalues.len())
        .map(|i| view.node_displacements(i))
        .collect();
    let modes: Vec<ModeOut> = (first..a.eigenvalues.len())
        .zip(&shapes)
        .map(|(i, d)| ModeOut {
            // The rigid modes' eigenvalues are ~0 (written as such: below the 1 Hz rigid limit).
            frequency_hz: a.eigenvalues[i].max(0.0).sqrt() / (2.0 * std::f64::consts::PI),
            modal_mass: 1.0,
            displacement: d,
        })
        .collect();
    vtu::write(path, &view.mesh.nodes_m, &cells, &modes, &[]).unwrap();
}

fn modal_spec(vtu: &Path, spec: &Spec, a: &ModalAnalysis, mass_table: bool) -> ModalModelSpec {
    let s = &a.surface;
    let mut placement = resolve_placement(spec, &a.design_mm).unwrap();
    placement.fixed_actuators = None;
    ModalModelSpec {
        units: Units::default(),
        surface: SurfaceSpec {
            z_top: Some(0.0),
            ..SurfaceSpec::default()
        },
        mass: mass_table.then_some(MassSpec {
            mass_kg: s.mass_kg,
            com: s.com_m,
            ixx_kg_m2: s.ixx_kg_m2,
            iyy_kg_m2: s.iyy_kg_m2,
        }),
        placement,
        control: spec.control.clone(),
        name: Some("case1-proposed".into()),
        ..ModalModelSpec::for_file(vtu)
    }
}

fn max_rel(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    let scale = a
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    a.iter()
        .zip(b)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs() / scale))
}

#[test]
fn fe_modes_through_the_neutral_format_give_the_identical_design_point() {
    let scratch = Scratch::new("imported-crosscheck-point");
    let spec = case1_spec();
    let a = ModalAnalyzer::new(&spec)
        .analyze(&spec.geometry.theta_p, None)
        .unwrap();
    let vtu_path = scratch.path("case1.vtu");
    write_neutral(&vtu_path, &a, false);
    // Through the modal-model TOML, as a user would (toml written by serde, read back).
    let toml_path = scratch.path("case1.toml");
    let mut spec_file = modal_spec(Path::new("case1.vtu"), &spec, &a, true);
    spec_file.modes_file = PathBuf::from("case1.vtu");
    std::fs::write(&toml_path, toml::to_string(&spec_file).unwrap()).unwrap();
    let model = optimizer::imported::load(&toml_path).unwrap();

    // The surface: same grid lines, same modes.
    let (fe, im) = (&a.surface, &model.surface);
    assert_eq!(fe.x_m, im.x_m);
    assert_eq!(fe.y_m, im.y_m);
    assert_eq!(fe.flexible.len(), im.flexible.len());
    for (p, q) in fe
        .flexible
        .iter()
        .chain(&fe.rigid)
        .zip(im.flexible.iter().chain(&im.rigid))
    {
        assert_eq!(p.label, q.label);
        assert!(
            (p.omega_rad_s - q.omega_rad_s).abs() <= 1e-12 * p.omega_rad_s.max(1.0),
            "{}",
            p.label
        );
        assert!(
            max_rel(&p.w, &q.w) <= 1e-12,
            "{}: {}",
            p.label,
            max_rel(&p.w, &q.w)
        );
    }
    assert!(model.on_surface.iter().all(|&b| b));

    // The chain: placement with the spec's settings, control design, design point.
    let settings = resolve_placement(&spec, &a.design_mm).unwrap();
    let placement_fe = place(fe, &settings).unwrap();
    let placement_im = place_imported(&model, &model.placement).unwrap();
    assert_eq!(
        placement_fe.actuators.selection.points,
        placement_im.actuators.selection.points
    );
    assert_eq!(
        placement_fe.sensors.selection.points,
        placement_im.sensors.selection.points
    );
    // The domain-aware search over the same (full) candidate set finds the same set.
    let forced = place_on_admissible(&model, &model.placement).unwrap();
    assert_eq!(
        forced.actuators.selection.points,
        placement_fe.actuators.selection.points
    );
    assert!(
        (forced.objective - placement_fe.objective).abs() <= 1e-12 * placement_fe.objective.abs()
    );

    let request_fe = ControlRequest {
        name: "case1-proposed".into(),
        modes: fe,
        actuators: placement_fe.actuators.selection.points.clone(),
        sensors: placement_fe.sensors.selection.points.clone(),
        target_bandwidth_hz: spec.control.target_bandwidth_hz,
        reduced: ReducedSettings::for_placement(&settings),
        control: ControlSettings {
            sample_time_s: spec.control.sample_time_s,
            ..ControlSettings::default()
        },
        provenance: control_request(&model, &placement_im, None).provenance,
        out_dir: None,
    };
    let p_fe = run_control(&request_fe).unwrap().point;
    let p_im = run_control(&control_request(&model, &placement_im, None))
        .unwrap()
        .point;
    let flat = |m: &Vec<Vec<f64>>| m.iter().flatten().copied().collect::<Vec<f64>>();
    let omega =
        |p: &design_point::DesignPoint| p.modes.iter().map(|m| m.omega_rad_s).collect::<Vec<_>>();
    let mut worst: f64 = 0.0;
    for (what, d) in [
        ("omega", max_rel(&omega(&p_fe), &omega(&p_im))),
        ("b", max_rel(&flat(&p_fe.b), &flat(&p_im.b))),
        ("c", max_rel(&flat(&p_fe.c), &flat(&p_im.c))),
        ("t_u", max_rel(&flat(&p_fe.t_u), &flat(&p_im.t_u))),
        ("t_y", max_rel(&flat(&p_fe.t_y), &flat(&p_im.t_y))),
    ] {
        assert!(d <= 1e-12, "{what}: {d:e}");
        worst = worst.max(d);
    }
    assert_eq!(p_fe.channels.len(), p_im.channels.len());
    for (x, y) in p_fe.channels.iter().zip(&p_im.channels) {
        assert_eq!(x.name, y.name);
        let (cx, cy) = (&x.controller, &y.controller);
        let d = max_rel(
            &[cx.kp, cx.wi_rad_s, cx.wd_rad_s, cx.wlp_rad_s, cx.zlp],
            &[cy.kp, cy.wi_rad_s, cy.wd_rad_s, cy.wlp_rad_s, cy.zlp],
        );
        assert!(d <= 1e-12, "controller {}: {d:e}", x.name);
        worst = worst.max(d);
    }
    assert_eq!(p_fe.sample_time_s, p_im.sample_time_s);
    eprintln!("worst relative difference of the design points: {worst:e}");
}

#[test]
fn the_files_rigid_modes_give_the_fe_mass_properties() {
    let scratch = Scratch::new("imported-crosscheck-rigid");
    let spec = case1_spec();
    let a = ModalAnalyzer::new(&spec)
        .analyze(&spec.geometry.theta_p, None)
        .unwrap();
    let vtu_path = scratch.path("case1-rigid.vtu");
    write_neutral(&vtu_path, &a, true);
    let model = modal_import::import(&modal_spec(&vtu_path, &spec, &a, false)).unwrap();
    let s = &a.surface;
    let m = &model.mass;
    eprintln!(
        "fit: mass {:e}, ixx {:e}, iyy {:e}, com {:?}, residual {:e}",
        m.mass_kg / s.mass_kg - 1.0,
        m.ixx_kg_m2 / s.ixx_kg_m2 - 1.0,
        m.iyy_kg_m2 / s.iyy_kg_m2 - 1.0,
        m.com_m,
        model.rigid_fit.unwrap().residual
    );
    assert!((m.mass_kg / s.mass_kg - 1.0).abs() < 1e-12);
    assert!((m.ixx_kg_m2 / s.ixx_kg_m2 - 1.0).abs() < 1e-12);
    assert!((m.iyy_kg_m2 / s.iyy_kg_m2 - 1.0).abs() < 1e-12);
    for k in 0..3 {
        assert!((m.com_m[k] - s.com_m[k]).abs() < 1e-12, "com {k}");
    }
    for (p, q) in s.rigid.iter().zip(&model.surface.rigid) {
        assert!(max_rel(&p.w, &q.w) < 1e-12, "{}", p.label);
    }
}
