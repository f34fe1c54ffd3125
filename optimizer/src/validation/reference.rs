//! The continuous-time closed-loop reference of a design point and step-response figures.
//!
//! The reference closes every channel at once on the full modal plant (all modes, off-diagonal
//! coupling included) with the continuous controllers `controller::continuous`, builds one state
//! matrix and propagates it exactly with the matrix exponential. The FMU runs the same loop
//! digitally (Tustin controllers, zero-order-hold force commands, exact plant blocks), so the two
//! agree to within the sample-and-hold effect, which shrinks linearly with the sample time.

use anyhow::Result;
use design_point::controller;
use design_point::DesignPoint;
use nalgebra::{Complex, DMatrix, DVector};
use serde::Serialize;

/// Band around the final value that defines the settling time (2 %, the usual servo definition).
pub const SETTLING_BAND: f64 = 0.02;

/// The continuous closed loop x' = A x + B r, with r the channel references (channel units).
///
/// State order: plant modal coordinates q (n_modes), their rates (n_modes), then every channel's
/// controller state in channel order.
#[derive(Debug, Clone)]
pub struct ClosedLoop {
    pub a: DMatrix<f64>,
    /// n_states x n_channels: the response to channel references.
    pub b: DMatrix<f64>,
    /// n_sensors x n_states: sensor readings C q.
    pub sensors: DMatrix<f64>,
    /// n_channels x n_states: decoupled channel positions in physical units, to_physical (T_y C q).
    pub positions: DMatrix<f64>,
    /// Channel coordinate -> physical unit, per channel (references are given in physical units).
    pub to_physical: Vec<f64>,
}

fn matrix(rows: &[Vec<f64>]) -> DMatrix<f64> {
    let n_cols = rows.first().map_or(0, Vec::len);
    DMatrix::from_fn(rows.len(), n_cols, |i, j| rows[i][j])
}

/// First-order Pade approximation of a delay of `delay_s`: (1 - s tau/2)/(1 + s tau/2), as
/// x' = -(2/tau) x + (2/tau) u, y = 2 x - u.
fn pade_delay(delay_s: f64) -> controller::SisoSs {
    let rate = 2.0 / delay_s;
    controller::SisoSs {
        a: vec![vec![-rate]],
        b: vec![rate],
        c: vec![2.0],
        d: -1.0,
    }
}

/// The series connection `second(first(e))` of two SISO systems.
fn series(first: &controller::SisoSs, second: &controller::SisoSs) -> controller::SisoSs {
    let (n1, n2) = (first.order(), second.order());
    let n = n1 + n2;
    let mut a = vec![vec![0.0; n]; n];
    for (row, first_row) in a.iter_mut().zip(&first.a) {
        row[..n1].copy_from_slice(first_row);
    }
    for ((row, second_row), b2) in a[n1..].iter_mut().zip(&second.a).zip(&second.b) {
        for (entry, c1) in row[..n1].iter_mut().zip(&first.c) {
            *entry = b2 * c1;
        }
        row[n1..].copy_from_slice(second_row);
    }
    let b = first
        .b
        .iter()
        .copied()
        .chain(second.b.iter().map(|b2| b2 * first.d))
        .collect();
    let c = first
        .c
        .iter()
        .map(|c1| second.d * c1)
        .chain(second.c.iter().copied())
        .collect();
    controller::SisoSs {
        a,
        b,
        c,
        d: second.d * first.d,
    }
}

impl ClosedLoop {
    /// Closes all channels of `point` on its full modal plant.
    pub fn new(point: &DesignPoint) -> Self {
        Self::with_loop_delay(point, 0.0)
    }

    /// As [`ClosedLoop::new`] with a delay of `delay_s` (first-order Pade) after every
    /// controller: the continuous model of a zero-order hold is a delay of half its period.
    pub fn with_loop_delay(point: &DesignPoint, delay_s: f64) -> Self {
        let nm = point.n_modes();
        let b_modal = matrix(&point.b);
        let c_sensor = matrix(&point.c);
        let t_u = matrix(&point.t_u);
        let t_y = matrix(&point.t_y);
        let ctrls: Vec<controller::SisoSs> = point
            .channels
            .iter()
            .map(|ch| {
                let continuous = controller::continuous(&ch.controller);
                if delay_s > 0.0 {
                    series(&continuous, &pade_delay(delay_s))
                } else {
                    continuous
                }
            })
            .collect();
        let nc_states: usize = ctrls.iter().map(controller::SisoSs::order).sum();
        let n = 2 * nm + nc_states;
        let n_ch = point.n_channels();

        // Controller bank: block-diagonal x_c' = A_c x_c + B_c e, u = C_c x_c + D_c e.
        let mut a_c = DMatrix::zeros(nc_states, nc_states);
        let mut b_c = DMatrix::zeros(nc_states, n_ch);
        let mut c_c = DMatrix::zeros(n_ch, nc_states);
        let mut d_c = DMatrix::zeros(n_ch, n_ch);
        let mut offset = 0;
        for (k, ss) in ctrls.iter().enumerate() {
            for i in 0..ss.order() {
                for j in 0..ss.order() {
                    a_c[(offset + i, offset + j)] = ss.a[i][j];
                }
                b_c[(offset + i, k)] = ss.b[i];
                c_c[(k, offset + i)] = ss.c[i];
            }
            d_c[(k, k)] = ss.d;
            offset += ss.order();
        }

        // Plant: x_p = [q; q'], q'' = -Omega^2 q - 2 Z Omega q' + B f, y = C q.
        let mut a_p = DMatrix::zeros(2 * nm, 2 * nm);
        for (i, m) in point.modes.iter().enumerate() {
            a_p[(i, nm + i)] = 1.0;
            a_p[(nm + i, i)] = -m.omega_rad_s * m.omega_rad_s;
            a_p[(nm + i, nm + i)] = -2.0 * m.zeta * m.omega_rad_s;
        }
        let mut b_p = DMatrix::zeros(2 * nm, point.n_actuators());
        b_p.view_mut((nm, 0), (nm, point.n_actuators()))
            .copy_from(&b_modal);
        let mut c_p = DMatrix::zeros(point.n_sensors(), 2 * nm);
        c_p.view_mut((0, 0), (point.n_sensors(), nm))
            .copy_from(&c_sensor);

        // e = r - T_y y, u = C_c x_c + D_c e, f = T_u u.
        let measured = &t_y * &c_p; // n_ch x 2nm: channel coordinates from the plant state
        let drive = &b_p * &t_u; // 2nm x n_ch: plant input per channel command
        let mut a = DMatrix::zeros(n, n);
        a.view_mut((0, 0), (2 * nm, 2 * nm))
            .copy_from(&(&a_p - &drive * &d_c * &measured));
        a.view_mut((0, 2 * nm), (2 * nm, nc_states))
            .copy_from(&(&drive * &c_c));
        a.view_mut((2 * nm, 0), (nc_states, 2 * nm))
            .copy_from(&(-&b_c * &measured));
        a.view_mut((2 * nm, 2 * nm), (nc_states, nc_states))
            .copy_from(&a_c);
        let mut b = DMatrix::zeros(n, n_ch);
        b.view_mut((0, 0), (2 * nm, n_ch))
            .copy_from(&(&drive * &d_c));
        b.view_mut((2 * nm, 0), (nc_states, n_ch)).copy_from(&b_c);

        let mut sensors = DMatrix::zeros(point.n_sensors(), n);
        sensors
            .view_mut((0, 0), (point.n_sensors(), 2 * nm))
            .copy_from(&c_p);
        let to_physical: Vec<f64> = point.channels.iter().map(|ch| ch.to_physical).collect();
        let mut positions = DMatrix::zeros(n_ch, n);
        positions.view_mut((0, 0), (n_ch, 2 * nm)).copy_from(
            &(DMatrix::from_diagonal(&DVector::from_vec(to_physical.clone())) * &measured),
        );
        ClosedLoop {
            a,
            b,
            sensors,
            positions,
            to_physical,
        }
    }

    pub fn n_states(&self) -> usize {
        self.a.nrows()
    }

    /// Closed-loop poles (eigenvalues of A), rad/s. Balanced first (`control::eigenvalues`): the
    /// controllers' companion forms make A badly scaled, and unbalanced round-off can move a
    /// lightly damped pole across the imaginary axis.
    pub fn poles(&self) -> Result<Vec<Complex<f64>>> {
        stage_codesign::control::eigenvalues(&self.a)
    }

    /// The largest real part of the closed-loop poles (negative = asymptotically stable).
    pub fn spectral_abscissa(&self) -> Result<f64> {
        Ok(self
            .poles()?
            .iter()
            .map(|p| p.re)
            .fold(f64::NEG_INFINITY, f64::max))
    }

    /// Response to a step of `amplitude` (physical units) in the reference of `channel`, applied
    /// at t = 0 from rest, sampled at t = 0, h, ..., n_steps h. Exact: the augmented matrix
    /// exp([[A, B r], [0, 0]] h) propagates the state with the constant reference.
    pub fn step_response(
        &self,
        channel: usize,
        amplitude: f64,
        h_s: f64,
        n_steps: usize,
    ) -> StepResponse {
        let n = self.n_states();
        let reference = amplitude / self.to_physical[channel];
        let mut augmented = DMatrix::zeros(n + 1, n + 1);
        augmented
            .view_mut((0, 0), (n, n))
            .copy_from(&(&self.a * h_s));
        augmented
            .view_mut((0, n), (n, 1))
            .copy_from(&(self.b.column(channel) * (reference * h_s)));
        let phi = augmented.exp();
        let transition = phi.view((0, 0), (n, n)).into_owned();
        let forced = phi.view((0, n), (n, 1)).into_owned();
        let mut x = DVector::zeros(n);
        let mut response = StepResponse {
            time_s: Vec::with_capacity(n_steps + 1),
            positions: Vec::with_capacity(n_steps + 1),
            sensors: Vec::with_capacity(n_steps + 1),
        };
        for k in 0..=n_steps {
            response.time_s.push(k as f64 * h_s);
            response
                .positions
                .push((&self.positions * &x).iter().copied().collect());
            response
                .sensors
                .push((&self.sensors * &x).iter().copied().collect());
            x = &transition * &x + &forced;
        }
        response
    }

    /// Steady-state channel positions (physical units) for a step of `amplitude` in `channel`:
    /// x = -A^-1 B r. `None` when A is singular (then there is no unique steady state).
    pub fn steady_positions(&self, channel: usize, amplitude: f64) -> Option<Vec<f64>> {
        let reference = amplitude / self.to_physical[channel];
        let rhs = -(self.b.column(channel) * reference);
        let x = self.a.clone().lu().solve(&rhs)?;
        Some((&self.positions * x).iter().copied().collect())
    }
}

/// A sampled step response: per time, every channel position (physical) and every sensor.
#[derive(Debug, Clone, PartialEq)]
pub struct StepResponse {
    pub time_s: Vec<f64>,
    pub positions: Vec<Vec<f64>>,
    pub sensors: Vec<Vec<f64>>,
}

/// Classical step-response figures of one signal.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepMetrics {
    pub final_value: f64,
    /// (peak - final) / final, percent (0 when the response never exceeds the final value).
    pub overshoot_percent: f64,
    /// The last time the signal is outside the +-2 % band around the final value; `None` if it
    /// has not settled by the end of the record.
    pub settling_time_s: Option<f64>,
}

/// Overshoot and 2 % settling time of `y(t)` towards `final_value`.
pub fn step_metrics(time_s: &[f64], y: &[f64], final_value: f64) -> StepMetrics {
    let band = SETTLING_BAND * final_value.abs();
    let peak = y
        .iter()
        .map(|v| v * final_value.signum())
        .fold(f64::NEG_INFINITY, f64::max);
    let overshoot_percent = ((peak - final_value.abs()) / final_value.abs() * 100.0).max(0.0);
    let last_outside = y.iter().rposition(|v| (v - final_value).abs() > band);
    let settling_time_s = match last_outside {
        None => Some(0.0),
        Some(i) if i + 1 < y.len() => Some(time_s[i + 1]),
        Some(_) => None,
    };
    StepMetrics {
        final_value,
        overshoot_percent,
        settling_time_s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fixture() -> DesignPoint {
        DesignPoint::from_json(include_str!("../../../tests/fixtures/design-point.json")).unwrap()
    }

    /// position_k(jw) / reference_k(jw) of the assembled closed loop, via (jw I - A) x = B e_k.
    fn closed_loop_response(cl: &ClosedLoop, channel: usize, out: usize, w: f64) -> Complex<f64> {
        let n = cl.n_states();
        let m = DMatrix::from_fn(n, n, |i, j| {
            let diagonal = if i == j {
                Complex::new(0.0, w)
            } else {
                Complex::new(0.0, 0.0)
            };
            diagonal - Complex::new(cl.a[(i, j)], 0.0)
        });
        let rhs = DVector::from_fn(n, |i, _| Complex::new(cl.b[(i, channel)], 0.0));
        let x = m.lu().solve(&rhs).unwrap();
        let y: Complex<f64> = (0..n).map(|i| x[i] * cl.positions[(out, i)]).sum();
        // positions are physical (to_physical * channel coordinate); the reference is in
        // channel units.
        y / cl.to_physical[out]
    }

    #[test]
    fn assembled_loop_equals_the_decoupled_complementary_sensitivity() {
        // Independent reference: with exact decoupling (T_y C = I, B T_u = I) each channel is
        // T_k = G_k C_k / (1 + G_k C_k) with G_k = 1/(s^2 + 2 zeta w s + w^2) and C_k from the
        // controller formula (controller::response), and the channels do not couple.
        // With a loop delay tau, C_k is followed by the Pade factor (1 - s tau/2)/(1 + s tau/2).
        let point = fixture();
        for delay_s in [0.0, 2.5e-5] {
            let cl = ClosedLoop::with_loop_delay(&point, delay_s);
            for (k, ch) in point.channels.iter().enumerate() {
                let mode = &point.modes[ch.mode];
                for w in [3.0, 60.0, 628.3, 2000.0, 2e4] {
                    let (c_re, c_im) = controller::response(&ch.controller, (0.0, w));
                    let pade = Complex::new(1.0, -w * delay_s / 2.0)
                        / Complex::new(1.0, w * delay_s / 2.0);
                    let c = Complex::new(c_re, c_im) * pade;
                    let g = Complex::new(1.0, 0.0)
                        / Complex::new(
                            mode.omega_rad_s * mode.omega_rad_s - w * w,
                            2.0 * mode.zeta * mode.omega_rad_s * w,
                        );
                    let t = g * c / (Complex::new(1.0, 0.0) + g * c);
                    let assembled = closed_loop_response(&cl, k, k, w);
                    assert!(
                        (assembled - t).norm() < 1e-9 * t.norm().max(1e-3),
                        "channel {k}, w {w}: {assembled} vs {t}"
                    );
                    for other in (0..point.n_channels()).filter(|&j| j != k) {
                        assert!(
                            closed_loop_response(&cl, k, other, w).norm() < 1e-9,
                            "coupling {k}->{other}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn fixture_loop_is_stable_and_tracks_steps_without_offset() {
        let point = fixture();
        let cl = ClosedLoop::new(&point);
        // 4 modes x 2 + 4 controllers x 3 states.
        assert_eq!(cl.n_states(), 20);
        let abscissa = cl.spectral_abscissa().unwrap();
        assert!(abscissa < 0.0, "max Re(pole) = {abscissa}");
        // Integral action (wi > 0): unit DC gain, so the steady state equals the step.
        let steady = cl.steady_positions(0, 1e-6).unwrap();
        assert!((steady[0] - 1e-6).abs() < 1e-15);
        let response = cl.step_response(0, 1e-6, 1e-4, 2000);
        let last = response.positions.last().unwrap()[0];
        assert!((last - 1e-6).abs() < 1e-9, "{last}");
    }

    #[test]
    fn matrix_exponential_propagation_is_exact_at_any_spacing() {
        // An exact propagator gives the same samples at common times for any spacing; a
        // numerical integrator would differ by its truncation error.
        let cl = ClosedLoop::new(&fixture());
        let coarse = cl.step_response(1, 1e-5, 2e-4, 50);
        let fine = cl.step_response(1, 1e-5, 1e-5, 1000);
        for (k, p) in coarse.positions.iter().enumerate() {
            let q = &fine.positions[20 * k];
            assert!(
                (p[1] - q[1]).abs() < 1e-12 * 1e-5,
                "t = {}",
                coarse.time_s[k]
            );
        }
    }

    #[test]
    fn step_metrics_match_the_second_order_closed_form() {
        // y = 1 - e^{-z w t} (cos(w_d t) + z/sqrt(1-z^2) sin(w_d t)): overshoot
        // exp(-pi z / sqrt(1 - z^2)) = 16.30 % for z = 0.5 (Ogata, Modern Control Engineering).
        let (z, w) = (0.5_f64, 100.0_f64);
        let wd = w * (1.0 - z * z).sqrt();
        let t: Vec<f64> = (0..20000).map(|k| k as f64 * 1e-5).collect();
        let y: Vec<f64> = t
            .iter()
            .map(|&t| {
                1.0 - (-z * w * t).exp()
                    * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin())
            })
            .collect();
        let m = step_metrics(&t, &y, 1.0);
        assert!(
            (m.overshoot_percent - 16.303).abs() < 0.01,
            "{}",
            m.overshoot_percent
        );
        // 2 % settling: the envelope e^{-z w t}/sqrt(1-z^2) falls below 0.02 at t = 0.0811 s;
        // the oscillation leaves the band for the last time somewhat before that.
        let ts = m.settling_time_s.unwrap();
        assert!(ts > 0.05 && ts <= 0.0812, "{ts}");
    }
}
