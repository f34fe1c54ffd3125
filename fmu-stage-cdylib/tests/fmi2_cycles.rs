//! 1,100 instantiate/step/free cycles in one process (its own test binary, so no other test
//! allocates concurrently and the resident-memory reading is meaningful).

mod common;

use common::*;
use fmu_stage_binary::fmi2Status::fmi2OK;
use fmu_stage_binary::*;
use std::ptr::null_mut;

fn resident_kib() -> usize {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap();
    let pages: usize = statm.split_whitespace().nth(1).unwrap().parse().unwrap();
    pages * 4
}

#[test]
fn eleven_hundred_instantiate_free_cycles_do_not_grow_memory() {
    let dp = design();
    let dir_res = resources(&dp);
    let (dir, g) = (dir_res.dir.clone(), dir_res.guid.clone());
    let uri = file_uri(&dir);
    let cycle = || {
        let mut fmu = Fmu::instantiate_with(&uri, &g, fmi2CoSimulation).unwrap();
        fmu.initialize();
        assert_eq!(fmu.step(0.0, 1e-3), fmi2OK);
        let mut state = null_mut();
        unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut state), fmi2OK) }; // freed with the instance
        fmu.free();
    };
    for _ in 0..100 {
        cycle();
    }
    let before = resident_kib();
    for _ in 0..1000 {
        cycle();
    }
    let grown = resident_kib().saturating_sub(before);
    assert!(
        grown < 1024,
        "resident memory grew by {grown} KiB over 1000 cycles"
    );
}
