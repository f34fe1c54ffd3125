//! Control design and evaluation (docs/design-notes.md section 7, paper eqs. 6-7).
//!
//! Per decoupled channel k one PID + lowpass
//! C_k(s) = K_p (s + w_i)/s (s/w_d + 1) w_lp^2/(s^2 + 2 z_lp w_lp s + w_lp^2)
//! with w_i = alpha^2 w_bw, w_d = alpha w_bw, w_lp = w_bw/alpha and K_p from |G_kk(j w_bw) C_k(j w_bw)| = 1.
//! The realization, frequency response and Tustin discretization are `design_point::controller`'s (the
//! same code the FMU runs).
//!
//! Robustness of a loop = a stable closed loop (eigenvalues of the closed-loop state matrix, never
//! a frequency grid) **and** ||S||_inf <= 2 (grid + golden-section refinement of every local peak).
//! The bandwidth search scans w_bw on a log grid and bisects the upper boundary of the highest
//! feasible grid point (the feasible set need not be an interval: resonances open and close it).
//! Evaluation beyond the paper: all channels closed at once on the coupled plant (MIMO), and the
//! sampled-data loop (Tustin controller, ZOH plant, optional one-sample delay). What is delivered
//! must meet the coupled criterion on the sampled loop the FMU runs (`coupled`, `backoff`).

mod backoff;
mod coupled;
#[cfg(test)]
mod coupled_tests;
mod evaluation;
mod grid;
#[cfg(test)]
mod mimo_backoff_tests;
mod poles;
mod report;
mod sampled;
mod search;
#[cfg(test)]
mod tests;
mod tuning;

pub use backoff::*;
pub use coupled::*;
pub use evaluation::*;
pub use grid::*;
pub use poles::*;
pub use report::*;
pub use sampled::*;
pub use search::*;
pub use tuning::*;

use crate::reduced::{ModalPlant, ReducedModel, StateSpace};
use anyhow::{bail, ensure, Context};
use design_point::controller::{self as realization, SisoSs};
use design_point::plant::discretize_mode;
use design_point::{Controller, DesignPoint};
use nalgebra::{Complex, DMatrix};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// How w_i, w_d and w_lp follow from w_bw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TuningRule {
    /// docs/design-notes.md section 7: w_i = alpha^2 w_bw, w_d = alpha w_bw, w_lp = w_bw/alpha (phase lead
    /// peaks at w_bw).
    Design,
    /// The paper's table taken literally: w_i = w_bw/alpha^2, w_d = w_bw/alpha, w_lp = alpha w_bw
    /// (unstable for every gain; kept to demonstrate why the pole check matters).
    PaperLiteral,
}

/// Settings of the control design and evaluation (defaults = docs/design-notes.md section 7).
#[derive(Debug, Clone, PartialEq)]
pub struct ControlSettings {
    pub alpha: f64,
    pub zlp: f64,
    pub rule: TuningRule,
    /// Robustness limit on ||S||_inf of each decoupled channel (the paper's 2).
    pub max_sensitivity: f64,
    /// Limit on the peak of sigma_max(S(e^{jwT})) of the coupled sampled loop the FMU runs
    /// (`[control] mimo_max_sensitivity`).
    pub mimo_max_sensitivity: f64,
    /// Density of the frequency grid of every frequency response.
    pub grid_points_per_decade: usize,
    /// Range and density of the w_bw scan of the bandwidth search.
    pub bandwidth_min_hz: f64,
    pub bandwidth_max_hz: f64,
    pub bandwidth_scan_per_decade: usize,
    /// Relative width at which the bisection of the feasibility boundary stops.
    pub bandwidth_rel_tol: f64,
    /// Controller sample time of the sampled-data evaluation (the FMU's; default 20 kHz).
    pub sample_time_s: f64,
    /// One sample of computation delay between measurement and actuation.
    pub computation_delay: bool,
    /// Also require the sampled loop (what the FMU runs) to be stable with ||S||_inf <= the limit
    /// during the bandwidth search (the paper's criterion is the continuous loop only).
    pub sampled_robustness: bool,
    /// When the SISO designs' coupled sampled loop misses the criterion (cross-coupling through
    /// the uncontrolled modes, which each channel's own plant does not see, or the sampling),
    /// back the bandwidths off until it holds ([`mimo_backoff`]); a design that cannot be made
    /// to meet it fails.
    pub stabilize_mimo: bool,
}

/// The default bound on the coupled sampled loop's peak sigma_max(S): the paper's per-channel 2.
pub const DEFAULT_MIMO_MAX_SENSITIVITY: f64 = 2.0;

impl Default for ControlSettings {
    fn default() -> Self {
        Self {
            alpha: 0.3,
            zlp: 0.7,
            rule: TuningRule::Design,
            max_sensitivity: 2.0,
            mimo_max_sensitivity: DEFAULT_MIMO_MAX_SENSITIVITY,
            grid_points_per_decade: 200,
            bandwidth_min_hz: 1.0,
            bandwidth_max_hz: 1000.0,
            bandwidth_scan_per_decade: 40,
            bandwidth_rel_tol: 1e-4,
            sample_time_s: stage_spec::DEFAULT_SAMPLE_TIME_S,
            computation_delay: false,
            sampled_robustness: false,
            stabilize_mimo: true,
        }
    }
}

impl ControlSettings {
    /// The defaults with the spec's `[control]` sample time and MIMO bound.
    pub fn from_spec(spec: &stage_spec::ControlSpec) -> Self {
        Self {
            sample_time_s: spec.sample_time_s,
            mimo_max_sensitivity: spec.mimo_max_sensitivity,
            ..Self::default()
        }
    }
    pub fn with_alpha(mut self, alpha: f64) -> Self {
        self.alpha = alpha;
        self
    }
    pub fn with_zlp(mut self, zlp: f64) -> Self {
        self.zlp = zlp;
        self
    }
    pub fn with_rule(mut self, rule: TuningRule) -> Self {
        self.rule = rule;
        self
    }
    pub fn with_max_sensitivity(mut self, limit: f64) -> Self {
        self.max_sensitivity = limit;
        self
    }
    pub fn with_mimo_max_sensitivity(mut self, limit: f64) -> Self {
        self.mimo_max_sensitivity = limit;
        self
    }
    pub fn with_grid_points_per_decade(mut self, n: usize) -> Self {
        self.grid_points_per_decade = n;
        self
    }
    pub fn with_bandwidth_range_hz(mut self, min_hz: f64, max_hz: f64) -> Self {
        self.bandwidth_min_hz = min_hz;
        self.bandwidth_max_hz = max_hz;
        self
    }
    pub fn with_bandwidth_scan_per_decade(mut self, n: usize) -> Self {
        self.bandwidth_scan_per_decade = n;
        self
    }
    pub fn with_sample_time_s(mut self, dt_s: f64) -> Self {
        self.sample_time_s = dt_s;
        self
    }
    pub fn with_computation_delay(mut self, delay: bool) -> Self {
        self.computation_delay = delay;
        self
    }
    pub fn with_sampled_robustness(mut self, required: bool) -> Self {
        self.sampled_robustness = required;
        self
    }

    fn check(&self) -> anyhow::Result<()> {
        ensure!(
            self.alpha > 0.0 && self.alpha < 1.0,
            "alpha must be in (0, 1), got {}",
            self.alpha
        );
        ensure!(self.zlp > 0.0, "zlp must be positive, got {}", self.zlp);
        ensure!(
            self.max_sensitivity > 1.0,
            "max_sensitivity must exceed 1, got {}",
            self.max_sensitivity
        );
        ensure!(
            self.mimo_max_sensitivity > 1.0,
            "mimo_max_sensitivity must exceed 1, got {}",
            self.mimo_max_sensitivity
        );
        ensure!(
            self.grid_points_per_decade >= 10,
            "grid_points_per_decade must be >= 10"
        );
        ensure!(
            self.bandwidth_scan_per_decade >= 2,
            "bandwidth_scan_per_decade must be >= 2"
        );
        ensure!(
            self.bandwidth_min_hz > 0.0 && self.bandwidth_max_hz > self.bandwidth_min_hz,
            "bandwidth range must satisfy 0 < min < max, got [{}, {}] Hz",
            self.bandwidth_min_hz,
            self.bandwidth_max_hz
        );
        ensure!(
            self.sample_time_s.is_finite() && self.sample_time_s > 0.0,
            "sample_time_s must be positive, got {}",
            self.sample_time_s
        );
        Ok(())
    }
}
