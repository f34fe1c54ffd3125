//! The importer's handling of FMI statuses (FMI 2.0 section 2.1.3), against a mock binary
//! (tests/mock/status_fmu.c, compiled here with the system C compiler) whose fmi2DoStep returns
//! the status named by the instance: Warning -> logged, stepping goes on; Discard -> an error,
//! the instance is terminated and freed on drop; Error -> freed at once, no further calls;
//! Fatal -> no further call at all, not even fmi2FreeInstance.

mod common;

use common::Scratch;
use fmi_host::{Binary, Instance, InstanceSpec, Status};
use std::path::{Path, PathBuf};
use std::process::Command;

fn build_mock(scratch: &Scratch) -> PathBuf {
    let source = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/mock/status_fmu.c");
    let library = scratch.dir.path().join("status_fmu.so");
    let compiler = std::env::var("CC").unwrap_or_else(|_| "cc".into());
    let status = Command::new(&compiler)
        .args(["-shared", "-fPIC", "-o"])
        .arg(&library)
        .arg(&source)
        .status()
        .unwrap_or_else(|e| panic!("cannot run the C compiler {compiler:?} (set CC): {e}"));
    assert!(status.success(), "compiling {}", source.display());
    library
}

/// (DoStep, Terminate, FreeInstance) call counts of the loaded mock.
fn counts(library: &Path) -> (i32, i32, i32) {
    // SAFETY: the mock exports these three ints; dlopen of a loaded library returns the same
    // handle, so these are the counters the importer's calls update.
    unsafe {
        let lib = libloading::Library::new(library).unwrap();
        let read = |name: &[u8]| **lib.get::<*const i32>(name).unwrap();
        (
            read(b"mock_step_count\0"),
            read(b"mock_terminate_count\0"),
            read(b"mock_free_count\0"),
        )
    }
}

fn instance(binary: &std::sync::Arc<Binary>, name: &str) -> Instance {
    let spec = InstanceSpec {
        instance_name: name,
        guid: "{mock}",
        resource_uri: "file:///tmp/",
        logging_on: true,
    };
    let mut instance = Instance::new(binary.clone(), &spec).unwrap();
    instance.enter_initialization(0.0, None).unwrap();
    instance.exit_initialization().unwrap();
    instance
}

#[test]
fn statuses_are_handled_as_fmi_2_prescribes() {
    let scratch = Scratch::new();
    let library = build_mock(&scratch);
    let binary = Binary::load(&library).unwrap();

    // Warning: stepping goes on; the message was formatted by the C shim (printf arguments).
    let mut warning = instance(&binary, "warning");
    warning.do_step(0.0, 0.5).unwrap();
    warning.do_step(0.5, 0.5).unwrap();
    let log = warning.log();
    assert!(log.iter().any(|r| r.message == "step 2 at t = 0.5 s: mock status" && r.status == Status::Warning), "{log:?}");
    drop(warning);
    let (steps, terminates, frees) = counts(&library);
    assert_eq!(
        (steps, terminates, frees),
        (2, 1, 1),
        "after a warning: terminated and freed normally"
    );

    // Discard: an error naming the status and the message; terminated and freed on drop.
    let mut discard = instance(&binary, "discard");
    let err = discard.do_step(0.0, 0.5).unwrap_err();
    assert_eq!(err.status, Status::Discard);
    assert!(
        err.to_string().contains("fmi2DoStep returned fmi2Discard")
            && err.to_string().contains("mock status"),
        "{err}"
    );
    drop(discard);
    assert_eq!(counts(&library), (3, 2, 2));

    // Error: freed at once (no fmi2Terminate in the error state); later calls are refused
    // without reaching the FMU.
    let mut error = instance(&binary, "error");
    let err = error.do_step(0.0, 0.5).unwrap_err();
    assert_eq!(err.status, Status::Error);
    assert_eq!(counts(&library), (4, 2, 3), "freed right after fmi2Error");
    let again = error.do_step(0.5, 0.5).unwrap_err();
    assert!(again.to_string().contains("no longer usable"), "{again}");
    drop(error);
    assert_eq!(
        counts(&library),
        (4, 2, 3),
        "no call after the instance was freed"
    );

    // Fatal: no further call, not even fmi2FreeInstance.
    let mut fatal = instance(&binary, "fatal");
    let err = fatal.do_step(0.0, 0.5).unwrap_err();
    assert_eq!(err.status, Status::Fatal);
    assert!(fatal.do_step(0.5, 0.5).is_err());
    drop(fatal);
    assert_eq!(
        counts(&library),
        (5, 2, 3),
        "nothing called after fmi2Fatal"
    );
}
