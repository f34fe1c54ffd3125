//! The FMI 2.0 calling contract of the binary, through the exported functions: the state machine
//! (FMI 2.0.4 section 4.2.4, table of allowed calls per state), NULL pointers, instantiation
//! failures, non-finite inputs, logging, repeated instantiation.

mod common;

use common::*;
use fmu_stage::variables::variables;
use fmu_stage_binary::fmi2Status::{fmi2Discard, fmi2Error, fmi2Fatal, fmi2OK, fmi2Warning};
use fmu_stage_binary::*;
use std::ffi::CString;
use std::ptr::{null, null_mut};

/// The states a test can drive an instance into (StepInProgress/Failed/Canceled never occur:
/// fmi2DoStep is synchronous and never discards; Fatal needs an internal panic).
#[derive(Debug, Clone, Copy, PartialEq)]
enum St {
    Instantiated,
    InitializationMode,
    StepComplete,
    Terminated,
    Error,
}
use St::*;

const ALL: [St; 5] = [
    Instantiated,
    InitializationMode,
    StepComplete,
    Terminated,
    Error,
];

fn drive(fmu: &Fmu, state: St) {
    unsafe {
        match state {
            Instantiated => {}
            InitializationMode => {
                assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
                assert_eq!(fmi2EnterInitializationMode(fmu.c), fmi2OK);
            }
            StepComplete => fmu.initialize(),
            Terminated => {
                fmu.initialize();
                assert_eq!(fmi2Terminate(fmu.c), fmi2OK);
            }
            Error => assert_eq!(fmi2DoStep(fmu.c, 0.0, 1e-4, 0), fmi2Error),
        }
    }
    fmu.log.lock().unwrap().clear();
}

type Call = Box<dyn Fn(fmi2Component) -> fmi2Status>;

/// Every instance function with the states the standard allows it in (restricted to [`St`]) and
/// a call with plausible arguments.
fn calls() -> Vec<(&'static str, Vec<St>, Call)> {
    let any = ALL.to_vec();
    let get = vec![InitializationMode, StepComplete, Terminated, Error];
    let set = vec![Instantiated, InitializationMode, StepComplete];
    let status = vec![StepComplete, Terminated];
    let vr = [0u32];
    let bvr = [variables(&design()).internal_actuation_vr];
    unsafe {
        vec![
            (
                "fmi2SetDebugLogging",
                any.clone(),
                Box::new(|c| fmi2SetDebugLogging(c, 1, 0, null())) as Call,
            ),
            (
                "fmi2SetupExperiment",
                vec![Instantiated],
                Box::new(|c| fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0)),
            ),
            (
                "fmi2EnterInitializationMode",
                vec![Instantiated],
                Box::new(|c| fmi2EnterInitializationMode(c)),
            ),
            (
                "fmi2ExitInitializationMode",
                vec![InitializationMode],
                Box::new(|c| fmi2ExitInitializationMode(c)),
            ),
            (
                "fmi2Terminate",
                vec![StepComplete],
                Box::new(|c| fmi2Terminate(c)),
            ),
            ("fmi2Reset", any.clone(), Box::new(|c| fmi2Reset(c))),
            (
                "fmi2GetReal",
                get.clone(),
                Box::new(move |c| fmi2GetReal(c, vr.as_ptr(), 1, [0.0].as_mut_ptr())),
            ),
            (
                "fmi2GetInteger",
                get.clone(),
                Box::new(|c| fmi2GetInteger(c, null(), 0, null_mut())),
            ),
            (
                "fmi2GetBoolean",
                get.clone(),
                Box::new(move |c| fmi2GetBoolean(c, bvr.as_ptr(), 1, [0].as_mut_ptr())),
            ),
            (
                "fmi2GetString",
                get.clone(),
                Box::new(|c| fmi2GetString(c, null(), 0, null_mut())),
            ),
            (
                "fmi2SetReal",
                set.clone(),
                Box::new(move |c| fmi2SetReal(c, vr.as_ptr(), 1, [0.0].as_ptr())),
            ),
            (
                "fmi2SetInteger",
                set.clone(),
                Box::new(|c| fmi2SetInteger(c, null(), 0, null())),
            ),
            (
                "fmi2SetBoolean",
                set.clone(),
                Box::new(move |c| fmi2SetBoolean(c, bvr.as_ptr(), 1, [1].as_ptr())),
            ),
            (
                "fmi2SetString",
                set.clone(),
                Box::new(|c| fmi2SetString(c, null(), 0, null())),
            ),
            (
                "fmi2GetFMUstate",
                any.clone(),
                Box::new(|c| fmi2GetFMUstate(c, &mut null_mut())),
            ),
            (
                "fmi2SetFMUstate",
                any.clone(),
                Box::new(|c| fmi2SetFMUstate(c, null_mut())),
            ),
            (
                "fmi2FreeFMUstate",
                any.clone(),
                Box::new(|c| fmi2FreeFMUstate(c, &mut null_mut())),
            ),
            (
                "fmi2SerializedFMUstateSize",
                any.clone(),
                Box::new(|c| fmi2SerializedFMUstateSize(c, null_mut(), &mut 0)),
            ),
            (
                "fmi2SerializeFMUstate",
                any.clone(),
                Box::new(|c| fmi2SerializeFMUstate(c, null_mut(), [0; 8].as_mut_ptr(), 8)),
            ),
            (
                "fmi2DeSerializeFMUstate",
                any.clone(),
                Box::new(|c| fmi2DeSerializeFMUstate(c, [0; 8].as_ptr(), 8, &mut null_mut())),
            ),
            (
                "fmi2GetDirectionalDerivative",
                get.clone(),
                Box::new(move |c| {
                    fmi2GetDirectionalDerivative(
                        c,
                        vr.as_ptr(),
                        1,
                        vr.as_ptr(),
                        1,
                        [1.0].as_ptr(),
                        [0.0].as_mut_ptr(),
                    )
                }),
            ),
            (
                "fmi2SetRealInputDerivatives",
                set.clone(),
                Box::new(move |c| {
                    fmi2SetRealInputDerivatives(c, vr.as_ptr(), 1, [1].as_ptr(), [0.0].as_ptr())
                }),
            ),
            (
                "fmi2GetRealOutputDerivatives",
                vec![StepComplete, Terminated, Error],
                Box::new(move |c| {
                    fmi2GetRealOutputDerivatives(
                        c,
                        vr.as_ptr(),
                        1,
                        [1].as_ptr(),
                        [0.0].as_mut_ptr(),
                    )
                }),
            ),
            (
                "fmi2DoStep",
                vec![StepComplete],
                Box::new(|c| fmi2DoStep(c, 0.0, 1e-4, 0)),
            ),
            ("fmi2CancelStep", vec![], Box::new(|c| fmi2CancelStep(c))),
            (
                "fmi2GetStatus",
                status.clone(),
                Box::new(|c| fmi2GetStatus(c, fmi2DoStepStatus, &mut fmi2OK)),
            ),
            (
                "fmi2GetRealStatus",
                status.clone(),
                Box::new(|c| fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &mut 0.0)),
            ),
            (
                "fmi2GetIntegerStatus",
                status.clone(),
                Box::new(|c| fmi2GetIntegerStatus(c, fmi2DoStepStatus, &mut 0)),
            ),
            (
                "fmi2GetBooleanStatus",
                status.clone(),
                Box::new(|c| fmi2GetBooleanStatus(c, fmi2Terminated, &mut 0)),
            ),
            (
                "fmi2GetStringStatus",
                status,
                Box::new(|c| fmi2GetStringStatus(c, fmi2PendingStatus, &mut null())),
            ),
        ]
    }
}

fn illegal_logged(fmu: &Fmu) -> bool {
    fmu.messages()
        .iter()
        .any(|m| m.contains("illegal call sequence"))
}

#[test]
fn illegal_call_matrix() {
    let dp = design();
    let table = calls();
    assert_eq!(
        table.len() + 4,
        34,
        "plus GetTypesPlatform, GetVersion, Instantiate, FreeInstance"
    );
    let mut illegal_cases = 0;
    for (name, allowed, call) in &table {
        for state in ALL {
            let fmu = Fmu::instantiate(&dp);
            drive(&fmu, state);
            let status = call(fmu.c);
            if allowed.contains(&state) {
                assert_ne!(status, fmi2Fatal, "{name} in {state:?}");
                assert!(
                    !illegal_logged(&fmu),
                    "{name} is allowed in {state:?}: {:?}",
                    fmu.messages()
                );
            } else {
                illegal_cases += 1;
                assert_eq!(status, fmi2Error, "{name} in {state:?}");
                assert!(
                    illegal_logged(&fmu),
                    "{name} in {state:?}: {:?}",
                    fmu.messages()
                );
                let message = &fmu.log.lock().unwrap()[0];
                assert_eq!(message.0, fmi2Error);
                assert!(
                    message.2.starts_with(name),
                    "the message names the function: {}",
                    message.2
                );
            }
        }
    }
    assert_eq!(
        illegal_cases, 57,
        "forbidden (function, reachable state) pairs of the table"
    );
}

// Issue 17 item 10: fmi2GetStatus(fmi2DoStepStatus) in StepComplete put the instance into the
// Error state; an unavailable status is fmi2Discard and stepping goes on.
#[test]
fn an_unavailable_status_is_discard_and_not_an_error_state() {
    let fmu = Fmu::instantiate(&design());
    fmu.initialize();
    assert_eq!(fmu.step(0.0, 1e-3), fmi2OK);
    for kind in [fmi2DoStepStatus, fmi2PendingStatus, 99] {
        let mut value = fmi2OK;
        assert_eq!(
            unsafe { fmi2GetStatus(fmu.c, kind, &mut value) },
            fmi2Discard
        );
    }
    assert_eq!(fmu.step(1e-3, 1e-3), fmi2OK, "{:?}", fmu.messages());
}

#[test]
fn an_illegal_call_leaves_the_error_state_until_reset() {
    let fmu = Fmu::instantiate(&design());
    drive(&fmu, Error);
    unsafe {
        // Error state: getters still answer, stepping is refused, fmi2Reset recovers.
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), fmi2Error);
        assert_eq!(fmi2Reset(fmu.c), fmi2OK);
    }
    fmu.initialize();
    assert_eq!(fmu.step(0.0, 1e-3), fmi2OK);
}

#[test]
fn null_instance_and_null_arrays() {
    for (name, _, call) in calls() {
        assert_eq!(call(null_mut()), fmi2Error, "{name}(NULL)");
    }
    unsafe { fmi2FreeInstance(null_mut()) };
    let fmu = Fmu::instantiate(&design());
    fmu.initialize();
    unsafe {
        let mut v = [0.0];
        // n = 0 with NULL arrays is a valid empty call.
        assert_eq!(fmi2GetReal(fmu.c, null(), 0, null_mut()), fmi2OK);
        assert_eq!(fmi2GetReal(fmu.c, null(), 1, v.as_mut_ptr()), fmi2Error);
        assert!(fmu
            .messages()
            .last()
            .unwrap()
            .contains("vr must not be NULL"));
        fmi2Reset(fmu.c);
    }
    fmu.initialize();
    unsafe {
        assert_eq!(fmi2SetReal(fmu.c, [0].as_ptr(), 1, null()), fmi2Error);
        assert!(fmu
            .messages()
            .last()
            .unwrap()
            .contains("value must not be NULL"));
        fmi2Reset(fmu.c);
        assert_eq!(fmi2GetFMUstate(fmu.c, null_mut()), fmi2Error);
        fmi2Reset(fmu.c);
        assert_eq!(
            fmi2SerializedFMUstateSize(fmu.c, null_mut(), null_mut()),
            fmi2Error
        );
    }
    assert!(!fmi2GetVersion().is_null() && !fmi2GetTypesPlatform().is_null());
    let version = unsafe { std::ffi::CStr::from_ptr(fmi2GetVersion()) };
    assert_eq!(version.to_str().unwrap(), "2.0");
}

#[test]
fn instantiation_failures_return_null_with_a_message() {
    let dp = design();
    let dir_res = resources(&dp);
    let (dir, good_guid) = (dir_res.dir.clone(), dir_res.guid.clone());
    let uri = file_uri(&dir);
    let fail = |uri: &str, guid: &str, fmu_type: i32| {
        Fmu::instantiate_with(uri, guid, fmu_type)
            .err()
            .expect("NULL instance")
    };
    let has = |messages: Vec<String>, needle: &str| {
        assert!(
            messages.iter().any(|m| m.contains(needle)),
            "{needle:?} not in {messages:?}"
        );
    };
    has(
        fail(
            &uri,
            "{00000000-0000-0000-0000-000000000000}",
            fmi2CoSimulation,
        ),
        "GUID mismatch",
    );
    has(fail(&uri, &good_guid, fmi2ModelExchange), "Co-Simulation");
    has(
        fail("http://localhost/resources", &good_guid, fmi2CoSimulation),
        "not a file: URI",
    );
    has(
        fail("file://otherhost/resources", &good_guid, fmi2CoSimulation),
        "only local files",
    );
    has(
        fail("file:///does/not/exist", &good_guid, fmi2CoSimulation),
        "cannot read /does/not/exist/design.json",
    );
    has(
        fail(&format!("{uri}%zz"), &good_guid, fmi2CoSimulation),
        "invalid percent escape",
    );
    // A design file that fails validation: the message names the field.
    let mut broken = dp.clone();
    broken.sample_time_s = -1.0;
    let bad_dir_res = resources(&broken);
    let (bad_dir, bad_guid) = (bad_dir_res.dir.clone(), bad_dir_res.guid.clone());
    has(
        fail(&file_uri(&bad_dir), &bad_guid, fmi2CoSimulation),
        "sample_time_s",
    );
    // Accepted URI forms.
    let plain = dir
        .to_str()
        .unwrap()
        .replace(' ', "%20")
        .replace('%', "%25")
        .replace("%2520", "%20");
    for form in [
        uri.clone(),
        format!("file:{plain}"),
        format!("file://localhost{plain}"),
        format!("{uri}/"),
    ] {
        assert!(
            Fmu::instantiate_with(&form, &good_guid, fmi2CoSimulation).is_ok(),
            "{form}"
        );
    }
    // NULL arguments.
    let log: Box<Log> = Box::default();
    let functions = callbacks(&log);
    let (name, g, u) = (
        CString::new("x").unwrap(),
        CString::new(good_guid.clone()).unwrap(),
        CString::new(uri).unwrap(),
    );
    unsafe {
        assert!(fmi2Instantiate(name.as_ptr(), 1, g.as_ptr(), u.as_ptr(), null(), 0, 0).is_null());
        assert!(fmi2Instantiate(null(), 1, g.as_ptr(), u.as_ptr(), &functions, 0, 0).is_null());
        assert!(fmi2Instantiate(name.as_ptr(), 1, null(), u.as_ptr(), &functions, 0, 0).is_null());
        assert!(fmi2Instantiate(name.as_ptr(), 1, g.as_ptr(), null(), &functions, 0, 0).is_null());
        // A NULL logger is allowed: nothing is logged.
        let silent = fmi2CallbackFunctions {
            logger: None,
            ..functions
        };
        let c = fmi2Instantiate(name.as_ptr(), 1, g.as_ptr(), u.as_ptr(), &silent, 0, 1);
        assert!(!c.is_null());
        assert_eq!(fmi2DoStep(c, 0.0, 1.0, 0), fmi2Error);
        fmi2FreeInstance(c);
    }
    assert_eq!(
        log.lock().unwrap().len(),
        3,
        "one message per logged NULL argument"
    );
}

#[test]
fn non_finite_and_invalid_inputs_are_errors_naming_the_variable() {
    let dp = design();
    let vars = variables(&dp);
    let setpoint = vars.real_vr("setpoint.z").unwrap();
    let output = vars.real_vr("position.z").unwrap();
    for (vr, value, needle) in [
        (setpoint, f64::NAN, "setpoint.z: value NaN is not finite"),
        (
            vars.real_vr("force_ext[3]").unwrap(),
            f64::INFINITY,
            "force_ext[3]: value inf is not finite",
        ),
        (output, 1.0, "position.z is an output"),
        (999, 1.0, "unknown Real value reference 999"),
    ] {
        let fmu = Fmu::instantiate(&dp);
        fmu.initialize();
        assert_eq!(fmu.set(vr, value), fmi2Error);
        assert!(
            fmu.messages().iter().any(|m| m.contains(needle)),
            "{:?}",
            fmu.messages()
        );
    }
    for (t, h, needle) in [
        (0.0, f64::NAN, "must be finite"),
        (0.0, 0.0, "step > 0"),
        (0.0, -1e-3, "step > 0"),
        (1.0, 1e-3, "differs from the FMU time"),
    ] {
        let fmu = Fmu::instantiate(&dp);
        fmu.initialize();
        assert_eq!(fmu.step(t, h), fmi2Error);
        assert!(
            fmu.messages().iter().any(|m| m.contains(needle)),
            "{:?}",
            fmu.messages()
        );
    }
    // Past a declared stop time.
    let fmu = Fmu::instantiate(&dp);
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 1, 0.01), fmi2OK);
        fmi2EnterInitializationMode(fmu.c);
        fmi2ExitInitializationMode(fmu.c);
    }
    assert_eq!(fmu.step(0.0, 0.01), fmi2OK);
    assert_eq!(fmu.step(0.01, 0.01), fmi2Error);
    assert!(fmu.messages().iter().any(|m| m.contains("passes stopTime")));
}

#[test]
fn internal_actuation_is_a_fixed_parameter() {
    let dp = design();
    let vr = variables(&dp).internal_actuation_vr;
    let fmu = Fmu::instantiate(&dp);
    let get = || {
        let mut v = -1;
        assert_eq!(unsafe { fmi2GetBoolean(fmu.c, &vr, 1, &mut v) }, fmi2OK);
        v
    };
    unsafe {
        assert_eq!(fmi2SetBoolean(fmu.c, &vr, 1, &fmi2False), fmi2OK);
    }
    fmu.initialize();
    assert_eq!(get(), fmi2False);
    unsafe {
        assert_eq!(fmi2SetBoolean(fmu.c, &vr, 1, &fmi2True), fmi2Error);
    }
    assert!(fmu.messages().iter().any(|m| m.contains("fixed parameter")));
    unsafe { fmi2Reset(fmu.c) };
    fmu.initialize();
    assert_eq!(get(), fmi2True, "fmi2Reset restores the start value");
}

#[test]
fn logging_honours_logging_on_and_categories_and_passes_percent_signs_verbatim() {
    let dp = design();
    let fmu = Fmu::instantiate(&dp); // loggingOn = false
    fmu.initialize();
    assert!(
        fmu.messages().is_empty(),
        "no info lines with logging off: {:?}",
        fmu.messages()
    );
    let all = CString::new("logAll").unwrap();
    let error_only = CString::new("logStatusError").unwrap();
    let unknown = CString::new("logEverything").unwrap();
    unsafe {
        assert_eq!(
            fmi2SetDebugLogging(fmu.c, 1, 1, [all.as_ptr()].as_ptr()),
            fmi2OK
        );
    }
    assert_eq!(fmu.step(0.0, 1e-3), fmi2OK);
    let lines = fmu.log.lock().unwrap().clone();
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert_eq!((lines[0].0, lines[0].1.as_str()), (fmi2OK, "logAll"));
    assert!(lines[0].2.starts_with("fmi2DoStep: t = 0"));
    unsafe {
        assert_eq!(
            fmi2SetDebugLogging(fmu.c, 0, 1, [all.as_ptr()].as_ptr()),
            fmi2OK
        );
        assert_eq!(
            fmi2SetDebugLogging(fmu.c, 1, 1, [error_only.as_ptr()].as_ptr()),
            fmi2OK
        );
    }
    fmu.log.lock().unwrap().clear();
    assert_eq!(fmu.step(1e-3, 1e-3), fmi2OK);
    assert!(
        fmu.messages().is_empty(),
        "logAll switched off: {:?}",
        fmu.messages()
    );
    unsafe {
        // Issue 17 item 10: an unknown category is a warning, not an error state.
        assert_eq!(
            fmi2SetDebugLogging(fmu.c, 1, 1, [unknown.as_ptr()].as_ptr()),
            fmi2Warning
        );
    }
    let last = fmu.log.lock().unwrap().last().cloned().unwrap();
    assert_eq!((last.0, last.1.as_str()), (fmi2Warning, "logStatusWarning"));
    assert!(last.2.contains("unknown log category \"logEverything\""));
    assert_eq!(
        fmu.step(2e-3, 1e-3),
        fmi2OK,
        "still stepping after the warning"
    );

    // An instance created with loggingOn = true traces its lifecycle; the resource path of the
    // tests contains "%" and a space, which must arrive unformatted (the FMU passes "%s", msg).
    let dir_res = resources(&dp);
    let (dir, g) = (dir_res.dir.clone(), dir_res.guid.clone());
    let log: Box<Log> = Box::default();
    let functions = callbacks(&log);
    let (name, g, u) = (
        CString::new("traced").unwrap(),
        CString::new(g).unwrap(),
        CString::new(file_uri(&dir)).unwrap(),
    );
    unsafe {
        let c = fmi2Instantiate(name.as_ptr(), 1, g.as_ptr(), u.as_ptr(), &functions, 0, 1);
        assert!(!c.is_null());
        fmi2FreeInstance(c);
    }
    let lines = log.lock().unwrap().clone();
    assert!(lines[0].2.contains("with%20space%25"), "{lines:?}");
    assert!(lines.iter().any(|l| l.2 == "fmi2FreeInstance"));
}
