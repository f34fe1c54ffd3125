//! The hand-made design point `tests/fixtures/design-point.json`, derived here so its numbers are
//! reproducible. Regenerate after changing the derivation with
//! `REGENERATE_FIXTURE=1 cargo test -p stage-integration-tests --test fixture`.
//!
//! The stage: a rigid 3-DOF body (mass 1 kg, Ixx = Iyy = 0.01 kg m^2) with one flexible mode
//! (40 Hz, zeta 0.01, saddle shape +,-,+,- at the corners), four collocated actuator/sensor
//! pairs at (+-0.1, +-0.1) m, and four channels (z, theta_x, theta_y, q1) tuned by the rule of
//! docs/design-notes.md section 7 at w_bw = 2 pi 100 rad/s, controller sample time 50 us (20 kHz).

use design_point::controller;
use design_point::{Channel, Controller, DesignPoint, Mode, Point, Provenance, SCHEMA};
use std::f64::consts::PI;
use std::path::PathBuf;

const MASS_KG: f64 = 1.0;
const INERTIA_KG_M2: f64 = 0.01;
const FLEX_HZ: f64 = 40.0;
const FLEX_ZETA: f64 = 0.01;
/// Corner value of the mass-normalized saddle mode. A uniform plate's mass-normalized shapes have
/// an rms of 1/sqrt(mass) = 1; the saddle's corners sit at about twice its rms.
const FLEX_CORNER: f64 = 2.0;
const HALF_SPAN_M: f64 = 0.1;
const BANDWIDTH_HZ: f64 = 100.0;
const SAMPLE_TIME_S: f64 = 5e-5;
/// docs/design-notes.md section 7: alpha = 0.3, z_lp = 0.7.
const ALPHA: f64 = 0.3;
const ZLP: f64 = 0.7;

fn fixture_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/design-point.json")
}

/// Corners counter-clockwise from (+,+), so the saddle reads +,-,+,-.
fn corners() -> Vec<Point> {
    [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)]
        .iter()
        .map(|&(sx, sy)| Point {
            x_m: sx * HALF_SPAN_M,
            y_m: sy * HALF_SPAN_M,
        })
        .collect()
}

/// Mass-normalized vertical displacement of each mode at `p`: z = 1/sqrt(m); a rotation theta_x
/// lifts +y (w = y theta_x), theta_y lowers +x (w = -x theta_y), both scaled by 1/sqrt(I); the
/// saddle is sign(x y) times the corner value.
fn mode_shapes_at(p: &Point) -> [f64; 4] {
    [
        1.0 / MASS_KG.sqrt(),
        p.y_m / INERTIA_KG_M2.sqrt(),
        -p.x_m / INERTIA_KG_M2.sqrt(),
        FLEX_CORNER * (p.x_m * p.y_m).signum(),
    ]
}

/// docs/design-notes.md section 7 tuning: w_i = alpha^2 w_bw, w_d = alpha w_bw, w_lp = w_bw / alpha, and
/// kp such that |G_kk(j w_bw) C_k(j w_bw)| = 1 with G_kk = 1/(s^2 + 2 zeta w s + w^2).
fn tune(omega_rad_s: f64, zeta: f64) -> Controller {
    let w_bw = 2.0 * PI * BANDWIDTH_HZ;
    let unit = Controller {
        kp: 1.0,
        wi_rad_s: ALPHA * ALPHA * w_bw,
        wd_rad_s: ALPHA * w_bw,
        wlp_rad_s: w_bw / ALPHA,
        zlp: ZLP,
    };
    let (c_re, c_im) = controller::response(&unit, (0.0, w_bw));
    let (g_re, g_im) = (
        omega_rad_s * omega_rad_s - w_bw * w_bw,
        2.0 * zeta * omega_rad_s * w_bw,
    );
    let plant_gain = 1.0 / g_re.hypot(g_im);
    Controller {
        kp: 1.0 / (plant_gain * c_re.hypot(c_im)),
        ..unit
    }
}

/// Inverse of the 4x4 matrix `m` (rows), by Gauss-Jordan elimination with partial pivoting.
fn invert(m: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = m.len();
    let mut a: Vec<Vec<f64>> = m
        .iter()
        .enumerate()
        .map(|(i, row)| {
            let mut r = row.clone();
            r.extend((0..n).map(|j| f64::from(u8::from(i == j))));
            r
        })
        .collect();
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()))
            .expect("non-empty");
        a.swap(col, pivot);
        let p = a[col][col];
        a[col].iter_mut().for_each(|v| *v /= p);
        for row in 0..n {
            if row != col {
                let f = a[row][col];
                let pivot_row = a[col].clone();
                a[row]
                    .iter_mut()
                    .zip(&pivot_row)
                    .for_each(|(v, pv)| *v -= f * pv);
            }
        }
    }
    a.into_iter().map(|r| r[n..].to_vec()).collect()
}

fn transpose(m: &[Vec<f64>]) -> Vec<Vec<f64>> {
    (0..m[0].len())
        .map(|j| m.iter().map(|row| row[j]).collect())
        .collect()
}

fn hand_made_design_point() -> DesignPoint {
    let omega_flex = 2.0 * PI * FLEX_HZ;
    let modes = vec![
        ("z", 0.0, 0.0),
        ("theta_x", 0.0, 0.0),
        ("theta_y", 0.0, 0.0),
        ("flex1", omega_flex, FLEX_ZETA),
    ]
    .into_iter()
    .map(|(label, omega_rad_s, zeta)| Mode {
        label: label.into(),
        omega_rad_s,
        zeta,
        controlled: true,
    })
    .collect();
    let points = corners();
    // c[sensor][mode] = shape at the sensor; b = c^T for collocated pairs (b[mode][actuator]).
    let c: Vec<Vec<f64>> = points.iter().map(|p| mode_shapes_at(p).to_vec()).collect();
    let b = transpose(&c);
    // Every mode is controlled, so B_c = b and C_c = c: T_u = B_c^-1, T_y = C_c^-1.
    let t_u = invert(&b);
    let t_y = invert(&c);
    let channel = |name: &str, mode: usize, to_physical: f64, omega: f64, zeta: f64| Channel {
        name: name.into(),
        mode,
        to_physical,
        controller: tune(omega, zeta),
    };
    let channels = vec![
        channel("z", 0, 1.0 / MASS_KG.sqrt(), 0.0, 0.0),
        channel("theta_x", 1, 1.0 / INERTIA_KG_M2.sqrt(), 0.0, 0.0),
        channel("theta_y", 2, 1.0 / INERTIA_KG_M2.sqrt(), 0.0, 0.0),
        channel("q1", 3, 1.0, omega_flex, FLEX_ZETA),
    ];
    DesignPoint {
        schema: SCHEMA.into(),
        name: "hand-made rigid 3-DOF stage with one 40 Hz saddle mode".into(),
        modes,
        actuators: points.clone(),
        sensors: points,
        b,
        c,
        t_u,
        t_y,
        channels,
        sample_time_s: SAMPLE_TIME_S,
        provenance: Provenance {
            spec: "hand-made (tests/tests/fixture.rs)".into(),
            theta_mm: Vec::new(),
            mass_kg: MASS_KG,
            flexible_hz: vec![FLEX_HZ],
            tool_version: env!("CARGO_PKG_VERSION").into(),
        },
    }
}

#[test]
fn committed_fixture_matches_its_derivation() {
    let generated = hand_made_design_point();
    generated
        .validate()
        .expect("the derivation gives a valid design point");
    let path = fixture_path();
    if std::env::var_os("REGENERATE_FIXTURE").is_some() {
        std::fs::write(&path, generated.to_json() + "\n").expect("write the fixture");
    }
    let text = std::fs::read_to_string(&path).expect("tests/fixtures/design-point.json exists");
    let committed = DesignPoint::from_json(&text).expect("the fixture parses");
    // serde_json writes the shortest representation that round-trips, so equality is exact.
    assert_eq!(committed, generated, "regenerate with REGENERATE_FIXTURE=1");
}

#[test]
fn rigid_channel_gain_matches_design_md_reference() {
    // docs/design-notes.md section 7: pure 1 kg rigid body at w_bw = 2 pi 100 -> K_p ~ 0.2868 m w_bw^2.
    let w_bw = 2.0 * PI * BANDWIDTH_HZ;
    let kp = tune(0.0, 0.0).kp;
    assert!(
        (kp / (MASS_KG * w_bw * w_bw) - 0.2868).abs() < 5e-4,
        "kp = {kp}"
    );
}

#[test]
fn decoupling_matrices_invert_the_controlled_shapes() {
    let point = hand_made_design_point();
    // T_y C = I and B^T... here b T_u = I (every mode is controlled).
    for (product, name) in [
        (multiply(&point.t_y, &point.c), "T_y C"),
        (multiply(&point.b, &point.t_u), "B T_u"),
    ] {
        for (i, row) in product.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                let identity = f64::from(u8::from(i == j));
                assert!((v - identity).abs() < 1e-12, "{name}[{i}][{j}] = {v}");
            }
        }
    }
}

fn multiply(x: &[Vec<f64>], y: &[Vec<f64>]) -> Vec<Vec<f64>> {
    x.iter()
        .map(|row| {
            (0..y[0].len())
                .map(|j| row.iter().zip(y).map(|(a, yr)| a * yr[j]).sum())
                .collect()
        })
        .collect()
}
