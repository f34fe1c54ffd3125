//! What a merged sweep lacks: every point of the grid that no input directory holds (e.g. an
//! array task that failed for good or never ran), the points stored as failures, and what the
//! cold starts cost (the first point of every segment starts at the spec's theta_p).

use super::plan::{Shard, SweepPlan};
use super::store::SweepRecord;
use std::collections::BTreeSet;
use std::fmt::Write as _;
use std::path::PathBuf;

/// The report file `optimizer merge` writes into the merged directory.
pub const REPORT_FILE: &str = "merge-report.txt";

/// A point of the grid without a design.
#[derive(Debug, Clone, PartialEq)]
pub struct MissingPoint {
    pub chain: String,
    pub index: usize,
    pub omega_high_hz: f64,
    /// The array task that should have computed it (when the inputs name their tasks).
    pub task: Option<usize>,
    /// That task's input directory, if one was merged.
    pub task_dir: Option<PathBuf>,
    /// The stored failure (None: no record at all).
    pub error: Option<String>,
}

/// The completeness of a merged sweep.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Completeness {
    pub expected: usize,
    /// Points no input holds a record of.
    pub missing: Vec<MissingPoint>,
    /// Points stored as failures (`error`).
    pub failed: Vec<MissingPoint>,
    /// FE evaluations of the cold-started points (segment starts) and of the warm-started ones.
    pub cold_fe_evaluations: Vec<usize>,
    pub warm_fe_evaluations: Vec<usize>,
    pub tasks: Option<usize>,
    /// Input directories without a sweep (a task killed before it started its sweep).
    pub skipped: Vec<PathBuf>,
}

impl Completeness {
    /// Checks `records` (the merged ones) against the whole grid; `task_dirs` are the inputs'
    /// task identities (from their manifests).
    pub fn new(
        plan: &SweepPlan,
        segments: usize,
        task_dirs: &[(Shard, PathBuf)],
        records: &[SweepRecord],
    ) -> Self {
        let tasks = task_dirs.iter().map(|(s, _)| s.count).max();
        let points = plan.omegas_hz.len();
        let locate = |position: usize, index: usize| {
            let task = tasks.and_then(|n| Shard::task_of(n, position, points, segments, index));
            let dir = task.and_then(|t| {
                task_dirs
                    .iter()
                    .find(|(s, _)| s.index == t)
                    .map(|(_, d)| d.clone())
            });
            (task, dir)
        };
        let stored: BTreeSet<(String, usize)> = records.iter().map(SweepRecord::key).collect();
        let mut report = Completeness {
            expected: plan.chains.len() * points,
            tasks,
            ..Completeness::default()
        };
        for (position, chain) in plan.chains.iter().enumerate() {
            for (index, &omega_high_hz) in plan.omegas_hz.iter().enumerate() {
                if !stored.contains(&(chain.id.clone(), index)) {
                    let (task, task_dir) = locate(position, index);
                    report.missing.push(MissingPoint {
                        chain: chain.id.clone(),
                        index,
                        omega_high_hz,
                        task,
                        task_dir,
                        error: None,
                    });
                }
            }
        }
        for r in records {
            match (&r.design, &r.error) {
                (Some(d), _) if r.warm_started => report.warm_fe_evaluations.push(d.fe_evaluations),
                (Some(d), _) => report.cold_fe_evaluations.push(d.fe_evaluations),
                (None, error) => {
                    let (task, task_dir) = locate(plan.chain_position(&r.chain), r.index);
                    report.failed.push(MissingPoint {
                        chain: r.chain.clone(),
                        index: r.index,
                        omega_high_hz: r.omega_high_hz,
                        task,
                        task_dir,
                        error: error.clone(),
                    });
                }
            }
        }
        report
    }

    /// Every point of the grid has a design.
    pub fn is_complete(&self) -> bool {
        self.missing.is_empty() && self.failed.is_empty()
    }

    /// The report as text (the merge job's output and `merge-report.txt`).
    pub fn text(&self) -> String {
        let mut out = String::new();
        let designed = self.expected - self.missing.len() - self.failed.len();
        if self.is_complete() {
            let _ = writeln!(out, "complete: all {} point(s) designed", self.expected);
        } else {
            let _ = writeln!(
                out,
                "INCOMPLETE: {designed} of {} point(s) designed, {} missing (no record), {} failed",
                self.expected,
                self.missing.len(),
                self.failed.len()
            );
        }
        let whose = |p: &MissingPoint| match (p.task, &p.task_dir) {
            (Some(t), Some(dir)) => format!("task {t} ({})", dir.display()),
            (Some(t), None) => format!("task {t} (no directory of that task was merged)"),
            _ => "task unknown".to_string(),
        };
        for p in &self.missing {
            let _ = writeln!(
                out,
                "  missing: chain {} point {} ({} Hz), {}",
                p.chain,
                p.index,
                p.omega_high_hz,
                whose(p)
            );
        }
        for p in &self.failed {
            let _ = writeln!(
                out,
                "  failed:  chain {} point {} ({} Hz), {}: {}",
                p.chain,
                p.index,
                p.omega_high_hz,
                whose(p),
                p.error.as_deref().unwrap_or("")
            );
        }
        for dir in &self.skipped {
            let _ = writeln!(out, "  skipped: {} (no sweep started there)", dir.display());
        }
        if !self.missing.is_empty() {
            let _ = writeln!(
                out,
                "  to fill the gaps: rerun the named tasks with --resume on their directories \
                 (scripts/sweep-slurm.sh resume), then merge again"
            );
        }
        let mean = |v: &[usize]| v.iter().sum::<usize>() as f64 / v.len().max(1) as f64;
        let _ = writeln!(
            out,
            "FE evaluations: {} cold-started point(s) (segment starts) {} in all, {:.1} each; \
             {} warm-started {} in all, {:.1} each",
            self.cold_fe_evaluations.len(),
            self.cold_fe_evaluations.iter().sum::<usize>(),
            mean(&self.cold_fe_evaluations),
            self.warm_fe_evaluations.len(),
            self.warm_fe_evaluations.iter().sum::<usize>(),
            mean(&self.warm_fe_evaluations)
        );
        out
    }
}
