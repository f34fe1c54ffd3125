//! TEMPORARY: the per-point chain API of `optimizer::study` (issue #6, the lead's), mirrored here
//! until study.rs lands on main; then this file goes and `sweep` uses `crate::study` directly.

use serde::{Deserialize, Serialize};

pub struct ChainOptions {
    /// Start the geometry optimization here instead of the spec's theta_p (sweep warm start).
    pub start_theta: Option<crate::spec::ThetaP>,
    /// Progress output on stderr.
    pub progress: bool,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ChannelResult {
    pub bandwidth_hz: f64,
    pub max_sensitivity: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct DesignResult {
    pub theta_mm: [f64; 5],
    pub mass_kg: f64,
    pub flexible_hz: Vec<f64>,
    pub placement_objective: f64,
    pub channels: std::collections::BTreeMap<String, ChannelResult>,
    pub mimo_stable: bool,
    pub mimo_max_sensitivity: f64,
    pub design_point: std::path::PathBuf,
    pub fmu: std::path::PathBuf,
    pub fmu_validated: bool,
    pub fe_evaluations: usize,
    pub seconds: f64,
    pub optimization_status: String,
}

pub fn run_design_chain(
    _spec: &crate::spec::Spec,
    _spec_path: &std::path::Path,
    _out_dir: &std::path::Path,
    _options: &ChainOptions,
) -> anyhow::Result<DesignResult> {
    anyhow::bail!("the design chain (optimizer::study, issue #6) is not on this branch yet")
}
