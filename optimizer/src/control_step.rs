//! The control step of the design chain with its outputs: reduced model -> controllers ->
//! design point, and `design-point.json`, `control.json` and the loop-gain picture in the out
//! directory (what `optimizer control` and the study write per design).

use crate::pictures::control::plot_loop_gains;
use design_point::{DesignPoint, Point, Provenance};
use stage_codesign::control::{design_controllers, ControlReport, ControlSettings};
use stage_codesign::{design_point, write_control_outputs};
use stage_codesign::{ReducedModel, ReducedSettings};
use stage_fe::SurfaceModes;
use std::path::PathBuf;

/// Everything the control step of the pipeline needs: the modal result, the placed points, the
/// case's target bandwidth and the settings (what `optimizer control` gathers from the spec).
#[derive(Debug, Clone)]
pub struct ControlRequest<'a> {
    pub name: String,
    pub modes: &'a SurfaceModes,
    pub actuators: Vec<Point>,
    pub sensors: Vec<Point>,
    /// The case's target bandwidth, the same cap for every channel.
    pub target_bandwidth_hz: f64,
    pub reduced: ReducedSettings,
    pub control: ControlSettings,
    /// Spec and theta_p; mass, flexible frequencies and tool version are filled in when empty.
    pub provenance: Provenance,
    /// Where to write design-point.json, control.json and loop-gains.png (None: write nothing).
    pub out_dir: Option<PathBuf>,
}

/// The result of the control step.
#[derive(Debug, Clone)]
pub struct ControlOutcome {
    pub model: ReducedModel,
    pub point: DesignPoint,
    pub report: ControlReport,
}

/// Reduced model -> controllers for the highest robust bandwidths -> validated design point, and
/// the output files when `out_dir` is set.
pub fn run_control(request: &ControlRequest) -> anyhow::Result<ControlOutcome> {
    let model = ReducedModel::from_surface_modes(
        request.modes,
        &request.actuators,
        &request.sensors,
        &request.reduced,
    )?;
    let targets = vec![request.target_bandwidth_hz; model.n_channels()];
    let design = design_controllers(&model, &targets, &request.control)?;
    let mut provenance = request.provenance.clone();
    if provenance.mass_kg == 0.0 {
        provenance.mass_kg = request.modes.mass_kg;
    }
    if provenance.flexible_hz.is_empty() {
        provenance.flexible_hz = model
            .modes
            .iter()
            .filter(|m| m.omega_rad_s > 0.0)
            .map(|m| m.omega_rad_s / (2.0 * std::f64::consts::PI))
            .collect();
    }
    if provenance.tool_version.is_empty() {
        provenance.tool_version = env!("CARGO_PKG_VERSION").to_string();
    }
    let point = design_point(
        &request.name,
        &model,
        &design.controllers,
        request.control.sample_time_s,
        provenance,
    )?;
    if let Some(dir) = &request.out_dir {
        write_control_outputs(dir, &point, &design.report)?;
        plot_loop_gains(
            &[(request.name.as_str(), &point)],
            &dir.join("loop-gains.png"),
        )?;
    }
    Ok(ControlOutcome {
        model,
        point,
        report: design.report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_control_fills_provenance_and_writes_the_outputs() {
        use stage_codesign::fixtures::{corner_points, synthetic_surface};
        let surface = synthetic_surface();
        let dir =
            std::env::temp_dir().join(format!("optimizer-run-control-{}", std::process::id()));
        let request = ControlRequest {
            name: "synthetic".into(),
            modes: &surface,
            actuators: corner_points(0.12, 0.11),
            sensors: corner_points(0.12, 0.11),
            target_bandwidth_hz: 100.0,
            reduced: ReducedSettings::default().with_n_flexible(5),
            control: ControlSettings::default(),
            provenance: Provenance {
                spec: "synthetic".into(),
                ..Provenance::default()
            },
            out_dir: Some(dir.clone()),
        };
        let outcome = run_control(&request).unwrap();
        for (name, ch) in &outcome.report.channels {
            assert!(
                ch.robust && ch.bandwidth_hz <= 100.0 + 1e-9,
                "{name}: {ch:?}"
            );
        }
        // theta_x is limited just below the target by the 700 Hz mode (||S|| = 2.000). What is
        // delivered is the loop the FMU runs: the coupled sampled loop meets the MIMO bound
        // (design notes section 7) whatever each channel's own design reached.
        let theta_x = &outcome.report.channels["theta_x"];
        assert!(theta_x.bandwidth_hz < 100.0, "{theta_x:?}");
        assert!(outcome.report.mimo_criterion_met);
        let sampled = outcome
            .report
            .sampled_mimo
            .as_ref()
            .expect("the coupled sampled loop");
        assert!(
            sampled.stable && sampled.max_sensitivity <= outcome.report.mimo_max_sensitivity_bound,
            "{sampled:?}"
        );
        let strict = run_control(&ControlRequest {
            control: ControlSettings::default().with_sampled_robustness(true),
            out_dir: None,
            ..request.clone()
        })
        .unwrap();
        for (name, ch) in &strict.report.channels {
            assert!(
                ch.sampled.stable && ch.sampled.max_sensitivity <= 2.0,
                "{name}: {ch:?}"
            );
        }
        // Either way the coupled sampled loop is the one that must hold (the MIMO back-off may
        // lower a channel further than its own sampled robustness does).
        assert!(strict.report.mimo_criterion_met);
        assert_eq!(outcome.point.provenance.mass_kg, surface.mass_kg);
        assert_eq!(outcome.point.provenance.flexible_hz.len(), 5);
        assert!((outcome.point.provenance.flexible_hz[0] - 40.0).abs() < 1e-9);
        for file in ["design-point.json", "control.json", "loop-gains.png"] {
            assert!(dir.join(file).is_file(), "{file}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
