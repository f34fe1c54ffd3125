//! The importer's extraction folders (`tempfile` directories under the system temporary
//! directory) are removed on every path out of `Fmu::open` and `System::open`: after use, and
//! when opening fails after the folder was made (a binary the loader refuses, an entry that
//! leaves the folder, an SSP component whose FMU is missing).
//!
//! One test in its own binary: it points TMPDIR at a private folder, which is process-wide.

mod common;

use common::{fixture, Scratch};
use fmi_host::ssp::{write_ssd, Component, SystemStructure, SSD_ENTRY};
use fmi_host::{binary_entry, write_zip_atomically, Fmu, System};

fn entries_in(dir: &std::path::Path) -> usize {
    std::fs::read_dir(dir).unwrap().count()
}

#[test]
fn extraction_folders_are_removed_after_use_and_on_every_error() {
    let scratch = Scratch::new();
    let good = scratch.export(&fixture(), "good");
    let mut junk_binary = Scratch::fixture_entries();
    let binary = binary_entry(fmu_stage::variables::MODEL_IDENTIFIER);
    for (name, bytes) in &mut junk_binary {
        if *name == binary {
            *bytes = b"not a shared library".to_vec();
        }
    }
    let junk_binary = scratch.write("junk-binary", &junk_binary);
    let mut slip = Scratch::fixture_entries();
    slip.push(("../outside.txt".to_string(), b"x".to_vec()));
    let slip = scratch.write("slip", &slip);
    let system = SystemStructure {
        name: "missing".into(),
        description: None,
        components: vec![Component {
            name: "stage".into(),
            source: "resources/missing.fmu".into(),
            connectors: Vec::new(),
        }],
        connections: Vec::new(),
        parameters: Vec::new(),
        start_time_s: None,
        stop_time_s: None,
    };
    let ssp = scratch.dir.path().join("missing.ssp");
    write_zip_atomically(
        &ssp,
        &[(
            SSD_ENTRY.to_string(),
            write_ssd(&system, "test").into_bytes(),
        )],
    )
    .unwrap();

    let tmp = scratch.dir.path().join("tmp");
    std::fs::create_dir(&tmp).unwrap();
    std::env::set_var("TMPDIR", &tmp);
    assert_eq!(std::env::temp_dir(), tmp);

    let fmu = Fmu::open(&good).unwrap();
    assert!(fmu.extracted_dir().starts_with(&tmp));
    assert_eq!(entries_in(&tmp), 1, "one extraction folder while open");
    drop(fmu);
    assert_eq!(entries_in(&tmp), 0, "removed on drop");

    let message = format!("{:#}", Fmu::open(&junk_binary).err().expect("refused"));
    assert!(message.contains("cannot load FMU binary"), "{message}");
    assert_eq!(entries_in(&tmp), 0, "removed when the binary is refused");

    let message = format!("{:#}", Fmu::open(&slip).err().expect("refused"));
    assert!(
        message.contains("leaves the extraction folder"),
        "{message}"
    );
    assert_eq!(entries_in(&tmp), 0, "removed when an entry is refused");

    let message = format!("{:#}", System::open(&ssp).err().expect("refused"));
    assert!(message.contains("is not in the SSP archive"), "{message}");
    assert_eq!(entries_in(&tmp), 0, "removed when a component is missing");
}
