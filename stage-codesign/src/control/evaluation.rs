//! Continuous SISO and MIMO evaluation of the closed loops.

use super::*;

/// Stability and frequency-domain numbers of one loop.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopAnalysis {
    pub stable: bool,
    pub margins: LoopMargins,
    /// Every 0 dB crossing of |L(j w)|, ascending.
    pub crossovers_rad_s: Vec<f64>,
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
        crossovers_rad_s: crossovers(&loop_gain, &grid),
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

/// A square plant and one controller per channel (the diagonal controller of the MIMO loops).
pub(crate) fn ensure_one_controller_per_channel(
    plant: &ModalPlant,
    controllers: &[Controller],
) -> anyhow::Result<()> {
    ensure!(
        controllers.len() == plant.n_inputs() && plant.n_inputs() == plant.n_outputs(),
        "{} controllers for a {}x{} plant",
        controllers.len(),
        plant.n_outputs(),
        plant.n_inputs()
    );
    Ok(())
}

/// MIMO evaluation of the decoupled plant with a diagonal controller.
pub fn analyze_mimo(
    plant: &ModalPlant,
    controllers: &[Controller],
    settings: &ControlSettings,
) -> anyhow::Result<MimoAnalysis> {
    ensure_one_controller_per_channel(plant, controllers)?;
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
pub(crate) fn pole_damping(p: Complex<f64>) -> (f64, f64) {
    (-p.re / p.norm(), hz(p.norm()))
}
