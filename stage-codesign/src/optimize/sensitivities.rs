//! Semi-analytic eigenvalue sensitivities (no extra eigen-solve).

use super::*;

/// Relative gap below which neighbouring eigenvalues form one cluster (a double mode).
pub(super) const CLUSTER_REL_GAP: f64 = 1e-3;

/// d lambda / d v (per mm) of the flexible modes `modes` (0-based) of `analysis` for each
/// variable v of `layout` (the layout `analysis` was solved for, at `analysis.design_mm`).
///
/// Semi-analytic: phi^T (dK - lambda dM) phi, so no extra eigen-solve is needed. dK and dM are
/// summed over the elements: each element's matrices differentiated exactly in its own box size
/// ([`stage_fe::RayleighGradients`]) times the size's change with v. The mesh is a tensor grid
/// whose node lines are affine in v under a fixed topology, so the sizes' change follows from
/// the node lines at v +- `step_mm` (one-sided at a bound; exact), and the element sums are
/// taken once per node-line interval ([`stage_fe::LineForms`]): a variable costs two node-line
/// computations and a pass over the intervals, not a mesh.
///
/// A mode in a cluster of (nearly) repeated eigenvalues gets the cluster's mean derivative
/// trace(Phi_c^T (dK - lambda dM) Phi_c) / r: exact for the symmetry-degenerate pairs of a
/// square stage (its r x r matrix is a multiple of the identity), the derivative of the
/// cluster's mean otherwise. `topology` must be the mesh topology of `analysis`.
pub fn eigenvalue_sensitivities_with(
    layout: &Layout,
    topology: &MeshTopology,
    analysis: &ModalAnalysis,
    modes: &[usize],
    step_mm: &[f64],
) -> Result<Vec<Vec<f64>>> {
    let n = layout.names.len();
    let lambdas = &analysis.eigenvalues[6..];
    let clusters: Vec<std::ops::Range<usize>> =
        modes.iter().map(|&m| cluster_of(lambdas, m)).collect();
    // Every mode any constrained cluster needs.
    let lo = clusters.iter().map(|c| c.start).min().unwrap_or(0);
    let hi = clusters.iter().map(|c| c.end).max().unwrap_or(0);
    let needed: Vec<usize> = (lo..hi).collect();
    let design = &analysis.design_mm;
    let morphed = MorphedLayout::new(layout, design);
    let lines = |m: &MorphedLayout, values: &[f64]| -> Result<[Vec<f64>; 3]> {
        analysis
            .model_lines(topology, &m.layout.instantiate(values)?)
            .with_context(|| {
                format!(
                    "sensitivity perturbation to {}",
                    describe_design(&layout.names, values)
                )
            })
    };
    let forms = analysis
        .rayleigh_gradients(&needed)
        .line_forms(&analysis.mesh, &lines(&morphed, design)?)?;
    let mut result = vec![vec![0.0; n]; modes.len()];
    for k in 0..n {
        let [lo_k, hi_k] = layout.bounds_mm[k];
        // Never more than halfway to a bound: a present rib must not vanish in the perturbation.
        let plus = design[k] + step_mm[k].min(0.5 * (hi_k - design[k]));
        let minus = design[k] - step_mm[k].min(0.5 * (design[k] - lo_k));
        if plus <= minus {
            continue; // a fixed variable
        }
        let ends = [minus, plus];
        let slopes = match variable_slopes(&forms, design, k, ends, &|v| lines(&morphed, v)) {
            Ok(s) => s,
            // The variable moves a rib height whose bottom line other ribs share (equal
            // heights, e.g. a ground structure's start): that rib's bottom cannot move alone
            // in the node lines. Its heights' effect is then the moving bottom faces' shape
            // derivative, the rest a node-line motion with those heights held.
            Err(_) => {
                let held = morphed.holding_heights_of(k, design);
                let slopes = variable_slopes(&forms, design, k, ends, &|v| lines(&held, v))?;
                add_rib_bottom_growth(layout, analysis, k, &needed, lo, slopes)
            }
        };
        for (out, cluster) in result.iter_mut().zip(&clusters) {
            let r = cluster.len();
            let mut trace = 0.0;
            for c in cluster.clone() {
                let (dk, dm) = slopes[c - lo];
                trace += dk - lambdas[c] * dm;
            }
            out[k] = trace / r as f64;
        }
    }
    add_absent_rib_growth(layout, analysis, &clusters, &needed, &mut result);
    Ok(result)
}

/// Adds to `result` the derivatives of the ribs absent at the analysis' design (height 0, no
/// elements): a rib growing from 0 under the plate, to first order a plane-stress layer on the
/// plate bottom ([`ModalAnalysis::added_layer_rates`]). Its height's variables with a positive
/// coefficient get that slope (one-sided: the rate of growing; a negative coefficient would take
/// the height below 0, where the rib stays absent, so it contributes nothing).
fn add_absent_rib_growth(
    layout: &Layout,
    analysis: &ModalAnalysis,
    clusters: &[std::ops::Range<usize>],
    needed: &[usize],
    result: &mut [Vec<f64>],
) {
    let design = &analysis.design_mm;
    let lambdas = &analysis.eigenvalues[6..];
    // `needed` is every mode of the clusters, from their lowest on.
    let lo = needed.first().copied().unwrap_or(0);
    for (i, rib) in layout.ribs.iter().enumerate() {
        if !layout.rib_is_absent(i, design) {
            continue;
        }
        let growing: Vec<(usize, f64)> = rib
            .height
            .terms
            .iter()
            .copied()
            .filter(|&(_, c)| c > 0.0)
            .collect();
        if growing.is_empty() {
            continue;
        }
        let rates =
            analysis.added_layer_rates(needed, layout.rib_footprint_m(i, design), &layout.material);
        for (out, cluster) in result.iter_mut().zip(clusters) {
            let trace: f64 = cluster
                .clone()
                .map(|c| {
                    let (dk, dm) = rates[c - lo];
                    dk - lambdas[c] * dm
                })
                .sum();
            // Per metre of height -> per mm of the variable.
            let per_m = trace / cluster.len() as f64;
            for &(k, c) in &growing {
                out[k] += c * 1e-3 * per_m;
            }
        }
    }
}

/// The node lines of the solved mesh at a design.
type NodeLinesAt<'a> = dyn Fn(&[f64]) -> Result<[Vec<f64>; 3]> + 'a;

/// The node-line slopes of variable `k` of `design` between `minus` and `plus` (central; one-sided
/// when one side changes the topology), `lines` giving the node lines at a design.
fn variable_slopes(
    forms: &stage_fe::LineForms,
    design: &[f64],
    k: usize,
    [minus, plus]: [f64; 2],
    lines: &NodeLinesAt<'_>,
) -> Result<Vec<(f64, f64)>> {
    let at = |value: f64| {
        let mut v = design.to_vec();
        v[k] = value;
        lines(&v)
    };
    let mut first_error = None;
    for (a, b) in [(minus, plus), (design[k], plus), (minus, design[k])] {
        if b <= a {
            continue;
        }
        match (at(a), at(b)) {
            (Ok(la), Ok(lb)) => return Ok(forms.slopes(&la, &lb, b - a)),
            (Err(e), _) | (_, Err(e)) => {
                first_error.get_or_insert(e);
            }
        }
    }
    Err(first_error.unwrap_or_else(|| anyhow!("variable {k} has no room to move")))
}

/// `slopes` of variable `k` (node-line motion with its rib heights held) plus the growth of the
/// present ribs whose height it sets: each rib's exposed bottom face moving down
/// ([`ModalAnalysis::added_layer_rates_at`]), per mm of the variable.
fn add_rib_bottom_growth(
    layout: &Layout,
    analysis: &ModalAnalysis,
    k: usize,
    needed: &[usize],
    lo: usize,
    mut slopes: Vec<(f64, f64)>,
) -> Vec<(f64, f64)> {
    let design = &analysis.design_mm;
    let t_b_m = layout.thickness.eval_m(design);
    for (i, rib) in layout.ribs.iter().enumerate() {
        let Some(&(_, c)) = rib.height.terms.iter().find(|&&(v, _)| v == k) else {
            continue;
        };
        if layout.rib_is_absent(i, design) {
            continue; // see add_absent_rib_growth
        }
        let bottom_m = -(t_b_m + rib.height.eval_m(design));
        let rates = analysis.added_layer_rates_at(
            needed,
            layout.rib_footprint_m(i, design),
            Some(bottom_m),
            &layout.material,
        );
        for (slot, (dk, dm)) in rates.into_iter().enumerate() {
            let s = &mut slopes[needed[slot] - lo];
            s.0 += c * 1e-3 * dk;
            s.1 += c * 1e-3 * dm;
        }
    }
    slopes
}

/// The layout with the ribs absent at a design kept absent (height 0) whatever the variables:
/// the perturbed node lines of a sensitivity must keep the topology, and an absent rib's growth
/// is a change of topology, whose first-order effect is not a node-line motion.
struct MorphedLayout {
    layout: Layout,
}

impl MorphedLayout {
    fn new(layout: &Layout, design_mm: &[f64]) -> Self {
        let mut layout = layout.clone();
        // A perturbation may step over a linear constraint the design sits on.
        layout.constraints.clear();
        for i in 0..layout.ribs.len() {
            if layout.rib_is_absent(i, design_mm) {
                layout.ribs[i].height = stage_fe::Affine::constant(0.0);
            }
        }
        MorphedLayout { layout }
    }

    /// This layout with the heights of the ribs that variable `k` sets held at `design_mm`.
    fn holding_heights_of(&self, k: usize, design_mm: &[f64]) -> MorphedLayout {
        let mut layout = self.layout.clone();
        for rib in &mut layout.ribs {
            if rib.height.terms.iter().any(|&(v, _)| v == k) {
                rib.height = stage_fe::Affine::constant(rib.height.eval_mm(design_mm));
            }
        }
        MorphedLayout { layout }
    }
}

/// The index range of the cluster of (nearly) equal eigenvalues containing `mode`.
pub(super) fn cluster_of(lambdas: &[f64], mode: usize) -> std::ops::Range<usize> {
    let close = |a: f64, b: f64| (a - b).abs() <= CLUSTER_REL_GAP * a.abs().max(b.abs());
    let mut start = mode;
    while start > 0 && close(lambdas[start - 1], lambdas[start]) {
        start -= 1;
    }
    let mut end = mode + 1;
    while end < lambdas.len() && close(lambdas[end - 1], lambdas[end]) {
        end += 1;
    }
    start..end
}
