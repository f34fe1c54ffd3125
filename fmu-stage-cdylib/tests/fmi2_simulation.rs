//! What the FMU computes, through the exported functions: agreement with an independent
//! sampled-data reference (nalgebra matrix exponential of the whole plant), independence of the
//! communication step, bit-exact FMU state save/restore/serialize, independent instances,
//! Newton's law with internal actuation off, zero steady-state error, no time drift.

mod common;

use common::*;
use design_point::controller;
use design_point::DesignPoint;
use fmu_stage::variables::variables;
use fmu_stage::Model;
use fmu_stage_binary::fmi2Status::{fmi2Error, fmi2OK};
use fmu_stage_binary::*;
use nalgebra::{DMatrix, DVector};
use std::ptr::null_mut;

/// Recomputes the checksum closing a serialized FMU state (after a deliberate patch).
fn reseal(bytes: &mut [fmi2Byte]) {
    let n = bytes.len();
    let raw: Vec<u8> = bytes[..n - 8].iter().map(|&b| b as u8).collect();
    let sum = fmi2_cs::state_checksum(&raw).to_le_bytes();
    for (b, s) in bytes[n - 8..].iter_mut().zip(sum) {
        *b = s as fmi2Byte;
    }
}

/// A serialized FMU state of `fmu` after a few steps.
fn serialized_after_steps(fmu: &Fmu) -> Vec<fmi2Byte> {
    fmu.initialize();
    for k in 0..20 {
        assert_eq!(fmu.step(k as f64 * 1e-3, 1e-3), fmi2OK);
    }
    let (mut state, mut size) = (null_mut(), 0);
    unsafe {
        assert_eq!(fmi2GetFMUstate(fmu.c, &mut state), fmi2OK);
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, state, &mut size), fmi2OK);
        let mut bytes = vec![0 as fmi2Byte; size];
        assert_eq!(
            fmi2SerializeFMUstate(fmu.c, state, bytes.as_mut_ptr(), size),
            fmi2OK
        );
        bytes
    }
}

// Issue 17 item 4: 36-71 of 100 bit-flipped state buffers were accepted. Every single bit flip
// (of every byte) is refused now, by the checksum or the header.
#[test]
fn every_bit_flip_of_a_serialized_state_is_refused() {
    let dp = common::design();
    let fmu = Fmu::instantiate(&dp);
    let bytes = serialized_after_steps(&fmu);
    let target = Fmu::instantiate(&dp);
    for i in 0..bytes.len() {
        for bit in 0..8 {
            let mut flipped = bytes.clone();
            flipped[i] ^= (1u8 << bit) as fmi2Byte;
            let mut s = null_mut();
            let status = unsafe {
                fmi2DeSerializeFMUstate(target.c, flipped.as_ptr(), flipped.len(), &mut s)
            };
            assert_eq!(status, fmi2Error, "byte {i} bit {bit} accepted");
            unsafe { fmi2Reset(target.c) };
        }
    }
    let mut s = null_mut();
    let status = unsafe { fmi2DeSerializeFMUstate(target.c, bytes.as_ptr(), bytes.len(), &mut s) };
    assert_eq!(
        status,
        fmi2OK,
        "the intact buffer loads: {:?}",
        target.messages()
    );
}

// Issue 17 item 4: a state whose time (or start time) was patched to -1e9 was accepted and the
// next fmi2DoStep(0.001, 5e-5) never returned. Refused now, even with a valid checksum.
#[test]
fn a_state_with_a_patched_time_is_refused_even_when_resealed() {
    let dp = common::design();
    let fmu = Fmu::instantiate(&dp);
    let bytes = serialized_after_steps(&fmu);
    // Layout: 20-byte wrapper header, then the stage body: magic (8), GUID length (8), GUID,
    // four lengths (32), start time, time.
    let guid_len = u64::from_le_bytes(std::array::from_fn(|k| bytes[28 + k] as u8)) as usize;
    let start_at = 20 + 16 + guid_len + 32;
    for (name, at) in [("start time", start_at), ("time", start_at + 8)] {
        let mut patched = bytes.clone();
        for (b, v) in patched[at..at + 8].iter_mut().zip((-1e9f64).to_le_bytes()) {
            *b = v as fmi2Byte;
        }
        reseal(&mut patched);
        let target = Fmu::instantiate(&dp);
        let mut s = null_mut();
        let status =
            unsafe { fmi2DeSerializeFMUstate(target.c, patched.as_ptr(), patched.len(), &mut s) };
        assert_eq!(status, fmi2Error, "{name} patched to -1e9 accepted");
        assert!(
            target.messages().iter().any(|m| m.contains("inconsistent")),
            "{name}: {:?}",
            target.messages()
        );
    }
}

// Issue 17 item 4: fmi2DoStep with h = 1e9, 1e300 or DBL_MAX ran without end. Refused at once
// (fmi2Error naming the limit); a step just within the limit still runs.
#[test]
fn huge_communication_steps_are_refused_quickly() {
    let dp = common::design();
    let started = std::time::Instant::now();
    for h in [1e9, 1e300, f64::MAX, 1e3] {
        let fmu = Fmu::instantiate(&dp);
        fmu.initialize();
        assert_eq!(fmu.step(0.0, h), fmi2Error, "h = {h}");
        assert!(
            fmu.messages()
                .iter()
                .any(|m| m.contains("MAX_TICKS_PER_STEP")),
            "{:?}",
            fmu.messages()
        );
    }
    assert!(
        started.elapsed().as_secs_f64() < 5.0,
        "{:?}",
        started.elapsed()
    );
    let fmu = Fmu::instantiate(&dp);
    fmu.initialize();
    let limit = fmu_stage::MAX_TICKS_PER_STEP as f64 * dp.sample_time_s;
    assert_eq!(fmu.step(0.0, 0.5 * limit.min(2.0)), fmi2OK);
}

/// Input schedule: (time, variable, value), applied when the communication point reaches `time`.
fn schedule() -> Vec<(f64, &'static str, f64)> {
    vec![
        (0.0, "setpoint.z", 1e-6),
        (0.01, "setpoint.theta_x", 2e-6),
        (0.02, "force_ext[2]", 0.05),
        (0.03, "setpoint.theta_y", -1e-6),
        (0.04, "force_ext[2]", 0.0),
    ]
}

fn apply_inputs(fmu: &Fmu, dp: &DesignPoint, t: f64) {
    let vars = variables(dp);
    for (at, name, value) in schedule() {
        if (at - t).abs() < 1e-12 {
            assert_eq!(fmu.set(vars.real_vr(name).unwrap(), value), fmi2OK);
        }
    }
}

fn all_vrs(dp: &DesignPoint) -> Vec<u32> {
    (0..variables(dp).real.len() as u32).collect()
}

/// Runs with the given step sequence (each step ends on the next communication point) and
/// returns the outputs at every communication point `keep` selects.
fn run(dp: &DesignPoint, points: &[f64], keep: impl Fn(f64) -> bool) -> Vec<(f64, Vec<f64>)> {
    let fmu = Fmu::instantiate(dp);
    fmu.initialize();
    let vrs = all_vrs(dp);
    let mut out = Vec::new();
    for w in points.windows(2) {
        apply_inputs(&fmu, dp, w[0]);
        if keep(w[0]) {
            out.push((w[0], fmu.get(&vrs)));
        }
        assert_eq!(fmu.step(w[0], w[1] - w[0]), fmi2OK, "{:?}", fmu.messages());
    }
    out
}

fn uniform(h: f64, stop: f64) -> Vec<f64> {
    let n = (stop / h).round() as usize;
    (0..=n).map(|k| k as f64 * h).collect()
}

/// Communication points with irregular steps (some shorter than Ts, none on the 50 us grid
/// except the millisecond marks), hitting every multiple of 1 ms exactly.
fn irregular(stop: f64) -> Vec<f64> {
    let pattern = [0.37e-4, 1.21e-4, 0.063e-4, 2.9e-4, 0.5e-4, 0.11e-4];
    let mut points = vec![0.0];
    for ms in 0..(stop / 1e-3).round() as usize {
        let (start, end) = (ms as f64 * 1e-3, (ms + 1) as f64 * 1e-3);
        let mut t = start;
        for h in pattern.iter().cycle().skip(ms % pattern.len()) {
            if t + h >= end - 1e-9 {
                break;
            }
            t += h;
            points.push(t);
        }
        points.push(end);
    }
    points
}

fn is_ms(t: f64) -> bool {
    ((t / 1e-3).round() * 1e-3 - t).abs() < 1e-12
}

/// max |a - b| / max |a| per variable over the trajectories, worst variable.
fn worst_relative(a: &[(f64, Vec<f64>)], b: &[(f64, Vec<f64>)]) -> f64 {
    assert_eq!(a.len(), b.len());
    let n = a[0].1.len();
    (0..n)
        .map(|i| {
            let scale = a
                .iter()
                .map(|r| r.1[i].abs())
                .fold(0.0, f64::max)
                .max(1e-300);
            let diff = a.iter().zip(b).map(|(x, y)| {
                assert!((x.0 - y.0).abs() < 1e-12);
                (x.1[i] - y.1[i]).abs()
            });
            diff.fold(0.0, f64::max) / scale
        })
        .fold(0.0, f64::max)
}

#[test]
fn results_do_not_depend_on_the_communication_step() {
    let dp = design();
    let stop = 0.05;
    let fine = run(&dp, &uniform(1e-4, stop), is_ms);
    let coarse = run(&dp, &uniform(1e-3, stop), is_ms);
    let variable = run(&dp, &irregular(stop), is_ms);
    assert_eq!(fine.len(), 50);
    // The setpoint step must have moved things (otherwise agreement proves nothing).
    assert!(fine.last().unwrap().1.iter().any(|v| v.abs() > 1e-7));
    let (e1, e2) = (
        worst_relative(&fine, &coarse),
        worst_relative(&fine, &variable),
    );
    println!("1e-4 vs 1e-3: {e1:.2e}; 1e-4 vs variable: {e2:.2e}");
    assert!(e1 <= 1e-12 && e2 <= 1e-12, "{e1:e} {e2:e}");
}

/// Independent closed-loop reference on the controller grid: the whole plant (all modes at once)
/// discretized by nalgebra's matrix exponential of [[A, B], [0, 0]] Ts (Van Loan), the
/// controllers by `controller::tustin`, written from the design point's definition alone.
fn reference(dp: &DesignPoint, ticks: usize) -> Vec<Vec<f64>> {
    let (nm, na) = (dp.n_modes(), dp.n_actuators());
    let ts = dp.sample_time_s;
    let mut m = DMatrix::<f64>::zeros(2 * nm + na, 2 * nm + na);
    for (i, mode) in dp.modes.iter().enumerate() {
        m[(2 * i, 2 * i + 1)] = 1.0;
        m[(2 * i + 1, 2 * i)] = -mode.omega_rad_s.powi(2);
        m[(2 * i + 1, 2 * i + 1)] = -2.0 * mode.zeta * mode.omega_rad_s;
        for j in 0..na {
            m[(2 * i + 1, 2 * nm + j)] = dp.b[i][j];
        }
    }
    let e = (m * ts).exp();
    let phi = e.view((0, 0), (2 * nm, 2 * nm)).into_owned();
    let gamma = e.view((0, 2 * nm), (2 * nm, na)).into_owned();
    let to_matrix =
        |rows: &Vec<Vec<f64>>| DMatrix::from_fn(rows.len(), rows[0].len(), |i, j| rows[i][j]);
    let (c_q, t_y, t_u) = (to_matrix(&dp.c), to_matrix(&dp.t_y), to_matrix(&dp.t_u));
    let position = DMatrix::from_fn(dp.n_sensors(), 2 * nm, |s, k| {
        if k % 2 == 0 {
            c_q[(s, k / 2)]
        } else {
            0.0
        }
    });
    let ctrls: Vec<_> = dp
        .channels
        .iter()
        .map(|ch| controller::tustin(&controller::continuous(&ch.controller), ts))
        .collect();
    let mut xc: Vec<Vec<f64>> = ctrls.iter().map(|c| vec![0.0; c.order()]).collect();
    let mut x = DVector::<f64>::zeros(2 * nm);
    let names: Vec<String> = dp
        .channels
        .iter()
        .map(|c| format!("setpoint.{}", c.name))
        .collect();
    let mut setpoint = vec![0.0; dp.n_channels()];
    let mut force_ext = DVector::<f64>::zeros(na);
    let mut rows = Vec::new();
    for k in 0..ticks {
        let t = k as f64 * ts;
        for (at, name, value) in schedule() {
            if (at - t).abs() < 1e-12 {
                if let Some(ch) = names.iter().position(|n| n == name) {
                    setpoint[ch] = value;
                } else {
                    let j: usize = name["force_ext[".len()..name.len() - 1].parse().unwrap();
                    force_ext[j - 1] = value;
                }
            }
        }
        let y = &position * &x;
        let y_ch = &t_y * &y;
        let mut u = DVector::<f64>::zeros(dp.n_channels());
        for (ch, c) in ctrls.iter().enumerate() {
            let err = setpoint[ch] / dp.channels[ch].to_physical - y_ch[ch];
            u[ch] = (0..c.order()).map(|i| c.c[i] * xc[ch][i]).sum::<f64>() + c.d * err;
            let next: Vec<f64> = (0..c.order())
                .map(|i| (0..c.order()).map(|j| c.a[i][j] * xc[ch][j]).sum::<f64>() + c.b[i] * err)
                .collect();
            xc[ch] = next;
        }
        let force_cmd = &t_u * &u;
        let mut row: Vec<f64> = (0..3)
            .map(|ch| y_ch[ch] * dp.channels[ch].to_physical)
            .collect();
        row.extend(y.iter());
        row.extend(force_cmd.iter());
        rows.push(row);
        x = &phi * x + &gamma * (force_cmd + &force_ext);
    }
    rows
}

#[test]
fn trajectory_equals_an_independent_sampled_data_reference() {
    let dp = design();
    let ticks = 1000;
    let points = uniform(dp.sample_time_s, ticks as f64 * dp.sample_time_s);
    let fmu_rows = run(&dp, &points, |_| true);
    let vars = variables(&dp);
    let names: Vec<String> = ["position.z", "position.theta_x", "position.theta_y"]
        .into_iter()
        .map(String::from)
        .chain((1..=4).map(|i| format!("sensor[{i}]")))
        .chain((1..=4).map(|i| format!("force_cmd[{i}]")))
        .collect();
    let picked: Vec<(f64, Vec<f64>)> = fmu_rows
        .iter()
        .map(|(t, values)| {
            (
                *t,
                names
                    .iter()
                    .map(|n| values[vars.real_vr(n).unwrap() as usize])
                    .collect(),
            )
        })
        .collect();
    let reference: Vec<(f64, Vec<f64>)> = reference(&dp, ticks)
        .into_iter()
        .enumerate()
        .map(|(k, r)| (k as f64 * dp.sample_time_s, r))
        .collect();
    let worst = worst_relative(&reference, &picked);
    println!("FMU vs nalgebra sampled-data reference: {worst:.2e}");
    // Both are exact discretizations of the same sampled-data loop; only rounding differs.
    assert!(worst < 1e-12, "{worst:e}");
}

/// Steps `fmu` over `points` (applying the schedule) and returns the bits of every output.
fn bits_along(fmu: &Fmu, dp: &DesignPoint, points: &[f64]) -> Vec<u64> {
    let vrs = all_vrs(dp);
    let mut bits = Vec::new();
    for w in points.windows(2) {
        apply_inputs(fmu, dp, w[0]);
        assert_eq!(fmu.step(w[0], w[1] - w[0]), fmi2OK, "{:?}", fmu.messages());
        bits.extend(fmu.get(&vrs).iter().map(|v| v.to_bits()));
    }
    bits
}

#[test]
fn fmu_state_get_set_and_serialize_reproduce_the_trajectory_bit_for_bit() {
    let dp = design();
    // Irregular steps, so the saved state sits between grid instants with a partial interval.
    let points = irregular(0.03);
    let split = points.iter().position(|&t| t > 0.0123).unwrap();
    let (before, after) = points.split_at(split);
    let after: Vec<f64> = std::iter::once(before[before.len() - 1])
        .chain(after.iter().copied())
        .collect();
    let fmu = Fmu::instantiate(&dp);
    fmu.initialize();
    bits_along(&fmu, &dp, before);
    let mut saved = null_mut();
    unsafe { assert_eq!(fmi2GetFMUstate(fmu.c, &mut saved), fmi2OK) };
    let first = bits_along(&fmu, &dp, &after);
    unsafe { assert_eq!(fmi2SetFMUstate(fmu.c, saved), fmi2OK) };
    let second = bits_along(&fmu, &dp, &after);
    assert_eq!(first, second, "get/set FMU state");

    // Serialize, deserialize into a second instance of the same FMU, continue there.
    let mut size = 0;
    let mut bytes;
    unsafe {
        assert_eq!(fmi2SerializedFMUstateSize(fmu.c, saved, &mut size), fmi2OK);
        bytes = vec![0 as fmi2Byte; size];
        assert_eq!(
            fmi2SerializeFMUstate(fmu.c, saved, bytes.as_mut_ptr(), size),
            fmi2OK
        );
        assert_eq!(fmi2FreeFMUstate(fmu.c, &mut saved), fmi2OK);
        assert!(saved.is_null());
    }
    let other = Fmu::instantiate(&dp);
    let mut restored = null_mut();
    unsafe {
        assert_eq!(
            fmi2DeSerializeFMUstate(other.c, bytes.as_ptr(), size, &mut restored),
            fmi2OK
        );
        assert_eq!(fmi2SetFMUstate(other.c, restored), fmi2OK);
    }
    let third = bits_along(&other, &dp, &after);
    assert_eq!(first, third, "serialize/deserialize into another instance");

    // Corrupted, truncated or foreign states are rejected with an error, not loaded.
    let mut foreign_dp = dp.clone();
    foreign_dp.channels[0].controller.kp *= 2.0;
    let foreign = Fmu::instantiate(&foreign_dp);
    let truncated = Fmu::instantiate(&dp);
    let bad_tag = Fmu::instantiate(&dp);
    unsafe {
        let mut s = null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(foreign.c, bytes.as_ptr(), size, &mut s),
            fmi2Error
        );
        assert!(foreign
            .messages()
            .iter()
            .any(|m| m.contains("different design point")));
        assert_eq!(
            fmi2DeSerializeFMUstate(truncated.c, bytes.as_ptr(), size - 1, &mut s),
            fmi2Error
        );
        assert!(truncated.messages().iter().any(|m| m.contains("truncated")));
        let mut tagged = bytes.clone();
        tagged[0] = 99;
        assert_eq!(
            fmi2DeSerializeFMUstate(bad_tag.c, tagged.as_ptr(), size, &mut s),
            fmi2Error
        );
        // A NaN in the last number (an external force) is refused too.
        let nan_state = Fmu::instantiate(&dp);
        let mut poisoned = bytes.clone();
        let nan = f64::NAN.to_le_bytes().map(|b| b as fmi2Byte);
        // The NaN goes into the body's last number; the checksum is recomputed so the model's
        // own check is what refuses it.
        poisoned[size - 16..size - 8].copy_from_slice(&nan);
        reseal(&mut poisoned);
        assert_eq!(
            fmi2DeSerializeFMUstate(nan_state.c, poisoned.as_ptr(), size, &mut s),
            fmi2Error
        );
        assert!(nan_state
            .messages()
            .iter()
            .any(|m| m.contains("non-finite")));
        // A freed state pointer is refused.
        let mut freed = null_mut();
        fmi2GetFMUstate(other.c, &mut freed);
        let dangling = freed;
        fmi2FreeFMUstate(other.c, &mut freed);
        assert_eq!(fmi2SetFMUstate(other.c, dangling), fmi2Error);
    }
}

#[test]
fn two_instances_in_one_process_are_independent() {
    let dp = design();
    let points = uniform(2e-4, 0.02);
    let solo = {
        let fmu = Fmu::instantiate(&dp);
        fmu.initialize();
        bits_along(&fmu, &dp, &points)
    };
    let (a, b) = (Fmu::instantiate(&dp), Fmu::instantiate(&dp));
    a.initialize();
    b.initialize();
    let vars = variables(&dp);
    let vrs = all_vrs(&dp);
    let sp = vars.real_vr("setpoint.theta_y").unwrap();
    assert_eq!(b.set(sp, 5e-6), fmi2OK); // B gets a different input, A follows the schedule
    let mut bits_a = Vec::new();
    for w in points.windows(2) {
        apply_inputs(&a, &dp, w[0]);
        assert_eq!(a.step(w[0], w[1] - w[0]), fmi2OK);
        assert_eq!(b.step(w[0], w[1] - w[0]), fmi2OK);
        bits_a.extend(a.get(&vrs).iter().map(|v| v.to_bits()));
    }
    assert_eq!(bits_a, solo, "A is unaffected by B");
    let pos_z = vars.real_vr("position.z").unwrap();
    assert_eq!(b.get(&[pos_z])[0], 0.0, "B never saw A's z setpoint");
}

#[test]
fn without_internal_actuation_the_plant_follows_newtons_law() {
    let dp = design();
    let vars = variables(&dp);
    let fmu = Fmu::instantiate(&dp);
    unsafe {
        assert_eq!(
            fmi2SetBoolean(fmu.c, &vars.internal_actuation_vr, 1, &fmi2False),
            fmi2OK
        );
    }
    fmu.initialize();
    for j in 1..=4 {
        assert_eq!(
            fmu.set(vars.real_vr(&format!("force_ext[{j}]")).unwrap(), 1.0),
            fmi2OK
        );
    }
    assert_eq!(fmu.set(vars.real_vr("setpoint.z").unwrap(), -1e-3), fmi2OK);
    let names = [
        "position.z",
        "position.theta_x",
        "q_flex[1]",
        "force_cmd[1]",
    ];
    let vrs: Vec<u32> = names.iter().map(|n| vars.real_vr(n).unwrap()).collect();
    let mut t = 0.0;
    for h in [1e-3, 0.37e-4, 2.5e-3, 1e-2] {
        assert_eq!(fmu.step(t, h), fmi2OK);
        t += h;
        let v = fmu.get(&vrs);
        // 4 N on a free 2 kg body: z'' = 2 m/s^2, z(t) = t^2 (Newton); centred load: no tilt/twist.
        assert!(
            (v[0] - t * t).abs() < 1e-12 * t * t,
            "z({t}) = {} vs {}",
            v[0],
            t * t
        );
        assert!(v[1].abs() < 1e-12 * t * t && v[2].abs() < 1e-12 * t * t);
        // The controllers still compute commands (for an external motor model), unapplied.
        assert!(v[3].abs() > 0.0);
    }
}

#[test]
fn integral_action_removes_the_steady_state_error() {
    let dp = design();
    let vars = variables(&dp);
    let fmu = Fmu::instantiate(&dp);
    fmu.initialize();
    let setpoint = 1e-6;
    assert_eq!(
        fmu.set(vars.real_vr("setpoint.z").unwrap(), setpoint),
        fmi2OK
    );
    let (pos, err) = (
        vars.real_vr("position.z").unwrap(),
        vars.real_vr("error.z").unwrap(),
    );
    let mut peak: f64 = 0.0;
    for k in 0..600 {
        assert_eq!(fmu.step(k as f64 * 1e-3, 1e-3), fmi2OK);
        peak = peak.max(fmu.get(&[pos])[0]);
    }
    let v = fmu.get(&[pos, err]);
    // Type-2 loop (integrator + double integrator): zero error for a step (classical control);
    // the slow integrator zero at alpha^2 w_bw leaves a tail, hence 0.6 s.
    assert!(v[1].abs() < 1e-3 * setpoint, "error.z = {}", v[1]);
    assert_eq!(v[0] + v[1], setpoint);
    // Phase margin ~43 deg (docs/design-notes.md section 7): overshoot of a few tens of percent, bounded.
    assert!(
        peak > 1.1 * setpoint && peak < 1.6 * setpoint,
        "peak {peak}"
    );
}

#[test]
fn time_comes_from_tick_counts_without_drift() {
    let dp = design();
    let mut model = Model::new(&dp);
    // A master that accumulates t += h (rounding error grows with every addition).
    let (h, steps) = (1e-4, 100_000);
    let mut t = 0.0;
    for _ in 0..steps {
        model.do_step(t + h).unwrap();
        t += h;
    }
    let state = model.state();
    assert_eq!(
        state.tick,
        2 * steps as u64,
        "20 kHz grid: exactly two ticks per 0.1 ms"
    );
    assert_eq!(state.offset_s, 0.0);
    assert!(state.tick_pending);
    assert_eq!(model.time_s(), t);
}

#[test]
fn a_later_start_time_shifts_the_controller_grid() {
    // fmi2SetupExperiment(startTime = 1 s): the grid is 1 s + k Ts, the trajectory the same.
    let dp = design();
    let vars = variables(&dp);
    let sp = vars.real_vr("setpoint.z").unwrap();
    let pos = vars.real_vr("position.z").unwrap();
    let trajectory = |start: f64| {
        let fmu = Fmu::instantiate(&dp);
        unsafe {
            assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, start, 0, 0.0), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(fmu.c), fmi2OK);
            assert_eq!(fmu.set(sp, 1e-6), fmi2OK);
            assert_eq!(fmi2ExitInitializationMode(fmu.c), fmi2OK);
        }
        (0..40)
            .map(|k| {
                assert_eq!(
                    fmu.step(start + k as f64 * 2.5e-4, 2.5e-4),
                    fmi2OK,
                    "{:?}",
                    fmu.messages()
                );
                fmu.get(&[pos])[0]
            })
            .collect::<Vec<f64>>()
    };
    let (at_zero, at_one) = (trajectory(0.0), trajectory(1.0));
    for (a, b) in at_zero.iter().zip(&at_one) {
        assert!((a - b).abs() <= 1e-12 * 1e-6, "{a} vs {b}");
    }
}

#[test]
fn outputs_in_initialization_mode_show_the_first_command() {
    // At t0 the first tick is pending: force_cmd already reflects the setpoint (Tustin
    // feedthrough D_d), position and sensors are at rest.
    let dp = design();
    let vars = variables(&dp);
    let fmu = Fmu::instantiate(&dp);
    unsafe {
        assert_eq!(fmi2SetupExperiment(fmu.c, 0, 0.0, 0.0, 0, 0.0), fmi2OK);
        assert_eq!(fmi2EnterInitializationMode(fmu.c), fmi2OK);
    }
    let (cmd, pos, err) = (
        vars.real_vr("force_cmd[1]").unwrap(),
        vars.real_vr("position.z").unwrap(),
        vars.real_vr("error.z").unwrap(),
    );
    assert_eq!(fmu.get(&[cmd, pos, err]), vec![0.0, 0.0, 0.0]);
    assert_eq!(fmu.set(vars.real_vr("setpoint.z").unwrap(), 1e-6), fmi2OK);
    let v = fmu.get(&[cmd, pos, err]);
    let d = controller::tustin(
        &controller::continuous(&dp.channels[0].controller),
        dp.sample_time_s,
    )
    .d;
    // force_cmd = T_u[0][z] * D_d * (setpoint / to_physical) for the z channel alone.
    let expected = dp.t_u[0][0] * d * 1e-6 / dp.channels[0].to_physical;
    assert!(
        (v[0] - expected).abs() < 1e-15 * expected.abs(),
        "{} vs {expected}",
        v[0]
    );
    assert_eq!((v[1], v[2]), (0.0, 1e-6));
}
