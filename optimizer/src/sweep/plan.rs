//! What a sweep computes: the omega_high points (high to low), the chains of the grid
//! (gamma x target bandwidth), the segments each chain's points are cut into (`--segments K`),
//! which (chain, segment) work units this task runs, and each point's spec.

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use stage_spec::{Spec, SweepSpec};
use std::ops::Range;
use std::path::PathBuf;

/// Command-line overrides of the spec's `[sweep]` range.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RangeOverride {
    pub from_hz: Option<f64>,
    pub to_hz: Option<f64>,
    pub step_hz: Option<f64>,
}

/// One independent sweep chain: the placement weight and control target it runs with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Chain {
    /// A file-name-safe label, e.g. "g50-bw120".
    pub id: String,
    pub gamma: f64,
    pub target_bandwidth_hz: f64,
}

/// The whole grid of a sweep: every chain runs every point.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPlan {
    /// omega_high of every point, from high to low.
    pub omegas_hz: Vec<f64>,
    pub chains: Vec<Chain>,
}

/// Which chains of the plan one process runs (`--task-index I --tasks N`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Default for Shard {
    fn default() -> Self {
        Shard { index: 0, count: 1 }
    }
}

impl Shard {
    /// Checks `index < count`; the message names the flags.
    pub fn new(index: usize, count: usize) -> Result<Self> {
        if count == 0 {
            bail!("--tasks must be >= 1");
        }
        if index >= count {
            bail!("--task-index {index} must be below --tasks {count} (task indices start at 0)");
        }
        Ok(Shard { index, count })
    }

    /// The chains of this shard: chain i belongs to task i mod count (round robin, so a grid
    /// spreads evenly over the tasks whatever its size). A task without a chain is an error, since
    /// it means the job array is larger than the grid.
    pub fn select<'a>(&self, chains: &'a [Chain]) -> Result<Vec<&'a Chain>> {
        let selected: Vec<&Chain> = chains
            .iter()
            .enumerate()
            .filter(|(i, _)| i % self.count == self.index)
            .map(|(_, c)| c)
            .collect();
        if selected.is_empty() {
            bail!(
                "task {} of {} has no chain: the grid has only {} chain(s) (use --tasks <= {})",
                self.index,
                self.count,
                chains.len(),
                chains.len()
            );
        }
        Ok(selected)
    }
}

/// One work unit: a contiguous segment of one chain's points, warm-started along itself from a
/// cold start (the spec's theta_p) at its first point.
#[derive(Debug, Clone, PartialEq)]
pub struct Unit<'a> {
    pub chain: &'a Chain,
    /// The segment's position in the chain (0 = the highest omega_high).
    pub segment: usize,
    /// The point indices of the segment (into `SweepPlan::omegas_hz`).
    pub points: Range<usize>,
}

/// The points `0..points` cut into `count` contiguous segments, high omega_high first; the sizes
/// differ by at most one (the first segments take the remainder).
pub fn segment_ranges(points: usize, count: usize) -> Result<Vec<Range<usize>>> {
    if count == 0 {
        bail!("--segments must be >= 1");
    }
    if count > points {
        bail!("--segments {count} is more than the sweep's {points} omega_high point(s)");
    }
    let (base, extra) = (points / count, points % count);
    let mut start = 0;
    Ok((0..count)
        .map(|s| {
            let len = base + usize::from(s < extra);
            let range = start..start + len;
            start += len;
            range
        })
        .collect())
}

/// The segment holding point `index` (with `segment_ranges(points, count)`).
pub fn segment_of(points: usize, count: usize, index: usize) -> Option<usize> {
    segment_ranges(points, count)
        .ok()?
        .iter()
        .position(|r| r.contains(&index))
}

impl Shard {
    /// The work units of this shard: unit u = chain position x `segments` + segment belongs to
    /// task u mod count (with one segment: chain i in task i mod count, as [`Shard::select`]).
    pub fn select_units<'a>(
        &self,
        chains: &'a [Chain],
        points: usize,
        segments: usize,
    ) -> Result<Vec<Unit<'a>>> {
        let ranges = segment_ranges(points, segments)?;
        let units: Vec<Unit> = chains
            .iter()
            .flat_map(|chain| {
                ranges.iter().enumerate().map(move |(segment, r)| Unit {
                    chain,
                    segment,
                    points: r.clone(),
                })
            })
            .enumerate()
            .filter(|(u, _)| u % self.count == self.index)
            .map(|(_, unit)| unit)
            .collect();
        if units.is_empty() {
            let all = chains.len() * segments;
            bail!(
                "task {} of {} has no work: the grid has {} chain(s) x {segments} segment(s) = \
                 {all} unit(s) (use --tasks <= {all}, or more --segments)",
                self.index,
                self.count,
                chains.len(),
            );
        }
        Ok(units)
    }

    /// The task that computes point `index` of the chain at `chain_position`.
    pub fn task_of(
        count: usize,
        chain_position: usize,
        points: usize,
        segments: usize,
        index: usize,
    ) -> Option<usize> {
        let segment = segment_of(points, segments, index)?;
        Some((chain_position * segments + segment) % count.max(1))
    }
}

impl SweepPlan {
    /// The plan of `spec` (its `[sweep]` table, overridden by the command line).
    pub fn new(spec: &Spec, range: &RangeOverride) -> Result<Self> {
        let table = spec.sweep.clone();
        let pick = |over: Option<f64>, key: &str, from_table: Option<f64>| -> Result<f64> {
            over.or(from_table).with_context(|| {
                format!("the sweep needs --{key} or a [sweep] table in the spec with {key}_hz")
            })
        };
        let sweep = SweepSpec {
            from_hz: pick(range.from_hz, "from", table.as_ref().map(|t| t.from_hz))?,
            to_hz: pick(range.to_hz, "to", table.as_ref().map(|t| t.to_hz))?,
            step_hz: pick(range.step_hz, "step", table.as_ref().map(|t| t.step_hz))?,
            gammas: table.as_ref().map(|t| t.gammas.clone()).unwrap_or_default(),
            bandwidths_hz: table.map(|t| t.bandwidths_hz).unwrap_or_default(),
        };
        sweep
            .validate()
            .context("sweep range (spec [sweep] table and --from/--to/--step)")?;
        let Some(opt) = &spec.optimization else {
            bail!("the sweep needs an [optimization] table in the spec (the constraints of eq. 2)");
        };
        if let Some(f_low) = opt.f_low_hz {
            if opt.low_modes > 0 && sweep.to_hz <= f_low {
                bail!(
                    "sweep.to_hz = {} must stay above optimization.f_low_hz = {f_low}",
                    sweep.to_hz
                );
            }
        }
        let steps = ((sweep.from_hz - sweep.to_hz) / sweep.step_hz).round() as usize;
        let omegas_hz = (0..=steps)
            .map(|k| sweep.from_hz - k as f64 * sweep.step_hz)
            .collect();
        Ok(SweepPlan {
            omegas_hz,
            chains: chain_grid(spec, &sweep)?,
        })
    }

    /// The spec of one point: the chain's gamma and target bandwidth, f_high = omega_high.
    pub fn point_spec(&self, spec: &Spec, chain: &Chain, index: usize) -> Result<Spec> {
        let mut point = spec.clone();
        point.placement.gamma = chain.gamma;
        point.control.target_bandwidth_hz = chain.target_bandwidth_hz;
        let omega = self.omegas_hz[index];
        let opt = point
            .optimization
            .as_mut()
            .context("the sweep needs an [optimization] table in the spec")?;
        opt.f_high_hz = omega;
        point.name = format!("{}-{}-{}hz", spec.name, chain.id, number_label(omega));
        point.validate().with_context(|| {
            format!("the spec of chain {} at omega_high = {omega} Hz", chain.id)
        })?;
        Ok(point)
    }

    /// The chain with this id.
    pub fn chain(&self, id: &str) -> Option<&Chain> {
        self.chains.iter().find(|c| c.id == id)
    }

    /// Position of a chain in the grid (the order of every table and picture).
    pub fn chain_position(&self, id: &str) -> usize {
        self.chains
            .iter()
            .position(|c| c.id == id)
            .unwrap_or(usize::MAX)
    }
}

/// The directory (relative to the sweep directory) of one point's files.
pub fn point_dir(chain: &Chain, omega_high_hz: f64) -> PathBuf {
    PathBuf::from(&chain.id).join(format!("{}hz", number_label(omega_high_hz)))
}

/// gammas x bandwidths, each list defaulting to the spec's own value.
fn chain_grid(spec: &Spec, sweep: &SweepSpec) -> Result<Vec<Chain>> {
    let gammas = or_default(&sweep.gammas, spec.placement.gamma, "sweep.gammas")?;
    let bandwidths = or_default(
        &sweep.bandwidths_hz,
        spec.control.target_bandwidth_hz,
        "sweep.bandwidths_hz",
    )?;
    let mut chains = Vec::new();
    for &gamma in &gammas {
        for &target_bandwidth_hz in &bandwidths {
            chains.push(Chain {
                id: format!(
                    "g{}-bw{}",
                    number_label(gamma),
                    number_label(target_bandwidth_hz)
                ),
                gamma,
                target_bandwidth_hz,
            });
        }
    }
    Ok(chains)
}

fn or_default(values: &[f64], default: f64, key: &str) -> Result<Vec<f64>> {
    if values.is_empty() {
        return Ok(vec![default]);
    }
    for (i, v) in values.iter().enumerate() {
        if values[..i]
            .iter()
            .any(|w| number_label(*w) == number_label(*v))
        {
            bail!("{key} lists {v} twice");
        }
    }
    Ok(values.to_vec())
}

/// A number as a file-name-safe label: 50 -> "50", 0.5 -> "0p5", 1e-3 -> "0p001".
fn number_label(value: f64) -> String {
    let text = format!("{}", (value * 1e6).round() / 1e6);
    text.replace('.', "p").replace('-', "m")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn chains(n: usize) -> Vec<Chain> {
        (0..n)
            .map(|i| Chain {
                id: format!("c{i}"),
                gamma: i as f64,
                target_bandwidth_hz: 100.0,
            })
            .collect()
    }

    #[test]
    fn shards_partition_the_grid() {
        let grid = chains(5);
        let mut seen = Vec::new();
        for index in 0..3 {
            let shard = Shard::new(index, 3).unwrap();
            seen.extend(shard.select(&grid).unwrap().iter().map(|c| c.id.clone()));
        }
        seen.sort();
        let all: Vec<String> = grid.iter().map(|c| c.id.clone()).collect();
        assert_eq!(seen, all, "every chain in exactly one shard");
        assert!(Shard::new(3, 3).is_err());
        assert!(Shard::new(0, 0).is_err());
        let err = Shard::new(5, 6).unwrap().select(&grid).unwrap_err();
        assert!(err.to_string().contains("no chain"), "{err}");
    }

    #[test]
    fn segments_cut_the_points_contiguously_and_units_partition_the_grid() {
        assert_eq!(segment_ranges(5, 2).unwrap(), [0..3, 3..5]);
        assert_eq!(segment_ranges(6, 3).unwrap(), [0..2, 2..4, 4..6]);
        assert_eq!(
            segment_ranges(4, 1).unwrap(),
            vec![Range { start: 0, end: 4 }]
        );
        assert!(segment_ranges(3, 4).is_err());
        assert!(segment_ranges(3, 0).is_err());
        let grid = chains(2);
        let mut seen = Vec::new();
        for index in 0..3 {
            for unit in Shard::new(index, 3)
                .unwrap()
                .select_units(&grid, 5, 2)
                .unwrap()
            {
                for point in unit.points.clone() {
                    let task = Shard::task_of(
                        3,
                        grid.iter().position(|c| c == unit.chain).unwrap(),
                        5,
                        2,
                        point,
                    );
                    assert_eq!(task, Some(index));
                    seen.push((unit.chain.id.clone(), point));
                }
            }
        }
        seen.sort();
        assert_eq!(
            seen.len(),
            10,
            "every point of every chain in exactly one task"
        );
        seen.dedup();
        assert_eq!(seen.len(), 10);
        // One segment: the units are the chains, as select() spreads them.
        let units = Shard::new(1, 2).unwrap().select_units(&grid, 5, 1).unwrap();
        assert_eq!(units.len(), 1);
        assert_eq!(units[0].chain.id, "c1");
        let err = Shard::new(4, 5)
            .unwrap()
            .select_units(&grid, 5, 2)
            .unwrap_err();
        assert!(err.to_string().contains("no work"), "{err}");
    }

    #[test]
    fn labels_are_file_name_safe() {
        assert_eq!(number_label(50.0), "50");
        assert_eq!(number_label(0.5), "0p5");
        assert_eq!(number_label(590.0), "590");
    }
}
