//! The discrete closed loop the FMU implements, built from its design point: every channel
//! closed at once on the full ZOH plant with the Tustin controllers, no computation delay
//! (`fmu_stage::model` computes u[k] from y[k] in the same tick), checked for
//!
//! - stability with a margin: every discrete closed-loop pole z has an equivalent continuous pole
//!   s = ln(z)/Ts with damping ratio >= `stage_codesign::control::damping_margin` (0.1 %, or half
//!   the plant's least damped flexible mode when that is lower), so a loop on the stability
//!   boundary fails, and the spectral radius is < 1;
//! - the peak of sigma_max(S(e^{jwT})) <= the bound (default 2, `[control] mimo_max_sensitivity`).
//!
//! A failure names the pole's frequency and the flexible mode nearest to it.

use anyhow::Result;
use design_point::DesignPoint;
use serde::Serialize;
use stage_codesign::control::{
    analyze_sampled_mimo, nearest_mode, ControlSettings, SampledMimoReport,
};
use stage_codesign::ModalPlant;

/// The discrete loop check of one design point.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiscreteLoopReport {
    #[serde(flatten)]
    pub report: SampledMimoReport,
    /// The bound on the peak sigma_max(S).
    pub mimo_max_sensitivity_bound: f64,
    /// The slowest decay rate of the closed-loop poles, 1/s (min over poles of -ln|z| / Ts).
    pub slowest_decay_rate_per_s: f64,
    /// The flexible mode nearest to the critical frequency (the failing pole or the peak).
    pub nearest_mode: Option<String>,
    pub nearest_mode_hz: Option<f64>,
}

impl DiscreteLoopReport {
    pub fn passed(&self) -> bool {
        self.report.holds(self.mimo_max_sensitivity_bound)
    }

    /// What the check found, one line; on failure it names the mode and the frequency.
    pub fn detail(&self) -> String {
        let r = &self.report;
        let near = match (&self.nearest_mode, self.nearest_mode_hz) {
            (Some(label), Some(f)) => format!(", nearest mode {label} ({f:.1} Hz)"),
            _ => String::new(),
        };
        if !r.stable {
            format!(
                "unstable: a closed-loop pole at {:.1} Hz has |z| = {:.7} (damping {:.2e}){near}",
                r.min_damping_hz, r.spectral_radius, r.min_damping
            )
        } else if r.min_damping < r.damping_margin {
            format!(
                "marginal: a closed-loop pole at {:.1} Hz has damping {:.2e} < the margin {:.1e} \
                 (spectral radius {:.7}){near}",
                r.min_damping_hz, r.min_damping, r.damping_margin, r.spectral_radius
            )
        } else if r.max_sensitivity > self.mimo_max_sensitivity_bound {
            format!(
                "peak sigma_max(S) {:.3} at {:.1} Hz exceeds the bound {}{near}",
                r.max_sensitivity, r.max_sensitivity_hz, self.mimo_max_sensitivity_bound
            )
        } else {
            format!(
                "{}, within the bound {}",
                r.describe(),
                self.mimo_max_sensitivity_bound
            )
        }
    }
}

/// Checks the discrete closed loop of `point` (module doc) against `mimo_max_sensitivity`.
pub fn discrete_loop_check(
    point: &DesignPoint,
    mimo_max_sensitivity: f64,
) -> Result<DiscreteLoopReport> {
    let plant = ModalPlant::from_design_point(point)?;
    let settings = ControlSettings::default()
        .with_sample_time_s(point.sample_time_s)
        .with_computation_delay(false)
        .with_mimo_max_sensitivity(mimo_max_sensitivity);
    let controllers: Vec<_> = point.channels.iter().map(|c| c.controller).collect();
    let (report, poles) = analyze_sampled_mimo_with_poles(&plant, &controllers, &settings)?;
    let slowest_decay_rate_per_s = poles
        .iter()
        .filter(|z| z.norm() > 0.0)
        .map(|z| -z.norm().ln() / point.sample_time_s)
        .fold(f64::INFINITY, f64::min);
    let labels: Vec<&str> = point.modes.iter().map(|m| m.label.as_str()).collect();
    let nearest = nearest_mode(&plant, &labels, report.critical_hz());
    Ok(DiscreteLoopReport {
        report,
        mimo_max_sensitivity_bound: mimo_max_sensitivity,
        slowest_decay_rate_per_s,
        nearest_mode_hz: nearest.as_ref().map(|n| n.1),
        nearest_mode: nearest.map(|n| n.0),
    })
}

/// [`analyze_sampled_mimo`] and the closed-loop poles.
fn analyze_sampled_mimo_with_poles(
    plant: &ModalPlant,
    controllers: &[design_point::Controller],
    settings: &ControlSettings,
) -> Result<(SampledMimoReport, Vec<nalgebra::Complex<f64>>)> {
    let report = analyze_sampled_mimo(plant, controllers, settings)?;
    let poles = stage_codesign::control::sampled_mimo_poles(plant, controllers, settings)?;
    Ok((report, poles))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The case-1 baseline design point as the study wrote it before issue 25 (controllers
    /// backed off to the edge of the *continuous* MIMO loop's stability): its FMU ran a loop
    /// growing at 0.35 1/s at 251 Hz (python-control: spectral radius 1.0000177).
    const OLD_BASELINE: &str =
        include_str!("../../../tests/fixtures/case1-baseline-old-design-point.json");

    #[test]
    fn the_old_case1_baseline_fails_naming_its_mode_and_frequency() {
        let point = DesignPoint::from_json(OLD_BASELINE).unwrap();
        let check = discrete_loop_check(&point, 2.0).unwrap();
        assert!(!check.passed());
        assert!(!check.report.stable);
        assert!(
            (check.report.spectral_radius - 1.0000177).abs() < 2e-7,
            "{}",
            check.report.spectral_radius
        );
        let detail = check.detail();
        assert!(
            detail.starts_with("unstable")
                && detail.contains("251.0 Hz")
                && detail.contains("flex1"),
            "{detail}"
        );
    }

    #[test]
    fn the_re_run_case1_baseline_passes() {
        // The same stage and layout designed with the coupled sampled criterion (issue 25):
        // every channel backed off to 0.669 x its SISO bandwidth.
        let point = DesignPoint::from_json(include_str!(
            "../../../tests/fixtures/case1-baseline-design-point.json"
        ))
        .unwrap();
        let check = discrete_loop_check(&point, 2.0).unwrap();
        assert!(check.passed(), "{}", check.detail());
        assert!(check.report.max_sensitivity <= 2.0 && check.report.spectral_radius < 1.0);
    }

    #[test]
    fn the_fixture_loop_passes_with_its_margin() {
        let point =
            DesignPoint::from_json(include_str!("../../../tests/fixtures/design-point.json"))
                .unwrap();
        let check = discrete_loop_check(&point, 2.0).unwrap();
        assert!(check.passed(), "{}", check.detail());
        assert!(check.slowest_decay_rate_per_s > 0.0);
    }
}
