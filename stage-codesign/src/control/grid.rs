//! Loop analysis on a frequency grid: grids, refined peaks, margins, loop responses.

use super::*;

/// Frequency-domain numbers of one loop gain L(j w).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LoopMargins {
    /// The lowest 0 dB crossing of |L| from above (the bandwidth as measured).
    pub crossover_hz: Option<f64>,
    /// 180 deg - |arg L| at the 0 dB crossings (the smallest over all of them).
    pub phase_margin_deg: Option<f64>,
    /// -20 log10 |L| at the -180 deg crossings with |L| < 1 (the smallest; None = infinite).
    pub gain_margin_db: Option<f64>,
    /// max_w 1/|1 + L(j w)| and where it occurs.
    pub max_sensitivity: f64,
    pub max_sensitivity_hz: f64,
}

/// Log-spaced grid from `lo` to `hi` with `per_decade` points per decade (both ends included).
pub fn log_grid(lo: f64, hi: f64, per_decade: usize) -> Vec<f64> {
    let n = ((hi / lo).log10() * per_decade as f64).ceil().max(1.0) as usize + 1;
    (0..n)
        .map(|i| lo * (hi / lo).powf(i as f64 / (n - 1) as f64))
        .collect()
}

/// The analysis grid of a loop: three decades below w_bw to two above (or 3x the highest mode),
/// capped at `upper_rad_s` (the Nyquist frequency of a sampled loop), plus points at
/// omega_i (1 + k zeta_i), k = -4..4, around every resonance so lightly damped peaks are bracketed.
pub fn frequency_grid(
    plant: &ModalPlant,
    w_bw_rad_s: f64,
    upper_rad_s: Option<f64>,
    per_decade: usize,
) -> Vec<f64> {
    let highest_mode = plant.omega_rad_s.iter().copied().fold(0.0, f64::max);
    let lo = 1e-3 * w_bw_rad_s;
    let mut hi = (1e2 * w_bw_rad_s).max(3.0 * highest_mode);
    if let Some(upper) = upper_rad_s {
        hi = hi.min(upper * (1.0 - 1e-9));
    }
    let mut grid = log_grid(lo, hi, per_decade);
    for (&w, &z) in plant.omega_rad_s.iter().zip(&plant.zeta) {
        if w > 0.0 {
            let width = z.max(1e-4);
            grid.extend(
                (-4..=4)
                    .map(|k| w * (1.0 + k as f64 * width))
                    .filter(|&p| p > lo && p < hi),
            );
        }
    }
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    grid
}

/// Maximum of `f` over the grid, each local maximum refined by golden-section search (in log w)
/// inside its neighbouring grid interval. Returns (w, f(w)).
pub fn refined_peak(f: &dyn Fn(f64) -> f64, grid: &[f64]) -> (f64, f64) {
    let values: Vec<f64> = grid.iter().map(|&w| f(w)).collect();
    let mut best = (grid[0], values[0]);
    for i in 0..grid.len() {
        if !is_local_max(&values, i) {
            continue;
        }
        let (a, b) = bracket(grid, i);
        let peak = golden_section_max(f, a, b);
        for candidate in [peak, (grid[i], values[i])] {
            if candidate.1 > best.1 {
                best = candidate;
            }
        }
    }
    best
}

/// `refined_peak(f, grid).1 > limit`, the same answer, stopping at the first grid value or
/// refined peak above the limit (the refined peak is the largest of `f(grid[0])`, the local
/// grid maxima and their refinements, so any of them above the limit decides it).
pub fn refined_peak_exceeds(f: &dyn Fn(f64) -> f64, grid: &[f64], limit: f64) -> bool {
    let values: Vec<f64> = grid.iter().map(|&w| f(w)).collect();
    if values[0].is_nan() {
        // refined_peak starts from a NaN it never replaces: never above the limit.
        return refined_peak(f, grid).1 > limit;
    }
    let local_max = |i: usize| is_local_max(&values, i);
    if values[0] > limit || (0..grid.len()).any(|i| local_max(i) && values[i] > limit) {
        return true;
    }
    (0..grid.len()).filter(|&i| local_max(i)).any(|i| {
        let (a, b) = bracket(grid, i);
        golden_section_max(f, a, b).1 > limit
    })
}

/// Whether grid value `i` is a local maximum: at least both neighbours (an end: its one
/// neighbour). A NaN never is one, nor is a value next to a NaN.
pub(crate) fn is_local_max(values: &[f64], i: usize) -> bool {
    let left = if i > 0 {
        values[i - 1]
    } else {
        f64::NEG_INFINITY
    };
    let right = values.get(i + 1).copied().unwrap_or(f64::NEG_INFINITY);
    values[i] >= left && values[i] >= right
}

/// The grid interval around point `i` (its neighbours; an end: itself and its one neighbour) in
/// which a local maximum at `i` is refined.
pub(crate) fn bracket(grid: &[f64], i: usize) -> (f64, f64) {
    (grid[i.saturating_sub(1)], grid[(i + 1).min(grid.len() - 1)])
}

pub(crate) fn golden_section_max(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let g = (5f64.sqrt() - 1.0) / 2.0;
    let (mut lo, mut hi) = (a.ln(), b.ln());
    let mut x1 = hi - g * (hi - lo);
    let mut x2 = lo + g * (hi - lo);
    let (mut f1, mut f2) = (f(x1.exp()), f(x2.exp()));
    for _ in 0..60 {
        if hi - lo < 1e-12 {
            break;
        }
        if f1 < f2 {
            lo = x1;
            x1 = x2;
            f1 = f2;
            x2 = lo + g * (hi - lo);
            f2 = f(x2.exp());
        } else {
            hi = x2;
            x2 = x1;
            f2 = f1;
            x1 = hi - g * (hi - lo);
            f1 = f(x1.exp());
        }
    }
    if f1 > f2 {
        (x1.exp(), f1)
    } else {
        (x2.exp(), f2)
    }
}

/// A root of `f` between a and b (sign change), by bisection in log w.
pub(crate) fn bisect_root(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let (mut lo, mut hi) = (a.ln(), b.ln());
    let f_lo_positive = f(a) > 0.0;
    for _ in 0..100 {
        if hi - lo < 1e-13 {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if (f(mid.exp()) > 0.0) == f_lo_positive {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    (0.5 * (lo + hi)).exp()
}

/// Frequency responses of one SISO loop: loop gain L = G C, sensitivity S = 1/(1 + L) and
/// complementary sensitivity T = L/(1 + L) at the grid frequencies.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopResponse {
    pub f_hz: Vec<f64>,
    pub l: Vec<Complex<f64>>,
    pub s: Vec<Complex<f64>>,
    pub t: Vec<Complex<f64>>,
}

/// L, S and T of a SISO channel plant with its controller on `grid_rad_s` (e.g. a
/// [`frequency_grid`]).
pub fn loop_response(plant: &ModalPlant, ctrl: &Controller, grid_rad_s: &[f64]) -> LoopResponse {
    let l: Vec<Complex<f64>> = grid_rad_s
        .iter()
        .map(|&w| plant.response(Complex::new(0.0, w))[(0, 0)] * controller_response(ctrl, w))
        .collect();
    let s: Vec<Complex<f64>> = l.iter().map(|v| (v + 1.0).inv()).collect();
    let t = l.iter().zip(&s).map(|(l, s)| l * s).collect();
    LoopResponse {
        f_hz: grid_rad_s.iter().copied().map(hz).collect(),
        l,
        s,
        t,
    }
}

/// Crossover, phase and gain margins, and ||S||_inf of a loop gain on a grid.
pub fn loop_margins(loop_gain: &dyn Fn(f64) -> Complex<f64>, grid: &[f64]) -> LoopMargins {
    let l: Vec<Complex<f64>> = grid.iter().map(|&w| loop_gain(w)).collect();
    let magnitude_minus_one = |w: f64| loop_gain(w).norm() - 1.0;
    let imaginary = |w: f64| loop_gain(w).im;
    let mut crossover: Option<f64> = None;
    let mut phase_margin: Option<f64> = None;
    let mut gain_margin: Option<f64> = None;
    for i in 0..grid.len() - 1 {
        // Sign tests with "> 0" on both ends, so a root that falls exactly on a grid point is
        // found once, in the interval it ends.
        let (above0, above1) = (l[i].norm() > 1.0, l[i + 1].norm() > 1.0);
        if above0 != above1 {
            let w = bisect_root(&magnitude_minus_one, grid[i], grid[i + 1]);
            let pm = 180.0 - loop_gain(w).arg().abs().to_degrees();
            phase_margin = Some(phase_margin.map_or(pm, |p: f64| p.min(pm)));
            if above0 && crossover.is_none() {
                crossover = Some(w);
            }
        }
        let crosses_negative_axis =
            (l[i].im > 0.0) != (l[i + 1].im > 0.0) && (l[i].re < 0.0 || l[i + 1].re < 0.0);
        if crosses_negative_axis {
            let w = bisect_root(&imaginary, grid[i], grid[i + 1]);
            let lw = loop_gain(w);
            if lw.re < 0.0 && lw.norm() < 1.0 {
                let gm = -20.0 * lw.norm().log10();
                gain_margin = Some(gain_margin.map_or(gm, |g: f64| g.min(gm)));
            }
        }
    }
    let sensitivity = |w: f64| 1.0 / (Complex::new(1.0, 0.0) + loop_gain(w)).norm();
    let (w_peak, s_peak) = refined_peak(&sensitivity, grid);
    LoopMargins {
        crossover_hz: crossover.map(hz),
        phase_margin_deg: phase_margin,
        gain_margin_db: gain_margin,
        max_sensitivity: s_peak,
        max_sensitivity_hz: hz(w_peak),
    }
}

/// Every 0 dB crossing of |L| on the grid (either direction), each bisected, ascending.
pub fn crossovers(loop_gain: &dyn Fn(f64) -> Complex<f64>, grid: &[f64]) -> Vec<f64> {
    let above: Vec<bool> = grid.iter().map(|&w| loop_gain(w).norm() > 1.0).collect();
    let magnitude_minus_one = |w: f64| loop_gain(w).norm() - 1.0;
    (0..grid.len().saturating_sub(1))
        .filter(|&i| above[i] != above[i + 1])
        .map(|i| bisect_root(&magnitude_minus_one, grid[i], grid[i + 1]))
        .collect()
}

/// An angular frequency in rad/s as Hz.
pub fn hz(w_rad_s: f64) -> f64 {
    w_rad_s / (2.0 * PI)
}
