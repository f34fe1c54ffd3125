//! The FMU's variable table, built from a design point. It is the single source of the variable
//! names, value references, units and causalities: [`model_description()`] (what the exporter writes)
//! and the binary's `fmi2Get*/fmi2Set*` (what the value references mean) both read it.

use design_point::DesignPoint;
use model_description as md;

/// `CoSimulation/@modelIdentifier`: one generic binary serves every design point (the design is
/// `resources/design.json`), so the identifier is constant and the binary is `stage.so`.
pub const MODEL_IDENTIFIER: &str = "stage";

/// File name of the design point inside the FMU's `resources/` folder.
pub const DESIGN_FILE: &str = "design.json";

/// The rigid-body channels that get setpoint inputs and physical position/error outputs, with
/// their unit. A channel with another name is a flexible-mode channel (setpoint 0, `q_flex`).
pub const RIGID_CHANNELS: [(&str, &str); 3] = [("z", "m"), ("theta_x", "rad"), ("theta_y", "rad")];

/// The log categories the binary declares (the wrapper's, FMI 2.0 section 2.2.4).
pub use fmi2_cs::LOG_CATEGORIES;

/// What a Real variable stands for; indices are into the design point's arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// Setpoint of channel `channels[i]` (physical unit), input.
    Setpoint(usize),
    /// External force added to actuator i (N), input.
    ForceExt(usize),
    /// Decoupled physical position of channel i: (T_y y)_i * to_physical, output.
    Position(usize),
    /// Channel coordinate (T_y y)_i of a flexible-mode channel i, output.
    QFlex(usize),
    /// Sensor reading i (m), output.
    Sensor(usize),
    /// Force command to actuator i (N), output.
    ForceCmd(usize),
    /// setpoint - position of channel i (physical unit), output.
    Error(usize),
    /// Vertical velocity at actuator i, `sum_k b[k][i] q_k'` (m/s), output: the back-EMF input of
    /// a motor model driving the stage through `force_ext`.
    Velocity(usize),
}

/// One Real variable; its value reference is its position in [`Variables::real`].
#[derive(Debug, Clone, PartialEq)]
pub struct RealVariable {
    pub name: String,
    pub role: Role,
    pub unit: Option<&'static str>,
    pub description: String,
}

impl RealVariable {
    pub fn is_input(&self) -> bool {
        matches!(self.role, Role::Setpoint(_) | Role::ForceExt(_))
    }
}

/// All variables of the FMU of one design point.
#[derive(Debug, Clone, PartialEq)]
pub struct Variables {
    /// Real variables; index = value reference. Inputs first, then outputs.
    pub real: Vec<RealVariable>,
    /// Value reference of the Boolean parameter `internal_actuation`.
    pub internal_actuation_vr: u32,
}

impl Variables {
    /// The value reference of the Real variable named `name`.
    pub fn real_vr(&self, name: &str) -> Option<u32> {
        let i = self.real.iter().position(|v| v.name == name)?;
        u32::try_from(i).ok()
    }
}

/// The index of the channel named `name`, if any.
fn channel_named(dp: &DesignPoint, name: &str) -> Option<usize> {
    dp.channels.iter().position(|c| c.name == name)
}

/// Whether channel `i` is one of the rigid-body channels of [`RIGID_CHANNELS`].
pub fn is_rigid_channel(dp: &DesignPoint, i: usize) -> bool {
    RIGID_CHANNELS
        .iter()
        .any(|(name, _)| dp.channels[i].name == *name)
}

/// The variable table of `dp` (assumed validated).
pub fn variables(dp: &DesignPoint) -> Variables {
    let rigid: Vec<(usize, &str, &str)> = RIGID_CHANNELS
        .iter()
        .filter_map(|&(name, unit)| Some((channel_named(dp, name)?, name, unit)))
        .collect();
    let flexible: Vec<usize> = (0..dp.n_channels())
        .filter(|&i| !is_rigid_channel(dp, i))
        .collect();
    let mut real = Vec::new();
    let mut push = |name: String, role, unit, description: String| {
        real.push(RealVariable {
            name,
            role,
            unit,
            description,
        })
    };
    for &(ch, name, unit) in &rigid {
        push(
            format!("setpoint.{name}"),
            Role::Setpoint(ch),
            Some(unit),
            format!("Position setpoint of the {name} channel"),
        );
    }
    for j in 0..dp.n_actuators() {
        push(
            format!("force_ext[{}]", j + 1),
            Role::ForceExt(j),
            Some("N"),
            format!("External force added to actuator {}", j + 1),
        );
    }
    for &(ch, name, unit) in &rigid {
        push(
            format!("position.{name}"),
            Role::Position(ch),
            Some(unit),
            format!("Decoupled {name} position (channel coordinate * to_physical)"),
        );
    }
    for (k, &ch) in flexible.iter().enumerate() {
        let description = format!(
            "Channel coordinate of the controlled flexible mode {:?} (channel {:?}, modal units)",
            dp.modes[dp.channels[ch].mode].label, dp.channels[ch].name
        );
        push(
            format!("q_flex[{}]", k + 1),
            Role::QFlex(ch),
            None,
            description,
        );
    }
    for i in 0..dp.n_sensors() {
        push(
            format!("sensor[{}]", i + 1),
            Role::Sensor(i),
            Some("m"),
            format!("Vertical displacement at sensor {}", i + 1),
        );
    }
    for j in 0..dp.n_actuators() {
        push(
            format!("force_cmd[{}]", j + 1),
            Role::ForceCmd(j),
            Some("N"),
            format!("Force command of the controllers to actuator {}", j + 1),
        );
    }
    for &(ch, name, unit) in &rigid {
        push(
            format!("error.{name}"),
            Role::Error(ch),
            Some(unit),
            format!("Control error setpoint.{name} - position.{name}"),
        );
    }
    for j in 0..dp.n_actuators() {
        push(
            format!("velocity[{}]", j + 1),
            Role::Velocity(j),
            Some("m/s"),
            format!("Vertical velocity of the stage at actuator {}", j + 1),
        );
    }
    let internal_actuation_vr = u32::try_from(real.len()).expect("few variables");
    Variables {
        real,
        internal_actuation_vr,
    }
}

/// A GUID derived from the design content: FNV-1a (128 bit) of the canonical (compact) JSON,
/// formatted like a UUID. Equal designs give equal GUIDs; the FMU checks it against the file.
pub fn guid(dp: &DesignPoint) -> String {
    let json = serde_json::to_string(dp).expect("a design point always serializes");
    let h = fnv1a_128(json.as_bytes());
    let hex = format!("{h:032x}");
    format!(
        "{{{}-{}-{}-{}-{}}}",
        &hex[0..8],
        &hex[8..12],
        &hex[12..16],
        &hex[16..20],
        &hex[20..32]
    )
}

fn fnv1a_128(bytes: &[u8]) -> u128 {
    const OFFSET: u128 = 0x6c62272e07bb014262b821756295c58d;
    const PRIME: u128 = 0x0000000001000000000000000000013b;
    bytes
        .iter()
        .fold(OFFSET, |h, &b| (h ^ u128::from(b)).wrapping_mul(PRIME))
}

/// The modelDescription.xml of the FMU of `dp` (assumed validated): variables from [`variables`],
/// units m/rad/N, log categories, CoSimulation capabilities of the `fmu-stage` binary.
pub fn model_description(dp: &DesignPoint) -> md::ModelDescription {
    let vars = variables(dp);
    let model_name = if dp.name.is_empty() {
        MODEL_IDENTIFIER
    } else {
        &dp.name
    };
    let mut m = md::ModelDescription::new(model_name, &guid(dp));
    m.description = Some(format!(
        "Stage design point {:?}: {} modes, {} actuators, {} sensors, {} digital channel controllers at {} Hz",
        dp.name,
        dp.n_modes(),
        dp.n_actuators(),
        dp.n_sensors(),
        dp.n_channels(),
        1.0 / dp.sample_time_s
    ));
    m.generation_tool = Some(format!("fmu-stage {}", env!("CARGO_PKG_VERSION")));
    m.co_simulation = Some(fmi2_cs::co_simulation(MODEL_IDENTIFIER));
    m.unit_definitions = Some(fmi2_cs::unit_definitions(&["m", "rad", "N", "m/s"]));
    m.log_categories = Some(fmi2_cs::log_categories());
    m.default_experiment = Some(md::DefaultExperiment {
        start_time: Some(0.0),
        stop_time: Some(0.1),
        tolerance: None,
        step_size: Some(dp.sample_time_s),
    });
    m.model_variables.variables = vars
        .real
        .iter()
        .zip(0..)
        .map(|(v, vr)| scalar_real(v, vr))
        .collect();
    m.model_variables.variables.push(md::ScalarVariable {
        name: "internal_actuation".into(),
        value_reference: vars.internal_actuation_vr,
        description: Some(
            "true: the controllers' force commands drive the plant; false: only force_ext does"
                .into(),
        ),
        causality: md::Causality::Parameter,
        variability: md::Variability::Fixed,
        initial: None,
        kind: md::VariableKind::Boolean(md::BooleanVariable {
            declared_type: None,
            start: Some(true),
        }),
        annotations: None,
    });
    let index_of = |role: Role| {
        vars.real
            .iter()
            .position(|v| v.role == role)
            .map(|i| i as u32 + 1)
    };
    m.derive_model_structure(|sv| {
        let role = vars.real.iter().find(|v| v.name == sv.name)?.role;
        // Direct feedthrough (CS: dependencies on inputs): the error reads its setpoint; at a
        // controller sample instant the force command reads every setpoint (Tustin feedthrough).
        Some(match role {
            Role::Error(ch) => index_of(Role::Setpoint(ch)).into_iter().collect(),
            Role::ForceCmd(_) => vars
                .real
                .iter()
                .filter(|v| matches!(v.role, Role::Setpoint(_)))
                .filter_map(|v| index_of(v.role))
                .collect(),
            _ => vec![],
        })
    });
    m
}

fn scalar_real(v: &RealVariable, vr: u32) -> md::ScalarVariable {
    let input = v.is_input();
    md::ScalarVariable {
        name: v.name.clone(),
        value_reference: vr,
        description: Some(v.description.clone()),
        causality: if input {
            md::Causality::Input
        } else {
            md::Causality::Output
        },
        variability: md::Variability::Continuous,
        initial: None,
        kind: md::VariableKind::Real(md::RealVariable {
            unit: v.unit.map(Into::into),
            start: input.then_some(0.0),
            ..Default::default()
        }),
        annotations: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use design_point::{Channel, Controller, Mode, Point, Provenance, SCHEMA};

    /// One rigid z mode and one flexible mode, two actuators/sensors; channels z and q1.
    fn small() -> DesignPoint {
        let ctrl = Controller {
            kp: 1e5,
            wi_rad_s: 50.0,
            wd_rad_s: 200.0,
            wlp_rad_s: 2000.0,
            zlp: 0.7,
        };
        let mode = |label: &str, w: f64| Mode {
            label: label.into(),
            omega_rad_s: w,
            zeta: 0.01,
            controlled: true,
        };
        let point = |x| Point { x_m: x, y_m: 0.0 };
        DesignPoint {
            schema: SCHEMA.into(),
            name: "small".into(),
            modes: vec![mode("z", 0.0), mode("flex1", 2000.0)],
            actuators: vec![point(-0.1), point(0.1)],
            sensors: vec![point(-0.1), point(0.1)],
            b: vec![vec![0.7, 0.7], vec![1.0, -1.0]],
            c: vec![vec![0.7, 1.0], vec![0.7, -1.0]],
            t_u: vec![vec![0.7, 0.5], vec![0.7, -0.5]],
            t_y: vec![vec![0.7, 0.7], vec![0.5, -0.5]],
            channels: vec![
                Channel {
                    name: "z".into(),
                    mode: 0,
                    to_physical: 0.7,
                    controller: ctrl,
                },
                Channel {
                    name: "q1".into(),
                    mode: 1,
                    to_physical: 1.0,
                    controller: ctrl,
                },
            ],
            sample_time_s: 5e-5,
            provenance: Provenance::default(),
        }
    }

    #[test]
    fn variables_follow_the_structured_naming_of_the_spec() {
        let names: Vec<String> = variables(&small())
            .real
            .into_iter()
            .map(|v| v.name)
            .collect();
        let expected = [
            "setpoint.z",
            "force_ext[1]",
            "force_ext[2]",
            "position.z",
            "q_flex[1]",
            "sensor[1]",
            "sensor[2]",
            "force_cmd[1]",
            "force_cmd[2]",
            "error.z",
            "velocity[1]",
            "velocity[2]",
        ];
        assert_eq!(names, expected);
    }

    #[test]
    fn generated_model_description_is_valid_and_round_trips() {
        let dp = small();
        dp.validate().unwrap();
        let md = model_description(&dp);
        assert_eq!(md.validate(), Ok(()));
        let xml = model_description::write(&md).unwrap();
        assert_eq!(model_description::read(&xml).unwrap(), md);
        // Value references in the XML are the binary's: Real vr = table position.
        let vars = variables(&dp);
        for (i, v) in vars.real.iter().enumerate() {
            let sv = md.variables().iter().find(|s| s.name == v.name).unwrap();
            assert_eq!(sv.value_reference as usize, i);
        }
        let ia = md
            .variables()
            .iter()
            .find(|s| s.name == "internal_actuation")
            .unwrap();
        assert_eq!(ia.value_reference, vars.internal_actuation_vr);
        // error.z depends on setpoint.z (index 1) only; sensors on no input.
        let dependencies = |name: &str| {
            let index = md.index_of(name).unwrap();
            let u = md
                .model_structure
                .outputs
                .unknowns
                .iter()
                .find(|u| u.index == index)
                .unwrap();
            u.dependencies.clone()
        };
        assert_eq!(dependencies("error.z"), Some(vec![1]));
        assert_eq!(dependencies("force_cmd[2]"), Some(vec![1]));
        assert_eq!(dependencies("sensor[1]"), Some(vec![]));
    }

    #[test]
    fn guid_is_a_stable_function_of_the_content() {
        let dp = small();
        let g = guid(&dp);
        assert_eq!(g.len(), 38);
        assert!(g.starts_with('{') && g.ends_with('}') && g.matches('-').count() == 4);
        // Through JSON and back (what the FMU does with resources/design.json): same GUID.
        assert_eq!(guid(&DesignPoint::from_json(&dp.to_json()).unwrap()), g);
        let mut other = dp.clone();
        other.channels[0].controller.kp *= 1.0 + f64::EPSILON;
        assert_ne!(
            guid(&other),
            g,
            "a one-ulp change of a gain is a different design"
        );
    }

    #[test]
    fn duplicate_channel_names_are_rejected() {
        // Two channels named "z" would give two variables "setpoint.z".
        let mut dp = small();
        dp.channels[1].name = "z".into();
        let err = dp.validate().unwrap_err().to_string();
        assert!(err.contains("channels[1].name \"z\""), "{err}");
    }
}
