//! The stepping check: the FMU's setpoint steps against the continuous reference, long enough
//! for the slowest closed-loop mode of the discrete loop to decay.

use super::discrete::{discrete_loop_check, DiscreteLoopReport};
use super::reference::{step_metrics, ClosedLoop, StepMetrics, StepResponse};
use anyhow::{bail, Context, Result};
use design_point::DesignPoint;
use fmi_host::{setpoint_step, Fmu, SimulationResult};
use nalgebra::Complex;
use serde::Serialize;

/// The settings of the stepping check.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteppingSettings {
    /// Step of `setpoint.z`, metres.
    pub step_z_m: f64,
    /// Step of `setpoint.theta_x` / `setpoint.theta_y`, radians.
    pub step_theta_rad: f64,
    /// Shortest simulated time per step test, seconds; the test runs longer when the slowest
    /// closed-loop mode needs it to decay to 1 % (up to `max_duration_s`).
    pub duration_s: f64,
    /// Longest simulated time per step test, seconds.
    pub max_duration_s: f64,
    /// Bound on the discrete loop's peak sigma_max(S) (`[control] mimo_max_sensitivity`).
    pub mimo_max_sensitivity: f64,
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
            max_duration_s: 1.0,
            mimo_max_sensitivity: stage_codesign::control::DEFAULT_MIMO_MAX_SENSITIVITY,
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
    /// The discrete closed loop the FMU implements (the loop check).
    pub discrete: DiscreteLoopReport,
    /// Simulated time per step test (long enough for the slowest discrete closed-loop mode to
    /// decay to 1 %, within the settings' bounds).
    pub duration_s: f64,
    /// The continuous reference loop is stable.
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
        self.discrete.passed() && self.closed_loop_stable && self.channels.iter().all(|c| c.passed)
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
    if point.n_modes() > design_point::MAX_MODES {
        bail!(
            "stepping check: {} modes (limit MAX_MODES = {})",
            point.n_modes(),
            design_point::MAX_MODES
        );
    }
    let discrete = discrete_loop_check(point, settings.mimo_max_sensitivity)?;
    let duration_s = stepping_duration(&discrete, settings);
    let ticks_per_step = settings.communication_step_s / point.sample_time_s;
    let ticks = duration_s / point.sample_time_s * point.n_channels() as f64;
    if !(ticks_per_step <= fmu_stage::MAX_TICKS_PER_STEP as f64 && ticks <= MAX_STEPPING_TICKS) {
        bail!(
            "stepping check: sample time {} s against communication step {} s and {duration_s} s \
             per channel is {ticks_per_step:.3e} ticks per step and {ticks:.3e} in all (limits \
             MAX_TICKS_PER_STEP = {}, MAX_STEPPING_TICKS = {MAX_STEPPING_TICKS:e})",
            point.sample_time_s,
            settings.communication_step_s,
            fmu_stage::MAX_TICKS_PER_STEP
        );
    }
    let closed_loop = ClosedLoop::new(point);
    let poles = closed_loop.poles()?;
    let spectral_abscissa = poles.iter().map(|p| p.re).fold(f64::NEG_INFINITY, f64::max);
    let h = settings.communication_step_s;
    let n_steps = (duration_s / h).round() as usize;
    if n_steps == 0 {
        bail!(
            "stepping check: duration {duration_s} s is shorter than one communication step {h} s"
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
        discrete,
        duration_s,
        closed_loop_stable: spectral_abscissa < 0.0,
        spectral_abscissa,
        min_damping_ratio: min_damping_ratio(&poles),
        poles: poles.iter().map(|p| [p.re, p.im]).collect(),
        sample_time_s: point.sample_time_s,
        channels,
    })
}

/// The stepping duration: the time the slowest discrete closed-loop mode needs to decay to 1 %
/// (ln 100 / its decay rate), at least `duration_s` and at most `max_duration_s` (an unstable or
/// undamped loop, which the loop check fails anyway, is stepped for `duration_s`).
fn stepping_duration(discrete: &DiscreteLoopReport, settings: &SteppingSettings) -> f64 {
    let rate = discrete.slowest_decay_rate_per_s;
    if rate.is_nan() || rate <= 0.0 {
        return settings.duration_s;
    }
    (100f64.ln() / rate).clamp(
        settings.duration_s,
        settings.max_duration_s.max(settings.duration_s),
    )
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
