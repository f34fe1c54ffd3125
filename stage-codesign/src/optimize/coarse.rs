//! The coarse-mesh start phase.

use super::*;

/// The first phase of a coarse-start optimization (see [`optimize_geometry`]).
#[derive(Debug, Clone, Serialize)]
pub struct CoarsePhase {
    pub element_size_mm: f64,
    pub min_rib_height_elements: usize,
    /// Its optimum (on the coarse mesh): the start of the phase on the spec's mesh.
    pub optimum: EvaluatedDesign,
    pub fe_evaluations: usize,
    pub iterations: usize,
    pub status: String,
    pub seconds: f64,
}

/// Fewest elements across the plate a coarse-start mesh may have.
pub(super) const COARSE_MIN_ELEMENTS_ACROSS: f64 = 20.0;

/// The mesh of the coarse phase: elements twice the size, half the elements over the rib height
/// (rounded up); None when that mesh would have fewer than `COARSE_MIN_ELEMENTS_ACROSS` (20)
/// elements across the plate (too coarse to lead the way).
pub fn coarse_mesh(spec: &Spec) -> Option<stage_spec::MeshSpec> {
    let mut mesh = spec.mesh.clone();
    mesh.element_size_mm *= 2.0;
    mesh.min_rib_height_elements = mesh.min_rib_height_elements.div_ceil(2);
    (spec.smallest_plate_side_mm() / mesh.element_size_mm >= COARSE_MIN_ELEMENTS_ACROSS)
        .then_some(mesh)
}
