//! The sweep's bookkeeping with a model point evaluator (no FE): atomic appends and recovery of a
//! truncated line, resume after a crash with no lost or duplicated point, warm starts, refusing to
//! overwrite, shards + merge = one run, CSV and pictures.

mod common;

use anyhow::{bail, Result};
use optimizer::sweep::plan::{RangeOverride, Shard};
use optimizer::sweep::store::{read_records, SweepRecord, CSV_FILE, RESULTS_FILE};
use optimizer::sweep::{
    merge, run_merge_cli, run_sweep_with, ChannelResult, DesignResult, SweepOptions, SweepPoint,
};
use stage_spec::Spec;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

fn spec_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("specs/case2-proposed.toml")
}

/// case 2 with a small grid: 600 -> 560 Hz (5 points) x gammas x bandwidths.
fn grid_spec(gammas: &str, bandwidths: &str) -> Spec {
    let text = std::fs::read_to_string(spec_path()).unwrap();
    let head = text.split("[sweep]").next().unwrap();
    let text = format!(
        "{head}[sweep]\nfrom_hz = 600.0\nto_hz = 560.0\nstep_hz = 10.0\ngammas = [{gammas}]\n\
         bandwidths_hz = [{bandwidths}]\n"
    );
    Spec::from_toml_str(&text).unwrap()
}

/// A deterministic stand-in for the design chain: the mass falls with omega_high and with
/// gamma, a warm start costs fewer "FE evaluations", and it writes the two files a point has.
fn model(point: &SweepPoint) -> Result<DesignResult> {
    let opt = point.spec.optimization.as_ref().unwrap();
    assert_eq!(
        opt.f_high_hz, point.omega_high_hz,
        "point spec carries omega_high"
    );
    let w = point.omega_high_hz;
    let mass_kg = 0.2 + w / 1000.0 + 0.001 * point.spec.placement.gamma;
    let start = point
        .start_mm
        .clone()
        .unwrap_or_else(|| point.spec.geometry.theta_p.to_array().to_vec());
    let mut theta_mm = start;
    theta_mm[4] = 5.0 + w / 100.0;
    std::fs::create_dir_all(point.out_dir)?;
    std::fs::write(
        point.out_dir.join("design-point.json"),
        format!("{{\"w\": {w}}}"),
    )?;
    std::fs::write(point.out_dir.join("stage.fmu"), b"zip")?;
    let bw = point.spec.control.target_bandwidth_hz;
    let channels = ["z", "theta_x", "theta_y", "q1"]
        .iter()
        .map(|c| {
            (
                c.to_string(),
                ChannelResult {
                    bandwidth_hz: bw,
                    max_sensitivity: 1.9,
                },
            )
        })
        .collect::<BTreeMap<_, _>>();
    Ok(DesignResult {
        theta_mm,
        variables: Vec::new(),
        mass_kg,
        flexible_hz: vec![50.0, w, w + 20.0],
        placement_objective: -w / 100.0,
        channels,
        mimo_stable: true,
        mimo_max_sensitivity: 1.95,
        sampled_mimo_criterion_met: true,
        design_point: "design-point.json".into(),
        fmu: "stage.fmu".into(),
        fmu_validated: true,
        fe_evaluations: if point.start_mm.is_some() { 4 } else { 12 },
        seconds: 0.0,
        optimization_status: "converged".into(),
        placement_rerank: None,
    })
}

/// Runs the sweep with the model; returns the summary and how many points it evaluated.
fn run_counting(spec: &Spec, options: &SweepOptions) -> (optimizer::sweep::SweepSummary, usize) {
    let calls = AtomicUsize::new(0);
    let summary = run_sweep_with(spec, &spec_path(), options, |p| {
        calls.fetch_add(1, Ordering::SeqCst);
        model(p)
    })
    .unwrap();
    (summary, calls.into_inner())
}

fn options(dir: &Path) -> SweepOptions {
    SweepOptions::new(dir)
}

fn keys(records: &[SweepRecord]) -> Vec<(String, usize)> {
    let mut k: Vec<_> = records.iter().map(SweepRecord::key).collect();
    k.sort();
    k
}

fn json_lines(dir: &Path) -> Vec<serde_json::Value> {
    let mut values: Vec<serde_json::Value> = std::fs::read_to_string(dir.join(RESULTS_FILE))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    values.sort_by_key(|v| {
        (
            v["chain"].as_str().unwrap().to_string(),
            v["index"].as_u64(),
        )
    });
    values
}

#[test]
fn full_run_stores_every_point_once_with_warm_starts() {
    let dir = tempfile_dir("full");
    let spec = grid_spec("50.0", "120.0");
    let summary = run_sweep_with(&spec, &spec_path(), &options(&dir), model).unwrap();
    assert_eq!(summary.records.len(), 5);
    assert_eq!(summary.computed, 5);
    let omegas: Vec<f64> = summary.records.iter().map(|r| r.omega_high_hz).collect();
    assert_eq!(omegas, [600.0, 590.0, 580.0, 570.0, 560.0], "high to low");
    // Point k starts where point k-1 ended (the warm start); point 0 at the spec's theta_p.
    assert!(!summary.records[0].warm_started);
    assert_eq!(
        summary.records[0].start_theta_mm,
        spec.geometry.theta_p.to_array()
    );
    for pair in summary.records.windows(2) {
        assert!(pair[1].warm_started);
        assert_eq!(
            pair[1].start_theta_mm,
            pair[0].design.as_ref().unwrap().theta_mm
        );
    }
    let design = summary.records[2].design.as_ref().unwrap();
    assert_eq!(
        design.design_point,
        Path::new("g50-bw120/580hz/design-point.json"),
        "paths relative to the sweep directory"
    );
    assert!(dir.join(&design.fmu).is_file());
    // The line format: every required field at the top level of each object.
    let lines = json_lines(&dir);
    for key in [
        "omega_high_hz",
        "theta_mm",
        "mass_kg",
        "flexible_hz",
        "placement_objective",
        "channels",
        "fe_evaluations",
        "seconds",
        "design_point",
        "fmu",
    ] {
        assert!(lines[0].get(key).is_some(), "missing {key}: {}", lines[0]);
    }
    // CSV twin: a header and one row per point, channel columns named.
    let csv = std::fs::read_to_string(dir.join(CSV_FILE)).unwrap();
    assert_eq!(csv.lines().count(), 6);
    assert!(csv.lines().next().unwrap().contains("q1_bandwidth_hz"));
    for picture in [
        "mass-vs-omega.png",
        "objective-vs-omega.png",
        "theta-history.png",
        "bandwidth-vs-mass.png",
    ] {
        let bytes = std::fs::read(dir.join(picture)).unwrap();
        assert_eq!(&bytes[1..4], b"PNG", "{picture}");
    }
}

#[test]
fn existing_results_need_resume_and_a_finished_sweep_resumes_to_nothing() {
    let dir = tempfile_dir("guard");
    let spec = grid_spec("50.0", "120.0");
    run_sweep_with(&spec, &spec_path(), &options(&dir), model).unwrap();
    let before = std::fs::read(dir.join(RESULTS_FILE)).unwrap();
    let err = run_sweep_with(&spec, &spec_path(), &options(&dir), model).unwrap_err();
    assert!(format!("{err:#}").contains("--resume"), "{err:#}");
    let mut resume = options(&dir);
    resume.resume = true;
    let (summary, calls) = run_counting(&spec, &resume);
    assert_eq!(calls, 0, "nothing left to compute");
    assert_eq!(summary.computed, 0);
    assert_eq!(std::fs::read(dir.join(RESULTS_FILE)).unwrap(), before);
    // A resume with another spec is refused (its records would mix two studies).
    let other = grid_spec("50.0", "110.0");
    let err = run_sweep_with(&other, &spec_path(), &resume, model).unwrap_err();
    assert!(format!("{err:#}").contains("cannot resume"), "{err:#}");
}

#[test]
fn crash_then_resume_loses_and_duplicates_nothing() {
    let dir = tempfile_dir("crash");
    let spec = grid_spec("50.0", "120.0");
    // The "crash": the evaluator dies at the third point (index 2), after two points are stored.
    let err = run_sweep_with(&spec, &spec_path(), &options(&dir), |p| {
        if p.index == 2 {
            panic!("simulated crash");
        }
        model(p)
    })
    .unwrap_err();
    assert!(err.to_string().contains("panicked"), "{err}");
    assert_eq!(read_records(&dir.join(RESULTS_FILE)).unwrap().len(), 2);
    let mut resume = options(&dir);
    resume.resume = true;
    let (summary, calls) = run_counting(&spec, &resume);
    assert_eq!(calls, 3, "only the missing points");
    let stored = read_records(&dir.join(RESULTS_FILE)).unwrap();
    assert_eq!(keys(&stored), keys(&summary.records));
    assert_eq!(
        keys(&stored),
        (0..5)
            .map(|i| ("g50-bw120".to_string(), i))
            .collect::<Vec<_>>()
    );
    // The resumed chain warm-starts from the stored optimum of the point before it.
    let third = summary.records.iter().find(|r| r.index == 2).unwrap();
    let second = summary.records.iter().find(|r| r.index == 1).unwrap();
    assert_eq!(
        third.start_theta_mm,
        second.design.as_ref().unwrap().theta_mm
    );
}

#[test]
fn a_truncated_last_line_is_cut_and_recomputed() {
    let dir = tempfile_dir("truncated");
    let spec = grid_spec("50.0", "120.0");
    run_sweep_with(&spec, &spec_path(), &options(&dir), model).unwrap();
    let path = dir.join(RESULTS_FILE);
    let full = std::fs::read_to_string(&path).unwrap();
    // What a kill during the last write would leave: the last line cut mid-object.
    let last_start = full.trim_end().rfind('\n').unwrap() + 1;
    let cut = &full[..last_start + 40];
    std::fs::write(&path, cut).unwrap();
    assert_eq!(
        read_records(&path).unwrap().len(),
        4,
        "readers skip the tail"
    );
    let mut resume = options(&dir);
    resume.resume = true;
    let (_, calls) = run_counting(&spec, &resume);
    assert_eq!(calls, 1);
    let repaired = std::fs::read_to_string(&path).unwrap();
    assert_eq!(
        repaired, full,
        "the same five complete lines as the intact run"
    );
}

#[test]
fn failed_points_are_stored_and_can_be_retried() {
    let dir = tempfile_dir("failed");
    let spec = grid_spec("50.0", "120.0");
    let summary = run_sweep_with(&spec, &spec_path(), &options(&dir), |p| {
        if p.omega_high_hz == 600.0 {
            bail!("infeasible: no design satisfies f_2 >= 600 Hz");
        }
        model(p)
    })
    .unwrap();
    let first = &summary.records[0];
    assert!(first.design.is_none() && first.error.as_deref().unwrap().contains("infeasible"));
    // After a failure the chain starts again from the spec's theta_p.
    assert!(!summary.records[1].warm_started);
    let csv = std::fs::read_to_string(dir.join(CSV_FILE)).unwrap();
    let header_fields = csv.lines().next().unwrap().split(',').count();
    assert!(
        csv.lines().all(|l| l.split(',').count() == header_fields),
        "{csv}"
    );
    let mut retry = options(&dir);
    retry.resume = true;
    retry.retry_failed = true;
    let summary = run_sweep_with(&spec, &spec_path(), &retry, model).unwrap();
    assert_eq!(summary.computed, 1);
    assert!(summary.records.iter().all(|r| r.design.is_some()));
    assert_eq!(read_records(&dir.join(RESULTS_FILE)).unwrap().len(), 5);
}

#[test]
fn merged_shards_equal_one_parallel_run() {
    let spec = grid_spec("0.0, 50.0", "100.0, 120.0");
    let single = tempfile_dir("single");
    let mut parallel = options(&single);
    parallel.jobs = 2;
    run_sweep_with(&spec, &spec_path(), &parallel, model).unwrap();
    let mut shards = Vec::new();
    for index in 0..3 {
        let dir = tempfile_dir(&format!("shard{index}"));
        let mut o = options(&dir);
        o.shard = Shard::new(index, 3).unwrap();
        run_sweep_with(&spec, &spec_path(), &o, model).unwrap();
        shards.push(dir);
    }
    let merged = tempfile_dir("merged");
    let summary = merge(&shards, &merged).unwrap();
    assert_eq!(summary.records, 20, "4 chains x 5 points");
    assert_eq!(json_lines(&merged), json_lines(&single));
    assert_eq!(
        std::fs::read_to_string(merged.join(CSV_FILE)).unwrap(),
        std::fs::read_to_string(single.join(CSV_FILE)).unwrap()
    );
    for line in json_lines(&merged) {
        assert!(merged.join(line["fmu"].as_str().unwrap()).is_file());
    }
    // The merged directory is a complete sweep: resuming it computes nothing.
    let mut resume = options(&merged);
    resume.resume = true;
    let summary = run_sweep_with(&spec, &spec_path(), &resume, |_| bail!("nothing to do")).unwrap();
    assert_eq!(summary.computed, 0);
    // A partial merge (tasks 0 and 1 of 3) is completed by a resume that computes just the
    // missing chain (task 2's: chain 2 of 4, 5 points).
    let partial = tempfile_dir("partial");
    merge(&shards[..2], &partial).unwrap();
    let mut complete = options(&partial);
    complete.resume = true;
    let (_, calls) = run_counting(&spec, &complete);
    assert_eq!(calls, 5);
    assert_eq!(json_lines(&partial), json_lines(&single));
    // Resuming task 1's directory as task 0 would drop its chains: refused.
    let mut wrong = options(&shards[1]);
    wrong.resume = true;
    wrong.shard = Shard::new(0, 3).unwrap();
    let err = run_sweep_with(&spec, &spec_path(), &wrong, model).unwrap_err();
    assert!(err.to_string().contains("--task-index"), "{err}");
    // A shard merged twice is a duplicate, and another spec's results do not mix in.
    assert!(merge(
        &[shards[0].clone(), shards[0].clone()],
        &tempfile_dir("dup")
    )
    .is_err());
    let foreign = tempfile_dir("foreign");
    run_sweep_with(
        &grid_spec("0.0", "100.0"),
        &spec_path(),
        &options(&foreign),
        model,
    )
    .unwrap();
    let err = merge(&[shards[0].clone(), foreign], &tempfile_dir("mixed")).unwrap_err();
    assert!(err.to_string().contains("computed with"), "{err}");
}

#[test]
fn segments_split_one_chain_over_tasks_and_the_merge_names_what_is_missing() {
    let spec = grid_spec("50.0", "120.0");
    let single = tempfile_dir("seg-single");
    let mut o = options(&single);
    o.segments = 2;
    o.jobs = 2;
    let summary = run_sweep_with(&spec, &spec_path(), &o, model).unwrap();
    // 5 points in two segments, 600-580 and 570-560 Hz: each starts cold, then warm along itself.
    let warm: Vec<bool> = summary.records.iter().map(|r| r.warm_started).collect();
    assert_eq!(warm, [false, true, true, false, true]);
    let theta_p = spec.geometry.theta_p.to_array();
    for (k, r) in summary.records.iter().enumerate() {
        let d = r.design.as_ref().unwrap();
        if r.warm_started {
            let before = summary.records[k - 1].design.as_ref().unwrap();
            assert_eq!(r.start_theta_mm, before.theta_mm);
            assert_eq!(d.fe_evaluations, 4);
        } else {
            assert_eq!(r.start_theta_mm, theta_p);
            assert_eq!(
                d.fe_evaluations, 12,
                "the cold start's cost is in the record"
            );
        }
    }
    // Two array tasks, one segment each, merged: the same records as the one process.
    let tasks: Vec<PathBuf> = (0..2)
        .map(|index| {
            let dir = tempfile_dir(&format!("seg-task{index}"));
            let mut o = options(&dir);
            o.segments = 2;
            o.shard = Shard::new(index, 2).unwrap();
            let s = run_sweep_with(&spec, &spec_path(), &o, model).unwrap();
            assert_eq!(s.records.len(), [3, 2][index]);
            dir
        })
        .collect();
    let merged = tempfile_dir("seg-merged");
    let summary = merge(&tasks, &merged).unwrap();
    assert!(summary.report.is_complete(), "{}", summary.report.text());
    assert_eq!(summary.report.cold_fe_evaluations, [12, 12]);
    assert_eq!(json_lines(&merged), json_lines(&single));
    let report = std::fs::read_to_string(merged.join("merge-report.txt")).unwrap();
    assert!(report.starts_with("complete: all 5 point(s)"), "{report}");
    // Only task 0 merged: task 1's points are named as missing; --require-complete fails.
    let partial = tempfile_dir("seg-partial");
    let err = run_merge_cli(&tasks[..1], &partial, true).unwrap_err();
    let text = format!("{err:#}");
    assert!(text.contains("INCOMPLETE: 3 of 5"), "{text}");
    assert!(
        text.contains("missing: chain g50-bw120 point 3 (570 Hz), task 1 (no directory"),
        "{text}"
    );
    assert!(text.contains("point 4 (560 Hz)"), "{text}");
    assert!(
        partial.join("sweep.jsonl").is_file(),
        "the partial merge is still written"
    );
    // A task with a failed point: the merge names it, with the task's directory and the error.
    let failing = tempfile_dir("seg-failing");
    let mut o = options(&failing);
    o.segments = 2;
    o.shard = Shard::new(1, 2).unwrap();
    run_sweep_with(&spec, &spec_path(), &o, |p| {
        if p.omega_high_hz == 560.0 {
            bail!("infeasible: no design satisfies f_2 >= 560 Hz");
        }
        model(p)
    })
    .unwrap();
    let with_failure = tempfile_dir("seg-with-failure");
    let summary = merge(&[tasks[0].clone(), failing.clone()], &with_failure).unwrap();
    assert!(!summary.report.is_complete());
    let text = summary.report.text();
    assert!(
        text.contains("failed:  chain g50-bw120 point 4 (560 Hz), task 1 ("),
        "{text}"
    );
    assert!(text.contains("infeasible"), "{text}");
    // The segmentation and the task are pinned: resuming with others is refused.
    let mut wrong = options(&tasks[1]);
    wrong.resume = true;
    wrong.segments = 2;
    wrong.shard = Shard::new(0, 2).unwrap();
    let err = run_sweep_with(&spec, &spec_path(), &wrong, model).unwrap_err();
    assert!(format!("{err:#}").contains("--task-index"), "{err:#}");
    wrong.shard = Shard::default();
    wrong.segments = 1;
    let err = run_sweep_with(&spec, &spec_path(), &wrong, model).unwrap_err();
    assert!(format!("{err:#}").contains("--segments"), "{err:#}");
    // More segments than points, or a task without work, are errors that name the flags.
    let mut too_many = options(&tempfile_dir("seg-too-many"));
    too_many.segments = 6;
    let err = run_sweep_with(&spec, &spec_path(), &too_many, model).unwrap_err();
    assert!(format!("{err:#}").contains("--segments 6"), "{err:#}");
}

#[test]
fn range_flags_override_the_spec_and_bad_ranges_are_named() {
    let dir = tempfile_dir("range");
    let spec = grid_spec("50.0", "120.0");
    let mut o = options(&dir);
    o.range = RangeOverride {
        from_hz: Some(400.0),
        to_hz: Some(380.0),
        step_hz: Some(20.0),
    };
    let summary = run_sweep_with(&spec, &spec_path(), &o, model).unwrap();
    let omegas: Vec<f64> = summary.records.iter().map(|r| r.omega_high_hz).collect();
    assert_eq!(omegas, [400.0, 380.0]);
    o.range.step_hz = Some(15.0);
    let err = run_sweep_with(&spec, &spec_path(), &o, model).unwrap_err();
    assert!(format!("{err:#}").contains("sweep.step_hz"), "{err:#}");
    o.range = RangeOverride {
        from_hz: Some(300.0),
        to_hz: Some(40.0),
        step_hz: Some(10.0),
    };
    let err = run_sweep_with(&spec, &spec_path(), &o, model).unwrap_err();
    assert!(format!("{err:#}").contains("f_low_hz"), "{err:#}");
    let text = std::fs::read_to_string(spec_path()).unwrap();
    let err = Spec::from_toml_str(&text.replace("step_hz = 10.0", "step_hz = -1.0")).unwrap_err();
    assert!(format!("{err:#}").contains("sweep.step_hz"), "{err:#}");
    let err =
        Spec::from_toml_str(&text.replace("to_hz = 300.0", "to_hz = 300.0\nstop = 1")).unwrap_err();
    assert!(format!("{err:#}").contains("stop"), "{err:#}");
}

/// A fresh empty directory under the target dir (kept for inspection after a failure).
fn tempfile_dir(name: &str) -> PathBuf {
    common::scratch("sweep-store", name)
}

#[test]
fn a_mass_increase_along_the_chain_is_reported() {
    let dir = tempfile_dir("increase");
    let spec = grid_spec("50.0", "120.0");
    let summary = run_sweep_with(&spec, &spec_path(), &options(&dir), |p| {
        let mut d = model(p)?;
        if p.omega_high_hz == 580.0 {
            d.mass_kg += 0.1; // heavier than at 590 Hz: a local optimum
        }
        Ok(d)
    })
    .unwrap();
    let found = optimizer::sweep::mass_increases(&summary.records);
    assert_eq!(found.len(), 1, "{found:?}");
    assert_eq!(
        (found[0].previous_omega_high_hz, found[0].omega_high_hz),
        (590.0, 580.0)
    );
    assert!(optimizer::sweep::summary_table(&summary).contains("mass rose"));
}
