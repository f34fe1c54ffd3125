//! Validation of a design point: an independent continuous-time closed-loop reference, and the
//! stepping check of the design point's FMU against it.
//!
//! The reference closes every channel at once on the full modal plant (all modes, off-diagonal
//! coupling included) with the continuous controllers `controller::continuous`, builds one state
//! matrix and propagates it exactly with the matrix exponential. The FMU runs the same loop
//! digitally (Tustin controllers, zero-order-hold force commands, exact plant blocks), so the two
//! agree to within the sample-and-hold effect, which shrinks linearly with the sample time.

use crate::fmu_kind::{self, FmuKind};
use anyhow::{bail, Context, Result};
use fmi_host::Fmu;
use fmi_host::{setpoint_step, SimulationResult};
use fmu_stage::controller;
use fmu_stage::design_point::DesignPoint;
use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;

/// Band around the final value that defines the settling time (2 %, the usual servo definition).
pub const SETTLING_BAND: f64 = 0.02;

/// The continuous closed loop x' = A x + B r, with r the channel references (channel units).
///
/// State order: plant modal coordinates q (n_modes), their rates (n_modes), then every channel's
/// controller state in channel order.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    pub a: DMatrix<f64>,
    /// n_states x n_channels: the response to channel references.
    pub b: DMatrix<f64>,
    /// n_sensors x n_states: sensor readings C q.
    pub sensors: DMatrix<f64>,
    /// n_channels x n_states: decoupled channel positions in physical units, to_physical (T_y C q).
    pub positions: DMatrix<f64>,
    /// Channel coordinate -> physical unit, per channel (references are given in physical units).
    pub to_physical: Vec<f64>,
}

fn matrix(rows: &[Vec<f64>]) -> DMatrix<f64> {
    let n_cols = rows.first().map_or(0, Vec::len);
    DMatrix::from_fn(rows.len(), n_cols, |i, j| rows[i][j])
}

/// First-order Pade approximation of a delay of `delay_s`: (1 - s tau/2)/(1 + s tau/2), as
/// x' = -(2/tau) x + (2/tau) u, y = 2 x - u.
fn pade_delay(delay_s: f64) -> controller::SisoSs {
    let rate = 2.0 / delay_s;
    controller::SisoSs {
        a: vec![vec![-rate]],
        b: vec![rate],
        c: vec![2.0],
        d: -1.0,
    }
}

/// The series connection `second(first(e))` of two SISO systems.
fn series(first: &controller::SisoSs, second: &controller::SisoSs) -> controller::SisoSs {
    let (n1, n2) = (first.order(), second.order());
    let n = n1 + n2;
    let mut a = vec![vec![0.0; n]; n];
    for (row, first_row) in a.iter_mut().zip(&first.a) {
        row[..n1].copy_from_slice(first_row);
    }
    for ((row, second_row), b2) in a[n1..].iter_mut().zip(&second.a).zip(&second.b) {
        for (entry, c1) in row[..n1].iter_mut().zip(&first.c) {
            *entry = b2 * c1;
        }
        row[n1..].copy_from_slice(second_row);
    }
    let b = first
        .b
        .iter()
        .copied()
        .chain(second.b.iter().map(|b2| b2 * first.d))
        .collect();
    let c = first
        .c
        .iter()
        .map(|c1| second.d * c1)
        .chain(second.c.iter().copied())
        .collect();
    controller::SisoSs {
        a,
        b,
        c,
        d: second.d * first.d,
    }
}

impl ClosedLoop {
    /// Closes all channels of `point` on its full modal plant.
    pub fn new(point: &DesignPoint) -> Self {
        Self::with_loop_delay(point, 0.0)
    }

    /// As [`ClosedLoop::new`] with a delay of `delay_s` (first-order Pade) after every
    /// controller: the continuous model of a zero-order hold is a delay of half its period.
    pub fn with_loop_delay(point: &DesignPoint, delay_s: f64) -> Self {
        let nm = point.n_modes();
        let b_modal = matrix(&point.b);
        let c_sensor = matrix(&point.c);
        let t_u = matrix(&point.t_u);
        let t_y = matrix(&point.t_y);
        let ctrls: Vec<controller::SisoSs> = point
            .channels
            .iter()
            .map(|ch| {
                let continuous = controller::continuous(&ch.controller);
                if delay_s > 0.0 {
                    series(&continuous, &pade_delay(delay_s))
                } else {
                    continuous
                }
            })
            .collect();
        let nc_states: usize = ctrls.iter().map(controller::SisoSs::order).sum();
        let n = 2 * nm + nc_states;
        let n_ch = point.n_channels();

        // Controller bank: block-diagonal x_c' = A_c x_c + B_c e, u = C_c x_c + D_c e.
        let mut a_c = DMatrix::zeros(nc_states, nc_states);
        let mut b_c = DMatrix::zeros(nc_states, n_ch);
        let mut c_c = DMatrix::zeros(n_ch, nc_states);
        let mut d_c = DMatrix::zeros(n_ch, n_ch);
        let mut offset = 0;
        for (k, ss) in ctrls.iter().enumerate() {
            for i in 0..ss.order() {
                for j in 0..ss.order() {
                    a_c[(offset + i, offset + j)] = ss.a[i][j];
                }
                b_c[(offset + i, k)] = ss.b[i];
                c_c[(k, offset + i)] = ss.c[i];
            }
            d_c[(k, k)] = ss.d;
            offset += ss.order();
        }

        // Plant: x_p = [q; q'], q'' = -Omega^2 q - 2 Z Omega q' + B f, y = C q.
        let mut a_p = DMatrix::zeros(2 * nm, 2 * nm);
        for (i, m) in point.modes.iter().enumerate() {
            a_p[(i, nm + i)] = 1.0;
            a_p[(nm + i, i)] = -m.omega_rad_s * m.omega_rad_s;
            a_p[(nm + i, nm + i)] = -2.0 * m.zeta * m.omega_rad_s;
        }
        let mut b_p = DMatrix::zeros(2 * nm, point.n_actuators());
        b_p.view_mut((nm, 0), (nm, point.n_actuators()))
            .copy_from(&b_modal);
        let mut c_p = DMatrix::zeros(point.n_sensors(), 2 * nm);
        c_p.view_mut((0, 0), (point.n_sensors(), nm))
            .copy_from(&c_sensor);

        // e = r - T_y y, u = C_c x_c + D_c e, f = T_u u.
        let measured = &t_y * &c_p; // n_ch x 2nm: channel coordinates from the plant state
        let drive = &b_p * &t_u; // 2nm x n_ch: plant input per channel command
        let mut a = DMatrix::zeros(n, n);
        a.view_mut((0, 0), (2 * nm, 2 * nm))
            .copy_from(&(&a_p - &drive * &d_c * &measured));
        a.view_mut((0, 2 * nm), (2 * nm, nc_states))
            .copy_from(&(&drive * &c_c));
        a.view_mut((2 * nm, 0), (nc_states, 2 * nm))
            .copy_from(&(-&b_c * &measured));
        a.view_mut((2 * nm, 2 * nm), (nc_states, nc_states))
            .copy_from(&a_c);
        let mut b = DMatrix::zeros(n, n_ch);
        b.view_mut((0, 0), (2 * nm, n_ch))
            .copy_from(&(&drive * &d_c));
        b.view_mut((2 * nm, 0), (nc_states, n_ch)).copy_from(&b_c);

        let mut sensors = DMatrix::zeros(point.n_sensors(), n);
        sensors
            .view_mut((0, 0), (point.n_sensors(), 2 * nm))
            .copy_from(&c_p);
        let to_physical: Vec<f64> = point.channels.iter().map(|ch| ch.to_physical).collect();
        let mut positions = DMatrix::zeros(n_ch, n);
        positions.view_mut((0, 0), (n_ch, 2 * nm)).copy_from(
            &(DMatrix::from_diagonal(&DVector::from_vec(to_physical.clone())) * &measured),
        );
        ClosedLoop {
            a,
            b,
            sensors,
            positions,
            to_physical,
        }
    }

    pub fn n_states(&self) -> usize {
        self.a.nrows()
    }

    /// Closed-loop poles (eigenvalues of A), rad/s. Balanced first (`control::eigenvalues`): the
    /// controllers' companion forms make A badly scaled, and unbalanced round-off can move a
    /// lightly damped pole across the imaginary axis.
    pub fn poles(&self) -> Result<Vec<Complex<f64>>> {
        stage_codesign::control::eigenvalues(&self.a)
    }

    /// The largest real part of the closed-loop poles (negative = asymptotically stable).
    pub fn spectral_abscissa(&self) -> Result<f64> {
        Ok(self
            .poles()?
            .iter()
            .map(|p| p.re)
            .fold(f64::NEG_INFINITY, f64::max))
    }

    /// Response to a step of `amplitude` (physical units) in the reference of `channel`, applied
    /// at t = 0 from rest, sampled at t = 0, h, ..., n_steps h. Exact: the augmented matrix
    /// exp([[A, B r], [0, 0]] h) propagates the state with the constant reference.
    pub fn step_response(
        &self,
        channel: usize,
        amplitude: f64,
        h_s: f64,
        n_steps: usize,
    ) -> StepResponse {
        let n = self.n_states();
        let reference = amplitude / self.to_physical[channel];
        let mut augmented = DMatrix::zeros(n + 1, n + 1);
        augmented
            .view_mut((0, 0), (n, n))
            .copy_from(&(&self.a * h_s));
        augmented
            .view_mut((0, n), (n, 1))
            .copy_from(&(self.b.column(channel) * (reference * h_s)));
        let phi = augmented.exp();
        let transition = phi.view((0, 0), (n, n)).into_owned();
        let forced = phi.view((0, n), (n, 1)).into_owned();
        let mut x = DVector::zeros(n);
        let mut response = StepResponse {
            time_s: Vec::with_capacity(n_steps + 1),
            positions: Vec::with_capacity(n_steps + 1),
            sensors: Vec::with_capacity(n_steps + 1),
        };
        for k in 0..=n_steps {
            response.time_s.push(k as f64 * h_s);
            response
                .positions
                .push((&self.positions * &x).iter().copied().collect());
            response
                .sensors
                .push((&self.sensors * &x).iter().copied().collect());
            x = &transition * &x + &forced;
        }
        response
    }

    /// Steady-state channel positions (physical units) for a step of `amplitude` in `channel`:
    /// x = -A^-1 B r. `None` when A is singular (then there is no unique steady state).
    pub fn steady_positions(&self, channel: usize, amplitude: f64) -> Option<Vec<f64>> {
        let reference = amplitude / self.to_physical[channel];
        let rhs = -(self.b.column(channel) * reference);
        let x = self.a.clone().lu().solve(&rhs)?;
        Some((&self.positions * x).iter().copied().collect())
    }
}

/// A sampled step response: per time, every channel position (physical) and every sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResponse {
    pub time_s: Vec<f64>,
    pub positions: Vec<Vec<f64>>,
    pub sensors: Vec<Vec<f64>>,
}

/// Classical step-response figures of one signal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepMetrics {
    pub final_value: f64,
    /// (peak - final) / final, percent (0 when the response never exceeds the final value).
    pub overshoot_percent: f64,
    /// The last time the signal is outside the +-2 % band around the final value; `None` if it
    /// has not settled by the end of the record.
    pub settling_time_s: Option<f64>,
}

/// Overshoot and 2 % settling time of `y(t)` towards `final_value`.
pub fn step_metrics(time_s: &[f64], y: &[f64], final_value: f64) -> StepMetrics {
    let band = SETTLING_BAND * final_value.abs();
    let peak = y
        .iter()
        .map(|v| v * final_value.signum())
        .fold(f64::NEG_INFINITY, f64::max);
    let overshoot_percent = ((peak - final_value.abs()) / final_value.abs() * 100.0).max(0.0);
    let last_outside = y.iter().rposition(|v| (v - final_value).abs() > band);
    let settling_time_s = match last_outside {
        None => Some(0.0),
        Some(i) if i + 1 < y.len() => Some(time_s[i + 1]),
        Some(_) => None,
    };
    StepMetrics {
        final_value,
        overshoot_percent,
        settling_time_s,
    }
}

/// The settings of the stepping check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteppingSettings {
    /// Step of `setpoint.z`, metres.
    pub step_z_m: f64,
    /// Step of `setpoint.theta_x` / `setpoint.theta_y`, radians.
    pub step_theta_rad: f64,
    /// Simulated time per step test, seconds.
    pub duration_s: f64,
    /// Communication step of the FMU run (and sample spacing of the reference), seconds.
    pub communication_step_s: f64,
    /// Allowed max |y_fmu - y_ct| as a multiple of the sample-and-hold bound
    /// `sample_time * max|dy_ct/dt|` (the error of a one-sample time shift of the reference).
    pub hold_bound_factor: f64,
}

impl Default for SteppingSettings {
    fn default() -> Self {
        SteppingSettings {
            step_z_m: 1e-6,
            step_theta_rad: 1e-5,
            duration_s: 0.05,
            communication_step_s: 1e-4,
            hold_bound_factor: 1.0,
        }
    }
}

impl SteppingSettings {
    fn step_for(&self, channel_name: &str) -> f64 {
        if channel_name == "z" {
            self.step_z_m
        } else {
            self.step_theta_rad
        }
    }
}

/// The rigid channels a setpoint can step, in FMU variable order.
pub const RIGID_CHANNELS: [&str; 3] = ["z", "theta_x", "theta_y"];

/// The sample-and-hold bound on the deviation of the sampled loop from the continuous one:
/// `sample_time * max|dy/dt|` over the reference response (a one-sample time shift of y).
pub fn hold_bound(time_s: &[f64], y: &[f64], sample_time_s: f64) -> f64 {
    let max_rate = time_s
        .windows(2)
        .zip(y.windows(2))
        .map(|(t, v)| ((v[1] - v[0]) / (t[1] - t[0])).abs())
        .fold(0.0, f64::max);
    sample_time_s * max_rate
}

/// One rigid channel's step test: FMU against the continuous reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelStep {
    pub channel: String,
    pub amplitude: f64,
    /// max over time of |position_fmu - position_ct| (physical units).
    pub max_abs_error: f64,
    /// `max_abs_error / amplitude`.
    pub relative_error: f64,
    /// The allowed max |error|: hold_bound_factor * sample-and-hold bound.
    pub allowed_abs_error: f64,
    /// Largest |position| of the other rigid channels relative to the amplitude (cross-talk).
    pub cross_talk: f64,
    pub reference: StepMetrics,
    pub fmu: StepMetrics,
    pub passed: bool,
}

/// Result of stepping a design point's FMU against the continuous reference.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SteppingReport {
    pub closed_loop_stable: bool,
    /// Largest real part of the continuous closed-loop poles, 1/s.
    pub spectral_abscissa: f64,
    /// Smallest damping ratio among the closed-loop poles.
    pub min_damping_ratio: f64,
    /// The continuous closed-loop poles as [re, im], 1/s.
    pub poles: Vec<[f64; 2]>,
    pub sample_time_s: f64,
    pub channels: Vec<ChannelStep>,
}

impl SteppingReport {
    pub fn passed(&self) -> bool {
        self.closed_loop_stable && self.channels.iter().all(|c| c.passed)
    }
}

fn min_damping_ratio(poles: &[Complex<f64>]) -> f64 {
    poles
        .iter()
        .map(|p| {
            let magnitude = p.norm();
            if magnitude == 0.0 {
                0.0
            } else {
                -p.re / magnitude
            }
        })
        .fold(f64::INFINITY, f64::min)
}

/// Most controller ticks the stepping check runs over all its channel steps.
pub const MAX_STEPPING_TICKS: f64 = 5e7;

/// Steps each rigid channel of the FMU's setpoint and compares its positions with the continuous
/// closed loop of `point` (the design point the FMU carries).
pub fn stepping_check(
    fmu: &Fmu,
    point: &DesignPoint,
    settings: &SteppingSettings,
) -> Result<SteppingReport> {
    // Bounded before any work: the modes (the closed loop is a dense matrix of ~2 n_modes
    // states), and the controller ticks per communication step and in total.
    if point.n_modes() > fmu_stage::design_point::MAX_MODES {
        bail!(
            "stepping check: {} modes (limit MAX_MODES = {})",
            point.n_modes(),
            fmu_stage::design_point::MAX_MODES
        );
    }
    let ticks_per_step = settings.communication_step_s / point.sample_time_s;
    let ticks = settings.duration_s / point.sample_time_s * point.n_channels() as f64;
    if !(ticks_per_step <= fmu_stage::MAX_TICKS_PER_STEP as f64 && ticks <= MAX_STEPPING_TICKS) {
        bail!(
            "stepping check: sample time {} s against communication step {} s and {} s per \
             channel is {ticks_per_step:.3e} ticks per step and {ticks:.3e} in all (limits \
             MAX_TICKS_PER_STEP = {}, MAX_STEPPING_TICKS = {MAX_STEPPING_TICKS:e})",
            point.sample_time_s,
            settings.communication_step_s,
            settings.duration_s,
            fmu_stage::MAX_TICKS_PER_STEP
        );
    }
    let closed_loop = ClosedLoop::new(point);
    let poles = closed_loop.poles()?;
    let spectral_abscissa = poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
    let h = settings.communication_step_s;
    let n_steps = (settings.duration_s / h).round() as usize;
    if n_steps == 0 {
        bail!(
            "stepping check: duration {} s is shorter than one communication step {h} s",
            settings.duration_s
        );
    }
    let mut channels = Vec::new();
    for (k, ch) in point.channels.iter().enumerate() {
        if !RIGID_CHANNELS.contains(&ch.name.as_str()) {
            continue;
        }
        let amplitude = settings.step_for(&ch.name);
        let reference = closed_loop.step_response(k, amplitude, h, n_steps);
        let fmu_run = setpoint_step(fmu, &ch.name, amplitude, h, n_steps)
            .with_context(|| format!("stepping the FMU's setpoint.{}", ch.name))?;
        channels.push(compare_channel(
            point,
            &closed_loop,
            k,
            amplitude,
            &reference,
            &fmu_run,
            settings,
        )?);
    }
    Ok(SteppingReport {
        closed_loop_stable: spectral_abscissa < 0.0,
        spectral_abscissa,
        min_damping_ratio: min_damping_ratio(&poles),
        poles: poles.iter().map(|p| [p.re, p.im]).collect(),
        sample_time_s: point.sample_time_s,
        channels,
    })
}

fn compare_channel(
    point: &DesignPoint,
    closed_loop: &ClosedLoop,
    k: usize,
    amplitude: f64,
    reference: &StepResponse,
    fmu_run: &SimulationResult,
    settings: &SteppingSettings,
) -> Result<ChannelStep> {
    let name = &point.channels[k].name;
    let y_ref: Vec<f64> = reference.positions.iter().map(|p| p[k]).collect();
    let y_fmu = fmu_run.column(&format!("position.{name}"))?;
    if y_fmu.len() != y_ref.len() {
        bail!(
            "the FMU run has {} samples, the reference {}",
            y_fmu.len(),
            y_ref.len()
        );
    }
    let max_abs_error = y_ref
        .iter()
        .zip(&y_fmu)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    let mut cross_talk: f64 = 0.0;
    for other in RIGID_CHANNELS.iter().filter(|&&c| c != name.as_str()) {
        if let Ok(column) = fmu_run.column(&format!("position.{other}")) {
            cross_talk = column.iter().fold(cross_talk, |m, v| m.max(v.abs()));
        }
    }
    let final_value = closed_loop
        .steady_positions(k, amplitude)
        .map_or(amplitude, |p| p[k]);
    let allowed_abs_error =
        settings.hold_bound_factor * hold_bound(&reference.time_s, &y_ref, point.sample_time_s);
    Ok(ChannelStep {
        channel: name.clone(),
        amplitude,
        max_abs_error,
        relative_error: max_abs_error / amplitude.abs(),
        allowed_abs_error,
        cross_talk: cross_talk / amplitude.abs(),
        reference: step_metrics(&reference.time_s, &y_ref, final_value),
        fmu: step_metrics(&reference.time_s, &y_fmu, final_value),
        passed: max_abs_error.is_finite() && max_abs_error <= allowed_abs_error,
    })
}

/// One named check of `validate-fmu`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Check {
    pub name: &'static str,
    pub passed: bool,
    pub detail: String,
}

/// Everything `validate-fmu` found out about one FMU.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FmuReport {
    pub fmu: String,
    /// Which check groups apply (see `fmu_kind`).
    pub kind: FmuKind,
    pub checks: Vec<Check>,
    pub stepping: Option<SteppingReport>,
}

impl FmuReport {
    pub fn passed(&self) -> bool {
        self.checks.iter().all(|c| c.passed)
    }

    /// A readable report, one line per check, then the step table.
    pub fn to_text(&self) -> String {
        let mut text = format!("FMU {} ({})\n", self.fmu, self.kind.label());
        for check in &self.checks {
            let mark = if check.passed { "ok  " } else { "FAIL" };
            text.push_str(&format!("  [{mark}] {:<18} {}\n", check.name, check.detail));
        }
        if let Some(stepping) = &self.stepping {
            text.push_str(&format!(
                "  closed loop: {} (max Re(pole) = {:.4e} 1/s, min damping ratio {:.3}), controller sample time {} s\n",
                if stepping.closed_loop_stable { "stable" } else { "UNSTABLE" },
                stepping.spectral_abscissa,
                stepping.min_damping_ratio,
                stepping.sample_time_s
            ));
            text.push_str("  channel   step       max|err|    allowed     rel.err   overshoot%  settling[ms]  cross-talk\n");
            for c in &stepping.channels {
                let settling = c
                    .fmu
                    .settling_time_s
                    .map_or("not settled".into(), |t| format!("{:.2}", t * 1e3));
                text.push_str(&format!(
                    "  {:<9} {:<10.3e} {:<11.3e} {:<11.3e} {:<9.2e} {:<11.1} {:<13} {:.1e}\n",
                    c.channel,
                    c.amplitude,
                    c.max_abs_error,
                    c.allowed_abs_error,
                    c.relative_error,
                    c.fmu.overshoot_percent,
                    settling,
                    c.cross_talk
                ));
            }
        }
        text.push_str(if self.passed() {
            "result: PASSED\n"
        } else {
            "result: FAILED\n"
        });
        text
    }
}

/// Entries every FMU exported by this tool has (besides its binary).
const REQUIRED_ENTRIES: [&str; 3] = [
    fmi_host::MODEL_DESCRIPTION,
    fmi_host::DESIGN_ENTRY,
    "documentation/index.html",
];

/// The variables the stepping check drives and reads.
const STEPPING_VARIABLES: [&str; 6] = [
    "setpoint.z",
    "setpoint.theta_x",
    "setpoint.theta_y",
    "position.z",
    "position.theta_x",
    "position.theta_y",
];

fn check(name: &'static str, result: Result<String>) -> Check {
    match result {
        Ok(detail) => Check {
            name,
            passed: true,
            detail,
        },
        Err(e) => Check {
            name,
            passed: false,
            detail: format!("{e:#}").trim_end().to_string(),
        },
    }
}

/// Checks the FMU at `path`: archive structure, model description (parse + FMI 2.0 semantic
/// rules, errors and warnings), binary (loads, all 34 functions); then, for a stage FMU
/// ([`FmuKind`]), design point, GUID and the stepping check, for any other FMU a short run.
/// Later checks that need an earlier one's result are skipped when it failed (conformance
/// warnings fail the report without stopping the checks).
pub fn validate_fmu(path: &std::path::Path, settings: &SteppingSettings) -> FmuReport {
    use fmi_host::{binary_entry, Archive};
    let mut report = FmuReport {
        fmu: path.display().to_string(),
        kind: FmuKind::Other,
        checks: Vec::new(),
        stepping: None,
    };
    let mut archive = match Archive::open(path) {
        Ok(a) => a,
        Err(e) => {
            report.checks.push(check("archive", Err(e.into())));
            return report;
        }
    };
    let description = fmi_host::read_model_description(&mut archive);
    let identifier = description
        .as_ref()
        .ok()
        .and_then(|d| d.co_simulation.as_ref())
        .map(|cs| cs.model_identifier.clone());
    report.kind = FmuKind::of(&archive, description.as_ref().ok());
    report.checks.push(check("archive", {
        let mut required: Vec<String> = match report.kind {
            FmuKind::Stage => REQUIRED_ENTRIES.iter().map(|s| s.to_string()).collect(),
            FmuKind::Other => vec![fmi_host::MODEL_DESCRIPTION.to_string()],
        };
        if let Some(id) = &identifier {
            required.push(binary_entry(id));
        }
        let missing: Vec<&String> = required.iter().filter(|e| !archive.contains(e)).collect();
        if missing.is_empty() {
            Ok(format!(
                "{} entries, required ones present",
                archive.entry_names().len()
            ))
        } else {
            Err(anyhow::anyhow!(
                "missing {}",
                missing
                    .iter()
                    .map(|s| s.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ))
        }
    }));
    // The check takes the error itself (its source chain kept); the parsed description stays for
    // the GUID check below.
    let mut only_warnings = false;
    let (description, description_check) = match description {
        Err(e) => (None, Err(e.into())),
        Ok(d) => {
            only_warnings = d.validate_for_run(false).is_ok();
            let checked = match (d.validate(), &identifier) {
                (Err(e), _) => Err(e.into()),
                (Ok(()), None) => Err(anyhow::anyhow!(
                    "no CoSimulation element (FMI 2.0 CS required)"
                )),
                (Ok(()), Some(id)) => Ok(format!(
                    "FMI {}, modelIdentifier {id}, {} variables, no problems",
                    d.fmi_version,
                    d.variables().len()
                )),
            };
            (Some(d), checked)
        }
    };
    report
        .checks
        .push(check("modelDescription", description_check));
    let point = match report.kind {
        FmuKind::Stage => design_point_checks(&mut archive, description.as_ref(), &mut report),
        FmuKind::Other => None,
    };
    // Conformance warnings fail the report but do not stop the checks after them: the binary
    // loads and runs as in `simulate` and `cosim`.
    let tolerated = |c: &Check| c.passed || (c.name == "modelDescription" && only_warnings);
    let blocking = !report.checks.iter().all(tolerated);
    if blocking {
        return report;
    }
    let fmu = match Fmu::open(path) {
        Ok(fmu) => fmu,
        Err(e) => {
            report.checks.push(check("binary", Err(e.into())));
            return report;
        }
    };
    report.checks.push(check(
        "binary",
        Ok(format!(
            "{} loads, all {} FMI 2.0 CS functions present, fmi2GetVersion = {}",
            binary_entry(fmu.model_identifier()),
            fmi_host::FMI2_CS_FUNCTIONS.len(),
            fmu.binary().version()
        )),
    ));
    match point {
        Some(point) => stage_checks(&fmu, &point, settings, &mut report),
        None => report.checks.push(check("run", fmu_kind::run_check(&fmu))),
    }
    report
}

/// The design point in resources/design.json and the GUID derived from it (stage FMUs).
fn design_point_checks(
    archive: &mut fmi_host::Archive,
    description: Option<&model_description::ModelDescription>,
    report: &mut FmuReport,
) -> Option<DesignPoint> {
    use fmi_host::DESIGN_ENTRY;
    let point = archive
        .read_text(DESIGN_ENTRY)
        .map_err(anyhow::Error::from)
        .and_then(|t| DesignPoint::from_json(&t).map_err(anyhow::Error::from));
    let (point, point_check) = match point {
        Err(e) => (None, Err(e)),
        Ok(p) => {
            let detail = format!(
                "{:?}: {} modes, {} channels",
                p.name,
                p.n_modes(),
                p.n_channels()
            );
            (Some(p), Ok(detail))
        }
    };
    report.checks.push(check("design point", point_check));
    if let (Some(d), Some(p)) = (description, &point) {
        let expected = fmu_stage::variables::guid(p);
        report.checks.push(check(
            "GUID",
            if d.guid == expected {
                Ok(format!("{} matches resources/design.json", d.guid))
            } else {
                Err(anyhow::anyhow!(
                    "modelDescription has {} but resources/design.json gives {expected}",
                    d.guid
                ))
            },
        ));
    }
    point
}

/// The variables and the closed-loop stepping check against the design point (stage FMUs).
fn stage_checks(
    fmu: &Fmu,
    point: &DesignPoint,
    settings: &SteppingSettings,
    report: &mut FmuReport,
) {
    let missing: Vec<&str> = STEPPING_VARIABLES
        .iter()
        .copied()
        .filter(|n| fmu.variable(n).is_err())
        .collect();
    if !missing.is_empty() {
        report.checks.push(check(
            "variables",
            Err(anyhow::anyhow!("missing {}", missing.join(", "))),
        ));
        return;
    }
    match stepping_check(fmu, point, settings) {
        Ok(stepping) => {
            report.checks.push(check(
                "closed loop",
                if stepping.closed_loop_stable {
                    Ok(format!(
                        "stable, max Re(pole) = {:.4e} 1/s",
                        stepping.spectral_abscissa
                    ))
                } else {
                    Err(anyhow::anyhow!(
                        "unstable: max Re(pole) = {:.4e} 1/s",
                        stepping.spectral_abscissa
                    ))
                },
            ));
            let failed: Vec<&str> = stepping
                .channels
                .iter()
                .filter(|c| !c.passed)
                .map(|c| c.channel.as_str())
                .collect();
            report.checks.push(check("stepping", if failed.is_empty() {
                Ok(format!("{} setpoint steps agree with the continuous reference within the sample-and-hold bound", stepping.channels.len()))
            } else {
                Err(anyhow::anyhow!("channels {} deviate from the continuous reference beyond the sample-and-hold bound", failed.join(", ")))
            }));
            report.stepping = Some(stepping);
        }
        Err(e) => report.checks.push(check("stepping", Err(e))),
    }
}

/// `optimizer validate-fmu`: prints the report (text or JSON); an error when a check failed.
pub fn run_cli(path: &std::path::Path, json: bool) -> Result<()> {
    let report = validate_fmu(path, &SteppingSettings::default());
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).context("serializing the report")?
        );
    } else {
        print!("{}", report.to_text());
    }
    if report.passed() {
        Ok(())
    } else {
        bail!("{} failed validation", path.display())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture() -> DesignPoint {
        DesignPoint::from_json(include_str!("../../tests/fixtures/design-point.json")).unwrap()
    }

    /// position_k(jw) / reference_k(jw) of the assembled closed loop, via (jw I - A) x = B e_k.
    fn closed_loop_response(cl: &ClosedLoop, channel: usize, out: usize, w: f64) -> Complex<f64> {
        let n = cl.n_states();
        let m = DMatrix::from_fn(n, n, |i, j| {
            let diagonal = if i == j {
                Complex::new(0.0, w)
            } else {
                Complex::new(0.0, 0.0)
            };
            diagonal - Complex::new(cl.a[(i, j)], 0.0)
        });
        let rhs = DVector::from_fn(n, |i, _| Complex::new(cl.b[(i, channel)], 0.0));
        let x = m.lu().solve(&rhs).unwrap();
        let y: Complex<f64> = (0..n).map(|i| x[i] * cl.positions[(out, i)]).sum();
        // positions are physical (to_physical * channel coordinate); the reference is in
        // channel units.
        y / cl.to_physical[out]
    }

    #[test]
    fn assembled_loop_equals_the_decoupled_complementary_sensitivity() {
        // Independent reference: with exact decoupling (T_y C = I, B T_u = I) each channel is
        // T_k = G_k C_k / (1 + G_k C_k) with G_k = 1/(s^2 + 2 zeta w s + w^2) and C_k from the
        // controller formula (controller::response), and the channels do not couple.
        // With a loop delay tau, C_k is followed by the Pade factor (1 - s tau/2)/(1 + s tau/2).
        let point = fixture();
        for delay_s in [0.0, 2.5e-5] {
            let cl = ClosedLoop::with_loop_delay(&point, delay_s);
            for (k, ch) in point.channels.iter().enumerate() {
                let mode = &point.modes[ch.mode];
                for w in [3.0, 60.0, 628.3, 2000.0, 2e4] {
                    let (c_re, c_im) = controller::response(&ch.controller, (0.0, w));
                    let pade = Complex::new(1.0, -w * delay_s / 2.0)
                        / Complex::new(1.0, w * delay_s / 2.0);
                    let c = Complex::new(c_re, c_im) * pade;
                    let g = Complex::new(1.0, 0.0)
                        / Complex::new(
                            mode.omega_rad_s * mode.omega_rad_s - w * w,
                            2.0 * mode.zeta * mode.omega_rad_s * w,
                        );
                    let t = g * c / (Complex::new(1.0, 0.0) + g * c);
                    let assembled = closed_loop_response(&cl, k, k, w);
                    assert!(
                        (assembled - t).norm() < 1e-9 * t.norm().max(1e-3),
                        "channel {k}, w {w}: {assembled} vs {t}"
                    );
                    for other in (0..point.n_channels()).filter(|&j| j != k) {
                        assert!(
                            closed_loop_response(&cl, k, other, w).norm() < 1e-9,
                            "coupling {k}->{other}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn fixture_loop_is_stable_and_tracks_steps_without_offset() {
        let point = fixture();
        let cl = ClosedLoop::new(&point);
        // 4 modes x 2 + 4 controllers x 3 states.
        assert_eq!(cl.n_states(), 20);
        let abscissa = cl.spectral_abscissa().unwrap();
        assert!(abscissa < 0.0, "max Re(pole) = {abscissa}");
        // Integral action (wi > 0): unit DC gain, so the steady state equals the step.
        let steady = cl.steady_positions(0, 1e-6).unwrap();
        assert!((steady[0] - 1e-6).abs() < 1e-15);
        let response = cl.step_response(0, 1e-6, 1e-4, 2000);
        let last = response.positions.last().unwrap()[0];
        assert!((last - 1e-6).abs() < 1e-9, "{last}");
    }

    #[test]
    fn matrix_exponential_propagation_is_exact_at_any_spacing() {
        // An exact propagator gives the same samples at common times for any spacing; a
        // numerical integrator would differ by its truncation error.
        let cl = ClosedLoop::new(&fixture());
        let coarse = cl.step_response(1, 1e-5, 2e-4, 50);
        let fine = cl.step_response(1, 1e-5, 1e-5, 1000);
        for (k, p) in coarse.positions.iter().enumerate() {
            let q = &fine.positions[20 * k];
            assert!(
                (p[1] - q[1]).abs() < 1e-12 * 1e-5,
                "t = {}",
                coarse.time_s[k]
            );
        }
    }

    #[test]
    fn step_metrics_match_the_second_order_closed_form() {
        // y = 1 - e^{-z w t} (cos(w_d t) + z/sqrt(1-z^2) sin(w_d t)): overshoot
        // exp(-pi z / sqrt(1 - z^2)) = 16.30 % for z = 0.5 (Ogata, Modern Control Engineering).
        let (z, w) = (0.5_f64, 100.0_f64);
        let wd = w * (1.0 - z * z).sqrt();
        let t: Vec<f64> = (0..20000).map(|k| k as f64 * 1e-5).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| {
                1.0 - (-z * w * t).exp()
                    * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin())
            })
            .collect();
        let m = step_metrics(&t, &y, 1.0);
        assert!(
            (m.overshoot_percent - 16.303).abs() < 0.01,
            "{}",
            m.overshoot_percent
        );
        // 2 % settling: the envelope e^{-z w t}/sqrt(1-z^2) falls below 0.02 at t = 0.0811 s;
        // the oscillation leaves the band for the last time somewhat before that.
        let ts = m.settling_time_s.unwrap();
        assert!(ts > 0.05 && ts <= 0.0812, "{ts}");
    }
}
