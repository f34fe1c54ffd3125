//! Which checks `validate-fmu` runs on an FMU: the general FMI checks apply to any FMU (archive,
//! model description, binary, a short run), the design-point checks (resources/design.json, its
//! GUID, the closed-loop stepping check) only to a stage FMU exported by this tool.

use anyhow::Result;
use fmi_host::{Archive, Fmu, SimulationSettings};
use model_description::ModelDescription;
use serde::Serialize;

/// The kind of FMU given to `validate-fmu`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FmuKind {
    /// A stage FMU: it carries a design point or declares the stage's setpoint and position
    /// variables (so a stage FMU that lost its design point is still checked as one).
    Stage,
    /// Any other FMU (a drive, a third-party model).
    Other,
}

impl FmuKind {
    pub fn of(archive: &Archive, description: Option<&ModelDescription>) -> FmuKind {
        let declares_stage_variables = description.is_some_and(|d| {
            ["setpoint.z", "position.z"]
                .iter()
                .all(|name| d.variables().iter().any(|v| v.name == *name))
        });
        if archive.contains(fmi_host::DESIGN_ENTRY) || declares_stage_variables {
            FmuKind::Stage
        } else {
            FmuKind::Other
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            FmuKind::Stage => "stage FMU: FMI and design-point checks",
            FmuKind::Other => "FMU: general FMI checks",
        }
    }
}

/// The general run check of any FMU: instantiate, initialize with the start values and step
/// ten times (the default experiment's step, else 1 ms), every output finite.
pub fn run_check(fmu: &Fmu) -> Result<String> {
    let step_s = fmu
        .description()
        .default_experiment
        .as_ref()
        .and_then(|d| d.step_size)
        .filter(|h| h.is_finite() && *h > 0.0)
        .unwrap_or(1e-3);
    let settings = SimulationSettings {
        stop_time_s: 10.0 * step_s,
        step_s,
        parameters: Vec::new(),
    };
    let result = fmi_host::simulate(fmu, &settings, None)?;
    if let Some((name, _)) = result
        .rows
        .iter()
        .flat_map(|row| result.names.iter().zip(row))
        .find(|(_, v)| !v.is_finite())
    {
        anyhow::bail!("output {name} is not finite");
    }
    Ok(format!(
        "instantiated, initialized, 10 steps of {step_s} s; {} outputs finite",
        result.names.len()
    ))
}
