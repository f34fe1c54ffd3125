//! State-space realizations of the channel controller (docs/design-notes.md section 7):
//!
//! C(s) = kp (s + wi)/s * (s/wd + 1) * wlp^2 / (s^2 + 2 zlp wlp s + wlp^2)
//!
//! One place for the realization, so the FMU, the sampled-data analysis and the continuous-time
//! validation all simulate the same controller.

use crate::Controller;

/// A small SISO state-space system x' = A x + B e, u = C x + D e (or its discrete twin).
/// `a` is row-major n x n; `b` and `c` have length n.
#[derive(Debug, Clone, PartialEq)]
pub struct SisoSs {
    pub a: Vec<Vec<f64>>,
    pub b: Vec<f64>,
    pub c: Vec<f64>,
    pub d: f64,
}

impl SisoSs {
    pub fn order(&self) -> usize {
        self.b.len()
    }
}

/// Controllable canonical form of C(s). With `wi_rad_s > 0` the order is 3 (integrator + lowpass);
/// with `wi_rad_s == 0` the integrator cancels and the order is 2, so no uncontrollable pole at 0
/// is left for a closed-loop stability check to trip over.
pub fn continuous(ctrl: &Controller) -> SisoSs {
    let Controller {
        kp,
        wi_rad_s: wi,
        wd_rad_s: wd,
        wlp_rad_s: wlp,
        zlp,
    } = *ctrl;
    let gain = kp * wlp * wlp;
    if wi > 0.0 {
        // num = gain (s + wi)(s/wd + 1) = b2 s^2 + b1 s + b0 ; den = s^3 + 2 zlp wlp s^2 + wlp^2 s.
        let (b2, b1, b0) = (gain / wd, gain * (1.0 + wi / wd), gain * wi);
        let (a2, a1, a0) = (2.0 * zlp * wlp, wlp * wlp, 0.0);
        SisoSs {
            a: vec![
                vec![0.0, 1.0, 0.0],
                vec![0.0, 0.0, 1.0],
                vec![-a0, -a1, -a2],
            ],
            b: vec![0.0, 0.0, 1.0],
            c: vec![b0, b1, b2],
            d: 0.0,
        }
    } else {
        // num = gain (s/wd + 1) ; den = s^2 + 2 zlp wlp s + wlp^2.
        let (b1, b0) = (gain / wd, gain);
        SisoSs {
            a: vec![vec![0.0, 1.0], vec![-wlp * wlp, -2.0 * zlp * wlp]],
            b: vec![0.0, 1.0],
            c: vec![b0, b1],
            d: 0.0,
        }
    }
}

/// C(s) at s = re + j im, straight from the formula (for frequency responses).
pub fn response(ctrl: &Controller, s: (f64, f64)) -> (f64, f64) {
    let c = Complex(s.0, s.1);
    let one = Complex(1.0, 0.0);
    let wlp2 = ctrl.wlp_rad_s * ctrl.wlp_rad_s;
    let pi = (c + Complex(ctrl.wi_rad_s, 0.0)) / c;
    let lead = c.scale(1.0 / ctrl.wd_rad_s) + one;
    let lowpass = Complex(wlp2, 0.0)
        / (c * c + c.scale(2.0 * ctrl.zlp * ctrl.wlp_rad_s) + Complex(wlp2, 0.0));
    let r = (pi * lead * lowpass).scale(ctrl.kp);
    (r.0, r.1)
}

/// Tustin (bilinear) discretization with sample time `dt_s`:
/// Ad = (I - A dt/2)^-1 (I + A dt/2), Bd = (I - A dt/2)^-1 B dt, Cd = C (I - A dt/2)^-1,
/// Dd = D + C (I - A dt/2)^-1 B dt/2. The discrete system maps `e[k] -> u[k]` (direct feedthrough Dd).
pub fn tustin(ss: &SisoSs, dt_s: f64) -> SisoSs {
    let n = ss.order();
    let h = 0.5 * dt_s;
    let minus: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| identity(i, j) - h * ss.a[i][j]).collect())
        .collect();
    let inv = invert(&minus);
    let plus: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| identity(i, j) + h * ss.a[i][j]).collect())
        .collect();
    let a = matmul(&inv, &plus);
    let inv_b: Vec<f64> = (0..n)
        .map(|i| (0..n).map(|j| inv[i][j] * ss.b[j]).sum())
        .collect();
    let c: Vec<f64> = (0..n)
        .map(|j| (0..n).map(|i| ss.c[i] * inv[i][j]).sum())
        .collect();
    let d = ss.d + h * (0..n).map(|i| ss.c[i] * inv_b[i]).sum::<f64>();
    SisoSs {
        a,
        b: inv_b.iter().map(|v| v * dt_s).collect(),
        c,
        d,
    }
}

fn identity(i: usize, j: usize) -> f64 {
    if i == j {
        1.0
    } else {
        0.0
    }
}

fn matmul(x: &[Vec<f64>], y: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = x.len();
    (0..n)
        .map(|i| {
            (0..n)
                .map(|j| (0..n).map(|k| x[i][k] * y[k][j]).sum())
                .collect()
        })
        .collect()
}

/// Gauss-Jordan inverse with partial pivoting of a small, well-conditioned matrix (I - A dt/2).
fn invert(m: &[Vec<f64>]) -> Vec<Vec<f64>> {
    let n = m.len();
    let mut a: Vec<Vec<f64>> = m.to_vec();
    let mut inv: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| identity(i, j)).collect())
        .collect();
    for col in 0..n {
        let pivot = (col..n)
            .max_by(|&p, &q| a[p][col].abs().total_cmp(&a[q][col].abs()))
            .unwrap_or(col);
        a.swap(col, pivot);
        inv.swap(col, pivot);
        let p = a[col][col];
        for j in 0..n {
            a[col][j] /= p;
            inv[col][j] /= p;
        }
        for row in 0..n {
            if row != col {
                let f = a[row][col];
                for j in 0..n {
                    a[row][j] -= f * a[col][j];
                    inv[row][j] -= f * inv[col][j];
                }
            }
        }
    }
    inv
}

#[derive(Clone, Copy)]
struct Complex(f64, f64);

impl Complex {
    fn scale(self, k: f64) -> Self {
        Complex(self.0 * k, self.1 * k)
    }
}

impl std::ops::Add for Complex {
    type Output = Self;
    fn add(self, o: Self) -> Self {
        Complex(self.0 + o.0, self.1 + o.1)
    }
}

impl std::ops::Mul for Complex {
    type Output = Self;
    fn mul(self, o: Self) -> Self {
        Complex(self.0 * o.0 - self.1 * o.1, self.0 * o.1 + self.1 * o.0)
    }
}

impl std::ops::Div for Complex {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        let d = o.0 * o.0 + o.1 * o.1;
        Complex(
            (self.0 * o.0 + self.1 * o.1) / d,
            (self.1 * o.0 - self.0 * o.1) / d,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ctrl(wi: f64) -> Controller {
        Controller {
            kp: 3.0,
            wi_rad_s: wi,
            wd_rad_s: 200.0,
            wlp_rad_s: 2000.0,
            zlp: 0.7,
        }
    }

    /// C (sI - A)^-1 B + D at s = j w, by solving the (complex) linear system explicitly.
    fn ss_response(ss: &SisoSs, w: f64) -> (f64, f64) {
        // Real 2n x 2n form of (jw I - A) x = B.
        let n = ss.order();
        let mut m = vec![vec![0.0; 2 * n]; 2 * n];
        for i in 0..n {
            for j in 0..n {
                m[i][j] = -ss.a[i][j];
                m[n + i][n + j] = -ss.a[i][j];
            }
            m[i][n + i] = -w;
            m[n + i][i] = w;
        }
        let inv = invert(&m);
        let rhs: Vec<f64> =
            ss.b.iter()
                .copied()
                .chain(std::iter::repeat_n(0.0, n))
                .collect();
        let x: Vec<f64> = (0..2 * n)
            .map(|i| (0..2 * n).map(|j| inv[i][j] * rhs[j]).sum())
            .collect();
        let re: f64 = (0..n).map(|i| ss.c[i] * x[i]).sum::<f64>() + ss.d;
        let im: f64 = (0..n).map(|i| ss.c[i] * x[n + i]).sum();
        (re, im)
    }

    #[test]
    fn realization_matches_the_transfer_function() {
        for wi in [0.0, 18.0] {
            let c = ctrl(wi);
            let ss = continuous(&c);
            for w in [1.0, 50.0, 300.0, 2000.0, 1e4] {
                let (r1, i1) = response(&c, (0.0, w));
                let (r2, i2) = ss_response(&ss, w);
                let mag = (r1 * r1 + i1 * i1).sqrt();
                assert!(
                    ((r1 - r2).powi(2) + (i1 - i2).powi(2)).sqrt() < 1e-9 * mag,
                    "w={w}"
                );
            }
        }
    }

    #[test]
    fn tustin_maps_dc_gain_of_the_lowpass_part() {
        // Without the integrator the DC gain is kp: Tustin preserves DC gain exactly
        // (z = 1 <-> s = 0), so Cd(I - Ad)^-1 Bd + Dd must equal kp.
        let c = ctrl(0.0);
        let d = tustin(&continuous(&c), 1e-4);
        let n = d.order();
        let minus: Vec<Vec<f64>> = (0..n)
            .map(|i| (0..n).map(|j| identity(i, j) - d.a[i][j]).collect())
            .collect();
        let inv = invert(&minus);
        let dc: f64 = (0..n)
            .map(|i| d.c[i] * (0..n).map(|j| inv[i][j] * d.b[j]).sum::<f64>())
            .sum::<f64>()
            + d.d;
        assert!((dc - c.kp).abs() < 1e-9 * c.kp);
    }
}
