//! Exact zero-order-hold discretization of one modal block
//!
//! q'' + 2 zeta w q' + w^2 q = f,   x = [q, q'],   x' = A x + B f,
//! A = [[0, 1], [-w^2, -2 zeta w]],   B = [0, 1],
//!
//! with f held constant over a step dt: x(t + dt) = Phi x(t) + Gamma f, Phi = expm(A dt),
//! Gamma = integral_0^dt expm(A s) ds B.
//!
//! By Cayley-Hamilton expm(A t) = a0(t) I + a1(t) A, where a1 is the impulse response of
//! 1/(s^2 + 2 sigma s + w^2) (sigma = zeta w) and a0 = a1' + 2 sigma a1. With kappa = sigma^2 - w^2
//! and u = kappa t^2:
//!
//! a1(t) = e^(-sigma t) t sh(u),   a0(t) = e^(-sigma t) (ch(u) + sigma t sh(u)),
//!
//! where ch(u) = cosh(sqrt u), sh(u) = sinh(sqrt u)/sqrt u (u > 0, overdamped), cos/sin of
//! sqrt(-u) (u < 0, underdamped) and 1, 1 at u = 0 (critically damped). Both are entire in u, so a
//! short power series covers the neighbourhood of critical damping without a special case. The
//! rigid mode (w = 0) is the double integrator. Gamma = [g1, a1] with g1 = (1 - a0)/w^2, the
//! step response; for small w dt that difference cancels, so g1 comes from its Taylor series there.

/// One exact ZOH step of a modal block: x(t + dt) = phi x(t) + gamma f.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeStep {
    /// expm(A dt), row-major.
    pub phi: [[f64; 2]; 2],
    /// integral_0^dt expm(A s) ds B.
    pub gamma: [f64; 2],
}

impl ModeStep {
    /// Advances `x = [q, q']` by one step with the modal force `f_n` held.
    #[inline]
    pub fn apply(&self, x: [f64; 2], f_n: f64) -> [f64; 2] {
        [
            self.phi[0][0] * x[0] + self.phi[0][1] * x[1] + self.gamma[0] * f_n,
            self.phi[1][0] * x[0] + self.phi[1][1] * x[1] + self.gamma[1] * f_n,
        ]
    }
}

/// Below this value of max(w, sigma) dt, a0, a1 and g1 come from their Taylor series in t
/// (terms shrink at least like 1/k!, so 24 terms are exact to rounding).
const SERIES_LIMIT: f64 = 0.5;
const SERIES_TERMS: usize = 24;

/// Exact discretization of q'' + 2 zeta w q' + w^2 q = f over `dt_s` with f held (ZOH).
/// `omega_rad_s = 0` is a rigid-body mode (double integrator, zeta irrelevant).
/// Inputs are assumed finite with omega, zeta, dt >= 0 (the design point validation ensures it).
pub fn discretize_mode(omega_rad_s: f64, zeta: f64, dt_s: f64) -> ModeStep {
    let w = omega_rad_s;
    let sigma = zeta * w;
    let t = dt_s;
    if w == 0.0 {
        return ModeStep {
            phi: [[1.0, t], [0.0, 1.0]],
            gamma: [0.5 * t * t, t],
        };
    }
    let (a0, a1, g1) = if w.max(sigma) * t < SERIES_LIMIT {
        series(w, sigma, t)
    } else {
        closed_form(w, sigma, t)
    };
    ModeStep {
        phi: [[a0, a1], [-w * w * a1, a0 - 2.0 * sigma * a1]],
        gamma: [g1, a1],
    }
}

/// a0, a1 and g1 = integral of a1 from their derivatives at 0: a1^(k)(0) = m_k with m_0 = 0,
/// m_1 = 1, m_{k+2} = -2 sigma m_{k+1} - w^2 m_k (the impulse response's ODE); a0 = a1' + 2 sigma a1.
fn series(w: f64, sigma: f64, t: f64) -> (f64, f64, f64) {
    let (mut m_prev, mut m) = (0.0_f64, 1.0_f64); // m_{k-1}, m_k at k = 1
    let mut power = t; // t^k / k! at k = 1
    let (mut a1, mut a1_dot, mut g1) = (t, 1.0, 0.5 * t * t); // k = 1 terms of a1, a1', g1
    for k in 1..SERIES_TERMS {
        let m_next = -2.0 * sigma * m - w * w * m_prev;
        // Term k+1: a1 gets m_{k+1} t^{k+1}/(k+1)!, a1' gets m_{k+1} t^k/k!,
        // g1 gets m_{k+1} t^{k+2}/(k+2)!.
        let k1 = (k + 1) as f64;
        a1_dot += m_next * power;
        let power_next = power * t / k1;
        a1 += m_next * power_next;
        g1 += m_next * power_next * t / (k1 + 1.0);
        power = power_next;
        m_prev = m;
        m = m_next;
    }
    (a1_dot + 2.0 * sigma * a1, a1, g1)
}

fn closed_form(w: f64, sigma: f64, t: f64) -> (f64, f64, f64) {
    let kappa = (sigma - w) * (sigma + w);
    let u = kappa * t * t;
    let (a0, a1) = if u > 1.0 {
        // Overdamped: combine the exponentials first so large sigma t cannot overflow cosh.
        let beta = kappa.sqrt();
        let slow = ((beta - sigma) * t).exp();
        let fast = (-(beta + sigma) * t).exp();
        let a1 = (slow - fast) / (2.0 * beta);
        (0.5 * (slow + fast) + sigma * a1, a1)
    } else {
        let decay = (-sigma * t).exp();
        let (ch, sh) = ch_sh(u);
        (decay * (ch + sigma * t * sh), decay * t * sh)
    };
    (a0, a1, (1.0 - a0) / (w * w))
}

/// ch(u) = cosh(sqrt u) and sh(u) = sinh(sqrt u)/sqrt u, continued to u <= 0 by cos/sin.
fn ch_sh(u: f64) -> (f64, f64) {
    if u.abs() < 1.0 {
        // sum u^n/(2n)! and sum u^n/(2n+1)!
        let (mut ch, mut sh) = (1.0, 1.0);
        let (mut term_c, mut term_s) = (1.0, 1.0);
        for n in 1..SERIES_TERMS {
            let nf = n as f64;
            term_c *= u / ((2.0 * nf - 1.0) * (2.0 * nf));
            term_s *= u / ((2.0 * nf) * (2.0 * nf + 1.0));
            ch += term_c;
            sh += term_s;
        }
        (ch, sh)
    } else if u > 0.0 {
        let r = u.sqrt();
        (r.cosh(), r.sinh() / r)
    } else {
        let r = (-u).sqrt();
        (r.cos(), r.sin() / r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3;

    /// Reference: expm of the augmented matrix [[A, B], [0, 0]] dt = [[Phi, Gamma], [0, 1]]
    /// (Van Loan 1978), by nalgebra's Pade scaling-and-squaring `exp`. The state is balanced
    /// first (x~ = [w q, q'], so every entry of A~ is of size w) to keep the reference accurate
    /// for large w^2 dt; for w < 1 the plain matrix is already balanced enough.
    fn reference(w: f64, zeta: f64, dt: f64) -> ModeStep {
        let s = if w < 1.0 { 1.0 } else { w };
        let m = Matrix3::new(0.0, s, 0.0, -w * w / s, -2.0 * zeta * w, 1.0, 0.0, 0.0, 0.0) * dt;
        let e = m.exp();
        ModeStep {
            phi: [[e[(0, 0)], e[(0, 1)] / s], [e[(1, 0)] * s, e[(1, 1)]]],
            gamma: [e[(0, 2)] / s, e[(1, 2)]],
        }
    }

    /// Compares entry by entry, relative to the natural scale of each entry
    /// (phi11, phi22 ~ 1; phi12 ~ dt; phi21 ~ w^2 dt; gamma ~ dt^2, dt), so tiny entries are
    /// judged against the size they would have without damping or oscillation.
    fn assert_close(a: &ModeStep, b: &ModeStep, w: f64, dt: f64, tol: f64, what: &str) {
        let decay_free = 1.0_f64.max(w * dt);
        let scales = [
            (a.phi[0][0], b.phi[0][0], 1.0),
            (a.phi[0][1], b.phi[0][1], dt.min(1.0 / w.max(1e-300))),
            (a.phi[1][0], b.phi[1][0], (w * w * dt).min(w)),
            (a.phi[1][1], b.phi[1][1], 1.0),
            (
                a.gamma[0],
                b.gamma[0],
                (dt * dt).min(1.0 / (w * w).max(1e-300)),
            ),
            (a.gamma[1], b.gamma[1], dt.min(1.0 / w.max(1e-300))),
        ];
        for (i, (x, y, scale)) in scales.into_iter().enumerate() {
            assert!(
                (x - y).abs() <= tol * scale * decay_free,
                "{what}: entry {i}: {x:e} vs {y:e} (scale {scale:e})"
            );
        }
    }

    #[test]
    fn matches_the_matrix_exponential_in_every_damping_regime() {
        // Regimes: undamped, lightly damped (structural modes), near/at/beyond critical,
        // strongly overdamped; step sizes from sub-nanosecond partial steps to many periods.
        let omegas = [
            1e-3,
            1.0,
            2.0 * std::f64::consts::PI * 350.0,
            2.0 * std::f64::consts::PI * 5000.0,
        ];
        let zetas = [0.0, 0.02, 0.7, 0.999_999, 1.0, 1.000_001, 3.0];
        let dts = [1e-10, 5e-5, 1e-3, 0.05];
        for &w in &omegas {
            for &zeta in &zetas {
                for &dt in &dts {
                    let got = discretize_mode(w, zeta, dt);
                    let want = reference(w, zeta, dt);
                    assert_close(
                        &got,
                        &want,
                        w,
                        dt,
                        1e-13,
                        &format!("w={w} zeta={zeta} dt={dt}"),
                    );
                }
            }
        }
    }

    #[test]
    fn series_and_closed_form_agree_at_the_switch() {
        // Both branches evaluated just around max(w, sigma) dt = SERIES_LIMIT.
        for zeta in [0.0_f64, 0.05, 1.0, 2.0] {
            let w = 1000.0;
            let dt = SERIES_LIMIT / (w * zeta.max(1.0));
            let s = series(w, zeta * w, dt);
            let c = closed_form(w, zeta * w, dt);
            assert!((s.0 - c.0).abs() < 1e-14, "a0 zeta={zeta}");
            assert!((s.1 - c.1).abs() < 1e-14 * dt, "a1 zeta={zeta}");
            assert!((s.2 - c.2).abs() < 1e-12 * dt * dt, "g1 zeta={zeta}");
        }
    }

    #[test]
    fn rigid_mode_is_the_double_integrator() {
        // q'' = f: q(t) = q0 + v0 t + f t^2/2, v(t) = v0 + f t (exact).
        let s = discretize_mode(0.0, 0.0, 0.25);
        assert_eq!(s.apply([1.0, 2.0], 4.0), [1.0 + 0.5 + 0.125, 3.0]);
    }

    #[test]
    fn step_response_equals_the_textbook_formula() {
        // Underdamped unit step from rest (e.g. Ogata, Modern Control Engineering, eq. 5-10):
        // q(t) = (1 - e^{-sigma t}(cos wd t + sigma/wd sin wd t)) / w^2, q'(t) = e^{-sigma t} sin(wd t)/wd.
        let (w, zeta) = (2.0 * std::f64::consts::PI * 120.0, 0.03);
        let (sigma, wd) = (zeta * w, w * (1.0 - zeta * zeta).sqrt());
        let dt = 5e-5;
        let step = discretize_mode(w, zeta, dt);
        let mut x = [0.0, 0.0];
        for k in 1..=2000 {
            x = step.apply(x, 1.0);
            let t = k as f64 * dt;
            let e = (-sigma * t).exp();
            let q = (1.0 - e * ((wd * t).cos() + sigma / wd * (wd * t).sin())) / (w * w);
            let v = e * (wd * t).sin() / wd;
            assert!((x[0] - q).abs() < 1e-11 / (w * w), "q at step {k}");
            assert!((x[1] - v).abs() < 1e-11 / w, "q' at step {k}");
        }
    }

    #[test]
    fn two_half_steps_equal_one_step() {
        // Semigroup property expm(A (a+b)) = expm(A a) expm(A b) with the force held throughout;
        // it is what makes a split controller interval match the unsplit one.
        for (w, zeta) in [(0.0, 0.0), (2200.0, 0.02), (800.0, 1.0), (300.0, 4.0)] {
            let (a, b) = (2.1e-5, 2.9e-5);
            let x0 = [1e-6, -3e-4];
            let whole = discretize_mode(w, zeta, a + b).apply(x0, 0.7);
            let split =
                discretize_mode(w, zeta, b).apply(discretize_mode(w, zeta, a).apply(x0, 0.7), 0.7);
            for i in 0..2 {
                assert!(
                    (whole[i] - split[i]).abs() < 1e-14 * (whole[i].abs() + 1e-9),
                    "w={w} entry {i}"
                );
            }
        }
    }
}
