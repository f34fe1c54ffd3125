//! The omega_high sweep (paper Fig. "case_2_mass_gram", docs/design-notes.md section 9): for each
//! omega_high from high to low, the whole design chain (geometry optimization warm-started from
//! the previous optimum, placement, control, design point, FMU, validation), once per chain of a
//! grid of placement weights gamma and control target bandwidths.
//!
//! Robustness: every finished point is one line of `DIR/sweep.jsonl`, appended atomically
//! ([`store`]); `--resume` continues a killed run from those lines (no point lost, none computed
//! twice); `DIR/sweep.json` (the manifest) pins the spec and the grid, so a resume or a merge of
//! results from a different spec is refused. Scale-out: chains are independent, so they run in
//! parallel threads (`jobs`) and split over Slurm array tasks ([`plan::Shard`]); one chain can
//! also be cut into contiguous omega_high segments (`segments`), each warm-started along itself
//! from a cold start at its first point, so one chain spreads over tasks too; [`merge`] combines
//! the task directories and reports what is missing (`report`).

pub mod plan;
pub(crate) mod plots;
pub(crate) mod report;
pub(crate) mod select;
pub mod store;

pub use crate::chain::{AnalyzedStarts, ChainOptions, ChannelResult, DesignResult};

use anyhow::{bail, Context, Result};
use plan::{point_dir, Chain, RangeOverride, Shard, SweepPlan, Unit};
use serde::{Deserialize, Serialize};
use stage_spec::Spec;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Instant;
use store::{csv_text, ResultStore, SweepRecord, CSV_FILE, RESULTS_FILE};

/// The manifest file of a sweep directory.
pub const MANIFEST_FILE: &str = "sweep.json";

/// What a sweep directory holds: the spec and grid its records belong to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    /// Where the spec was read from (for the record only; `spec` is what counts).
    pub spec_path: PathBuf,
    pub spec: Spec,
    pub plan: SweepPlan,
    /// The ids of the chains this directory computes (all of them after a complete merge).
    pub chains: Vec<String>,
    pub warm_start: bool,
    /// The segments each chain's points are cut into (`--segments`; 1 in older manifests).
    #[serde(default = "one")]
    pub segments: usize,
    /// The task this directory belongs to (`--task-index/--tasks`; none after a merge and in
    /// older manifests).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<Shard>,
}

fn one() -> usize {
    1
}

impl Manifest {
    /// Why `self` (found on disk) and `other` cannot share one results file, if they cannot.
    fn mismatch(&self, other: &Manifest) -> Option<&'static str> {
        if self.spec != other.spec {
            Some("a different spec")
        } else if self.plan.omegas_hz != other.plan.omegas_hz {
            Some("different omega_high points (--from/--to/--step or [sweep])")
        } else if self.plan.chains != other.plan.chains {
            Some("a different chain grid ([sweep] gammas/bandwidths_hz)")
        } else if self.warm_start != other.warm_start {
            Some("a different warm-start setting (--no-warm-start)")
        } else if self.segments != other.segments {
            Some("a different number of segments (--segments)")
        } else {
            None
        }
    }

    fn load(dir: &Path) -> Result<Option<Manifest>> {
        let path = dir.join(MANIFEST_FILE);
        if !path.exists() {
            return Ok(None);
        }
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        let manifest = serde_json::from_str(&text)
            .with_context(|| format!("{} is not a sweep manifest", path.display()))?;
        Ok(Some(manifest))
    }

    fn save(&self, dir: &Path) -> Result<()> {
        let text = serde_json::to_string_pretty(self)? + "\n";
        Ok(stage_files::write_atomically(
            &dir.join(MANIFEST_FILE),
            text.as_bytes(),
        )?)
    }
}

/// How to run a sweep (defaults: one job, one task, warm start, no progress bar).
#[derive(Debug, Clone)]
pub struct SweepOptions {
    pub out_dir: PathBuf,
    /// Overrides of the spec's `[sweep]` range.
    pub range: RangeOverride,
    /// Continue the sweep in `out_dir` instead of refusing to touch its results.
    pub resume: bool,
    /// With `resume`: compute the failed points again.
    pub retry_failed: bool,
    /// Chains computed in parallel.
    pub jobs: usize,
    /// The work units of this task.
    pub shard: Shard,
    /// Each chain's points cut into this many contiguous segments, each cold-started at its first
    /// point (1: one warm-started chain).
    pub segments: usize,
    /// Start each point's geometry optimization at the previous optimum (else at the spec's
    /// theta_p, the "cold" reference of the benchmark).
    pub warm_start: bool,
    /// A progress bar with ETA on stderr.
    pub progress: bool,
}

impl SweepOptions {
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        SweepOptions {
            out_dir: out_dir.into(),
            range: RangeOverride::default(),
            resume: false,
            retry_failed: false,
            jobs: 1,
            shard: Shard::default(),
            segments: 1,
            warm_start: true,
            progress: false,
        }
    }
}

/// One point handed to the evaluator.
pub struct SweepPoint<'a> {
    pub chain: &'a Chain,
    pub index: usize,
    pub omega_high_hz: f64,
    /// The spec of this point (f_high_hz = omega_high, the chain's gamma and target bandwidth).
    pub spec: &'a Spec,
    pub spec_path: &'a Path,
    /// The warm start, the layout's variables in mm (None: the spec's own design).
    pub start_mm: Option<Vec<f64>>,
    /// Where the point's files go (created by the evaluator).
    pub out_dir: &'a Path,
}

/// What a sweep run did.
#[derive(Debug, Clone)]
pub struct SweepSummary {
    pub plan: SweepPlan,
    /// Every record of the directory's chains, in grid order (chain, then omega_high falling).
    pub records: Vec<SweepRecord>,
    /// Points computed by this run (the others were already done).
    pub computed: usize,
    pub seconds: f64,
    pub pictures: Vec<PathBuf>,
    /// The design the tool picks from the sweep (`select`), also in `DIR/selection.json`.
    pub selection: select::SweepSelection,
}

/// Runs `optimizer sweep` with the real design chain.
pub fn run_sweep(spec_path: &Path, options: &SweepOptions) -> Result<SweepSummary> {
    let spec = crate::load_spec(spec_path)?;
    let analyzed_starts = Arc::new(AnalyzedStarts::new(options.jobs.max(1)));
    run_sweep_with(&spec, spec_path, options, |point| {
        crate::chain::run_design_chain(
            point.spec,
            point.spec_path,
            point.out_dir,
            &ChainOptions {
                start_mm: point.start_mm.clone(),
                coarse_start: false,
                progress: false,
                analyzed_starts: Some(analyzed_starts.clone()),
            },
        )
    })
}

/// The sweep with any point evaluator (the design chain in production, a model in tests).
pub fn run_sweep_with<F>(
    spec: &Spec,
    spec_path: &Path,
    options: &SweepOptions,
    evaluate: F,
) -> Result<SweepSummary>
where
    F: Fn(&SweepPoint) -> Result<DesignResult> + Sync,
{
    let start = Instant::now();
    let plan = SweepPlan::new(spec, &options.range)?;
    let selected =
        options
            .shard
            .select_units(&plan.chains, plan.omegas_hz.len(), options.segments)?;
    let mut chain_ids: Vec<String> = selected.iter().map(|u| u.chain.id.clone()).collect();
    chain_ids.dedup();
    let out = &options.out_dir;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let manifest = Manifest {
        spec_path: spec_path.to_path_buf(),
        spec: spec.clone(),
        plan: plan.clone(),
        chains: chain_ids,
        warm_start: options.warm_start,
        segments: options.segments,
        shard: Some(options.shard),
    };
    prepare_directory(out, &manifest, options.resume)?;
    let results_path = out.join(RESULTS_FILE);
    let (mut results, mut records) = ResultStore::open(&results_path)?;
    if options.retry_failed {
        records.retain(|r| r.error.is_none());
        drop(results);
        store::write_records(&results_path, &records)?;
        (results, records) = ResultStore::open(&results_path)?;
    }
    check_records(&manifest, &selected, &records, &results_path)?;
    manifest.save(out)?;

    let total = selected.iter().map(|u| u.points.len()).sum();
    let bar = progress_bar(options.progress, total, records.len());
    let done_before = records.len();
    if options.progress && !stage_files::stderr_is_terminal() {
        eprintln!(
            "sweep: {} of {total} point(s) to compute ({} already stored) into {}",
            total - done_before,
            done_before,
            out.display()
        );
    }
    let state = Mutex::new(SharedState {
        store: results,
        records,
        out_dir: out.clone(),
        plan: plan.clone(),
    });
    let context = ChainContext {
        spec,
        spec_path,
        plan: &plan,
        options,
        state: &state,
        bar: &bar,
        log_lines: options.progress && !stage_files::stderr_is_terminal(),
        stop: AtomicBool::new(false),
    };
    let next = AtomicUsize::new(0);
    let jobs = options.jobs.clamp(1, selected.len());
    let outcome: Result<()> = std::thread::scope(|scope| {
        let workers: Vec<_> = (0..jobs)
            .map(|_| {
                scope.spawn(|| -> Result<()> {
                    while let Some(unit) = selected.get(next.fetch_add(1, Ordering::SeqCst)) {
                        context.run_unit(unit, &evaluate).inspect_err(|_| {
                            context.stop.store(true, Ordering::SeqCst);
                        })?;
                    }
                    Ok(())
                })
            })
            .collect();
        // Join every worker (an unjoined panicked one would panic the scope), then report the
        // first failure.
        let outcomes: Vec<Result<()>> = workers
            .into_iter()
            .map(|w| {
                w.join()
                    .unwrap_or_else(|_| bail!("a sweep worker panicked"))
            })
            .collect();
        outcomes.into_iter().find(Result::is_err).unwrap_or(Ok(()))
    });
    bar.finish_and_clear();
    let state = state.into_inner().unwrap_or_else(|p| p.into_inner());
    outcome?;
    let mut records = state.records;
    sort_in_grid_order(&plan, &mut records);
    let (pictures, selection) = write_tables_and_pictures(out, &plan, &records)?;
    Ok(SweepSummary {
        plan,
        computed: records.len() - done_before,
        records,
        seconds: start.elapsed().as_secs_f64(),
        pictures,
        selection,
    })
}

/// Refuses to overwrite results without `--resume`, and to resume a different sweep.
fn prepare_directory(out: &Path, manifest: &Manifest, resume: bool) -> Result<()> {
    let results_path = out.join(RESULTS_FILE);
    let has_results = std::fs::metadata(&results_path).is_ok_and(|m| m.len() > 0);
    let on_disk = Manifest::load(out)?;
    if !resume {
        if has_results {
            bail!(
                "{} already holds sweep results; use --resume to continue that sweep, or \
                 choose another --out (results are never overwritten)",
                results_path.display()
            );
        }
        return Ok(());
    }
    match on_disk {
        Some(found) => {
            if let Some(why) = found.mismatch(manifest) {
                bail!(
                    "cannot resume: the sweep in {} was started with {why}",
                    out.display()
                );
            }
            if let (Some(a), Some(b)) = (found.shard, manifest.shard) {
                if a != b {
                    bail!(
                        "cannot resume: the sweep in {} is task {} of {}, this run task {} of {} \
                         (--task-index/--tasks)",
                        out.display(),
                        a.index,
                        a.count,
                        b.index,
                        b.count
                    );
                }
            }
            // A resume may add chains (e.g. complete a partial merge), never drop stored ones.
            if !found.chains.iter().all(|c| manifest.chains.contains(c)) {
                bail!(
                    "cannot resume: the sweep in {} computes chains {:?}, this task only {:?} \
                     (--task-index/--tasks)",
                    out.display(),
                    found.chains,
                    manifest.chains
                );
            }
            Ok(())
        }
        None if has_results => bail!(
            "cannot resume: {} has results but no {MANIFEST_FILE}",
            out.display()
        ),
        None => Ok(()),
    }
}

/// Every stored record must be a point of this task's work units, at most once.
fn check_records(
    manifest: &Manifest,
    units: &[Unit],
    records: &[SweepRecord],
    path: &Path,
) -> Result<()> {
    let mut seen = BTreeSet::new();
    for r in records {
        let known = units
            .iter()
            .any(|u| u.chain.id == r.chain && u.points.contains(&r.index))
            && manifest
                .plan
                .omegas_hz
                .get(r.index)
                .is_some_and(|w| (w - r.omega_high_hz).abs() < 1e-9);
        if !known {
            bail!(
                "{}: record chain {} point {} ({} Hz) is not part of this sweep or task \
                 (--task-index/--tasks/--segments)",
                path.display(),
                r.chain,
                r.index,
                r.omega_high_hz
            );
        }
        if !seen.insert(r.key()) {
            bail!(
                "{}: chain {} omega_high {} Hz is stored twice",
                path.display(),
                r.chain,
                r.omega_high_hz
            );
        }
    }
    Ok(())
}

struct SharedState {
    store: ResultStore,
    records: Vec<SweepRecord>,
    out_dir: PathBuf,
    plan: SweepPlan,
}

impl SharedState {
    /// Stores a finished point (the line first: it is what a resume trusts) and refreshes the CSV.
    fn finish(&mut self, record: SweepRecord) -> Result<()> {
        self.store.append(&record)?;
        self.records.push(record);
        let mut sorted = self.records.clone();
        sort_in_grid_order(&self.plan, &mut sorted);
        Ok(stage_files::write_atomically(
            &self.out_dir.join(CSV_FILE),
            csv_text(&sorted).as_bytes(),
        )?)
    }
}

struct ChainContext<'a> {
    spec: &'a Spec,
    spec_path: &'a Path,
    plan: &'a SweepPlan,
    options: &'a SweepOptions,
    state: &'a Mutex<SharedState>,
    bar: &'a indicatif::ProgressBar,
    /// One line per finished point on standard error (it is a log, not a terminal: the bar is
    /// hidden there).
    log_lines: bool,
    /// Set when a worker fails on storage, so the others stop after their current point.
    stop: AtomicBool,
}

impl ChainContext<'_> {
    /// Runs the missing points of one work unit (a chain's segment) in order, each warm-started
    /// from the last design before it in the segment (computed now or stored by an earlier run);
    /// the segment's first point starts cold.
    fn run_unit<F>(&self, unit: &Unit, evaluate: &F) -> Result<()>
    where
        F: Fn(&SweepPoint) -> Result<DesignResult>,
    {
        let chain = unit.chain;
        let stored: Vec<SweepRecord> = {
            let state = self.state.lock().unwrap_or_else(|p| p.into_inner());
            state
                .records
                .iter()
                .filter(|r| r.chain == chain.id)
                .cloned()
                .collect()
        };
        let mut previous: Option<Vec<f64>> = None;
        for index in unit.points.clone() {
            let omega_high_hz = self.plan.omegas_hz[index];
            if let Some(done) = stored.iter().find(|r| r.index == index) {
                if let Some(d) = &done.design {
                    previous = Some(d.theta_mm.clone());
                }
                continue;
            }
            if self.stop.load(Ordering::SeqCst) {
                return Ok(());
            }
            let record =
                self.compute_point(chain, index, omega_high_hz, previous.take(), evaluate)?;
            if let Some(d) = &record.design {
                previous = Some(d.theta_mm.clone());
            }
            let message = point_message(&record);
            self.bar.set_message(message.clone());
            self.state
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .finish(record)?;
            self.bar.inc(1);
            if self.log_lines {
                eprintln!("{}", progress_line(self.bar, &message));
            }
        }
        Ok(())
    }

    fn compute_point<F>(
        &self,
        chain: &Chain,
        index: usize,
        omega_high_hz: f64,
        previous: Option<Vec<f64>>,
        evaluate: &F,
    ) -> Result<SweepRecord>
    where
        F: Fn(&SweepPoint) -> Result<DesignResult>,
    {
        let spec = self.plan.point_spec(self.spec, chain, index)?;
        let relative = point_dir(chain, omega_high_hz);
        let out_dir = self.options.out_dir.join(&relative);
        let start_mm = previous.filter(|_| self.options.warm_start);
        let point = SweepPoint {
            chain,
            index,
            omega_high_hz,
            spec: &spec,
            spec_path: self.spec_path,
            start_mm: start_mm.clone(),
            out_dir: &out_dir,
        };
        let outcome = evaluate(&point);
        let (design, error) = match outcome {
            Ok(mut d) => {
                d.design_point = relative.join(&d.design_point);
                d.fmu = relative.join(&d.fmu);
                (Some(d), None)
            }
            Err(e) => (None, Some(format!("{e:#}"))),
        };
        Ok(SweepRecord {
            chain: chain.id.clone(),
            index,
            omega_high_hz,
            gamma: chain.gamma,
            target_bandwidth_hz: chain.target_bandwidth_hz,
            warm_started: start_mm.is_some(),
            start_theta_mm: match start_mm {
                Some(v) => v,
                None => stage_fe::Layout::of_spec(&spec)?.initial_mm,
            },
            error,
            design,
        })
    }
}

fn point_message(record: &SweepRecord) -> String {
    match &record.design {
        Some(d) => format!(
            "{} {} Hz: {:.3} kg, {} FE evaluations",
            record.chain, record.omega_high_hz, d.mass_kg, d.fe_evaluations
        ),
        None => format!("{} {} Hz: failed", record.chain, record.omega_high_hz),
    }
}

/// The log line of a finished point: `sweep [elapsed] done/total points, ETA ..: <point>`.
fn progress_line(bar: &indicatif::ProgressBar, point: &str) -> String {
    let eta = if bar.length().is_some_and(|len| bar.position() >= len) {
        "done".to_string()
    } else {
        format!("ETA {}", indicatif::HumanDuration(bar.eta()))
    };
    format!(
        "sweep [{}] {}/{} points, {eta}: {point}",
        indicatif::HumanDuration(bar.elapsed()),
        bar.position(),
        bar.length().unwrap_or(0)
    )
}

/// The sweep's bar: drawn on a terminal; in a log it is hidden and each finished point writes a
/// [`progress_line`] instead (a point is the unit a log reader counts).
fn progress_bar(show: bool, total: usize, done: usize) -> indicatif::ProgressBar {
    let bar = if show && stage_files::stderr_is_terminal() {
        stage_files::progress_bar(
            true,
            total,
            "sweep [{elapsed_precise}] {bar:30} {pos}/{len} points, ETA {eta} {msg}",
        )
    } else {
        // Hidden, but counting: the log lines read its position, length and ETA.
        indicatif::ProgressBar::with_draw_target(
            Some(total as u64),
            indicatif::ProgressDrawTarget::hidden(),
        )
    };
    bar.set_position(done as u64);
    // The ETA must come from this run's pace, not count the points a killed run finished.
    bar.reset_eta();
    bar
}

/// Orders records as the grid does: chain position, then omega_high falling.
fn sort_in_grid_order(plan: &SweepPlan, records: &mut [SweepRecord]) {
    records.sort_by_key(|r| (plan.chain_position(&r.chain), r.index));
}

/// The CSV twin, the design selection (`selection.json`) and the pictures (the pick marked) of a
/// directory's records.
fn write_tables_and_pictures(
    out: &Path,
    plan: &SweepPlan,
    records: &[SweepRecord],
) -> Result<(Vec<PathBuf>, select::SweepSelection)> {
    stage_files::write_atomically(&out.join(CSV_FILE), csv_text(records).as_bytes())?;
    let selection = select::select(records);
    stage_files::write_atomically(
        &out.join(select::SELECTION_FILE),
        (serde_json::to_string_pretty(&selection)? + "\n").as_bytes(),
    )?;
    let marked = selection.pick.as_ref().map(|p| plots::Marked {
        omega_high_hz: p.omega_high_hz,
        mass_kg: p.mass_kg,
        lowest_bandwidth_hz: p.lowest_bandwidth_hz,
    });
    let pictures = plots::draw_all(plan, records, out, marked)?;
    Ok((pictures, selection))
}

/// A point whose mass rose as omega_high fell: a larger feasible set cannot cost mass, so the
/// heavier design is a local optimum.
#[derive(Debug, Clone, PartialEq)]
pub struct MassIncrease {
    pub chain: String,
    pub previous_omega_high_hz: f64,
    pub omega_high_hz: f64,
    pub previous_mass_kg: f64,
    pub mass_kg: f64,
}

/// The mass increases between consecutive designs of a chain (`records` in grid order).
pub fn mass_increases(records: &[SweepRecord]) -> Vec<MassIncrease> {
    records
        .windows(2)
        .filter_map(|pair| {
            let [a, b] = pair else { return None };
            let (da, db) = (a.design.as_ref()?, b.design.as_ref()?);
            let rose = a.chain == b.chain
                && b.omega_high_hz < a.omega_high_hz
                && db.mass_kg > da.mass_kg * (1.0 + 1e-9);
            rose.then(|| MassIncrease {
                chain: a.chain.clone(),
                previous_omega_high_hz: a.omega_high_hz,
                omega_high_hz: b.omega_high_hz,
                previous_mass_kg: da.mass_kg,
                mass_kg: db.mass_kg,
            })
        })
        .collect()
}

/// The report of a sweep: one row per point.
pub fn summary_table(summary: &SweepSummary) -> String {
    use std::fmt::Write as _;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<14} {:>7} {:>8} {:>8} {:>8} {:>10} {:>8} {:>6} {:>5} {:>5} {:>7}",
        "chain",
        "w_high",
        "mass kg",
        "f1 Hz",
        "f2 Hz",
        "J_p+J_o",
        "bw Hz",
        "max|S|",
        "start",
        "FE",
        "s"
    );
    for r in &summary.records {
        match &r.design {
            Some(d) => {
                let max_s = d
                    .channels
                    .values()
                    .map(|c| c.max_sensitivity)
                    .fold(0.0, f64::max);
                let f = |i: usize| d.flexible_hz.get(i).copied().unwrap_or(f64::NAN);
                let _ = writeln!(
                    out,
                    "{:<14} {:>7.1} {:>8.4} {:>8.1} {:>8.1} {:>10.4} {:>8.1} {:>6.2} {:>5} {:>5} {:>7.1}",
                    r.chain,
                    r.omega_high_hz,
                    d.mass_kg,
                    f(0),
                    f(1),
                    d.placement_objective,
                    plots::lowest_bandwidth_hz(d),
                    max_s,
                    if r.warm_started { "warm" } else { "cold" },
                    d.fe_evaluations,
                    d.seconds
                );
            }
            None => {
                let _ = writeln!(
                    out,
                    "{:<14} {:>7.1} failed: {}",
                    r.chain,
                    r.omega_high_hz,
                    r.error.as_deref().unwrap_or("")
                );
            }
        }
    }
    for m in mass_increases(&summary.records) {
        let _ = writeln!(
            out,
            "warning: chain {}: mass rose from {:.4} kg at {} Hz to {:.4} kg at {} Hz \
             (a local optimum)",
            m.chain, m.previous_mass_kg, m.previous_omega_high_hz, m.mass_kg, m.omega_high_hz
        );
    }
    let _ = writeln!(out, "selection: {}", summary.selection.verdict);
    let _ = writeln!(
        out,
        "{} point(s) computed in {:.1} s, {} stored",
        summary.computed,
        summary.seconds,
        summary.records.len()
    );
    out
}

/// What `optimizer merge` did.
#[derive(Debug, Clone)]
pub struct MergeSummary {
    pub records: usize,
    /// The design selection of the merged sweep.
    pub selection: select::SweepSelection,
    pub chains: Vec<String>,
    pub pictures: Vec<PathBuf>,
    /// What the merged sweep lacks (missing and failed points) and what the segment starts cost.
    pub report: report::Completeness,
}

/// Combines sweep directories of one spec and grid (e.g. the Slurm tasks' directories) into
/// `out`: the records, the point files (copied), a manifest, the CSV and the pictures.
pub fn merge(inputs: &[PathBuf], out: &Path) -> Result<MergeSummary> {
    let Some(first_dir) = inputs.first() else {
        bail!("merge needs at least one sweep directory");
    };
    let results_out = out.join(RESULTS_FILE);
    if std::fs::metadata(&results_out).is_ok_and(|m| m.len() > 0) {
        bail!(
            "{} already holds sweep results; merge into an empty directory",
            results_out.display()
        );
    }
    let out_canonical = out.canonicalize().ok();
    let mut merged: Option<Manifest> = None;
    let mut records: Vec<(SweepRecord, &Path)> = Vec::new();
    let mut task_dirs: Vec<(Shard, PathBuf)> = Vec::new();
    let mut skipped = Vec::new();
    for dir in inputs {
        if out_canonical.is_some() && dir.canonicalize().ok() == out_canonical {
            bail!("merge: the output {} is also an input", out.display());
        }
        let Some(manifest) = Manifest::load(dir)? else {
            // A task killed before it wrote its manifest holds nothing: its points are reported
            // missing. Results without a manifest cannot be placed in the grid.
            if std::fs::metadata(dir.join(RESULTS_FILE)).is_ok_and(|m| m.len() > 0) || !dir.is_dir()
            {
                bail!(
                    "{} has no {MANIFEST_FILE}: not a sweep directory",
                    dir.display()
                );
            }
            skipped.push(dir.clone());
            continue;
        };
        if let Some(shard) = manifest.shard {
            task_dirs.push((shard, dir.clone()));
        }
        match &mut merged {
            None => merged = Some(manifest),
            Some(m) => {
                if let Some(why) = m.mismatch(&manifest) {
                    bail!(
                        "merge: {} was computed with {why} than {}",
                        dir.display(),
                        first_dir.display()
                    );
                }
                m.chains.extend(manifest.chains);
            }
        }
        for record in store::read_records(&dir.join(RESULTS_FILE))? {
            if let Some((_, other)) = records.iter().find(|(r, _)| r.key() == record.key()) {
                bail!(
                    "merge: chain {} omega_high {} Hz is in both {} and {}",
                    record.chain,
                    record.omega_high_hz,
                    other.display(),
                    dir.display()
                );
            }
            records.push((record, dir));
        }
    }
    let mut manifest = merged.with_context(|| {
        format!(
            "merge: no sweep in {} (no {MANIFEST_FILE}: no task got as far as starting)",
            inputs
                .iter()
                .map(|d| d.display().to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    })?;
    let plan = manifest.plan.clone();
    manifest.chains.sort_by_key(|id| plan.chain_position(id));
    manifest.chains.dedup();
    manifest.shard = None;
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    for (record, dir) in &records {
        if let Some(chain) = plan.chain(&record.chain) {
            if record.design.is_some() {
                let relative = point_dir(chain, record.omega_high_hz);
                copy_tree(&dir.join(&relative), &out.join(&relative))?;
            }
        }
    }
    let mut records: Vec<SweepRecord> = records.into_iter().map(|(r, _)| r).collect();
    sort_in_grid_order(&plan, &mut records);
    store::write_records(&results_out, &records)?;
    manifest.save(out)?;
    let (pictures, selection) = write_tables_and_pictures(out, &plan, &records)?;
    let mut report = report::Completeness::new(&plan, manifest.segments, &task_dirs, &records);
    report.skipped = skipped;
    stage_files::write_atomically(&out.join(report::REPORT_FILE), report.text().as_bytes())?;
    Ok(MergeSummary {
        records: records.len(),
        selection,
        chains: manifest.chains,
        pictures,
        report,
    })
}

/// Copies a directory tree (a point's design point and FMU); a missing source is an error, since
/// the record names files in it.
fn copy_tree(from: &Path, to: &Path) -> Result<()> {
    std::fs::create_dir_all(to).with_context(|| format!("creating {}", to.display()))?;
    for entry in std::fs::read_dir(from).with_context(|| format!("reading {}", from.display()))? {
        let entry = entry?;
        let target = to.join(entry.file_name());
        if entry.file_type()?.is_dir() {
            copy_tree(&entry.path(), &target)?;
        } else {
            std::fs::copy(entry.path(), &target).with_context(|| {
                format!("copying {} to {}", entry.path().display(), target.display())
            })?;
        }
    }
    Ok(())
}

/// Arguments of `optimizer sweep` (the CLI's struct maps onto this).
#[derive(Debug, Clone)]
pub struct SweepCommand {
    pub spec: PathBuf,
    pub options: SweepOptions,
}

/// Runs `optimizer sweep`; returns the report for stdout. Ctrl-C or SIGTERM stop it with a
/// line naming what is stored and the command that continues it ([`interrupted_message`]).
pub fn run_cli(command: &SweepCommand) -> Result<String> {
    let out_dir = command.options.out_dir.clone();
    let resume = resume_command(command);
    crate::interrupt::on_interrupt(move || interrupted_message(&out_dir, &resume))
        .context("installing the Ctrl-C handler")?;
    let summary = run_sweep(&command.spec, &command.options)?;
    let mut text = summary_table(&summary);
    text += &format!(
        "wrote {} ({}, {}, pictures)\n",
        command.options.out_dir.display(),
        RESULTS_FILE,
        CSV_FILE
    );
    Ok(text)
}

/// The command line that continues `command`'s sweep: the same spec, directory and every flag a
/// resume checks against the stored manifest, plus `--resume`.
pub fn resume_command(command: &SweepCommand) -> String {
    let o = &command.options;
    let program = std::env::args_os()
        .next()
        .map_or_else(|| "optimizer".into(), |p| p.to_string_lossy().into_owned());
    let mut words = vec![
        program,
        "sweep".into(),
        "--spec".into(),
        command.spec.display().to_string(),
        "--out".into(),
        o.out_dir.display().to_string(),
    ];
    let range = [
        ("--from", o.range.from_hz),
        ("--to", o.range.to_hz),
        ("--step", o.range.step_hz),
    ];
    for (flag, value) in range {
        if let Some(v) = value {
            words.extend([flag.to_string(), v.to_string()]);
        }
    }
    if o.shard.count != 1 {
        words.extend([
            "--task-index".into(),
            o.shard.index.to_string(),
            "--tasks".into(),
            o.shard.count.to_string(),
        ]);
    }
    if o.segments != 1 {
        words.extend(["--segments".into(), o.segments.to_string()]);
    }
    if o.jobs != 1 {
        words.extend(["--jobs".into(), o.jobs.to_string()]);
    }
    if !o.warm_start {
        words.push("--no-warm-start".into());
    }
    words.push("--resume".into());
    words
        .iter()
        .map(|w| shell_word(w))
        .collect::<Vec<_>>()
        .join(" ")
}

/// `word` as a POSIX shell reads it back: as it is when it holds only safe characters, else in
/// single quotes.
fn shell_word(word: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c);
    if !word.is_empty() && word.chars().all(safe) {
        word.to_string()
    } else {
        format!("'{}'", word.replace('\'', r"'\''"))
    }
}

/// What an interrupted sweep reports: the points stored in `out_dir` (read back from the results
/// file, so it is what a resume will find) and the command that continues the sweep.
pub fn interrupted_message(out_dir: &Path, resume: &str) -> String {
    let results = out_dir.join(RESULTS_FILE);
    let Ok(records) = store::read_records(&results) else {
        return format!(
            "interrupted before the first point was stored in {}; start again with:\n  {resume}",
            out_dir.display()
        );
    };
    let failed = records.iter().filter(|r| r.error.is_some()).count();
    let of_total = Manifest::load(out_dir)
        .ok()
        .flatten()
        .and_then(|m| task_points(&m))
        .map_or_else(String::new, |n| format!(" of {n}"));
    format!(
        "interrupted: {}{of_total} point(s) stored in {}{}; the point(s) being computed are \
         lost. Continue with:\n  {resume}",
        records.len(),
        results.display(),
        if failed > 0 {
            format!(" ({failed} failed; add --retry-failed to compute them again)")
        } else {
            String::new()
        },
    )
}

/// The number of points the task of `manifest` computes.
fn task_points(manifest: &Manifest) -> Option<usize> {
    let units = manifest
        .shard
        .unwrap_or_default()
        .select_units(
            &manifest.plan.chains,
            manifest.plan.omegas_hz.len(),
            manifest.segments,
        )
        .ok()?;
    Some(units.iter().map(|u| u.points.len()).sum())
}

/// Runs `optimizer merge`; returns the report for stdout. With `require_complete` a sweep with
/// a missing or failed point is an error (after the merged directory and its report are written).
pub fn run_merge_cli(inputs: &[PathBuf], out: &Path, require_complete: bool) -> Result<String> {
    let summary = merge(inputs, out)?;
    let text = format!(
        "merged {} point(s) of chains {} into {}\n{}selection: {}\n",
        summary.records,
        summary.chains.join(", "),
        out.display(),
        summary.report.text(),
        summary.selection.verdict
    );
    if require_complete && !summary.report.is_complete() {
        bail!(
            "{text}the merged sweep is incomplete (see {})",
            out.join(report::REPORT_FILE).display()
        );
    }
    Ok(text)
}
