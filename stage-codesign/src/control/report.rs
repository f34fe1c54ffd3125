//! Design and report: all channels designed, the MIMO back-off, the control report.

use super::*;

/// Sampled-data numbers of one channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampledChannelReport {
    pub stable: bool,
    pub max_sensitivity: f64,
    pub max_sensitivity_hz: f64,
    pub crossover_hz: Option<f64>,
    pub phase_margin_deg: Option<f64>,
    pub gain_margin_db: Option<f64>,
}

/// Everything about one channel (control.json `channels.<name>`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ChannelReport {
    /// The bandwidth the controller is tuned for: |L(j w_bw)| = 1.
    pub bandwidth_hz: f64,
    /// The spec's target (the cap of the search) and the uncapped robust maximum, when designed.
    pub target_bandwidth_hz: Option<f64>,
    pub uncapped_bandwidth_hz: Option<f64>,
    pub uncapped_at_scan_limit: bool,
    /// Stable and ||S||_inf <= the limit (for the sampled loop too with `sampled_robustness`).
    pub robust: bool,
    /// Continuous loop: stability from the closed-loop poles, ||S||_inf, margins.
    pub stable: bool,
    pub max_sensitivity: f64,
    pub max_sensitivity_hz: f64,
    pub crossover_hz: Option<f64>,
    pub phase_margin_deg: Option<f64>,
    pub gain_margin_db: Option<f64>,
    pub controller: Controller,
    pub sampled: SampledChannelReport,
}

/// The closed-loop fate of one controlled flexible mode in the MIMO loop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClosedLoopMode {
    pub label: String,
    pub open_loop_hz: f64,
    pub closed_loop_hz: f64,
    pub damping: f64,
}

/// control.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControlReport {
    pub channels: BTreeMap<String, ChannelReport>,
    pub mimo_stable: bool,
    pub mimo_max_sensitivity: f64,
    pub mimo_max_sensitivity_hz: f64,
    /// Closed-loop damping ratio of each controlled flexible mode (label -> zeta).
    pub flexible_damping: BTreeMap<String, f64>,
    pub flexible_modes: Vec<ClosedLoopMode>,
    pub sample_time_s: f64,
    pub computation_delay: bool,
    pub sampled_mimo_stable: bool,
    /// The common factor applied to every channel's bandwidth to stabilize the MIMO loop (1: the
    /// SISO designs were kept).
    #[serde(default = "unit_backoff")]
    pub mimo_backoff: f64,
}

pub(crate) fn unit_backoff() -> f64 {
    1.0
}

impl ControlReport {
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a control report always serializes")
    }

    /// A readable table of the per-channel and MIMO results.
    pub fn summary(&self) -> String {
        let mut out = String::from(
            "channel    bandwidth [Hz]  uncapped [Hz]  ||S||   stable  PM [deg]  sampled ||S||\n",
        );
        for (name, ch) in &self.channels {
            let uncapped = ch
                .uncapped_bandwidth_hz
                .map_or("-".to_string(), |b| format!("{b:.1}"));
            let pm = ch
                .phase_margin_deg
                .map_or("-".to_string(), |p| format!("{p:.1}"));
            out += &format!(
                "{name:<10} {:>14.1}  {uncapped:>13}  {:>5.3}   {:<6}  {pm:>8}  {:>13.3}\n",
                ch.bandwidth_hz, ch.max_sensitivity, ch.stable, ch.sampled.max_sensitivity
            );
        }
        out += &format!(
            "MIMO: stable {}, peak sigma_max(S) {:.3} at {:.0} Hz, sampled loop stable {}\n",
            self.mimo_stable,
            self.mimo_max_sensitivity,
            self.mimo_max_sensitivity_hz,
            self.sampled_mimo_stable
        );
        if self.mimo_backoff < 1.0 {
            out += &format!(
                "MIMO back-off: every channel at {:.3} x its SISO bandwidth (the SISO designs \
                 destabilized the coupled loop)\n",
                self.mimo_backoff
            );
        }
        for m in &self.flexible_modes {
            out += &format!(
                "{}: {:.1} Hz open loop -> {:.1} Hz closed loop, damping {:.3}\n",
                m.label, m.open_loop_hz, m.closed_loop_hz, m.damping
            );
        }
        out
    }
}

/// Controllers (channel order) and their evaluation.
#[derive(Debug, Clone, PartialEq)]
pub struct ControlDesign {
    pub controllers: Vec<Controller>,
    pub report: ControlReport,
}

/// What the evaluation needs to know about the loop besides the plant.
pub(crate) struct LoopLayout<'a> {
    channel_names: Vec<&'a str>,
    /// Index of the mode each channel controls.
    channel_modes: Vec<usize>,
    mode_labels: Vec<&'a str>,
}

/// Designs every channel for the highest robust bandwidth up to its target and evaluates the
/// result (SISO, MIMO, sampled). A channel with no robust bandwidth in the scan range keeps the
/// lowest scanned bandwidth and is reported with `robust: false`.
pub fn design_controllers(
    model: &ReducedModel,
    target_bandwidth_hz: &[f64],
    settings: &ControlSettings,
) -> anyhow::Result<ControlDesign> {
    settings.check()?;
    ensure!(
        target_bandwidth_hz.len() == model.n_channels(),
        "{} target bandwidths for {} channels",
        target_bandwidth_hz.len(),
        model.n_channels()
    );
    let plant = model.decoupled_plant();
    let mut controllers = Vec::new();
    let mut searches = Vec::new();
    for (k, &target_hz) in target_bandwidth_hz.iter().enumerate() {
        let channel = plant.channel(k);
        let search = max_bandwidth(&channel, 2.0 * PI * target_hz, settings)
            .with_context(|| format!("bandwidth search of channel {}", model.channels[k].name))?;
        let w_bw = search
            .capped_rad_s
            .unwrap_or(2.0 * PI * settings.bandwidth_min_hz);
        controllers.push(tune_channel(&channel, w_bw, settings)?);
        searches.push((target_hz, search));
    }
    let backoff = if settings.stabilize_mimo {
        mimo_backoff(&plant, &mut controllers, settings)?
    } else {
        1.0
    };
    let layout = LoopLayout {
        channel_names: model.channels.iter().map(|c| c.name.as_str()).collect(),
        channel_modes: model.channels.iter().map(|c| c.mode).collect(),
        mode_labels: model.modes.iter().map(|m| m.label.as_str()).collect(),
    };
    let mut report = evaluate_loops(&plant, &layout, &controllers, settings)?;
    report.mimo_backoff = backoff;
    for (k, (target_hz, search)) in searches.into_iter().enumerate() {
        let entry = report
            .channels
            .get_mut(layout.channel_names[k])
            .expect("every channel is reported");
        entry.target_bandwidth_hz = Some(target_hz);
        entry.uncapped_bandwidth_hz = search.uncapped_rad_s.map(hz);
        entry.uncapped_at_scan_limit = search.uncapped_at_scan_limit;
    }
    Ok(ControlDesign {
        controllers,
        report,
    })
}

/// Whether the MIMO loop of `plant` with `controllers` is stable (closed-loop poles).
pub(crate) fn mimo_loop_stable(
    plant: &ModalPlant,
    controllers: &[Controller],
) -> anyhow::Result<bool> {
    let realizations: Vec<SisoSs> = controllers.iter().map(realization::continuous).collect();
    let a = closed_loop_matrix(&plant.state_space(), &realizations);
    Ok(continuous_stable(&eigenvalues(&a)?))
}

/// Smallest back-off tried: below it the design keeps its SISO controllers and reports the MIMO
/// loop unstable.
pub(crate) const MIN_BACKOFF: f64 = 0.02;

/// Retunes every channel at `factor` x its bandwidth, the largest factor (within 1%) at which the
/// MIMO loop is stable; returns the factor (1 when the SISO designs are already stable).
pub(crate) fn mimo_backoff(
    plant: &ModalPlant,
    controllers: &mut Vec<Controller>,
    settings: &ControlSettings,
) -> anyhow::Result<f64> {
    if mimo_loop_stable(plant, controllers)? {
        return Ok(1.0);
    }
    let bandwidths: Vec<f64> = controllers.iter().map(tuned_bandwidth_rad_s).collect();
    let retuned = |factor: f64| -> anyhow::Result<Vec<Controller>> {
        bandwidths
            .iter()
            .enumerate()
            .map(|(k, &w)| tune_channel(&plant.channel(k), factor * w, settings))
            .collect()
    };
    // Geometric scan down to the first stable factor, then bisection towards the unstable one.
    let (mut unstable, mut stable) = (1.0, None);
    let mut factor = 0.9;
    while factor >= MIN_BACKOFF {
        let trial = retuned(factor)?;
        if mimo_loop_stable(plant, &trial)? {
            stable = Some((factor, trial));
            break;
        }
        unstable = factor;
        factor *= 0.9;
    }
    let Some((mut lo, mut best)) = stable else {
        return Ok(1.0);
    };
    while unstable / lo > 1.01 {
        let mid = (lo * unstable).sqrt();
        let trial = retuned(mid)?;
        if mimo_loop_stable(plant, &trial)? {
            (lo, best) = (mid, trial);
        } else {
            unstable = mid;
        }
    }
    *controllers = best;
    Ok(lo)
}

/// Evaluates the controllers of a design point on its own plant (SISO, MIMO, sampled at its
/// sample time).
pub fn evaluate_design_point(
    point: &DesignPoint,
    settings: &ControlSettings,
) -> anyhow::Result<ControlReport> {
    let plant = ModalPlant::from_design_point(point)?;
    let settings = settings.clone().with_sample_time_s(point.sample_time_s);
    settings.check()?;
    let layout = LoopLayout {
        channel_names: point.channels.iter().map(|c| c.name.as_str()).collect(),
        channel_modes: point.channels.iter().map(|c| c.mode).collect(),
        mode_labels: point.modes.iter().map(|m| m.label.as_str()).collect(),
    };
    let controllers: Vec<Controller> = point.channels.iter().map(|c| c.controller).collect();
    evaluate_loops(&plant, &layout, &controllers, &settings)
}

pub(crate) fn evaluate_loops(
    plant: &ModalPlant,
    layout: &LoopLayout,
    controllers: &[Controller],
    settings: &ControlSettings,
) -> anyhow::Result<ControlReport> {
    let mut channels = BTreeMap::new();
    for (k, ctrl) in controllers.iter().enumerate() {
        let channel = plant.channel(k);
        let continuous = analyze_channel(&channel, ctrl, settings)?;
        let sampled = analyze_sampled_channel(&channel, ctrl, settings)?;
        let m = continuous.margins;
        if channels.contains_key(layout.channel_names[k]) {
            bail!("channel name {:?} appears twice", layout.channel_names[k]);
        }
        channels.insert(
            layout.channel_names[k].to_string(),
            ChannelReport {
                bandwidth_hz: hz(tuned_bandwidth_rad_s(ctrl)),
                target_bandwidth_hz: None,
                uncapped_bandwidth_hz: None,
                uncapped_at_scan_limit: false,
                robust: continuous.stable
                    && m.max_sensitivity <= settings.max_sensitivity
                    && (!settings.sampled_robustness
                        || (sampled.stable
                            && sampled.margins.max_sensitivity <= settings.max_sensitivity)),
                stable: continuous.stable,
                max_sensitivity: m.max_sensitivity,
                max_sensitivity_hz: m.max_sensitivity_hz,
                crossover_hz: m.crossover_hz,
                phase_margin_deg: m.phase_margin_deg,
                gain_margin_db: m.gain_margin_db,
                controller: *ctrl,
                sampled: SampledChannelReport {
                    stable: sampled.stable,
                    max_sensitivity: sampled.margins.max_sensitivity,
                    max_sensitivity_hz: sampled.margins.max_sensitivity_hz,
                    crossover_hz: sampled.margins.crossover_hz,
                    phase_margin_deg: sampled.margins.phase_margin_deg,
                    gain_margin_db: sampled.margins.gain_margin_db,
                },
            },
        );
    }
    let mimo = analyze_mimo(plant, controllers, settings)?;
    let plant_ss = plant.state_space();
    let mut flexible_modes = Vec::new();
    for &mode in &layout.channel_modes {
        let (w, z) = (plant.omega_rad_s[mode], plant.zeta[mode]);
        if w > 0.0 {
            let (damping, closed_loop_hz) =
                pole_damping(track_closed_loop_mode(&plant_ss, controllers, w, z)?);
            flexible_modes.push(ClosedLoopMode {
                label: layout.mode_labels[mode].to_string(),
                open_loop_hz: hz(w),
                closed_loop_hz,
                damping,
            });
        }
    }
    Ok(ControlReport {
        channels,
        mimo_stable: mimo.stable,
        mimo_max_sensitivity: mimo.max_sensitivity,
        mimo_max_sensitivity_hz: mimo.max_sensitivity_hz,
        flexible_damping: flexible_modes
            .iter()
            .map(|m| (m.label.clone(), m.damping))
            .collect(),
        flexible_modes,
        sample_time_s: settings.sample_time_s,
        computation_delay: settings.computation_delay,
        sampled_mimo_stable: sampled_mimo_stable(plant, controllers, settings)?,
        mimo_backoff: 1.0,
    })
}
