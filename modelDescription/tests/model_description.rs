//! Round trip (write -> read -> equal) and one invalid document per semantic check; each invalid
//! case asserts the problem names the offending variable. Rules: FMI 2.0.4 standard section 2.2.

use model_description::*;

fn real(unit: Option<&str>, start: Option<f64>) -> VariableKind {
    VariableKind::Real(RealVariable {
        unit: unit.map(Into::into),
        start,
        ..Default::default()
    })
}

fn var(
    name: &str,
    vr: u32,
    causality: Causality,
    variability: Variability,
    kind: VariableKind,
) -> ScalarVariable {
    ScalarVariable {
        name: name.into(),
        value_reference: vr,
        description: Some(format!("the {name}")),
        causality,
        variability,
        initial: None,
        kind,
        annotations: None,
    }
}

/// A document using every element the crate models.
fn sample() -> ModelDescription {
    let mut md = ModelDescription::new("sample", "{8c4e810f-3df3-4a00-8276-176fa3c9f000}");
    md.description = Some("all elements <&> \"quoted\"".into());
    md.generation_tool = Some("test".into());
    md.co_simulation = Some(CoSimulation {
        model_identifier: "sample".into(),
        can_handle_variable_communication_step_size: true,
        can_get_and_set_fmu_state: true,
        can_serialize_fmu_state: true,
        ..Default::default()
    });
    md.unit_definitions = Some(UnitDefinitions {
        units: vec![
            Unit {
                name: "m".into(),
                base_unit: Some(BaseUnit {
                    m: 1,
                    ..Default::default()
                }),
                display_units: vec![DisplayUnit {
                    name: "mm".into(),
                    factor: 1e-3,
                    offset: 0.0,
                }],
            },
            Unit {
                name: "N".into(),
                base_unit: Some(BaseUnit {
                    kg: 1,
                    m: 1,
                    s: -2,
                    ..Default::default()
                }),
                display_units: vec![],
            },
        ],
    });
    md.type_definitions = Some(TypeDefinitions {
        simple_types: vec![
            SimpleType {
                name: "Length".into(),
                description: None,
                kind: SimpleTypeKind::Real(RealType {
                    unit: Some("m".into()),
                    ..Default::default()
                }),
            },
            SimpleType {
                name: "Mode".into(),
                description: Some("operating mode".into()),
                kind: SimpleTypeKind::Enumeration(EnumerationType {
                    quantity: None,
                    items: vec![
                        EnumerationItem {
                            name: "off".into(),
                            value: 1,
                            description: None,
                        },
                        EnumerationItem {
                            name: "on".into(),
                            value: 2,
                            description: Some("running".into()),
                        },
                    ],
                }),
            },
        ],
    });
    md.log_categories = Some(LogCategories {
        categories: vec![
            Category {
                name: "logStatusError".into(),
                description: Some("errors".into()),
            },
            Category {
                name: "logAll".into(),
                description: None,
            },
        ],
    });
    md.default_experiment = Some(DefaultExperiment {
        start_time: Some(0.0),
        stop_time: Some(0.1),
        tolerance: None,
        step_size: Some(1e-4),
    });
    let mut length = real(Some("m"), None);
    if let VariableKind::Real(r) = &mut length {
        r.declared_type = Some("Length".into());
        r.display_unit = Some("mm".into());
        r.min = Some(-1.0);
        r.max = Some(1.0);
    }
    md.model_variables.variables = vec![
        var(
            "time",
            0,
            Causality::Independent,
            Variability::Continuous,
            real(None, None),
        ),
        var(
            "setpoint.z",
            1,
            Causality::Input,
            Variability::Continuous,
            real(Some("m"), Some(0.0)),
        ),
        var(
            "force[1]",
            2,
            Causality::Input,
            Variability::Continuous,
            real(Some("N"), Some(-2.5e-7)),
        ),
        var(
            "position.z",
            3,
            Causality::Output,
            Variability::Continuous,
            length,
        ),
        var(
            "count",
            0,
            Causality::Output,
            Variability::Discrete,
            VariableKind::Integer(IntegerVariable {
                min: Some(0),
                ..Default::default()
            }),
        ),
        var(
            "enabled",
            0,
            Causality::Parameter,
            Variability::Fixed,
            VariableKind::Boolean(BooleanVariable {
                declared_type: None,
                start: Some(true),
            }),
        ),
        var(
            "label",
            0,
            Causality::Parameter,
            Variability::Fixed,
            VariableKind::String(StringVariable {
                declared_type: None,
                start: Some("a<b".into()),
            }),
        ),
        var(
            "mode",
            1,
            Causality::Parameter,
            Variability::Tunable,
            VariableKind::Enumeration(EnumerationVariable {
                declared_type: "Mode".into(),
                start: Some(2),
                ..Default::default()
            }),
        ),
        var(
            "gain",
            4,
            Causality::CalculatedParameter,
            Variability::Fixed,
            real(None, None),
        ),
    ];
    md.derive_model_structure(|v| (v.name == "position.z").then(|| vec![2, 3]));
    md
}

#[test]
fn sample_is_valid() {
    let md = sample();
    assert_eq!(md.validate(), Ok(()));
    let outputs: Vec<u32> = md
        .model_structure
        .outputs
        .unknowns
        .iter()
        .map(|u| u.index)
        .collect();
    assert_eq!(
        outputs,
        vec![4, 5],
        "1-based indices of position.z and count"
    );
    let initial: Vec<u32> = md
        .model_structure
        .initial_unknowns
        .unknowns
        .iter()
        .map(|u| u.index)
        .collect();
    assert_eq!(
        initial,
        vec![4, 5, 9],
        "outputs with initial calculated + the calculated parameter"
    );
}

#[test]
fn write_then_read_is_identity() {
    let md = sample();
    let xml = write(&md).unwrap();
    assert!(xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription"));
    let back = read(&xml).unwrap();
    assert_eq!(back, md, "{xml}");
    assert_eq!(write(&back).unwrap(), xml);
}

#[test]
fn elements_are_written_in_xsd_order() {
    let xml = write(&sample()).unwrap();
    let order = [
        "<CoSimulation",
        "<UnitDefinitions",
        "<TypeDefinitions",
        "<LogCategories",
        "<DefaultExperiment",
        "<ModelVariables",
        "<ModelStructure",
        "<Outputs",
        "<InitialUnknowns",
    ];
    let positions: Vec<usize> = order
        .iter()
        .map(|tag| xml.find(tag).unwrap_or_else(|| panic!("{tag} missing")))
        .collect();
    assert!(positions.windows(2).all(|w| w[0] < w[1]), "{xml}");
    assert!(xml.contains("dependencies=\"2 3\""), "{xml}");
}

#[test]
fn reads_a_foreign_document_with_defaults_and_unknown_elements() {
    // Hand-written in the style of the Reference-FMUs' BouncingBall (ModelExchange + CoSimulation,
    // vendor annotations, implicit causality/variability): defaults must come from the XSD.
    let xml = r#"<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="BouncingBall" guid="{1}" numberOfEventIndicators="1">
  <ModelExchange modelIdentifier="BouncingBall"/>
  <CoSimulation modelIdentifier="BouncingBall" canHandleVariableCommunicationStepSize="true"/>
  <UnitDefinitions><Unit name="m"><BaseUnit m="1"/></Unit></UnitDefinitions>
  <VendorAnnotations><Tool name="x"><anything/></Tool></VendorAnnotations>
  <ModelVariables>
    <ScalarVariable name="time" valueReference="0" causality="independent"><Real/></ScalarVariable>
    <ScalarVariable name="h" valueReference="1" causality="output" initial="exact"><Real unit="m" start="1e0"/><Annotations><Tool name="t"><x/></Tool></Annotations></ScalarVariable>
    <ScalarVariable name="der(h)" valueReference="2"><Real derivative="2"/></ScalarVariable>
  </ModelVariables>
  <ModelStructure>
    <Outputs><Unknown index="2" dependencies=""/></Outputs>
    <Derivatives><Unknown index="3"/></Derivatives>
  </ModelStructure>
</fmiModelDescription>"#;
    let md = read(xml).unwrap();
    let cs = md.co_simulation.as_ref().unwrap();
    assert!(cs.can_handle_variable_communication_step_size && !cs.can_get_and_set_fmu_state);
    assert!(
        md.variables()[1].annotations.is_some(),
        "annotations are read (and dropped on write)"
    );
    assert!(!write(&md).unwrap().contains("Annotations"));
    let der = &md.variables()[2];
    assert_eq!(
        (der.causality, der.variability),
        (Causality::Local, Variability::Continuous)
    );
    assert_eq!(der.effective_initial(), Some(Initial::Calculated));
    assert_eq!(
        md.model_structure.outputs.unknowns[0].dependencies,
        Some(vec![])
    );
    assert_eq!(
        md.model_structure.derivatives.unknowns[0].dependencies,
        None
    );
    assert_eq!(md.number_of_event_indicators, Some(1));
    // der(h) is a state derivative with initial calculated: it must be an initial unknown
    // (section 2.2.8); h itself is exact and is not one.
    let problems = md.problems();
    assert_eq!(problems.len(), 1, "{problems:?}");
    assert!(problems
        .iter()
        .any(|p| p.variable.as_deref() == Some("der(h)") && p.message.contains("InitialUnknowns")));
}

#[test]
fn malformed_xml_is_an_error() {
    assert!(read("<fmiModelDescription fmiVersion=\"2.0\"").is_err());
    let missing_structure = r#"<fmiModelDescription fmiVersion="2.0" modelName="m" guid="g"><ModelVariables/></fmiModelDescription>"#;
    assert!(read(missing_structure).is_err());
}

/// Applies `edit` to the sample and asserts exactly one problem naming `variable` with `needle`.
fn assert_problem(edit: impl FnOnce(&mut ModelDescription), variable: Option<&str>, needle: &str) {
    let mut md = sample();
    edit(&mut md);
    let problems = md.problems();
    assert!(
        problems
            .iter()
            .any(|p| p.variable.as_deref() == variable && p.message.contains(needle)),
        "expected a problem for {variable:?} containing {needle:?}, got {problems:#?}"
    );
    // The Display text names the variable too (that is what users read).
    if let Some(name) = variable {
        let text = md.validate().unwrap_err().to_string();
        assert!(text.contains(&format!("variable \"{name}\"")), "{text}");
    }
}

fn find<'a>(md: &'a mut ModelDescription, name: &str) -> &'a mut ScalarVariable {
    md.model_variables
        .variables
        .iter_mut()
        .find(|v| v.name == name)
        .unwrap()
}

#[test]
fn illegal_causality_variability_combinations() {
    // FMI 2.0 section 2.2.7, first table: the 15 legal cells; every other cell is rejected.
    use Causality as C;
    use Variability as V;
    let legal = [
        (C::Output, V::Constant),
        (C::Local, V::Constant),
        (C::Parameter, V::Fixed),
        (C::CalculatedParameter, V::Fixed),
        (C::Local, V::Fixed),
        (C::Parameter, V::Tunable),
        (C::CalculatedParameter, V::Tunable),
        (C::Local, V::Tunable),
        (C::Input, V::Discrete),
        (C::Output, V::Discrete),
        (C::Local, V::Discrete),
        (C::Input, V::Continuous),
        (C::Output, V::Continuous),
        (C::Local, V::Continuous),
        (C::Independent, V::Continuous),
    ];
    for c in [
        C::Parameter,
        C::CalculatedParameter,
        C::Input,
        C::Output,
        C::Local,
        C::Independent,
    ] {
        for v in [
            V::Constant,
            V::Fixed,
            V::Tunable,
            V::Discrete,
            V::Continuous,
        ] {
            let mut md = ModelDescription::new("m", "g");
            md.co_simulation = Some(CoSimulation {
                model_identifier: "m".into(),
                ..Default::default()
            });
            let start = if c == C::Independent { None } else { Some(1.0) };
            let mut sv = var("x", 0, c, v, real(None, start));
            // Give each legal cell its only/first allowed initial so start rules are met.
            sv.initial = match (c, v) {
                (C::CalculatedParameter, _) | (C::Local, V::Fixed | V::Tunable) => {
                    Some(Initial::Approx)
                }
                (C::Output | C::Local, V::Discrete | V::Continuous) => Some(Initial::Exact),
                _ => None,
            };
            md.model_variables.variables.push(sv);
            md.derive_model_structure(|_| None);
            let problems = md.problems();
            let flagged = problems
                .iter()
                .any(|p| p.message.contains("is not allowed"));
            assert_eq!(
                flagged,
                !legal.contains(&(c, v)),
                "{c:?} x {v:?}: {problems:?}"
            );
            if legal.contains(&(c, v)) {
                assert!(problems.is_empty(), "{c:?} x {v:?}: {problems:?}");
            }
        }
    }
}

#[test]
fn illegal_initial_values() {
    // Section 2.2.7, second table: a parameter is exact, an input has no initial, a calculated
    // parameter is approx/calculated.
    assert_problem(
        |md| find(md, "enabled").initial = Some(Initial::Calculated),
        Some("enabled"),
        "initial",
    );
    assert_problem(
        |md| find(md, "setpoint.z").initial = Some(Initial::Exact),
        Some("setpoint.z"),
        "initial",
    );
    assert_problem(
        |md| find(md, "gain").initial = Some(Initial::Exact),
        Some("gain"),
        "initial",
    );
}

#[test]
fn start_value_rules() {
    // An input needs a start value; initial=calculated forbids one; independent forbids one.
    assert_problem(
        |md| find(md, "setpoint.z").kind = real(Some("m"), None),
        Some("setpoint.z"),
        "no start value",
    );
    assert_problem(
        |md| find(md, "position.z").kind = real(Some("m"), Some(0.0)),
        Some("position.z"),
        "has a start value",
    );
    assert_problem(
        |md| find(md, "time").kind = real(None, Some(0.0)),
        Some("time"),
        "has a start value",
    );
    assert_problem(
        |md| find(md, "enabled").kind = VariableKind::Boolean(BooleanVariable::default()),
        Some("enabled"),
        "no start value",
    );
}

#[test]
fn only_real_variables_are_continuous() {
    assert_problem(
        |md| {
            let v = find(md, "count");
            v.variability = Variability::Continuous;
        },
        Some("count"),
        "continuous",
    );
}

#[test]
fn names_and_value_references_are_unique() {
    assert_problem(
        |md| find(md, "gain").name = "setpoint.z".into(),
        Some("setpoint.z"),
        "not unique",
    );
    // Same Real value reference: rejected. Same number for a Boolean: a different type, allowed.
    assert_problem(
        |md| find(md, "gain").value_reference = 1,
        Some("gain"),
        "valueReference 1",
    );
    let mut md = sample();
    find(&mut md, "enabled").value_reference = 1;
    assert_eq!(md.validate(), Ok(()));
    // Enumerations share the Integer value-reference space.
    assert_problem(
        |md| find(md, "mode").value_reference = 0,
        Some("mode"),
        "valueReference 0",
    );
}

#[test]
fn structured_names() {
    assert_problem(
        |md| find(md, "gain").name = "gain[x]".into(),
        Some("gain[x]"),
        "structured",
    );
    assert_problem(
        |md| find(md, "gain").name = "2gain".into(),
        Some("2gain"),
        "structured",
    );
    let mut md = sample();
    md.variable_naming_convention = NamingConvention::Flat;
    find(&mut md, "gain").name = "2 gain".into();
    assert_eq!(
        md.validate(),
        Ok(()),
        "flat names may be anything without CR/LF/TAB"
    );
    find(&mut md, "2 gain").name = "a\tb".into();
    assert!(!md.problems().is_empty());
}

#[test]
fn units_and_declared_types_must_exist() {
    assert_problem(
        |md| find(md, "force[1]").kind = real(Some("kN"), Some(0.0)),
        Some("force[1]"),
        "unit \"kN\"",
    );
    assert_problem(
        |md| {
            if let VariableKind::Real(r) = &mut find(md, "position.z").kind {
                r.display_unit = Some("um".into());
            }
        },
        Some("position.z"),
        "displayUnit",
    );
    assert_problem(
        |md| {
            if let VariableKind::Enumeration(e) = &mut find(md, "mode").kind {
                e.declared_type = "Missing".into();
            }
        },
        Some("mode"),
        "declaredType",
    );
    assert_problem(
        |md| {
            if let VariableKind::Real(r) = &mut find(md, "position.z").kind {
                r.declared_type = Some("Mode".into());
            }
        },
        Some("position.z"),
        "different type",
    );
    assert_problem(
        |md| {
            if let VariableKind::Real(r) = &mut find(md, "position.z").kind {
                r.min = Some(2.0);
            }
        },
        Some("position.z"),
        "min",
    );
}

#[test]
fn model_structure_outputs() {
    // A missing output, a non-output listed, a 0-based index, a bad dependency, wrong order.
    assert_problem(
        |md| {
            md.model_structure.outputs.unknowns.remove(1);
        },
        Some("count"),
        "missing from ModelStructure/Outputs",
    );
    assert_problem(
        |md| md.model_structure.outputs.unknowns[1].index = 9,
        Some("gain"),
        "is listed in ModelStructure/Outputs",
    );
    assert_problem(
        |md| md.model_structure.outputs.unknowns[0].index = 0,
        None,
        "1-based",
    );
    assert_problem(
        |md| md.model_structure.outputs.unknowns[0].dependencies = Some(vec![2, 42]),
        Some("position.z"),
        "dependency 42",
    );
    assert_problem(
        |md| {
            md.model_structure.outputs.unknowns[0].dependencies_kind =
                Some(vec![DependencyKind::Dependent])
        },
        Some("position.z"),
        "dependenciesKind",
    );
    assert_problem(
        |md| md.model_structure.outputs.unknowns.swap(0, 1),
        Some("position.z"),
        "ascending",
    );
}

#[test]
fn model_structure_initial_unknowns_and_derivatives() {
    assert_problem(
        |md| {
            md.model_structure.initial_unknowns.unknowns.pop();
        },
        Some("gain"),
        "missing from ModelStructure/InitialUnknowns",
    );
    assert_problem(
        |md| {
            md.model_structure.initial_unknowns.unknowns.insert(
                0,
                Unknown {
                    index: 2,
                    dependencies: None,
                    dependencies_kind: None,
                },
            )
        },
        Some("setpoint.z"),
        "is listed in ModelStructure/InitialUnknowns",
    );
    assert_problem(
        |md| {
            md.model_structure.derivatives.unknowns.push(Unknown {
                index: 4,
                dependencies: None,
                dependencies_kind: None,
            })
        },
        Some("position.z"),
        "no \"derivative\" attribute",
    );
}

#[test]
fn derivative_attribute_must_name_another_real_variable() {
    for bad in [0, 5, 99] {
        // 0 is no 1-based index, 5 is the Integer "count", 99 is out of range.
        assert_problem(
            |md| {
                if let VariableKind::Real(r) = &mut find(md, "gain").kind {
                    r.derivative = Some(bad);
                }
            },
            Some("gain"),
            "derivative=",
        );
    }
}

#[test]
fn header_checks() {
    assert_problem(|md| md.fmi_version = "3.0".into(), None, "fmiVersion");
    assert_problem(|md| md.guid.clear(), None, "guid");
    assert_problem(
        |md| md.co_simulation.as_mut().unwrap().model_identifier = "my-fmu".into(),
        None,
        "C identifier",
    );
    assert_problem(
        |md| md.default_experiment.as_mut().unwrap().step_size = Some(0.0),
        None,
        "stepSize",
    );
    assert_problem(
        |md| {
            let de = md.default_experiment.as_mut().unwrap();
            de.stop_time = Some(-1.0);
        },
        None,
        "stopTime",
    );
}

/// The one problem `edit` causes in the sample.
fn only_problem(edit: impl FnOnce(&mut ModelDescription)) -> Problem {
    let mut md = sample();
    edit(&mut md);
    let problems = md.problems();
    assert_eq!(problems.len(), 1, "{problems:#?}");
    problems.into_iter().next().unwrap()
}

#[test]
fn each_finding_names_its_rule_and_severity() {
    // Errors: what makes a run impossible or unsafe (issue #27's list).
    use Rule as R;
    type Edit = Box<dyn FnOnce(&mut ModelDescription)>;
    let cases: Vec<(Edit, Rule, Severity)> = vec![
        (
            Box::new(|md| md.fmi_version = "3.0".into()),
            R::FmiVersion,
            Severity::Error,
        ),
        (
            Box::new(|md| md.co_simulation = None),
            R::CoSimulation,
            Severity::Error,
        ),
        (
            Box::new(|md| md.co_simulation.as_mut().unwrap().model_identifier = "../x".into()),
            R::ModelIdentifier,
            Severity::Error,
        ),
        (
            Box::new(|md| find(md, "gain").value_reference = 1),
            R::ValueReferenceUnique,
            Severity::Error,
        ),
        (
            Box::new(|md| find(md, "count").name = "mode".into()),
            R::NameUnique,
            Severity::Error,
        ),
        // Warnings: conformance gaps a master runs through.
        (
            Box::new(|md| {
                md.model_structure.initial_unknowns.unknowns.pop();
            }),
            R::InitialUnknownsListed,
            Severity::Warning,
        ),
        (
            Box::new(|md| {
                md.model_structure.outputs.unknowns.remove(1);
            }),
            R::OutputsListed,
            Severity::Warning,
        ),
        (
            Box::new(|md| find(md, "gain").name = "2gain".into()),
            R::NamingConvention,
            Severity::Warning,
        ),
        (
            Box::new(|md| find(md, "setpoint.z").kind = real(Some("m"), None)),
            R::StartRequired,
            Severity::Warning,
        ),
        (
            Box::new(|md| find(md, "force[1]").kind = real(Some("kN"), Some(0.0))),
            R::UnitDefined,
            Severity::Warning,
        ),
        (Box::new(|md| md.guid.clear()), R::Guid, Severity::Warning),
    ];
    for (edit, rule, severity) in cases {
        let problem = only_problem(edit);
        assert_eq!(
            (problem.rule, problem.severity()),
            (rule, severity),
            "{problem}"
        );
        assert!(
            problem
                .to_string()
                .starts_with(&format!("{severity} [{}]: ", rule.name())),
            "{problem}"
        );
    }
}

#[test]
fn rule_names_are_unique_and_documented() {
    let names: std::collections::BTreeSet<&str> = Rule::ALL.iter().map(|r| r.name()).collect();
    assert_eq!(names.len(), Rule::ALL.len());
    assert!(Rule::ALL.iter().all(|r| r.description().ends_with('.')));
}

#[test]
fn a_run_accepts_warnings_unless_strict_and_never_errors() {
    // The gap pythonfmu 0.7 FMUs have: an output (initial calculated by default) missing from
    // InitialUnknowns. fmpy's simulate_fmu runs it; `fmpy validate` reports it.
    let mut md = sample();
    md.model_structure.initial_unknowns.unknowns.clear();
    let warnings = md.validate_for_run(false).expect("warnings only: runs");
    assert!(!warnings.is_empty());
    assert!(warnings
        .iter()
        .all(|p| p.rule == Rule::InitialUnknownsListed));
    let strict = md.validate_for_run(true).unwrap_err();
    assert_eq!(strict.0, warnings);
    let text = md.validate().unwrap_err().to_string();
    assert!(
        text.starts_with("modelDescription.xml has 0 errors and 3 warnings:"),
        "{text}"
    );
    assert!(
        text.contains("warning [initial-unknowns-listed]: variable \"position.z\""),
        "{text}"
    );
    // One error refuses the run even with warnings beside it; errors are listed first.
    find(&mut md, "gain").value_reference = 1;
    let refused = md.validate_for_run(false).unwrap_err();
    assert_eq!(refused.0[0].rule, Rule::ValueReferenceUnique);
    assert_eq!(sample().validate_for_run(true), Ok(vec![]));
}
