//! The reduced modal model (the plant, docs/design-notes.md section 5): retained modes, B and C at the
//! actuator/sensor points, the decoupling T_u = B_c^+ and T_y = C_c^+, and the decoupled plant
//! G(s) = T_y C H(s) B T_u with H = diag(1 / (s^2 + 2 zeta_i omega_i s + omega_i^2)).
//!
//! With as many actuators and sensors as channels the pseudo-inverses are the inverses. With more
//! (over-actuation / over-sensing, the case-2 baseline: four magnet actuators and four sensors for
//! the three rigid DOFs) T_u = B_c^T (B_c B_c^T)^-1 is the minimum-norm force allocation (the
//! smallest sum of squared actuator forces that produces the channel command) and
//! T_y = (C_c^T C_c)^-1 C_c^T the least-squares estimate of the channel coordinates; both keep
//! B_c T_u = I and T_y C_c = I, so the controlled block stays exactly diagonal. With a layout
//! symmetric about x = 0 and y = 0 the rows of T_y and columns of T_u are pure symmetry patterns,
//! so a mode of one symmetry class couples only into the channel of its own class.
//!
//! [`ReducedModel`] is the plain-data result; [`ModalPlant`] is the decoupled plant as a sum of
//! modal terms (inputs = channel commands, outputs = channel coordinates), the form the control
//! stage analyses in frequency and state space.

use crate::shapes::ShapeMatrix;
use anyhow::{bail, ensure, Context};
use design_point::{Channel, Controller, DesignPoint, Mode, Point};
use nalgebra::{Complex, DMatrix};
use stage_fe::{SurfaceMode, SurfaceModes};
use stage_spec::PlacementSettings;

/// How the reduced model is cut from a modal analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedSettings {
    /// Flexible modes retained after the 3 out-of-plane rigid modes (the paper: 10, valid to ~1200 Hz).
    pub n_flexible: usize,
    /// Modal damping ratio of every flexible mode.
    pub zeta_flexible: f64,
    /// Flexible modes controlled by their own channel (n = 1 in both case studies, 0 for baselines).
    pub n_controlled_flexible: usize,
    /// Largest accepted condition number of B_c and C_c (the decoupling must be well posed).
    pub max_condition: f64,
}

impl Default for ReducedSettings {
    fn default() -> Self {
        Self {
            n_flexible: 10,
            zeta_flexible: 0.01,
            n_controlled_flexible: 1,
            max_condition: 1e3,
        }
    }
}

impl ReducedSettings {
    /// The reduced-model settings that match a placement (retained and controlled modes,
    /// damping, decoupling limit), so the plant that is controlled is the one that was placed for.
    pub fn for_placement(placement: &PlacementSettings) -> Self {
        ReducedSettings::default()
            .with_n_flexible(placement.retained_flexible)
            .with_zeta_flexible(placement.zeta)
            .with_n_controlled_flexible(placement.controlled_flexible)
            .with_max_condition(placement.max_condition)
    }

    pub fn with_n_flexible(mut self, n: usize) -> Self {
        self.n_flexible = n;
        self
    }
    pub fn with_zeta_flexible(mut self, zeta: f64) -> Self {
        self.zeta_flexible = zeta;
        self
    }
    pub fn with_n_controlled_flexible(mut self, n: usize) -> Self {
        self.n_controlled_flexible = n;
        self
    }
    pub fn with_max_condition(mut self, limit: f64) -> Self {
        self.max_condition = limit;
        self
    }
}

/// One retained mode.
#[derive(Debug, Clone, PartialEq)]
pub struct RetainedMode {
    pub label: String,
    /// 0 for rigid modes.
    pub omega_rad_s: f64,
    pub zeta: f64,
}

/// One decoupled feedback channel: which mode it controls and its unit conversion.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelInfo {
    /// "z", "theta_x", "theta_y", "q1", ...
    pub name: String,
    /// Index into [`ReducedModel::modes`].
    pub mode: usize,
    /// Channel (modal) coordinate -> physical unit: 1/sqrt(mass) for z, 1/sqrt(Ixx) for theta_x,
    /// 1/sqrt(Iyy) for theta_y, 1 for flexible coordinates.
    pub to_physical: f64,
}

/// The reduced modal plant with its decoupling (plain data).
#[derive(Debug, Clone, PartialEq)]
pub struct ReducedModel {
    /// Rigid modes first, then flexible ascending.
    pub modes: Vec<RetainedMode>,
    /// The controlled set, in channel order.
    pub channels: Vec<ChannelInfo>,
    pub actuators: Vec<Point>,
    pub sensors: Vec<Point>,
    /// n_modes x n_actuators: B[i, a] = phi_i(p_a).
    pub b: DMatrix<f64>,
    /// n_sensors x n_modes: C[s, i] = phi_i(p_s).
    pub c: DMatrix<f64>,
    /// n_actuators x n_channels: B_c^+ (B_c^-1 when square).
    pub t_u: DMatrix<f64>,
    /// n_channels x n_sensors: C_c^+ (C_c^-1 when square).
    pub t_y: DMatrix<f64>,
}

impl ReducedModel {
    /// Cuts the reduced model from a modal analysis: the 3 rigid modes + the first
    /// `settings.n_flexible` flexible modes, B and C at the given points, and the decoupling.
    pub fn from_surface_modes(
        surface: &SurfaceModes,
        actuators: &[Point],
        sensors: &[Point],
        settings: &ReducedSettings,
    ) -> anyhow::Result<Self> {
        ensure!(
            surface.rigid.len() == 3,
            "the reduced model needs the 3 out-of-plane rigid modes (z, theta_x, theta_y), got {}",
            surface.rigid.len()
        );
        ensure!(
            surface.flexible.len() >= settings.n_flexible,
            "the reduced model retains {} flexible modes but the modal analysis has only {}",
            settings.n_flexible,
            surface.flexible.len()
        );
        ensure!(
            settings.n_controlled_flexible <= settings.n_flexible,
            "{} controlled flexible modes requested but only {} retained",
            settings.n_controlled_flexible,
            settings.n_flexible
        );
        ensure!(
            settings.zeta_flexible.is_finite() && settings.zeta_flexible > 0.0,
            "zeta_flexible must be positive, got {}",
            settings.zeta_flexible
        );
        let shapes: Vec<&SurfaceMode> = surface
            .rigid
            .iter()
            .chain(&surface.flexible[..settings.n_flexible])
            .collect();
        let modes = shapes
            .iter()
            .enumerate()
            .map(|(i, m)| RetainedMode {
                label: m.label.clone(),
                omega_rad_s: if i < 3 { 0.0 } else { m.omega_rad_s },
                zeta: if i < 3 { 0.0 } else { settings.zeta_flexible },
            })
            .collect();
        let rigid_scale = [
            1.0 / surface.mass_kg.sqrt(),
            1.0 / surface.ixx_kg_m2.sqrt(),
            1.0 / surface.iyy_kg_m2.sqrt(),
        ];
        let mut channels: Vec<ChannelInfo> = (0..3)
            .map(|i| ChannelInfo {
                name: shapes[i].label.clone(),
                mode: i,
                to_physical: rigid_scale[i],
            })
            .collect();
        channels.extend((0..settings.n_controlled_flexible).map(|k| ChannelInfo {
            name: format!("q{}", k + 1),
            mode: 3 + k,
            to_physical: 1.0,
        }));
        let b = shape_matrix(surface, &shapes, actuators).context("actuator points")?;
        let c = shape_matrix(surface, &shapes, sensors)
            .context("sensor points")?
            .transpose();
        Self::new(
            modes,
            channels,
            actuators.to_vec(),
            sensors.to_vec(),
            b,
            c,
            settings.max_condition,
        )
    }

    /// Builds the model from its modal data (also for analytic plants) and computes the
    /// decoupling; fails when shapes disagree, when there are fewer actuators or sensors than
    /// channels, or when B_c / C_c is rank deficient or worse conditioned than `max_condition`
    /// (sigma_max / sigma_min of the channels x points block).
    pub fn new(
        modes: Vec<RetainedMode>,
        channels: Vec<ChannelInfo>,
        actuators: Vec<Point>,
        sensors: Vec<Point>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        max_condition: f64,
    ) -> anyhow::Result<Self> {
        let (nm, na, ns, nc) = (modes.len(), actuators.len(), sensors.len(), channels.len());
        ensure!(
            b.shape() == (nm, na),
            "B is {:?}, expected {nm} modes x {na} actuators",
            b.shape()
        );
        ensure!(
            c.shape() == (ns, nm),
            "C is {:?}, expected {ns} sensors x {nm} modes",
            c.shape()
        );
        ensure!(
            na >= nc && ns >= nc,
            "decoupling needs at least as many actuators and sensors as channels: {na} actuators, {ns} sensors, {nc} channels"
        );
        ensure!(
            b.iter().chain(c.iter()).all(|v| v.is_finite()),
            "B or C has a non-finite entry (mode shapes must be finite)"
        );
        for (i, m) in modes.iter().enumerate() {
            ensure!(
                m.omega_rad_s.is_finite()
                    && m.omega_rad_s >= 0.0
                    && m.zeta.is_finite()
                    && m.zeta >= 0.0,
                "mode {i} ({}) has omega {} rad/s and zeta {}; both must be finite and >= 0",
                m.label,
                m.omega_rad_s,
                m.zeta
            );
        }
        for ch in &channels {
            ensure!(
                ch.mode < nm,
                "channel {} controls mode {} but there are {nm} modes",
                ch.name,
                ch.mode
            );
        }
        let controlled: Vec<usize> = channels.iter().map(|ch| ch.mode).collect();
        let b_c = b.select_rows(&controlled);
        let c_c = c.select_columns(&controlled);
        let t_u = checked_pseudo_inverse("B_c (actuation)", &b_c, max_condition)?;
        let t_y = checked_pseudo_inverse("C_c (measurement)", &c_c, max_condition)?;
        Ok(Self {
            modes,
            channels,
            actuators,
            sensors,
            b,
            c,
            t_u,
            t_y,
        })
    }

    pub fn n_modes(&self) -> usize {
        self.modes.len()
    }

    pub fn n_channels(&self) -> usize {
        self.channels.len()
    }

    pub fn is_controlled(&self, mode: usize) -> bool {
        self.channels.iter().any(|ch| ch.mode == mode)
    }

    /// The decoupled plant T_y C H(s) B T_u as a sum of modal terms.
    pub fn decoupled_plant(&self) -> ModalPlant {
        ModalPlant {
            omega_rad_s: self.modes.iter().map(|m| m.omega_rad_s).collect(),
            zeta: self.modes.iter().map(|m| m.zeta).collect(),
            input: &self.b * &self.t_u,
            output: &self.t_y * &self.c,
        }
    }

    /// G(s) = T_y C H(s) B T_u, n_channels x n_channels.
    pub fn plant(&self, s: Complex<f64>) -> DMatrix<Complex<f64>> {
        self.decoupled_plant().response(s)
    }

    /// The part of G(s) contributed by the controlled modes: exactly diag(H_c(s)).
    pub fn controlled_plant(&self, s: Complex<f64>) -> DMatrix<Complex<f64>> {
        self.decoupled_plant()
            .response_of_modes(s, |i| self.is_controlled(i))
    }

    /// The part of G(s) contributed by the uncontrolled modes: extra diagonal resonances and all
    /// the cross-coupling.
    pub fn uncontrolled_plant(&self, s: Complex<f64>) -> DMatrix<Complex<f64>> {
        self.decoupled_plant()
            .response_of_modes(s, |i| !self.is_controlled(i))
    }

    /// The diagonal channel plant G_kk(s).
    pub fn channel_plant(&self, k: usize, s: Complex<f64>) -> Complex<f64> {
        self.decoupled_plant().channel(k).response(s)[(0, 0)]
    }

    /// The retained modes in design-point form (labels, frequencies, damping, controlled flags).
    pub fn design_modes(&self) -> Vec<Mode> {
        self.modes
            .iter()
            .enumerate()
            .map(|(i, m)| Mode {
                label: m.label.clone(),
                omega_rad_s: m.omega_rad_s,
                zeta: m.zeta,
                controlled: self.is_controlled(i),
            })
            .collect()
    }

    /// The channels in design-point form, one controller per channel (channel order).
    pub fn design_channels(&self, controllers: &[Controller]) -> anyhow::Result<Vec<Channel>> {
        ensure!(
            controllers.len() == self.n_channels(),
            "{} controllers for {} channels",
            controllers.len(),
            self.n_channels()
        );
        Ok(self
            .channels
            .iter()
            .zip(controllers)
            .map(|(ch, ctrl)| Channel {
                name: ch.name.clone(),
                mode: ch.mode,
                to_physical: ch.to_physical,
                controller: *ctrl,
            })
            .collect())
    }
}

/// A plant as a sum of second-order modal terms:
/// G(s) = sum_i output[:, i] input[i, :] / (s^2 + 2 zeta_i omega_i s + omega_i^2).
#[derive(Debug, Clone, PartialEq)]
pub struct ModalPlant {
    pub omega_rad_s: Vec<f64>,
    pub zeta: Vec<f64>,
    /// n_modes x n_inputs.
    pub input: DMatrix<f64>,
    /// n_outputs x n_modes.
    pub output: DMatrix<f64>,
}

/// A continuous or discrete state-space system (x' = A x + B u or x[k+1] = A x + B u; y = C x).
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    pub a: DMatrix<f64>,
    pub b: DMatrix<f64>,
    pub c: DMatrix<f64>,
}

impl ModalPlant {
    /// The decoupled plant of a design point (the same T_y C H B T_u the FMU simulates).
    pub fn from_design_point(point: &DesignPoint) -> anyhow::Result<Self> {
        point.validate()?;
        let b = rows_to_matrix(&point.b);
        let c = rows_to_matrix(&point.c);
        let t_u = rows_to_matrix(&point.t_u);
        let t_y = rows_to_matrix(&point.t_y);
        Ok(Self {
            omega_rad_s: point.modes.iter().map(|m| m.omega_rad_s).collect(),
            zeta: point.modes.iter().map(|m| m.zeta).collect(),
            input: b * t_u,
            output: t_y * c,
        })
    }

    pub fn n_modes(&self) -> usize {
        self.omega_rad_s.len()
    }

    pub fn n_inputs(&self) -> usize {
        self.input.ncols()
    }

    pub fn n_outputs(&self) -> usize {
        self.output.nrows()
    }

    /// An error naming `user` unless this is a SISO plant (one channel).
    pub fn ensure_siso(&self, user: &str) -> anyhow::Result<()> {
        ensure!(
            self.n_inputs() == 1 && self.n_outputs() == 1,
            "{user} needs a SISO channel plant, got {} outputs x {} inputs",
            self.n_outputs(),
            self.n_inputs()
        );
        Ok(())
    }

    /// G(s), n_outputs x n_inputs.
    pub fn response(&self, s: Complex<f64>) -> DMatrix<Complex<f64>> {
        self.response_of_modes(s, |_| true)
    }

    /// The contribution of the modes selected by `keep` to G(s).
    pub fn response_of_modes(
        &self,
        s: Complex<f64>,
        keep: impl Fn(usize) -> bool,
    ) -> DMatrix<Complex<f64>> {
        let mut g = DMatrix::<Complex<f64>>::zeros(self.n_outputs(), self.n_inputs());
        for i in (0..self.n_modes()).filter(|&i| keep(i)) {
            let h = modal_response(self.omega_rad_s[i], self.zeta[i], s);
            for r in 0..self.n_outputs() {
                let o = self.output[(r, i)];
                for k in 0..self.n_inputs() {
                    g[(r, k)] += h * (o * self.input[(i, k)]);
                }
            }
        }
        g
    }

    /// The diagonal SISO plant G_kk of channel k. Modes whose residue in this channel is
    /// negligible (other controlled modes, zero up to round-off) are dropped, so a rigid mode that
    /// the channel neither drives nor sees leaves no spurious pole at 0 for the stability check.
    pub fn channel(&self, k: usize) -> ModalPlant {
        let residue = |i: usize| self.output[(k, i)] * self.input[(i, k)];
        let largest = (0..self.n_modes())
            .map(|i| residue(i).abs())
            .fold(0.0, f64::max);
        let kept: Vec<usize> = (0..self.n_modes())
            .filter(|&i| residue(i).abs() > 1e-10 * largest)
            .collect();
        ModalPlant {
            omega_rad_s: kept.iter().map(|&i| self.omega_rad_s[i]).collect(),
            zeta: kept.iter().map(|&i| self.zeta[i]).collect(),
            input: DMatrix::from_fn(kept.len(), 1, |r, _| self.input[(kept[r], k)]),
            output: DMatrix::from_fn(1, kept.len(), |_, col| self.output[(k, kept[col])]),
        }
    }

    /// The factor of mode i's position state in [`Self::state_space`]: omega for flexible modes,
    /// 1 for rigid modes.
    pub fn position_scale(&self, i: usize) -> f64 {
        let w = self.omega_rad_s[i];
        if w > 0.0 {
            w
        } else {
            1.0
        }
    }

    /// Continuous state space with two states per mode. Flexible modes use the scaled states
    /// (omega q, q'), so their block [[0, omega], [-omega, -2 zeta omega]] has norm ~omega instead
    /// of omega^2 and the closed-loop eigenvalues stay accurate; rigid modes use (q, q').
    pub fn state_space(&self) -> StateSpace {
        let (n, ni, no) = (self.n_modes(), self.n_inputs(), self.n_outputs());
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        let mut b = DMatrix::zeros(2 * n, ni);
        let mut c = DMatrix::zeros(no, 2 * n);
        for i in 0..n {
            let (w, z) = (self.omega_rad_s[i], self.zeta[i]);
            let (p, v) = (2 * i, 2 * i + 1);
            let position_scale = self.position_scale(i);
            a[(p, v)] = position_scale;
            a[(v, p)] = -w * w / position_scale;
            a[(v, v)] = -2.0 * z * w;
            for k in 0..ni {
                b[(v, k)] = self.input[(i, k)];
            }
            for r in 0..no {
                c[(r, p)] = self.output[(r, i)] / position_scale;
            }
        }
        StateSpace { a, b, c }
    }
}

/// 1 / (s^2 + 2 zeta omega s + omega^2).
pub fn modal_response(omega_rad_s: f64, zeta: f64, s: Complex<f64>) -> Complex<f64> {
    let w = omega_rad_s;
    (s * s + s * (2.0 * zeta * w) + w * w).inv()
}

/// Row-major rows (the design point's layout) -> matrix.
pub fn rows_to_matrix(rows: &[Vec<f64>]) -> DMatrix<f64> {
    let ncols = rows.first().map_or(0, Vec::len);
    DMatrix::from_fn(rows.len(), ncols, |i, j| rows[i][j])
}

/// Matrix -> row-major rows (the design point's layout).
pub fn matrix_to_rows(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    m.row_iter().map(|r| r.iter().copied().collect()).collect()
}

/// `[mode][point]` vertical displacements as a matrix.
fn shape_matrix(
    surface: &SurfaceModes,
    shapes: &[&SurfaceMode],
    points: &[Point],
) -> anyhow::Result<DMatrix<f64>> {
    let rows = surface
        .shape_matrix(shapes, points)
        .map_err(anyhow::Error::msg)?;
    Ok(DMatrix::from_fn(shapes.len(), points.len(), |i, j| {
        rows[i][j]
    }))
}

/// Condition number (2-norm) of a matrix: sigma_max / sigma_min over its min(rows, cols) singular
/// values (infinite if rank deficient).
pub fn condition_number(m: &DMatrix<f64>) -> f64 {
    let sv = m.singular_values();
    let (max, min) = sv.iter().fold((0.0f64, f64::INFINITY), |(hi, lo), &v| {
        (hi.max(v), lo.min(v))
    });
    if min > 0.0 {
        max / min
    } else {
        f64::INFINITY
    }
}

/// The inverse of a square B_c / C_c, the pseudo-inverse of a wide B_c (more actuators than
/// channels: B_c^T (B_c B_c^T)^-1) or a tall C_c (more sensors: (C_c^T C_c)^-1 C_c^T), after the
/// condition check (which also rules out rank deficiency).
fn checked_pseudo_inverse(
    name: &str,
    m: &DMatrix<f64>,
    max_condition: f64,
) -> anyhow::Result<DMatrix<f64>> {
    let cond = condition_number(m);
    if !cond.is_finite() {
        bail!("{name} is singular: the chosen points cannot decouple the controlled modes");
    }
    if cond > max_condition {
        bail!(
            "{name} has condition number {cond:.3e}, above the limit {max_condition:.3e}: the decoupling is ill-posed"
        );
    }
    let (rows, cols) = m.shape();
    let inverse = if rows == cols {
        m.clone().try_inverse()
    } else if rows < cols {
        // Wide (actuation): minimum-norm right inverse.
        (m * m.transpose()).try_inverse().map(|g| m.transpose() * g)
    } else {
        // Tall (measurement): least-squares left inverse.
        (m.transpose() * m).try_inverse().map(|g| g * m.transpose())
    };
    inverse.with_context(|| format!("{name} could not be inverted"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{corner_points, synthetic_model, synthetic_surface};

    #[test]
    fn controlled_block_is_exactly_diagonal() {
        let model = synthetic_model();
        assert_eq!(model.n_channels(), 4);
        for f_hz in [1.0, 37.0, 100.0, 480.0, 2000.0] {
            let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * f_hz);
            let g_c = model.controlled_plant(s);
            for (k, ch) in model.channels.iter().enumerate() {
                // Reference: T_y C_c H_c B_c T_u = H_c (docs/design-notes.md section 5), so the diagonal is
                // the controlled mode's own 1/(s^2 + 2 zeta w s + w^2).
                let m = &model.modes[ch.mode];
                let h = modal_response(m.omega_rad_s, m.zeta, s);
                assert!(
                    (g_c[(k, k)] - h).norm() <= 1e-12 * h.norm(),
                    "f={f_hz} k={k}"
                );
                for j in (0..4).filter(|&j| j != k) {
                    assert!(g_c[(k, j)].norm() <= 1e-12 * h.norm(), "f={f_hz} ({k},{j})");
                }
            }
            // The full plant is the controlled plus uncontrolled parts.
            let g = model.plant(s);
            let sum = &g_c + model.uncontrolled_plant(s);
            assert!((g - &sum).norm() <= 1e-12 * sum.norm());
        }
    }

    #[test]
    fn uncontrolled_modes_couple_the_channels() {
        let model = synthetic_model();
        let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * 500.0);
        let g_u = model.uncontrolled_plant(s);
        let off_diagonal = (0..4)
            .flat_map(|k| (0..4).map(move |j| (k, j)))
            .filter(|(k, j)| k != j)
            .map(|(k, j)| g_u[(k, j)].norm())
            .fold(0.0, f64::max);
        // The 500 Hz mode is not controlled and the points are not on its nodal lines, so it
        // must show up between channels.
        assert!(off_diagonal > 1e-3 * g_u.norm(), "coupling {off_diagonal}");
    }

    #[test]
    fn modal_part_and_state_space_agree_with_the_transfer_function() {
        let model = synthetic_model();
        let plant = model.decoupled_plant();
        let ss = plant.state_space();
        let w = 2.0 * std::f64::consts::PI * 333.0;
        let s = Complex::new(0.0, w);
        let n = ss.a.nrows();
        let a_c = ss.a.map(|v| Complex::new(v, 0.0));
        let resolvent = (DMatrix::<Complex<f64>>::identity(n, n) * s - a_c)
            .try_inverse()
            .unwrap();
        let g_ss =
            ss.c.map(|v| Complex::new(v, 0.0)) * resolvent * ss.b.map(|v| Complex::new(v, 0.0));
        let g = plant.response(s);
        // Reference: C (sI - A)^-1 B equals the sum of modal terms (same plant, two forms).
        assert!((g_ss - &g).norm() <= 1e-9 * g.norm());
        assert_eq!(
            model.design_modes().iter().filter(|m| m.controlled).count(),
            4
        );
        assert!((model.channels[0].to_physical - 1.0).abs() < 1e-15);
    }

    /// The over-actuated, over-sensed case-2 baseline: four actuators and four sensors, three
    /// rigid channels. The pseudo-inverses decouple the controlled block exactly,
    /// T_y C_c H_c B_c T_u = H_c (T_y C_c = I, B_c T_u = I), T_u is the minimum-norm allocation
    /// (orthogonal to the null space of B_c) and T_y the least-squares estimate.
    #[test]
    fn over_actuated_decoupling_is_exact_on_the_rigid_modes() {
        let model = crate::fixtures::over_actuated_model();
        assert_eq!(model.n_channels(), 3);
        assert_eq!((model.t_u.shape(), model.t_y.shape()), ((4, 3), (3, 4)));
        let controlled: Vec<usize> = model.channels.iter().map(|c| c.mode).collect();
        let b_c = model.b.select_rows(&controlled);
        let c_c = model.c.select_columns(&controlled);
        let identity = DMatrix::<f64>::identity(3, 3);
        assert!((&b_c * &model.t_u - &identity).abs().max() < 1e-12);
        assert!((&model.t_y * &c_c - &identity).abs().max() < 1e-12);
        // Minimum norm: T_u lies in the row space of B_c, i.e. every column is orthogonal to the
        // null space of B_c (the force pattern that moves no controlled mode).
        let svd = b_c.transpose().svd(true, false);
        let u = svd.u.unwrap();
        let range = u.columns(0, 3);
        let projector = range * range.transpose();
        assert!((&projector * &model.t_u - &model.t_u).abs().max() < 1e-12);
        for f_hz in [0.5, 20.0, 300.0] {
            let s = Complex::new(0.0, 2.0 * std::f64::consts::PI * f_hz);
            let g_c = model.controlled_plant(s);
            let h = modal_response(0.0, 0.0, s);
            for k in 0..3 {
                for j in 0..3 {
                    let expect = if k == j { h } else { Complex::new(0.0, 0.0) };
                    assert!(
                        (g_c[(k, j)] - expect).norm() <= 1e-12 * h.norm(),
                        "({k},{j})"
                    );
                }
            }
        }
        // Fewer actuators than channels cannot decouple.
        let err = ReducedModel::from_surface_modes(
            &synthetic_surface(),
            &corner_points(0.12, 0.12)[..2],
            &crate::fixtures::skewed_sensors(),
            &ReducedSettings::default()
                .with_n_flexible(5)
                .with_n_controlled_flexible(0),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("at least as many"), "{err}");
    }

    #[test]
    fn singular_decoupling_is_rejected_with_its_reason() {
        let surface = synthetic_surface();
        // All four points on the line y = 0: theta_x is unobservable, B_c is singular.
        let points: Vec<Point> = [-0.12, -0.04, 0.04, 0.12]
            .iter()
            .map(|&x_m| Point { x_m, y_m: 0.0 })
            .collect();
        let err = ReducedModel::from_surface_modes(
            &surface,
            &points,
            &points,
            &ReducedSettings::default().with_n_flexible(5),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("B_c"), "{err}");
        let err = ReducedModel::from_surface_modes(
            &surface,
            &corner_points(0.12, 0.11),
            &corner_points(0.12, 0.11),
            &ReducedSettings::default()
                .with_n_flexible(5)
                .with_max_condition(1.0),
        )
        .unwrap_err()
        .to_string();
        assert!(err.contains("condition number"), "{err}");
    }
}
