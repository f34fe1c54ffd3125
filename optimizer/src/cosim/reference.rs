//! The monolithic reference of a stage with drives: plant, drives and digital controllers as one
//! linear system, integrated together (no communication step), to check co-simulations against.
//!
//! Written from the equations, not from the FMUs' code: modes `q_i'' + 2 zeta_i w_i q_i' +
//! w_i^2 q_i = sum_j b_ij F_j`; the controllers (Tustin, `design_point::controller`) tick every Ts
//! on `e = r / to_physical - T_y C q` and hold `F_cmd = T_u u`; the drives are one of
//! [`DriveModel`]. Between ticks the continuous part is integrated with classical RK4 at
//! Ts / `substeps` (error O((w dt)^4), far below the co-simulation errors it is compared with).

use anyhow::{bail, Result};
use design_point::controller::{self, SisoSs};
use design_point::DesignPoint;
use fmi_host::SimulationResult;
use fmu_drive::DriveParameters;
use fmu_stage::variables::is_rigid_channel;

/// The drive of every actuator in the reference.
#[derive(Debug, Clone, PartialEq)]
pub enum DriveModel {
    /// F = F_cmd.
    Ideal,
    /// The LTI analysis model of a current loop: F / F_cmd = w_c / (s + w_c).
    FirstOrderLag { bandwidth_rad_s: f64 },
    /// The full linear drive: PI current loop, L-R coil, back-EMF (no saturation).
    Coil(DriveParameters),
}

impl DriveModel {
    fn states_per_actuator(&self) -> usize {
        match self {
            DriveModel::Ideal => 0,
            DriveModel::FirstOrderLag { .. } => 1,
            DriveModel::Coil(_) => 2,
        }
    }
}

/// The continuous part between ticks: x = [q (n), q' (n), drive states (m per actuator)].
struct Continuous<'a> {
    point: &'a DesignPoint,
    drive: &'a DriveModel,
    n_modes: usize,
}

impl Continuous<'_> {
    /// Actuator force j at state x under command f_cmd.
    fn force(&self, x: &[f64], f_cmd: &[f64], j: usize) -> f64 {
        let d = &x[2 * self.n_modes..];
        match self.drive {
            DriveModel::Ideal => f_cmd[j],
            DriveModel::FirstOrderLag { .. } => d[j],
            DriveModel::Coil(p) => p.force_constant_n_per_a * d[2 * j],
        }
    }

    fn derivative(&self, x: &[f64], f_cmd: &[f64], dx: &mut [f64]) {
        let n = self.n_modes;
        let b = &self.point.b;
        let forces: Vec<f64> = (0..f_cmd.len()).map(|j| self.force(x, f_cmd, j)).collect();
        for (i, mode) in self.point.modes.iter().enumerate() {
            let (w, zeta) = (mode.omega_rad_s, mode.zeta);
            let modal_force: f64 = b[i].iter().zip(&forces).map(|(b, f)| b * f).sum();
            dx[i] = x[n + i];
            dx[n + i] = -2.0 * zeta * w * x[n + i] - w * w * x[i] + modal_force;
        }
        let (d, dd) = (&x[2 * n..], &mut dx[2 * n..]);
        match self.drive {
            DriveModel::Ideal => {}
            DriveModel::FirstOrderLag { bandwidth_rad_s } => {
                for j in 0..f_cmd.len() {
                    dd[j] = bandwidth_rad_s * (f_cmd[j] - d[j]);
                }
            }
            DriveModel::Coil(p) => {
                let (kp, ki) = p.pi_gains();
                for j in 0..f_cmd.len() {
                    let (i, integral) = (d[2 * j], d[2 * j + 1]);
                    let velocity: f64 = (0..n).map(|m| b[m][j] * x[n + m]).sum();
                    let e = f_cmd[j] / p.force_constant_n_per_a - i;
                    let v = kp * e + integral;
                    dd[2 * j] = (v - p.resistance_ohm * i - p.force_constant_n_per_a * velocity)
                        / p.inductance_h;
                    dd[2 * j + 1] = ki * e;
                }
            }
        }
    }

    fn rk4(&self, x: &mut [f64], f_cmd: &[f64], dt: f64) {
        let len = x.len();
        let (mut k1, mut k2, mut k3, mut k4) = (
            vec![0.0; len],
            vec![0.0; len],
            vec![0.0; len],
            vec![0.0; len],
        );
        let mut tmp = vec![0.0; len];
        self.derivative(x, f_cmd, &mut k1);
        for i in 0..len {
            tmp[i] = x[i] + 0.5 * dt * k1[i];
        }
        self.derivative(&tmp, f_cmd, &mut k2);
        for i in 0..len {
            tmp[i] = x[i] + 0.5 * dt * k2[i];
        }
        self.derivative(&tmp, f_cmd, &mut k3);
        for i in 0..len {
            tmp[i] = x[i] + dt * k3[i];
        }
        self.derivative(&tmp, f_cmd, &mut k4);
        for i in 0..len {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
}

fn mat_vec(m: &[Vec<f64>], v: &[f64]) -> Vec<f64> {
    m.iter()
        .map(|row| row.iter().zip(v).map(|(a, b)| a * b).sum())
        .collect()
}

/// Decoupled channel coordinates T_y C q.
fn channel_coordinates(point: &DesignPoint, q: &[f64]) -> Vec<f64> {
    mat_vec(&point.t_y, &mat_vec(&point.c, q))
}

/// The closed-loop response to setpoint steps (channel name, value) at t = 0 from rest:
/// `position.<channel>` of every rigid channel at every controller tick up to `stop_time_s`.
pub fn monolithic_response(
    point: &DesignPoint,
    drive: &DriveModel,
    setpoints: &[(String, f64)],
    stop_time_s: f64,
    substeps: usize,
) -> Result<SimulationResult> {
    let ts = point.sample_time_s;
    let mut reference = vec![0.0; point.n_channels()];
    for (name, value) in setpoints {
        let Some(ch) = point.channels.iter().position(|c| &c.name == name) else {
            bail!("the design point has no channel {name:?}");
        };
        reference[ch] = value / point.channels[ch].to_physical;
    }
    let controllers: Vec<SisoSs> = point
        .channels
        .iter()
        .map(|c| controller::tustin(&controller::continuous(&c.controller), ts))
        .collect();
    let mut controller_x: Vec<Vec<f64>> =
        controllers.iter().map(|c| vec![0.0; c.order()]).collect();
    let n = point.n_modes();
    let continuous = Continuous {
        point,
        drive,
        n_modes: n,
    };
    let mut x = vec![0.0; 2 * n + drive.states_per_actuator() * point.n_actuators()];
    let rigid: Vec<usize> = (0..point.n_channels())
        .filter(|&i| is_rigid_channel(point, i))
        .collect();
    let record = |x: &[f64]| -> Vec<f64> {
        let y = channel_coordinates(point, &x[..n]);
        rigid
            .iter()
            .map(|&ch| y[ch] * point.channels[ch].to_physical)
            .collect()
    };
    let ticks = (stop_time_s / ts).round() as usize;
    let mut result = SimulationResult {
        names: rigid
            .iter()
            .map(|&ch| format!("position.{}", point.channels[ch].name))
            .collect(),
        time_s: vec![0.0],
        rows: vec![record(&x)],
    };
    let dt = ts / substeps as f64;
    for k in 0..ticks {
        let y = channel_coordinates(point, &x[..n]);
        let u: Vec<f64> = controllers
            .iter()
            .zip(controller_x.iter_mut())
            .enumerate()
            .map(|(ch, (ctrl, state))| {
                let e = reference[ch] - y[ch];
                let u = ctrl
                    .c
                    .iter()
                    .zip(state.iter())
                    .map(|(c, s)| c * s)
                    .sum::<f64>()
                    + ctrl.d * e;
                let next: Vec<f64> = (0..ctrl.order())
                    .map(|i| {
                        ctrl.a[i]
                            .iter()
                            .zip(state.iter())
                            .map(|(a, s)| a * s)
                            .sum::<f64>()
                            + ctrl.b[i] * e
                    })
                    .collect();
                *state = next;
                u
            })
            .collect();
        let f_cmd = mat_vec(&point.t_u, &u);
        for _ in 0..substeps {
            continuous.rk4(&mut x, &f_cmd, dt);
        }
        result.time_s.push((k + 1) as f64 * ts);
        result.rows.push(record(&x));
    }
    Ok(result)
}
