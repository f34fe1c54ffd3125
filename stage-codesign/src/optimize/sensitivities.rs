//! Semi-analytic eigenvalue sensitivities (no extra eigen-solve).

use super::*;

/// Relative gap below which neighbouring eigenvalues form one cluster (a double mode).
pub(super) const CLUSTER_REL_GAP: f64 = 1e-3;

/// d lambda / d theta (per mm) of the flexible modes `modes` (0-based) of `analysis`.
///
/// Semi-analytic: phi^T (dK - lambda dM) phi, so no extra eigen-solve is needed. dK and dM are
/// summed over the elements: each element's matrices differentiated exactly in its own box size
/// ([`stage_fe::RayleighGradients`]) times the size's change between the meshes at theta +-
/// `step_mm` (one-sided at a bound; exact, the sizes being affine in theta). A mode
/// in a cluster of (nearly) repeated eigenvalues gets the cluster's mean derivative
/// trace(Phi_c^T (dK - lambda dM) Phi_c) / r: exact for the symmetry-degenerate pairs of the
/// square stage (its r x r matrix is a multiple of the identity), the derivative of the cluster's
/// mean otherwise. `topology` must be the mesh topology of `analysis`.
pub fn eigenvalue_sensitivities_with(
    spec: &Spec,
    topology: &MeshTopology,
    analysis: &ModalAnalysis,
    modes: &[usize],
    step_mm: &[f64],
) -> Result<Vec<[f64; 5]>> {
    let lambdas = &analysis.eigenvalues[6..];
    let clusters: Vec<std::ops::Range<usize>> =
        modes.iter().map(|&m| cluster_of(lambdas, m)).collect();
    // Every mode any constrained cluster needs.
    let lo = clusters.iter().map(|c| c.start).min().unwrap_or(0);
    let hi = clusters.iter().map(|c| c.end).max().unwrap_or(0);
    let needed: Vec<usize> = (lo..hi).collect();
    let bounds = spec.geometry.bounds.to_array();
    let theta = analysis.theta.to_array();
    let gradients = analysis.rayleigh_gradients(&needed);
    let mut result = vec![[0.0; 5]; modes.len()];
    for k in 0..5 {
        let [lo_k, hi_k] = bounds[k];
        let plus = (theta[k] + step_mm[k]).min(hi_k);
        let minus = (theta[k] - step_mm[k]).max(lo_k);
        if plus <= minus {
            continue; // a fixed variable
        }
        let mesh = |value: f64| -> Result<Mesh> {
            let mut t = theta;
            t[k] = value;
            perturbed_mesh(spec, topology, analysis, &ThetaP::from_array(t))
        };
        let slopes = gradients.slopes(&mesh(minus)?, &mesh(plus)?, plus - minus);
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

/// The solved mesh of `theta` under `topology`, checked to have the connectivity of the mesh
/// `analysis` was solved on.
pub(super) fn perturbed_mesh(
    spec: &Spec,
    topology: &MeshTopology,
    analysis: &ModalAnalysis,
    theta: &ThetaP,
) -> Result<Mesh> {
    let reference = &analysis.mesh;
    let mesh = analysis
        .model_mesh(topology, &StageGeometry::new(spec, theta)?)
        .with_context(|| {
            format!(
                "sensitivity perturbation to theta_p = {:?} mm",
                theta.to_array()
            )
        })?;
    let same = mesh.nodes_m.len() == reference.nodes_m.len()
        && mesh.elements.len() == reference.elements.len()
        && mesh
            .elements
            .iter()
            .zip(&reference.elements)
            .all(|(a, b)| a.nodes == b.nodes);
    if !same {
        bail!("the sensitivity perturbation changed the mesh connectivity");
    }
    Ok(mesh)
}
