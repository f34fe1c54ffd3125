//! The coupled, sampled loop: every channel closed at once on the full ZOH plant with the
//! controllers as the FMU runs them (Tustin, optional computation delay), and the criterion the
//! delivered design must meet on it (DESIGN.md section 7).
//!
//! The loop is exactly `fmu_stage::model`'s: at tick k the FMU samples y[k] = C x[k], computes
//! u[k] = Cd xc[k] + Dd e[k] (the Tustin direct feedthrough acts in the same tick) and holds
//! u[k] until tick k + 1, while the plant advances by its exact ZOH step
//! (`fmu_stage::plant::discretize_mode`). So x[k+1] = Ad x[k] + Bd u[k], the discrete closed loop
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

/// The coupled sampled loop of `plant` with `controllers` (ZOH plant, Tustin controllers,
/// `settings.computation_delay`, sample time `settings.sample_time_s`): poles, margin, peak
/// sigma_max(S). The peak is taken on the union of the channels' analysis grids up to Nyquist
/// plus points around every lightly damped closed-loop pole (where the peaks of S are), each
/// local maximum refined by golden section.
pub fn analyze_sampled_mimo(
    plant: &ModalPlant,
    controllers: &[Controller],
    settings: &ControlSettings,
) -> anyhow::Result<SampledMimoReport> {
    ensure!(
        controllers.len() == plant.n_inputs() && plant.n_inputs() == plant.n_outputs(),
        "{} controllers for a {}x{} plant",
        controllers.len(),
        plant.n_outputs(),
        plant.n_inputs()
    );
    let dt = settings.sample_time_s;
    let plant_d = zoh_plant(plant, dt);
    let ctrl_d = discrete_controllers(controllers, settings);
    let poles = eigenvalues(&closed_loop_matrix(&plant_d, &ctrl_d))?;
    let spectral_radius = poles.iter().map(|p| p.norm()).fold(0.0, f64::max);
    let (min_damping, min_damping_hz) = poles
        .iter()
        .map(|&z| discrete_pole_damping(z, dt))
        .fold((f64::INFINITY, 0.0), |best, d| if d.0 < best.0 { d } else { best });
    let nyquist = PI / dt;
    let grid = sampled_mimo_grid(plant, controllers, &poles, settings);
    let n = plant.n_inputs();
    let sigma_max_s = |w: f64| {
        let z = Complex::new(0.0, w * dt).exp();
        let g = modal_discrete_matrix(&plant_d, z);
        let k: Vec<Complex<f64>> = ctrl_d.iter().map(|c| siso_response(c, z)).collect();
        let return_difference = DMatrix::from_fn(n, n, |i, j| g[(i, j)] * k[j])
            + DMatrix::<Complex<f64>>::identity(n, n);
        1.0 / return_difference.singular_values().min()
    };
    let (w_peak, s_peak) = refined_peak(&sigma_max_s, &grid);
    debug_assert!(w_peak < nyquist);
    Ok(SampledMimoReport {
        stable: discrete_stable(&poles),
        spectral_radius,
        min_damping,
        min_damping_hz,
        damping_margin: damping_margin(plant),
        max_sensitivity: s_peak,
        max_sensitivity_hz: hz(w_peak),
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
    let plant_d = zoh_plant(plant, settings.sample_time_s);
    eigenvalues(&closed_loop_matrix(&plant_d, &discrete_controllers(controllers, settings)))
}

/// The frequency grid of the sampled MIMO peak: every channel's analysis grid (below Nyquist)
/// and w_d (1 + k zeta), k = -4..4, around every closed-loop pole of damping below 0.3.
fn sampled_mimo_grid(
    plant: &ModalPlant,
    controllers: &[Controller],
    poles: &[Complex<f64>],
    settings: &ControlSettings,
) -> Vec<f64> {
    let dt = settings.sample_time_s;
    let nyquist = PI / dt;
    let mut grid = Vec::new();
    for ctrl in controllers {
        grid.extend(frequency_grid(
            plant,
            tuned_bandwidth_rad_s(ctrl),
            Some(nyquist),
            settings.grid_points_per_decade,
        ));
    }
    for &z in poles {
        let (zeta, _) = discrete_pole_damping(z, dt);
        let w_d = z.arg().abs() / dt;
        if zeta < 0.3 && w_d > 0.0 {
            let width = zeta.abs().max(1e-5);
            grid.extend(
                (-4..=4)
                    .map(|k| w_d * (1.0 + k as f64 * width))
                    .filter(|&w| w > 0.0 && w < nyquist * (1.0 - 1e-9)),
            );
        }
    }
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    grid
}
