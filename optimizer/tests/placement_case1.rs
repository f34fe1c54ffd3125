//! Placement on the paper's case-1 stage: spec `specs/case1-proposed.toml`, whose theta_p is the
//! paper's optimum [1, 1, 65.87, 1, 12.74] mm (docs/design-notes.md section 3), analyzed once by the FE model.

mod common;
use common::assert_success;

use stage_codesign::placement::{place, symmetric_search, PlacementSettings, Search};
use stage_codesign::ShapeMatrix;
use stage_fe::{ModalAnalyzer, SurfaceModes};
use stage_spec::Spec;
use std::sync::OnceLock;

const SPEC: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/specs/case1-proposed.toml");

fn case1() -> &'static SurfaceModes {
    static MODES: OnceLock<SurfaceModes> = OnceLock::new();
    MODES.get_or_init(|| {
        let spec = Spec::load(SPEC).expect("case-1 spec");
        let theta = spec.geometry.theta_p;
        ModalAnalyzer::new(&spec)
            .analyze(&theta, None)
            .expect("case-1 modal analysis")
            .surface
    })
}

fn settings(gamma: f64) -> PlacementSettings {
    PlacementSettings {
        gamma,
        ..Default::default()
    }
}

/// Paper, case 1 (a): "With gamma = 0, the optimal actuator/sensor locations are at the corners of
/// the stage, where the first vibration mode's modal displacement is maximized."
#[test]
fn gamma_zero_puts_the_points_at_the_corners() {
    let modes = case1();
    let half = modes.x_m[modes.nx() - 1];
    let p = place(modes, &settings(0.0)).unwrap();
    assert!(p.collocated, "paper Remark 2");
    for q in &p.actuators.selection.points {
        assert!(
            (q.x_m.abs() - half).abs() < 1e-9 && (q.y_m.abs() - half).abs() < 1e-9,
            "{q:?}"
        );
    }
}

/// Paper, case 1 (b): "As gamma increases, the actuator/sensor locations move towards the nodal
/// location of the stage's uncontrolled flexible modes" (modes 2-4 in Fig. case_1_gamma): their
/// summed squared amplitude at the chosen points falls with gamma and is small at gamma = 50.
#[test]
fn gamma_fifty_moves_the_points_toward_the_nodal_lines_of_modes_2_to_4() {
    let modes = case1();
    let uncontrolled: Vec<_> = modes.flexible[1..4].iter().collect();
    let amplitude = |gamma: f64| {
        let sel = symmetric_search(modes, &settings(gamma), None).unwrap();
        let phi = modes.shape_matrix(&uncontrolled, &sel.points).unwrap();
        phi.iter().flatten().map(|w| w * w).sum::<f64>()
    };
    let a = [0.0, 10.0, 50.0].map(amplitude);
    assert!(a[1] <= a[0] && a[2] <= a[1], "{a:?}");
    assert!(
        a[2] < 0.1 * a[0],
        "gamma = 50 sits near the nodal lines: {a:?}"
    );
}

/// The general search's bound holds for every feasible 4-set of the grid, the paper's symmetric
/// optimum included; the gap is bound - best found.
#[test]
fn general_search_bound_covers_the_symmetric_optimum() {
    let modes = case1();
    let sym = place(modes, &settings(50.0)).unwrap();
    let general = place(
        modes,
        &PlacementSettings {
            search: Search::General,
            ..settings(50.0)
        },
    )
    .unwrap();
    let cert = general.actuators.certificate.as_ref().unwrap();
    assert!(cert.bound >= sym.actuators.selection.objective - 1e-9 * cert.bound.abs());
    assert!(cert.bound >= general.actuators.selection.objective);
    assert!(general.actuators.selection.condition <= general_limit());
    // The symmetric stage has many equal-J sets (mirrored points score alike); ties must resolve
    // to a well-conditioned decoupling, not to any set that merely passes the limit. The
    // symmetric optimum's cond is ~1.4, so the general result must be as well conditioned
    // whenever it matches the symmetric objective.
    let (jg, js) = (
        general.actuators.selection.objective,
        sym.actuators.selection.objective,
    );
    if (jg - js).abs() <= 1e-6 * js.abs() {
        assert!(
            general.actuators.selection.condition <= 1.5 * sym.actuators.selection.condition,
            "tie resolved to cond {} (symmetric: {})",
            general.actuators.selection.condition,
            sym.actuators.selection.condition
        );
    }
}

fn general_limit() -> f64 {
    PlacementSettings::default().max_condition
}

/// `optimizer place --spec ... --json --general` prints exactly one JSON object with the contract
/// keys (issue #4 item 6).
#[test]
fn cli_prints_one_json_object() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_optimizer"))
        .args([
            "place",
            "--spec",
            SPEC,
            "--gamma",
            "50",
            "--general",
            "--json",
        ])
        .output()
        .unwrap();
    assert_success(&out);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for side in ["actuators", "sensors"] {
        assert_eq!(v[side].as_array().unwrap().len(), 4);
    }
    let (j, b, g) = (
        v["objective"].as_f64(),
        v["bound"].as_f64(),
        v["gap"].as_f64(),
    );
    let (j, b, g) = (j.unwrap(), b.unwrap(), g.unwrap());
    assert!(b >= j && (g - (b - j)).abs() <= 1e-12 * b.abs().max(1.0));
}
