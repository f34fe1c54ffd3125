//! `scripts/sweep-slurm.sh` against a real single-node Slurm (`scripts/slurm-local.sh`: Debian's
//! munged, slurmctld and slurmd, started and stopped here). The case-2 sweep on a coarse mesh
//! (20 mm elements, 450 -> 300 Hz in 50 Hz steps: 4 points) runs as a 2-task array job with
//! `--segments 2`:
//!
//! 1. the merged `sweep.jsonl` equals the one-process run with the same segments (every field but
//!    `seconds`), and matches the unsegmented warm chain where the optima agree (mass to 1e-4
//!    relative, theta to 0.1 mm, f_1 and f_2 to 1e-3 relative);
//! 2. one task is killed mid-run (`scancel --signal=KILL`, after its first point) and requeued
//!    (`scontrol requeue`): the rerun resumes its own directory, no point lost or duplicated;
//! 3. a task that fails for good (cancelled, not requeued) leaves the merge job failed with a
//!    report naming the missing point and its task.
//!
//! The test fails if Slurm cannot start; `SKIP_SLURM=1` opts out (it then passes with a note).
//! It compares runs with each other, never with fixed numbers.

mod common;
use common::lines;

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn optimizer() -> &'static str {
    env!("CARGO_BIN_EXE_optimizer")
}

/// The single-node cluster of this test; stopped (daemons and state) when dropped.
struct Cluster {
    dir: PathBuf,
    port: u16,
}

impl Cluster {
    fn start() -> Cluster {
        let pid = std::process::id();
        let cluster = Cluster {
            dir: std::env::temp_dir().join(format!("stage-slurm-test-{pid}")),
            // Not the default 6817, so a cluster of another checkout on this host is no clash.
            port: 17000 + 2 * (pid % 1000) as u16,
        };
        let out = cluster.local("start");
        assert!(
            out.status.success(),
            "the single-node Slurm did not start (set SKIP_SLURM=1 to skip this test):\n{}{}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        );
        cluster
    }

    fn local(&self, what: &str) -> Output {
        Command::new("bash")
            .arg(repo().join("scripts/slurm-local.sh"))
            .arg(what)
            .env("SLURM_LOCAL_DIR", &self.dir)
            .env("SLURM_LOCAL_PORT", self.port.to_string())
            .output()
            .unwrap()
    }

    /// A Slurm client command (sbatch, scontrol, scancel, squeue) of this cluster.
    fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", self.dir.join("slurm.conf"));
        c
    }

    fn run(&self, program: &str, args: &[&str]) -> String {
        let out = self.command(program).args(args).output().unwrap();
        assert!(
            out.status.success(),
            "{program} {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    /// `submit SPEC OUT TASKS ARGS..` through scripts/sweep-slurm.sh; returns (array, merge) ids.
    fn submit(&self, spec: &Path, out: &Path, tasks: usize, args: &[&str]) -> (String, String) {
        let result = self
            .command("bash")
            .arg(repo().join("scripts/sweep-slurm.sh"))
            .arg("submit")
            .arg(spec)
            .arg(out)
            .arg(tasks.to_string())
            .args(args)
            .env("OPTIMIZER", optimizer())
            .env("SWEEP_CPUS_PER_TASK", "1")
            .output()
            .unwrap();
        assert!(
            result.status.success(),
            "sweep-slurm.sh submit: {}",
            String::from_utf8_lossy(&result.stderr)
        );
        let ids = std::fs::read_to_string(out.join("slurm-jobs.txt")).unwrap();
        let id = |key: &str| {
            ids.lines()
                .find_map(|l| l.strip_prefix(&format!("{key}=")))
                .unwrap_or_else(|| panic!("no {key}= in slurm-jobs.txt: {ids}"))
                .to_string()
        };
        (id("array"), id("merge"))
    }

    /// The JobState of a job (or array task "A_I").
    fn state(&self, job: &str) -> String {
        let text = self.run("scontrol", &["show", "job", job, "-o"]);
        text.split_whitespace()
            .find_map(|f| f.strip_prefix("JobState="))
            .unwrap_or("UNKNOWN")
            .to_string()
    }

    /// Waits until the job has ended; returns its final state.
    fn wait_ended(&self, job: &str, out: &Path, limit: Duration) -> String {
        let start = Instant::now();
        loop {
            let state = self.state(job);
            if matches!(
                state.as_str(),
                "COMPLETED" | "FAILED" | "CANCELLED" | "TIMEOUT" | "NODE_FAIL" | "OUT_OF_MEMORY"
            ) {
                return state;
            }
            if start.elapsed() > limit {
                panic!(
                    "job {job} still {state} after {limit:?}\nsqueue:\n{}\nlogs:\n{}",
                    self.run("squeue", &[]),
                    logs(out)
                );
            }
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        let out = self.local("stop");
        if !out.status.success() {
            eprintln!(
                "slurm-local.sh stop: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// Every log of a sweep-slurm.sh run (for failure messages).
fn logs(out: &Path) -> String {
    let mut text = String::new();
    if let Ok(entries) = std::fs::read_dir(out.join("logs")) {
        for e in entries.flatten() {
            text += &format!(
                "---- {}\n{}",
                e.path().display(),
                std::fs::read_to_string(e.path()).unwrap_or_default()
            );
        }
    }
    text
}

/// case2-proposed on a 20 mm mesh, 450 -> 300 Hz in 50 Hz steps (4 points).
fn fixture(dir: &Path) -> PathBuf {
    common::coarse_case2_spec(dir, 450.0, 300.0, 50.0)
}

/// The records of a sweep directory by point index, without the run-dependent `seconds`.
fn records(dir: &Path) -> Vec<Value> {
    records_with_costs(dir)
        .into_iter()
        .map(|mut v| {
            // What a point cost depends on the process's history: a point resumed in a new
            // process analyzes its start itself, one in an unbroken chain takes the previous
            // point's analyzer over (one FE evaluation fewer); its results do not.
            v.as_object_mut().unwrap().remove("fe_evaluations");
            v
        })
        .collect()
}

/// The records of `dir` in grid order, without `seconds`.
fn records_with_costs(dir: &Path) -> Vec<Value> {
    let mut records: Vec<Value> = lines(&dir.join("sweep.jsonl"))
        .iter()
        .map(|l| {
            let mut v: Value = serde_json::from_str(l).unwrap();
            v.as_object_mut().unwrap().remove("seconds");
            v
        })
        .collect();
    records.sort_by_key(|r| r["index"].as_u64());
    records
}

/// One process: `optimizer sweep --spec SPEC --out OUT ARGS..`; returns its wall time.
fn sweep(spec: &Path, out: &Path, args: &[&str]) -> f64 {
    let start = Instant::now();
    let result = Command::new(optimizer())
        .args(["sweep", "--spec"])
        .arg(spec)
        .arg("--out")
        .arg(out)
        .args(args)
        .output()
        .unwrap();
    assert!(
        result.status.success(),
        "optimizer sweep {args:?}: {}",
        String::from_utf8_lossy(&result.stderr)
    );
    start.elapsed().as_secs_f64()
}

fn relative(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// The segmented sweep matches the unsegmented chain where the optima agree.
fn assert_optima_agree(segmented: &[Value], chain: &[Value]) {
    assert_eq!(segmented.len(), chain.len());
    for (s, c) in segmented.iter().zip(chain) {
        assert_eq!(s["omega_high_hz"], c["omega_high_hz"]);
        let at = s["omega_high_hz"].as_f64().unwrap();
        let f = |v: &Value, key: &str| v[key].as_f64().unwrap();
        assert!(
            relative(f(s, "mass_kg"), f(c, "mass_kg")) <= 1e-4,
            "{at} Hz: mass {} kg segmented vs {} kg in one chain",
            s["mass_kg"],
            c["mass_kg"]
        );
        for (a, b) in s["theta_mm"]
            .as_array()
            .unwrap()
            .iter()
            .zip(c["theta_mm"].as_array().unwrap())
        {
            let (a, b) = (a.as_f64().unwrap(), b.as_f64().unwrap());
            assert!((a - b).abs() <= 0.1, "{at} Hz: theta {a} vs {b} mm");
        }
        for k in 0..2 {
            let (a, b) = (s["flexible_hz"][k].as_f64(), c["flexible_hz"][k].as_f64());
            assert!(
                relative(a.unwrap(), b.unwrap()) <= 1e-3,
                "{at} Hz: f_{} {a:?} vs {b:?} Hz",
                k + 1
            );
        }
    }
}

fn fe_total(records: &[Value]) -> u64 {
    records
        .iter()
        .map(|r| r["fe_evaluations"].as_u64().unwrap())
        .sum()
}

#[test]
fn case2_sweep_as_a_slurm_array_matches_one_process_survives_a_requeue_and_reports_gaps() {
    if std::env::var("SKIP_SLURM").as_deref() == Ok("1") {
        eprintln!("SKIP_SLURM=1: the Slurm integration test is skipped");
        return;
    }
    let test_start = Instant::now();
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("sweep-slurm");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = fixture(&dir);
    let cluster = Cluster::start();
    let mut timings = Vec::new();

    // The one-process references: the same split in one process, and one warm chain.
    let jobs_s = sweep(
        &spec,
        &dir.join("jobs2"),
        &["--segments", "2", "--jobs", "2"],
    );
    let chain_s = sweep(&spec, &dir.join("chain"), &[]);
    let one_process = records(&dir.join("jobs2"));
    let chain = records(&dir.join("chain"));
    assert_eq!(one_process.len(), 4);
    timings.push(format!(
        "one process --segments 2 --jobs 2: {jobs_s:.1} s; one chain: {chain_s:.1} s"
    ));

    // 1. The array job: merged = the one-process run.
    let out = dir.join("slurm");
    let start = Instant::now();
    let (_, merge) = cluster.submit(&spec, &out, 2, &["--segments", "2"]);
    let state = cluster.wait_ended(&merge, &out, Duration::from_secs(600));
    assert_eq!(state, "COMPLETED", "merge job: {}", logs(&out));
    timings.push(format!(
        "slurm 2 tasks x 1 CPU, submission to merged: {:.1} s",
        start.elapsed().as_secs_f64()
    ));
    let merged = records(&out.join("merged"));
    assert_eq!(merged, one_process, "merged Slurm tasks = one process");
    let (merged_costs, chain_costs) = (
        records_with_costs(&out.join("merged")),
        records_with_costs(&dir.join("chain")),
    );
    assert_eq!(
        merged_costs,
        records_with_costs(&dir.join("jobs2")),
        "the same FE evaluations too (each segment's chain unbroken in both)"
    );
    assert_optima_agree(&merged, &chain);
    // The segment starts (450 and 350 Hz) are cold, at the spec's theta_p; their FE evaluations
    // are in the records (and the merge report).
    let warm: Vec<bool> = merged
        .iter()
        .map(|r| r["warm_started"].as_bool().unwrap())
        .collect();
    assert_eq!(warm, [false, true, false, true]);
    assert_eq!(merged[2]["start_theta_mm"], chain[0]["start_theta_mm"]);
    assert_eq!(merged[1]["start_theta_mm"], merged[0]["theta_mm"]);
    let report = std::fs::read_to_string(out.join("merged/merge-report.txt")).unwrap();
    assert!(report.starts_with("complete: all 4 point(s)"), "{report}");
    timings.push(format!(
        "FE evaluations: segmented {} (cold start at 350 Hz: {}), one chain {} (warm at 350 Hz: {})",
        fe_total(&merged_costs),
        merged_costs[2]["fe_evaluations"],
        fe_total(&chain_costs),
        chain_costs[2]["fe_evaluations"]
    ));
    for name in ["task-0.out", "task-1.out", "merge.out"] {
        assert!(out.join("logs").join(name).is_file(), "{name}");
    }

    // 2. Kill task 0 after its first point, requeue it: it resumes its own directory.
    let out = dir.join("requeue");
    let start = Instant::now();
    let (array, merge) = cluster.submit(&spec, &out, 2, &["--segments", "2"]);
    // The merge waits for the array to end; between the kill and the requeue the killed task has
    // ended, so the merge is held over that window.
    cluster.run("scontrol", &["hold", &merge]);
    let task = format!("{array}_0");
    let results = out.join("task-0/sweep.jsonl");
    while lines(&results).is_empty() {
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "task 0 stored no point in 300 s: {}",
            logs(&out)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    cluster.run("scancel", &["--signal=KILL", &task]);
    let killed_state = cluster.wait_ended(&task, &out, Duration::from_secs(60));
    let before = lines(&results);
    assert_eq!(
        before.len(),
        1,
        "killed mid-run: 1 of the task's 2 points stored"
    );
    // Requeue (a job still completing is refused for a moment: retry).
    let requeued = (0..50).any(|_| {
        let ok = cluster
            .command("scontrol")
            .args(["requeue", &task])
            .status()
            .unwrap()
            .success();
        if !ok {
            std::thread::sleep(Duration::from_millis(200));
        }
        ok
    });
    assert!(requeued, "scontrol requeue {task} failed");
    cluster.run("scontrol", &["release", &merge]);
    let state = cluster.wait_ended(&merge, &out, Duration::from_secs(600));
    assert_eq!(state, "COMPLETED", "merge job: {}", logs(&out));
    timings.push(format!(
        "requeue run (task 0 killed when {killed_state}, requeued): {:.1} s",
        start.elapsed().as_secs_f64()
    ));
    let after = lines(&results);
    assert_eq!(after.len(), 2, "task 0: its two points, once each");
    assert_eq!(
        after[0], before[0],
        "the killed run's line is kept as it was"
    );
    let log = std::fs::read_to_string(out.join("logs/task-0.out")).unwrap();
    assert!(
        log.contains("(restart 1)") && log.contains("--resume"),
        "the rerun resumes its directory: {log}"
    );
    assert!(log.contains("1 point(s) computed"), "{log}");
    let merged = records(&out.join("merged"));
    assert_eq!(
        merged, one_process,
        "no point lost or duplicated, the same results"
    );
    // The resumed point analyzed its start afresh: one FE evaluation more, no other.
    let evaluations = |dir: &Path| -> Vec<u64> {
        records_with_costs(dir)
            .iter()
            .map(|r| r["fe_evaluations"].as_u64().unwrap())
            .collect()
    };
    let extra: Vec<i64> = evaluations(&out.join("merged"))
        .iter()
        .zip(evaluations(&dir.join("jobs2")))
        .map(|(a, b)| *a as i64 - b as i64)
        .collect();
    assert!(
        extra.iter().all(|&e| e == 0 || e == 1) && extra.iter().sum::<i64>() <= 1,
        "{extra:?}"
    );

    // 3. A task that fails for good (cancelled, never requeued): the merge job fails and names
    // the missing point and its task.
    let out = dir.join("failed");
    let start = Instant::now();
    let (array, merge) = cluster.submit(
        &spec,
        &out,
        2,
        &[
            "--segments",
            "2",
            "--from",
            "450",
            "--to",
            "400",
            "--step",
            "50",
        ],
    );
    cluster.run("scancel", &[&format!("{array}_1")]);
    let state = cluster.wait_ended(&merge, &out, Duration::from_secs(600));
    assert_eq!(
        state,
        "FAILED",
        "an incomplete merge fails the merge job: {}",
        logs(&out)
    );
    let report = std::fs::read_to_string(out.join("merged/merge-report.txt")).unwrap();
    assert!(
        report.contains("INCOMPLETE: 1 of 2 point(s) designed, 1 missing"),
        "{report}"
    );
    assert!(
        report.contains("missing: chain g50-bw120 point 1 (400 Hz), task 1"),
        "{report}"
    );
    let merge_log = std::fs::read_to_string(out.join("logs/merge.out")).unwrap();
    assert!(
        merge_log.contains("missing: chain g50-bw120 point 1"),
        "{merge_log}"
    );
    timings.push(format!(
        "failed-task run: {:.1} s",
        start.elapsed().as_secs_f64()
    ));

    drop(cluster);
    timings.push(format!(
        "whole test: {:.1} s",
        test_start.elapsed().as_secs_f64()
    ));
    let text = timings.join("\n") + "\n";
    eprint!("{text}");
    std::fs::write(dir.join("timings.txt"), text).unwrap();
}
