//! The sweep's design selection: the tool picks the design for the user (the paper picks
//! omega_high = 540 Hz by hand). Rule: the lightest design on the sweep whose channels all reach
//! the target bandwidth (within [`TARGET_REL_TOL`]) with ||S||_inf <= 2 and a stable MIMO loop.
//! When no point qualifies the selection says so and why each point fails.

use super::store::SweepRecord;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::PathBuf;

/// The selection's file in a sweep directory.
pub const SELECTION_FILE: &str = "selection.json";
/// The paper's robustness criterion, ||S||_inf <= 2 (eq. 7).
pub const MAX_SENSITIVITY: f64 = 2.0;
/// A channel reaches its target within this relative distance (the study's tolerance).
pub const TARGET_REL_TOL: f64 = stage_codesign::placement::rerank::TARGET_REL_TOL;

/// The rule, as the selection states it.
pub const RULE: &str = "the lightest design on the sweep whose channels all reach the target \
    bandwidth with ||S||_inf <= 2 and a stable MIMO loop";

/// One point of the sweep against the rule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointVerdict {
    pub chain: String,
    pub index: usize,
    pub omega_high_hz: f64,
    pub mass_kg: Option<f64>,
    pub lowest_bandwidth_hz: Option<f64>,
    pub feasible: bool,
    /// Why the point does not qualify ("" when it does).
    pub why: String,
}

/// The selected design.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Pick {
    pub chain: String,
    pub index: usize,
    pub omega_high_hz: f64,
    pub mass_kg: f64,
    pub lowest_bandwidth_hz: f64,
    pub max_sensitivity: f64,
    pub target_bandwidth_hz: f64,
    /// Where the point's geometry optimization started (the sweep's warm start), so the chain
    /// can be re-run to the same design.
    pub start_theta_mm: Vec<f64>,
    pub theta_mm: Vec<f64>,
    /// The point's design point, relative to the sweep directory.
    pub design_point: PathBuf,
}

/// selection.json: the rule, the pick (overall and per chain), every point's verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSelection {
    pub rule: String,
    pub pick: Option<Pick>,
    /// Each chain's own pick (chains differ in gamma and target).
    pub chains: BTreeMap<String, Option<Pick>>,
    pub feasible_points: usize,
    pub points: Vec<PointVerdict>,
    /// One sentence: what was picked and why, or that nothing qualifies.
    pub verdict: String,
}

/// Judges one record against the rule: (feasible, why not).
pub fn judge(record: &SweepRecord) -> (bool, String) {
    let Some(d) = &record.design else {
        let error = record.error.as_deref().unwrap_or("no design");
        return (false, format!("the point failed: {error}"));
    };
    let target = record.target_bandwidth_hz;
    let mut short: Vec<String> = d
        .channels
        .iter()
        .filter(|(_, c)| {
            !(c.bandwidth_hz >= target * (1.0 - TARGET_REL_TOL)
                && c.max_sensitivity <= MAX_SENSITIVITY * (1.0 + 1e-9))
        })
        .map(|(name, c)| {
            format!(
                "{name} {:.1} Hz, ||S|| {:.2}",
                c.bandwidth_hz, c.max_sensitivity
            )
        })
        .collect();
    if d.channels.is_empty() {
        short.push("no channels".into());
    }
    if !d.mimo_stable {
        short.push("MIMO loop unstable".into());
    }
    if !d.sampled_mimo_criterion_met {
        short.push("the coupled sampled loop misses the MIMO criterion".into());
    }
    if short.is_empty() {
        (true, String::new())
    } else {
        (
            false,
            format!("below {target} Hz or too sensitive: {}", short.join("; ")),
        )
    }
}

fn lowest(record: &SweepRecord) -> Option<f64> {
    let d = record.design.as_ref()?;
    Some(
        d.channels
            .values()
            .map(|c| c.bandwidth_hz)
            .fold(f64::INFINITY, f64::min),
    )
}

fn pick_of(record: &SweepRecord) -> Option<Pick> {
    let d = record.design.as_ref()?;
    Some(Pick {
        chain: record.chain.clone(),
        index: record.index,
        omega_high_hz: record.omega_high_hz,
        mass_kg: d.mass_kg,
        lowest_bandwidth_hz: lowest(record)?,
        max_sensitivity: d
            .channels
            .values()
            .map(|c| c.max_sensitivity)
            .fold(0.0, f64::max),
        target_bandwidth_hz: record.target_bandwidth_hz,
        start_theta_mm: record.start_theta_mm.clone(),
        theta_mm: d.theta_mm.clone(),
        design_point: d.design_point.clone(),
    })
}

/// The lightest feasible record (ties: the higher omega_high, then the earlier record).
fn lightest<'a>(records: impl Iterator<Item = &'a SweepRecord>) -> Option<&'a SweepRecord> {
    records
        .filter(|r| judge(r).0)
        .fold(None, |best: Option<&SweepRecord>, r| {
            let mass = |x: &SweepRecord| x.design.as_ref().map_or(f64::INFINITY, |d| d.mass_kg);
            match best {
                Some(b)
                    if mass(b) < mass(r)
                        || (mass(b) == mass(r) && b.omega_high_hz >= r.omega_high_hz) =>
                {
                    Some(b)
                }
                _ => Some(r),
            }
        })
}

/// Applies the rule to a sweep's records (any order).
pub fn select(records: &[SweepRecord]) -> SweepSelection {
    let points: Vec<PointVerdict> = records
        .iter()
        .map(|r| {
            let (feasible, why) = judge(r);
            PointVerdict {
                chain: r.chain.clone(),
                index: r.index,
                omega_high_hz: r.omega_high_hz,
                mass_kg: r.design.as_ref().map(|d| d.mass_kg),
                lowest_bandwidth_hz: lowest(r),
                feasible,
                why,
            }
        })
        .collect();
    let mut chains = BTreeMap::new();
    for r in records {
        chains.entry(r.chain.clone()).or_insert_with(|| {
            lightest(records.iter().filter(|x| x.chain == r.chain)).and_then(pick_of)
        });
    }
    let pick = lightest(records.iter()).and_then(pick_of);
    let feasible_points = points.iter().filter(|p| p.feasible).count();
    let verdict = match &pick {
        Some(p) => {
            // A pick at the chain's lowest omega_high may have lighter qualifying designs below.
            let lowest_omega = records
                .iter()
                .filter(|r| r.chain == p.chain)
                .map(|r| r.omega_high_hz)
                .fold(f64::INFINITY, f64::min);
            let edge = if p.omega_high_hz <= lowest_omega {
                " (the sweep's lowest omega_high: a lighter qualifying design may lie below its range)"
            } else {
                ""
            };
            format!(
                "picked omega_high = {} Hz (chain {}): {:.4} kg, the lightest of the \
                 {feasible_points} of {} sweep point(s) whose channels all reach {} Hz with \
                 ||S||_inf <= 2 (max {:.2}) and a stable MIMO loop{edge}",
                p.omega_high_hz,
                p.chain,
                p.mass_kg,
                records.len(),
                p.target_bandwidth_hz,
                p.max_sensitivity
            )
        }
        None => {
            let best = records
                .iter()
                .filter_map(|r| Some((r, lowest(r)? / r.target_bandwidth_hz)))
                .max_by(|a, b| a.1.total_cmp(&b.1));
            let closest = match best {
                Some((r, _)) => format!(
                    "; the closest is omega_high = {} Hz ({})",
                    r.omega_high_hz,
                    judge(r).1
                ),
                None => String::new(),
            };
            format!(
                "NO design on the sweep qualifies: none of the {} point(s) has every channel at \
                 its target with ||S||_inf <= 2 and a stable MIMO loop{closest}",
                records.len()
            )
        }
    };
    SweepSelection {
        rule: RULE.to_string(),
        pick,
        chains,
        feasible_points,
        points,
        verdict,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::{ChannelResult, DesignResult};

    /// A synthetic sweep point: mass, per-channel bandwidths, ||S|| and MIMO stability.
    fn record(
        index: usize,
        omega: f64,
        mass: f64,
        bw: [f64; 4],
        s: f64,
        mimo: bool,
    ) -> SweepRecord {
        let channels = ["z", "theta_x", "theta_y", "q1"]
            .iter()
            .zip(bw)
            .map(|(name, b)| {
                (
                    name.to_string(),
                    ChannelResult {
                        bandwidth_hz: b,
                        max_sensitivity: s,
                    },
                )
            })
            .collect();
        SweepRecord {
            chain: "g50-bw120".into(),
            index,
            omega_high_hz: omega,
            gamma: 50.0,
            target_bandwidth_hz: 120.0,
            start_theta_mm: vec![1.0; 5],
            warm_started: index > 0,
            error: None,
            design: Some(DesignResult {
                theta_mm: vec![1.0, 1.0, 65.0, 1.0, 20.0 - index as f64],
                variables: Vec::new(),
                mass_kg: mass,
                flexible_hz: vec![50.0, omega],
                placement_objective: 0.0,
                channels,
                mimo_stable: mimo,
                mimo_max_sensitivity: s,
                sampled_mimo_criterion_met: mimo,
                design_point: format!("g50-bw120/{omega}hz/design-point.json").into(),
                fmu: "x.fmu".into(),
                fmu_validated: true,
                fe_evaluations: 3,
                seconds: 1.0,
                optimization_status: "converged".into(),
                placement_rerank: None,
            }),
        }
    }

    /// The mass falls with omega_high; the bandwidth does too. The rule must skip the lighter
    /// points that miss the target, have ||S|| > 2 or an unstable MIMO loop, and pick the
    /// lightest of the rest, even when feasible points are not contiguous.
    #[test]
    fn picks_the_lightest_feasible_point() {
        let t = 120.0;
        let records = vec![
            record(0, 600.0, 1.06, [t; 4], 1.9, true),
            record(1, 570.0, 1.05, [t; 4], 1.95, true),
            record(2, 540.0, 1.04, [t, t, t, 119.95], 2.0, true), // within 1e-3 of the target
            record(3, 510.0, 1.03, [t; 4], 2.3, true),            // too sensitive
            record(4, 480.0, 1.02, [t; 4], 1.9, false),           // MIMO unstable
            record(5, 450.0, 1.01, [95.0, t, t, t], 2.0, true),   // z short
            SweepRecord {
                design: None,
                error: Some("f_2 >= 420 Hz unreachable".into()),
                ..record(6, 420.0, 1.0, [t; 4], 1.9, true)
            },
        ];
        let selection = select(&records);
        let pick = selection.pick.expect("three points qualify");
        assert_eq!((pick.omega_high_hz, pick.index), (540.0, 2));
        assert_eq!(selection.feasible_points, 3);
        assert_eq!(selection.chains["g50-bw120"], Some(pick.clone()));
        assert!(
            selection.verdict.contains("540 Hz"),
            "{}",
            selection.verdict
        );
        let why = |i: usize| selection.points[i].why.clone();
        assert!(why(3).contains("||S|| 2.30"), "{}", why(3));
        assert!(why(4).contains("MIMO"), "{}", why(4));
        assert!(why(5).contains("z 95.0 Hz"), "{}", why(5));
        assert!(why(6).contains("unreachable"), "{}", why(6));
        // Order does not matter.
        let mut reversed = records.clone();
        reversed.reverse();
        assert_eq!(select(&reversed).pick.unwrap().omega_high_hz, 540.0);
        // The feasible set grows: a lighter feasible point wins.
        let mut more = records.clone();
        more[5] = record(5, 450.0, 1.01, [t; 4], 2.0, true);
        assert_eq!(select(&more).pick.unwrap().omega_high_hz, 450.0);
        assert!(!selection.verdict.contains("lowest omega_high"));
        // A pick at the sweep's lower end says that lighter designs may lie below the range.
        let edge = select(&more[..6]);
        assert_eq!(edge.pick.unwrap().omega_high_hz, 450.0);
        assert!(
            edge.verdict.contains("lowest omega_high"),
            "{}",
            edge.verdict
        );
    }

    #[test]
    fn reports_none_when_no_point_qualifies() {
        let records = vec![
            record(0, 600.0, 1.06, [101.0, 120.0, 120.0, 120.0], 2.0, true),
            record(1, 500.0, 1.03, [82.0, 120.0, 120.0, 120.0], 2.0, true),
        ];
        let selection = select(&records);
        assert!(selection.pick.is_none());
        assert_eq!(selection.chains["g50-bw120"], None);
        assert_eq!(selection.feasible_points, 0);
        assert!(
            selection.verdict.starts_with("NO design"),
            "{}",
            selection.verdict
        );
        // It names the closest point (the highest lowest-channel bandwidth) and why it fails.
        assert!(selection.verdict.contains("600 Hz") && selection.verdict.contains("z 101.0 Hz"));
        assert!(select(&[]).pick.is_none());
    }
}
