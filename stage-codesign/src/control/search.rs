//! Bandwidth search: the highest robust bandwidth of a channel.

use super::*;

/// Whether the loop tuned for `w_bw` is robust: stable closed loop and ||S||_inf <= limit (and
/// the same for the sampled loop with `sampled_robustness`).
pub fn is_robust(
    plant: &ModalPlant,
    w_bw_rad_s: f64,
    settings: &ControlSettings,
) -> anyhow::Result<bool> {
    robust(plant, w_bw_rad_s, settings, Shortcuts::On)
}

/// [`is_robust`] as it was computed before its shortcuts (`ModalPlant::response`, the whole
/// refined peak): the reference of the exactness tests and the re-ranking benchmark.
#[doc(hidden)]
pub fn is_robust_reference(
    plant: &ModalPlant,
    w_bw_rad_s: f64,
    settings: &ControlSettings,
) -> anyhow::Result<bool> {
    robust(plant, w_bw_rad_s, settings, Shortcuts::Off)
}

/// Whether [`robust`] takes the exact shortcuts: the matrix-free plant response and the peak
/// test that stops at the first value above the limit.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Shortcuts {
    On,
    Off,
}

fn robust(
    plant: &ModalPlant,
    w_bw_rad_s: f64,
    settings: &ControlSettings,
    shortcuts: Shortcuts,
) -> anyhow::Result<bool> {
    Ok(robust_loop(plant, w_bw_rad_s, settings, shortcuts)?
        .is_some_and(|b| b >= w_bw_rad_s * (1.0 - CLEAN_CROSSOVER_REL_TOL)))
}

/// How far below w_bw the lowest crossing from above may lie and still count as w_bw itself
/// (the bisection of the crossing, not a second crossing).
const CLEAN_CROSSOVER_REL_TOL: f64 = 1e-6;

/// The measured bandwidth of the loop tuned for `w_bw` when it is robust (stable, ||S||_inf <=
/// the limit, the sampled loop too with `sampled_robustness`), None when not. The measured
/// bandwidth is what the report calls the bandwidth: the lowest 0 dB crossing of |L| from above
/// on the analysis grid (w_bw itself when |L| > 1 at every grid point below it), so the search
/// counts a loop whose gain dips below 1 before w_bw (a flexible channel tuned just above its
/// mode) at the bandwidth it has, not the one it is tuned for.
fn robust_loop(
    plant: &ModalPlant,
    w_bw_rad_s: f64,
    settings: &ControlSettings,
    shortcuts: Shortcuts,
) -> anyhow::Result<Option<f64>> {
    plant.ensure_siso("is_robust")?;
    // No finite non-zero plant gain at w_bw (an exact antiresonance): no loop can be tuned there.
    let Ok(ctrl) = tune_channel(plant, w_bw_rad_s, settings) else {
        return Ok(None);
    };
    let a = closed_loop_matrix(&plant.state_space(), &[realization::continuous(&ctrl)]);
    if !continuous_stable(&eigenvalues(&a)?) {
        return Ok(None);
    }
    let grid = frequency_grid(plant, w_bw_rad_s, None, settings.grid_points_per_decade);
    let loop_gain = |w: f64| {
        let s = Complex::new(0.0, w);
        let g = match shortcuts {
            Shortcuts::On => channel_response(plant, s),
            Shortcuts::Off => plant.response(s)[(0, 0)],
        };
        g * controller_response(&ctrl, w)
    };
    let sensitivity = |w: f64| 1.0 / (loop_gain(w) + 1.0).norm();
    let limit = settings.max_sensitivity;
    let exceeds = match shortcuts {
        Shortcuts::On => refined_peak_exceeds(&sensitivity, &grid, limit),
        Shortcuts::Off => refined_peak(&sensitivity, &grid).1 > limit,
    };
    if exceeds {
        return Ok(None);
    }
    if settings.sampled_robustness {
        let sampled = analyze_sampled_channel(plant, &ctrl, settings)?;
        if !(sampled.stable && sampled.margins.max_sensitivity <= limit) {
            return Ok(None);
        }
    }
    let early = grid
        .iter()
        .take_while(|&&w| w < w_bw_rad_s * (1.0 - CLEAN_CROSSOVER_REL_TOL))
        .position(|&w| loop_gain(w).norm() <= 1.0);
    Ok(Some(match early {
        None => w_bw_rad_s,
        Some(0) => grid[0],
        Some(i) => bisect_root(&|w| loop_gain(w).norm() - 1.0, grid[i - 1], grid[i]),
    }))
}

/// For a channel where no tuned w_bw up to the target is robust with its lowest crossover at
/// w_bw ([`max_bandwidth`] finds nothing), the robust w_bw of the scan grid up to the target
/// whose measured bandwidth (lowest crossover from above) is highest: (w_bw, measured), None when
/// no grid point is robust.
pub fn best_measured_bandwidth(
    plant: &ModalPlant,
    target_rad_s: f64,
    settings: &ControlSettings,
) -> anyhow::Result<Option<(f64, f64)>> {
    let lo = 2.0 * PI * settings.bandwidth_min_hz;
    let hi = target_rad_s.min(2.0 * PI * settings.bandwidth_max_hz);
    let mut best: Option<(f64, f64)> = None;
    for w in log_grid(lo, hi.max(lo), settings.bandwidth_scan_per_decade) {
        if let Some(b) = robust_loop(plant, w, settings, Shortcuts::On)? {
            if best.is_none_or(|(_, top)| b > top) {
                best = Some((w, b));
            }
        }
    }
    Ok(best)
}

/// G(s) of a SISO plant: `plant.response(s)[(0, 0)]`, the same sum in the same order (so the same
/// value to the bit) without the matrix.
pub(crate) fn channel_response(plant: &ModalPlant, s: Complex<f64>) -> Complex<f64> {
    let mut g = Complex::new(0.0, 0.0);
    for i in 0..plant.n_modes() {
        let h = crate::reduced::modal_response(plant.omega_rad_s[i], plant.zeta[i], s);
        g += h * (plant.output[(0, i)] * plant.input[(i, 0)]);
    }
    g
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
    max_bandwidth_by(
        &mut |w| is_robust(plant, w, settings),
        target_rad_s,
        settings,
    )
}

/// [`max_bandwidth`] as it was computed before the shortcuts ([`is_robust_reference`]): the
/// reference of the exactness tests and the re-ranking benchmark.
#[doc(hidden)]
pub fn max_bandwidth_reference(
    plant: &ModalPlant,
    target_rad_s: f64,
    settings: &ControlSettings,
) -> anyhow::Result<BandwidthSearch> {
    max_bandwidth_by(
        &mut |w| is_robust_reference(plant, w, settings),
        target_rad_s,
        settings,
    )
}

/// [`max_bandwidth`] with the robustness test `robust`.
fn max_bandwidth_by(
    robust: &mut dyn FnMut(f64) -> anyhow::Result<bool>,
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
    let uncapped = highest_robust_by(robust, lo, hi, settings)?;
    let cap = target_rad_s.min(hi);
    // The capped answer follows from the uncapped one unless that lies above the cap.
    let capped = match uncapped {
        None => None,
        Some((w, _)) if w <= cap => Some(w),
        Some(_) if robust(cap)? => Some(cap),
        Some(_) => highest_robust_by(robust, lo, cap, settings)?.map(|(w, _)| w),
    };
    Ok(BandwidthSearch {
        capped_rad_s: capped,
        uncapped_rad_s: uncapped.map(|(w, _)| w),
        uncapped_at_scan_limit: uncapped.is_some_and(|(_, at_top)| at_top),
    })
}

/// (highest robust w_bw in [lo, hi] by the test `robust`, whether it is hi itself).
fn highest_robust_by(
    robust: &mut dyn FnMut(f64) -> anyhow::Result<bool>,
    lo: f64,
    hi: f64,
    settings: &ControlSettings,
) -> anyhow::Result<Option<(f64, bool)>> {
    let grid = log_grid(lo, hi, settings.bandwidth_scan_per_decade);
    let mut highest = None;
    for (i, &w) in grid.iter().enumerate().rev() {
        if robust(w)? {
            highest = Some(i);
            break;
        }
    }
    let Some(i) = highest else { return Ok(None) };
    if i == grid.len() - 1 {
        return Ok(Some((hi, true)));
    }
    Ok(Some((
        bisect_boundary(robust, grid[i], grid[i + 1], settings)?,
        false,
    )))
}

/// The bisection of the feasibility boundary between a robust `good` and a failing `bad`.
fn bisect_boundary(
    robust: &mut dyn FnMut(f64) -> anyhow::Result<bool>,
    mut good: f64,
    mut bad: f64,
    settings: &ControlSettings,
) -> anyhow::Result<f64> {
    while bad / good - 1.0 > settings.bandwidth_rel_tol {
        let mid = (good * bad).sqrt();
        if robust(mid)? {
            good = mid;
        } else {
            bad = mid;
        }
    }
    Ok(good)
}

/// `max_bandwidth(plant, target_rad_s, settings)?.capped_rad_s`, the same value, with fewer
/// robustness checks (the control re-ranking needs only the capped answer).
///
/// The capped answer depends on the scan above the cap only through whether any grid point
/// there is robust: if one is, the uncapped maximum lies above the cap and the answer is the cap
/// (when robust) or the highest robust point of [lo, cap]; if none is, it is the uncapped scan's
/// own answer below the cap. Whether one is does not depend on the order the points are tried,
/// so they are tried upwards from the cap, where a channel that reaches the cap is usually
/// robust too (one or two checks instead of the scan down from `bandwidth_max_hz`). Every check
/// is memoized (`is_robust` is a function of w_bw), so no w_bw is tested twice.
pub fn capped_bandwidth(
    plant: &ModalPlant,
    target_rad_s: f64,
    settings: &ControlSettings,
) -> anyhow::Result<Option<f64>> {
    settings.check()?;
    let lo = 2.0 * PI * settings.bandwidth_min_hz;
    let hi = 2.0 * PI * settings.bandwidth_max_hz;
    let grid = log_grid(lo, hi, settings.bandwidth_scan_per_decade);
    let cap = target_rad_s.min(hi);
    // The argument below needs a strictly increasing grid and the cap below the scan's top
    // (where the uncapped answer is hi itself, not a grid point).
    let first_above = grid.partition_point(|&g| g <= cap);
    if target_rad_s < lo
        || cap >= hi
        || first_above == grid.len()
        || !grid.windows(2).all(|p| p[0] < p[1])
    {
        return Ok(max_bandwidth(plant, target_rad_s, settings)?.capped_rad_s);
    }
    let mut memo: Vec<(u64, bool)> = Vec::with_capacity(64);
    let mut robust = |w: f64| -> anyhow::Result<bool> {
        if let Some(&(_, r)) = memo.iter().find(|(bits, _)| *bits == w.to_bits()) {
            return Ok(r);
        }
        let r = is_robust(plant, w, settings)?;
        memo.push((w.to_bits(), r));
        Ok(r)
    };
    let mut above = false;
    for &w in &grid[first_above..] {
        if robust(w)? {
            above = true;
            break;
        }
    }
    // `max_bandwidth`'s capped answer once the uncapped maximum is known to exceed the cap.
    let over_cap = |robust: &mut dyn FnMut(f64) -> anyhow::Result<bool>| {
        if robust(cap)? {
            Ok(Some(cap))
        } else {
            Ok(highest_robust_by(robust, lo, cap, settings)?.map(|(w, _)| w))
        }
    };
    if above {
        // The highest robust grid point, and the uncapped maximum (>= it), exceed the cap.
        return over_cap(&mut robust);
    }
    // Nothing above the cap is robust: the uncapped scan's highest robust point is below it
    // (first_above < grid.len(), so it is not the scan's top).
    let mut highest = None;
    for i in (0..first_above).rev() {
        if robust(grid[i])? {
            highest = Some(i);
            break;
        }
    }
    let Some(i) = highest else { return Ok(None) };
    let w = bisect_boundary(&mut robust, grid[i], grid[i + 1], settings)?;
    if w <= cap {
        Ok(Some(w))
    } else {
        over_cap(&mut robust)
    }
}
