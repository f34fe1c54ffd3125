//! The drive's parameters and its current-loop design.
//!
//! The coil: `L di/dt = v - R i - k_f w`, force `F = k_f i` (in SI units the force constant in
//! N/A equals the back-EMF constant in V s/m), `w` the stage velocity at the actuator.
//! The current loop: a continuous PI `v = k_p e + k_i \int e`, `e = i_ref - i`,
//! `i_ref = F_cmd / k_f`. The gains cancel the coil pole: `k_p = L w_c`, `k_i = R w_c` make the
//! loop gain `w_c / s`, so without saturation and back-EMF `i / i_ref = w_c / (s + w_c)`, a
//! first-order lag of bandwidth `w_c = 2 pi bandwidth_hz`.
//!
//! Saturations: the current reference is clamped to `+-i_max_a`, the voltage to `+-v_max_v`;
//! while the voltage saturates and the error pushes further into the limit the integrator holds
//! (conditional integration, so the loop does not wind up).

/// Every parameter of the drive, SI units in the names. Defaults: a 10 N/A voice coil of 2 Ohm
/// and 1 mH (electrical time constant 0.5 ms) with a 2 kHz current loop, 5 A and 48 V limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveParameters {
    /// Coil resistance R (Ohm).
    pub resistance_ohm: f64,
    /// Coil inductance L (H).
    pub inductance_h: f64,
    /// Force constant k_f (N/A), also the back-EMF constant (V s/m).
    pub force_constant_n_per_a: f64,
    /// Current-loop bandwidth (Hz): the pole-zero cancelling PI's crossover.
    pub bandwidth_hz: f64,
    /// Current limit (A): the current reference is clamped to +-i_max.
    pub current_max_a: f64,
    /// Supply voltage limit (V): the coil voltage is clamped to +-v_max.
    pub voltage_max_v: f64,
    /// Longest internal integration step (s): fixed-step RK4 over each communication step.
    pub max_internal_step_s: f64,
}

impl Default for DriveParameters {
    fn default() -> Self {
        DriveParameters {
            resistance_ohm: 2.0,
            inductance_h: 1e-3,
            force_constant_n_per_a: 10.0,
            bandwidth_hz: 2000.0,
            current_max_a: 5.0,
            voltage_max_v: 48.0,
            max_internal_step_s: 1e-6,
        }
    }
}

impl DriveParameters {
    /// Current-loop bandwidth w_c (rad/s).
    pub fn bandwidth_rad_s(&self) -> f64 {
        2.0 * std::f64::consts::PI * self.bandwidth_hz
    }

    /// The PI gains (k_p in V/A, k_i in V/(A s)) that cancel the coil pole R/L.
    pub fn pi_gains(&self) -> (f64, f64) {
        let w = self.bandwidth_rad_s();
        (self.inductance_h * w, self.resistance_ohm * w)
    }

    /// Every parameter must be a positive finite number.
    pub fn validate(&self) -> Result<(), String> {
        for (name, value) in self.named() {
            if !(value.is_finite() && value > 0.0) {
                return Err(format!("{name} = {value} must be a positive finite number"));
            }
        }
        Ok(())
    }

    /// (FMU variable name, value) of every parameter, in the variable table's order.
    pub fn named(&self) -> [(&'static str, f64); 7] {
        [
            ("R", self.resistance_ohm),
            ("L", self.inductance_h),
            ("k_f", self.force_constant_n_per_a),
            ("bandwidth", self.bandwidth_hz),
            ("i_max", self.current_max_a),
            ("v_max", self.voltage_max_v),
            ("max_internal_step", self.max_internal_step_s),
        ]
    }

    /// The parameter at position `index` of [`DriveParameters::named`], mutably.
    pub fn slot_mut(&mut self, index: usize) -> Option<&mut f64> {
        Some(match index {
            0 => &mut self.resistance_ohm,
            1 => &mut self.inductance_h,
            2 => &mut self.force_constant_n_per_a,
            3 => &mut self.bandwidth_hz,
            4 => &mut self.current_max_a,
            5 => &mut self.voltage_max_v,
            6 => &mut self.max_internal_step_s,
            _ => return None,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pi_gains_cancel_the_coil_pole() {
        let p = DriveParameters::default();
        let (kp, ki) = p.pi_gains();
        // Zero of the PI, -ki/kp, equals the coil pole -R/L (pole-zero cancellation).
        assert!((ki / kp - p.resistance_ohm / p.inductance_h).abs() < 1e-9);
        // Loop gain (kp + ki/s) / (L s + R) = kp / (L s): crossover at kp / L = w_c.
        assert!((kp / p.inductance_h - p.bandwidth_rad_s()).abs() < 1e-9);
    }

    #[test]
    fn non_positive_parameters_are_refused_by_name() {
        let mut p = DriveParameters::default();
        *p.slot_mut(4).unwrap() = 0.0;
        assert!(p.validate().unwrap_err().contains("i_max = 0"));
        assert!(p.slot_mut(7).is_none());
    }
}
