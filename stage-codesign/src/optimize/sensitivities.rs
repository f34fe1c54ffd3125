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
    let lines = |values: &[f64]| -> Result<[Vec<f64>; 3]> {
        analysis
            .model_lines(topology, &morphed.layout.instantiate(values)?)
            .with_context(|| {
                format!(
                    "sensitivity perturbation to {}",
                    describe_design(&layout.names, values)
                )
            })
    };
    let forms = analysis
        .rayleigh_gradients(&needed)
        .line_forms(&analysis.mesh, &lines(design)?)?;
    let mut result = vec![vec![0.0; n]; modes.len()];
    for k in 0..n {
        let [lo_k, hi_k] = layout.bounds_mm[k];
        // Never more than halfway to a bound: a present rib must not vanish in the perturbation.
        let plus = design[k] + step_mm[k].min(0.5 * (hi_k - design[k]));
        let minus = design[k] - step_mm[k].min(0.5 * (design[k] - lo_k));
        if plus <= minus {
            continue; // a fixed variable
        }
        let at = |value: f64| {
            let mut v = design.clone();
            v[k] = value;
            lines(&v)
        };
        let slopes = forms.slopes(&at(minus)?, &at(plus)?, plus - minus);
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
    Ok(result)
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
        for rib in &mut layout.ribs {
            if rib.height.eval_mm(design_mm) <= ABSENT_RIB_HEIGHT_MM {
                rib.height = stage_fe::Affine::constant(0.0);
            }
        }
        MorphedLayout { layout }
    }
}

/// A rib at most this high (mm) is absent from the instance.
pub(super) const ABSENT_RIB_HEIGHT_MM: f64 = 1e-9;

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
