//! Semantic checks of an FMI 2.0 model description (FMI 2.0.4 standard, section 2.2): the legal
//! causality x variability x initial combinations (section 2.2.7, both tables), start-value rules,
//! unique names and value references, units and declared types, ModelStructure (section 2.2.8),
//! variable naming (section 2.2.9). The same set fmpy's `validate_fmu` enforces, plus index and
//! ordering checks fmpy leaves to its XML schema.
//!
//! Every finding names its [`Rule`], and every rule has a [`Severity`]: an *error* makes a run
//! impossible or unsafe (the importer could call the wrong variable or a binary outside the
//! archive), a *warning* is a conformance gap a master can run through (fmpy's `simulate_fmu`
//! runs such FMUs too and reports the gaps only in `fmpy validate`).

use crate::naming::is_structured_name;
use crate::types::*;
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::fmt;

/// How bad a finding is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Severity {
    /// A conformance gap a master can run through.
    Warning,
    /// A run is impossible or unsafe.
    Error,
}

impl fmt::Display for Severity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Severity::Warning => "warning",
            Severity::Error => "error",
        })
    }
}

macro_rules! rules {
    ($($rule:ident = $name:literal, $severity:ident, $doc:literal;)*) => {
        /// The rule a finding breaks; [`Rule::name`] is what reports show.
        #[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
        pub enum Rule {
            $(#[doc = $doc] $rule,)*
        }

        impl Rule {
            /// Every rule, in report order.
            pub const ALL: &'static [Rule] = &[$(Rule::$rule),*];

            /// The rule's name in reports (kebab-case, stable).
            pub fn name(self) -> &'static str {
                match self { $(Rule::$rule => $name,)* }
            }

            pub fn severity(self) -> Severity {
                match self { $(Rule::$rule => Severity::$severity,)* }
            }

            /// One sentence saying what the rule requires.
            pub fn description(self) -> &'static str {
                match self { $(Rule::$rule => $doc,)* }
            }
        }
    };
}

rules! {
    FmiVersion = "fmi-version", Error, "fmiVersion is \"2.0\" (the only version this importer speaks).";
    CoSimulation = "co-simulation", Error, "a CoSimulation element exists (the tool runs FMI 2.0 Co-Simulation only).";
    ModelIdentifier = "model-identifier", Error, "the CoSimulation modelIdentifier is a C identifier (it names the binary file and prefixes its functions).";
    NameUnique = "name-unique", Error, "variable names are unique (variables are connected and set by name).";
    ValueReferenceUnique = "value-reference-unique", Error, "value references are unique per base type (aliases are not supported: a shared reference would read or write another variable).";
    ModelName = "model-name", Warning, "modelName is not empty.";
    Guid = "guid", Warning, "guid is not empty.";
    LogCategoryUnique = "log-category-unique", Warning, "log categories are declared once.";
    DefaultExperiment = "default-experiment", Warning, "DefaultExperiment values are finite, stopTime >= startTime, stepSize > 0.";
    NameEmpty = "name-empty", Warning, "variable names are not empty.";
    NamingConvention = "naming-convention", Warning, "names follow variableNamingConvention (section 2.2.9).";
    CausalityVariability = "causality-variability", Warning, "the causality x variability combination is legal (section 2.2.7, first table).";
    ContinuousReal = "continuous-real", Warning, "only Real variables have variability=\"continuous\".";
    InitialAllowed = "initial-allowed", Warning, "initial is allowed for the causality and variability (section 2.2.7, second table).";
    StartRequired = "start-required", Warning, "inputs and variables with initial exact/approx have a start value.";
    StartForbidden = "start-forbidden", Warning, "variables with initial calculated and the independent variable have no start value.";
    DeclaredType = "declared-type", Warning, "a declaredType is defined in TypeDefinitions and of the variable's type.";
    UnitDefined = "unit-defined", Warning, "a unit is defined in UnitDefinitions.";
    DisplayUnitDefined = "display-unit-defined", Warning, "a displayUnit is defined for the variable's unit.";
    MinMax = "min-max", Warning, "min <= max.";
    StartInRange = "start-in-range", Warning, "the start value lies in [min, max].";
    Derivative = "derivative", Warning, "a derivative attribute is the 1-based index of another Real variable.";
    StructureIndex = "structure-index", Warning, "ModelStructure indices and dependencies are 1-based variable indices, not the variable itself.";
    StructureDependencies = "structure-dependencies", Warning, "dependenciesKind comes with dependencies, one per dependency.";
    StructureOrder = "structure-order", Warning, "ModelStructure lists are in ascending index order without repeats.";
    OutputsListed = "outputs-listed", Warning, "ModelStructure/Outputs lists exactly the outputs (section 2.2.8).";
    DerivativesListed = "derivatives-listed", Warning, "ModelStructure/Derivatives lists only variables with a derivative attribute.";
    InitialUnknownsListed = "initial-unknowns-listed", Warning, "ModelStructure/InitialUnknowns lists exactly the initial unknowns (section 2.2.8).";
}

/// One finding: the rule broken, the ScalarVariable it concerns (if any), what is wrong.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Problem {
    pub rule: Rule,
    pub variable: Option<String>,
    pub message: String,
}

impl Problem {
    pub fn severity(&self) -> Severity {
        self.rule.severity()
    }
}

impl fmt::Display for Problem {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} [{}]: ", self.severity(), self.rule.name())?;
        match &self.variable {
            Some(name) => write!(f, "variable \"{name}\": {}", self.message),
            None => f.write_str(&self.message),
        }
    }
}

/// The problems that make a model description unacceptable (errors first, then warnings).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ValidationError(pub Vec<Problem>);

fn plural(n: usize, word: &str) -> String {
    format!("{n} {word}{}", if n == 1 { "" } else { "s" })
}

impl fmt::Display for ValidationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let errors = self
            .0
            .iter()
            .filter(|p| p.severity() == Severity::Error)
            .count();
        writeln!(
            f,
            "modelDescription.xml has {} and {}:",
            plural(errors, "error"),
            plural(self.0.len() - errors, "warning")
        )?;
        for p in &self.0 {
            writeln!(f, "  - {p}")?;
        }
        Ok(())
    }
}

impl std::error::Error for ValidationError {}

impl ModelDescription {
    /// All problems of this description, errors first; empty when it is valid.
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
        // Stable: within a severity, the order the checks found them in.
        found.0.sort_by_key(|p| std::cmp::Reverse(p.severity()));
        found.0
    }

    /// The conformance check (`validate-fmu`): `Ok` only when there is no problem at all.
    pub fn validate(&self) -> Result<(), ValidationError> {
        let problems = self.problems();
        if problems.is_empty() {
            Ok(())
        } else {
            Err(ValidationError(problems))
        }
    }

    /// The check before a run: the warnings when there is no error (none at all with `strict`),
    /// else every problem.
    pub fn validate_for_run(&self, strict: bool) -> Result<Vec<Problem>, ValidationError> {
        let problems = self.problems();
        let refused = problems
            .iter()
            .any(|p| strict || p.severity() == Severity::Error);
        if refused {
            Err(ValidationError(problems))
        } else {
            Ok(problems)
        }
    }
}

#[derive(Default)]
struct Problems(Vec<Problem>);

impl Problems {
    fn general(&mut self, rule: Rule, message: String) {
        self.0.push(Problem {
            rule,
            variable: None,
            message,
        });
    }

    fn variable(&mut self, rule: Rule, v: &ScalarVariable, message: String) {
        self.0.push(Problem {
            rule,
            variable: Some(v.name.clone()),
            message,
        });
    }
}

fn check_header(md: &ModelDescription, found: &mut Problems) {
    if md.fmi_version != "2.0" {
        found.general(
            Rule::FmiVersion,
            format!("fmiVersion is {:?}, expected \"2.0\"", md.fmi_version),
        );
    }
    if md.model_name.is_empty() {
        found.general(Rule::ModelName, "modelName is empty".into());
    }
    if md.guid.is_empty() {
        found.general(Rule::Guid, "guid is empty".into());
    }
    match &md.co_simulation {
        None => found.general(
            Rule::CoSimulation,
            "no CoSimulation element (FMI 2.0 Co-Simulation required)".into(),
        ),
        Some(cs) if !is_c_identifier(&cs.model_identifier) => found.general(
            Rule::ModelIdentifier,
            format!(
                "CoSimulation modelIdentifier {:?} is not a valid C identifier (it names the binary and prefixes its functions)",
                cs.model_identifier
            ),
        ),
        Some(_) => {}
    }
    if let Some(log) = &md.log_categories {
        let mut seen = BTreeSet::new();
        for c in &log.categories {
            if !seen.insert(c.name.as_str()) {
                found.general(
                    Rule::LogCategoryUnique,
                    format!("log category {:?} is declared twice", c.name),
                );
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
            found.general(
                Rule::DefaultExperiment,
                format!("DefaultExperiment {name} is not finite"),
            );
        }
    }
    if let (Some(start), Some(stop)) = (de.start_time, de.stop_time) {
        if stop < start {
            found.general(
                Rule::DefaultExperiment,
                format!("DefaultExperiment stopTime {stop} is before startTime {start}"),
            );
        }
    }
    if de.step_size.is_some_and(|h| h <= 0.0) {
        found.general(
            Rule::DefaultExperiment,
            "DefaultExperiment stepSize must be positive".into(),
        );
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
                Rule::NameUnique,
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
                Rule::ValueReferenceUnique,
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
                Rule::NamingConvention,
                v,
                "is not a legal name for variableNamingConvention=\"structured\" (e.g. a.b, x[1], der(x))"
                    .into(),
            ),
            NamingConvention::Flat if v.name.contains(['\r', '\n', '\t']) => found.variable(
                Rule::NamingConvention,
                v,
                "name contains a carriage return, line feed or tab".into(),
            ),
            _ => {}
        }
        if v.name.is_empty() {
            found.variable(Rule::NameEmpty, v, "name is empty".into());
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
                Rule::CausalityVariability,
            v,
            format!("the combination causality=\"{causality:?}\" and variability=\"{variability:?}\" is not allowed (FMI 2.0 section 2.2.7)"),
        );
        return;
    }
    if variability == Variability::Continuous && v.kind.base_type() != BaseType::Real {
        found.variable(
            Rule::ContinuousReal,
            v,
            "only Real variables can have variability=\"continuous\"".into(),
        );
    }
    let allowed = allowed_initials(causality, variability);
    if let Some(initial) = v.initial {
        if !allowed.contains(&initial) {
            found.variable(
                Rule::InitialAllowed,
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
        (false, true, _) => found.variable(Rule::StartRequired, v, "has no start value (required for an input or initial exact/approx)".into()),
        (true, _, true) => found.variable(Rule::StartForbidden, v, "has a start value, which is not allowed with initial=\"calculated\" or causality=\"independent\"".into()),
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
                    Rule::DeclaredType,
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
            found.variable(
                Rule::DeclaredType,
                v,
                format!("declaredType \"{name}\" is of a different type"),
            );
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
                    Rule::UnitDefined,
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
                            Rule::DisplayUnitDefined,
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
            found.variable(
                Rule::MinMax,
                v,
                format!("min {lo} is greater than max {hi}"),
            );
        }
    }
    if let Some(s) = start {
        if min.is_some_and(|lo| s < lo) || max.is_some_and(|hi| s > hi) {
            found.variable(
                Rule::StartInRange,
                v,
                format!("start {s} is outside [min, max]"),
            );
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
        Rule::OutputsListed,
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
                    Rule::Derivative,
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
                Rule::DerivativesListed,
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
        Rule::InitialUnknownsListed,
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
            found.general(
                Rule::StructureIndex,
                format!(
                "ModelStructure/{list} entry {} has index {} outside 1..={n} (indices are 1-based)",
                k + 1,
                u.index
            ),
            );
            continue;
        }
        let v = md.variable_at(u.index).expect("index checked");
        for &d in u.dependencies.iter().flatten() {
            if !in_range(d) {
                found.variable(
                    Rule::StructureIndex,
                    v,
                    format!("ModelStructure/{list}: dependency {d} is outside 1..={n}"),
                );
            } else if d == u.index {
                found.variable(
                    Rule::StructureIndex,
                    v,
                    format!("ModelStructure/{list}: depends on itself"),
                );
            }
        }
        match (&u.dependencies, &u.dependencies_kind) {
            (None, Some(_)) => found.variable(
                Rule::StructureDependencies,
                v,
                format!("ModelStructure/{list}: dependenciesKind without dependencies"),
            ),
            (Some(d), Some(kind)) if d.len() != kind.len() => found.variable(
                Rule::StructureDependencies,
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
            found.variable(Rule::StructureOrder, v, format!("ModelStructure/{list}: entries are not in ascending index order without repeats"));
        }
    }
}

fn compare_lists(
    md: &ModelDescription,
    rule: Rule,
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
            rule,
            v,
            format!("is {what} but is missing from ModelStructure/{list}"),
        );
    }
    for i in listed_set.difference(&expected_set) {
        if let Some(v) = md.variable_at(*i) {
            found.variable(
                rule,
                v,
                format!("is listed in ModelStructure/{list} (index {i}) but is not {what}"),
            );
        }
    }
}
