//! Placement that serves the control target (beyond the paper): after the gramian search, its best
//! symmetric candidates are re-ranked by the robust bandwidth the control design actually reaches
//! on the reduced model.
//!
//! The gramian objective (eqs. 3-5) weights the uncontrolled modes by 1 / omega and sums them, so
//! it can leave a sensor just off a nodal line of the mode that limits a channel (case 2: the
//! proposed design's z channel and the bowl mode at omega_high). The re-ranking takes the best
//! `candidates` symmetric 4-point sets in gramian order (the first is the gramian choice), designs
//! the channel controllers on each one's reduced model exactly as the control step does (capped
//! bandwidth search per channel, common MIMO back-off), and keeps
//!
//! - the gramian choice when it already reaches the target on every channel with a stable MIMO
//!   loop (then it is the only layout evaluated), else
//! - the first candidate in gramian order that does (the evaluation stops there), else
//! - the candidate with the highest lowest-channel bandwidth (ties: the earlier in gramian order),
//!   and it names the mode that limits that channel.
//!
//! The gramian choice is candidate 0 and a later one wins only by reaching strictly more, so the
//! result never has a lower achieved bandwidth than the gramian choice.

use super::{symmetric_ranking, Placement, PlacementSettings, Search, Selection, Side};
use crate::control::{
    analyze_channel, best_measured_bandwidth, capped_bandwidth, max_bandwidth_reference,
    mimo_backoff, mimo_loop_stable, tune_channel, tuned_bandwidth_rad_s, ControlSettings,
};
use crate::coupling::flexible_coupling;
use crate::reduced::{ReducedModel, ReducedSettings};
use anyhow::{ensure, Result};
use design_point::Controller;
use design_point::Point;
use serde::{Deserialize, Serialize};
use stage_fe::SurfaceModes;
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// The default number of gramian candidates re-ranked. 50 (issue 15's example) is too few on the
/// 4 mm case-2 mesh: the lines graded towards the magnet edges put many nodes near the corner, so
/// the best 50 sets lie within a few mm of the gramian choice; at the 600 Hz optimum the first set
/// that reaches 120 Hz in z is candidate 63 (the best 50 stop at 115 Hz). The evaluation stops at
/// the first set that meets the target, so the larger pool costs only where nothing does.
pub const DEFAULT_CANDIDATES: usize = 200;

/// A channel reaches the target within this relative distance (as the study judges it).
pub const TARGET_REL_TOL: f64 = 1e-3;

/// How the re-ranking runs.
#[derive(Debug, Clone, PartialEq)]
pub struct RerankSettings {
    /// How many of the best symmetric candidates (gramian order) are considered; 0 disables.
    pub candidates: usize,
    /// The case's target bandwidth, the cap of every channel.
    pub target_bandwidth_hz: f64,
    pub reduced: ReducedSettings,
    pub control: ControlSettings,
}

impl RerankSettings {
    /// The re-ranking of the control step of a spec: the reduced model of its placement, the
    /// default control design at its sample time, [`DEFAULT_CANDIDATES`] candidates.
    pub fn new(
        placement: &PlacementSettings,
        target_bandwidth_hz: f64,
        sample_time_s: f64,
    ) -> Self {
        Self {
            candidates: DEFAULT_CANDIDATES,
            target_bandwidth_hz,
            reduced: ReducedSettings::for_placement(placement),
            control: ControlSettings::default().with_sample_time_s(sample_time_s),
        }
    }

    pub fn with_candidates(mut self, n: usize) -> Self {
        self.candidates = n;
        self
    }
}

/// One layout and the bandwidths its control design reaches.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LayoutScore {
    /// Position in the gramian order (0: the gramian choice).
    pub gramian_rank: usize,
    pub actuators: Vec<Point>,
    pub sensors: Vec<Point>,
    /// J of the searched side(s): J_o, or J_a + J_o when both are searched (collocated).
    pub objective: f64,
    /// Per channel, the robust bandwidth reached (capped at the target, after the MIMO back-off).
    pub bandwidth_hz: BTreeMap<String, f64>,
    pub lowest_bandwidth_hz: f64,
    /// The channel with the lowest bandwidth.
    pub slowest_channel: String,
    pub mimo_stable: bool,
    /// Every channel at the target (within [`TARGET_REL_TOL`]) and a stable MIMO loop.
    pub meets_target: bool,
}

impl LayoutScore {
    /// The lowest channel bandwidth as a fraction of the target, 0 for an unstable MIMO loop.
    fn ratio(&self, target_hz: f64) -> f64 {
        if self.mimo_stable {
            self.lowest_bandwidth_hz / target_hz
        } else {
            0.0
        }
    }
}

/// What the re-ranking did.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Rerank {
    pub target_bandwidth_hz: f64,
    /// Which side(s) the candidates vary: "sensors" or "actuators+sensors" (collocated).
    pub varied: String,
    /// Symmetric candidates considered (the best `candidates` of the gramian order, or fewer).
    pub considered: usize,
    /// Candidates whose control design was evaluated (the search stops at the first that meets
    /// the target).
    pub evaluated: usize,
    pub gramian: LayoutScore,
    pub chosen: LayoutScore,
    pub kept_gramian: bool,
    /// When no candidate reaches the target: the mode that limits the chosen layout's slowest
    /// channel ("flex2 at 540.1 Hz, coupling 1.2e-1").
    pub limiting_mode: Option<String>,
    /// One sentence saying what was chosen and why.
    pub verdict: String,
}

/// The placement with the chosen layout of a re-ranking (`placement` itself when it kept the
/// gramian choice).
pub fn apply(placement: &Placement, rerank: &Rerank, chosen: &ChosenSides) -> Placement {
    if rerank.kept_gramian {
        return placement.clone();
    }
    let side = |base: &Side, selection: &Option<Selection>| match selection {
        Some(sel) => Side {
            selection: sel.clone(),
            fixed: false,
            certificate: None,
        },
        None => base.clone(),
    };
    let actuators = side(&placement.actuators, &chosen.actuators);
    let sensors = side(&placement.sensors, &chosen.sensors);
    let collocated = super::same_points(&actuators.selection.points, &sensors.selection.points);
    Placement {
        gamma: placement.gamma,
        objective: actuators.selection.objective + sensors.selection.objective,
        actuators,
        sensors,
        collocated,
    }
}

/// The selections of the chosen layout for the side(s) the re-ranking varied.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ChosenSides {
    pub actuators: Option<Selection>,
    pub sensors: Option<Selection>,
}

/// Re-ranks the symmetric candidates of `placement` (made by [`super::place`] with `settings`) by
/// the bandwidth their control design reaches. `None` when there is nothing to re-rank: the
/// general search (no symmetric candidate list), `candidates == 0`, or no searched side.
///
/// A candidate after the gramian choice is dropped as soon as one of its channels shows that it
/// cannot change the answer (see [`Evaluation::Pruned`]); the result equals the evaluation of
/// every candidate in full ([`rerank_exhaustive`]).
pub fn rerank(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    placement: &Placement,
    rerank: &RerankSettings,
) -> Result<Option<(Rerank, Placement)>> {
    rerank_with(modes, settings, placement, rerank, Evaluation::Pruned)
}

/// [`rerank`] with every candidate's control design made in full (each channel's search, the
/// MIMO back-off and stability): the reference the pruned evaluation is tested and benchmarked
/// against.
#[doc(hidden)]
pub fn rerank_exhaustive(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    placement: &Placement,
    rerank: &RerankSettings,
) -> Result<Option<(Rerank, Placement)>> {
    rerank_with(modes, settings, placement, rerank, Evaluation::Exhaustive)
}

/// How the candidates after the gramian choice are evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Evaluation {
    /// Every channel's bandwidth search, the MIMO back-off and stability of every candidate.
    Exhaustive,
    /// The channels one at a time (the one that limited the last candidate first); a candidate
    /// is dropped once a channel's SISO bandwidth b misses the target and b / target <= the best
    /// ratio so far x (1 + 1e-9): the MIMO back-off only lowers bandwidths and an unstable loop
    /// scores 0, so such a candidate can neither meet the target nor beat the best, and the rule
    /// would not take it. (The channels after the pruning one are not searched, so an error
    /// their search would raise, e.g. a plant without gain at the tuned bandwidth, is not
    /// raised either.) Each channel's capped bandwidth comes from `capped_bandwidth`, equal to
    /// `max_bandwidth`'s without the scan above the cap.
    Pruned,
}

fn rerank_with(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    placement: &Placement,
    rerank: &RerankSettings,
    evaluation: Evaluation,
) -> Result<Option<(Rerank, Placement)>> {
    ensure!(
        rerank.target_bandwidth_hz.is_finite() && rerank.target_bandwidth_hz > 0.0,
        "the re-ranking needs a positive target bandwidth, got {}",
        rerank.target_bandwidth_hz
    );
    if rerank.candidates == 0 || settings.search != Search::Symmetric {
        return Ok(None);
    }
    // Searched actuators with collocated sensors (put there, or found there by equal searches,
    // paper Remark 2): the pairs vary together. Fixed actuators: the sensors vary.
    let joint = !placement.actuators.fixed && (settings.collocated || placement.collocated);
    let (varied, domain) = if joint {
        ("actuators+sensors", settings.actuator_domain.as_ref())
    } else if !settings.collocated {
        ("sensors", settings.sensor_domain.as_ref())
    } else {
        return Ok(None);
    };
    let mut ranking = symmetric_ranking(modes, settings, domain)?;
    ranking.truncate(rerank.candidates);
    let layout = |sel: &Selection| -> (Vec<Point>, Vec<Point>, ChosenSides) {
        if joint {
            let sides = ChosenSides {
                actuators: Some(sel.clone()),
                sensors: Some(sel.clone()),
            };
            (sel.points.clone(), sel.points.clone(), sides)
        } else {
            let sides = ChosenSides {
                actuators: None,
                sensors: Some(sel.clone()),
            };
            (
                placement.actuators.selection.points.clone(),
                sel.points.clone(),
                sides,
            )
        }
    };
    let objective = |sel: &Selection| {
        if joint {
            2.0 * sel.objective
        } else {
            sel.objective
        }
    };
    let target = rerank.target_bandwidth_hz;
    // The gramian choice itself (the placement's own points), candidate 0.
    let gramian_points = (
        placement.actuators.selection.points.clone(),
        placement.sensors.selection.points.clone(),
    );
    let gramian_objective = if joint {
        placement.objective
    } else {
        placement.sensors.selection.objective
    };
    let Scored::Full(gramian) = score(
        modes,
        0,
        gramian_points.0,
        gramian_points.1,
        gramian_objective,
        rerank,
        Pass {
            evaluation,
            bound: None,
        },
    )?
    else {
        anyhow::bail!("the gramian placement cannot be decoupled");
    };
    let (gramian, gramian_model) = *gramian;
    let mut first_channel = channel_index(&gramian_model, &gramian.slowest_channel);
    let mut best = (gramian.clone(), gramian_model, ChosenSides::default());
    let mut evaluated = 1;
    if !gramian.meets_target {
        for (rank, sel) in ranking.iter().enumerate() {
            let (a, s, sides) = layout(sel);
            if same_layout(&a, &s, &gramian) {
                continue;
            }
            evaluated += 1;
            let bound = match evaluation {
                Evaluation::Exhaustive => None,
                Evaluation::Pruned => Some(Bound {
                    best_ratio: best.0.ratio(target),
                    first_channel,
                }),
            };
            let pass = Pass { evaluation, bound };
            let outcome = score(modes, rank, a, s, objective(sel), rerank, pass)?;
            let (candidate, model) = match outcome {
                Scored::Undecoupled => continue,
                Scored::Pruned { channel } => {
                    first_channel = channel;
                    continue;
                }
                Scored::Full(full) => *full,
            };
            first_channel = channel_index(&model, &candidate.slowest_channel);
            let better = candidate.meets_target
                || candidate.ratio(target) > best.0.ratio(target) * (1.0 + 1e-9);
            if better {
                let done = candidate.meets_target;
                best = (candidate, model, sides);
                if done {
                    break;
                }
            }
        }
    }
    let (chosen, chosen_model, sides) = best;
    let kept_gramian = chosen.gramian_rank == 0 && sides == ChosenSides::default();
    let limiting_mode = (!chosen.meets_target)
        .then(|| {
            let (_, limiting) = flexible_coupling(&chosen_model);
            limiting
                .get(&chosen.slowest_channel)
                .map(|m| format!("{} at {:.1} Hz, coupling {:.2e}", m.label, m.hz, m.coupling))
        })
        .flatten();
    let verdict = if gramian.meets_target {
        format!(
            "the gramian layout reaches {target} Hz on every channel: kept (1 layout evaluated)"
        )
    } else if chosen.meets_target {
        format!(
            "the gramian layout stops at {:.1} Hz ({}); candidate {} of the gramian order reaches \
             {target} Hz on every channel ({evaluated} layouts evaluated)",
            gramian.lowest_bandwidth_hz, gramian.slowest_channel, chosen.gramian_rank
        )
    } else {
        format!(
            "no layout of the best {} symmetric candidates reaches {target} Hz on every channel; \
             the best, candidate {}, reaches {:.1} Hz in {} (gramian: {:.1} Hz), limited by {}",
            ranking.len(),
            chosen.gramian_rank,
            chosen.lowest_bandwidth_hz,
            chosen.slowest_channel,
            gramian.lowest_bandwidth_hz,
            limiting_mode.as_deref().unwrap_or("an unstable MIMO loop")
        )
    };
    let report = Rerank {
        target_bandwidth_hz: target,
        varied: varied.to_string(),
        considered: ranking.len(),
        evaluated,
        gramian,
        chosen,
        kept_gramian,
        limiting_mode,
        verdict,
    };
    let placed = apply(placement, &report, &sides);
    Ok(Some((report, placed)))
}

fn same_layout(actuators: &[Point], sensors: &[Point], score: &LayoutScore) -> bool {
    super::same_points(actuators, &score.actuators) && super::same_points(sensors, &score.sensors)
}

/// What scoring a candidate gave.
enum Scored {
    /// The layout cannot be decoupled.
    Undecoupled,
    /// Dropped by the bound: `channel` alone shows the candidate cannot change the answer.
    Pruned {
        channel: usize,
    },
    Full(Box<(LayoutScore, ReducedModel)>),
}

/// Per channel the bandwidth reached, and whether the MIMO loop is stable.
type Achieved = (BTreeMap<String, f64>, bool);

/// How one candidate is scored: the evaluation and, when pruned, its bound.
#[derive(Debug, Clone, Copy)]
struct Pass {
    evaluation: Evaluation,
    bound: Option<Bound>,
}

/// The pruning bound of [`Evaluation::Pruned`]: the best ratio so far and the channel to try
/// first.
#[derive(Debug, Clone, Copy)]
struct Bound {
    best_ratio: f64,
    first_channel: usize,
}

fn channel_index(model: &ReducedModel, name: &str) -> usize {
    model
        .channels
        .iter()
        .position(|c| c.name == name)
        .unwrap_or(0)
}

/// The control design of one layout, as the control step makes it (capped bandwidth search per
/// channel, then the common MIMO back-off); with a `bound`, dropped as soon as a channel shows it
/// cannot beat `bound.best_ratio`.
fn score(
    modes: &SurfaceModes,
    gramian_rank: usize,
    actuators: Vec<Point>,
    sensors: Vec<Point>,
    objective: f64,
    settings: &RerankSettings,
    pass: Pass,
) -> Result<Scored> {
    let Ok(model) =
        ReducedModel::from_surface_modes(modes, &actuators, &sensors, &settings.reduced)
    else {
        return Ok(Scored::Undecoupled);
    };
    let target = settings.target_bandwidth_hz;
    let achieved = achieved_bandwidths_bounded(&model, target, &settings.control, pass)?;
    let achieved = match achieved {
        Ok(achieved) => achieved,
        Err(channel) => return Ok(Scored::Pruned { channel }),
    };
    let (bandwidth_hz, mimo_stable) = achieved;
    let (slowest_channel, lowest_bandwidth_hz) = bandwidth_hz
        .iter()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(n, b)| (n.clone(), *b))
        .unwrap_or_default();
    let meets_target = mimo_stable
        && bandwidth_hz
            .values()
            .all(|&b| b >= settings.target_bandwidth_hz * (1.0 - TARGET_REL_TOL));
    Ok(Scored::Full(Box::new((
        LayoutScore {
            gramian_rank,
            actuators,
            sensors,
            objective,
            bandwidth_hz,
            lowest_bandwidth_hz,
            slowest_channel,
            mimo_stable,
            meets_target,
        },
        model,
    ))))
}

/// Per channel the bandwidth the control design reaches (the capped search of
/// `design_controllers`, then its MIMO back-off) and whether the MIMO loop is stable.
pub fn achieved_bandwidths(
    model: &ReducedModel,
    target_bandwidth_hz: f64,
    control: &ControlSettings,
) -> Result<(BTreeMap<String, f64>, bool)> {
    let achieved = achieved_bandwidths_bounded(
        model,
        target_bandwidth_hz,
        control,
        Pass {
            evaluation: Evaluation::Pruned,
            bound: None,
        },
    )?;
    Ok(achieved.expect("no bound, nothing pruned"))
}

/// [`achieved_bandwidths`] (each channel's capped bandwidth by `max_bandwidth_reference`, the
/// search as it was, when exhaustive, by the equal `capped_bandwidth` when pruned), or
/// `Err(channel)` when with `bound` that channel's SISO bandwidth b (as the unchanged controller
/// would report it) misses the target and b / target <= the best ratio x (1 + 1e-9). The back-off retunes every channel at a factor < 1 of its bandwidth and an
/// unstable loop scores 0, so the candidate's ratio cannot exceed b / target: it neither meets
/// the target nor beats the best.
fn achieved_bandwidths_bounded(
    model: &ReducedModel,
    target_bandwidth_hz: f64,
    control: &ControlSettings,
    pass: Pass,
) -> Result<std::result::Result<Achieved, usize>> {
    let Pass { evaluation, bound } = pass;
    let plant = model.decoupled_plant();
    let n = model.n_channels();
    let first = bound.map_or(0, |b| b.first_channel.min(n.saturating_sub(1)));
    let order = std::iter::once(first).chain((0..n).filter(|&k| k != first));
    let mut tuned: Vec<Option<Controller>> = vec![None; n];
    for k in order.take(n) {
        let channel = plant.channel(k);
        let target_rad_s = 2.0 * PI * target_bandwidth_hz;
        let capped = match evaluation {
            Evaluation::Exhaustive => {
                max_bandwidth_reference(&channel, target_rad_s, control)?.capped_rad_s
            }
            Evaluation::Pruned => capped_bandwidth(&channel, target_rad_s, control)?,
        };
        // As `design_controllers` chooses.
        let w = match capped {
            Some(w) => w,
            None => best_measured_bandwidth(&channel, target_rad_s, control)?
                .map_or(2.0 * PI * control.bandwidth_min_hz, |(w, _)| w),
        };
        let controller = tune_channel(&channel, w, control)?;
        if let Some(bound) = bound {
            let b = tuned_bandwidth_rad_s(&controller) / (2.0 * PI);
            let misses = b < target_bandwidth_hz * (1.0 - TARGET_REL_TOL);
            if misses && b / target_bandwidth_hz <= bound.best_ratio * (1.0 + 1e-9) {
                return Ok(Err(k));
            }
        }
        tuned[k] = Some(controller);
    }
    let mut controllers: Vec<Controller> = tuned
        .into_iter()
        .map(|c| c.expect("every channel tuned"))
        .collect();
    // A candidate whose coupled sampled loop cannot be made to meet the criterion scores 0.
    let met = if control.stabilize_mimo {
        mimo_backoff(&plant, &mut controllers, &vec![true; n], control)?.met
    } else {
        true
    };
    let stable = met && mimo_loop_stable(&plant, &controllers)?;
    // The bandwidth as the control report measures it (the lowest 0 dB crossing from above).
    let mut bandwidths = BTreeMap::new();
    for (k, (ch, c)) in model.channels.iter().zip(&controllers).enumerate() {
        let measured = analyze_channel(&plant.channel(k), c, control)?
            .margins
            .crossover_hz
            .unwrap_or(tuned_bandwidth_rad_s(c) / (2.0 * PI));
        bandwidths.insert(ch.name.clone(), measured);
    }
    Ok(Ok((bandwidths, stable)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::design_controllers;
    use crate::fixtures::{corner_points, plate_modes};
    use crate::placement::place;

    /// Case-2-like: actuators fixed at the corners, sensors by the symmetric search.
    fn fixed_actuator_settings(controlled_flexible: usize, gamma: f64) -> PlacementSettings {
        PlacementSettings {
            gamma,
            controlled_flexible,
            fixed_actuators: Some(corner_points(0.12, 0.12)),
            search: Search::Symmetric,
            ..PlacementSettings::default()
        }
    }

    fn lowest(model: &ReducedModel, target: f64) -> f64 {
        let design = design_controllers(
            model,
            &vec![target; model.n_channels()],
            &ControlSettings::default(),
        )
        .unwrap();
        design
            .report
            .channels
            .values()
            .map(|c| c.bandwidth_hz)
            .fold(f64::INFINITY, f64::min)
    }

    /// The re-ranking never returns a layout with a lower achieved bandwidth than the gramian
    /// one; it keeps the gramian layout (one evaluation) when that meets the target; the
    /// bandwidths it reports are those `design_controllers` reaches on the returned placement.
    #[test]
    fn rerank_never_lowers_the_achieved_bandwidth() {
        let modes = plate_modes(25, 0.3, 1.0, 0.0);
        let mut improved = 0;
        for n in [0, 1] {
            for gamma in [0.0, 50.0] {
                let settings = fixed_actuator_settings(n, gamma);
                let placement = place(&modes, &settings).unwrap();
                for target in [50.0, 100.0, 150.0] {
                    let rs = RerankSettings::new(&settings, target, 5e-5);
                    let (r, placed) = rerank(&modes, &settings, &placement, &rs).unwrap().unwrap();
                    let case = format!("n={n} gamma={gamma} target={target}: {}", r.verdict);
                    assert!(
                        r.chosen.lowest_bandwidth_hz >= r.gramian.lowest_bandwidth_hz,
                        "{case}"
                    );
                    assert_eq!(
                        r.kept_gramian,
                        r.gramian.meets_target || r.chosen.gramian_rank == 0,
                        "{case}"
                    );
                    if r.gramian.meets_target {
                        assert_eq!((r.evaluated, r.kept_gramian), (1, true), "{case}");
                        assert_eq!(placed, placement);
                    }
                    assert_eq!(placed.sensors.selection.points, r.chosen.sensors, "{case}");
                    assert_eq!(placed.actuators.selection.points, corner_points(0.12, 0.12));
                    // Independent check: the full control design on the returned layout.
                    let model = ReducedModel::from_surface_modes(
                        &modes,
                        &placed.actuators.selection.points,
                        &placed.sensors.selection.points,
                        &rs.reduced,
                    )
                    .unwrap();
                    let full = lowest(&model, target);
                    assert!(
                        (full - r.chosen.lowest_bandwidth_hz).abs() <= 1e-9 * full,
                        "{case}: {full} vs {}",
                        r.chosen.lowest_bandwidth_hz
                    );
                    if r.chosen.meets_target {
                        assert!(r.limiting_mode.is_none());
                    } else {
                        assert!(r.limiting_mode.is_some(), "{case}");
                        assert!(r.verdict.contains("limited by"), "{case}");
                    }
                    improved += usize::from(
                        r.chosen.lowest_bandwidth_hz > 1.01 * r.gramian.lowest_bandwidth_hz,
                    );
                }
            }
        }
        // The re-ranking is not vacuous on this plate: it improves several configurations.
        assert!(improved >= 4, "{improved}");
    }

    /// Where the gramian layout stops short (case-2-like: one controlled flexible mode, gamma =
    /// 50, target 100 Hz; the gramian sensors reach about 58 Hz in z) a later candidate reaches
    /// the target on every channel, and no earlier candidate in gramian order does (brute force).
    #[test]
    fn rerank_finds_the_first_candidate_that_reaches_the_target() {
        let modes = plate_modes(25, 0.3, 1.0, 0.0);
        let settings = fixed_actuator_settings(1, 50.0);
        let placement = place(&modes, &settings).unwrap();
        let rs = RerankSettings::new(&settings, 100.0, 5e-5);
        let (r, placed) = rerank(&modes, &settings, &placement, &rs).unwrap().unwrap();
        assert!(
            !r.gramian.meets_target && r.chosen.meets_target,
            "{}",
            r.verdict
        );
        assert!(!r.kept_gramian && r.chosen.gramian_rank > 0);
        assert!(r.gramian.lowest_bandwidth_hz < 0.9 * 100.0);
        let ranking = symmetric_ranking(&modes, &settings, None).unwrap();
        for (rank, sel) in ranking.iter().enumerate().take(r.chosen.gramian_rank) {
            let model = ReducedModel::from_surface_modes(
                &modes,
                &placement.actuators.selection.points,
                &sel.points,
                &rs.reduced,
            )
            .unwrap();
            let (bw, stable) = achieved_bandwidths(&model, 100.0, &rs.control).unwrap();
            let meets = stable && bw.values().all(|&b| b >= 100.0 * (1.0 - TARGET_REL_TOL));
            assert!(!meets, "candidate {rank} already meets the target");
        }
        assert_eq!(
            placed.sensors.selection.points,
            ranking[r.chosen.gramian_rank].points
        );
        assert!(placed.sensors.certificate.is_none() && !placed.sensors.fixed);
        // Nothing to re-rank for the general search or with 0 candidates.
        let general = PlacementSettings {
            search: Search::General,
            ..settings.clone()
        };
        assert!(rerank(&modes, &general, &placement, &rs).unwrap().is_none());
        let off = rs.clone().with_candidates(0);
        assert!(rerank(&modes, &settings, &placement, &off)
            .unwrap()
            .is_none());
    }

    /// Collocated pairs (case 1: both sides searched on the whole plate) vary together.
    #[test]
    fn collocated_pairs_vary_together() {
        let modes = plate_modes(25, 0.3, 1.0, 0.0);
        let settings = PlacementSettings::default();
        let placement = place(&modes, &settings).unwrap();
        assert!(placement.collocated);
        let rs = RerankSettings::new(&settings, 150.0, 5e-5);
        let (r, placed) = rerank(&modes, &settings, &placement, &rs).unwrap().unwrap();
        assert_eq!(r.varied, "actuators+sensors");
        assert!(placed.collocated);
        assert!(r.chosen.lowest_bandwidth_hz >= r.gramian.lowest_bandwidth_hz);
    }

    /// The pruned evaluation (the default) gives exactly what the evaluation of every candidate
    /// in full gives: the same chosen layout and rank, bandwidths, verdict, evaluation count and
    /// placement, over fixed and collocated layouts, gammas and targets (from the gramian layout
    /// kept, through a later candidate meeting the target, to no candidate meeting it, where every
    /// candidate is evaluated and most are pruned), on the plate of `asymmetry`. (One test per
    /// plate, so the two run in parallel.)
    fn assert_pruned_rerank_equals_the_exhaustive_evaluation(asymmetry: f64) {
        let mut no_winner = 0;
        let mut later_winner = 0;
        let modes = plate_modes(25, 0.3, 1.0, asymmetry);
        let configurations = [
            PlacementSettings::default(),
            fixed_actuator_settings(0, 0.0),
            fixed_actuator_settings(1, 50.0),
        ];
        for settings in &configurations {
            let placement = place(&modes, settings).unwrap();
            for target in [100.0, 150.0, 400.0] {
                let rs = RerankSettings::new(settings, target, 5e-5).with_candidates(40);
                let fast = rerank(&modes, settings, &placement, &rs).unwrap();
                let full = rerank_exhaustive(&modes, settings, &placement, &rs).unwrap();
                let case = format!("asymmetry {asymmetry}, {settings:?}, target {target}");
                assert_eq!(fast, full, "{case}");
                let (r, _) = fast.unwrap();
                no_winner += usize::from(!r.chosen.meets_target && r.evaluated > 10);
                later_winner += usize::from(r.chosen.meets_target && r.chosen.gramian_rank > 0);
            }
        }
        assert!(
            no_winner >= 4 && later_winner >= 1,
            "{no_winner} {later_winner}"
        );
    }

    #[test]
    fn pruned_rerank_equals_the_exhaustive_evaluation_on_a_symmetric_plate() {
        assert_pruned_rerank_equals_the_exhaustive_evaluation(0.0);
    }

    #[test]
    fn pruned_rerank_equals_the_exhaustive_evaluation_on_a_skewed_plate() {
        assert_pruned_rerank_equals_the_exhaustive_evaluation(0.02);
    }

    /// `capped_bandwidth` is `max_bandwidth`'s capped answer, to the bit, on the channels of
    /// many layouts and targets (channels that reach the cap, stop below it, or reach nothing),
    /// and `max_bandwidth` (with the robustness test's shortcuts) equals the search as it was.
    #[test]
    fn capped_bandwidth_equals_the_full_search() {
        use crate::control::{capped_bandwidth, max_bandwidth, max_bandwidth_reference};
        let modes = plate_modes(25, 0.3, 1.0, 0.02);
        let settings = fixed_actuator_settings(1, 50.0);
        let ranking = symmetric_ranking(&modes, &settings, None).unwrap();
        let rs = RerankSettings::new(&settings, 100.0, 5e-5);
        let (mut below, mut at_cap) = (0, 0);
        for sel in ranking.iter().step_by(7).take(12) {
            let Ok(model) = ReducedModel::from_surface_modes(
                &modes,
                &corner_points(0.12, 0.12),
                &sel.points,
                &rs.reduced,
            ) else {
                continue;
            };
            let plant = model.decoupled_plant();
            for k in 0..model.n_channels() {
                let channel = plant.channel(k);
                for target_hz in [1.0, 20.0, 60.0, 100.0, 150.0, 400.0, 1000.0, 2000.0] {
                    let target = 2.0 * PI * target_hz;
                    let full = max_bandwidth_reference(&channel, target, &rs.control).unwrap();
                    let fast = capped_bandwidth(&channel, target, &rs.control).unwrap();
                    let search = max_bandwidth(&channel, target, &rs.control).unwrap();
                    assert_eq!(search, full, "channel {k}, target {target_hz} Hz");
                    assert_eq!(
                        fast.map(f64::to_bits),
                        full.capped_rad_s.map(f64::to_bits),
                        "channel {k}, target {target_hz} Hz"
                    );
                    match fast {
                        Some(w) if w == target => at_cap += 1,
                        Some(_) => below += 1,
                        None => {}
                    }
                }
            }
        }
        assert!(below > 10 && at_cap > 10, "{below} {at_cap}");
    }
}
