//! Design-point assembly: the reduced model's modal part + the channel controllers + the sample
//! time + provenance -> a validated [`DesignPoint`] (docs/design-notes.md section 8), the document the FMU
//! runs. Kept apart from `control` so control design stays a pure computation and this module is
//! the one place that knows the design-point layout.

use crate::control::ControlReport;
use crate::reduced::{matrix_to_rows, ReducedModel};
use anyhow::Context;
use design_point::{Controller, DesignPoint, Provenance, SCHEMA};
use stage_files::write_atomically;
use std::path::Path;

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

/// Writes `dir/design-point.json` and `dir/control.json` (the outputs of `optimizer control`),
/// each atomically; creates `dir` if needed.
pub fn write_control_outputs(
    dir: &Path,
    point: &DesignPoint,
    report: &ControlReport,
) -> anyhow::Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    write_atomically(&dir.join("design-point.json"), point.to_json().as_bytes())?;
    write_atomically(&dir.join("control.json"), report.to_json().as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::{design_controllers, evaluate_design_point, ControlSettings};
    use crate::fixtures::synthetic_model;
    use stage_spec::DEFAULT_SAMPLE_TIME_S;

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
    fn sampled_loop_model_reproduces_the_fmu_step_response() {
        sampled_loop_matches_the_fmu(&synthetic_model());
    }

    /// The over-actuated case-2 baseline's contract: 4 actuators, 4 sensors, 3 rigid channels
    /// (T_u 4 x 3, T_y 3 x 4) make a valid design point, and the FMU model runs it exactly as
    /// the sampled-loop analysis predicts.
    #[test]
    fn over_actuated_design_point_runs_in_the_fmu_model() {
        let model = crate::fixtures::over_actuated_model();
        assert_eq!((model.actuators.len(), model.n_channels()), (4, 3));
        sampled_loop_matches_the_fmu(&model);
    }

    fn sampled_loop_matches_the_fmu(model: &crate::reduced::ReducedModel) {
        // The sampled-data analysis claims to be the loop the FMU runs: simulate the discrete
        // closed loop it analyses (ZOH plant + Tustin controllers, same tick order: sample,
        // command, hold) for a z setpoint step and compare with the FMU model stepped tick by tick.
        use crate::control::{discrete_controller, zoh_plant};
        use crate::reduced::ModalPlant;
        use nalgebra::DVector;
        let targets = vec![100.0; model.n_channels()];
        let design = design_controllers(model, &targets, &ControlSettings::default()).unwrap();
        let point = design_point(
            "x",
            model,
            &design.controllers,
            DEFAULT_SAMPLE_TIME_S,
            Provenance::default(),
        )
        .unwrap();
        let ts = point.sample_time_s;
        let step_m = 1e-6;

        let mut fmu = fmu_stage::Model::new(&point);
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
        let mut reference = vec![0.0; point.n_channels()];
        reference[0] = step_m / point.channels[0].to_physical;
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
