//! A fuzz harness of our own over the FMU's C API (issue 17): random call sequences with random,
//! often hostile arguments (huge, negative, NaN step sizes; unknown value references; unknown log
//! categories; mutated serialized states), fixed seed (`fastrand`'s generator, as in
//! tests/tests/fuzz_archive.rs), bounded in count and in time. Holds: no call panics (no
//! fmi2Fatal), every call returns in bounded time, an accepted serialized state is one the FMU
//! wrote, and fmi2Reset always recovers the instance.

mod common;

use common::*;
use fmu_stage_binary::fmi2Status::{fmi2Fatal, fmi2OK};
use fmu_stage_binary::*;
use std::ffi::CString;
use std::ptr::null_mut;
use std::time::{Duration, Instant};

/// A hostile real: a special value (signed zeros, huge, NaN, infinite), a small step-like value,
/// or any bit pattern.
fn real(rng: &mut fastrand::Rng) -> f64 {
    const SPECIAL: [f64; 10] = [
        0.0,
        -0.0,
        1e-4,
        -1.0,
        1e3,
        1e9,
        1e300,
        f64::MAX,
        f64::NAN,
        f64::INFINITY,
    ];
    match rng.u64(..3) {
        0 => SPECIAL[rng.usize(..SPECIAL.len())],
        1 => (rng.u64(..1000) as f64) * 1e-5,
        _ => f64::from_bits(rng.u64(..)),
    }
}

const SEQUENCES: usize = 1000;
const CALLS_PER_SEQUENCE: usize = 40;
/// The slowest call may take this long (a step of up to MAX_TICKS_PER_STEP ticks included).
const MAX_CALL: Duration = Duration::from_secs(2);
const BUDGET: Duration = Duration::from_secs(30);

#[test]
fn random_call_sequences_never_panic_hang_or_accept_forged_states() {
    let dp = design();
    let res = resources(&dp);
    let uri = file_uri(&res.dir);
    let categories = [
        CString::new("logAll").unwrap(),
        CString::new("logStatusError").unwrap(),
        CString::new("logEverything").unwrap(),
        CString::new("").unwrap(),
    ];
    let n_real = fmu_stage::variables::variables(&dp).real.len() as u64;
    let mut rng = fastrand::Rng::with_seed(0x5eed_0017);
    let started = Instant::now();
    let mut calls = 0usize;
    let mut saved: Vec<Vec<fmi2Byte>> = Vec::new();
    for _ in 0..SEQUENCES {
        let fmu = Fmu::instantiate_with(&uri, &res.guid, fmi2CoSimulation).unwrap();
        let mut time = 0.0f64;
        for _ in 0..CALLS_PER_SEQUENCE {
            let call = rng.u64(..14);
            let before = Instant::now();
            let status = unsafe {
                match call {
                    0 => {
                        fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, rng.u64(..2) as i32, real(&mut rng))
                    }
                    1 => fmi2EnterInitializationMode(fmu.c),
                    2 => fmi2ExitInitializationMode(fmu.c),
                    3 | 4 => {
                        // Mostly on the FMU's time, sometimes anywhere.
                        let t = if rng.u64(..4) == 0 {
                            real(&mut rng)
                        } else {
                            time
                        };
                        let h = if rng.u64(..2) == 0 {
                            1e-4 * (1 + rng.u64(..20)) as f64
                        } else {
                            real(&mut rng)
                        };
                        let status = fmi2DoStep(fmu.c, t, h, 0);
                        if status == fmi2OK {
                            time = t + h;
                        }
                        status
                    }
                    5 => {
                        let vr = rng.u64(..n_real + 3) as u32;
                        fmi2SetReal(fmu.c, &vr, 1, &real(&mut rng))
                    }
                    6 => {
                        let vr = rng.u64(..n_real + 3) as u32;
                        fmi2GetReal(fmu.c, &vr, 1, &mut 0.0)
                    }
                    7 => {
                        let k = rng.u64(..categories.len() as u64) as usize;
                        fmi2SetDebugLogging(
                            fmu.c,
                            rng.u64(..2) as i32,
                            1,
                            [categories[k].as_ptr()].as_ptr(),
                        )
                    }
                    8 => fmi2GetStatus(fmu.c, rng.u64(..5) as i32, &mut fmi2OK),
                    9 => {
                        let mut state = null_mut();
                        let mut status = fmi2GetFMUstate(fmu.c, &mut state);
                        let mut size = 0;
                        if status == fmi2OK {
                            status = fmi2SerializedFMUstateSize(fmu.c, state, &mut size);
                        }
                        if status == fmi2OK {
                            let mut bytes = vec![0 as fmi2Byte; size];
                            status = fmi2SerializeFMUstate(fmu.c, state, bytes.as_mut_ptr(), size);
                            if status == fmi2OK && saved.len() < 64 {
                                saved.push(bytes);
                            }
                        }
                        if !state.is_null() {
                            fmi2FreeFMUstate(fmu.c, &mut state);
                        }
                        status
                    }
                    10 if !saved.is_empty() => {
                        let k = rng.u64(..saved.len() as u64) as usize;
                        let mut bytes = saved[k].clone();
                        let mutated = rng.u64(..2) == 0;
                        if mutated {
                            match rng.u64(..3) {
                                0 => {
                                    let i = rng.u64(..bytes.len() as u64) as usize;
                                    bytes[i] ^= (1u8 << rng.u64(..8)) as fmi2Byte;
                                }
                                1 => bytes.truncate(rng.u64(..bytes.len() as u64) as usize),
                                _ => bytes.push(rng.u64(..) as fmi2Byte),
                            }
                        }
                        let mut state = null_mut();
                        let status =
                            fmi2DeSerializeFMUstate(fmu.c, bytes.as_ptr(), bytes.len(), &mut state);
                        assert!(
                            !(mutated && status == fmi2OK),
                            "a mutated state was accepted"
                        );
                        if status == fmi2OK && fmi2SetFMUstate(fmu.c, state) == fmi2OK {
                            let mut t = 0.0;
                            fmi2GetRealStatus(fmu.c, fmi2LastSuccessfulTime, &mut t);
                            time = t;
                        }
                        if !state.is_null() {
                            fmi2FreeFMUstate(fmu.c, &mut state);
                        }
                        status
                    }
                    11 => fmi2Terminate(fmu.c),
                    12 => {
                        time = 0.0;
                        fmi2Reset(fmu.c)
                    }
                    _ => fmi2GetRealStatus(fmu.c, fmi2LastSuccessfulTime, &mut 0.0),
                }
            };
            calls += 1;
            assert_ne!(status, fmi2Fatal, "call {call}: {:?}", fmu.messages());
            assert!(
                before.elapsed() < MAX_CALL,
                "call {call} took {:?}",
                before.elapsed()
            );
        }
        // Whatever happened, fmi2Reset brings the instance back to a usable state.
        assert_eq!(unsafe { fmi2Reset(fmu.c) }, fmi2OK, "{:?}", fmu.messages());
        fmu.initialize();
        assert_eq!(fmu.step(0.0, 1e-3), fmi2OK);
        assert!(
            started.elapsed() < BUDGET,
            "fuzzing took {:?}",
            started.elapsed()
        );
    }
    assert_eq!(calls, SEQUENCES * CALLS_PER_SEQUENCE);
}
