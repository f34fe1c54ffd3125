//! The closed-loop simulation of one design point: the modal plant advanced exactly (ZOH blocks of
//! [`design_point::plant`]) and the digital channel controllers ([`design_point::controller`], Tustin at
//! `sample_time_s`) on their own sample grid.
//!
//! Timing. Controller tick k happens at t_k = start + k Ts (k an integer, so no drift). At t_k the
//! controller reads y = C q(t_k), forms the channel coordinates y_ch = T_y y, the error
//! e = r - y_ch (r = setpoint / to_physical, 0 for flexible channels), computes u and holds the
//! force command T_u u until t_{k+1}. The actuators apply (internal_actuation ? force_cmd : 0) +
//! force_ext. Communication points need not lie on the grid: the plant is advanced exactly to the
//! communication point and the grid resumes. A tick at exactly the current communication point is
//! *pending*: it is executed when the next step starts, with the inputs set at that point, and the
//! outputs (force_cmd) already show its result, so setting an input at a grid instant acts at that
//! instant whatever the step size. Communication points within [`GRID_SNAP`] * Ts of a grid
//! instant count as on it (absorbs the rounding of masters that accumulate step sizes).

use crate::variables::{guid, variables, Role, Variables};
use design_point::controller::{self, SisoSs};
use design_point::plant::{discretize_mode, ModeStep};
use design_point::DesignPoint;

/// The realizations of `controller::continuous` have order 2 or 3.
const MAX_CONTROLLER_ORDER: usize = 4;

/// Most controller ticks one `do_step` runs (fmi2DoStep's bound: a step's work is linear in
/// h / Ts, so h = 1e300 would never return). At the 20 kHz of the fixtures this is a 100 s step,
/// about 0.3 s of work for a few modes; a larger step is refused before any work.
pub const MAX_TICKS_PER_STEP: u64 = 2_000_000;

/// Fraction of the sample time within which a time counts as a grid instant.
pub const GRID_SNAP: f64 = 1e-6;

/// The constant part of the model, derived from the design point.
#[derive(Debug, Clone)]
struct Plan {
    omega_zeta: Vec<(f64, f64)>,
    /// ZOH step of every mode over one full sample interval.
    full_step: Vec<ModeStep>,
    b: Vec<Vec<f64>>,
    c: Vec<Vec<f64>>,
    t_u: Vec<Vec<f64>>,
    t_y: Vec<Vec<f64>>,
    /// Tustin-discretized controller of every channel.
    controllers: Vec<SisoSs>,
    to_physical: Vec<f64>,
    sample_time_s: f64,
}

/// The complete dynamic state: restoring it reproduces a trajectory bit for bit.
#[derive(Debug, Clone, PartialEq)]
pub struct State {
    pub start_time_s: f64,
    /// The current communication point (as the master gave it).
    pub time_s: f64,
    /// Index of the last grid instant at or before the current time.
    pub tick: u64,
    /// Time since grid instant `tick` (0 <= offset < Ts).
    pub offset_s: f64,
    /// Tick `tick` is due but not yet executed (only when `offset_s == 0`).
    pub tick_pending: bool,
    /// [q, q'] of every mode.
    pub q: Vec<[f64; 2]>,
    /// Controller states, channel after channel (orders from the realizations).
    pub controller_x: Vec<f64>,
    /// Held force command per actuator (N).
    pub force_cmd_n: Vec<f64>,
    /// Setpoint per channel in its physical unit (always 0 for flexible channels).
    pub setpoint: Vec<f64>,
    pub force_ext_n: Vec<f64>,
    pub internal_actuation: bool,
}

/// The design point in closed loop, stepped by communication points.
#[derive(Debug, Clone)]
pub struct Model {
    /// The design point's name (for the instantiation trace).
    name: String,
    plan: Plan,
    vars: Variables,
    guid: String,
    state: State,
    /// Current value of every Real variable (index = value reference), valid unless `dirty`.
    values: Vec<f64>,
    dirty: bool,
    // Scratch buffers of the tick and output evaluation (no allocation per step).
    y: Vec<f64>,
    y_ch: Vec<f64>,
    u: Vec<f64>,
    modal_force: Vec<f64>,
    force_cmd_out: Vec<f64>,
}

impl Model {
    /// The model of a validated design point at rest at t = 0.
    pub fn new(dp: &DesignPoint) -> Model {
        let ts = dp.sample_time_s;
        let controllers: Vec<SisoSs> = dp
            .channels
            .iter()
            .map(|ch| controller::tustin(&controller::continuous(&ch.controller), ts))
            .collect();
        assert!(
            controllers
                .iter()
                .all(|c| c.order() <= MAX_CONTROLLER_ORDER),
            "controller realizations are of order 2 or 3"
        );
        let plan = Plan {
            omega_zeta: dp.modes.iter().map(|m| (m.omega_rad_s, m.zeta)).collect(),
            full_step: dp
                .modes
                .iter()
                .map(|m| discretize_mode(m.omega_rad_s, m.zeta, ts))
                .collect(),
            b: dp.b.clone(),
            c: dp.c.clone(),
            t_u: dp.t_u.clone(),
            t_y: dp.t_y.clone(),
            to_physical: dp.channels.iter().map(|c| c.to_physical).collect(),
            controllers,
            sample_time_s: ts,
        };
        let state = State {
            start_time_s: 0.0,
            time_s: 0.0,
            tick: 0,
            offset_s: 0.0,
            tick_pending: true,
            q: vec![[0.0; 2]; dp.n_modes()],
            controller_x: vec![0.0; plan.controllers.iter().map(SisoSs::order).sum()],
            force_cmd_n: vec![0.0; dp.n_actuators()],
            setpoint: vec![0.0; dp.n_channels()],
            force_ext_n: vec![0.0; dp.n_actuators()],
            internal_actuation: true,
        };
        let vars = variables(dp);
        Model {
            values: vec![0.0; vars.real.len()],
            dirty: true,
            y: vec![0.0; dp.n_sensors()],
            y_ch: vec![0.0; dp.n_channels()],
            u: vec![0.0; dp.n_channels()],
            modal_force: vec![0.0; dp.n_modes()],
            force_cmd_out: vec![0.0; dp.n_actuators()],
            guid: guid(dp),
            name: dp.name.clone(),
            vars,
            plan,
            state,
        }
    }

    pub fn variables(&self) -> &Variables {
        &self.vars
    }

    pub fn design_name(&self) -> &str {
        &self.name
    }

    pub fn guid(&self) -> &str {
        &self.guid
    }

    pub fn state(&self) -> &State {
        &self.state
    }

    pub fn sample_time_s(&self) -> f64 {
        self.plan.sample_time_s
    }

    pub fn time_s(&self) -> f64 {
        self.state.time_s
    }

    /// Back to rest at `start_time_s`, inputs and parameter kept.
    pub fn restart_at(&mut self, start_time_s: f64) {
        let s = &mut self.state;
        s.start_time_s = start_time_s;
        s.time_s = start_time_s;
        s.tick = 0;
        s.offset_s = 0.0;
        s.tick_pending = true;
        s.q.iter_mut().for_each(|x| *x = [0.0; 2]);
        s.controller_x.iter_mut().for_each(|x| *x = 0.0);
        s.force_cmd_n.iter_mut().for_each(|x| *x = 0.0);
        self.dirty = true;
    }

    /// Replaces the dynamic state (from a saved FMU state); its shapes must match this model.
    pub fn set_state(&mut self, state: &State) -> Result<(), String> {
        if !same_shape(&self.state, state) {
            return Err("the FMU state belongs to a different design point (shapes differ)".into());
        }
        self.state.clone_from(state);
        self.dirty = true;
        Ok(())
    }

    pub fn internal_actuation(&self) -> bool {
        self.state.internal_actuation
    }

    pub fn set_internal_actuation(&mut self, on: bool) {
        self.state.internal_actuation = on;
        self.dirty = true;
    }

    /// The value of Real variable `vr`.
    pub fn get_real(&mut self, vr: u32) -> Result<f64, String> {
        if self.dirty {
            self.evaluate();
        }
        self.values
            .get(vr as usize)
            .copied()
            .ok_or_else(|| format!("unknown Real value reference {vr}"))
    }

    /// Sets the Real input `vr`; outputs and parameters are not settable, values must be finite.
    pub fn set_real(&mut self, vr: u32, value: f64) -> Result<(), String> {
        let var = self
            .vars
            .real
            .get(vr as usize)
            .ok_or_else(|| format!("unknown Real value reference {vr}"))?;
        if !value.is_finite() {
            return Err(format!("{}: value {value} is not finite", var.name));
        }
        match var.role {
            Role::Setpoint(ch) => self.state.setpoint[ch] = value,
            Role::ForceExt(j) => self.state.force_ext_n[j] = value,
            _ => return Err(format!("{} is an output and cannot be set", var.name)),
        }
        self.dirty = true;
        Ok(())
    }

    /// Advances from the current communication point to `t_end_s` (> current time).
    pub fn do_step(&mut self, t_end_s: f64) -> Result<(), String> {
        if !(t_end_s.is_finite() && t_end_s > self.state.time_s) {
            return Err(format!(
                "cannot step from t = {} to t = {t_end_s}",
                self.state.time_s
            ));
        }
        let ts = self.plan.sample_time_s;
        let (k_end, offset_end) = grid_position(t_end_s - self.state.start_time_s, ts);
        let ticks = k_end.saturating_sub(self.state.tick);
        if ticks > MAX_TICKS_PER_STEP {
            return Err(format!(
                "a step to t = {t_end_s} takes {ticks} controller ticks of {ts} s \
                 (limit MAX_TICKS_PER_STEP = {MAX_TICKS_PER_STEP} per fmi2DoStep); split the step"
            ));
        }
        // Stops at (k_end, offset_end): a tick due exactly there stays pending for the next step.
        while (self.state.tick, self.state.offset_s) < (k_end, offset_end) {
            if self.state.tick_pending {
                self.tick();
            }
            self.update_modal_force();
            if self.state.tick < k_end {
                let full = self.state.offset_s == 0.0;
                self.advance_plant(ts - self.state.offset_s, full);
                self.state.tick += 1;
                self.state.offset_s = 0.0;
                self.state.tick_pending = true;
            } else {
                self.advance_plant(offset_end - self.state.offset_s, false);
                self.state.offset_s = offset_end;
            }
        }
        self.state.time_s = t_end_s;
        self.dirty = true;
        let finite = self
            .state
            .q
            .iter()
            .flatten()
            .chain(&self.state.controller_x)
            .all(|x| x.is_finite());
        if finite {
            Ok(())
        } else {
            Err(format!(
                "the closed loop diverged (non-finite state) before t = {t_end_s}"
            ))
        }
    }

    /// Executes the due controller tick: sample, update controller states, hold the new command.
    fn tick(&mut self) {
        self.sample_channels();
        self.channel_commands(true);
        mat_vec(&self.plan.t_u, &self.u, &mut self.state.force_cmd_n);
        self.state.tick_pending = false;
    }

    /// y = C q, y_ch = T_y y at the current time.
    fn sample_channels(&mut self) {
        for (yi, row) in self.y.iter_mut().zip(&self.plan.c) {
            *yi = row.iter().zip(&self.state.q).map(|(c, x)| c * x[0]).sum();
        }
        mat_vec(&self.plan.t_y, &self.y, &mut self.y_ch);
    }

    /// u = Cd x + Dd e per channel from the sampled `y_ch`; with `update` also x <- Ad x + Bd e.
    fn channel_commands(&mut self, update: bool) {
        let mut offset = 0;
        for (ch, ctrl) in self.plan.controllers.iter().enumerate() {
            let n = ctrl.order();
            let x = &mut self.state.controller_x[offset..offset + n];
            let e = self.state.setpoint[ch] / self.plan.to_physical[ch] - self.y_ch[ch];
            self.u[ch] = ctrl.c.iter().zip(x.iter()).map(|(c, x)| c * x).sum::<f64>() + ctrl.d * e;
            if update {
                let next: [f64; MAX_CONTROLLER_ORDER] = std::array::from_fn(|i| {
                    if i < n {
                        ctrl.a[i]
                            .iter()
                            .zip(x.iter())
                            .map(|(a, x)| a * x)
                            .sum::<f64>()
                            + ctrl.b[i] * e
                    } else {
                        0.0
                    }
                });
                x.copy_from_slice(&next[..n]);
            }
            offset += n;
        }
    }

    /// Modal forces b^T-weighted from the actuator forces currently applied.
    fn update_modal_force(&mut self) {
        let s = &self.state;
        for (f, row) in self.modal_force.iter_mut().zip(&self.plan.b) {
            *f = row
                .iter()
                .enumerate()
                .map(|(j, b)| {
                    let commanded = if s.internal_actuation {
                        s.force_cmd_n[j]
                    } else {
                        0.0
                    };
                    b * (commanded + s.force_ext_n[j])
                })
                .sum();
        }
    }

    fn advance_plant(&mut self, dt_s: f64, full_interval: bool) {
        for (i, x) in self.state.q.iter_mut().enumerate() {
            let step = if full_interval {
                self.plan.full_step[i]
            } else {
                let (w, zeta) = self.plan.omega_zeta[i];
                discretize_mode(w, zeta, dt_s)
            };
            *x = step.apply(*x, self.modal_force[i]);
        }
    }

    /// Fills `values` from the state (outputs) and the inputs.
    fn evaluate(&mut self) {
        self.sample_channels();
        if self.state.tick_pending {
            // The pending tick's command, computed from the current inputs (not committed).
            self.channel_commands(false);
            mat_vec(&self.plan.t_u, &self.u, &mut self.force_cmd_out);
        } else {
            self.force_cmd_out.copy_from_slice(&self.state.force_cmd_n);
        }
        let (s, y, y_ch, cmd) = (&self.state, &self.y, &self.y_ch, &self.force_cmd_out);
        let position = |ch: usize| y_ch[ch] * self.plan.to_physical[ch];
        for (value, var) in self.values.iter_mut().zip(&self.vars.real) {
            *value = match var.role {
                Role::Setpoint(ch) => s.setpoint[ch],
                Role::ForceExt(j) => s.force_ext_n[j],
                Role::Position(ch) => position(ch),
                Role::QFlex(ch) => y_ch[ch],
                Role::Sensor(i) => y[i],
                Role::ForceCmd(j) => cmd[j],
                Role::Error(ch) => s.setpoint[ch] - position(ch),
                Role::Velocity(j) => (self.plan.b.iter().zip(&s.q))
                    .map(|(row, x)| row[j] * x[1])
                    .sum(),
            };
        }
        self.dirty = false;
    }

    /// The state as bytes (little endian, tagged with the GUID so it only loads into the same
    /// design): the body of fmi2SerializeFMUstate.
    pub fn state_to_bytes(&self, state: &State) -> Vec<u8> {
        let mut out = Vec::with_capacity(64 + 8 * (2 * state.q.len() + state.controller_x.len()));
        out.extend_from_slice(STATE_MAGIC);
        put_u64(&mut out, self.guid.len() as u64);
        out.extend_from_slice(self.guid.as_bytes());
        for n in [
            state.q.len(),
            state.controller_x.len(),
            state.force_cmd_n.len(),
            state.setpoint.len(),
        ] {
            put_u64(&mut out, n as u64);
        }
        for x in [state.start_time_s, state.time_s] {
            put_f64(&mut out, x);
        }
        put_u64(&mut out, state.tick);
        put_f64(&mut out, state.offset_s);
        out.push(u8::from(state.tick_pending));
        out.push(u8::from(state.internal_actuation));
        let q = state.q.iter().flatten();
        for &x in q
            .chain(&state.controller_x)
            .chain(&state.force_cmd_n)
            .chain(&state.setpoint)
            .chain(&state.force_ext_n)
        {
            put_f64(&mut out, x);
        }
        out
    }

    /// Inverse of [`Model::state_to_bytes`]; rejects other designs, other layouts and truncation.
    pub fn state_from_bytes(&self, bytes: &[u8]) -> Result<State, String> {
        let mut r = Reader { bytes, at: 0 };
        if r.take(STATE_MAGIC.len())? != STATE_MAGIC {
            return Err("not a serialized stage FMU state (bad magic)".into());
        }
        let guid_len = r.u64()? as usize;
        if r.take(guid_len)? != self.guid.as_bytes() {
            return Err(
                "the serialized FMU state belongs to a different design point (GUID differs)"
                    .into(),
            );
        }
        let template = &self.state;
        let shape = [
            template.q.len(),
            template.controller_x.len(),
            template.force_cmd_n.len(),
            template.setpoint.len(),
        ];
        for expected in shape {
            if r.u64()? != expected as u64 {
                return Err("the serialized FMU state has a different layout".into());
            }
        }
        let mut state = template.clone();
        state.start_time_s = r.f64()?;
        state.time_s = r.f64()?;
        state.tick = r.u64()?;
        state.offset_s = r.f64()?;
        state.tick_pending = r.flag()?;
        state.internal_actuation = r.flag()?;
        for x in state.q.iter_mut() {
            *x = [r.f64()?, r.f64()?];
        }
        for v in state
            .controller_x
            .iter_mut()
            .chain(state.force_cmd_n.iter_mut())
            .chain(state.setpoint.iter_mut())
            .chain(state.force_ext_n.iter_mut())
        {
            *v = r.f64()?;
        }
        let numbers = state
            .q
            .iter()
            .flatten()
            .chain(&state.controller_x)
            .chain(&state.force_cmd_n);
        let all_finite = numbers
            .chain(&state.setpoint)
            .chain(&state.force_ext_n)
            .all(|x| x.is_finite())
            && state.start_time_s.is_finite()
            && state.time_s.is_finite();
        let on_grid = (0.0..self.plan.sample_time_s).contains(&state.offset_s)
            && (!state.tick_pending || state.offset_s == 0.0);
        if !(all_finite && on_grid) {
            return Err("the serialized FMU state holds non-finite or inconsistent values".into());
        }
        // The time must be where the grid position says (start + tick Ts + offset), up to the
        // master rounding the grid absorbs; a patched time or start would make the next step
        // run from somewhere else entirely (or for ever).
        let ts = self.plan.sample_time_s;
        let grid_time = state.start_time_s + state.tick as f64 * ts + state.offset_s;
        let tolerance = 2.0 * GRID_SNAP * ts + 1e-12 * grid_time.abs().max(state.time_s.abs());
        if state.time_s < state.start_time_s || (grid_time - state.time_s).abs() > tolerance {
            return Err(format!(
                "the serialized FMU state is inconsistent: time {} s but start {} s + {} ticks of {ts} s + {} s",
                state.time_s, state.start_time_s, state.tick, state.offset_s
            ));
        }
        if r.at != bytes.len() {
            return Err(format!(
                "the serialized FMU state has {} trailing bytes",
                bytes.len() - r.at
            ));
        }
        Ok(state)
    }
}

const STATE_MAGIC: &[u8; 8] = b"STAGEFS1";

fn put_u64(out: &mut Vec<u8>, x: u64) {
    out.extend_from_slice(&x.to_le_bytes());
}

fn put_f64(out: &mut Vec<u8>, x: f64) {
    out.extend_from_slice(&x.to_le_bytes());
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len());
        let end = end.ok_or("the serialized FMU state is truncated")?;
        let slice = &self.bytes[self.at..end];
        self.at = end;
        Ok(slice)
    }

    fn u64(&mut self) -> Result<u64, String> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }

    fn f64(&mut self) -> Result<f64, String> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().expect("8 bytes"),
        ))
    }

    fn flag(&mut self) -> Result<bool, String> {
        match self.take(1)?[0] {
            0 => Ok(false),
            1 => Ok(true),
            b => Err(format!(
                "the serialized FMU state has an invalid flag byte {b}"
            )),
        }
    }
}

/// (k, offset) with t = k Ts + offset, 0 <= offset < Ts, snapped to the grid within GRID_SNAP Ts.
fn grid_position(t_rel_s: f64, ts: f64) -> (u64, f64) {
    let k = (t_rel_s / ts).floor().max(0.0);
    let offset = t_rel_s - k * ts;
    let tol = GRID_SNAP * ts;
    if offset > ts - tol {
        (k as u64 + 1, 0.0)
    } else if offset < tol {
        (k as u64, 0.0)
    } else {
        (k as u64, offset)
    }
}

fn mat_vec(m: &[Vec<f64>], x: &[f64], out: &mut [f64]) {
    for (o, row) in out.iter_mut().zip(m) {
        *o = row.iter().zip(x).map(|(a, b)| a * b).sum();
    }
}

fn same_shape(a: &State, b: &State) -> bool {
    a.q.len() == b.q.len()
        && a.controller_x.len() == b.controller_x.len()
        && a.force_cmd_n.len() == b.force_cmd_n.len()
        && a.setpoint.len() == b.setpoint.len()
        && a.force_ext_n.len() == b.force_ext_n.len()
}
