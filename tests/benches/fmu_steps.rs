//! Steps per second through the Rust importer: 1 s of simulated closed loop of the fixture at its
//! 20 kHz controller rate, with the communication step equal to the controller step (50 us, 20,000
//! fmi2DoStep calls) and ten times larger (500 us, 2,000 calls). Each DoStep is followed by a
//! fmi2GetReal of every output, as in `optimizer simulate`.
//!
//! Run: `cargo bench -p stage-integration-tests --bench fmu_steps`.

use design_point::DesignPoint;
use fmi_host::Fmu;
use fmi_host::{write_zip_atomically, TempDir};
use model_description::Causality;
use optimizer::{fmu_binary, fmu_entries};
use std::time::Instant;

fn main() {
    let fixture = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/design-point.json");
    let point = DesignPoint::from_json(&std::fs::read_to_string(fixture).unwrap()).unwrap();
    let dir = TempDir::new("stage-fmu-bench").unwrap();
    let path = dir.path().join("stage.fmu");
    write_zip_atomically(&path, &fmu_entries(&point, &fmu_binary().unwrap()).unwrap()).unwrap();
    let fmu = Fmu::open(&path).unwrap();
    let outputs: Vec<u32> = fmu
        .variables_with(Causality::Output)
        .iter()
        .map(|v| v.value_reference)
        .collect();
    let setpoint = [fmu.variable("setpoint.z").unwrap().value_reference];
    let controller_step = point.sample_time_s;
    println!(
        "FMU closed loop, 1 s simulated, controller at {:.0} Hz",
        1.0 / controller_step
    );
    for factor in [1usize, 10] {
        let h = controller_step * factor as f64;
        let n = (1.0 / h).round() as usize;
        let mut best = f64::INFINITY;
        for _ in 0..3 {
            let mut instance = fmu.instantiate("bench").unwrap();
            instance.enter_initialization(0.0, None).unwrap();
            instance.set_real(&setpoint, &[1e-6]).unwrap();
            instance.exit_initialization().unwrap();
            let mut values = vec![0.0; outputs.len()];
            let start = Instant::now();
            for k in 0..n {
                instance.do_step(k as f64 * h, h).unwrap();
                instance.get_real(&outputs, &mut values).unwrap();
            }
            best = best.min(start.elapsed().as_secs_f64());
            assert!(values.iter().all(|v| v.is_finite()));
        }
        println!(
            "  communication step {:>6.0} us: {n:>6} DoSteps in {:.3} ms -> {:.3e} DoSteps/s, {:.3e} controller steps/s, {:.0}x real time",
            h * 1e6,
            best * 1e3,
            n as f64 / best,
            (1.0 / controller_step) / best,
            1.0 / best
        );
    }
}
