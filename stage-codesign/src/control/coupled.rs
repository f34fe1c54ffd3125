//! The coupled, sampled loop: every channel closed at once on the full ZOH plant with the
//! controllers as the FMU runs them (Tustin, optional computation delay), and the criterion the
//! delivered design must meet on it (docs/design-notes.md section 7).
//!
//! The loop is exactly `fmu_stage::model`'s: at tick k the FMU samples y[k] = C x[k], computes
//! u[k] = Cd xc[k] + Dd e[k] (the Tustin direct feedthrough acts in the same tick) and holds
//! u[k] until tick k + 1, while the plant advances by its exact ZOH step
//! (`design_point::plant::discretize_mode`). So x[k+1] = Ad x[k] + Bd u[k], the discrete closed loop
//! of [`closed_loop_matrix`] on [`zoh_plant`] with [`discrete_controller`].

use super::*;

/// Smallest equivalent damping ratio a closed-loop pole may have (before the plant's own
/// damping lowers the bar, see [`damping_margin`]): 0.1 %.
pub const MIN_CLOSED_LOOP_DAMPING: f64 = 1e-3;

/// The margin of the pole check: every discrete closed-loop pole z must have an equivalent
/// continuous pole s = ln(z)/Ts with damping ratio >= this value. It is 0.1 %, or half the least
/// damped flexible mode of the plant when that is lower (a loop cannot add damping to a mode it
/// does not see; it must not take away more than half of it). A loop on the stability boundary
/// (damping 0) always fails.
pub fn damping_margin(plant: &ModalPlant) -> f64 {
    plant
        .omega_rad_s
        .iter()
        .zip(&plant.zeta)
        .filter(|(&w, _)| w > 0.0)
        .map(|(_, &z)| 0.5 * z)
        .fold(MIN_CLOSED_LOOP_DAMPING, f64::min)
}

/// (damping ratio, natural frequency in Hz) of a discrete pole z via s = ln(z)/Ts. A pole at the
/// origin (a pure delay state) counts as damping 1.
pub fn discrete_pole_damping(z: Complex<f64>, dt_s: f64) -> (f64, f64) {
    if z.norm() < 1e-300 {
        return (1.0, 0.0);
    }
    let s = z.ln() / dt_s;
    if s.norm() == 0.0 {
        return (0.0, 0.0);
    }
    pole_damping(s)
}

/// The coupled sampled loop's numbers (control.json `sampled_mimo`, and `before` in
/// `backoff`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SampledMimoReport {
    /// Every discrete closed-loop pole strictly inside the unit circle.
    pub stable: bool,
    /// max |z| of the discrete closed-loop poles.
    pub spectral_radius: f64,
    /// The smallest equivalent damping ratio of the closed-loop poles and its pole's natural
    /// frequency.
    pub min_damping: f64,
    pub min_damping_hz: f64,
    /// The margin `min_damping` must meet ([`damping_margin`]).
    pub damping_margin: f64,
    /// Peak over 0 < w < pi/Ts of sigma_max(S(e^{j w Ts})), S = (I + G K)^-1, and where.
    pub max_sensitivity: f64,
    pub max_sensitivity_hz: f64,
}

impl SampledMimoReport {
    /// Stable with the damping margin and the peak within `bound`.
    pub fn holds(&self, bound: f64) -> bool {
        self.stable && self.min_damping >= self.damping_margin && self.max_sensitivity <= bound
    }

    /// The frequency at which the loop fails the criterion first (unstable pole, under-damped
    /// pole, else the sensitivity peak).
    pub fn critical_hz(&self) -> f64 {
        if !self.stable || self.min_damping < self.damping_margin {
            self.min_damping_hz
        } else {
            self.max_sensitivity_hz
        }
    }

    /// One line: "stable, spectral radius ..., min damping ... at ... Hz, peak ... at ... Hz".
    pub fn describe(&self) -> String {
        format!(
            "{}, spectral radius {:.7}, min damping {:.2e} at {:.1} Hz (margin {:.1e}), peak \
             sigma_max(S) {:.3} at {:.1} Hz",
            if self.stable { "stable" } else { "UNSTABLE" },
            self.spectral_radius,
            self.min_damping,
            self.min_damping_hz,
            self.damping_margin,
            self.max_sensitivity,
            self.max_sensitivity_hz
        )
    }
}

/// G_d(z), n_outputs x n_inputs, of a block-diagonal (modal) discrete plant.
pub(crate) fn modal_discrete_matrix(plant: &StateSpace, z: Complex<f64>) -> DMatrix<Complex<f64>> {
    let (no, ni) = (plant.c.nrows(), plant.b.ncols());
    let mut g = DMatrix::from_element(no, ni, Complex::new(0.0, 0.0));
    for i in 0..plant.a.nrows() / 2 {
        let (p, v) = (2 * i, 2 * i + 1);
        let (a11, a12, a21, a22) = (
            plant.a[(p, p)],
            plant.a[(p, v)],
            plant.a[(v, p)],
            plant.a[(v, v)],
        );
        let (m11, m22) = (z - a11, z - a22);
        let det = m11 * m22 - a12 * a21;
        for col in 0..ni {
            let (b1, b2) = (plant.b[(p, col)], plant.b[(v, col)]);
            if b1 == 0.0 && b2 == 0.0 {
                continue;
            }
            let x1 = (m22 * b1 + b2 * a12) / det;
            let x2 = (m11 * b2 + b1 * a21) / det;
            for row in 0..no {
                g[(row, col)] += x1 * plant.c[(row, p)] + x2 * plant.c[(row, v)];
            }
        }
    }
    g
}

/// The coupled sampled loop assembled: discrete plant and controllers, closed-loop poles.
struct SampledLoop {
    plant_d: StateSpace,
    controllers: Vec<Controller>,
    computation_delay: bool,
    poles: Vec<Complex<f64>>,
    dt_s: f64,
}

impl SampledLoop {
    fn new(
        plant: &ModalPlant,
        controllers: &[Controller],
        settings: &ControlSettings,
    ) -> anyhow::Result<Self> {
        ensure_one_controller_per_channel(plant, controllers)?;
        let dt_s = settings.sample_time_s;
        let plant_d = zoh_plant(plant, dt_s);
        let ctrl_d = discrete_controllers(controllers, settings);
        let poles = eigenvalues(&closed_loop_matrix(&plant_d, &ctrl_d))?;
        Ok(Self {
            plant_d,
            controllers: controllers.to_vec(),
            computation_delay: settings.computation_delay,
            poles,
            dt_s,
        })
    }

    /// (stable, spectral radius, min damping, its pole's frequency in Hz).
    fn pole_summary(&self) -> (bool, f64, f64, f64) {
        let spectral_radius = self.poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
        let (min_damping, min_damping_hz) = self
            .poles
            .iter()
            .map(|&z| discrete_pole_damping(z, self.dt_s))
            .fold(
                (f64::INFINITY, 0.0),
                |best, d| if d.0 < best.0 { d } else { best },
            );
        (
            discrete_stable(&self.poles),
            spectral_radius,
            min_damping,
            min_damping_hz,
        )
    }

    /// I + G(z) K(z) at z = e^{j w Ts}. The Tustin controller's response is the continuous one
    /// at s = (2/Ts)(z - 1)/(z + 1), exactly (times 1/z with the delay): no linear solve per
    /// frequency.
    fn return_difference(&self, w: f64) -> DMatrix<Complex<f64>> {
        let n = self.controllers.len();
        let z = Complex::new(0.0, w * self.dt_s).exp();
        let one = Complex::new(1.0, 0.0);
        let s = (z - one) / (z + one) * (2.0 / self.dt_s);
        let delay = if self.computation_delay { z.inv() } else { one };
        let g = modal_discrete_matrix(&self.plant_d, z);
        let k: Vec<Complex<f64>> = self
            .controllers
            .iter()
            .map(|c| {
                let (re, im) = realization::response(c, (s.re, s.im));
                Complex::new(re, im) * delay
            })
            .collect();
        DMatrix::from_fn(n, n, |i, j| g[(i, j)] * k[j]) + DMatrix::<Complex<f64>>::identity(n, n)
    }

    /// sigma_max(S(e^{j w Ts})), S = (I + G K)^-1.
    fn sigma_max_s(&self, w: f64) -> f64 {
        1.0 / self.return_difference(w).singular_values().min()
    }

    /// sigma_max(S) where it exceeds `floor`, else a value in [sigma_max(S), floor]: the bound
    /// sigma_max(S) <= sqrt(||S||_1 ||S||_inf) of the inverse return difference (one LU) spares
    /// the SVD wherever the loop is far from the bound.
    fn sigma_max_s_above(&self, w: f64, floor: f64) -> f64 {
        let n = self.controllers.len();
        let return_difference = self.return_difference(w);
        if let Some(sens) = return_difference.clone().lu().try_inverse() {
            let col = (0..n)
                .map(|j| (0..n).map(|i| sens[(i, j)].norm()).sum::<f64>())
                .fold(0.0, f64::max);
            let row = (0..n)
                .map(|i| (0..n).map(|j| sens[(i, j)].norm()).sum::<f64>())
                .fold(0.0, f64::max);
            let bound = (col * row).sqrt();
            if bound <= floor {
                return bound;
            }
        }
        1.0 / return_difference.singular_values().min()
    }
}

/// The coupled sampled loop of `plant` with `controllers` (ZOH plant, Tustin controllers,
/// `settings.computation_delay`, sample time `settings.sample_time_s`): poles, margin, peak
/// sigma_max(S). The peak is taken on a log grid from 1e-3 x the lowest bandwidth to Nyquist
/// plus points around every plant resonance and every lightly damped closed-loop pole (where
/// the peaks of S are), each local maximum refined by golden section.
pub fn analyze_sampled_mimo(
    plant: &ModalPlant,
    controllers: &[Controller],
    settings: &ControlSettings,
) -> anyhow::Result<SampledMimoReport> {
    analyze_sampled_mimo_unless_failed(plant, controllers, settings, true)
}

/// [`analyze_sampled_mimo`] with the frequency sweep only when `sweep` and the poles meet the
/// criterion (stable, damping margin kept); without it `max_sensitivity` and its frequency are
/// NaN. A loop whose poles fail does not hold whatever its peak, so the back-off's ranking of
/// failing trials (by spectral radius and damping) needs no sweep.
pub(crate) fn analyze_sampled_mimo_unless_failed(
    plant: &ModalPlant,
    controllers: &[Controller],
    settings: &ControlSettings,
    sweep: bool,
) -> anyhow::Result<SampledMimoReport> {
    let sampled = SampledLoop::new(plant, controllers, settings)?;
    let (stable, spectral_radius, min_damping, min_damping_hz) = sampled.pole_summary();
    let (w_peak, s_peak) = if sweep && stable && min_damping >= damping_margin(plant) {
        let grid = sampled_mimo_grid(plant, controllers, &sampled.poles, settings);
        refined_peak(&|w| sampled.sigma_max_s(w), &grid)
    } else {
        (f64::NAN, f64::NAN)
    };
    Ok(SampledMimoReport {
        stable,
        spectral_radius,
        min_damping,
        min_damping_hz,
        damping_margin: damping_margin(plant),
        max_sensitivity: s_peak,
        max_sensitivity_hz: hz(w_peak),
    })
}

/// `analyze_sampled_mimo(..)?.holds(settings.mimo_max_sensitivity)` (the back-off's test),
/// without the frequency sweep when the poles already fail, stopping at the first grid value
/// above the bound and refining only the local maxima that come near it
/// (`UNREFINED_FRACTION`). A NaN on the grid (a pole on the unit circle) counts as failing.
pub fn sampled_mimo_holds(
    plant: &ModalPlant,
    controllers: &[Controller],
    settings: &ControlSettings,
) -> anyhow::Result<bool> {
    let sampled = SampledLoop::new(plant, controllers, settings)?;
    let (stable, _, min_damping, _) = sampled.pole_summary();
    if !stable || min_damping < damping_margin(plant) {
        return Ok(false);
    }
    let grid = sampled_mimo_grid(plant, controllers, &sampled.poles, settings);
    let floor = UNREFINED_FRACTION * settings.mimo_max_sensitivity;
    Ok(!bracketed_peak_exceeds(
        &|w| sampled.sigma_max_s_above(w, floor),
        &grid,
        settings.mimo_max_sensitivity,
    ))
}

/// Below this fraction of the bound a local grid maximum is not refined: the grid brackets
/// every resonance and lightly damped closed-loop pole at w (1 + k zeta), so a grid point lies
/// within zeta w / 2 of each peak, where a resonance peak has fallen to no less than
/// 1/sqrt(1 + 1/4) = 0.89 of its height.
const UNREFINED_FRACTION: f64 = 0.8;

/// Whether max f exceeds `limit`: any grid value above it decides; local grid maxima above
/// `UNREFINED_FRACTION` x limit are refined by golden section. `f` needs to be exact only above
/// `UNREFINED_FRACTION` x limit (below it an upper bound staying below that level does).
fn bracketed_peak_exceeds(f: &dyn Fn(f64) -> f64, grid: &[f64], limit: f64) -> bool {
    let values: Vec<f64> = grid.iter().map(|&w| f(w)).collect();
    if values.iter().any(|&v| v > limit || v.is_nan()) {
        return true;
    }
    (0..grid.len()).any(|i| {
        is_local_max(&values, i) && values[i] > UNREFINED_FRACTION * limit && {
            let (a, b) = bracket(grid, i);
            golden_section_max(f, a, b).1 > limit
        }
    })
}

/// The controllers as the FMU runs them (Tustin at the sample time, optional delay).
fn discrete_controllers(controllers: &[Controller], settings: &ControlSettings) -> Vec<SisoSs> {
    controllers
        .iter()
        .map(|c| discrete_controller(c, settings.sample_time_s, settings.computation_delay))
        .collect()
}

/// The discrete closed-loop poles of the coupled sampled loop (as [`analyze_sampled_mimo`]).
pub fn sampled_mimo_poles(
    plant: &ModalPlant,
    controllers: &[Controller],
    settings: &ControlSettings,
) -> anyhow::Result<Vec<Complex<f64>>> {
    Ok(SampledLoop::new(plant, controllers, settings)?.poles)
}

/// The frequency grid of the sampled MIMO peak: a log grid (`grid_points_per_decade` / 4) from
/// 1e-3 x the lowest tuned bandwidth to just below Nyquist, w_i (1 + k zeta_i), k = -4..4,
/// around every plant resonance, and w_d (1 + k zeta) around every closed-loop pole of damping
/// below 0.3.
fn sampled_mimo_grid(
    plant: &ModalPlant,
    controllers: &[Controller],
    poles: &[Complex<f64>],
    settings: &ControlSettings,
) -> Vec<f64> {
    let dt = settings.sample_time_s;
    let top = PI / dt * (1.0 - 1e-9);
    let lo_bw = controllers
        .iter()
        .map(tuned_bandwidth_rad_s)
        .fold(f64::INFINITY, f64::min);
    let lo = 1e-3 * lo_bw;
    // A quarter of the channels' density: the peaks of S are at the resonances and the lightly
    // damped closed-loop poles, which the points below bracket; the log grid covers the broad
    // rigid-body peak (refined by golden section).
    let mut grid = log_grid(lo, top, (settings.grid_points_per_decade / 4).max(10));
    let mut around = |w: f64, zeta: f64| {
        let width = zeta.abs().max(1e-5);
        grid.extend(
            (-4..=4)
                .map(|k| w * (1.0 + k as f64 * width))
                .filter(|&p| p > lo && p < top),
        );
    };
    for (&w, &zeta) in plant.omega_rad_s.iter().zip(&plant.zeta) {
        if w > 0.0 {
            around(w, zeta);
        }
    }
    for &z in poles {
        let (zeta, _) = discrete_pole_damping(z, dt);
        let w_d = z.arg().abs() / dt;
        if zeta < 0.3 && w_d > 0.0 {
            around(w_d, zeta);
        }
    }
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    grid
}
