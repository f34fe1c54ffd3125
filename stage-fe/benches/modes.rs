//! Benchmark of the modal analysis, whole stage against quarter models, side by side in one run:
//! the paper's case-1 point and the case-2 proposed optimum at the default mesh. Each measurement
//! is a fresh process (so peak memory is its own): a cold analysis (new analyzer: topology,
//! patterns, symbolic factorizations), then three analyses of small design changes warm-started
//! from the previous modes. Prints wall times, peak resident memory and the full / quarter ratios
//! (medians over the repetitions, the two models alternating so load drifts hit both alike).
//! Run: `cargo bench -p stage-fe --bench modes` (or `bash scripts/bench-modes.sh`);
//! `MODES_BENCH_REPS=5` for more repetitions.

use stage_fe::{ModalAnalysis, ModalAnalyzer};
use stage_spec::{ModelChoice, Spec, ThetaP};
use std::process::Command;
use std::time::Instant;

// The allocator of the `optimizer` binary, so the figures match the CLI.
#[global_allocator]
static ALLOCATOR: stage_fe::HugePageAllocator = stage_fe::HugePageAllocator;

const CHILD_ENV: &str = "MODES_BENCH_CHILD";

struct Case {
    name: &'static str,
    spec: &'static str,
    theta: [f64; 5],
}

const CASES: [Case; 2] = [
    Case {
        name: "case-1 point",
        spec: "case1-proposed",
        theta: [1.0, 1.0, 65.87, 1.0, 12.74],
    },
    Case {
        name: "case-2 proposed",
        spec: "case2-proposed",
        theta: [1.0, 1.0, 68.5, 1.0, 19.4],
    },
];

/// One child's figures.
#[derive(Clone, Copy)]
struct Figures {
    cold_s: f64,
    warm_s: f64,
    peak_mb: f64,
    dofs: usize,
    f1_hz: f64,
}

fn main() -> anyhow::Result<()> {
    if let Ok(what) = std::env::var(CHILD_ENV) {
        return child(&what);
    }
    let reps: usize = std::env::var("MODES_BENCH_REPS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    println!("modal analysis, whole stage vs quarter models ({reps} runs each, medians)");
    for (index, case) in CASES.iter().enumerate() {
        let mut full = Vec::new();
        let mut quarter = Vec::new();
        for _ in 0..reps {
            full.push(run_child(index, "full")?);
            quarter.push(run_child(index, "quarter")?);
        }
        let (f, q) = (median(&full), median(&quarter));
        println!(
            "{:<16} {:>6} DOFs  f1 {:.3} / {:.3} Hz",
            case.name, f.dofs, f.f1_hz, q.f1_hz
        );
        for (label, x) in [("full", f), ("quarter", q)] {
            println!(
                "  {label:<8} cold {:>7.3} s   warm {:>7.3} s   peak memory {:>6.0} MB",
                x.cold_s, x.warm_s, x.peak_mb
            );
        }
        println!(
            "  ratio    cold {:>6.2}x    warm {:>6.2}x    memory {:>6.2}x",
            f.cold_s / q.cold_s,
            f.warm_s / q.warm_s,
            f.peak_mb / q.peak_mb
        );
    }
    Ok(())
}

fn run_child(case: usize, model: &str) -> anyhow::Result<Figures> {
    let out = Command::new(std::env::current_exe()?)
        .env(CHILD_ENV, format!("{case}:{model}"))
        .output()?;
    if !out.status.success() {
        anyhow::bail!(
            "benchmark child {case}:{model} failed: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let text = String::from_utf8(out.stdout)?;
    let v: Vec<f64> = text
        .split_whitespace()
        .map(|t| t.parse())
        .collect::<Result<_, _>>()?;
    Ok(Figures {
        cold_s: v[0],
        warm_s: v[1],
        peak_mb: v[2],
        dofs: v[3] as usize,
        f1_hz: v[4],
    })
}

/// Per figure, the median over the runs.
fn median(runs: &[Figures]) -> Figures {
    let med = |f: fn(&Figures) -> f64| {
        let mut v: Vec<f64> = runs.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    Figures {
        cold_s: med(|x| x.cold_s),
        warm_s: med(|x| x.warm_s),
        peak_mb: med(|x| x.peak_mb),
        dofs: runs[0].dofs,
        f1_hz: runs[0].f1_hz,
    }
}

fn child(what: &str) -> anyhow::Result<()> {
    let (case, model) = what.split_once(':').expect("case:model");
    let case = &CASES[case.parse::<usize>()?];
    let mut spec = Spec::load(format!(
        "{}/../optimizer/specs/{}.toml",
        env!("CARGO_MANIFEST_DIR"),
        case.spec
    ))?;
    spec.modes.model = if model == "full" {
        ModelChoice::Full
    } else {
        ModelChoice::Auto
    };
    let theta = ThetaP::from_array(case.theta);
    let start = Instant::now();
    let mut analyzer = ModalAnalyzer::new(&spec);
    let cold = analyzer.analyze(&theta, None)?;
    let cold_s = start.elapsed().as_secs_f64();
    let mut previous: ModalAnalysis = cold.clone();
    let mut warm_s = Vec::new();
    for ds in [0.5, -0.3, 0.2] {
        let mut t = theta;
        t.s_mm += ds;
        t.h_r_mm += 0.1 * ds;
        let start = Instant::now();
        let warm = analyzer.analyze(&t, Some(&previous))?;
        warm_s.push(start.elapsed().as_secs_f64());
        previous = warm;
    }
    warm_s.sort_by(f64::total_cmp);
    println!(
        "{cold_s} {} {} {} {}",
        warm_s[1],
        peak_resident_mb(),
        cold.dofs,
        cold.flexible_hz[0]
    );
    Ok(())
}

/// Peak resident set size of this process (Linux `VmHWM`), MB; 0 where unknown.
fn peak_resident_mb() -> f64 {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM:"))
                .and_then(|l| l.split_whitespace().nth(1))
                .and_then(|kb| kb.parse::<f64>().ok())
        })
        .map_or(0.0, |kb| kb / 1024.0)
}
