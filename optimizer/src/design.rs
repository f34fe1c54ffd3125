//! Design-point assembly: the reduced model's modal part + the channel controllers + the sample
//! time + provenance -> a validated [`DesignPoint`] (DESIGN.md section 8), the document the FMU
//! runs. Kept apart from `control` so control design stays a pure computation and this module is
//! the one place that knows the design-point layout.

use crate::control::{design_controllers, plot_loop_gains, ControlReport, ControlSettings};
use crate::files::write_atomically;
use crate::modes::SurfaceModes;
use crate::placement::{command::analyze_spec, place};
use crate::reduced::{matrix_to_rows, ReducedModel, ReducedSettings};
use anyhow::{ensure, Context};
use fmu_stage::design_point::{Controller, DesignPoint, Point, Provenance, SCHEMA};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The default controller sample time of the FMU (20 kHz).
pub const DEFAULT_SAMPLE_TIME_S: f64 = 5e-5;

/// The spec's `[control]` section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ControlSpec {
    /// The case's target bandwidth: the cap of every channel's bandwidth search (DESIGN.md section 9:
    /// 100 Hz in case 1, 120 Hz in case 2; baselines use their proposed counterpart's cap).
    pub target_bandwidth_hz: f64,
    /// Controller sample time of the FMU and of the sampled-data evaluation.
    pub sample_time_s: f64,
}

impl Default for ControlSpec {
    fn default() -> Self {
        Self {
            target_bandwidth_hz: 100.0,
            sample_time_s: DEFAULT_SAMPLE_TIME_S,
        }
    }
}

impl ControlSpec {
    /// Range checks; the error names the key.
    pub fn validate(&self) -> anyhow::Result<()> {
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
        Ok(())
    }
}

/// What `optimizer control` asks for.
#[derive(Debug, Clone)]
pub struct ControlCommand {
    pub spec: PathBuf,
    /// "t_b,w_e,s,w_i,h_r" in mm; the spec's theta_p when absent.
    pub theta: Option<String>,
    pub out_dir: PathBuf,
    /// Another design point (e.g. the baseline) whose loop gains are overlaid with this design's
    /// in `DIR/loop-gains-compare.png` (paper Figs. "loop gains": proposed vs baseline).
    pub compare: Option<PathBuf>,
}

/// `optimizer control`: FE modes at theta -> placement (the spec's `[placement]`) -> control design
/// (the spec's `[control]`) -> `design-point.json`, `control.json`, `loop-gains.png` in the out dir.
pub fn run_control_command(command: &ControlCommand) -> anyhow::Result<ControlOutcome> {
    // Spec::load has validated [control] before any FE work starts.
    let analyzed = analyze_spec(&command.spec, command.theta.as_deref())?;
    let surface = &analyzed.analysis.surface;
    let placement = place(surface, &analyzed.placement)?;
    let control = ControlSettings {
        sample_time_s: analyzed.spec.control.sample_time_s,
        ..ControlSettings::default()
    };
    let name = command
        .spec
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "stage".into());
    let request = ControlRequest {
        name,
        modes: surface,
        actuators: placement.actuators.selection.points.clone(),
        sensors: placement.sensors.selection.points.clone(),
        target_bandwidth_hz: analyzed.spec.control.target_bandwidth_hz,
        reduced: analyzed.placement.reduced_settings(),
        control,
        provenance: Provenance {
            spec: command.spec.display().to_string(),
            theta_mm: analyzed.theta.to_array().to_vec(),
            mass_kg: analyzed.analysis.mass_kg,
            ..Provenance::default()
        },
        out_dir: Some(command.out_dir.clone()),
    };
    let outcome = run_control(&request)?;
    if let Some(other_path) = &command.compare {
        let text = std::fs::read_to_string(other_path)
            .with_context(|| format!("reading {}", other_path.display()))?;
        let other = DesignPoint::from_json(&text)
            .with_context(|| format!("--compare {}", other_path.display()))?;
        plot_loop_gains(
            &[
                (request.name.as_str(), &outcome.point),
                (other.name.as_str(), &other),
            ],
            &command.out_dir.join("loop-gains-compare.png"),
        )?;
    }
    Ok(outcome)
}

/// Assembles and validates the design point of a reduced model with one controller per channel
/// (channel order).
pub fn design_point(
    name: &str,
    model: &ReducedModel,
    controllers: &[Controller],
    sample_time_s: f64,
    provenance: Provenance,
) -> anyhow::Result<DesignPoint> {
    let point = DesignPoint {
        schema: SCHEMA.to_string(),
        name: name.to_string(),
        modes: model.design_modes(),
        actuators: model.actuators.clone(),
        sensors: model.sensors.clone(),
        b: matrix_to_rows(&model.b),
        c: matrix_to_rows(&model.c),
        t_u: matrix_to_rows(&model.t_u),
        t_y: matrix_to_rows(&model.t_y),
        channels: model.design_channels(controllers)?,
        sample_time_s,
        provenance,
    };
    point
        .validate()
        .with_context(|| format!("design point {name:?}"))?;
    Ok(point)
}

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

/// Writes `dir/design-point.json` and `dir/control.json` (the outputs of `optimizer control`),
/// each atomically; creates `dir` if needed.
pub fn write_control_outputs(
    dir: &Path,
    point: &DesignPoint,
    report: &ControlReport,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write_atomically(&dir.join("design-point.json"), point.to_json().as_bytes())?;
    write_atomically(&dir.join("control.json"), report.to_json().as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{design_controllers, evaluate_design_point, ControlSettings};
    use crate::reduced::tests::synthetic_model;

    #[test]
    fn designed_point_validates_round_trips_and_re_evaluates_identically() {
        let model = synthetic_model();
        let settings = ControlSettings::default();
        let design = design_controllers(&model, &[100.0; 4], &settings).unwrap();
        let provenance = Provenance {
            spec: "synthetic".into(),
            mass_kg: 1.0,
            tool_version: env!("CARGO_PKG_VERSION").into(),
            ..Provenance::default()
        };
        let point = design_point(
            "synthetic",
            &model,
            &design.controllers,
            DEFAULT_SAMPLE_TIME_S,
            provenance,
        )
        .unwrap();
        let parsed = DesignPoint::from_json(&point.to_json()).unwrap();
        assert_eq!(parsed, point);
        assert_eq!(parsed.channels[3].name, "q1");
        assert!(parsed.modes[3].controlled && !parsed.modes[4].controlled);
        // The design point's own plant (T_y C H B T_u rebuilt from its JSON) gives the same
        // evaluation as the design, which used the reduced model directly.
        let again = evaluate_design_point(&parsed, &settings).unwrap();
        for (name, ch) in &design.report.channels {
            let other = &again.channels[name];
            assert!((ch.max_sensitivity - other.max_sensitivity).abs() < 1e-9 * ch.max_sensitivity);
            assert_eq!(ch.stable, other.stable);
            assert!((ch.bandwidth_hz - other.bandwidth_hz).abs() < 1e-9 * ch.bandwidth_hz);
        }
        assert!((design.report.mimo_max_sensitivity - again.mimo_max_sensitivity).abs() < 1e-9);
        let dir = std::env::temp_dir().join(format!("optimizer-design-{}", std::process::id()));
        write_control_outputs(&dir, &point, &design.report).unwrap();
        let text = std::fs::read_to_string(dir.join("design-point.json")).unwrap();
        assert_eq!(DesignPoint::from_json(&text).unwrap(), point);
        let control: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("control.json")).unwrap())
                .unwrap();
        for key in ["bandwidth_hz", "max_sensitivity", "stable"] {
            assert!(control["channels"]["q1"].get(key).is_some(), "{key}");
        }
        for key in ["mimo_stable", "mimo_max_sensitivity", "flexible_damping"] {
            assert!(control.get(key).is_some(), "{key}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
        // A controller list of the wrong length is an error, not a panic.
        assert!(design_point(
            "bad",
            &model,
            &design.controllers[..2],
            5e-5,
            Provenance::default()
        )
        .is_err());
    }

    #[test]
    fn run_control_fills_provenance_and_writes_the_outputs() {
        use crate::reduced::tests::{corner_points, synthetic_surface};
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
        // theta_x is limited just below the target by the 700 Hz mode (||S|| = 2.000) and its
        // sampled loop then exceeds the limit (the ZOH lag at the resonance): the case for
        // `sampled_robustness`, which must bring the sampled loop within the limit.
        let theta_x = &outcome.report.channels["theta_x"];
        assert!(theta_x.bandwidth_hz < 100.0 && theta_x.sampled.max_sensitivity > 2.0);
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
        assert!(strict.report.channels["theta_x"].bandwidth_hz < theta_x.bandwidth_hz);
        assert_eq!(outcome.point.provenance.mass_kg, surface.mass_kg);
        assert_eq!(outcome.point.provenance.flexible_hz.len(), 5);
        assert!((outcome.point.provenance.flexible_hz[0] - 40.0).abs() < 1e-9);
        for file in ["design-point.json", "control.json", "loop-gains.png"] {
            assert!(dir.join(file).is_file(), "{file}");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn sampled_loop_model_reproduces_the_fmu_step_response() {
        // The sampled-data analysis claims to be the loop the FMU runs: simulate the discrete
        // closed loop it analyses (ZOH plant + Tustin controllers, same tick order: sample,
        // command, hold) for a z setpoint step and compare with the FMU model stepped tick by tick.
        use crate::control::{discrete_controller, zoh_plant};
        use crate::reduced::ModalPlant;
        use nalgebra::DVector;
        let model = synthetic_model();
        let design = design_controllers(&model, &[100.0; 4], &ControlSettings::default()).unwrap();
        let point = design_point(
            "x",
            &model,
            &design.controllers,
            DEFAULT_SAMPLE_TIME_S,
            Provenance::default(),
        )
        .unwrap();
        let ts = point.sample_time_s;
        let step_m = 1e-6;

        let mut fmu = fmu_stage::model::Model::new(&point);
        let setpoint = fmu.variables().real_vr("setpoint.z").unwrap();
        let position = fmu.variables().real_vr("position.z").unwrap();
        fmu.set_real(setpoint, step_m).unwrap();

        let plant = zoh_plant(&ModalPlant::from_design_point(&point).unwrap(), ts);
        let controllers: Vec<_> = point
            .channels
            .iter()
            .map(|ch| discrete_controller(&ch.controller, ts, false))
            .collect();
        let mut x = DVector::<f64>::zeros(plant.a.nrows());
        let mut xc: Vec<Vec<f64>> = controllers.iter().map(|c| vec![0.0; c.order()]).collect();
        let reference = [step_m / point.channels[0].to_physical, 0.0, 0.0, 0.0];
        let mut worst = 0.0f64;
        for k in 1..=600 {
            // One tick of the analysed loop: y[k-1] -> u[k-1] -> x[k].
            let y = &plant.c * &x;
            let mut u = DVector::<f64>::zeros(controllers.len());
            for (ch, c) in controllers.iter().enumerate() {
                let e = reference[ch] - y[ch];
                u[ch] = c.c.iter().zip(&xc[ch]).map(|(a, b)| a * b).sum::<f64>() + c.d * e;
                let next: Vec<f64> = (0..c.order())
                    .map(|i| {
                        c.a[i].iter().zip(&xc[ch]).map(|(a, b)| a * b).sum::<f64>() + c.b[i] * e
                    })
                    .collect();
                xc[ch] = next;
            }
            x = &plant.a * &x + &plant.b * u;
            fmu.do_step(k as f64 * ts).unwrap();
            let ours = (&plant.c * &x)[0] * point.channels[0].to_physical;
            let theirs = fmu.get_real(position).unwrap();
            worst = worst.max((ours - theirs).abs());
        }
        assert!(
            worst < 1e-9 * step_m,
            "largest difference {worst} m for a {step_m} m step"
        );
    }
}
