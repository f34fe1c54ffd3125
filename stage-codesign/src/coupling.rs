//! How the uncontrolled flexible modes enter the decoupled channels, and the mirror-symmetry class
//! of a mode (which, with a layout symmetric about x = 0 and y = 0, decides the one channel it can
//! enter).
//!
//! The coupling of mode m into channel i is |(T_y C)_i,m (B T_u)_m,i|: the mode's residue in the
//! channel's decoupled plant relative to the rigid mode's (1). Divided by omega_m^2 it is the
//! loop gain at the resonance for a given controller, so the uncontrolled mode with the largest
//! coupling / omega_m^2 is the one that limits the channel's bandwidth.

use crate::reduced::ReducedModel;
use serde::{Deserialize, Serialize};
use stage_fe::SymmetryClass;
use stage_fe::{SurfaceMode, SurfaceModes};
use std::collections::BTreeMap;

/// One uncontrolled flexible mode's weight in one channel.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LimitingMode {
    pub label: String,
    pub hz: f64,
    /// |(T_y C)_i,m (B T_u)_m,i|: the mode's weight in the channel's decoupled plant relative to
    /// the rigid mode's (1).
    pub coupling: f64,
}

/// Per channel: every uncontrolled mode's coupling (mode order), and the limiting one.
pub type ChannelCouplings = (
    BTreeMap<String, Vec<LimitingMode>>,
    BTreeMap<String, LimitingMode>,
);

/// Per decoupled channel: the coupling of every uncontrolled flexible mode (in mode order) and the
/// one with the largest coupling / omega^2, the mode that limits the channel's bandwidth.
pub fn flexible_coupling(model: &ReducedModel) -> ChannelCouplings {
    let output = &model.t_y * &model.c; // channels x modes
    let input = &model.b * &model.t_u; // modes x channels
    let uncontrolled: Vec<usize> = (0..model.modes.len())
        .filter(|&m| model.modes[m].omega_rad_s > 0.0 && !model.is_controlled(m))
        .collect();
    let mut all = BTreeMap::new();
    let mut limiting = BTreeMap::new();
    for (i, channel) in model.channels.iter().enumerate() {
        let modes: Vec<LimitingMode> = uncontrolled
            .iter()
            .map(|&m| LimitingMode {
                label: model.modes[m].label.clone(),
                hz: model.modes[m].omega_rad_s / (2.0 * std::f64::consts::PI),
                coupling: (output[(i, m)] * input[(m, i)]).abs(),
            })
            .collect();
        if let Some(worst) = modes
            .iter()
            .max_by(|a, b| (a.coupling / (a.hz * a.hz)).total_cmp(&(b.coupling / (b.hz * b.hz))))
        {
            limiting.insert(channel.name.clone(), worst.clone());
        }
        all.insert(channel.name.clone(), modes);
    }
    (all, limiting)
}

/// The mirror-symmetry class of a mode: its `symmetry` field when the analysis set it (the
/// quarter-model path), else read from its shape when the surface grid is mirror symmetric about
/// x = 0 and y = 0 (w(-x, y) = +-w(x, y) and w(x, -y) = +-w(x, y) to 1e-6 of max |w|); `None`
/// when neither applies (an asymmetric grid, or a shape of no definite parity).
pub fn mode_class(surface: &SurfaceModes, mode: &SurfaceMode) -> Option<SymmetryClass> {
    if let Some(class) = mode.symmetry {
        return Some(class);
    }
    let (nx, ny) = (surface.nx(), surface.ny());
    let mirrored = |lines: &[f64]| {
        let span = lines.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1e-300);
        (0..lines.len()).all(|i| (lines[i] + lines[lines.len() - 1 - i]).abs() <= 1e-9 * span)
    };
    if mode.w.len() != nx * ny || !mirrored(&surface.x_m) || !mirrored(&surface.y_m) {
        return None;
    }
    let scale = mode.w.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    if scale == 0.0 {
        return None;
    }
    let w = |ix: usize, iy: usize| mode.w[iy * nx + ix];
    let parity = |mirror: &dyn Fn(usize, usize) -> f64| -> Option<bool> {
        let (mut even, mut odd) = (0.0f64, 0.0f64);
        for iy in 0..ny {
            for ix in 0..nx {
                let (a, b) = (w(ix, iy), mirror(ix, iy));
                even = even.max((a - b).abs());
                odd = odd.max((a + b).abs());
            }
        }
        let tol = 1e-6 * scale;
        match (even <= tol, odd <= tol) {
            (true, false) => Some(false),
            (false, true) => Some(true),
            _ => None,
        }
    };
    let odd_in_x = parity(&|ix, iy| w(nx - 1 - ix, iy))?;
    let odd_in_y = parity(&|ix, iy| w(ix, ny - 1 - iy))?;
    Some(SymmetryClass::from_parity(odd_in_x, odd_in_y))
}

/// The symmetry class of each retained mode of a reduced model cut from `surface` (rigid modes,
/// then flexible ones, as in [`ReducedModel::modes`]), matched by label.
pub fn model_classes(surface: &SurfaceModes, model: &ReducedModel) -> Vec<Option<SymmetryClass>> {
    model
        .modes
        .iter()
        .map(|m| {
            surface
                .rigid
                .iter()
                .chain(&surface.flexible)
                .find(|s| s.label == m.label)
                .and_then(|s| mode_class(surface, s))
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{corner_points, plate_modes};
    use crate::reduced::ReducedSettings;
    use design_point::Point;

    fn over_actuated(sensors: &[Point]) -> (SurfaceModes, ReducedModel) {
        let surface = plate_modes(21, 0.3, 1.0, 0.0);
        let model = ReducedModel::from_surface_modes(
            &surface,
            &corner_points(0.12, 0.12),
            sensors,
            &ReducedSettings::default()
                .with_n_flexible(10)
                .with_n_controlled_flexible(0),
        )
        .unwrap();
        (surface, model)
    }

    #[test]
    fn detected_classes_match_the_rigid_modes_and_the_shapes() {
        let surface = plate_modes(21, 0.3, 1.0, 0.0);
        let classes: Vec<_> = surface
            .rigid
            .iter()
            .map(|m| mode_class(&surface, m))
            .collect();
        // z is SS, theta_x (w = y) SA, theta_y (w = -x) AS (stage_fe::SymmetryClass).
        assert_eq!(
            classes,
            [
                Some(SymmetryClass::SS),
                Some(SymmetryClass::SA),
                Some(SymmetryClass::AS)
            ]
        );
        // The twist X_1(x) X_1(y) is odd in both; the saddle X_2(x) - X_2(y) even in both.
        assert_eq!(
            mode_class(&surface, &surface.flexible[0]),
            Some(SymmetryClass::AA)
        );
        assert_eq!(
            mode_class(&surface, &surface.flexible[1]),
            Some(SymmetryClass::SS)
        );
        // A skewed plate has no definite parity; a set field wins over detection.
        let skewed = plate_modes(21, 0.3, 1.0, 0.2);
        assert_eq!(mode_class(&skewed, &skewed.flexible[0]), None);
        let mut tagged = skewed.flexible[0].clone();
        tagged.symmetry = Some(SymmetryClass::SA);
        assert_eq!(mode_class(&skewed, &tagged), Some(SymmetryClass::SA));
    }

    /// With four actuators and four sensors in a layout symmetric about both axes (the case-2
    /// baseline), a mode of one symmetry class has exactly zero coupling into the channels of
    /// the other classes, in both T_y C and B T_u.
    #[test]
    fn symmetric_four_point_layout_confines_each_mode_to_its_class() {
        let (surface, model) = over_actuated(&corner_points(0.09, 0.09));
        let classes = model_classes(&surface, &model);
        let output = &model.t_y * &model.c;
        let input = &model.b * &model.t_u;
        let scale = output.abs().max() * input.abs().max();
        let mut zero_checked = 0;
        let mut own_class_seen = 0;
        for (k, ch) in model.channels.iter().enumerate() {
            let channel_class = classes[ch.mode].expect("rigid classes are detected");
            for m in (0..model.n_modes()).filter(|&m| !model.is_controlled(m)) {
                let class = classes[m].expect("every plate mode has a class");
                let (o, i) = (output[(k, m)].abs(), input[(m, k)].abs());
                if class == channel_class {
                    own_class_seen += usize::from(o * i > 1e-6 * scale);
                } else {
                    assert!(
                        o <= 1e-12 * output.abs().max() && i <= 1e-12 * input.abs().max(),
                        "mode {} ({class}) into channel {} ({channel_class}): {o:e}, {i:e}",
                        model.modes[m].label,
                        ch.name
                    );
                    zero_checked += 1;
                }
            }
        }
        assert!(zero_checked >= 20, "{zero_checked} cross-class entries");
        // The test can fail the other way too: modes of a channel's own class do couple.
        assert!(own_class_seen >= 3, "{own_class_seen}");
        // An asymmetric sensor layout couples across classes (the check above is not vacuous).
        let skewed = [(0.12, 0.11), (-0.10, 0.12), (-0.11, -0.13), (0.13, -0.09)]
            .map(|(x_m, y_m)| Point { x_m, y_m });
        let (_, asym) = over_actuated(&skewed);
        let out = &asym.t_y * &asym.c;
        let twist = 3; // flex1, AA: no rigid channel of its class
        assert!(out.column(twist).abs().max() > 1e-3 * out.abs().max());
    }

    #[test]
    fn coupling_names_the_mode_with_the_largest_coupling_over_omega_squared() {
        let (_, model) = over_actuated(&corner_points(0.12, 0.12));
        let (all, limiting) = flexible_coupling(&model);
        for (name, modes) in &all {
            assert_eq!(
                modes.len(),
                10,
                "{name}: every retained flexible mode is listed"
            );
            let best = modes
                .iter()
                .map(|m| m.coupling / (m.hz * m.hz))
                .fold(0.0, f64::max);
            let l = &limiting[name];
            assert_eq!(l.coupling / (l.hz * l.hz), best);
        }
        // The twist (AA) enters no rigid channel of the symmetric layout.
        assert!(all["z"][0].coupling < 1e-20 && all["theta_x"][0].coupling < 1e-20);
    }
}
