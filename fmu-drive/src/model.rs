//! The drive's dynamics and its [`fmi2_cs::Model`] implementation.
//!
//! State: coil current `i` and PI integrator `x` (V). Over a communication step the inputs
//! (force command, velocity) are held and the state is integrated with n = ceil(h /
//! max_internal_step) equal RK4 steps (see [`crate::parameters`] for the equations).

use crate::parameters::DriveParameters;
use crate::variables::{variables, RealVariable, Role, GUID, IDEAL_VR};
use fmi2_cs::Phase;

/// The complete dynamic state, parameters included (fmi2Reset restores the start values).
#[derive(Debug, Clone, PartialEq)]
pub struct DriveState {
    pub parameters: DriveParameters,
    pub ideal: bool,
    pub start_time_s: f64,
    pub time_s: f64,
    pub current_a: f64,
    pub integrator_v: f64,
    pub force_cmd_n: f64,
    pub velocity_m_s: f64,
}

/// One drive channel.
#[derive(Debug, Clone)]
pub struct Drive {
    vars: Vec<RealVariable>,
    state: DriveState,
}

/// Relative time tolerance of communication points (absorbs masters that accumulate steps).
const TIME_SNAP: f64 = 1e-9;
/// Most RK4 steps one `advance` (one fmi2DoStep) runs: bounds the work of a huge step (about a
/// second of work); a larger step is refused before any work.
pub const MAX_INTERNAL_STEPS: f64 = 1e7;

const STATE_MAGIC: &[u8; 8] = b"DRIVE\x00\x00\x01";

impl Default for Drive {
    fn default() -> Self {
        Drive::new(DriveParameters::default())
    }
}

impl Drive {
    /// A drive at rest at t = 0 with `parameters`, not ideal.
    pub fn new(parameters: DriveParameters) -> Drive {
        Drive {
            vars: variables(),
            state: DriveState {
                parameters,
                ideal: false,
                start_time_s: 0.0,
                time_s: 0.0,
                current_a: 0.0,
                integrator_v: 0.0,
                force_cmd_n: 0.0,
                velocity_m_s: 0.0,
            },
        }
    }

    /// The current reference: force command / k_f, clamped to +-i_max.
    fn current_reference_a(&self) -> f64 {
        let p = &self.state.parameters;
        let limit = p.current_max_a;
        (self.state.force_cmd_n / p.force_constant_n_per_a).clamp(-limit, limit)
    }

    /// The PI output before the supply limit, at current `i` and integrator `x`.
    fn pi_voltage_v(&self, i_ref: f64, i: f64, x: f64) -> f64 {
        let (kp, _) = self.state.parameters.pi_gains();
        kp * (i_ref - i) + x
    }

    /// (di/dt, dx/dt) with the inputs held.
    fn derivatives(&self, i_ref: f64, i: f64, x: f64) -> (f64, f64) {
        let p = &self.state.parameters;
        let (_, ki) = p.pi_gains();
        let e = i_ref - i;
        let v_pi = self.pi_voltage_v(i_ref, i, x);
        let v = v_pi.clamp(-p.voltage_max_v, p.voltage_max_v);
        // Conditional integration: hold while saturated and the error pushes further in.
        let winding_up = v_pi.abs() > p.voltage_max_v && e * v_pi > 0.0;
        let dx = if winding_up { 0.0 } else { ki * e };
        let back_emf_v = p.force_constant_n_per_a * self.state.velocity_m_s;
        let di = (v - p.resistance_ohm * i - back_emf_v) / p.inductance_h;
        (di, dx)
    }

    fn rk4(&mut self, i_ref: f64, dt: f64) {
        let (i, x) = (self.state.current_a, self.state.integrator_v);
        let f = |i: f64, x: f64| self.derivatives(i_ref, i, x);
        let k1 = f(i, x);
        let k2 = f(i + 0.5 * dt * k1.0, x + 0.5 * dt * k1.1);
        let k3 = f(i + 0.5 * dt * k2.0, x + 0.5 * dt * k2.1);
        let k4 = f(i + dt * k3.0, x + dt * k3.1);
        self.state.current_a = i + dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        self.state.integrator_v = x + dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
    }

    /// Advances to `t_end_s` with the inputs held.
    pub fn advance(&mut self, t_end_s: f64) -> Result<(), String> {
        let h = t_end_s - self.state.time_s;
        if !(t_end_s.is_finite() && h > 0.0) {
            return Err(format!(
                "cannot step from t = {} to t = {t_end_s}",
                self.state.time_s
            ));
        }
        if !self.state.ideal {
            let n = (h / self.state.parameters.max_internal_step_s)
                .ceil()
                .max(1.0);
            if n > MAX_INTERNAL_STEPS {
                return Err(format!(
                    "a step of {h} s needs {n} internal steps (limit MAX_INTERNAL_STEPS = {MAX_INTERNAL_STEPS:e} per fmi2DoStep); split the step"
                ));
            }
            let i_ref = self.current_reference_a();
            for _ in 0..n as u64 {
                self.rk4(i_ref, h / n);
            }
        }
        self.state.time_s = t_end_s;
        if self.state.current_a.is_finite() && self.state.integrator_v.is_finite() {
            Ok(())
        } else {
            Err(format!("the drive diverged before t = {t_end_s}"))
        }
    }

    /// Value of the Real variable with `role`.
    pub fn value(&self, role: Role) -> f64 {
        let s = &self.state;
        let p = &s.parameters;
        let ideal_current = s.force_cmd_n / p.force_constant_n_per_a;
        match role {
            Role::ForceCmd => s.force_cmd_n,
            Role::Velocity => s.velocity_m_s,
            Role::Force if s.ideal => s.force_cmd_n,
            Role::Force => p.force_constant_n_per_a * s.current_a,
            Role::Current if s.ideal => ideal_current,
            Role::Current => s.current_a,
            Role::Voltage if s.ideal => {
                p.resistance_ohm * ideal_current + p.force_constant_n_per_a * s.velocity_m_s
            }
            Role::Voltage => {
                let v = self.pi_voltage_v(self.current_reference_a(), s.current_a, s.integrator_v);
                v.clamp(-p.voltage_max_v, p.voltage_max_v)
            }
            Role::Parameter(i) => p.named()[i].1,
        }
    }

    fn variable(&self, vr: u32) -> Result<&RealVariable, String> {
        self.vars
            .get(vr as usize)
            .ok_or_else(|| format!("unknown Real value reference {vr}"))
    }

    /// Sets a Real input or (before stepping) a parameter.
    pub fn set(&mut self, vr: u32, value: f64, phase: Phase) -> Result<(), String> {
        let var = self.variable(vr)?;
        let name = var.name;
        if !value.is_finite() {
            return Err(format!("{name}: value {value} is not finite"));
        }
        match var.role {
            Role::ForceCmd => self.state.force_cmd_n = value,
            Role::Velocity => self.state.velocity_m_s = value,
            Role::Parameter(i) => {
                if !phase.before_stepping() {
                    return Err(format!(
                        "{name} is a fixed parameter: set it before fmi2ExitInitializationMode"
                    ));
                }
                let mut p = self.state.parameters;
                *p.slot_mut(i).expect("parameter index from the table") = value;
                p.validate()?;
                self.state.parameters = p;
            }
            _ => return Err(format!("{name} is an output and cannot be set")),
        }
        Ok(())
    }

    pub fn set_ideal(&mut self, ideal: bool) {
        self.state.ideal = ideal;
    }

    pub fn parameters(&self) -> &DriveParameters {
        &self.state.parameters
    }
}

fn put_f64(out: &mut Vec<u8>, x: f64) {
    out.extend_from_slice(&x.to_le_bytes());
}

impl fmi2_cs::Model for Drive {
    type State = DriveState;

    fn instantiate(_resource_location: Option<&str>, guid: &str) -> Result<Drive, String> {
        // The drive reads no resources; its parameters are FMU parameters.
        if guid != GUID {
            return Err(format!(
                "GUID mismatch: the importer passed {guid:?}, this drive binary is {GUID:?}"
            ));
        }
        Ok(Drive::default())
    }

    fn describe(&self) -> String {
        "voice-coil drive".into()
    }

    fn state(&self) -> &DriveState {
        &self.state
    }

    fn set_state(&mut self, state: &DriveState) -> Result<(), String> {
        self.state.clone_from(state);
        Ok(())
    }

    fn state_to_bytes(&self, s: &DriveState) -> Vec<u8> {
        let mut out = STATE_MAGIC.to_vec();
        for (_, value) in s.parameters.named() {
            put_f64(&mut out, value);
        }
        out.push(u8::from(s.ideal));
        for x in [
            s.start_time_s,
            s.time_s,
            s.current_a,
            s.integrator_v,
            s.force_cmd_n,
            s.velocity_m_s,
        ] {
            put_f64(&mut out, x);
        }
        out
    }

    fn state_from_bytes(&self, bytes: &[u8]) -> Result<DriveState, String> {
        let n_params = DriveParameters::default().named().len();
        let expected = STATE_MAGIC.len() + 8 * n_params + 1 + 8 * 6;
        if bytes.len() != expected || &bytes[..STATE_MAGIC.len()] != STATE_MAGIC {
            return Err(format!(
                "not a serialized drive FMU state ({} bytes, expected {expected} with the drive's magic)",
                bytes.len()
            ));
        }
        let body = &bytes[STATE_MAGIC.len()..];
        let f = |k: usize| f64::from_le_bytes(body[8 * k..8 * k + 8].try_into().expect("8 bytes"));
        let mut parameters = DriveParameters::default();
        for i in 0..n_params {
            *parameters.slot_mut(i).expect("index in range") = f(i);
        }
        parameters.validate()?;
        let flag = body[8 * n_params];
        if flag > 1 {
            return Err("the serialized drive state has an invalid ideal flag".into());
        }
        let g = |k: usize| {
            let at = 8 * n_params + 1 + 8 * k;
            f64::from_le_bytes(body[at..at + 8].try_into().expect("8 bytes"))
        };
        let state = DriveState {
            parameters,
            ideal: flag == 1,
            start_time_s: g(0),
            time_s: g(1),
            current_a: g(2),
            integrator_v: g(3),
            force_cmd_n: g(4),
            velocity_m_s: g(5),
        };
        if (0..6).map(g).all(f64::is_finite) {
            Ok(state)
        } else {
            Err("the serialized drive state has non-finite numbers".into())
        }
    }

    fn restart_at(&mut self, start_time_s: f64) {
        let s = &mut self.state;
        s.start_time_s = start_time_s;
        s.time_s = start_time_s;
        s.current_a = 0.0;
        s.integrator_v = 0.0;
    }

    fn time_s(&self) -> f64 {
        self.state.time_s
    }

    fn time_tolerance_s(&self) -> f64 {
        TIME_SNAP * self.state.time_s.abs().max(1e-3)
    }

    fn do_step(&mut self, t_end_s: f64) -> Result<(), String> {
        self.advance(t_end_s)
    }

    fn get_real(&mut self, vr: u32) -> Result<f64, String> {
        let role = self.variable(vr)?.role;
        Ok(self.value(role))
    }

    fn set_real(&mut self, vr: u32, value: f64, phase: Phase) -> Result<(), String> {
        self.set(vr, value, phase)
    }

    fn get_boolean(&mut self, vr: u32) -> Result<bool, String> {
        if vr == IDEAL_VR {
            Ok(self.state.ideal)
        } else {
            Err(format!("unknown Boolean value reference {vr}"))
        }
    }

    fn set_boolean(&mut self, vr: u32, value: bool, phase: Phase) -> Result<(), String> {
        if vr != IDEAL_VR {
            return Err(format!("unknown Boolean value reference {vr}"));
        }
        if !phase.before_stepping() {
            return Err(
                "ideal is a fixed parameter: set it before fmi2ExitInitializationMode".into(),
            );
        }
        self.state.ideal = value;
        Ok(())
    }
}
