//! The finite-element model of a ribbed precision stage, from spec to free-free modes:
//! spec (TOML; the whole schema, later stages' sections included) -> geometry (closed-form mass)
//! -> structured hexahedral mesh (8-node solids with incompatible modes) -> sparse K, M assembly -> shift-invert block Lanczos
//! eigen-solver -> modes (frequencies, mass-normalized shapes, the top-surface modal data the
//! later stages use) -> VTK output.
//!
//! No optimizer, plotting or FMU loading here: `cargo tree -p stage-fe` shows no clarabel,
//! plotters or libloading.

pub mod assembly;
pub mod eigen;
pub mod geometry;
pub mod memory;
pub mod mesh;
pub mod modes;
pub mod settings;
pub mod solid;
pub mod spec;
pub mod symmetry;
pub mod vtk;

pub use assembly::{AssemblyPattern, SystemMatrices};
pub use eigen::{EigenError, EigenSettings, SolveWorkspace, SparseEigenSolver};
pub use geometry::StageGeometry;
pub use mesh::{Mesh, MeshModel, MeshTopology};
pub use modes::{
    sparse_solver, EigenSolution, EigenStep, EigenStepFactory, FullView, ModalAnalysis,
    ModalAnalyzer, ModeRef, ModelPart, ModesSummary, SolvedModel, SurfaceMode, SurfaceModes,
};
pub use settings::{ControlSpec, Method, OptimizationSpec, PlacementSettings, Rect, Search};
pub use spec::{ModelChoice, Spec, ThetaP, THETA_NAMES};
pub use symmetry::SymmetryClass;
pub use vtk::write_vtu;
