//! Progress in a log (issue #29): with standard error a file, as under Slurm or nohup, a sweep
//! writes one line per finished point and an optimization lines of its evaluations; SIGINT stops
//! a sweep with a line naming what is stored and the command that continues it, which works.
//! The sweep test runs a two-point coarse sweep in two parts (about 20 s): the resume command is
//! only proven by running it.

mod common;
use common::{lines, optimizer_command, wait_for_first_line};

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn scratch(name: &str) -> PathBuf {
    common::scratch("progress", name)
}

#[test]
fn optimize_with_stderr_in_a_file_logs_its_evaluations() {
    let dir = scratch("optimize");
    let log = dir.join("optimize.log");
    // case 2 on a coarse mesh, in the scratch folder (a budget stop writes the best design next
    // to the spec).
    let spec = common::coarse_case2_spec(&dir, 500.0, 400.0, 100.0);
    let status = optimizer_command()
        .args(["optimize", "--spec"])
        .arg(&spec)
        .args(["--max-evaluations", "3", "--no-coarse-start"])
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .status()
        .unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    // The budget may stop it either way; what counts is that the log shows the evaluations.
    let evaluations: Vec<&str> = text
        .lines()
        .filter(|l| l.starts_with("slp: eval "))
        .collect();
    assert!(
        !evaluations.is_empty() && evaluations.iter().all(|l| l.contains(" kg | f ")),
        "{status}: {text}"
    );
    assert!(
        !text.contains('\r'),
        "no terminal redraws in a log: {text:?}"
    );
}

#[test]
fn sweep_logs_each_point_and_sigint_names_what_is_stored_and_the_resume_command() {
    let dir = scratch("sweep");
    let spec = common::coarse_case2_spec(&dir, 500.0, 400.0, 100.0);
    let out = dir.join("out");
    let log = dir.join("sweep.log");
    let mut child = optimizer_command()
        .args(["sweep", "--spec"])
        .arg(&spec)
        .arg("--out")
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let results = out.join("sweep.jsonl");
    let start = Instant::now();
    wait_for_first_line(&mut child, &results, Duration::from_secs(300));
    // The point's line follows its record; give it a moment to reach the log.
    let logged = |what: &str| std::fs::read_to_string(&log).unwrap().contains(what);
    while !logged("1/2 points") {
        assert!(
            start.elapsed() < Duration::from_secs(300),
            "no progress line"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    // SAFETY: kill(2) with the child's pid and a valid signal number.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGINT) }, 0);
    let status = child.wait().unwrap();
    let text = std::fs::read_to_string(&log).unwrap();
    assert_eq!(status.code(), Some(130), "{text}");
    assert!(
        text.lines().any(|l| l.starts_with("sweep [")
            && l.contains("1/2 points, ETA ")
            && l.contains("g50-bw120 500 Hz: ")),
        "{text}"
    );
    let stored = lines(&results).len();
    let message = format!(
        "interrupted: {stored} of 2 point(s) stored in {}; the point(s) being computed are lost. \
         Continue with:",
        results.display()
    );
    assert!(text.contains(&message), "{text}");
    // The command it names continues the sweep to the end.
    let resume = text
        .lines()
        .skip_while(|l| !l.starts_with("interrupted: "))
        .nth(1)
        .expect("the resume command")
        .trim()
        .to_string();
    assert!(resume.ends_with(" --resume"), "{resume}");
    let resumed = Command::new("sh").args(["-c", &resume]).output().unwrap();
    assert!(
        resumed.status.success(),
        "{resume}: {}",
        String::from_utf8_lossy(&resumed.stderr)
    );
    assert_eq!(lines(&results).len(), 2);
    let resumed_log = String::from_utf8_lossy(&resumed.stderr);
    assert!(
        resumed_log.contains(&format!(
            "sweep: {} of 2 point(s) to compute ({stored} already stored)",
            2 - stored
        )),
        "{resumed_log}"
    );
    assert!(resumed_log.contains("2/2 points, done: "), "{resumed_log}");
}
