//! What a sweep computes: the omega_high points (high to low), the chains of the grid
//! (gamma x target bandwidth), which chains this task runs, and each point's spec.

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use stage_fe::spec::{Spec, SweepSpec};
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
    fn labels_are_file_name_safe() {
        assert_eq!(number_label(50.0), "50");
        assert_eq!(number_label(0.5), "0p5");
        assert_eq!(number_label(590.0), "590");
    }
}
