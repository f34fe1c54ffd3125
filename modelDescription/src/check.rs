//! Semantic checks of an FMI 2.0 model description (FMI 2.0.4 standard, section 2.2): the legal
//! causality x variability x initial combinations (section 2.2.7, both tables), start-value rules,
//! unique names and value references, units and declared types, ModelStructure (section 2.2.8),
//! variable naming (section 2.2.9). The same set fmpy's `validate_fmu` enforces, plus index and
//! ordering checks fmpy leaves to its XML schema.

use crate::naming::is_structured_name;
use crate::types::*;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt;

/// One violation; `variable` names the ScalarVariable it concerns (if any).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    pub variable: Option<String>,
    pub message: String,
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.variable {
            Some(name) => write!(f, "variable \"{name}\": {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

/// Every problem found in a model description.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ValidationError(pub Vec<Problem>);

impl fmt::Display for ValidationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "invalid modelDescription.xml ({} problems):",
            self.0.len()
        )?;
        for p in &self.0 {
            writeln!(f, "  - {p}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ValidationError {}

impl ModelDescription {
    /// All problems of this description; empty when it is valid.
    pub fn problems(&self) -> Vec<Problem> {
        let mut found = Problems::default();
        check_header(self, &mut found);
        check_names_and_references(self, &mut found);
        let units = unit_names(self);
        let types = declared_types(self);
        for v in self.variables() {
            check_variable(v, &units, &types, &mut found);
        }
        check_model_structure(self, &mut found);
        found.0
    }

    /// `Ok` when [`ModelDescription::problems`] finds nothing.
    pub fn validate(&self) -> Result<(), ValidationError> {
        let problems = self.problems();
        if problems.is_empty() {
            Ok(())
        } else {
            Err(ValidationError(problems))
        }
    }
}

#[derive(Default)]
struct Problems(Vec<Problem>);

impl Problems {
    fn general(&mut self, message: String) {
        self.0.push(Problem {
            variable: None,
            message,
        });
    }

    fn variable(&mut self, v: &ScalarVariable, message: String) {
        self.0.push(Problem {
            variable: Some(v.name.clone()),
            message,
        });
    }
}

fn check_header(md: &ModelDescription, found: &mut Problems) {
    if md.fmi_version != "2.0" {
        found.general(format!(
            "fmiVersion is {:?}, expected \"2.0\"",
            md.fmi_version
        ));
    }
    if md.model_name.is_empty() {
        found.general("modelName is empty".into());
    }
    if md.guid.is_empty() {
        found.general("guid is empty".into());
    }
    if let Some(cs) = &md.co_simulation {
        if !is_c_identifier(&cs.model_identifier) {
            found.general(format!(
                "CoSimulation modelIdentifier {:?} is not a valid C identifier (it names the binary and prefixes its functions)",
                cs.model_identifier
            ));
        }
    }
    if let Some(log) = &md.log_categories {
        let mut seen = BTreeSet::new();
        for c in &log.categories {
            if !seen.insert(c.name.as_str()) {
                found.general(format!("log category {:?} is declared twice", c.name));
            }
        }
    }
    if let Some(de) = &md.default_experiment {
        check_default_experiment(de, found);
    }
}

fn check_default_experiment(de: &DefaultExperiment, found: &mut Problems) {
    for (name, value) in [
        ("startTime", de.start_time),
        ("stopTime", de.stop_time),
        ("tolerance", de.tolerance),
        ("stepSize", de.step_size),
    ] {
        if value.is_some_and(|x| !x.is_finite()) {
            found.general(format!("DefaultExperiment {name} is not finite"));
        }
    }
    if let (Some(start), Some(stop)) = (de.start_time, de.stop_time) {
        if stop < start {
            found.general(format!(
                "DefaultExperiment stopTime {stop} is before startTime {start}"
            ));
        }
    }
    if de.step_size.is_some_and(|h| h <= 0.0) {
        found.general("DefaultExperiment stepSize must be positive".into());
    }
}

fn is_c_identifier(s: &str) -> bool {
    let mut chars = s.chars();
    chars
        .next()
        .is_some_and(|c| c == '_' || c.is_ascii_alphabetic())
        && chars.all(|c| c == '_' || c.is_ascii_alphanumeric())
}

/// Names unique (section 2.2.7), value references unique per base type, names legal for the
/// naming convention (section 2.2.9). Aliases (shared value references) are not supported.
fn check_names_and_references(md: &ModelDescription, found: &mut Problems) {
    let mut names: HashMap<&str, usize> = HashMap::new();
    let mut references: HashMap<(BaseType, u32), &str> = HashMap::new();
    for (i, v) in md.variables().iter().enumerate() {
        if let Some(first) = names.insert(v.name.as_str(), i + 1) {
            found.variable(
                v,
                format!(
                    "name is not unique (also variable {first}, index {} here)",
                    i + 1
                ),
            );
        }
        let key = (v.kind.base_type(), v.value_reference);
        if let Some(other) = references.get(&key) {
            found.variable(
                v,
                format!(
                    "valueReference {} of type {:?} is also used by variable \"{other}\"",
                    v.value_reference, key.0
                ),
            );
        } else {
            references.insert(key, &v.name);
        }
        match md.variable_naming_convention {
            NamingConvention::Structured if !is_structured_name(&v.name) => found.variable(
                v,
                "is not a legal name for variableNamingConvention=\"structured\" (e.g. a.b, x[1], der(x))"
                    .into(),
            ),
            NamingConvention::Flat if v.name.contains(['\r', '\n', '\t']) => found.variable(
                v,
                "name contains a carriage return, line feed or tab".into(),
            ),
            _ => {}
        }
        if v.name.is_empty() {
            found.variable(v, "name is empty".into());
        }
    }
}

fn unit_names(md: &ModelDescription) -> BTreeMap<&str, BTreeSet<&str>> {
    md.unit_definitions
        .iter()
        .flat_map(|u| &u.units)
        .map(|u| {
            let display = u.display_units.iter().map(|d| d.name.as_str()).collect();
            (u.name.as_str(), display)
        })
        .collect()
}

fn declared_types(md: &ModelDescription) -> BTreeMap<&str, &SimpleTypeKind> {
    md.type_definitions
        .iter()
        .flat_map(|t| &t.simple_types)
        .map(|t| (t.name.as_str(), &t.kind))
        .collect()
}

/// Section 2.2.7, first table: the legal causality x variability combinations.
fn is_legal_combination(causality: Causality, variability: Variability) -> bool {
    use Causality as C;
    use Variability as V;
    matches!(
        (causality, variability),
        (
            C::Parameter | C::CalculatedParameter | C::Local,
            V::Fixed | V::Tunable
        ) | (C::Input | C::Output | C::Local, V::Discrete | V::Continuous)
            | (C::Output | C::Local, V::Constant)
            | (C::Independent, V::Continuous)
    )
}

/// Section 2.2.7, second table: the `initial` values allowed for a legal combination
/// (empty: the attribute must be absent).
fn allowed_initials(causality: Causality, variability: Variability) -> &'static [Initial] {
    use Causality as C;
    use Initial::*;
    use Variability as V;
    match (causality, variability) {
        // A and B: constants and parameters are exact.
        (_, V::Constant) | (C::Parameter, _) => &[Exact],
        // C: calculated parameters and fixed/tunable locals.
        (C::CalculatedParameter, _) | (C::Local, V::Fixed | V::Tunable) => &[Approx, Calculated],
        // D: inputs and the independent variable have no initial.
        (C::Input | C::Independent, _) => &[],
        // E: discrete/continuous outputs and locals.
        _ => &[Exact, Approx, Calculated],
    }
}

/// The default `initial` of a combination (section 2.2.7, second table).
pub(crate) fn default_initial(causality: Causality, variability: Variability) -> Option<Initial> {
    match allowed_initials(causality, variability) {
        [] => None,
        [only] => Some(*only),
        _ => Some(Initial::Calculated),
    }
}

fn check_variable(
    v: &ScalarVariable,
    units: &BTreeMap<&str, BTreeSet<&str>>,
    types: &BTreeMap<&str, &SimpleTypeKind>,
    found: &mut Problems,
) {
    let (causality, variability) = (v.causality, v.variability);
    if !is_legal_combination(causality, variability) {
        found.variable(
            v,
            format!("the combination causality=\"{causality:?}\" and variability=\"{variability:?}\" is not allowed (FMI 2.0 section 2.2.7)"),
        );
        return;
    }
    if variability == Variability::Continuous && v.kind.base_type() != BaseType::Real {
        found.variable(
            v,
            "only Real variables can have variability=\"continuous\"".into(),
        );
    }
    let allowed = allowed_initials(causality, variability);
    if let Some(initial) = v.initial {
        if !allowed.contains(&initial) {
            found.variable(
                v,
                format!("initial=\"{initial:?}\" is not allowed for causality=\"{causality:?}\" and variability=\"{variability:?}\" (allowed: {allowed:?})"),
            );
        }
    }
    check_start(v, found);
    check_type(v, units, types, found);
}

/// Section 2.2.7, `start`: required when initial is exact/approx or the variable is an input,
/// forbidden when initial is calculated or the variable is independent.
fn check_start(v: &ScalarVariable, found: &mut Problems) {
    let initial = v.effective_initial();
    let required = matches!(initial, Some(Initial::Exact | Initial::Approx))
        || v.causality == Causality::Input;
    let forbidden = initial == Some(Initial::Calculated) || v.causality == Causality::Independent;
    match (v.kind.has_start(), required, forbidden) {
        (false, true, _) => found.variable(v, "has no start value (required for an input or initial exact/approx)".into()),
        (true, _, true) => found.variable(v, "has a start value, which is not allowed with initial=\"calculated\" or causality=\"independent\"".into()),
        _ => {}
    }
}

fn check_type(
    v: &ScalarVariable,
    units: &BTreeMap<&str, BTreeSet<&str>>,
    types: &BTreeMap<&str, &SimpleTypeKind>,
    found: &mut Problems,
) {
    if let Some(name) = v.kind.declared_type() {
        let matches_kind = match (types.get(name), &v.kind) {
            (None, _) => {
                found.variable(
                    v,
                    format!("declaredType \"{name}\" is not defined in TypeDefinitions"),
                );
                return;
            }
            (Some(SimpleTypeKind::Real(_)), VariableKind::Real(_))
            | (Some(SimpleTypeKind::Integer(_)), VariableKind::Integer(_))
            | (Some(SimpleTypeKind::Boolean(_)), VariableKind::Boolean(_))
            | (Some(SimpleTypeKind::String(_)), VariableKind::String(_))
            | (Some(SimpleTypeKind::Enumeration(_)), VariableKind::Enumeration(_)) => true,
            _ => false,
        };
        if !matches_kind {
            found.variable(v, format!("declaredType \"{name}\" is of a different type"));
        }
    }
    if let VariableKind::Real(real) = &v.kind {
        let declared_unit = real
            .declared_type
            .as_deref()
            .and_then(|t| match types.get(t) {
                Some(SimpleTypeKind::Real(r)) => r.unit.as_deref(),
                _ => None,
            });
        let unit = real.unit.as_deref().or(declared_unit);
        if let Some(unit) = unit {
            match units.get(unit) {
                None => found.variable(
                    v,
                    format!("unit \"{unit}\" is not defined in UnitDefinitions"),
                ),
                Some(display) => {
                    if let Some(d) = real
                        .display_unit
                        .as_deref()
                        .filter(|d| !display.contains(d))
                    {
                        found.variable(
                            v,
                            format!("displayUnit \"{d}\" is not defined for unit \"{unit}\""),
                        );
                    }
                }
            }
        }
        check_range(v, real.min, real.max, real.start, found);
    }
}

fn check_range(
    v: &ScalarVariable,
    min: Option<f64>,
    max: Option<f64>,
    start: Option<f64>,
    found: &mut Problems,
) {
    if let (Some(lo), Some(hi)) = (min, max) {
        if lo > hi {
            found.variable(v, format!("min {lo} is greater than max {hi}"));
        }
    }
    if let Some(s) = start {
        if min.is_some_and(|lo| s < lo) || max.is_some_and(|hi| s > hi) {
            found.variable(v, format!("start {s} is outside [min, max]"));
        }
    }
}

/// Section 2.2.8: the initial unknowns of a model (outputs with initial approx/calculated and
/// calculated parameters; continuous states are handled by the caller).
pub(crate) fn is_expected_initial_unknown(v: &ScalarVariable) -> bool {
    let approx_or_calculated = matches!(
        v.effective_initial(),
        Some(Initial::Approx | Initial::Calculated)
    );
    (v.causality == Causality::Output && approx_or_calculated)
        || v.causality == Causality::CalculatedParameter
}

fn check_model_structure(md: &ModelDescription, found: &mut Problems) {
    let ms = &md.model_structure;
    let n = md.variables().len();
    for (list, unknowns) in [
        ("Outputs", &ms.outputs),
        ("Derivatives", &ms.derivatives),
        ("InitialUnknowns", &ms.initial_unknowns),
    ] {
        check_unknowns(md, list, &unknowns.unknowns, n, found);
    }
    // Outputs: exactly the variables with causality="output", ascending, each once.
    let expected: Vec<u32> = indices_where(md, |v| v.causality == Causality::Output);
    let listed: Vec<u32> = ms.outputs.unknowns.iter().map(|u| u.index).collect();
    compare_lists(
        md,
        "Outputs",
        "causality=\"output\"",
        &expected,
        &listed,
        found,
    );
    // A `derivative` attribute names the (Real) state this variable is the derivative of.
    for v in md.variables() {
        if let VariableKind::Real(RealVariable {
            derivative: Some(state),
            ..
        }) = &v.kind
        {
            let is_real = |s: &ScalarVariable| matches!(s.kind, VariableKind::Real(_));
            if md
                .variable_at(*state)
                .is_none_or(|s| !is_real(s) || s.name == v.name)
            {
                found.variable(
                    v,
                    format!(
                        "derivative=\"{state}\" is not the 1-based index of another Real variable"
                    ),
                );
            }
        }
    }
    for u in &ms.derivatives.unknowns {
        match md.variable_at(u.index) {
            Some(v) if !matches!(&v.kind, VariableKind::Real(r) if r.derivative.is_some()) => found.variable(
                v,
                format!("is listed in ModelStructure/Derivatives (index {}) but has no \"derivative\" attribute", u.index),
            ),
            _ => {}
        }
    }
    let state_related: BTreeSet<u32> = ms
        .derivatives
        .unknowns
        .iter()
        .filter_map(|u| {
            let state = match &md.variable_at(u.index)?.kind {
                VariableKind::Real(r) => r.derivative,
                _ => None,
            };
            Some([Some(u.index), state])
        })
        .flatten()
        .flatten()
        .filter(|&i| {
            md.variable_at(i).is_some_and(|v| {
                matches!(
                    v.effective_initial(),
                    Some(Initial::Approx | Initial::Calculated)
                )
            })
        })
        .collect();
    let mut expected: BTreeSet<u32> = indices_where(md, is_expected_initial_unknown)
        .into_iter()
        .collect();
    expected.extend(state_related);
    let expected: Vec<u32> = expected.into_iter().collect();
    let listed: Vec<u32> = ms
        .initial_unknowns
        .unknowns
        .iter()
        .map(|u| u.index)
        .collect();
    compare_lists(
        md,
        "InitialUnknowns",
        "an initial unknown (output or state with initial approx/calculated, or calculatedParameter)",
        &expected,
        &listed,
        found,
    );
}

fn indices_where(md: &ModelDescription, keep: impl Fn(&ScalarVariable) -> bool) -> Vec<u32> {
    (1..)
        .zip(md.variables())
        .filter(|(_, v)| keep(v))
        .map(|(i, _)| i)
        .collect()
}

/// Index range, dependency ranges, dependenciesKind length, ascending order without repeats.
fn check_unknowns(
    md: &ModelDescription,
    list: &str,
    unknowns: &[Unknown],
    n: usize,
    found: &mut Problems,
) {
    let in_range = |i: u32| i >= 1 && (i as usize) <= n;
    for (k, u) in unknowns.iter().enumerate() {
        if !in_range(u.index) {
            found.general(format!(
                "ModelStructure/{list} entry {} has index {} outside 1..={n} (indices are 1-based)",
                k + 1,
                u.index
            ));
            continue;
        }
        let v = md.variable_at(u.index).expect("index checked");
        for &d in u.dependencies.iter().flatten() {
            if !in_range(d) {
                found.variable(
                    v,
                    format!("ModelStructure/{list}: dependency {d} is outside 1..={n}"),
                );
            } else if d == u.index {
                found.variable(v, format!("ModelStructure/{list}: depends on itself"));
            }
        }
        match (&u.dependencies, &u.dependencies_kind) {
            (None, Some(_)) => found.variable(
                v,
                format!("ModelStructure/{list}: dependenciesKind without dependencies"),
            ),
            (Some(d), Some(kind)) if d.len() != kind.len() => found.variable(
                v,
                format!(
                    "ModelStructure/{list}: {} dependencies but {} dependenciesKind",
                    d.len(),
                    kind.len()
                ),
            ),
            _ => {}
        }
        if k > 0 && unknowns[k - 1].index >= u.index {
            found.variable(v, format!("ModelStructure/{list}: entries are not in ascending index order without repeats"));
        }
    }
}

fn compare_lists(
    md: &ModelDescription,
    list: &str,
    what: &str,
    expected: &[u32],
    listed: &[u32],
    found: &mut Problems,
) {
    let listed_set: BTreeSet<u32> = listed.iter().copied().collect();
    let expected_set: BTreeSet<u32> = expected.iter().copied().collect();
    for i in expected_set.difference(&listed_set) {
        let v = md
            .variable_at(*i)
            .expect("expected indices come from the variable list");
        found.variable(
            v,
            format!("is {what} but is missing from ModelStructure/{list}"),
        );
    }
    for i in listed_set.difference(&expected_set) {
        if let Some(v) = md.variable_at(*i) {
            found.variable(
                v,
                format!("is listed in ModelStructure/{list} (index {i}) but is not {what}"),
            );
        }
    }
}
