//! COBYLA (derivative-free, as in the paper) on the scaled problem.

use super::*;

/// COBYLA on the scaled problem; the evaluator caches, so objective and constraints of one point
/// cost one FE evaluation.
pub(super) fn run_cobyla<S: EigenStep>(
    ev: &mut Evaluator<S>,
    x0: &[f64],
    settings: &OptimizeSettings,
) -> Result<(usize, String)> {
    let n_cons = ev.bounds.len();
    let outcome = {
        let cell = RefCell::new(&mut *ev);
        let value = |x: &[f64], which: Option<usize>| -> f64 {
            let mut e = cell.borrow_mut();
            if e.error.is_some() {
                return if which.is_some() { -1e3 } else { 1e3 };
            }
            match e.evaluate(x) {
                Ok(d) => match which {
                    None => d.mass_kg / e.mass_ref_kg,
                    Some(i) => d.margins[i],
                },
                Err(err) => {
                    e.error = Some(err);
                    if which.is_some() {
                        -1e3
                    } else {
                        1e3
                    }
                }
            }
        };
        let objective = |x: &[f64], _: &mut ()| value(x, None);
        let cons: Vec<_> = (0..n_cons)
            .map(|i| {
                let value = &value;
                move |x: &[f64], _: &mut ()| value(x, Some(i))
            })
            .collect();
        let stop = cobyla::StopTols {
            ftol_rel: 1e-7,
            xtol_abs: vec![settings.x_tol * 0.1; 5],
            ..cobyla::StopTols::default()
        };
        cobyla::minimize(
            objective,
            x0,
            &[(0.0, 1.0); 5],
            &cons,
            (),
            settings.max_evaluations.saturating_sub(2).max(1),
            cobyla::RhoBeg::All(0.1),
            Some(stop),
        )
    };
    if let Some(EvalError::Analysis(err)) = ev.error.take() {
        return Err(err);
    }
    let status = match outcome {
        Ok((s, _, _)) => format!("{s:?}"),
        Err((s, _, _)) => format!("{s:?}"),
    };
    Ok((ev.evaluations, status))
}
