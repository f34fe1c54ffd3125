//! The finite-element model of a ribbed precision stage, from spec to free-free modes:
//! spec (the `stage-spec` crate's [`Spec`](stage_spec::Spec)) -> geometry (closed-form mass)
//! -> structured hexahedral mesh (8-node solids with incompatible modes) -> sparse K, M assembly -> shift-invert block Lanczos
//! eigen-solver -> modes (frequencies, mass-normalized shapes, the top-surface modal data the
//! later stages use) -> VTK output.
//!
//! No optimizer, plotting or FMU loading here: `cargo tree -p stage-fe` shows no clarabel,
//! plotters or libloading.
//!
//! The main entry point is [`ModalAnalyzer`]: the free-free modes of a spec's stage at a design.
//! A 120 x 80 x 2 mm aluminium plate with one 3 x 10 mm rib along x, on a coarse mesh:
//!
//! ```
//! let spec = stage_spec::Spec::from_toml_str(
//!     r#"
//!     name = "tiny"
//!     [geometry]
//!     family = "layout"
//!     [geometry.layout]
//!     plate = { size_mm = [120.0, 80.0], thickness_mm = "t" }
//!     variables = { t = { value = 2.0, bounds = [1.0, 4.0] } }
//!     [[geometry.layout.ribs]]
//!     along = "x"
//!     centre_mm = 0.0
//!     width_mm = 3.0
//!     height_mm = 10.0
//!     [material]
//!     e_pa = 68.9e9
//!     nu = 0.33
//!     rho_kg_m3 = 2700.0
//!     [mesh]
//!     element_size_mm = 10.0
//!     [modes]
//!     flexible_modes = 12
//!     "#,
//! )?;
//! let modes = stage_fe::ModalAnalyzer::new(&spec).analyze_design(&[2.0], None)?;
//! // The FE mass is the solid's exact volume times density (plate plus rib).
//! let mass_kg = 2700.0 * (120.0 * 80.0 * 2.0 + 120.0 * 3.0 * 10.0) * 1e-9;
//! assert!((modes.fe_mass_kg - mass_kg).abs() < 1e-12 * mass_kg);
//! assert_eq!(modes.rigid_hz.len(), 6);
//! assert!(modes.flexible_hz[0] > 1.0 && modes.flexible_hz.windows(2).all(|w| w[0] <= w[1]));
//! # Ok::<(), anyhow::Error>(())
//! ```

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
    sparse_solver, EigenSolution, EigenStep, EigenStepFactory, FullView, LineForms, ModalAnalysis,
    ModalAnalyzer, ModeRef, ModelPart, ModesSummary, RayleighGradients, SolvedModel, SurfaceMode,
    SurfaceModes, Timings,
};
pub use solid::SolidMaterial;
pub use symmetry::SymmetryClass;
pub use vtk::write_vtu;

/// Test pencils of the eigen-solver (its unit tests and `benches/eigen.rs`); not part of the API.
#[doc(hidden)]
pub use eigen::pencils;

mod added_layer;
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
