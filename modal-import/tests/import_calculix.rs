//! The CalculiX fixture (a 400 x 250 mm ribbed plate, C3D20R, free-free *FREQUENCY, solved by ccx
//! through scripts/external-modes/ribbed_plate.py) through the import: frequencies, the mass
//! normalization checked against the solid's closed-form mass, the surface and its resampling.

use modal_import::model::{import_mesh, MassSpec, ModalModelSpec, RigidSource};
use modal_import::{frd, import_file};
use std::path::{Path, PathBuf};

fn fixture_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/ribbed-plate")
}

fn reference() -> serde_json::Value {
    let text = std::fs::read_to_string(fixture_dir().join("reference.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn num(v: &serde_json::Value) -> f64 {
    v.as_f64().unwrap()
}

#[test]
fn frequencies_and_mass_normalization_agree_with_calculix() {
    let model = import_file(&fixture_dir().join("ribbed_plate.toml")).unwrap();
    let r = reference();
    let ccx_hz: Vec<f64> = r["ccx_hz"].as_array().unwrap().iter().map(num).collect();
    // 6 rigid + 12 flexible modes in the file; the .frd's frequencies (10 digits) agree with the
    // .dat's eigenvalues to 1.2e-7 (two outputs of the same run).
    assert_eq!(model.rigid_hz.len(), 6);
    assert_eq!(model.flexible_hz.len(), 12);
    for (ours, theirs) in model.flexible_hz.iter().zip(&ccx_hz[6..]) {
        assert!((ours / theirs - 1.0).abs() < 5e-7, "{ours} vs {theirs}");
    }
    for (m, f) in model.surface.flexible.iter().zip(&model.flexible_hz) {
        assert!((m.omega_rad_s - 2.0 * std::f64::consts::PI * f).abs() < 1e-9 * m.omega_rad_s);
    }
    // Unit modal mass: the six mass-normalized rigid modes reproduce a unit translation with
    // coefficients whose squared norm is the mass. The closed-form mass of the solid (the deck's
    // density times the exact volume, 1.1356875 kg) and ccx's own total effective mass (7 digits)
    // agree with it: measured 1.5e-8 relative (the .frd prints 6 digits), centre of mass 1.1e-8 m,
    // inertia 6e-7.
    assert_eq!(model.rigid_source, RigidSource::FileRigidModes);
    let fit = model.rigid_fit.unwrap();
    assert!(fit.residual < 1e-4, "rigid fit residual {}", fit.residual);
    let mass = num(&r["mass_kg"]);
    assert!(
        (model.mass.mass_kg / mass - 1.0).abs() < 1e-6,
        "{} vs {mass}",
        model.mass.mass_kg
    );
    let ccx_mass = num(&r["ccx_total_effective_mass_kg"][2]);
    assert!((model.mass.mass_kg / ccx_mass - 1.0).abs() < 1e-6);
    // Centre of mass (below the plate's top by the ribs) and inertia of the solid.
    let com = &r["com_m"];
    for k in 0..3 {
        assert!(
            (model.mass.com_m[k] - num(&com[k])).abs() < 1e-7,
            "com {k}: {}",
            model.mass.com_m[k]
        );
    }
    assert!((model.mass.ixx_kg_m2 / num(&r["ixx_kg_m2"]) - 1.0).abs() < 1e-5);
    assert!((model.mass.iyy_kg_m2 / num(&r["iyy_kg_m2"]) - 1.0).abs() < 1e-5);
    // A wrong mass unit shows: the same modes read as kg-normalized give a 1000x smaller mass.
    let mut spec = ModalModelSpec::load(&fixture_dir().join("ribbed_plate.toml")).unwrap();
    spec.units.mass = modal_import::model::MassUnit::Kg;
    let wrong = modal_import::import(&spec).unwrap();
    assert!((wrong.mass.mass_kg / mass - 1e-3).abs() < 1e-7);
}

#[test]
fn the_surface_is_the_top_face_and_keeps_the_nodal_values() {
    let path = fixture_dir().join("ribbed_plate.toml");
    let model = import_file(&path).unwrap();
    let r = reference();
    assert_eq!(model.surface_nodes as f64, num(&r["top_nodes"]));
    // Every top-layer brick has one 8-node face on z = 0.
    let s = &model.surface;
    let (nx, ny) = (s.nx(), s.ny());
    assert!(model.surface_faces > 0);
    // The node lines of a quadratic mesh: corners and mid-edge nodes; the face centres are grid
    // nodes without an FE node.
    assert_eq!(nx * ny, model.surface_nodes + model.surface_faces);
    assert!(model.on_surface.iter().all(|&b| b), "a full rectangle");
    assert!((s.x_m[0] + 0.2).abs() < 1e-9 && (s.x_m[nx - 1] - 0.2).abs() < 1e-9);
    assert!((s.y_m[0] + 0.125).abs() < 1e-9 && (s.y_m[ny - 1] - 0.125).abs() < 1e-9);
    assert!(model.contains(0.1, 0.1) && !model.contains(0.21, 0.0));
    // At an FE node the grid value is the file's value scaled to SI unit modal mass
    // (1 / sqrt(1000 kg per t)).
    let mesh = frd::read(&fixture_dir().join("ribbed_plate.frd")).unwrap();
    let top: Vec<usize> = (0..mesh.coords.len())
        .filter(|&n| mesh.modes[6].displacement[n].is_some() && mesh.coords[n][2].abs() < 1e-9)
        .collect();
    assert_eq!(top.len(), model.surface_nodes);
    for &n in top.iter().step_by(97) {
        let [x, y, _] = mesh.coords[n];
        let (ix, iy) = (
            s.x_m
                .iter()
                .position(|&v| (v - x * 1e-3).abs() < 1e-9)
                .unwrap(),
            s.y_m
                .iter()
                .position(|&v| (v - y * 1e-3).abs() < 1e-9)
                .unwrap(),
        );
        for (k, mode) in s.flexible.iter().enumerate() {
            let file = mesh.modes[6 + k].displacement[n].unwrap()[2] / 1000f64.sqrt();
            let w = mode.w[iy * nx + ix];
            assert!(
                (w - file).abs() <= 1e-15 * file.abs(),
                "mode {k} node {}: {w} vs {file}",
                mesh.node_ids[n]
            );
        }
    }
    // The twisting first mode: antisymmetric in x and in y, zero on the centre lines.
    let w1 = &s.flexible[0];
    let at = |x: f64, y: f64| s.w_at(w1, x, y).unwrap();
    let corner = at(0.2, 0.125);
    assert!(corner.abs() > 1.0);
    assert!((at(-0.2, 0.125) + corner).abs() < 1e-4 * corner.abs());
    assert!((at(0.2, -0.125) + corner).abs() < 1e-4 * corner.abs());
    assert!(at(0.0, 0.05).abs() < 1e-4 * corner.abs());
}

#[test]
fn the_named_node_set_and_the_mass_table_give_the_same_model() {
    let base = ModalModelSpec::load(&fixture_dir().join("ribbed_plate.toml")).unwrap();
    let mesh = frd::read(&base.modes_file).unwrap();
    let by_z = import_mesh(&base, &mesh).unwrap();
    let mut by_set = base.clone();
    by_set.surface.z_top = None;
    by_set.surface.node_set = Some("NTOP".into());
    by_set.surface.node_set_file = Some(fixture_dir().join("ribbed_plate.inp"));
    let by_set = import_mesh(&by_set, &mesh).unwrap();
    assert_eq!(by_set.surface, by_z.surface);
    // The solid's closed-form mass properties in a [mass] table: the rigid modes agree with the
    // ones fitted from the file to the file's 6 digits.
    let r = reference();
    let mut table = base.clone();
    table.mass = Some(MassSpec {
        mass_kg: num(&r["mass_kg"]),
        com: [0, 1, 2].map(|k| num(&r["com_m"][k]) * 1e3),
        ixx_kg_m2: num(&r["ixx_kg_m2"]),
        iyy_kg_m2: num(&r["iyy_kg_m2"]),
    });
    let table = import_mesh(&table, &mesh).unwrap();
    assert_eq!(table.rigid_source, RigidSource::MassTable);
    for (a, b) in table.surface.rigid.iter().zip(&by_z.surface.rigid) {
        let scale = a.w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for (x, y) in a.w.iter().zip(&b.w) {
            assert!((x - y).abs() < 2e-5 * scale, "{}: {x} vs {y}", a.label);
        }
    }
    assert_eq!(table.surface.flexible, by_z.surface.flexible);
}

/// The mass normalization of CalculiX's flexible modes against theory: a free-free beam
/// (scripts/external-modes/free_beam.py). Euler-Bernoulli: the mass-normalized first bending
/// mode has |phi| = 2 / sqrt(m) at both ends; the import's mode (CalculiX's unit modal mass in t,
/// converted to kg) must have it, and its frequency must be the beam's.
#[test]
fn a_free_beams_bending_mode_has_the_theoretical_mass_normalized_amplitude() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/free-beam");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("reference.json")).unwrap())
            .unwrap();
    let mut spec = ModalModelSpec::for_file(&dir.join("free_beam.frd"));
    spec.units.length = modal_import::model::LengthUnit::Mm;
    spec.units.mass = modal_import::model::MassUnit::T;
    spec.placement.retained_flexible = 4;
    let model = modal_import::import(&spec).unwrap();
    let mass = num(&r["mass_kg"]);
    assert!(
        (model.mass.mass_kg / mass - 1.0).abs() < 1e-6,
        "{}",
        model.mass.mass_kg
    );
    // Shear and rotary inertia lower a 3-D beam of L/h = 40 slightly: -0.2%.
    let f1 = model.flexible_hz[0];
    let eb = num(&r["euler_bernoulli_f1_hz"]);
    assert!((f1 / eb - 1.0).abs() < 5e-3, "{f1} vs {eb}");
    let s = &model.surface;
    let mode = &s.flexible[0];
    for x in [s.x_m[0], s.x_m[s.nx() - 1]] {
        let tip = s.w_at(mode, x, 0.0).unwrap();
        let amplitude = tip.abs() * mass.sqrt();
        // Measured 1.9968 (-0.16%, like the frequency).
        assert!(
            (amplitude - 2.0).abs() < 5e-3,
            "|phi(end)| sqrt(m) = {amplitude}"
        );
    }
    // A node at the middle moves the other way, less: the free-free bending shape.
    let mid = s.w_at(mode, 0.0, 0.0).unwrap();
    let tip = s.w_at(mode, s.x_m[0], 0.0).unwrap();
    assert!(mid * tip < 0.0 && mid.abs() < tip.abs());
}
