//! Sampled-data evaluation: ZOH plant, discrete controllers, the sampled loop.

use super::*;

/// Exact zero-order-hold discretization of the modal plant, mode by mode with the FMU's own
/// `design_point::plant::discretize_mode` (the plant the FMU steps), transformed to the scaled states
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
pub(crate) fn siso_response(ss: &SisoSs, z: Complex<f64>) -> Complex<f64> {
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
        modal_discrete_matrix(&plant_d, z)[(0, 0)] * siso_response(&ctrl_d, z)
    };
    Ok(LoopAnalysis {
        stable: discrete_stable(&poles),
        margins: loop_margins(&loop_gain, &grid),
        crossovers_rad_s: crossovers(&loop_gain, &grid),
        poles,
    })
}
