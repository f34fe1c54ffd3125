//! The design point: everything needed to simulate one stage design in closed loop.
//!
//! This is the contract between the optimizer (which writes it) and the FMU (which reads it from
//! `resources/design.json`). Modal coordinates are mass-normalized (Phi^T M Phi = I), so a modal
//! force is `b^T f` and a sensor reading is `c q`.
//!
//! Shapes (row-major `Vec<Vec<f64>>`, outer index = row):
//! - `b`: n_modes x n_actuators (modal force per newton of actuator force),
//! - `c`: n_sensors x n_modes (vertical displacement at the sensor per unit modal coordinate),
//! - `t_u`: n_actuators x n_channels (channel command -> actuator forces),
//! - `t_y`: n_channels x n_sensors (sensor readings -> channel coordinates).
//!
//! What the point means as a sampled-data loop is here too, so the co-design's analysis and the
//! FMU simulate the same plant and the same controllers:
//! - [`plant`]: exact ZOH discretization of the modal blocks,
//! - [`controller`]: the channel controllers' realization, frequency response and Tustin
//!   discretization.
//!
//! ```
//! use design_point::plant::discretize_mode;
//! // A rigid mode (omega = 0) is the double integrator: from rest, a unit modal force held over
//! // dt moves it dt^2/2 and leaves it at speed dt.
//! let dt_s = 1e-3;
//! let [q, q_dot] = discretize_mode(0.0, 0.0, dt_s).apply([0.0, 0.0], 1.0);
//! assert!((q - 0.5 * dt_s * dt_s).abs() < 1e-18 && (q_dot - dt_s).abs() < 1e-15);
//! ```

use serde::{Deserialize, Serialize};

pub mod controller;
pub mod plant;

/// The value of [`DesignPoint::schema`] this version reads and writes.
pub const SCHEMA: &str = "stage-design-point/1";

/// Most modes a design point may retain: the validation's continuous closed loop is a dense
/// matrix of about 2 n_modes states (eigenvalues and matrix exponentials), so 10^6 modes asked
/// for 32 TB and 2,000 took minutes; the co-design retains tens.
pub const MAX_MODES: usize = 500;
/// Most actuators, and most sensors, of a design point.
pub const MAX_POINTS: usize = 256;
/// Shortest controller sample time (10 MHz): every fmi2DoStep runs h / sample_time_s ticks.
pub const MIN_SAMPLE_TIME_S: f64 = 1e-7;
/// Longest controller sample time.
pub const MAX_SAMPLE_TIME_S: f64 = 1.0;
/// Highest modal natural frequency, rad/s (2 pi x 10 MHz).
pub const MAX_OMEGA_RAD_S: f64 = 2.0 * std::f64::consts::PI * 1e7;
/// Largest modal damping ratio (structural modes have a few percent; 10 is heavily overdamped).
pub const MAX_ZETA: f64 = 10.0;
/// The channels of the rigid-body modes, by name (the FMU's `setpoint.<name>` / `position.<name>`).
pub const RIGID_CHANNEL_NAMES: [&str; 3] = ["z", "theta_x", "theta_y"];

/// One stage design in closed loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DesignPoint {
    pub schema: String,
    pub name: String,
    /// Retained modes, rigid modes first (omega 0), then flexible modes ascending.
    pub modes: Vec<Mode>,
    pub actuators: Vec<Point>,
    pub sensors: Vec<Point>,
    pub b: Vec<Vec<f64>>,
    pub c: Vec<Vec<f64>>,
    pub t_u: Vec<Vec<f64>>,
    pub t_y: Vec<Vec<f64>>,
    pub channels: Vec<Channel>,
    /// Controller sample time (the FMU's internal controller grid), seconds.
    pub sample_time_s: f64,
    pub provenance: Provenance,
}

/// One retained mode of the reduced modal model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Mode {
    /// e.g. "z", "theta_x", "theta_y", "flex1", ...
    pub label: String,
    /// Undamped natural frequency; 0 for rigid-body modes.
    pub omega_rad_s: f64,
    /// Modal damping ratio (0 for rigid-body modes).
    pub zeta: f64,
    /// Whether a feedback channel controls this mode.
    pub controlled: bool,
}

/// A point on the top surface of the stage (z = 0), metres, origin at the plate centre.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Point {
    pub x_m: f64,
    pub y_m: f64,
}

/// One decoupled SISO feedback channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Channel {
    /// "z", "theta_x", "theta_y", "q1", ...
    pub name: String,
    /// Index into [`DesignPoint::modes`] of the mode this channel controls.
    pub mode: usize,
    /// Channel (modal) coordinate -> physical unit (m or rad); e.g. 1/sqrt(mass) for z.
    pub to_physical: f64,
    pub controller: Controller,
}

/// C(s) = kp (s + wi)/s * (s/wd + 1) * wlp^2 / (s^2 + 2 zlp wlp s + wlp^2)  (docs/design-notes.md section 7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    pub kp: f64,
    pub wi_rad_s: f64,
    pub wd_rad_s: f64,
    pub wlp_rad_s: f64,
    pub zlp: f64,
}

/// Where the design point came from. Unknown keys are refused, as in every other object.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Provenance {
    /// The spec the design was made from (path or name).
    pub spec: String,
    /// theta_p = [t_b, w_e, s, w_i, h_r] in mm (empty for hand-made points).
    pub theta_mm: Vec<f64>,
    pub mass_kg: f64,
    pub flexible_hz: Vec<f64>,
    pub tool_version: String,
}

/// A design point that cannot be read or fails validation.
#[derive(Debug, thiserror::Error)]
pub enum DesignPointError {
    /// Not JSON of the design point's shape: serde_json's error itself (line, column,
    /// category), shown in the message (so it is not also a `source`, which would repeat it).
    #[error("invalid design point: malformed JSON: {0}")]
    Json(serde_json::Error),
    /// A field fails validation; the message names it.
    #[error("invalid design point: {0}")]
    Invalid(String),
}

fn invalid<T>(message: String) -> Result<T, DesignPointError> {
    Err(DesignPointError::Invalid(message))
}

impl DesignPoint {
    /// Parses and validates a design point from JSON text.
    pub fn from_json(text: &str) -> Result<Self, DesignPointError> {
        let point: DesignPoint = serde_json::from_str(text).map_err(DesignPointError::Json)?;
        point.validate()?;
        Ok(point)
    }

    /// Pretty JSON text of this design point.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a design point always serializes")
    }

    pub fn n_modes(&self) -> usize {
        self.modes.len()
    }

    pub fn n_actuators(&self) -> usize {
        self.actuators.len()
    }

    pub fn n_sensors(&self) -> usize {
        self.sensors.len()
    }

    pub fn n_channels(&self) -> usize {
        self.channels.len()
    }

    /// Checks shapes, finiteness and realizability; the error names the field.
    pub fn validate(&self) -> Result<(), DesignPointError> {
        if self.schema != SCHEMA {
            return invalid(format!("schema is {:?}, expected {SCHEMA:?}", self.schema));
        }
        self.validate_modes()?;
        for (field, points) in [("actuators", &self.actuators), ("sensors", &self.sensors)] {
            if points.is_empty() {
                return invalid(format!("{field} is empty"));
            }
            if points.len() > MAX_POINTS {
                return invalid(format!(
                    "{field} has {} entries (limit MAX_POINTS = {MAX_POINTS})",
                    points.len()
                ));
            }
            for (i, p) in points.iter().enumerate() {
                check_finite(&format!("{field}[{i}].x_m"), p.x_m)?;
                check_finite(&format!("{field}[{i}].y_m"), p.y_m)?;
            }
        }
        let (nm, na, ns, nc) = (
            self.n_modes(),
            self.n_actuators(),
            self.n_sensors(),
            self.n_channels(),
        );
        check_matrix("b", &self.b, nm, na)?;
        check_matrix("c", &self.c, ns, nm)?;
        check_matrix("t_u", &self.t_u, na, nc)?;
        check_matrix("t_y", &self.t_y, nc, ns)?;
        self.validate_channels()?;
        if !(self.sample_time_s.is_finite() && self.sample_time_s > 0.0) {
            return invalid(format!(
                "sample_time_s must be a positive finite number, got {}",
                self.sample_time_s
            ));
        }
        if !(MIN_SAMPLE_TIME_S..=MAX_SAMPLE_TIME_S).contains(&self.sample_time_s) {
            return invalid(format!(
                "sample_time_s = {} s is outside [{MIN_SAMPLE_TIME_S}, {MAX_SAMPLE_TIME_S}] s \
                 (MIN_SAMPLE_TIME_S, MAX_SAMPLE_TIME_S)",
                self.sample_time_s
            ));
        }
        Ok(())
    }

    fn validate_modes(&self) -> Result<(), DesignPointError> {
        if self.modes.is_empty() {
            return invalid("modes is empty".into());
        }
        if self.modes.len() > MAX_MODES {
            return invalid(format!(
                "modes has {} entries (limit MAX_MODES = {MAX_MODES})",
                self.modes.len()
            ));
        }
        let mut seen_flexible = false;
        for (i, m) in self.modes.iter().enumerate() {
            check_finite(&format!("modes[{i}].omega_rad_s"), m.omega_rad_s)?;
            check_finite(&format!("modes[{i}].zeta"), m.zeta)?;
            if m.omega_rad_s < 0.0 {
                return invalid(format!("modes[{i}].omega_rad_s is negative"));
            }
            if m.zeta < 0.0 {
                return invalid(format!("modes[{i}].zeta is negative"));
            }
            if m.zeta > MAX_ZETA {
                return invalid(format!(
                    "modes[{i}].zeta = {} exceeds MAX_ZETA = {MAX_ZETA}",
                    m.zeta
                ));
            }
            if m.omega_rad_s > MAX_OMEGA_RAD_S {
                return invalid(format!(
                    "modes[{i}].omega_rad_s = {} exceeds MAX_OMEGA_RAD_S = {MAX_OMEGA_RAD_S:.4e}",
                    m.omega_rad_s
                ));
            }
            if m.omega_rad_s == 0.0 && seen_flexible {
                return invalid(format!(
                    "modes[{i}] is a rigid mode (omega 0) after a flexible one; rigid modes come first"
                ));
            }
            seen_flexible |= m.omega_rad_s > 0.0;
        }
        Ok(())
    }

    fn validate_channels(&self) -> Result<(), DesignPointError> {
        if self.channels.is_empty() {
            return invalid("channels is empty".into());
        }
        for (k, ch) in self.channels.iter().enumerate() {
            let field = format!("channels[{k}]");
            // The FMU names its variables after the channels (setpoint.z, position.theta_x, ...).
            if ch.name.is_empty() || self.channels[..k].iter().any(|other| other.name == ch.name) {
                return invalid(format!("{field}.name {:?} is empty or not unique", ch.name));
            }
            if ch.mode >= self.modes.len() {
                return invalid(format!(
                    "{field}.mode = {} is out of range (there are {} modes)",
                    ch.mode,
                    self.modes.len()
                ));
            }
            if !self.modes[ch.mode].controlled {
                return invalid(format!(
                    "{field}.mode = {} refers to mode {:?}, which is not marked controlled",
                    ch.mode, self.modes[ch.mode].label
                ));
            }
            if let Some(other) = self.channels[..k].iter().position(|o| o.mode == ch.mode) {
                return invalid(format!(
                    "{field} and channels[{other}] both control mode {} ({:?}); one channel per mode",
                    ch.mode, self.modes[ch.mode].label
                ));
            }
            let rigid_mode = self.modes[ch.mode].omega_rad_s == 0.0;
            let rigid_name = RIGID_CHANNEL_NAMES.contains(&ch.name.as_str());
            if rigid_mode && !rigid_name {
                return invalid(format!(
                    "{field}.name {:?} controls the rigid mode {:?}; a rigid channel is named one of {}",
                    ch.name,
                    self.modes[ch.mode].label,
                    RIGID_CHANNEL_NAMES.join(", ")
                ));
            }
            if rigid_name && !rigid_mode {
                return invalid(format!(
                    "{field}.name {:?} is a rigid-channel name but mode {} ({:?}) is flexible",
                    ch.name, ch.mode, self.modes[ch.mode].label
                ));
            }
            if !(ch.to_physical.is_finite() && ch.to_physical != 0.0) {
                return invalid(format!("{field}.to_physical must be finite and non-zero"));
            }
            let c = &ch.controller;
            let positive = [
                ("kp", c.kp),
                ("wd_rad_s", c.wd_rad_s),
                ("wlp_rad_s", c.wlp_rad_s),
                ("zlp", c.zlp),
            ];
            for (name, value) in positive {
                if !(value.is_finite() && value > 0.0) {
                    return invalid(format!(
                        "{field}.controller.{name} must be positive and finite, got {value}"
                    ));
                }
            }
            if !(c.wi_rad_s.is_finite() && c.wi_rad_s >= 0.0) {
                return invalid(format!(
                    "{field}.controller.wi_rad_s must be >= 0 and finite, got {}",
                    c.wi_rad_s
                ));
            }
        }
        for (i, m) in self.modes.iter().enumerate() {
            if m.controlled && !self.channels.iter().any(|c| c.mode == i) {
                return invalid(format!(
                    "modes[{i}] ({:?}) is marked controlled but no channel controls it",
                    m.label
                ));
            }
        }
        Ok(())
    }
}

fn check_finite(field: &str, value: f64) -> Result<(), DesignPointError> {
    if value.is_finite() {
        Ok(())
    } else {
        invalid(format!("{field} is not finite ({value})"))
    }
}

fn check_matrix(
    field: &str,
    m: &[Vec<f64>],
    rows: usize,
    cols: usize,
) -> Result<(), DesignPointError> {
    if m.len() != rows {
        return invalid(format!("{field} has {} rows, expected {rows}", m.len()));
    }
    for (i, row) in m.iter().enumerate() {
        if row.len() != cols {
            return invalid(format!(
                "{field}[{i}] has {} columns, expected {cols}",
                row.len()
            ));
        }
        for (j, v) in row.iter().enumerate() {
            check_finite(&format!("{field}[{i}][{j}]"), *v)?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture() -> DesignPoint {
        let text = include_str!("../../tests/fixtures/design-point.json");
        DesignPoint::from_json(text).unwrap()
    }

    fn refused(point: &DesignPoint, needle: &str) {
        let err = point.validate().unwrap_err().to_string();
        assert!(err.contains(needle), "expected {needle:?} in: {err}");
    }

    #[test]
    fn malformed_json_keeps_serde_json_error() {
        let err = DesignPoint::from_json("{\"schema\": ").unwrap_err();
        let DesignPointError::Json(json) = &err else {
            panic!("{err:?}")
        };
        assert!(json.is_eof() && json.line() == 1, "{json:?}");
        assert!(err
            .to_string()
            .starts_with("invalid design point: malformed JSON: EOF"));
    }

    // Issue 17 item 1: 10^6 modes exported and aborted validate-fmu (a 32 TB allocation).
    #[test]
    fn too_many_modes_are_refused_before_any_work() {
        let mut p = fixture();
        let extra = p.modes.last().unwrap().clone();
        p.modes.resize(MAX_MODES + 1, extra);
        p.b = vec![vec![0.0; p.n_actuators()]; p.n_modes()];
        p.c = vec![vec![0.0; p.n_modes()]; p.n_sensors()];
        refused(&p, "MAX_MODES");
    }

    // Issue 17 item 3: sample_time_s = 1e-12 exported; validate-fmu and simulate then ran for
    // minutes.
    #[test]
    fn sample_times_outside_the_bounds_are_refused() {
        for ts in [1e-12, 1e-8, 2.0] {
            let mut p = fixture();
            p.sample_time_s = ts;
            refused(&p, "MIN_SAMPLE_TIME_S");
        }
    }

    // Issue 17 item 7: what export-fmu wrote and validate-fmu refused, or what made no sense.
    #[test]
    fn channel_names_modes_and_absurd_parameters_are_refused() {
        let mut p = fixture();
        p.channels[0].name = "zz".into();
        refused(&p, "a rigid channel is named one of z, theta_x, theta_y");

        let mut p = fixture();
        p.channels[3].name = "z".into();
        p.channels[0].name = "q0".into();
        refused(&p, "rigid mode");

        let mut p = fixture();
        p.channels[3].mode = 2;
        refused(&p, "one channel per mode");

        let mut p = fixture();
        p.channels.pop();
        p.t_u.iter_mut().for_each(|r| {
            r.pop();
        });
        p.t_y.pop();
        refused(&p, "marked controlled but no channel controls it");

        let mut p = fixture();
        p.modes[3].zeta = 1e6;
        refused(&p, "MAX_ZETA");

        let mut p = fixture();
        p.modes[3].omega_rad_s = 1e12;
        refused(&p, "MAX_OMEGA_RAD_S");
    }

    #[test]
    fn unknown_provenance_keys_are_refused() {
        let mut value: serde_json::Value =
            serde_json::from_str(include_str!("../../tests/fixtures/design-point.json")).unwrap();
        value["provenance"]["surprise"] = serde_json::json!(1);
        let err = DesignPoint::from_json(&value.to_string())
            .unwrap_err()
            .to_string();
        assert!(err.contains("unknown field `surprise`"), "{err}");
    }
}
