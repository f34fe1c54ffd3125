//! The spec sections of the stages after the modal analysis: `[optimization]` (geometry
//! optimization), `[placement]` and `[control]`. They are part of the one spec schema (`spec`), so
//! they live in the spec's crate; the stages that use them (`stage-codesign`, `modal-import`) read
//! them from here.

use anyhow::{bail, ensure, Result};
use design_point::Point;
use serde::{Deserialize, Serialize};

// ---- [optimization] ----

/// The `[optimization]` table of a spec: the frequency constraints of eq. 2 and the method.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OptimizationSpec {
    /// n: the number of flexible modes kept below `f_low_hz` (0 for a baseline design).
    pub low_modes: usize,
    /// Upper bound of the n lowest flexible modes (required when `low_modes > 0`).
    #[serde(default)]
    pub f_low_hz: Option<f64>,
    /// Lower bound of the flexible modes above the n lowest ones.
    pub f_high_hz: f64,
    /// How many modes from n+1 up carry the `f_high_hz` bound: 2 covers a double mode, so a swap of
    /// the two members does not break the constraint's linearization.
    #[serde(default = "default_high_modes")]
    pub high_modes: usize,
    /// "slp" (default) or "cobyla".
    #[serde(default)]
    pub method: Method,
    /// Budget of FE evaluations (eigen-solves).
    #[serde(default = "default_max_evaluations")]
    pub max_evaluations: usize,
    /// SLP only: optimize on a mesh twice as coarse first, then polish on the spec's mesh (the
    /// long way from a far start is then cheap); ignored for a start from a previous optimum.
    #[serde(default = "default_coarse_start")]
    pub coarse_start: bool,
}

fn default_coarse_start() -> bool {
    true
}

fn default_high_modes() -> usize {
    2
}

fn default_max_evaluations() -> usize {
    200
}

/// The optimization method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Sequential linear programming with semi-analytic sensitivities (fewest FE evaluations).
    #[default]
    Slp,
    /// Powell's derivative-free COBYLA.
    Cobyla,
}

impl std::str::FromStr for Method {
    type Err = anyhow::Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "slp" => Ok(Method::Slp),
            "cobyla" => Ok(Method::Cobyla),
            _ => bail!("unknown optimization method '{s}' (supported: slp, cobyla)"),
        }
    }
}

impl OptimizationSpec {
    /// Range checks; the messages name the key.
    pub fn validate(&self, flexible_modes: usize) -> Result<()> {
        let positive = |key: &str, v: f64| -> Result<()> {
            if !(v.is_finite() && v > 0.0) {
                bail!("optimization.{key} = {v} must be a positive finite number");
            }
            Ok(())
        };
        positive("f_high_hz", self.f_high_hz)?;
        if self.low_modes > 0 {
            let Some(f_low) = self.f_low_hz else {
                bail!("optimization.f_low_hz is required when optimization.low_modes > 0");
            };
            positive("f_low_hz", f_low)?;
            if f_low >= self.f_high_hz {
                bail!(
                    "optimization.f_low_hz = {f_low} must be below optimization.f_high_hz = {}",
                    self.f_high_hz
                );
            }
        }
        if self.high_modes == 0 {
            bail!("optimization.high_modes must be >= 1");
        }
        // One more mode than constrained, to see the end of a cluster.
        if self.low_modes + self.high_modes + 1 > flexible_modes {
            bail!(
                "optimization: low_modes + high_modes + 1 = {} exceeds modes.flexible_modes = {flexible_modes}",
                self.low_modes + self.high_modes + 1
            );
        }
        if self.max_evaluations < 2 {
            bail!("optimization.max_evaluations must be >= 2");
        }
        Ok(())
    }
}

// ---- [placement] ----

/// A rectangle of the top surface (metres, origin at the plate centre), bounds inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rect {
    pub x_min_m: f64,
    pub x_max_m: f64,
    pub y_min_m: f64,
    pub y_max_m: f64,
}

impl Rect {
    /// Whether (x_m, y_m) lies in the rectangle (1e-9 m tolerance).
    pub fn contains(&self, x_m: f64, y_m: f64) -> bool {
        let tol = 1e-9;
        x_m >= self.x_min_m - tol
            && x_m <= self.x_max_m + tol
            && y_m >= self.y_min_m - tol
            && y_m <= self.y_max_m + tol
    }

    /// Whether the rectangle is mirror symmetric about both axes (needed by the symmetric search).
    pub fn is_centred(&self) -> bool {
        let tol = 1e-9;
        (self.x_min_m + self.x_max_m).abs() < tol && (self.y_min_m + self.y_max_m).abs() < tol
    }
}

/// Which search chooses the points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Search {
    /// The paper's direct search over quarter-domain points, mirrored to (+-x, +-y); four points.
    Symmetric,
    /// k-of-N selection without symmetry (k = 3 + n), with the convex upper bound.
    General,
}

/// Placement settings (the spec's `[placement]` section).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlacementSettings {
    /// Weight of the uncontrolled modes' gramians (paper eqs. 3-4; case studies: 50).
    pub gamma: f64,
    /// Number n of actively controlled flexible modes (the first n); the paper uses 1, the
    /// baselines 0 (3 actuators/sensors for the rigid modes only).
    pub controlled_flexible: usize,
    /// Number m of retained flexible modes entering the objective (paper: 10).
    pub retained_flexible: usize,
    /// Modal damping ratio of every flexible mode (paper: 0.01).
    pub zeta: f64,
    /// Upper limit on cond(B_c) and cond(C_c). 100 (40 dB): the worst decoupled channel then needs at
    /// most 100x the actuator force (and amplifies sensor noise at most 100x) of the best one for the
    /// same modal effort; a symmetric corner layout is near 1-3, a set approaching a nodal line of a
    /// controlled mode (singular B_c) is rejected long before numerical trouble.
    pub max_condition: f64,
    /// Where actuators may go; `None`: the whole top surface (case 1).
    pub actuator_domain: Option<Rect>,
    /// Where sensors may go; `None`: the whole top surface.
    pub sensor_domain: Option<Rect>,
    /// Fixed actuator points; only the sensors are searched then.
    pub fixed_actuators: Option<Vec<Point>>,
    /// Fix the actuators at the magnet centres of the spec (case 2); resolved by the command from
    /// the stage geometry into `fixed_actuators`.
    pub actuators_at_magnets: bool,
    /// Put the sensors at the actuator points instead of searching them (they must lie in the sensor
    /// domain). With equal domains the searches give this anyway (paper Remark 2).
    pub collocated: bool,
    pub search: Search,
    /// The general search enumerates all C(N, k) subsets up to this many, else greedy + swap.
    pub exhaustive_limit: u64,
}

impl Default for PlacementSettings {
    fn default() -> Self {
        Self {
            gamma: 50.0,
            controlled_flexible: 1,
            retained_flexible: 10,
            zeta: 0.01,
            max_condition: 100.0,
            actuator_domain: None,
            sensor_domain: None,
            fixed_actuators: None,
            actuators_at_magnets: false,
            collocated: false,
            search: Search::Symmetric,
            exhaustive_limit: 200_000,
        }
    }
}

impl PlacementSettings {
    /// Number of controlled DOFs = points per side: 3 rigid + n flexible.
    pub fn controlled_dofs(&self) -> usize {
        3 + self.controlled_flexible
    }

    /// Range checks; the error names the key.
    pub fn validate(&self) -> Result<()> {
        ensure!(
            self.gamma.is_finite() && self.gamma >= 0.0,
            "placement.gamma must be >= 0, got {}",
            self.gamma
        );
        ensure!(
            self.zeta > 0.0 && self.zeta < 1.0,
            "placement.zeta must be in (0, 1), got {}",
            self.zeta
        );
        ensure!(
            self.max_condition >= 1.0,
            "placement.max_condition must be >= 1, got {}",
            self.max_condition
        );
        ensure!(
            self.retained_flexible >= self.controlled_flexible,
            "placement.retained_flexible ({}) must be >= controlled_flexible ({})",
            self.retained_flexible,
            self.controlled_flexible
        );
        Ok(())
    }
}

// ---- [control] ----

/// The default controller sample time of the FMU (20 kHz).
pub const DEFAULT_SAMPLE_TIME_S: f64 = 5e-5;

/// The spec's `[control]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlSpec {
    /// The case's target bandwidth: the cap of every channel's bandwidth search (docs/design-notes.md section 9:
    /// 100 Hz in case 1, 120 Hz in case 2; baselines use their proposed counterpart's cap).
    pub target_bandwidth_hz: f64,
    /// Controller sample time of the FMU and of the sampled-data evaluation.
    pub sample_time_s: f64,
    /// Bound on the peak of sigma_max(S(e^{jwT})) of the coupled sampled loop the FMU runs
    /// (the paper's per-channel ||S||_inf <= 2 carried over to the coupled loop).
    pub mimo_max_sensitivity: f64,
}

impl Default for ControlSpec {
    fn default() -> Self {
        Self {
            target_bandwidth_hz: 100.0,
            sample_time_s: DEFAULT_SAMPLE_TIME_S,
            mimo_max_sensitivity: 2.0,
        }
    }
}

impl ControlSpec {
    /// Range checks; the error names the key.
    pub fn validate(&self) -> Result<()> {
        ensure!(
            self.target_bandwidth_hz.is_finite() && self.target_bandwidth_hz > 0.0,
            "control.target_bandwidth_hz must be a positive number of Hz, got {}",
            self.target_bandwidth_hz
        );
        ensure!(
            self.sample_time_s.is_finite()
                && self.sample_time_s > 0.0
                && self.sample_time_s * self.target_bandwidth_hz < 0.1,
            "control.sample_time_s must be positive and well below 1/target_bandwidth_hz \
             (at least 10 samples per bandwidth period), got {}",
            self.sample_time_s
        );
        ensure!(
            self.mimo_max_sensitivity.is_finite() && self.mimo_max_sensitivity > 1.0,
            "control.mimo_max_sensitivity must be a number above 1 (a peak sensitivity), got {}",
            self.mimo_max_sensitivity
        );
        Ok(())
    }
}
