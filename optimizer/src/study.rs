//! `optimizer study`: the paper's two case studies end to end (docs/design-notes.md section 9, paper Tables
//! 3-4). A study is a pair of specs, a baseline and a proposed design; each runs through the
//! sequential chain ([`crate::chain`]), then the pair is compared: weight reduction, bandwidths,
//! robustness, the paper's claims checked on our FE, and a Markdown report next to the paper's
//! table. A study of a stage that is not the paper's (no `[paper]` tables, e.g.
//! `optimizer/specs/long-stage-study.toml`) reports our two designs only.

mod report;

use crate::chain::{
    design_chain, AnalyzedStarts, ChainOptions, ChainOverrides, ChainRun, DesignResult,
};

use crate::pictures::control::plot_loop_gains;
use crate::sweep::{self, plan::RangeOverride, SweepOptions};
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use stage_codesign::Method;
use stage_files::write_atomically;
use stage_spec::Spec;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::time::Instant;

/// A channel reaches its target when it is within this relative distance of it (the bandwidth
/// search's bisection tolerance is far finer).
const TARGET_REL_TOL: f64 = 1e-3;
/// The paper's robustness criterion, ||S||_inf <= 2 (eq. 7).
const MAX_SENSITIVITY: f64 = 2.0;
/// The paper's claim: the proposed designs weigh at least 55% less than their baselines.
const CLAIMED_WEIGHT_REDUCTION: f64 = 0.55;

/// A study file (`optimizer/specs/case1-study.toml`): the two specs and the paper's numbers.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyFile {
    case: String,
    /// Spec paths, relative to the study file.
    baseline: PathBuf,
    proposed: PathBuf,
    /// The proposed design is the pick of an omega_high sweep of the proposed spec (its
    /// `[sweep]` table) instead of the spec's own `f_high_hz`.
    #[serde(default)]
    select_from_sweep: bool,
    #[serde(default)]
    paper: Option<PaperTable>,
}

/// The paper's table for a case (Table 3 or 4), for the report.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperTable {
    pub baseline: PaperDesign,
    pub proposed: PaperDesign,
}

/// One column of the paper's table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PaperDesign {
    pub mass_kg: f64,
    pub f1_hz: f64,
    pub f2_hz: f64,
    pub bandwidth_z_hz: f64,
    pub bandwidth_theta_hz: f64,
    pub max_sensitivity: f64,
}

/// The built-in studies: the study files and specs compiled in, so `optimizer study case1` runs
/// from any directory.
const BUILTIN: [(&str, &str, &str, &str); 2] = [
    (
        "case1",
        include_str!("../specs/case1-study.toml"),
        include_str!("../specs/case1-baseline.toml"),
        include_str!("../specs/case1-proposed.toml"),
    ),
    (
        "case2",
        include_str!("../specs/case2-study.toml"),
        include_str!("../specs/case2-baseline.toml"),
        include_str!("../specs/case2-proposed.toml"),
    ),
];

/// The two roles of a study, in the order they run.
pub const ROLES: [&str; 2] = ["baseline", "proposed"];

/// A loaded study: the case name, its two specs (with where they came from) and the paper's table.
#[derive(Debug, Clone)]
pub struct Study {
    pub case: String,
    /// (spec, where it came from) for the baseline and the proposed design.
    pub designs: [(Spec, PathBuf); 2],
    pub paper: Option<PaperTable>,
    /// The proposed design is picked from an omega_high sweep ([`crate::sweep::select`]).
    pub select_from_sweep: bool,
}

impl Study {
    /// `case1`, `case2` (built in) or the path of a study TOML file.
    pub fn load(source: &str) -> Result<Study> {
        if let Some((case, study, baseline, proposed)) =
            BUILTIN.iter().find(|(name, ..)| *name == source)
        {
            let file: StudyFile = toml::from_str(study).context("built-in study file")?;
            let spec = |text: &str, path: &Path| -> Result<(Spec, PathBuf)> {
                let shown = Path::new("optimizer/specs").join(path);
                let spec = Spec::from_toml_str(text)
                    .with_context(|| format!("built-in spec {}", shown.display()))?;
                Ok((spec, shown))
            };
            return Ok(Study {
                case: case.to_string(),
                designs: [
                    spec(baseline, &file.baseline)?,
                    spec(proposed, &file.proposed)?,
                ],
                paper: file.paper,
                select_from_sweep: file.select_from_sweep,
            });
        }
        let path = Path::new(source);
        if !path.exists() {
            bail!(
                "unknown study {source:?}: give case1, case2 or the path of a study TOML file \
                 (e.g. optimizer/specs/case1-study.toml)"
            );
        }
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("reading study file {}", path.display()))?;
        let file: StudyFile = toml::from_str(&text)
            .with_context(|| format!("invalid study file {}", path.display()))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let spec = |relative: &Path| -> Result<(Spec, PathBuf)> {
            let spec_path = dir.join(relative);
            let spec = crate::load_spec(&spec_path)
                .with_context(|| format!("study {}", path.display()))?;
            Ok((spec, spec_path))
        };
        Ok(Study {
            case: file.case,
            designs: [spec(&file.baseline)?, spec(&file.proposed)?],
            paper: file.paper,
            select_from_sweep: file.select_from_sweep,
        })
    }

    /// Overrides the element size of both meshes (a quicker, coarser study).
    pub fn with_element_size_mm(mut self, size_mm: f64) -> Result<Study> {
        for (spec, path) in &mut self.designs {
            spec.mesh.element_size_mm = size_mm;
            spec.validate()
                .with_context(|| format!("--element-size-mm {size_mm} for {}", path.display()))?;
        }
        Ok(self)
    }
}

/// What `optimizer study` asks for.
#[derive(Debug, Clone)]
pub struct StudyRequest {
    /// `case1`, `case2` or a study TOML path.
    pub source: String,
    /// Default `out/<case>`.
    pub out_dir: Option<PathBuf>,
    /// Overrides both specs' optimization method.
    pub method: Option<Method>,
    /// Overrides both specs' mesh element size.
    pub element_size_mm: Option<f64>,
    pub progress: bool,
    /// Overrides of the proposed spec's `[sweep]` range (studies that select from a sweep).
    pub sweep_range: RangeOverride,
    /// Symmetric placement candidates re-ranked by the control design (None: 50; 0: off).
    pub rerank_candidates: Option<usize>,
}

/// How the study's proposed design was chosen (study.json `selection`).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StudySelection {
    /// The omega_high of the proposed design.
    pub omega_high_hz: f64,
    /// Whether it is the sweep's pick (false: no sweep point qualified and the proposed spec's
    /// own f_high_hz was used).
    pub picked_from_sweep: bool,
    pub rule: String,
    /// Why this omega_high: the selection's verdict (and the fallback when nothing qualified).
    pub reason: String,
    /// The sweep directory, relative to the study's out dir.
    pub sweep_dir: PathBuf,
    pub sweep_points: usize,
    pub feasible_points: usize,
    /// The picked sweep point's mass.
    pub sweep_mass_kg: Option<f64>,
    /// Whether the proposed chain, re-run from the pick's warm start, reproduced the sweep
    /// point's mass (relative 1e-6).
    pub reproduces_sweep_point: Option<bool>,
}

/// One design of study.json: the chain's result (paths relative to the study's out dir) and the
/// extra metrics of the report.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StudyDesign {
    #[serde(flatten)]
    pub result: DesignResult,
    pub spec: PathBuf,
    /// The magnet arrays' mass (case 2), part of `mass_kg` but fixed by the motor, not designed.
    pub magnet_mass_kg: f64,
    pub target_bandwidth_hz: f64,
    /// Closed-loop damping ratio of each controlled flexible mode (MIMO loop).
    pub flexible_damping: BTreeMap<String, f64>,
    /// Per channel: every uncontrolled flexible mode's coupling into the decoupled plant.
    pub flexible_coupling: BTreeMap<String, Vec<LimitingMode>>,
    /// Per channel: the uncontrolled flexible mode that limits its bandwidth (largest
    /// coupling / omega^2).
    pub limiting_mode: BTreeMap<String, LimitingMode>,
    /// The sampled-data loop (Tustin controller, ZOH plant): ||S||_inf per channel and MIMO stability.
    pub sampled_max_sensitivity: BTreeMap<String, f64>,
    pub sampled_mimo_stable: bool,
    /// The mirror-symmetry class (SS, SA, AS, AA) of each retained flexible mode, in mode order
    /// (null where the shape has no definite parity): with a layout symmetric about x = 0 and
    /// y = 0 a mode enters only the channel of its own class (z SS, theta_x SA, theta_y AS).
    #[serde(default)]
    pub flexible_classes: Vec<Option<stage_fe::SymmetryClass>>,
    pub optimization_method: Method,
    pub optimization_seconds: f64,
}

/// One of the paper's claims, checked on our results.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Claim {
    pub claim: String,
    pub holds: bool,
    pub detail: String,
}

/// study.json.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct StudyReport {
    pub case: String,
    /// 1 - proposed mass / baseline mass.
    pub weight_reduction: f64,
    /// The same without the magnet arrays (equal to `weight_reduction` without magnets).
    pub structure_weight_reduction: f64,
    pub designs: BTreeMap<String, StudyDesign>,
    pub claims: Vec<Claim>,
    pub paper: Option<PaperTable>,
    /// How the proposed design was chosen, when picked from a sweep.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub selection: Option<StudySelection>,
    pub fe_evaluations: usize,
    pub seconds: f64,
}

impl StudyReport {
    pub fn all_claims_hold(&self) -> bool {
        self.claims.iter().all(|c| c.holds)
    }
}

/// Runs a study: both chains, the comparison, study.json, report.md and the overlay plot.
pub fn run_study(request: &StudyRequest) -> Result<StudyReport> {
    let start = Instant::now();
    let mut study = Study::load(&request.source)?;
    if let Some(size_mm) = request.element_size_mm {
        study = study.with_element_size_mm(size_mm)?;
    }
    let out_dir = request
        .out_dir
        .clone()
        .unwrap_or_else(|| Path::new("out").join(&study.case));
    let (runs, selection) = run_chains(&study, &out_dir, request)?;
    let [baseline, proposed] = [&runs[0], &runs[1]];
    plot_loop_gains(
        &[("proposed", &proposed.point), ("baseline", &baseline.point)],
        &out_dir.join("loop-gains-compare.png"),
    )?;
    let mut designs = BTreeMap::new();
    for ((role, (spec, spec_path)), run) in ROLES.iter().zip(&study.designs).zip(&runs) {
        designs.insert(role.to_string(), study_design(role, spec, spec_path, run)?);
    }
    let weight_reduction = 1.0 - proposed.result.mass_kg / baseline.result.mass_kg;
    let structure_kg = |role: &str| {
        let d = &designs[role];
        d.result.mass_kg - d.magnet_mass_kg
    };
    let report = StudyReport {
        case: study.case.clone(),
        weight_reduction,
        structure_weight_reduction: 1.0 - structure_kg("proposed") / structure_kg("baseline"),
        claims: claims(weight_reduction, &designs),
        designs,
        paper: study.paper.clone(),
        selection,
        fe_evaluations: runs.iter().map(|r| r.result.fe_evaluations).sum(),
        seconds: start.elapsed().as_secs_f64(),
    };
    write_atomically(
        &out_dir.join("study.json"),
        (serde_json::to_string_pretty(&report)? + "\n").as_bytes(),
    )?;
    write_atomically(
        &out_dir.join("report.md"),
        report::markdown(&report, &runs).as_bytes(),
    )?;
    Ok(report)
}

/// Both chains, side by side on two threads when the machine has two cores (each FE solve is
/// sequential), one after the other otherwise; in role order. With `select_from_sweep` the
/// proposed side is the omega_high sweep, its pick and the chain re-run at the pick.
fn run_chains(
    study: &Study,
    out_dir: &Path,
    request: &StudyRequest,
) -> Result<(Vec<ChainRun>, Option<StudySelection>)> {
    let parallel = std::thread::available_parallelism().map_or(1, |n| n.get()) >= 2;
    let overrides = ChainOverrides {
        method: request.method,
        no_spinner: parallel || study.select_from_sweep,
        rerank_candidates: request.rerank_candidates,
    };
    let chain = |role: &str,
                 spec: &Spec,
                 spec_path: &Path,
                 start_mm: Option<Vec<f64>>|
     -> Result<ChainRun> {
        if request.progress {
            eprintln!("== {} {role}: {} ==", study.case, spec_path.display());
        }
        // A re-run of a sweep point (a start given) runs as the sweep ran it.
        let options = ChainOptions {
            coarse_start: start_mm.is_none(),
            start_mm,
            progress: request.progress,
            analyzed_starts: None,
        };
        let run = design_chain(spec, spec_path, &out_dir.join(role), &options, overrides)
            .with_context(|| format!("{} {role}", study.case))?;
        if request.progress {
            eprintln!(
                "== {} {role} done ==\n{}",
                study.case,
                run.control.summary()
            );
        }
        Ok(run)
    };
    let side = |role: usize| -> Result<(ChainRun, Option<StudySelection>)> {
        let (spec, path) = &study.designs[role];
        if role == 1 && study.select_from_sweep {
            let (picked_spec, start, mut selection) =
                sweep_and_pick(spec, path, out_dir, request, overrides)?;
            let run = chain(ROLES[role], &picked_spec, path, start)?;
            selection.reproduces_sweep_point = selection
                .sweep_mass_kg
                .map(|mass| (run.result.mass_kg / mass - 1.0).abs() <= 1e-6);
            return Ok((run, Some(selection)));
        }
        Ok((chain(ROLES[role], spec, path, None)?, None))
    };
    let sides: Vec<Result<(ChainRun, Option<StudySelection>)>> = if parallel {
        std::thread::scope(|scope| {
            let handles: Vec<_> = (0..2).map(|r| scope.spawn(move || side(r))).collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join()
                        .unwrap_or_else(|_| Err(anyhow::anyhow!("a design chain panicked")))
                })
                .collect()
        })
    } else {
        (0..2).map(side).collect()
    };
    let mut runs = Vec::new();
    let mut selection = None;
    for s in sides {
        let (run, sel) = s?;
        runs.push(run);
        selection = selection.or(sel);
    }
    Ok((runs, selection))
}

/// The sweep directory of a study that selects from a sweep.
const SWEEP_DIR: &str = "sweep";

/// Runs (or resumes: the sweep checkpoints every point) the omega_high sweep of the proposed
/// spec in `out_dir/sweep`, applies the selection rule and returns the spec and warm start of the
/// proposed chain: the pick's point, or the spec's own f_high_hz when no point qualifies.
fn sweep_and_pick(
    spec: &Spec,
    spec_path: &Path,
    out_dir: &Path,
    request: &StudyRequest,
    overrides: ChainOverrides,
) -> Result<(Spec, Option<Vec<f64>>, StudySelection)> {
    let mut options = SweepOptions::new(out_dir.join(SWEEP_DIR));
    options.range = request.sweep_range;
    options.resume = true;
    options.progress = request.progress;
    if request.progress {
        eprintln!(
            "== {} proposed: omega_high sweep of {} into {} (resumable) ==",
            spec.name,
            spec_path.display(),
            options.out_dir.display()
        );
    }
    let analyzed_starts = Arc::new(AnalyzedStarts::new(options.jobs.max(1)));
    let summary = sweep::run_sweep_with(spec, spec_path, &options, |point| {
        let chain_options = ChainOptions {
            start_mm: point.start_mm.clone(),
            coarse_start: false,
            progress: false,
            analyzed_starts: Some(analyzed_starts.clone()),
        };
        Ok(design_chain(
            point.spec,
            point.spec_path,
            point.out_dir,
            &chain_options,
            overrides,
        )?
        .result)
    })
    .with_context(|| {
        format!(
            "the omega_high sweep of {} (a sweep directory from another spec, mesh or range: \
             remove {} or choose another --out)",
            spec.name,
            out_dir.join(SWEEP_DIR).display()
        )
    })?;
    let picked = &summary.selection;
    let mut selection = StudySelection {
        omega_high_hz: f64::NAN,
        picked_from_sweep: false,
        rule: picked.rule.clone(),
        reason: picked.verdict.clone(),
        sweep_dir: PathBuf::from(SWEEP_DIR),
        sweep_points: summary.records.len(),
        feasible_points: picked.feasible_points,
        sweep_mass_kg: picked.pick.as_ref().map(|p| p.mass_kg),
        reproduces_sweep_point: None,
    };
    if let Some(pick) = &picked.pick {
        let chain = summary
            .plan
            .chain(&pick.chain)
            .with_context(|| format!("the pick's chain {} is not in the sweep", pick.chain))?;
        let mut point_spec = summary.plan.point_spec(spec, chain, pick.index)?;
        point_spec.name = spec.name.clone();
        selection.omega_high_hz = pick.omega_high_hz;
        selection.picked_from_sweep = true;
        return Ok((point_spec, Some(pick.start_theta_mm.clone()), selection));
    }
    let own = spec
        .optimization
        .as_ref()
        .map(|o| o.f_high_hz)
        .context("the proposed spec has no [optimization] table")?;
    selection.omega_high_hz = own;
    selection.reason = format!(
        "{}; the proposed design falls back to the spec's own omega_high = {own} Hz",
        picked.verdict
    );
    Ok((spec.clone(), None, selection))
}

fn study_design(role: &str, spec: &Spec, spec_path: &Path, run: &ChainRun) -> Result<StudyDesign> {
    let mut result = run.result.clone();
    result.design_point = Path::new(role).join(&result.design_point);
    result.fmu = Path::new(role).join(&result.fmu);
    let channels = &run.control.channels;
    let (flexible_coupling, limiting_mode) = stage_codesign::flexible_coupling(&run.model);
    use stage_fe::LayoutInstance;
    let magnet_mass_kg = stage_fe::Layout::of_spec(spec)?
        .instantiate(&result.theta_mm)?
        .blocks
        .iter()
        .map(|m| m.mass_kg())
        .sum();
    Ok(StudyDesign {
        result,
        spec: spec_path.to_path_buf(),
        magnet_mass_kg,
        target_bandwidth_hz: spec.control.target_bandwidth_hz,
        flexible_damping: run.control.flexible_damping.clone(),
        flexible_coupling,
        limiting_mode,
        sampled_max_sensitivity: channels
            .iter()
            .map(|(name, ch)| (name.clone(), ch.sampled.max_sensitivity))
            .collect(),
        sampled_mimo_stable: run.control.sampled_mimo_stable,
        flexible_classes: stage_codesign::model_classes(run.surface(), &run.model)
            .into_iter()
            .zip(&run.model.modes)
            .filter(|(_, m)| m.omega_rad_s > 0.0)
            .map(|(c, _)| c)
            .collect(),
        optimization_method: run.optimization.method,
        optimization_seconds: run.optimization.seconds,
    })
}

pub use stage_codesign::LimitingMode;

/// The paper's claims (docs/design-notes.md section 9), checked on our designs.
fn claims(weight_reduction: f64, designs: &BTreeMap<String, StudyDesign>) -> Vec<Claim> {
    let (baseline, proposed) = (&designs["baseline"], &designs["proposed"]);
    vec![
        Claim {
            claim: format!(
                "the proposed design weighs >= {:.0}% less than the baseline",
                100.0 * CLAIMED_WEIGHT_REDUCTION
            ),
            holds: weight_reduction >= CLAIMED_WEIGHT_REDUCTION,
            detail: format!(
                "{:.4} kg vs {:.4} kg: {:.1}% less",
                proposed.result.mass_kg,
                baseline.result.mass_kg,
                100.0 * weight_reduction
            ),
        },
        proposed_reaches_target(proposed),
        baseline_limited(baseline),
        Claim {
            claim: "every FMU validates (stepping vs the continuous-time prediction, stability)"
                .into(),
            holds: designs.values().all(|d| d.result.fmu_validated),
            detail: designs
                .iter()
                .map(|(role, d)| {
                    let verdict = if d.result.fmu_validated {
                        "passed"
                    } else {
                        "FAILED"
                    };
                    format!("{role}: {verdict}")
                })
                .collect::<Vec<_>>()
                .join(", "),
        },
    ]
}

fn reaches(design: &StudyDesign, bandwidth_hz: f64) -> bool {
    bandwidth_hz >= design.target_bandwidth_hz * (1.0 - TARGET_REL_TOL)
}

fn proposed_reaches_target(d: &StudyDesign) -> Claim {
    let short: Vec<String> = d
        .result
        .channels
        .iter()
        .filter(|(_, c)| !reaches(d, c.bandwidth_hz) || c.max_sensitivity > MAX_SENSITIVITY)
        .map(|(name, c)| {
            format!(
                "{name} {:.1} Hz, ||S|| {:.2}",
                c.bandwidth_hz, c.max_sensitivity
            )
        })
        .collect();
    let worst_s = d
        .result
        .channels
        .values()
        .map(|c| c.max_sensitivity)
        .fold(0.0, f64::max);
    Claim {
        claim: format!(
            "the proposed design reaches the {} Hz target on every channel with ||S||_inf <= {MAX_SENSITIVITY} and a stable MIMO loop",
            d.target_bandwidth_hz
        ),
        holds: short.is_empty() && d.result.mimo_stable && d.result.sampled_mimo_criterion_met,
        detail: if short.is_empty() {
            format!(
                "{} channels at target, max ||S|| {worst_s:.3}, MIMO {} (peak sigma_max(S) {:.3}), coupled sampled loop {}",
                d.result.channels.len(),
                if d.result.mimo_stable { "stable" } else { "UNSTABLE" },
                d.result.mimo_max_sensitivity,
                if d.result.sampled_mimo_criterion_met { "meets the MIMO criterion" } else { "MISSES the MIMO criterion" }
            )
        } else {
            format!("below target or too sensitive: {}", short.join("; "))
        },
    }
}

/// The baseline's bandwidth is limited by an uncontrolled flexible mode in a channel it couples
/// into (the paper: its first flexible mode). A channel below target is limited by flexible modes
/// (a rigid plant reaches any bandwidth with this controller); the detail names the mode.
fn baseline_limited(d: &StudyDesign) -> Claim {
    let limited: Vec<String> = d
        .result
        .channels
        .iter()
        .filter(|(_, c)| !reaches(d, c.bandwidth_hz))
        .map(|(name, c)| match d.limiting_mode.get(name) {
            Some(m) => format!(
                "{name} {:.1} Hz, limited by {} at {:.0} Hz (coupling {:.2e})",
                c.bandwidth_hz, m.label, m.hz, m.coupling
            ),
            None => format!("{name} {:.1} Hz", c.bandwidth_hz),
        })
        .collect();
    let first = d
        .flexible_coupling
        .iter()
        .filter_map(|(name, modes)| Some(format!("{name} {:.2e}", modes.first()?.coupling)))
        .collect::<Vec<_>>()
        .join(", ");
    let f1 = d.result.flexible_hz.first().copied().unwrap_or(f64::NAN);
    let f1_class = match d.flexible_classes.first() {
        Some(Some(c)) => format!(", symmetry class {c}"),
        _ => String::new(),
    };
    // The paper places by the gramians alone: say what that layout reached when the control
    // re-ranking replaced it.
    let gramian = match &d.result.placement_rerank {
        Some(rr) if !rr.kept_gramian => format!(
            "; with the gramian placement alone (the paper's method) the slowest channel is {} at \
             {:.1} Hz",
            rr.gramian.slowest_channel, rr.gramian.lowest_bandwidth_hz
        ),
        _ => String::new(),
    };
    Claim {
        claim: format!(
            "the baseline's bandwidth is limited below the {} Hz target by an uncontrolled flexible mode in the channel it couples into",
            d.target_bandwidth_hz
        ),
        holds: !limited.is_empty(),
        detail: format!(
            "{}; the first flexible mode ({f1:.0} Hz{f1_class}) couples as: {first}{gramian}",
            if limited.is_empty() {
                "every channel reaches the target".to_string()
            } else {
                limited.join("; ")
            }
        ),
    }
}

/// What `optimizer study` prints: study.json with `json`, else a short table and the claims.
pub fn summary(report: &StudyReport, json: bool) -> Result<String> {
    if json {
        return Ok(serde_json::to_string(report)? + "\n");
    }
    let mut out = format!(
        "study {}: weight reduction {:.1}% ({} FE evaluations, {:.1} s)\n",
        report.case,
        100.0 * report.weight_reduction,
        report.fe_evaluations,
        report.seconds
    );
    for (role, d) in &report.designs {
        let channels = d
            .result
            .channels
            .iter()
            .map(|(name, c)| format!("{name} {:.1} Hz/{:.2}", c.bandwidth_hz, c.max_sensitivity))
            .collect::<Vec<_>>()
            .join(", ");
        out +=
            &format!(
            "  {role:<9} {:.4} kg, f1 {:.1} Hz, f2 {:.1} Hz; bandwidth/||S||: {channels}; FMU {}\n",
            d.result.mass_kg,
            d.result.flexible_hz.first().copied().unwrap_or(f64::NAN),
            d.result.flexible_hz.get(1).copied().unwrap_or(f64::NAN),
            if d.result.fmu_validated { "validated" } else { "FAILED validation" }
        );
    }
    for c in &report.claims {
        out += &format!(
            "  [{}] {}: {}\n",
            if c.holds { "holds" } else { "FAILS" },
            c.claim,
            c.detail
        );
    }
    Ok(out)
}
