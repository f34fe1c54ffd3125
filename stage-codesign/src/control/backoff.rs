//! The MIMO back-off: from the SISO designs to controllers whose coupled sampled loop meets the
//! criterion (docs/design-notes.md section 7) with the least bandwidth given up.
//!
//! Criterion: the coupled sampled loop (see [`super::coupled`]) is stable, every closed-loop
//! pole keeps the damping margin, and the peak of sigma_max(S(e^{jwT})) <= `mimo_max_sensitivity`;
//! every channel that was robust on its own (the paper's ||S_k||_inf <= 2, [`is_robust`]) stays so.
//!
//! Search, bandwidths only ever lowered (each channel retuned at factor_k x its SISO bandwidth):
//! 1. common: one factor for all channels, scanned down by 0.9 to the first that meets the
//!    criterion, then bisected against the failing one above it to 1 %;
//! 2. per channel, when no common factor meets it: greedy from the SISO designs, each step
//!    lowering by 0.9 the one channel whose step brings the loop closest to the criterion (a
//!    channel that loses its own robustness is farthest, then an unstable loop, then an
//!    under-damped one, then a too-high peak);
//! 3. each candidate's factors are then raised again one by one (bisection to 1 % towards 1).
//!
//! The candidate with the smaller bandwidth loss (sum of -ln factor_k) is delivered, so the
//! common factor is the floor and per-channel factors are taken where they win. A bisection never
//! returns its failing end, so the result meets the criterion by its own test, not by a tolerance
//! off the stability boundary.

use super::*;
use std::cell::RefCell;
use std::collections::HashMap;

/// Smallest factor tried: below it the design fails.
pub(crate) const MIN_BACKOFF: f64 = 0.02;
/// Step of the scans, and relative width at which a bisection stops.
const SCAN_STEP: f64 = 0.9;
const BISECTION_REL_TOL: f64 = 0.01;

/// What the back-off did (control.json `backoff`).
#[derive(Debug, Clone, PartialEq)]
pub struct MimoBackoff {
    /// Per channel: the delivered bandwidth / the SISO bandwidth (all 1: nothing changed).
    pub factors: Vec<f64>,
    /// The best common factor (None: none meets the criterion; 1: the SISO designs did).
    pub common_factor: Option<f64>,
    /// Whether the delivered controllers meet the criterion.
    pub met: bool,
    /// The coupled sampled loop of the SISO designs when it misses the criterion (None: it
    /// meets it and nothing was changed); its `critical_hz` is where it fails first.
    pub before: Option<SampledMimoReport>,
}

/// One evaluation of the criterion.
struct Trial {
    loop_report: SampledMimoReport,
    siso_ok: bool,
}

impl Trial {
    fn holds(&self, bound: f64) -> bool {
        self.siso_ok && self.loop_report.holds(bound)
    }

    /// Distance from the criterion (lower is closer; 0 when it holds): a channel that lost its
    /// own robustness is farthest, then an unstable loop (by its spectral radius), then an
    /// under-damped pole, then a too-high peak.
    fn badness(&self, bound: f64) -> f64 {
        let r = &self.loop_report;
        if !self.siso_ok {
            1e15 + r.spectral_radius
        } else if !r.stable {
            1e12 * r.spectral_radius
        } else if r.min_damping < r.damping_margin {
            1e9 * (1.0 + r.damping_margin - r.min_damping)
        } else if r.max_sensitivity > bound {
            r.max_sensitivity
        } else {
            0.0
        }
    }
}

/// The back-off search of one design (the plant, the SISO bandwidths, which channels must stay
/// SISO-robust).
struct Search<'a> {
    plant: &'a ModalPlant,
    bandwidths_rad_s: Vec<f64>,
    siso_required: Vec<bool>,
    settings: &'a ControlSettings,
    /// Channel k retuned at factor f (by its bits): the controller and whether the channel keeps
    /// what `siso_required` asks. The scans change one or all factors a trial, so most channels
    /// of a trial were tuned (and their robustness tested) at that factor before.
    retuned_channels: RefCell<HashMap<(usize, u64), (Controller, bool)>>,
}

impl Search<'_> {
    fn bound(&self) -> f64 {
        self.settings.mimo_max_sensitivity
    }

    /// The controllers at `factors` and whether every SISO-required channel stays robust.
    fn retuned(&self, factors: &[f64]) -> anyhow::Result<(Vec<Controller>, bool)> {
        let mut controllers = Vec::with_capacity(factors.len());
        let mut siso_ok = true;
        for (k, &f) in factors.iter().enumerate() {
            let (controller, ok) = self.retuned_channel(k, f)?;
            siso_ok &= ok;
            controllers.push(controller);
        }
        Ok((controllers, siso_ok))
    }

    /// Channel `k` retuned at `factor` x its SISO bandwidth, and whether it stays robust where
    /// it must (memoized: the same numbers as computing them again).
    fn retuned_channel(&self, k: usize, factor: f64) -> anyhow::Result<(Controller, bool)> {
        let key = (k, factor.to_bits());
        if let Some(known) = self.retuned_channels.borrow().get(&key) {
            return Ok(*known);
        }
        let channel = self.plant.channel(k);
        let w = factor * self.bandwidths_rad_s[k];
        let ok =
            !(factor < 1.0 && self.siso_required[k] && !is_robust(&channel, w, self.settings)?);
        let tuned = (tune_channel(&channel, w, self.settings)?, ok);
        self.retuned_channels.borrow_mut().insert(key, tuned);
        Ok(tuned)
    }

    /// The trial at `factors`: its loop's poles, and its peak only where the poles and the
    /// channels' own robustness leave it to decide (`holds` and `badness` read nothing else).
    fn trial(&self, factors: &[f64]) -> anyhow::Result<Trial> {
        let (controllers, siso_ok) = self.retuned(factors)?;
        let loop_report =
            analyze_sampled_mimo_unless_failed(self.plant, &controllers, self.settings, siso_ok)?;
        Ok(Trial {
            loop_report,
            siso_ok,
        })
    }

    /// Whether the criterion holds at `factors` (as `trial(..).holds(..)`, with the shortcuts
    /// of [`sampled_mimo_holds`]).
    fn holds(&self, factors: &[f64]) -> anyhow::Result<bool> {
        let (controllers, siso_ok) = self.retuned(factors)?;
        Ok(siso_ok && sampled_mimo_holds(self.plant, &controllers, self.settings)?)
    }

    /// Step 1: the largest common factor meeting the criterion (within 1 %).
    fn common(&self) -> anyhow::Result<Option<f64>> {
        let n = self.bandwidths_rad_s.len();
        let (mut failing, mut factor) = (1.0, SCAN_STEP);
        while factor >= MIN_BACKOFF {
            if self.holds(&vec![factor; n])? {
                let mut good = factor;
                while failing / good > 1.0 + BISECTION_REL_TOL {
                    let mid = (good * failing).sqrt();
                    if self.holds(&vec![mid; n])? {
                        good = mid;
                    } else {
                        failing = mid;
                    }
                }
                return Ok(Some(good));
            }
            failing = factor;
            factor *= SCAN_STEP;
        }
        Ok(None)
    }

    /// Step 2: greedy per-channel descent from the SISO designs.
    fn greedy(&self) -> anyhow::Result<Option<Vec<f64>>> {
        let n = self.bandwidths_rad_s.len();
        let mut factors = vec![1.0; n];
        loop {
            let mut best: Option<(f64, Vec<f64>)> = None;
            for k in 0..n {
                if factors[k] * SCAN_STEP < MIN_BACKOFF {
                    continue;
                }
                let mut candidate = factors.clone();
                candidate[k] *= SCAN_STEP;
                let trial = self.trial(&candidate)?;
                if trial.holds(self.bound()) {
                    return Ok(Some(candidate));
                }
                let badness = trial.badness(self.bound());
                if best.as_ref().is_none_or(|(b, _)| badness < *b) {
                    best = Some((badness, candidate));
                }
            }
            let Some((_, next)) = best else {
                return Ok(None);
            };
            factors = next;
        }
    }

    /// Step 3: raises each factor of a solution as far as the criterion allows.
    fn raise(&self, mut factors: Vec<f64>) -> anyhow::Result<Vec<f64>> {
        for k in 0..factors.len() {
            if factors[k] >= 1.0 {
                continue;
            }
            let (mut good, mut failing) = (factors[k], 1.0);
            let mut trial = factors.clone();
            trial[k] = 1.0;
            if self.holds(&trial)? {
                factors[k] = 1.0;
                continue;
            }
            while failing / good > 1.0 + BISECTION_REL_TOL {
                let mid = (good * failing).sqrt();
                trial[k] = mid;
                if self.holds(&trial)? {
                    good = mid;
                } else {
                    failing = mid;
                }
            }
            factors[k] = good;
        }
        Ok(factors)
    }
}

/// Bandwidth given up by a set of factors (sum of -ln f_k).
fn loss(factors: &[f64]) -> f64 {
    factors.iter().map(|f| -f.ln()).sum()
}

/// Backs the SISO `controllers` off until the coupled sampled loop meets the criterion (module
/// doc). On success `controllers` are replaced by the delivered ones; when nothing meets it they
/// are left as they were and `met` is false. `siso_required[k]`: channel k was SISO-robust and
/// must stay so.
pub fn mimo_backoff(
    plant: &ModalPlant,
    controllers: &mut Vec<Controller>,
    siso_required: &[bool],
    settings: &ControlSettings,
) -> anyhow::Result<MimoBackoff> {
    let search = Search {
        plant,
        bandwidths_rad_s: controllers.iter().map(tuned_bandwidth_rad_s).collect(),
        siso_required: siso_required.to_vec(),
        settings,
        retuned_channels: RefCell::default(),
    };
    let n = controllers.len();
    let mut result = MimoBackoff {
        factors: vec![1.0; n],
        common_factor: Some(1.0),
        met: true,
        before: None,
    };
    if sampled_mimo_holds(plant, controllers, settings)? {
        return Ok(result);
    }
    // The full numbers of the SISO designs' loop only when they are reported (a back-off).
    result.before = Some(analyze_sampled_mimo(plant, controllers, settings)?);
    let common = search.common()?;
    let mut candidates = Vec::new();
    if let Some(f) = common {
        candidates.push(search.raise(vec![f; n])?);
    }
    // The greedy descent costs n trials a step: only where no common factor meets the
    // criterion (otherwise raising the common solution channel by channel is the per-channel
    // improvement).
    if n > 1 && common.is_none() {
        if let Some(factors) = search.greedy()? {
            candidates.push(search.raise(factors)?);
        }
    }
    result.common_factor = common;
    let best = candidates
        .into_iter()
        .min_by(|a, b| loss(a).total_cmp(&loss(b)));
    match best {
        Some(factors) => {
            *controllers = search.retuned(&factors)?.0;
            result.factors = factors;
        }
        None => result.met = false,
    }
    Ok(result)
}

/// Whether the continuous MIMO loop of `plant` with `controllers` is stable (closed-loop poles).
pub(crate) fn mimo_loop_stable(
    plant: &ModalPlant,
    controllers: &[Controller],
) -> anyhow::Result<bool> {
    let realizations: Vec<SisoSs> = controllers.iter().map(realization::continuous).collect();
    let a = closed_loop_matrix(&plant.state_space(), &realizations);
    Ok(continuous_stable(&eigenvalues(&a)?))
}

/// The label of the flexible mode nearest (in log frequency) to `f_hz`, with its frequency.
pub fn nearest_mode(plant: &ModalPlant, labels: &[&str], f_hz: f64) -> Option<(String, f64)> {
    plant
        .omega_rad_s
        .iter()
        .enumerate()
        .filter(|(_, &w)| w > 0.0)
        .min_by(|(_, &a), (_, &b)| {
            (hz(a) / f_hz)
                .ln()
                .abs()
                .total_cmp(&(hz(b) / f_hz).ln().abs())
        })
        .map(|(i, &w)| (labels[i].to_string(), hz(w)))
}
