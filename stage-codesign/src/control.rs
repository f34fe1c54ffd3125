//! Control design and evaluation (DESIGN.md section 7, paper eqs. 6-7).
//!
//! Per decoupled channel k one PID + lowpass
//! C_k(s) = K_p (s + w_i)/s (s/w_d + 1) w_lp^2/(s^2 + 2 z_lp w_lp s + w_lp^2)
//! with w_i = alpha^2 w_bw, w_d = alpha w_bw, w_lp = w_bw/alpha and K_p from |G_kk(j w_bw) C_k(j w_bw)| = 1.
//! The realization, frequency response and Tustin discretization are `fmu_stage::controller`'s (the
//! same code the FMU runs).
//!
//! Robustness of a loop = a stable closed loop (eigenvalues of the closed-loop state matrix, never
//! a frequency grid) **and** ||S||_inf <= 2 (grid + golden-section refinement of every local peak).
//! The bandwidth search scans w_bw on a log grid and bisects the upper boundary of the highest
//! feasible grid point (the feasible set need not be an interval: resonances open and close it).
//! Evaluation beyond the paper: all channels closed at once on the coupled plant (MIMO), and the
//! sampled-data loop (Tustin controller, ZOH plant, optional one-sample delay).

use crate::reduced::{ModalPlant, ReducedModel, StateSpace};
use anyhow::{bail, ensure, Context};
use fmu_stage::controller::{self as realization, SisoSs};
use fmu_stage::design_point::{Controller, DesignPoint};
use fmu_stage::plant::discretize_mode;
use nalgebra::{Complex, DMatrix};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// How w_i, w_d and w_lp follow from w_bw.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum TuningRule {
    /// DESIGN.md section 7: w_i = alpha^2 w_bw, w_d = alpha w_bw, w_lp = w_bw/alpha (phase lead
    /// peaks at w_bw).
    Design,
    /// The paper's table taken literally: w_i = w_bw/alpha^2, w_d = w_bw/alpha, w_lp = alpha w_bw
    /// (unstable for every gain; kept to demonstrate why the pole check matters).
    PaperLiteral,
}

/// Settings of the control design and evaluation (defaults = DESIGN.md section 7).
#[derive(Debug, Clone, PartialEq)]
pub struct ControlSettings {
    pub alpha: f64,
    pub zlp: f64,
    pub rule: TuningRule,
    /// Robustness limit on ||S||_inf.
    pub max_sensitivity: f64,
    /// Density of the frequency grid of every frequency response.
    pub grid_points_per_decade: usize,
    /// Range and density of the w_bw scan of the bandwidth search.
    pub bandwidth_min_hz: f64,
    pub bandwidth_max_hz: f64,
    pub bandwidth_scan_per_decade: usize,
    /// Relative width at which the bisection of the feasibility boundary stops.
    pub bandwidth_rel_tol: f64,
    /// Controller sample time of the sampled-data evaluation (the FMU's; default 20 kHz).
    pub sample_time_s: f64,
    /// One sample of computation delay between measurement and actuation.
    pub computation_delay: bool,
    /// Also require the sampled loop (what the FMU runs) to be stable with ||S||_inf <= the limit
    /// during the bandwidth search (the paper's criterion is the continuous loop only).
    pub sampled_robustness: bool,
    /// When the SISO designs give an unstable MIMO loop (cross-coupling through the uncontrolled
    /// modes, which each channel's own plant does not see), scale every channel's bandwidth down
    /// by one common factor until the MIMO loop is stable.
    pub stabilize_mimo: bool,
}

impl Default for ControlSettings {
    fn default() -> Self {
        Self {
            alpha: 0.3,
            zlp: 0.7,
            rule: TuningRule::Design,
            max_sensitivity: 2.0,
            grid_points_per_decade: 200,
            bandwidth_min_hz: 1.0,
            bandwidth_max_hz: 1000.0,
            bandwidth_scan_per_decade: 40,
            bandwidth_rel_tol: 1e-4,
            sample_time_s: stage_fe::settings::DEFAULT_SAMPLE_TIME_S,
            computation_delay: false,
            sampled_robustness: false,
            stabilize_mimo: true,
        }
    }
}

impl ControlSettings {
    pub fn with_alpha(mut self, alpha: f64) -> Self {
        self.alpha = alpha;
        self
    }
    pub fn with_zlp(mut self, zlp: f64) -> Self {
        self.zlp = zlp;
        self
    }
    pub fn with_rule(mut self, rule: TuningRule) -> Self {
        self.rule = rule;
        self
    }
    pub fn with_max_sensitivity(mut self, limit: f64) -> Self {
        self.max_sensitivity = limit;
        self
    }
    pub fn with_grid_points_per_decade(mut self, n: usize) -> Self {
        self.grid_points_per_decade = n;
        self
    }
    pub fn with_bandwidth_range_hz(mut self, min_hz: f64, max_hz: f64) -> Self {
        self.bandwidth_min_hz = min_hz;
        self.bandwidth_max_hz = max_hz;
        self
    }
    pub fn with_bandwidth_scan_per_decade(mut self, n: usize) -> Self {
        self.bandwidth_scan_per_decade = n;
        self
    }
    pub fn with_sample_time_s(mut self, dt_s: f64) -> Self {
        self.sample_time_s = dt_s;
        self
    }
    pub fn with_computation_delay(mut self, delay: bool) -> Self {
        self.computation_delay = delay;
        self
    }
    pub fn with_sampled_robustness(mut self, required: bool) -> Self {
        self.sampled_robustness = required;
        self
    }

    fn check(&self) -> anyhow::Result<()> {
        ensure!(
            self.alpha > 0.0 && self.alpha < 1.0,
            "alpha must be in (0, 1), got {}",
            self.alpha
        );
        ensure!(self.zlp > 0.0, "zlp must be positive, got {}", self.zlp);
        ensure!(
            self.max_sensitivity > 1.0,
            "max_sensitivity must exceed 1, got {}",
            self.max_sensitivity
        );
        ensure!(
            self.grid_points_per_decade >= 10,
            "grid_points_per_decade must be >= 10"
        );
        ensure!(
            self.bandwidth_scan_per_decade >= 2,
            "bandwidth_scan_per_decade must be >= 2"
        );
        ensure!(
            self.bandwidth_min_hz > 0.0 && self.bandwidth_max_hz > self.bandwidth_min_hz,
            "bandwidth range must satisfy 0 < min < max, got [{}, {}] Hz",
            self.bandwidth_min_hz,
            self.bandwidth_max_hz
        );
        ensure!(
            self.sample_time_s.is_finite() && self.sample_time_s > 0.0,
            "sample_time_s must be positive, got {}",
            self.sample_time_s
        );
        Ok(())
    }
}

// ------------------------------------------------------------------------------------------------
// The channel controller
// ------------------------------------------------------------------------------------------------

/// The controller's corner frequencies for bandwidth `w_bw` with unit gain.
pub fn controller_shape(w_bw_rad_s: f64, settings: &ControlSettings) -> Controller {
    let a = settings.alpha;
    let (wi, wd, wlp) = match settings.rule {
        TuningRule::Design => (a * a * w_bw_rad_s, a * w_bw_rad_s, w_bw_rad_s / a),
        TuningRule::PaperLiteral => (w_bw_rad_s / (a * a), w_bw_rad_s / a, a * w_bw_rad_s),
    };
    Controller {
        kp: 1.0,
        wi_rad_s: wi,
        wd_rad_s: wd,
        wlp_rad_s: wlp,
        zlp: settings.zlp,
    }
}

/// The bandwidth a controller was tuned for: w_bw = sqrt(w_d w_lp) under either rule.
pub fn tuned_bandwidth_rad_s(ctrl: &Controller) -> f64 {
    (ctrl.wd_rad_s * ctrl.wlp_rad_s).sqrt()
}

/// C(j w).
pub fn controller_response(ctrl: &Controller, w_rad_s: f64) -> Complex<f64> {
    let (re, im) = realization::response(ctrl, (0.0, w_rad_s));
    Complex::new(re, im)
}

/// The channel controller for a SISO plant: corner frequencies from w_bw, K_p from
/// |G(j w_bw) C(j w_bw)| = 1.
pub fn tune_channel(
    plant: &ModalPlant,
    w_bw_rad_s: f64,
    settings: &ControlSettings,
) -> anyhow::Result<Controller> {
    plant.ensure_siso("tune_channel")?;
    let mut ctrl = controller_shape(w_bw_rad_s, settings);
    let g = plant.response(Complex::new(0.0, w_bw_rad_s))[(0, 0)];
    let loop_magnitude = (g * controller_response(&ctrl, w_bw_rad_s)).norm();
    ensure!(
        loop_magnitude.is_finite() && loop_magnitude > 0.0,
        "the channel plant has no finite non-zero gain at {:.3} Hz (|G C| = {loop_magnitude})",
        w_bw_rad_s / (2.0 * PI)
    );
    ctrl.kp = 1.0 / loop_magnitude;
    Ok(ctrl)
}

// ------------------------------------------------------------------------------------------------
// Loop analysis on a frequency grid
// ------------------------------------------------------------------------------------------------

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
        let left = if i > 0 {
            values[i - 1]
        } else {
            f64::NEG_INFINITY
        };
        let right = values.get(i + 1).copied().unwrap_or(f64::NEG_INFINITY);
        if !(values[i] >= left && values[i] >= right) {
            continue;
        }
        let (a, b) = (grid[i.saturating_sub(1)], grid[(i + 1).min(grid.len() - 1)]);
        let peak = golden_section_max(f, a, b);
        for candidate in [peak, (grid[i], values[i])] {
            if candidate.1 > best.1 {
                best = candidate;
            }
        }
    }
    best
}

fn golden_section_max(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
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
fn bisect_root(f: &dyn Fn(f64) -> f64, a: f64, b: f64) -> f64 {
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

/// An angular frequency in rad/s as Hz.
pub fn hz(w_rad_s: f64) -> f64 {
    w_rad_s / (2.0 * PI)
}

// ------------------------------------------------------------------------------------------------
// Closed-loop poles
// ------------------------------------------------------------------------------------------------

/// State matrix of the plant in negative feedback with one SISO controller per channel
/// (e_k = -y_k, u_k = C_k x_k + D_k e_k). The same algebra holds in continuous and discrete time.
pub fn closed_loop_matrix(plant: &StateSpace, controllers: &[SisoSs]) -> DMatrix<f64> {
    let np = plant.a.nrows();
    let orders: Vec<usize> = controllers.iter().map(SisoSs::order).collect();
    let n = np + orders.iter().sum::<usize>();
    let mut a = DMatrix::zeros(n, n);
    let d = DMatrix::from_diagonal(&nalgebra::DVector::from_iterator(
        controllers.len(),
        controllers.iter().map(|c| c.d),
    ));
    let plant_block = &plant.a - &plant.b * d * &plant.c;
    a.view_mut((0, 0), (np, np)).copy_from(&plant_block);
    let mut offset = np;
    for (k, ctrl) in controllers.iter().enumerate() {
        for i in 0..ctrl.order() {
            for p in 0..np {
                a[(p, offset + i)] += plant.b[(p, k)] * ctrl.c[i];
                a[(offset + i, p)] -= ctrl.b[i] * plant.c[(k, p)];
            }
            for j in 0..ctrl.order() {
                a[(offset + i, offset + j)] = ctrl.a[i][j];
            }
        }
        offset += ctrl.order();
    }
    a
}

/// Eigenvalues of a real matrix (after diagonal balancing, which the badly scaled companion
/// forms of the controllers need for accurate eigenvalues).
pub fn eigenvalues(a: &DMatrix<f64>) -> anyhow::Result<Vec<Complex<f64>>> {
    let balanced = balance(a.clone());
    let schur = nalgebra::linalg::Schur::try_new(balanced, f64::EPSILON, 100_000)
        .context("the closed-loop eigenvalue iteration did not converge")?;
    Ok(schur.complex_eigenvalues().iter().copied().collect())
}

/// Parlett-Reinsch balancing by powers of 2 (Numerical Recipes `balanc`; a diagonal similarity
/// transform, eigenvalues unchanged, round-off of the eigen-solve reduced).
fn balance(mut a: DMatrix<f64>) -> DMatrix<f64> {
    const RADIX: f64 = 2.0;
    let n = a.nrows();
    for _ in 0..200 {
        let mut converged = true;
        for i in 0..n {
            let mut c: f64 = (0..n).filter(|&j| j != i).map(|j| a[(j, i)].abs()).sum();
            let r: f64 = (0..n).filter(|&j| j != i).map(|j| a[(i, j)].abs()).sum();
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            while c < r / RADIX {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            while c > r * RADIX {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                converged = false;
                for j in 0..n {
                    a[(i, j)] /= f;
                    a[(j, i)] *= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    a
}

/// Continuous time: every eigenvalue strictly in the left half plane, by more than the
/// round-off of the balanced eigen-solve (relative to the spectral radius).
fn continuous_stable(poles: &[Complex<f64>]) -> bool {
    let radius = poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
    let tol = 1e-10 * radius.max(1.0);
    poles.iter().all(|p| p.re < -tol)
}

/// Discrete time: every eigenvalue strictly inside the unit circle.
fn discrete_stable(poles: &[Complex<f64>]) -> bool {
    poles.iter().all(|p| p.norm() < 1.0 - 1e-12)
}

// ------------------------------------------------------------------------------------------------
// Continuous SISO and MIMO evaluation
// ------------------------------------------------------------------------------------------------

/// Stability and frequency-domain numbers of one loop.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopAnalysis {
    pub stable: bool,
    pub margins: LoopMargins,
    pub poles: Vec<Complex<f64>>,
}

/// The continuous loop of a SISO channel plant with its controller.
pub fn analyze_channel(
    plant: &ModalPlant,
    ctrl: &Controller,
    settings: &ControlSettings,
) -> anyhow::Result<LoopAnalysis> {
    plant.ensure_siso("analyze_channel")?;
    let a = closed_loop_matrix(&plant.state_space(), &[realization::continuous(ctrl)]);
    let poles = eigenvalues(&a)?;
    let stable = continuous_stable(&poles);
    let grid = frequency_grid(
        plant,
        tuned_bandwidth_rad_s(ctrl),
        None,
        settings.grid_points_per_decade,
    );
    let loop_gain =
        |w: f64| plant.response(Complex::new(0.0, w))[(0, 0)] * controller_response(ctrl, w);
    Ok(LoopAnalysis {
        stable,
        margins: loop_margins(&loop_gain, &grid),
        poles,
    })
}

/// All channels closed at once on the coupled plant.
#[derive(Debug, Clone, PartialEq)]
pub struct MimoAnalysis {
    pub stable: bool,
    /// Peak over frequency of sigma_max(S(j w)), S = (I + G K)^-1.
    pub max_sensitivity: f64,
    pub max_sensitivity_hz: f64,
    pub poles: Vec<Complex<f64>>,
}

/// MIMO evaluation of the decoupled plant with a diagonal controller.
pub fn analyze_mimo(
    plant: &ModalPlant,
    controllers: &[Controller],
    settings: &ControlSettings,
) -> anyhow::Result<MimoAnalysis> {
    ensure!(
        controllers.len() == plant.n_inputs() && plant.n_inputs() == plant.n_outputs(),
        "{} controllers for a {}x{} plant",
        controllers.len(),
        plant.n_outputs(),
        plant.n_inputs()
    );
    let realizations: Vec<SisoSs> = controllers.iter().map(realization::continuous).collect();
    let a = closed_loop_matrix(&plant.state_space(), &realizations);
    let poles = eigenvalues(&a)?;
    let stable = continuous_stable(&poles);
    let bandwidths: Vec<f64> = controllers.iter().map(tuned_bandwidth_rad_s).collect();
    let lo_bw = bandwidths.iter().copied().fold(f64::INFINITY, f64::min);
    let hi_bw = bandwidths.iter().copied().fold(0.0, f64::max);
    let mut grid = frequency_grid(plant, lo_bw, None, settings.grid_points_per_decade);
    grid.extend(frequency_grid(
        plant,
        hi_bw,
        None,
        settings.grid_points_per_decade,
    ));
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    let n = plant.n_inputs();
    let sigma_max_s = |w: f64| {
        let g = plant.response(Complex::new(0.0, w));
        let k: Vec<Complex<f64>> = controllers
            .iter()
            .map(|c| controller_response(c, w))
            .collect();
        let return_difference = DMatrix::from_fn(n, n, |i, j| g[(i, j)] * k[j])
            + DMatrix::<Complex<f64>>::identity(n, n);
        1.0 / return_difference.singular_values().min()
    };
    let (w_peak, s_peak) = refined_peak(&sigma_max_s, &grid);
    Ok(MimoAnalysis {
        stable,
        max_sensitivity: s_peak,
        max_sensitivity_hz: hz(w_peak),
        poles,
    })
}

/// The closed-loop pole that an open-loop mode turns into, followed along the root locus: all
/// controller gains are scaled by kappa from 0 (open loop) to 1 and the eigenvalue nearest the
/// previously tracked one is kept, halving the kappa step whenever the nearest and second-nearest
/// eigenvalues are not clearly apart. (Taking "the closed-loop pole nearest the open-loop pole"
/// directly can pick another channel's pole.) Returns the closed-loop pole (Im >= 0).
pub fn track_closed_loop_mode(
    plant: &StateSpace,
    controllers: &[Controller],
    omega_rad_s: f64,
    zeta: f64,
) -> anyhow::Result<Complex<f64>> {
    let mut current = Complex::new(
        -zeta * omega_rad_s,
        omega_rad_s * (1.0 - zeta * zeta).sqrt(),
    );
    let (mut kappa, mut step) = (0.0f64, 1.0 / 64.0);
    while kappa < 1.0 {
        let next = (kappa + step).min(1.0);
        let scaled: Vec<SisoSs> = controllers
            .iter()
            .map(|c| {
                realization::continuous(&Controller {
                    kp: c.kp * next,
                    ..*c
                })
            })
            .collect();
        let poles = eigenvalues(&closed_loop_matrix(plant, &scaled))?;
        let mut by_distance: Vec<(f64, Complex<f64>)> =
            poles.iter().map(|&p| ((p - current).norm(), p)).collect();
        by_distance.sort_by(|a, b| a.0.total_cmp(&b.0));
        let clear = by_distance.len() < 2 || by_distance[0].0 < 0.5 * by_distance[1].0;
        if clear || step < 1e-7 {
            current = by_distance[0].1;
            kappa = next;
            step = (step * 1.5).min(1.0 / 16.0);
        } else {
            step *= 0.5;
        }
    }
    Ok(Complex::new(current.re, current.im.abs()))
}

/// (damping ratio, natural frequency in Hz) of a pole.
fn pole_damping(p: Complex<f64>) -> (f64, f64) {
    (-p.re / p.norm(), hz(p.norm()))
}

// ------------------------------------------------------------------------------------------------
// Sampled-data evaluation
// ------------------------------------------------------------------------------------------------

/// Exact zero-order-hold discretization of the modal plant, mode by mode with the FMU's own
/// `fmu_stage::plant::discretize_mode` (the plant the FMU steps), transformed to the scaled states
/// (position_scale q, q') of [`ModalPlant::state_space`].
pub fn zoh_plant(plant: &ModalPlant, dt_s: f64) -> StateSpace {
    let continuous = plant.state_space();
    let mut a = DMatrix::zeros(continuous.a.nrows(), continuous.a.ncols());
    let mut b = DMatrix::zeros(continuous.b.nrows(), continuous.b.ncols());
    for i in 0..plant.n_modes() {
        let (p, v) = (2 * i, 2 * i + 1);
        let step = discretize_mode(plant.omega_rad_s[i], plant.zeta[i], dt_s);
        // Scaled position state x1 = scale q: Phi_s = S Phi S^-1, Gamma_s = S Gamma, S = diag(scale, 1).
        let scale = plant.position_scale(i);
        a[(p, p)] = step.phi[0][0];
        a[(p, v)] = scale * step.phi[0][1];
        a[(v, p)] = step.phi[1][0] / scale;
        a[(v, v)] = step.phi[1][1];
        for k in 0..plant.n_inputs() {
            b[(p, k)] = scale * step.gamma[0] * plant.input[(i, k)];
            b[(v, k)] = step.gamma[1] * plant.input[(i, k)];
        }
    }
    StateSpace {
        a,
        b,
        c: continuous.c,
    }
}

/// The controller the FMU runs: Tustin at `dt_s` (the shared realization), optionally followed by
/// one sample of computation delay (an extra state holding last sample's command).
pub fn discrete_controller(ctrl: &Controller, dt_s: f64, computation_delay: bool) -> SisoSs {
    let d = realization::tustin(&realization::continuous(ctrl), dt_s);
    if !computation_delay {
        return d;
    }
    let n = d.order();
    let mut a = vec![vec![0.0; n + 1]; n + 1];
    for (row, source) in a.iter_mut().zip(&d.a) {
        row[..n].copy_from_slice(source);
    }
    a[n][..n].copy_from_slice(&d.c);
    let mut b = d.b.clone();
    b.push(d.d);
    let mut c = vec![0.0; n];
    c.push(1.0);
    SisoSs { a, b, c, d: 0.0 }
}

/// C (z I - A)^-1 B + D of a SISO system at complex z (or s).
fn siso_response(ss: &SisoSs, z: Complex<f64>) -> Complex<f64> {
    let n = ss.order();
    let m = DMatrix::from_fn(n, n, |i, j| {
        let diagonal = if i == j { z } else { Complex::new(0.0, 0.0) };
        diagonal - ss.a[i][j]
    });
    let rhs = nalgebra::DVector::from_iterator(n, ss.b.iter().map(|&v| Complex::new(v, 0.0)));
    let x = m
        .lu()
        .solve(&rhs)
        .unwrap_or_else(|| nalgebra::DVector::from_element(n, Complex::new(f64::NAN, 0.0)));
    ss.c.iter()
        .zip(x.iter())
        .map(|(&c, &x)| x * c)
        .sum::<Complex<f64>>()
        + ss.d
}

/// Output `row`, input `col` of C (z I - A)^-1 B for a block-diagonal (modal) discrete plant.
fn modal_discrete_response(
    plant: &StateSpace,
    row: usize,
    col: usize,
    z: Complex<f64>,
) -> Complex<f64> {
    let mut sum = Complex::new(0.0, 0.0);
    for i in 0..plant.a.nrows() / 2 {
        let (p, v) = (2 * i, 2 * i + 1);
        let (a11, a12, a21, a22) = (
            plant.a[(p, p)],
            plant.a[(p, v)],
            plant.a[(v, p)],
            plant.a[(v, v)],
        );
        let (b1, b2) = (plant.b[(p, col)], plant.b[(v, col)]);
        let (m11, m22) = (z - a11, z - a22);
        let det = m11 * m22 - a12 * a21;
        let x1 = (m22 * b1 + b2 * a12) / det;
        let x2 = (m11 * b2 + b1 * a21) / det;
        sum += x1 * plant.c[(row, p)] + x2 * plant.c[(row, v)];
    }
    sum
}

/// The sampled loop of a SISO channel: Tustin controller (what the FMU runs), ZOH plant, optional
/// one-sample delay; margins on z = e^{j w Ts} up to Nyquist, stability from |z| of the discrete
/// closed-loop eigenvalues.
pub fn analyze_sampled_channel(
    plant: &ModalPlant,
    ctrl: &Controller,
    settings: &ControlSettings,
) -> anyhow::Result<LoopAnalysis> {
    plant.ensure_siso("analyze_sampled_channel")?;
    let dt = settings.sample_time_s;
    let plant_d = zoh_plant(plant, dt);
    let ctrl_d = discrete_controller(ctrl, dt, settings.computation_delay);
    let a = closed_loop_matrix(&plant_d, std::slice::from_ref(&ctrl_d));
    let poles = eigenvalues(&a)?;
    let nyquist = PI / dt;
    let grid = frequency_grid(
        plant,
        tuned_bandwidth_rad_s(ctrl),
        Some(nyquist),
        settings.grid_points_per_decade,
    );
    let loop_gain = |w: f64| {
        let z = Complex::new(0.0, w * dt).exp();
        modal_discrete_response(&plant_d, 0, 0, z) * siso_response(&ctrl_d, z)
    };
    Ok(LoopAnalysis {
        stable: discrete_stable(&poles),
        margins: loop_margins(&loop_gain, &grid),
        poles,
    })
}

/// Stability of the sampled MIMO loop (all channels, coupled ZOH plant).
pub fn sampled_mimo_stable(
    plant: &ModalPlant,
    controllers: &[Controller],
    settings: &ControlSettings,
) -> anyhow::Result<bool> {
    let dt = settings.sample_time_s;
    let realizations: Vec<SisoSs> = controllers
        .iter()
        .map(|c| discrete_controller(c, dt, settings.computation_delay))
        .collect();
    let a = closed_loop_matrix(&zoh_plant(plant, dt), &realizations);
    Ok(discrete_stable(&eigenvalues(&a)?))
}

// ------------------------------------------------------------------------------------------------
// Bandwidth search
// ------------------------------------------------------------------------------------------------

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
fn highest_robust(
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

// ------------------------------------------------------------------------------------------------
// Design and report
// ------------------------------------------------------------------------------------------------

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

fn unit_backoff() -> f64 {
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
struct LoopLayout<'a> {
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
fn mimo_loop_stable(plant: &ModalPlant, controllers: &[Controller]) -> anyhow::Result<bool> {
    let realizations: Vec<SisoSs> = controllers.iter().map(realization::continuous).collect();
    let a = closed_loop_matrix(&plant.state_space(), &realizations);
    Ok(continuous_stable(&eigenvalues(&a)?))
}

/// Smallest back-off tried: below it the design keeps its SISO controllers and reports the MIMO
/// loop unstable.
const MIN_BACKOFF: f64 = 0.02;

/// Retunes every channel at `factor` x its bandwidth, the largest factor (within 1%) at which the
/// MIMO loop is stable; returns the factor (1 when the SISO designs are already stable).
fn mimo_backoff(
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

fn evaluate_loops(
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

#[cfg(test)]
mod tests {
    use super::*;

    const TWO_PI: f64 = 2.0 * PI;

    /// A plant of modal terms residue_i / (s^2 + 2 zeta_i w_i s + w_i^2) on one channel.
    fn siso(terms: &[(f64, f64, f64)]) -> ModalPlant {
        ModalPlant {
            omega_rad_s: terms.iter().map(|t| t.0).collect(),
            zeta: terms.iter().map(|t| t.1).collect(),
            input: DMatrix::from_fn(terms.len(), 1, |i, _| terms[i].2),
            output: DMatrix::from_element(1, terms.len(), 1.0),
        }
    }

    fn rigid_body(mass_kg: f64) -> ModalPlant {
        siso(&[(0.0, 0.0, 1.0 / mass_kg)])
    }

    #[test]
    fn rigid_body_reference_numbers() {
        // DESIGN.md section 7, and by hand: at w = w_bw with alpha = 0.3 the controller factors are
        // |PI| = sqrt(1 + 0.09^2) = 1.00404 (phase -5.14 deg), |lead| = sqrt(1 + (1/0.3)^2) = 3.4801
        // (+73.30 deg), |lowpass| = 11.111/|10.111 + 4.667j| = 0.99778 (-24.77 deg), so
        // K_p = m w_bw^2 / 3.4864 = 0.28683 m w_bw^2 and the phase is -180 - 5.14 + 73.30 - 24.77
        // = -136.61 deg: PM = 43.39 deg. ||S||_inf = 1.6307 at 172.9 Hz (dense 1e5-point scan).
        let mass = 1.0;
        let plant = rigid_body(mass);
        let settings = ControlSettings::default();
        let w_bw = TWO_PI * 100.0;
        let ctrl = tune_channel(&plant, w_bw, &settings).unwrap();
        let kp_ratio = ctrl.kp / (mass * w_bw * w_bw);
        assert!(
            (kp_ratio / 0.2868 - 1.0).abs() < 1e-3,
            "K_p / (m w_bw^2) = {kp_ratio}"
        );
        let a = analyze_channel(&plant, &ctrl, &settings).unwrap();
        assert!(a.stable);
        let m = a.margins;
        assert!((m.phase_margin_deg.unwrap() - 43.4).abs() < 0.05, "{m:?}");
        assert!((m.crossover_hz.unwrap() - 100.0).abs() < 0.05, "{m:?}");
        assert!((m.max_sensitivity - 1.631).abs() < 1e-3, "{m:?}");
        assert!((m.max_sensitivity_hz - 173.0).abs() < 1.0, "{m:?}");
        // Scale invariance of 1/(m s^2) under this rule: the mass only scales K_p.
        let heavy = tune_channel(&rigid_body(7.0), w_bw, &settings).unwrap();
        assert!((heavy.kp / ctrl.kp - 7.0).abs() < 1e-9);
    }

    #[test]
    fn paper_literal_table_is_unstable_despite_a_small_grid_sensitivity() {
        // DESIGN.md section 7: with w_i = w_bw/alpha^2, w_d = w_bw/alpha, w_lp = alpha w_bw the
        // phase at crossover is about -400 deg, so the loop is unstable for every gain; a
        // frequency grid alone does not show it.
        let plant = rigid_body(1.0);
        let settings = ControlSettings::default().with_rule(TuningRule::PaperLiteral);
        let ctrl = tune_channel(&plant, TWO_PI * 100.0, &settings).unwrap();
        let a = analyze_channel(&plant, &ctrl, &settings).unwrap();
        assert!(!a.stable);
        // The grid alone reports a perfect-looking loop (||S|| = 1.00, "phase margin" 136.6 deg,
        // the mirror image of the correct design's 43.4 deg).
        assert!(a.margins.max_sensitivity < 2.0, "{:?}", a.margins);
        assert!(a.poles.iter().any(|p| p.re > 0.0));
        assert!(!is_robust(&plant, TWO_PI * 100.0, &settings).unwrap());
    }

    #[test]
    fn resonance_above_crossover_limits_the_bandwidth_where_hand_calculation_says() {
        // Plant: 1/(m s^2) + r/(s^2 + 2 zeta w_f s + w_f^2), m = 1, r = 10, zeta = 0.01,
        // w_f = 2 pi 2000. Far above w_lp the controller is C(jw) ~ K_p w_lp^2/(w_d j w)
        // = K_p w_bw/(alpha^3 j w) with K_p = 0.2868 m w_bw^2 (rigid body dominates at
        // crossover); at the resonance G ~ r/(j 2 zeta w_f^2), so L(j w_f) ~ -X with
        // X = 0.2868 m r w_bw^3 / (2 zeta alpha^3 w_f^3) on the negative real axis.
        // |S| = 1/|1 - X| <= 2 needs X <= 1/2, i.e.
        // w_bw <= w_f alpha (zeta / (0.2868 m r))^(1/3) = 0.04551 w_f = 91.0 Hz.
        // Corrections (the 11 deg residual phase of C at w_f, the 2% static share of the mode in
        // K_p) move this by < 1.5%.
        let w_f = TWO_PI * 2000.0;
        let plant = siso(&[(0.0, 0.0, 1.0), (w_f, 0.01, 10.0)]);
        let settings = ControlSettings::default();
        let search = max_bandwidth(&plant, TWO_PI * 300.0, &settings).unwrap();
        let limit_hz = search.capped_rad_s.unwrap() / TWO_PI;
        assert!((limit_hz / 91.0 - 1.0).abs() < 0.015, "limit {limit_hz} Hz");
        // Just below the limit the peak of |S| sits at the resonance and is close to 2.
        let ctrl = tune_channel(&plant, 0.999 * search.capped_rad_s.unwrap(), &settings).unwrap();
        let m = analyze_channel(&plant, &ctrl, &settings).unwrap().margins;
        assert!((m.max_sensitivity - 2.0).abs() < 0.01, "{m:?}");
        assert!((m.max_sensitivity_hz / 2000.0 - 1.0).abs() < 0.02, "{m:?}");
        // Without the resonance nothing limits the bandwidth inside the scan range.
        let free = max_bandwidth(&rigid_body(1.0), TWO_PI * 300.0, &settings).unwrap();
        assert!((free.capped_rad_s.unwrap() / (TWO_PI * 300.0) - 1.0).abs() < 1e-12);
        assert!(free.uncapped_at_scan_limit);
    }

    /// Two channels without coupling: channel 0 a rigid body plus an uncontrolled 500 Hz mode,
    /// channel 1 a 38 Hz flexible mode (the paper's case-1 numbers).
    fn uncoupled_pair() -> (ModalPlant, Vec<Controller>) {
        let settings = ControlSettings::default();
        let plant = ModalPlant {
            omega_rad_s: vec![0.0, TWO_PI * 38.0, TWO_PI * 500.0],
            zeta: vec![0.0, 0.01, 0.01],
            input: DMatrix::from_row_slice(3, 2, &[1.0, 0.0, 0.0, 1.0, 0.3, 0.0]),
            output: DMatrix::from_row_slice(2, 3, &[1.0, 0.0, 1.0, 0.0, 1.0, 0.0]),
        };
        let controllers = (0..2)
            .map(|k| tune_channel(&plant.channel(k), TWO_PI * 100.0, &settings).unwrap())
            .collect();
        (plant, controllers)
    }

    #[test]
    fn mimo_equals_siso_without_coupling() {
        // With a diagonal plant sigma_max(S) = max_k |S_k| at every frequency and the closed-loop
        // poles are the union of the channels' poles (block-diagonal closed-loop matrix).
        let settings = ControlSettings::default();
        let (plant, controllers) = uncoupled_pair();
        let mimo = analyze_mimo(&plant, &controllers, &settings).unwrap();
        let siso: Vec<LoopAnalysis> = (0..2)
            .map(|k| analyze_channel(&plant.channel(k), &controllers[k], &settings).unwrap())
            .collect();
        let siso_peak = siso
            .iter()
            .map(|a| a.margins.max_sensitivity)
            .fold(0.0, f64::max);
        assert!(
            (mimo.max_sensitivity / siso_peak - 1.0).abs() < 1e-6,
            "{} vs {siso_peak}",
            mimo.max_sensitivity
        );
        assert!(mimo.stable && siso.iter().all(|a| a.stable));
        assert_eq!(
            mimo.poles.len(),
            siso.iter().map(|a| a.poles.len()).sum::<usize>()
        );
        let (w_f, zeta) = (TWO_PI * 38.0, 0.01);
        let tracked_mimo =
            track_closed_loop_mode(&plant.state_space(), &controllers, w_f, zeta).unwrap();
        let tracked_siso = track_closed_loop_mode(
            &plant.channel(1).state_space(),
            &controllers[1..],
            w_f,
            zeta,
        )
        .unwrap();
        assert!((tracked_mimo - tracked_siso).norm() < 1e-6 * tracked_siso.norm());
        assert!(siso[1]
            .poles
            .iter()
            .any(|p| (p - tracked_siso).norm() < 1e-6 * tracked_siso.norm()));
        // Coupling changes the MIMO answer (the test above can fail).
        let mut coupled = plant.clone();
        coupled.output[(1, 2)] = 0.5;
        let mimo_coupled = analyze_mimo(&coupled, &controllers, &settings).unwrap();
        assert!((mimo_coupled.max_sensitivity / siso_peak - 1.0).abs() > 1e-3);
    }

    #[test]
    fn sampled_loop_converges_to_the_continuous_loop() {
        // A sampled loop differs from the continuous one by the ZOH's half-sample lag
        // (w Ts / 2 rad) and Tustin's frequency warping, both O(w Ts): at 100 Hz crossover that
        // is 18 deg at Ts = 1e-3, 1.8 deg at 1e-4, 0.18 deg at 1e-5, so the errors must shrink
        // about tenfold per step.
        let plant = rigid_body(1.0);
        let base = ControlSettings::default();
        let ctrl = tune_channel(&plant, TWO_PI * 100.0, &base).unwrap();
        let reference = analyze_channel(&plant, &ctrl, &base).unwrap().margins;
        let mut previous = (f64::INFINITY, f64::INFINITY);
        for (dt, tol_s, tol_hz) in [(1e-3, 2.0, 10.0), (1e-4, 0.1, 0.5), (1e-5, 0.01, 0.05)] {
            let s = base.clone().with_sample_time_s(dt);
            let a = analyze_sampled_channel(&plant, &ctrl, &s).unwrap();
            assert!(a.stable, "dt {dt}");
            let ds = (a.margins.max_sensitivity - reference.max_sensitivity).abs();
            let dc = (a.margins.crossover_hz.unwrap() - reference.crossover_hz.unwrap()).abs();
            eprintln!(
                "dt {dt}: dS {ds} dcross {dc} pm {:?}",
                a.margins.phase_margin_deg
            );
            assert!(
                ds < tol_s && dc < tol_hz,
                "dt {dt}: dS {ds}, dcrossover {dc} Hz"
            );
            assert!(
                ds < 0.3 * previous.0 && dc < 0.3 * previous.1,
                "dt {dt} did not converge"
            );
            previous = (ds, dc);
        }
    }

    #[test]
    fn computation_delay_costs_w_c_ts_of_phase() {
        // One sample of delay is z^-1 = e^{-j w Ts}: at the crossover it removes w_c Ts rad of
        // phase margin (w_c moves slightly, hence the 0.1 deg tolerance).
        let plant = rigid_body(1.0);
        let dt = 1e-4;
        let s = ControlSettings::default().with_sample_time_s(dt);
        let ctrl = tune_channel(&plant, TWO_PI * 100.0, &s).unwrap();
        let plain = analyze_sampled_channel(&plant, &ctrl, &s).unwrap().margins;
        let delayed =
            analyze_sampled_channel(&plant, &ctrl, &s.clone().with_computation_delay(true))
                .unwrap()
                .margins;
        let expected = (TWO_PI * plain.crossover_hz.unwrap() * dt).to_degrees();
        let lost = plain.phase_margin_deg.unwrap() - delayed.phase_margin_deg.unwrap();
        assert!(
            (lost - expected).abs() < 0.1,
            "lost {lost} deg, expected {expected}"
        );
    }

    #[test]
    fn zoh_matches_the_closed_form_of_a_rigid_body_and_an_oscillator() {
        // ZOH of 1/s^2: Phi = [[1, T], [0, 1]], Gamma = [T^2/2, T] (Franklin, Powell & Workman,
        // Digital Control, sec. 4.3). For an undamped oscillator in scaled states (w q, q'):
        // Phi = [[cos wT, sin wT], [-sin wT, cos wT]], Gamma = [(1 - cos wT)/w, sin(wT)/w].
        let dt = 1e-3;
        let w = 300.0;
        let plant = ModalPlant {
            omega_rad_s: vec![0.0, w],
            zeta: vec![0.0, 0.0],
            input: DMatrix::from_element(2, 1, 1.0),
            output: DMatrix::from_element(1, 2, 1.0),
        };
        let d = zoh_plant(&plant, dt);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(d.a[(0, 0)], 1.0) && close(d.a[(0, 1)], dt) && close(d.a[(1, 1)], 1.0));
        assert!(close(d.b[(0, 0)], dt * dt / 2.0) && close(d.b[(1, 0)], dt));
        let (c, s) = ((w * dt).cos(), (w * dt).sin());
        assert!(close(d.a[(2, 2)], c) && close(d.a[(2, 3)], s) && close(d.a[(3, 2)], -s));
        assert!(close(d.b[(2, 0)], (1.0 - c) / w) && close(d.b[(3, 0)], s / w));
    }

    #[test]
    fn robust_bandwidths_need_not_form_an_interval() {
        // The same collocated plant with the resonance at 200 Hz: by the hand limit above the
        // loop is robust up to 0.0455 * 200 = 9.1 Hz; far above the mode (w_bw >> w_f) the plant
        // looks like a rigid body of modal mass 1/(1 + r) and the loop is robust again, so the
        // uncapped maximum lies kHz above while the 50 Hz cap gives ~9.1 Hz. Robustness returns
        // only once |L| stays above 1 through the antiresonance at w_f/sqrt(1 + r) = 60.3 Hz,
        // i.e. for w_bw of a few kHz (at 1 and 2 kHz the antiresonance still makes a crossing).
        let plant = siso(&[(0.0, 0.0, 1.0), (TWO_PI * 200.0, 0.01, 10.0)]);
        let settings = ControlSettings::default().with_bandwidth_range_hz(1.0, 10_000.0);
        let search = max_bandwidth(&plant, TWO_PI * 50.0, &settings).unwrap();
        let capped_hz = search.capped_rad_s.unwrap() / TWO_PI;
        assert!(
            (capped_hz / 9.1 - 1.0).abs() < 0.015,
            "capped {capped_hz} Hz"
        );
        assert!(!is_robust(&plant, TWO_PI * 50.0, &settings).unwrap());
        assert!(
            search.uncapped_rad_s.unwrap() / TWO_PI > 2000.0,
            "{search:?}"
        );
        assert!(is_robust(&plant, TWO_PI * 5000.0, &settings).unwrap());
    }

    #[test]
    fn closed_loop_poles_scale_exactly_with_the_bandwidth() {
        // 1/s^2 with this controller family is scale invariant: the closed-loop poles at w_bw are
        // (w_bw / w_ref) times those at w_ref. The controller's canonical realization has
        // coefficients ~ kp w_lp^2 w_i ~ 1e18 at 1 kHz; without (correct) balancing of the
        // closed-loop matrix the eigenvalues were wrong by O(1) there.
        let plant = rigid_body(1.0);
        let settings = ControlSettings::default();
        let poles_at = |f_hz: f64| {
            let ctrl = tune_channel(&plant, TWO_PI * f_hz, &settings).unwrap();
            let mut poles = analyze_channel(&plant, &ctrl, &settings).unwrap().poles;
            poles.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
            poles
        };
        let reference = poles_at(1.0);
        for f_hz in [100.0, 1000.0, 5000.0] {
            for (p, r) in poles_at(f_hz).iter().zip(&reference) {
                let scaled = r * f_hz;
                assert!(
                    (p - scaled).norm() < 1e-8 * scaled.norm(),
                    "{f_hz} Hz: {p} vs {scaled}"
                );
            }
        }
    }

    #[test]
    fn tracked_closed_loop_pole_solves_the_characteristic_equation() {
        // Closed-loop poles are the roots of 1 + G(s) C(s) = 0; check the state-space/root-locus
        // answer against the transfer-function formulas at the complex pole itself.
        let w_f = TWO_PI * 38.0;
        let plant = siso(&[(w_f, 0.01, 1.0)]);
        let settings = ControlSettings::default();
        let ctrl = tune_channel(&plant, TWO_PI * 100.0, &settings).unwrap();
        let p = track_closed_loop_mode(&plant.state_space(), &[ctrl], w_f, 0.01).unwrap();
        let (re, im) = realization::response(&ctrl, (p.re, p.im));
        let l = plant.response(p)[(0, 0)] * Complex::new(re, im);
        assert!((l + 1.0).norm() < 1e-6 * l.norm(), "1 + L(p) = {}", l + 1.0);
        // The mode moves up and gets well damped (0.60 at 83 Hz for this 38 Hz mode under a
        // 100 Hz loop; the paper reports 0.37 for its case 1 without defining the measure).
        let (damping, f_hz) = pole_damping(p);
        assert!(damping > 0.3 && f_hz > 38.0, "{damping} at {f_hz} Hz");
    }

    #[test]
    fn sampled_loop_pieces_match_their_closed_forms() {
        // ZOH equivalent of 1/s^2: G(z) = T^2 (z + 1) / (2 (z - 1)^2) (Franklin, Powell &
        // Workman, Digital Control, table of ZOH equivalents). Tustin maps C(s) to
        // C_d(z) = C(s) at s = (2/T)(z - 1)/(z + 1) exactly; with one sample of delay it is
        // multiplied by z^-1.
        let dt = 2e-4;
        let plant = rigid_body(1.0);
        let plant_d = zoh_plant(&plant, dt);
        let ctrl = tune_channel(&plant, TWO_PI * 100.0, &ControlSettings::default()).unwrap();
        for w in [10.0, 600.0, 4000.0] {
            let z = Complex::new(0.0, w * dt).exp();
            let g = modal_discrete_response(&plant_d, 0, 0, z);
            let g_ref = (z + 1.0) * (dt * dt) / ((z - 1.0) * (z - 1.0) * 2.0);
            assert!(
                (g - g_ref).norm() < 1e-9 * g_ref.norm(),
                "w {w}: {g} vs {g_ref}"
            );
            let s = (z - 1.0) / (z + 1.0) * (2.0 / dt);
            let (re, im) = realization::response(&ctrl, (s.re, s.im));
            let c_ref = Complex::new(re, im);
            let c = siso_response(&discrete_controller(&ctrl, dt, false), z);
            assert!(
                (c - c_ref).norm() < 1e-9 * c_ref.norm(),
                "w {w}: {c} vs {c_ref}"
            );
            let delayed = siso_response(&discrete_controller(&ctrl, dt, true), z);
            assert!((delayed - c_ref / z).norm() < 1e-9 * c_ref.norm());
        }
    }

    #[test]
    fn sensitivity_peak_is_resolved_at_a_lightly_damped_resonance() {
        // Reference: a brute-force scan with 2e5 points across the resonance band. The refined
        // peak must match it to 1e-6; a plain 50-points-per-decade grid misses part of the zeta = 0.01
        // peak (the assert on `plain` shows the refinement is doing the work).
        let w_f = TWO_PI * 2003.0;
        let plant = siso(&[(0.0, 0.0, 1.0), (w_f, 0.01, 10.0)]);
        let ctrl = tune_channel(&plant, TWO_PI * 90.0, &ControlSettings::default()).unwrap();
        let sensitivity = |w: f64| {
            let l = plant.response(Complex::new(0.0, w))[(0, 0)] * controller_response(&ctrl, w);
            1.0 / (l + 1.0).norm()
        };
        let brute = (0..200_000)
            .map(|i| sensitivity(w_f * (0.9 + 0.2 * i as f64 / 200_000.0)))
            .fold(0.0, f64::max);
        let grid = frequency_grid(&plant, TWO_PI * 90.0, None, 200);
        let (_, refined) = refined_peak(&sensitivity, &grid);
        assert!((refined / brute - 1.0).abs() < 1e-6, "{refined} vs {brute}");
        let plain = log_grid(TWO_PI * 0.09, TWO_PI * 9000.0, 50)
            .into_iter()
            .map(sensitivity)
            .fold(0.0, f64::max);
        assert!(plain < 0.99 * brute, "plain grid {plain} vs {brute}");
    }
}

#[cfg(test)]
mod mimo_backoff_tests {
    use super::*;

    const TWO_PI: f64 = 2.0 * PI;
    /// Cross-coupling modes: 300 Hz, 2% damping, residue relative to the rigid body's 1/m.
    const FLEX_HZ: f64 = 300.0;
    const FLEX_ZETA: f64 = 0.02;
    const CROSS_RESIDUE: f64 = 1.5;

    /// Two channels, each a unit-mass rigid body, coupled only through two flexible modes: one
    /// driven by input 1 and seen by output 2, the other driven by input 2 and seen by output 1.
    /// Each channel's own (diagonal) plant is the bare rigid body, so the SISO designs do not see
    /// the coupling: G = [[P, F], [F, P]] with P = 1/s^2, F = r / (s^2 + 2 zeta w s + w^2).
    fn cross_coupled_plant() -> ModalPlant {
        let w = TWO_PI * FLEX_HZ;
        ModalPlant {
            omega_rad_s: vec![0.0, 0.0, w, w],
            zeta: vec![0.0, 0.0, FLEX_ZETA, FLEX_ZETA],
            input: DMatrix::from_row_slice(
                4,
                2,
                &[1.0, 0.0, 0.0, 1.0, CROSS_RESIDUE, 0.0, 0.0, CROSS_RESIDUE],
            ),
            output: DMatrix::from_row_slice(2, 4, &[1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 1.0, 0.0]),
        }
    }

    /// The SISO plant P + sign F: with the same controller C on both channels, the MIMO loop of
    /// [[P, F], [F, P]] is stable exactly when the SISO loops of C (P + F) and C (P - F) both are
    /// (the eigenvectors [1, 1] and [1, -1] decouple it). This is the reference.
    fn eigen_channel(sign: f64) -> ModalPlant {
        let w = TWO_PI * FLEX_HZ;
        ModalPlant {
            omega_rad_s: vec![0.0, w],
            zeta: vec![0.0, FLEX_ZETA],
            input: DMatrix::from_row_slice(2, 1, &[1.0, sign * CROSS_RESIDUE]),
            output: DMatrix::from_row_slice(1, 2, &[1.0, 1.0]),
        }
    }

    fn reference_stable(ctrl: &Controller, settings: &ControlSettings) -> bool {
        [1.0, -1.0].iter().all(|&sign| {
            analyze_channel(&eigen_channel(sign), ctrl, settings)
                .unwrap()
                .stable
        })
    }

    #[test]
    fn backoff_finds_the_largest_stable_common_factor() {
        let settings = ControlSettings::default();
        let plant = cross_coupled_plant();
        let target_rad_s = TWO_PI * 100.0;
        let mut controllers: Vec<Controller> = (0..2)
            .map(|k| tune_channel(&plant.channel(k), target_rad_s, &settings).unwrap())
            .collect();
        // Each channel alone is a rigid body tuned at 100 Hz: stable with the textbook margins.
        for (k, ctrl) in controllers.iter().enumerate() {
            assert!(
                analyze_channel(&plant.channel(k), ctrl, &settings)
                    .unwrap()
                    .stable
            );
        }
        // The coupled loop is not, by the MIMO poles and by the eigen-channel reference.
        assert!(!mimo_loop_stable(&plant, &controllers).unwrap());
        assert!(!reference_stable(&controllers[0], &settings));

        let factor = mimo_backoff(&plant, &mut controllers, &settings).unwrap();
        println!("back-off factor {factor}");
        assert!(factor > MIN_BACKOFF && factor < 1.0, "factor {factor}");
        assert!(mimo_loop_stable(&plant, &controllers).unwrap());
        for ctrl in &controllers {
            let w = tuned_bandwidth_rad_s(ctrl);
            assert!((w / (factor * target_rad_s) - 1.0).abs() < 1e-9, "{w}");
            assert!(reference_stable(ctrl, &settings));
        }
        // Largest within the search's 1%: 2% more bandwidth is unstable by the reference.
        let above =
            tune_channel(&plant.channel(0), 1.02 * factor * target_rad_s, &settings).unwrap();
        assert!(!reference_stable(&above, &settings));
    }

    #[test]
    fn stable_siso_designs_are_left_alone() {
        let settings = ControlSettings::default();
        let mut plant = cross_coupled_plant();
        plant.input[(2, 0)] = 0.05;
        plant.input[(3, 1)] = 0.05;
        let mut controllers: Vec<Controller> = (0..2)
            .map(|k| tune_channel(&plant.channel(k), TWO_PI * 100.0, &settings).unwrap())
            .collect();
        let before = controllers.clone();
        assert_eq!(
            mimo_backoff(&plant, &mut controllers, &settings).unwrap(),
            1.0
        );
        assert_eq!(controllers, before);
    }
}
