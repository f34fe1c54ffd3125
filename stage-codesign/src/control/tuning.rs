//! The channel controller: its shape for a bandwidth and the gain tuning.

use super::*;

/// The controller's corner frequencies for bandwidth `w_bw` with unit gain.
pub fn controller_shape(w_bw_rad_s: f64, settings: &ControlSettings) -> Controller {
    let a = settings.alpha;
    let (wi, wd, wlp) = match settings.rule {
        TuningRule::Design => (a * a * w_bw_rad_s, a * w_bw_rad_s, w_bw_rad_s / a),
        TuningRule::PaperLiteral => (w_bw_rad_s / (a * a), w_bw_rad_s / a, a * w_bw_rad_s),
    };
    Controller {
        kp: 1.0,
        wi_rad_s: wi,
        wd_rad_s: wd,
        wlp_rad_s: wlp,
        zlp: settings.zlp,
    }
}

/// The bandwidth a controller was tuned for: w_bw = sqrt(w_d w_lp) under either rule.
pub fn tuned_bandwidth_rad_s(ctrl: &Controller) -> f64 {
    (ctrl.wd_rad_s * ctrl.wlp_rad_s).sqrt()
}

/// C(j w).
pub fn controller_response(ctrl: &Controller, w_rad_s: f64) -> Complex<f64> {
    let (re, im) = realization::response(ctrl, (0.0, w_rad_s));
    Complex::new(re, im)
}

/// The channel controller for a SISO plant: corner frequencies from w_bw, K_p from
/// |G(j w_bw) C(j w_bw)| = 1.
pub fn tune_channel(
    plant: &ModalPlant,
    w_bw_rad_s: f64,
    settings: &ControlSettings,
) -> anyhow::Result<Controller> {
    plant.ensure_siso("tune_channel")?;
    let mut ctrl = controller_shape(w_bw_rad_s, settings);
    let g = plant.response(Complex::new(0.0, w_bw_rad_s))[(0, 0)];
    let loop_magnitude = (g * controller_response(&ctrl, w_bw_rad_s)).norm();
    ensure!(
        loop_magnitude.is_finite() && loop_magnitude > 0.0,
        "the channel plant has no finite non-zero gain at {:.3} Hz (|G C| = {loop_magnitude})",
        w_bw_rad_s / (2.0 * PI)
    );
    ctrl.kp = 1.0 / loop_magnitude;
    Ok(ctrl)
}
