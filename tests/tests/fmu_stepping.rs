//! Stepping properties of the FMU through the Rust importer: independence of the communication
//! step, bit-exact state save/restore, independent instances in one process.

mod common;

use common::{fixture, started, step_through, Scratch};
use fmi_host::Fmu;

fn open_fixture(scratch: &Scratch) -> Fmu {
    Fmu::open(&scratch.export(&fixture(), "stage")).unwrap()
}

/// Communication points k h for k = 0..=n.
fn grid(h: f64, n: usize) -> Vec<f64> {
    (0..=n).map(|k| k as f64 * h).collect()
}

fn max_abs(rows: &[Vec<f64>]) -> f64 {
    rows.iter().flatten().fold(0.0, |m: f64, v| m.max(v.abs()))
}

#[test]
fn results_do_not_depend_on_the_communication_step() {
    let scratch = Scratch::new();
    let fmu = open_fixture(&scratch);
    let run = |points: &[f64]| {
        let mut instance = started(&fmu, "run", "z", 1e-6);
        step_through(&fmu, &mut instance, points)
    };
    // 20 ms: 200 steps of 1e-4, 20 of 1e-3, and variable steps 1e-4, 2e-4, 3e-4, 4e-4 (sum 1e-3)
    // repeated, every one a multiple of the 50 us controller period.
    let fine = run(&grid(1e-4, 200));
    let coarse = run(&grid(1e-3, 20));
    let mut variable = vec![0.0];
    for block in 0..20 {
        let start = block as f64 * 1e-3;
        for offset in [1e-4, 3e-4, 6e-4, 1e-3] {
            variable.push(start + offset);
        }
    }
    let variable_run = run(&variable);
    let scale = max_abs(&fine);
    assert!(scale > 0.0);
    for k in 0..20 {
        let (a, b, c) = (&fine[10 * k + 9], &coarse[k], &variable_run[4 * k + 3]);
        for i in 0..a.len() {
            // The controller grid and the exact plant blocks make the trajectory independent of
            // the communication step; what remains is the rounding of splitting a hold interval.
            assert!(
                (a[i] - b[i]).abs() <= 1e-12 * scale,
                "t = {} ms, output {i}: {} vs {}",
                k + 1,
                a[i],
                b[i]
            );
            assert!(
                (a[i] - c[i]).abs() <= 1e-12 * scale,
                "t = {} ms, output {i}: {} vs {}",
                k + 1,
                a[i],
                c[i]
            );
        }
    }
}

#[test]
fn restoring_a_saved_state_reproduces_the_trajectory_bit_for_bit() {
    let scratch = Scratch::new();
    let fmu = open_fixture(&scratch);
    let mut instance = started(&fmu, "state", "theta_x", 1e-5);
    step_through(&fmu, &mut instance, &grid(1e-4, 37));
    let t0 = 37.0 * 1e-4;
    let later: Vec<f64> = (0..=50).map(|k| t0 + k as f64 * 1e-4).collect();
    let saved = instance.get_state().unwrap();
    let bytes = instance.serialize_state(&saved).unwrap();
    let first = step_through(&fmu, &mut instance, &later);
    // In-memory state.
    instance.set_state(&saved).unwrap();
    let again = step_through(&fmu, &mut instance, &later);
    assert_eq!(bits(&first), bits(&again));
    // Serialized state, restored into the same instance and into a fresh one.
    let restored = instance.deserialize_state(&bytes).unwrap();
    instance.set_state(&restored).unwrap();
    assert_eq!(
        bits(&first),
        bits(&step_through(&fmu, &mut instance, &later))
    );
    let mut fresh = started(&fmu, "fresh", "z", 0.0);
    let in_fresh = fresh.deserialize_state(&bytes).unwrap();
    fresh.set_state(&in_fresh).unwrap();
    assert_eq!(bits(&first), bits(&step_through(&fmu, &mut fresh, &later)));
    instance.free_state(saved).unwrap();
    instance.free_state(restored).unwrap();
    fresh.free_state(in_fresh).unwrap();
}

fn bits(rows: &[Vec<f64>]) -> Vec<Vec<u64>> {
    rows.iter()
        .map(|r| r.iter().map(|v| v.to_bits()).collect())
        .collect()
}

#[test]
fn two_instances_in_one_process_are_independent() {
    let scratch = Scratch::new();
    let fmu = open_fixture(&scratch);
    let points = grid(1e-4, 100);
    let alone = {
        let mut a = started(&fmu, "alone", "z", 1e-6);
        step_through(&fmu, &mut a, &points)
    };
    // Interleave a stepped instance with one at rest, one step each in turn.
    let mut a = started(&fmu, "a", "z", 1e-6);
    let mut b = started(&fmu, "b", "theta_y", 0.0);
    let mut a_rows = Vec::new();
    let mut b_rows = Vec::new();
    for w in points.windows(2) {
        a_rows.extend(step_through(&fmu, &mut a, w));
        b_rows.extend(step_through(&fmu, &mut b, w));
    }
    assert_eq!(
        bits(&alone),
        bits(&a_rows),
        "instance a is not affected by b"
    );
    assert_eq!(max_abs(&b_rows), 0.0, "instance b stays at rest");
}
