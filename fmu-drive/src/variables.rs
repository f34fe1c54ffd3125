//! The drive FMU's variables: the single source of names, value references (= position in
//! [`variables`]), units and causalities, read by the model's get/set and by
//! [`model_description()`].

use crate::parameters::DriveParameters;
use model_description as md;

/// `CoSimulation/@modelIdentifier`: the binary is `binaries/linux64/drive.so`.
pub const MODEL_IDENTIFIER: &str = "drive";

/// The drive has no per-instance data file, so its GUID is a constant of the model version.
pub const GUID: &str = concat!(
    "{6d0c1f3a-7b2e-4c59-9a41-d71e0b5c0",
    env!("CARGO_PKG_VERSION_MAJOR"),
    "0",
    env!("CARGO_PKG_VERSION_MINOR"),
    "}"
);

/// Value reference of the Boolean parameter `ideal`.
pub const IDEAL_VR: u32 = 12;

/// What a Real variable stands for.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Commanded force (N), input (the stage's `force_cmd[j]`).
    ForceCmd,
    /// Stage velocity at the actuator (m/s), input: drives the back-EMF.
    Velocity,
    /// Force on the stage k_f i (N), output (the stage's `force_ext[j]`).
    Force,
    /// Coil current (A), output.
    Current,
    /// Coil voltage after the supply limit (V), output.
    Voltage,
    /// Parameter `index` of [`DriveParameters::named`].
    Parameter(usize),
}

/// One Real variable.
#[derive(Debug, Clone, PartialEq)]
pub struct RealVariable {
    pub name: &'static str,
    pub role: Role,
    pub unit: &'static str,
    pub description: &'static str,
}

const PARAMETER_DOCS: [(&str, &str); 7] = [
    ("Ohm", "Coil resistance"),
    ("H", "Coil inductance"),
    ("N/A", "Force constant (= back-EMF constant in V s/m)"),
    (
        "Hz",
        "Current-loop bandwidth f (PI k_p = 2 pi f L, k_i = 2 pi f R)",
    ),
    ("A", "Current limit (the current reference is clamped)"),
    ("V", "Supply voltage limit (the coil voltage is clamped)"),
    ("s", "Longest internal RK4 step"),
];

/// The Real variables; index = value reference. Inputs, outputs, then parameters.
pub fn variables() -> Vec<RealVariable> {
    let signals = [
        (
            "force_cmd",
            Role::ForceCmd,
            "N",
            "Commanded force (current reference force_cmd / k_f)",
        ),
        (
            "velocity",
            Role::Velocity,
            "m/s",
            "Stage velocity at the actuator (back-EMF k_f * velocity)",
        ),
        (
            "force",
            Role::Force,
            "N",
            "Force on the stage, k_f * current",
        ),
        ("current", Role::Current, "A", "Coil current"),
        (
            "voltage",
            Role::Voltage,
            "V",
            "Coil voltage (after the supply limit)",
        ),
    ];
    let mut out: Vec<RealVariable> = signals
        .into_iter()
        .map(|(name, role, unit, description)| RealVariable {
            name,
            role,
            unit,
            description,
        })
        .collect();
    for (i, ((name, _), (unit, description))) in DriveParameters::default()
        .named()
        .into_iter()
        .zip(PARAMETER_DOCS)
        .enumerate()
    {
        out.push(RealVariable {
            name,
            role: Role::Parameter(i),
            unit,
            description,
        });
    }
    out
}

fn causality(role: Role) -> md::Causality {
    match role {
        Role::ForceCmd | Role::Velocity => md::Causality::Input,
        Role::Force | Role::Current | Role::Voltage => md::Causality::Output,
        Role::Parameter(_) => md::Causality::Parameter,
    }
}

/// The modelDescription.xml of the drive FMU (parameter start values: the defaults).
pub fn model_description() -> md::ModelDescription {
    let defaults = DriveParameters::default();
    let mut m = md::ModelDescription::new("voice-coil drive", GUID);
    m.description = Some(
        "Voice-coil motor drive of one actuator: current-loop PI (pole-zero cancelling), L-R coil, \
         back-EMF from the stage velocity, force constant, current and voltage saturation. \
         ideal = true makes it a unity gain without lag (force = force_cmd)."
            .into(),
    );
    m.generation_tool = Some(format!("fmu-drive {}", env!("CARGO_PKG_VERSION")));
    m.co_simulation = Some(fmi2_cs::co_simulation(MODEL_IDENTIFIER));
    m.unit_definitions = Some(fmi2_cs::unit_definitions(&[
        "N", "m/s", "A", "V", "Ohm", "H", "N/A", "Hz", "s",
    ]));
    m.log_categories = Some(fmi2_cs::log_categories());
    m.default_experiment = Some(md::DefaultExperiment {
        start_time: Some(0.0),
        stop_time: Some(0.01),
        tolerance: None,
        step_size: Some(1e-5),
    });
    let parameter_values = defaults.named();
    m.model_variables.variables = variables()
        .iter()
        .zip(0..)
        .map(|(v, vr)| {
            let c = causality(v.role);
            let start = match v.role {
                Role::Parameter(i) => Some(parameter_values[i].1),
                Role::ForceCmd | Role::Velocity => Some(0.0),
                _ => None,
            };
            md::ScalarVariable {
                name: v.name.into(),
                value_reference: vr,
                description: Some(v.description.into()),
                causality: c,
                variability: if c == md::Causality::Parameter {
                    md::Variability::Fixed
                } else {
                    md::Variability::Continuous
                },
                initial: None,
                kind: md::VariableKind::Real(md::RealVariable {
                    unit: Some(v.unit.into()),
                    start,
                    ..Default::default()
                }),
                annotations: None,
            }
        })
        .collect();
    m.model_variables.variables.push(md::ScalarVariable {
        name: "ideal".into(),
        value_reference: IDEAL_VR,
        description: Some("true: force = force_cmd (unity, no lag, no limits)".into()),
        causality: md::Causality::Parameter,
        variability: md::Variability::Fixed,
        initial: None,
        kind: md::VariableKind::Boolean(md::BooleanVariable {
            declared_type: None,
            start: Some(false),
        }),
        annotations: None,
    });
    let force_cmd_index = m.index_of("force_cmd").expect("force_cmd exists");
    let velocity_index = m.index_of("velocity").expect("velocity exists");
    m.derive_model_structure(|sv| match sv.name.as_str() {
        // Feedthrough: the voltage reads force_cmd (PI proportional path); with ideal = true the
        // force and current do too, and the voltage also reads the velocity (back-EMF).
        "force" | "current" => Some(vec![force_cmd_index]),
        "voltage" => Some(vec![force_cmd_index, velocity_index]),
        _ => None,
    });
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn model_description_is_valid_and_value_references_are_table_positions() {
        let md = model_description();
        assert_eq!(md.validate(), Ok(()));
        let xml = model_description::write(&md).unwrap();
        assert_eq!(model_description::read(&xml).unwrap(), md);
        for (i, v) in variables().iter().enumerate() {
            let sv = md.variables().iter().find(|s| s.name == v.name).unwrap();
            assert_eq!(sv.value_reference as usize, i, "{}", v.name);
        }
        assert!(variables().len() <= IDEAL_VR as usize);
    }
}
