//! 1,100 load / instantiate / step / free / unload cycles in one process: no crash, no growing
//! memory, no leftover temporary directories.

mod common;

use common::{fixture, started, step_through, Scratch};
use fmi_host::Fmu;
use fmi_host::{Binary, Instance, InstanceSpec};

fn resident_kib() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("VmRSS:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

#[test]
fn load_instantiate_free_unload_cycles_do_not_leak() {
    let scratch = Scratch::new();
    // A private copy of the binary and its resources, so no other handle keeps the library
    // loaded: every cycle maps and unmaps it for real.
    let library = scratch.dir.path().join("cycle_stage.so");
    let guid = {
        let fmu = Fmu::open(&scratch.export(&fixture(), "stage")).unwrap();
        let entry = fmi_host::binary_entry(fmu.model_identifier());
        std::fs::copy(fmu.extracted_dir().join(entry), &library).unwrap();
        fmu.description().guid.clone()
    };
    let resources = scratch.dir.path().join("resources");
    std::fs::create_dir_all(&resources).unwrap();
    std::fs::write(resources.join("design.json"), fixture().to_json()).unwrap();
    let resource_uri = fmi_host::file_uri(&resources).unwrap();
    let is_mapped = || {
        std::fs::read_to_string("/proc/self/maps")
            .unwrap()
            .contains("cycle_stage.so")
    };
    let cycle = || {
        // dlopen ... dlclose of the binary around a full instance life.
        let binary = Binary::load(&library).unwrap();
        let spec = InstanceSpec {
            instance_name: "cycle",
            guid: &guid,
            resource_uri: &resource_uri,
            logging_on: false,
        };
        let mut instance = Instance::new(binary, &spec).unwrap();
        instance.enter_initialization(0.0, None).unwrap();
        instance.exit_initialization().unwrap();
        instance.do_step(0.0, 1e-4).unwrap();
        instance.terminate().unwrap();
        assert!(is_mapped());
    };
    // Warm up allocator pools and lazily initialized runtime state before measuring.
    for _ in 0..100 {
        cycle();
    }
    let before = resident_kib();
    for _ in 0..1000 {
        cycle();
    }
    let growth = resident_kib().saturating_sub(before);
    eprintln!("VmRSS growth over 1,000 cycles: {growth} KiB");
    // dlclose really unloaded the binary (it is not pinned in memory).
    assert!(
        !is_mapped(),
        "the FMU binary stays mapped after its last handle was closed"
    );
    // One leaked instance (plant and controller state, buffers) or one unreleased mapping of the
    // binary would cost >= 1 KiB per cycle, i.e. >= 1 MiB over 1,000 cycles.
    assert!(
        growth < 1024,
        "VmRSS grew by {growth} KiB over 1,000 cycles"
    );
}

#[test]
fn reopening_the_fmu_cleans_up_its_temporary_directory() {
    let scratch = Scratch::new();
    let path = scratch.export(&fixture(), "stage");
    let mut dirs = Vec::new();
    for _ in 0..20 {
        let fmu = Fmu::open(&path).unwrap();
        let mut instance = started(&fmu, "reopen", "z", 1e-6);
        let rows = step_through(&fmu, &mut instance, &[0.0, 1e-4]);
        assert!(rows[0].iter().all(|v| v.is_finite()));
        dirs.push(fmu.extracted_dir().to_path_buf());
    }
    assert!(
        dirs.iter().all(|d| !d.exists()),
        "extracted directories are removed on drop"
    );
}
