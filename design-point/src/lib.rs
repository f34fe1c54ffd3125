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

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt;

/// The value of [`DesignPoint::schema`] this version reads and writes.
pub const SCHEMA: &str = "stage-design-point/1";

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

/// C(s) = kp (s + wi)/s * (s/wd + 1) * wlp^2 / (s^2 + 2 zlp wlp s + wlp^2)  (DESIGN.md section 7).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Controller {
    pub kp: f64,
    pub wi_rad_s: f64,
    pub wd_rad_s: f64,
    pub wlp_rad_s: f64,
    pub zlp: f64,
}

/// Where the design point came from. Extra keys are kept (tools may add their own).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
pub struct Provenance {
    /// The spec the design was made from (path or name).
    pub spec: String,
    /// theta_p = [t_b, w_e, s, w_i, h_r] in mm (empty for hand-made points).
    pub theta_mm: Vec<f64>,
    pub mass_kg: f64,
    pub flexible_hz: Vec<f64>,
    pub tool_version: String,
    #[serde(flatten)]
    pub extra: BTreeMap<String, serde_json::Value>,
}

/// A design point that fails validation; the message names the offending field.
#[derive(Debug, Clone, PartialEq)]
pub struct DesignPointError(pub String);

impl fmt::Display for DesignPointError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid design point: {}", self.0)
    }
}

impl std::error::Error for DesignPointError {}

fn invalid<T>(message: String) -> Result<T, DesignPointError> {
    Err(DesignPointError(message))
}

impl DesignPoint {
    /// Parses and validates a design point from JSON text.
    pub fn from_json(text: &str) -> Result<Self, DesignPointError> {
        let point: DesignPoint = serde_json::from_str(text)
            .map_err(|e| DesignPointError(format!("malformed JSON: {e}")))?;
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
        Ok(())
    }

    fn validate_modes(&self) -> Result<(), DesignPointError> {
        if self.modes.is_empty() {
            return invalid("modes is empty".into());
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
