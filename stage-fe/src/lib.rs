//! The finite-element model of a ribbed precision stage, from spec to free-free modes:
//! spec (the `stage-spec` crate's [`Spec`](stage_spec::Spec)) -> geometry (closed-form mass)
//! -> structured hexahedral mesh (8-node solids with incompatible modes) -> sparse K, M assembly -> shift-invert block Lanczos
//! eigen-solver -> modes (frequencies, mass-normalized shapes, the top-surface modal data the
//! later stages use) -> VTK output.
//!
//! No optimizer, plotting or FMU loading here: `cargo tree -p stage-fe` shows no clarabel,
//! plotters or libloading.

// The public surface, in pipeline order; the modules themselves are private. The spec they read
// is the `stage-spec` crate's.
pub use assembly::{AssemblyPattern, SystemMatrices, NODE_DOFS};
pub use eigen::{
    EigenError, EigenPairs, EigenSettings, Shift, SolveStats, SolveWorkspace, SparseEigenSolver,
};
pub use geometry::{Block, MassProperties, Occupant, Rib, RibPlane, SolidBox, StageGeometry};
pub use layout::{Affine, Layout, LayoutInstance};
pub use memory::HugePageAllocator;
pub use mesh::{Element, Mesh, MeshModel, MeshTopology, SurfaceGrid};
pub use modes::{
    sparse_solver, EigenSolution, EigenStep, EigenStepFactory, FullView, ModalAnalysis,
    ModalAnalyzer, ModeRef, ModelPart, ModesSummary, RayleighGradients, SolvedModel, SurfaceMode,
    SurfaceModes, Timings,
};
pub use solid::SolidMaterial;
pub use symmetry::SymmetryClass;
pub use vtk::write_vtu;

/// Test pencils of the eigen-solver (its unit tests and `benches/eigen.rs`); not part of the API.
#[doc(hidden)]
pub use eigen::pencils;

mod assembly;
mod eigen;
mod geometry;
pub mod layout;
mod memory;
mod mesh;
mod modes;
mod solid;
mod symmetry;
mod vtk;
