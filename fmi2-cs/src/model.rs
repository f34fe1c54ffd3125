//! What an FMU model provides to the wrapper, and the log categories every FMU of the project
//! declares.

use model_description as md;

/// The log categories the wrapper reports under (FMI 2.0 section 2.2.4); errors are always
/// reported. The index order is fixed: warning, error, fatal, all.
pub const LOG_CATEGORIES: [(&str, &str); 4] = [
    ("logStatusWarning", "Calls that return fmi2Warning"),
    (
        "logStatusError",
        "Calls that return fmi2Error (always reported)",
    ),
    (
        "logStatusFatal",
        "Calls that return fmi2Fatal (always reported)",
    ),
    ("logAll", "Every call: function name and arguments"),
];

/// `<LogCategories>` of a modelDescription.xml, from [`LOG_CATEGORIES`].
pub fn log_categories() -> md::LogCategories {
    md::LogCategories {
        categories: LOG_CATEGORIES
            .iter()
            .map(|(name, description)| md::Category {
                name: (*name).into(),
                description: Some((*description).into()),
            })
            .collect(),
    }
}

/// `<CoSimulation>` of a modelDescription.xml: the capabilities the wrapper implements
/// (variable communication steps, FMU state get/set and serialization; the memory-management
/// callbacks are not used).
pub fn co_simulation(model_identifier: &str) -> md::CoSimulation {
    md::CoSimulation {
        model_identifier: model_identifier.into(),
        can_handle_variable_communication_step_size: true,
        can_not_use_memory_management_functions: true,
        can_get_and_set_fmu_state: true,
        can_serialize_fmu_state: true,
        ..Default::default()
    }
}

/// When a variable is set (the FMI set functions are legal before, during and after
/// initialization; parameters of variability `fixed` only before `fmi2ExitInitializationMode`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Instantiated,
    Initialization,
    Stepping,
}

impl Phase {
    /// Whether a `fixed` parameter may still change.
    pub fn before_stepping(self) -> bool {
        self != Phase::Stepping
    }
}

/// A Co-Simulation model: everything the generic FMI functions need. Errors are messages; the
/// wrapper logs them (prefixed with the FMI function) and returns fmi2Error.
pub trait Model: Sized {
    /// The complete dynamic state (restoring it reproduces a trajectory bit for bit).
    type State: Clone;

    /// fmi2Instantiate: the model for `fmuResourceLocation` (NULL or not UTF-8: `None`),
    /// checking the importer's GUID.
    fn instantiate(resource_location: Option<&str>, guid: &str) -> Result<Self, String>;
    /// One line for the instantiation trace.
    fn describe(&self) -> String;

    fn state(&self) -> &Self::State;
    /// Replaces the state (fmi2SetFMUstate, fmi2Reset); refuses a state of another shape.
    fn set_state(&mut self, state: &Self::State) -> Result<(), String>;
    /// The body of a serialized FMU state.
    fn state_to_bytes(&self, state: &Self::State) -> Vec<u8>;
    fn state_from_bytes(&self, bytes: &[u8]) -> Result<Self::State, String>;

    /// fmi2SetupExperiment: back to rest at `start_time_s`, inputs and parameters kept.
    fn restart_at(&mut self, start_time_s: f64);
    /// The current communication point.
    fn time_s(&self) -> f64;
    /// How far `currentCommunicationPoint` may be from [`Model::time_s`] (master rounding).
    fn time_tolerance_s(&self) -> f64;
    /// The largest communication step one fmi2DoStep accepts (the work of a step grows with its
    /// size; a larger one is refused with fmi2Error before any work). Default: unbounded.
    fn max_step_size_s(&self) -> f64 {
        f64::INFINITY
    }
    /// Why [`Model::max_step_size_s`] is what it is (quoted in the refusal).
    fn max_step_reason(&self) -> String {
        String::new()
    }
    /// Advances to `t_end_s` (> current time) with the inputs held.
    fn do_step(&mut self, t_end_s: f64) -> Result<(), String>;

    fn get_real(&mut self, vr: u32) -> Result<f64, String>;
    fn set_real(&mut self, vr: u32, value: f64, phase: Phase) -> Result<(), String>;
    /// Models without Boolean variables keep the default (every reference is unknown).
    fn get_boolean(&mut self, vr: u32) -> Result<bool, String> {
        Err(format!("unknown Boolean value reference {vr}"))
    }
    fn set_boolean(&mut self, vr: u32, _value: bool, _phase: Phase) -> Result<(), String> {
        Err(format!("unknown Boolean value reference {vr}"))
    }
}

/// SI units the project's FMUs use, as exponents of (kg, m, s, A, rad).
const SI_UNITS: [(&str, [i32; 5]); 11] = [
    ("m", [0, 1, 0, 0, 0]),
    ("rad", [0, 0, 0, 0, 1]),
    ("N", [1, 1, -2, 0, 0]),
    ("m/s", [0, 1, -1, 0, 0]),
    ("s", [0, 0, 1, 0, 0]),
    ("Hz", [0, 0, -1, 0, 0]),
    ("A", [0, 0, 0, 1, 0]),
    ("V", [1, 2, -3, -1, 0]),
    ("Ohm", [1, 2, -3, -2, 0]),
    ("H", [1, 2, -2, -2, 0]),
    ("N/A", [1, 1, -2, -1, 0]),
];

/// `<UnitDefinitions>` with the SI definitions of `names` (each one of the project's units;
/// an unknown name is a programming error).
pub fn unit_definitions(names: &[&str]) -> md::UnitDefinitions {
    let units = names
        .iter()
        .map(|name| {
            let (_, [kg, m, s, a, rad]) = SI_UNITS
                .iter()
                .find(|(n, _)| n == name)
                .unwrap_or_else(|| panic!("unit {name:?} is not in fmi2_cs::SI_UNITS"));
            md::Unit {
                name: (*name).into(),
                base_unit: Some(md::BaseUnit {
                    kg: *kg,
                    m: *m,
                    s: *s,
                    a: *a,
                    rad: *rad,
                    ..Default::default()
                }),
                display_units: vec![],
            }
        })
        .collect();
    md::UnitDefinitions { units }
}
