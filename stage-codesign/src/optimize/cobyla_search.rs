//! COBYLA (derivative-free, as in the paper) on the scaled problem.

use super::*;

/// One of COBYLA's constraint functions (>= 0 satisfied).
type Constraint<'a> = Box<dyn Fn(&[f64], &mut ()) -> f64 + 'a>;

/// COBYLA on the scaled problem; the evaluator caches, so objective and constraints of one point
/// cost one FE evaluation.
pub(super) fn run_cobyla<S: EigenStep>(
    ev: &mut Evaluator<S>,
    x0: &[f64],
    settings: &OptimizeSettings,
) -> Result<(usize, String)> {
    let n_cons = ev.bounds.len();
    let n = ev.n();
    // The layout's linear constraints, -(lhs) >= 0 in COBYLA's sign, cost no FE evaluation.
    let linear: Vec<stage_fe::Affine> = ev.linear.iter().map(|c| c.lhs.clone()).collect();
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
        let mut cons: Vec<Constraint<'_>> = (0..n_cons)
            .map(|i| {
                let value = &value;
                Box::new(move |x: &[f64], _: &mut ()| value(x, Some(i))) as Box<_>
            })
            .collect();
        for lhs in &linear {
            let cell = &cell;
            cons.push(Box::new(move |x: &[f64], _: &mut ()| {
                -lhs.eval_mm(&cell.borrow().design(x))
            }));
        }
        let stop = cobyla::StopTols {
            ftol_rel: 1e-7,
            xtol_abs: vec![settings.x_tol * 0.1; n],
            ..cobyla::StopTols::default()
        };
        cobyla::minimize(
            objective,
            x0,
            &vec![(0.0, 1.0); n],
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
