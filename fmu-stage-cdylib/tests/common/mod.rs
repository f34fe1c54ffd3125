//! Shared test fixtures: a small design point (rigid 3-DOF plate + one flexible twist mode,
//! four co-located actuator/sensor pairs at the corners), its FMU resources in a temporary
//! directory, a capturing logger and thin wrappers around the exported FMI functions.
#![allow(dead_code)] // each test file uses a different subset

use design_point::controller;
use design_point::*;
use fmu_stage::variables::{guid, DESIGN_FILE};
use fmu_stage_binary::*;
use std::ffi::{c_char, c_void, CStr, CString};
use std::path::PathBuf;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

pub const MASS_KG: f64 = 2.0;
pub const SIDE_M: f64 = 0.3;
pub const CORNER_M: f64 = 0.12;
pub const FLEX_HZ: f64 = 300.0;
pub const RIGID_BW_HZ: f64 = 50.0;
pub const FLEX_BW_HZ: f64 = 450.0;

/// docs/design-notes.md section 7 controller at bandwidth `w_bw`, with K_p making |G C| = 1 at w_bw for the
/// channel plant `g_mag` = |G(j w_bw)|.
pub fn tuned(w_bw: f64, g_mag: f64) -> Controller {
    let alpha = 0.3;
    let mut c = Controller {
        kp: 1.0,
        wi_rad_s: alpha * alpha * w_bw,
        wd_rad_s: alpha * w_bw,
        wlp_rad_s: w_bw / alpha,
        zlp: 0.7,
    };
    let (re, im) = controller::response(&c, (0.0, w_bw));
    c.kp = 1.0 / (g_mag * (re * re + im * im).sqrt());
    c
}

/// The mode shapes (mass-normalized vertical displacement) at (x, y): z, theta_x, theta_y, twist.
fn shapes(x: f64, y: f64) -> [f64; 4] {
    let inertia = MASS_KG * SIDE_M * SIDE_M / 12.0;
    // Twist x y normalized over the uniform plate: integral (xy)^2 dm = m L^4 / 144.
    let twist_norm = (MASS_KG * SIDE_M.powi(4) / 144.0).sqrt();
    [
        1.0 / MASS_KG.sqrt(),
        y / inertia.sqrt(),
        -x / inertia.sqrt(),
        x * y / twist_norm,
    ]
}

pub fn design() -> DesignPoint {
    let corners = [(1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0), (1.0, -1.0)].map(|(sx, sy)| Point {
        x_m: sx * CORNER_M,
        y_m: sy * CORNER_M,
    });
    let c: Vec<Vec<f64>> = corners
        .iter()
        .map(|p| shapes(p.x_m, p.y_m).to_vec())
        .collect();
    let b: Vec<Vec<f64>> = (0..4).map(|i| (0..4).map(|j| c[j][i]).collect()).collect();
    // The corner shape matrix has orthogonal columns: C^-1 = diag(1/|c_j|^2) C^T.
    let norms: Vec<f64> = (0..4)
        .map(|j| (0..4).map(|s| c[s][j] * c[s][j]).sum())
        .collect();
    let t_y: Vec<Vec<f64>> = (0..4)
        .map(|j| (0..4).map(|s| c[s][j] / norms[j]).collect())
        .collect();
    // B T_u = I with B = C^T: T_u = C^-T = (C^-1)^T.
    let t_u: Vec<Vec<f64>> = (0..4)
        .map(|a| (0..4).map(|j| t_y[j][a]).collect())
        .collect();
    let w_flex = 2.0 * std::f64::consts::PI * FLEX_HZ;
    let zeta_flex = 0.02;
    let rigid_bw = 2.0 * std::f64::consts::PI * RIGID_BW_HZ;
    let flex_bw = 2.0 * std::f64::consts::PI * FLEX_BW_HZ;
    let flex_g = 1.0
        / ((w_flex * w_flex - flex_bw * flex_bw).powi(2)
            + (2.0 * zeta_flex * w_flex * flex_bw).powi(2))
        .sqrt();
    let inertia = MASS_KG * SIDE_M * SIDE_M / 12.0;
    let channel = |name: &str, mode: usize, to_physical: f64, controller: Controller| Channel {
        name: name.into(),
        mode,
        to_physical,
        controller,
    };
    let mode = |label: &str, omega_rad_s: f64, zeta: f64| Mode {
        label: label.into(),
        omega_rad_s,
        zeta,
        controlled: true,
    };
    DesignPoint {
        schema: SCHEMA.into(),
        name: "test plate".into(),
        modes: vec![
            mode("z", 0.0, 0.0),
            mode("theta_x", 0.0, 0.0),
            mode("theta_y", 0.0, 0.0),
            mode("twist", w_flex, zeta_flex),
        ],
        actuators: corners.to_vec(),
        sensors: corners.to_vec(),
        b,
        c,
        t_u,
        t_y,
        channels: vec![
            channel(
                "z",
                0,
                1.0 / MASS_KG.sqrt(),
                tuned(rigid_bw, 1.0 / (rigid_bw * rigid_bw)),
            ),
            channel(
                "theta_x",
                1,
                1.0 / inertia.sqrt(),
                tuned(rigid_bw, 1.0 / (rigid_bw * rigid_bw)),
            ),
            channel(
                "theta_y",
                2,
                1.0 / inertia.sqrt(),
                tuned(rigid_bw, 1.0 / (rigid_bw * rigid_bw)),
            ),
            channel("q1", 3, 1.0, tuned(flex_bw, flex_g)),
        ],
        sample_time_s: 5e-5,
        provenance: Provenance {
            spec: "test".into(),
            mass_kg: MASS_KG,
            flexible_hz: vec![FLEX_HZ],
            ..Default::default()
        },
    }
}

/// A fresh resource directory holding `design.json`; removed when dropped.
pub struct Resources {
    pub dir: PathBuf,
    pub guid: String,
}

impl Drop for Resources {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// Resources of `dp` in a directory whose name needs percent-encoding (space, '%').
pub fn resources(dp: &DesignPoint) -> Resources {
    static COUNTER: AtomicUsize = AtomicUsize::new(0);
    let n = COUNTER.fetch_add(1, Ordering::Relaxed);
    let dir = std::env::temp_dir().join(format!(
        "fmu-stage-test-{}-{n} with space%",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join(DESIGN_FILE), dp.to_json()).unwrap();
    Resources {
        dir,
        guid: guid(dp),
    }
}

/// `file:///...` URI of `dir`, percent-encoding everything but unreserved characters and '/'.
pub fn file_uri(dir: &std::path::Path) -> String {
    let mut uri = String::from("file://");
    for &b in dir.to_str().unwrap().as_bytes() {
        if b.is_ascii_alphanumeric() || b"-._~/".contains(&b) {
            uri.push(b as char);
        } else {
            uri.push_str(&format!("%{b:02X}"));
        }
    }
    uri
}

/// Log lines an instance sent: (status, category, message).
pub type Log = Mutex<Vec<(fmi2Status, String, String)>>;

/// Test-only logger. Stable Rust cannot define a C-variadic function, so this non-variadic
/// function with the five fixed parameters plus the single "%s" argument is cast to the variadic
/// callback type. On x86_64 SysV (and AArch64 Linux) the first six integer/pointer arguments of a
/// variadic call travel in the same registers as for a non-variadic call, so the message arrives
/// intact. The FMU always calls the logger with format "%s" and exactly one argument.
unsafe extern "C" fn capture(
    env: *mut c_void,
    _instance: *const c_char,
    status: fmi2Status,
    category: *const c_char,
    format: *const c_char,
    message: *const c_char,
) {
    assert_eq!(CStr::from_ptr(format).to_str().unwrap(), "%s");
    let log = &*(env as *const Log);
    let text = |p: *const c_char| CStr::from_ptr(p).to_string_lossy().into_owned();
    log.lock()
        .unwrap()
        .push((status, text(category), text(message)));
}

pub fn callbacks(log: &Log) -> fmi2CallbackFunctions {
    type Fixed = unsafe extern "C" fn(
        *mut c_void,
        *const c_char,
        fmi2Status,
        *const c_char,
        *const c_char,
        *const c_char,
    );
    // SAFETY: see `capture` (same ABI for these arguments on the supported targets).
    let logger: fmi2CallbackLogger =
        unsafe { std::mem::transmute::<Fixed, fmi2CallbackLogger>(capture) };
    fmi2CallbackFunctions {
        logger: Some(logger),
        allocateMemory: None,
        freeMemory: None,
        stepFinished: None,
        componentEnvironment: log as *const Log as *mut c_void,
    }
}

/// One FMU instance with its log; freed on drop unless already freed/fatal.
pub struct Fmu {
    pub c: fmi2Component,
    pub log: Box<Log>,
    pub freed: bool,
}

impl Fmu {
    pub fn instantiate(dp: &DesignPoint) -> Fmu {
        // The design is read once, at instantiation; the directory goes right after.
        let res = resources(dp);
        Fmu::instantiate_with(&file_uri(&res.dir), &res.guid, fmi2CoSimulation)
            .expect("instantiates")
    }

    pub fn instantiate_with(uri: &str, guid: &str, fmu_type: i32) -> Result<Fmu, Vec<String>> {
        let log: Box<Log> = Box::new(Mutex::new(Vec::new()));
        let functions = callbacks(&log);
        let (name, guid, uri) = (
            CString::new("test").unwrap(),
            CString::new(guid).unwrap(),
            CString::new(uri).unwrap(),
        );
        let c = unsafe {
            fmi2Instantiate(
                name.as_ptr(),
                fmu_type,
                guid.as_ptr(),
                uri.as_ptr(),
                &functions,
                0,
                0,
            )
        };
        if c.is_null() {
            Err(log.lock().unwrap().iter().map(|l| l.2.clone()).collect())
        } else {
            Ok(Fmu {
                c,
                log,
                freed: false,
            })
        }
    }

    /// Instantiated -> StepComplete at t = 0.
    pub fn initialize(&self) {
        unsafe {
            assert_eq!(
                fmi2SetupExperiment(self.c, 0, 0.0, 0.0, 0, 0.0),
                fmi2Status::fmi2OK
            );
            assert_eq!(fmi2EnterInitializationMode(self.c), fmi2Status::fmi2OK);
            assert_eq!(fmi2ExitInitializationMode(self.c), fmi2Status::fmi2OK);
        }
    }

    pub fn set(&self, vr: u32, value: f64) -> fmi2Status {
        unsafe { fmi2SetReal(self.c, &vr, 1, &value) }
    }

    pub fn get(&self, vrs: &[u32]) -> Vec<f64> {
        let mut out = vec![f64::NAN; vrs.len()];
        let status = unsafe { fmi2GetReal(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        assert_eq!(status, fmi2Status::fmi2OK, "{:?}", self.messages());
        out
    }

    pub fn step(&self, t: f64, h: f64) -> fmi2Status {
        unsafe { fmi2DoStep(self.c, t, h, 1) }
    }

    pub fn messages(&self) -> Vec<String> {
        self.log
            .lock()
            .unwrap()
            .iter()
            .map(|l| l.2.clone())
            .collect()
    }

    pub fn free(&mut self) {
        if !self.freed {
            unsafe { fmi2FreeInstance(self.c) };
            self.freed = true;
        }
    }
}

impl Drop for Fmu {
    fn drop(&mut self) {
        self.free();
    }
}
