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
    /// The bandwidth as measured: the lowest 0 dB crossing of |L(j w)| from above (where
    /// disturbance rejection ends) of the continuous loop; the tuned w_bw when |L| never crosses.
    pub bandwidth_hz: f64,
    /// The w_bw the controller is tuned for: |L(j w_bw)| = 1.
    #[serde(default)]
    pub tuned_bandwidth_hz: f64,
    /// Every 0 dB crossing of |L(j w)| of the continuous loop, ascending (more than one: the
    /// loop gain comes back above 1, e.g. at a resonance).
    #[serde(default)]
    pub crossovers_hz: Vec<f64>,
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

/// What the MIMO back-off changed (control.json `backoff`; absent when the SISO designs met
/// the coupled criterion).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BackoffReport {
    /// Per channel: delivered bandwidth / SISO bandwidth.
    pub factors: BTreeMap<String, f64>,
    /// The best common factor (the floor the per-channel factors had to beat; None: no common
    /// factor meets the criterion).
    pub common_factor: Option<f64>,
    /// Before the back-off: the SISO designs' tuned bandwidths and their coupled sampled loop.
    pub before_bandwidth_hz: BTreeMap<String, f64>,
    pub before: SampledMimoReport,
    /// Where the SISO designs' coupled loop failed first, and the flexible mode nearest to it
    /// (the mode that forced the back-off).
    pub critical_hz: f64,
    pub limiting_mode: Option<String>,
    pub limiting_mode_hz: Option<f64>,
}

/// control.json: the delivered loop (after any back-off).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ControlReport {
    pub channels: BTreeMap<String, ChannelReport>,
    /// The continuous MIMO loop: stability (poles), peak sigma_max(S(j w)).
    pub mimo_stable: bool,
    pub mimo_max_sensitivity: f64,
    pub mimo_max_sensitivity_hz: f64,
    /// Closed-loop damping ratio of each controlled flexible mode (label -> zeta).
    pub flexible_damping: BTreeMap<String, f64>,
    pub flexible_modes: Vec<ClosedLoopMode>,
    pub sample_time_s: f64,
    pub computation_delay: bool,
    pub sampled_mimo_stable: bool,
    /// The coupled sampled loop (what the FMU runs) of the delivered controllers.
    #[serde(default)]
    pub sampled_mimo: Option<SampledMimoReport>,
    /// The bound on its peak sigma_max(S) (`[control] mimo_max_sensitivity`).
    #[serde(default = "default_mimo_bound")]
    pub mimo_max_sensitivity_bound: f64,
    /// Whether the delivered loop meets the coupled criterion (stable with the damping margin,
    /// peak <= bound).
    #[serde(default)]
    pub mimo_criterion_met: bool,
    #[serde(default)]
    pub backoff: Option<BackoffReport>,
}

fn default_mimo_bound() -> f64 {
    DEFAULT_MIMO_MAX_SENSITIVITY
}

impl ControlReport {
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a control report always serializes")
    }

    /// A readable table of the delivered loop per channel and MIMO (continuous and sampled),
    /// then what the back-off changed ("before").
    pub fn summary(&self) -> String {
        let mut out = String::from(
            "channel    bandwidth [Hz]  uncapped [Hz]  ||S||   stable  PM [deg]  sampled ||S||  \
             other 0 dB [Hz]\n",
        );
        for (name, ch) in &self.channels {
            let uncapped = ch.uncapped_text();
            let pm = ch
                .phase_margin_deg
                .map_or("-".to_string(), |p| format!("{p:.1}"));
            out += &format!(
                "{name:<10} {:>14.1}  {uncapped:>13}  {:>5.3}   {:<6}  {pm:>8}  {:>13.3}  {}\n",
                ch.bandwidth_hz,
                ch.max_sensitivity,
                ch.stable,
                ch.sampled.max_sensitivity,
                ch.other_crossovers_text()
            );
        }
        out += &format!(
            "MIMO continuous: {}, peak sigma_max(S) {:.3} at {:.1} Hz\n",
            if self.mimo_stable {
                "stable"
            } else {
                "UNSTABLE"
            },
            self.mimo_max_sensitivity,
            self.mimo_max_sensitivity_hz,
        );
        if let Some(sampled) = &self.sampled_mimo {
            out += &format!(
                "MIMO sampled (what the FMU runs, Ts = {} s{}): {}; bound {} {}\n",
                self.sample_time_s,
                if self.computation_delay {
                    ", one-sample delay"
                } else {
                    ""
                },
                sampled.describe(),
                self.mimo_max_sensitivity_bound,
                if self.mimo_criterion_met {
                    "met"
                } else {
                    "NOT met"
                }
            );
        }
        if let Some(backoff) = &self.backoff {
            out += &backoff.summary();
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

impl ChannelReport {
    /// The 0 dB crossings besides the bandwidth, "f1, f2" in Hz ("-" when none).
    pub fn other_crossovers_text(&self) -> String {
        let others: Vec<String> = self
            .crossovers_hz
            .iter()
            .filter(|&&f| (f / self.bandwidth_hz - 1.0).abs() > 1e-6)
            .map(|f| format!("{f:.1}"))
            .collect();
        if others.is_empty() {
            "-".to_string()
        } else {
            others.join(", ")
        }
    }

    /// The uncapped bandwidth in Hz; ">= top" when it is the top of the search's scan (the true
    /// maximum may be higher), "-" when none.
    pub fn uncapped_text(&self) -> String {
        match self.uncapped_bandwidth_hz {
            None => "-".to_string(),
            Some(b) if self.uncapped_at_scan_limit => format!(">= {b:.0}"),
            Some(b) => format!("{b:.1}"),
        }
    }
}

impl BackoffReport {
    /// The "before" lines of the summary.
    pub fn summary(&self) -> String {
        let join = |m: &BTreeMap<String, f64>, digits: usize| {
            m.iter()
                .map(|(k, v)| format!("{k} {v:.digits$}"))
                .collect::<Vec<_>>()
                .join(", ")
        };
        let forced = match (&self.limiting_mode, self.limiting_mode_hz) {
            (Some(label), Some(f)) => format!("mode {label} ({f:.1} Hz)"),
            _ => "no flexible mode".to_string(),
        };
        let common = self
            .common_factor
            .map_or("none meets it".to_string(), |f| format!("{f:.3}"));
        format!(
            "before the MIMO back-off: SISO bandwidths [Hz] {}; sampled loop {}\n\
             back-off forced at {:.1} Hz, nearest {forced}; factors {} (best common factor {common})\n",
            join(&self.before_bandwidth_hz, 1),
            self.before.describe(),
            self.critical_hz,
            join(&self.factors, 3),
        )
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

/// Designs every channel for the highest robust bandwidth up to its target, backs the designs
/// off until the coupled sampled loop meets the criterion ([`mimo_backoff`]; an error when
/// nothing does) and evaluates the result (SISO, MIMO, sampled). A channel with no robust
/// bandwidth whose crossover is its tuned w_bw gets the robust w_bw of the highest measured
/// bandwidth; one with no robust bandwidth at all keeps the lowest scanned bandwidth and is
/// reported with `robust: false`.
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
        // Nothing robust with its crossover at w_bw: the robust w_bw with the highest measured
        // bandwidth, else the lowest scanned one (reported `robust: false`).
        let w_bw = match search.capped_rad_s {
            Some(w) => w,
            None => best_measured_bandwidth(&channel, 2.0 * PI * target_hz, settings)?
                .map_or(2.0 * PI * settings.bandwidth_min_hz, |(w, _)| w),
        };
        controllers.push(tune_channel(&channel, w_bw, settings)?);
        searches.push((target_hz, search));
    }
    let layout = LoopLayout {
        channel_names: model.channels.iter().map(|c| c.name.as_str()).collect(),
        channel_modes: model.channels.iter().map(|c| c.mode).collect(),
        mode_labels: model.modes.iter().map(|m| m.label.as_str()).collect(),
    };
    let before_bandwidth_hz: BTreeMap<String, f64> = layout
        .channel_names
        .iter()
        .zip(&controllers)
        .map(|(name, c)| (name.to_string(), hz(tuned_bandwidth_rad_s(c))))
        .collect();
    let backoff = if settings.stabilize_mimo {
        let siso_required: Vec<bool> = searches
            .iter()
            .map(|(_, s)| s.capped_rad_s.is_some())
            .collect();
        let backoff = mimo_backoff(&plant, &mut controllers, &siso_required, settings)?;
        if !backoff.met {
            let before = backoff
                .before
                .as_ref()
                .expect("a failed back-off started from a miss");
            bail!(
                "no controllers meet the coupled criterion: the sampled MIMO loop (ZOH plant, \
                 Tustin controllers at Ts = {} s, every mode) must be stable with closed-loop \
                 damping >= {:.1e} and peak sigma_max(S) <= {} (control.mimo_max_sensitivity); \
                 the SISO designs give {}; no common factor down to {MIN_BACKOFF} nor per-channel \
                 back-off meets it{}",
                settings.sample_time_s,
                before.damping_margin,
                settings.mimo_max_sensitivity,
                before.describe(),
                limiting_mode_text(&plant, &layout, before.critical_hz())
            );
        }
        Some(backoff)
    } else {
        None
    };
    let mut report = evaluate_loops(&plant, &layout, &controllers, settings)?;
    if let Some((b, before)) = backoff.and_then(|b| b.before.clone().map(|before| (b, before))) {
        let critical_hz = before.critical_hz();
        let limiting = nearest_mode(&plant, &layout.mode_labels, critical_hz);
        report.backoff = Some(BackoffReport {
            factors: layout
                .channel_names
                .iter()
                .zip(&b.factors)
                .map(|(name, &f)| (name.to_string(), f))
                .collect(),
            common_factor: b.common_factor,
            before_bandwidth_hz,
            before,
            critical_hz,
            limiting_mode_hz: limiting.as_ref().map(|l| l.1),
            limiting_mode: limiting.map(|l| l.0),
        });
    }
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

/// ", nearest flexible mode <label> (<f> Hz)" for an error message ("" without flexible modes).
fn limiting_mode_text(plant: &ModalPlant, layout: &LoopLayout, f_hz: f64) -> String {
    nearest_mode(plant, &layout.mode_labels, f_hz).map_or(String::new(), |(label, f)| {
        format!("; it fails first at {f_hz:.1} Hz, nearest flexible mode {label} ({f:.1} Hz)")
    })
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
                bandwidth_hz: m.crossover_hz.unwrap_or(hz(tuned_bandwidth_rad_s(ctrl))),
                tuned_bandwidth_hz: hz(tuned_bandwidth_rad_s(ctrl)),
                crossovers_hz: continuous
                    .crossovers_rad_s
                    .iter()
                    .copied()
                    .map(hz)
                    .collect(),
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
    let sampled = analyze_sampled_mimo(plant, controllers, settings)?;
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
        sampled_mimo_stable: sampled.stable,
        mimo_criterion_met: sampled.holds(settings.mimo_max_sensitivity),
        sampled_mimo: Some(sampled),
        mimo_max_sensitivity_bound: settings.mimo_max_sensitivity,
        backoff: None,
    })
}
