//! Bandwidth search: the highest robust bandwidth of a channel.

use super::*;

/// Whether the loop tuned for `w_bw` is robust: stable closed loop and ||S||_inf <= limit (and
/// the same for the sampled loop with `sampled_robustness`).
pub fn is_robust(
    plant: &ModalPlant,
    w_bw_rad_s: f64,
    settings: &ControlSettings,
) -> anyhow::Result<bool> {
    plant.ensure_siso("is_robust")?;
    // No finite non-zero plant gain at w_bw (an exact antiresonance): no loop can be tuned there.
    let Ok(ctrl) = tune_channel(plant, w_bw_rad_s, settings) else {
        return Ok(false);
    };
    let a = closed_loop_matrix(&plant.state_space(), &[realization::continuous(&ctrl)]);
    if !continuous_stable(&eigenvalues(&a)?) {
        return Ok(false);
    }
    let grid = frequency_grid(plant, w_bw_rad_s, None, settings.grid_points_per_decade);
    let sensitivity = |w: f64| {
        let l = plant.response(Complex::new(0.0, w))[(0, 0)] * controller_response(&ctrl, w);
        1.0 / (l + 1.0).norm()
    };
    if refined_peak(&sensitivity, &grid).1 > settings.max_sensitivity {
        return Ok(false);
    }
    if settings.sampled_robustness {
        let sampled = analyze_sampled_channel(plant, &ctrl, settings)?;
        return Ok(sampled.stable && sampled.margins.max_sensitivity <= settings.max_sensitivity);
    }
    Ok(true)
}

/// The result of the bandwidth search of one channel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BandwidthSearch {
    /// Highest robust w_bw <= the target (None: nothing robust in range).
    pub capped_rad_s: Option<f64>,
    /// Highest robust w_bw in the whole scan range.
    pub uncapped_rad_s: Option<f64>,
    /// The uncapped maximum is the top of the scan range (the true maximum may be higher).
    pub uncapped_at_scan_limit: bool,
}

/// Highest robust bandwidth of a SISO channel plant, capped at `target_rad_s` and uncapped.
///
/// Method: w_bw is scanned on a log grid (`bandwidth_scan_per_decade`) from `bandwidth_min_hz` to
/// the cap (resp. `bandwidth_max_hz`); the highest robust grid point is taken and, if the next
/// grid point is not robust, the boundary between them is bisected (geometric midpoints) to
/// `bandwidth_rel_tol`. The robust set need not be an interval (a resonance can make a band of
/// w_bw fail and a higher band pass again), so the highest robust point is sought, not the first
/// failure; islands narrower than the scan spacing can be missed.
pub fn max_bandwidth(
    plant: &ModalPlant,
    target_rad_s: f64,
    settings: &ControlSettings,
) -> anyhow::Result<BandwidthSearch> {
    settings.check()?;
    let lo = 2.0 * PI * settings.bandwidth_min_hz;
    let hi = 2.0 * PI * settings.bandwidth_max_hz;
    ensure!(
        target_rad_s >= lo,
        "target bandwidth {:.3} Hz is below the scan range",
        hz(target_rad_s)
    );
    let uncapped = highest_robust(plant, lo, hi, settings)?;
    let cap = target_rad_s.min(hi);
    // The capped answer follows from the uncapped one unless that lies above the cap.
    let capped = match uncapped {
        None => None,
        Some((w, _)) if w <= cap => Some(w),
        Some(_) if is_robust(plant, cap, settings)? => Some(cap),
        Some(_) => highest_robust(plant, lo, cap, settings)?.map(|(w, _)| w),
    };
    Ok(BandwidthSearch {
        capped_rad_s: capped,
        uncapped_rad_s: uncapped.map(|(w, _)| w),
        uncapped_at_scan_limit: uncapped.is_some_and(|(_, at_top)| at_top),
    })
}

/// (highest robust w_bw in [lo, hi], whether it is hi itself).
pub(crate) fn highest_robust(
    plant: &ModalPlant,
    lo: f64,
    hi: f64,
    settings: &ControlSettings,
) -> anyhow::Result<Option<(f64, bool)>> {
    let grid = log_grid(lo, hi, settings.bandwidth_scan_per_decade);
    let mut highest = None;
    for (i, &w) in grid.iter().enumerate().rev() {
        if is_robust(plant, w, settings)? {
            highest = Some(i);
            break;
        }
    }
    let Some(i) = highest else { return Ok(None) };
    if i == grid.len() - 1 {
        return Ok(Some((hi, true)));
    }
    let (mut good, mut bad) = (grid[i], grid[i + 1]);
    while bad / good - 1.0 > settings.bandwidth_rel_tol {
        let mid = (good * bad).sqrt();
        if is_robust(plant, mid, settings)? {
            good = mid;
        } else {
            bad = mid;
        }
    }
    Ok(Some((good, false)))
}
