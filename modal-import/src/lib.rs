//! Bring your own stage: a modal model computed by an external FE tool, made into the
//! [`SurfaceModes`](stage_fe::SurfaceModes) that placement, the reduced model and control
//! design consume.
//!
//! Pipeline: a reader ([`frd`]: CalculiX `.frd`; [`vtu`]: the neutral VTK `.vtu`) gives a
//! [`MeshModes`] (nodes, cells, modes with frequencies and modal masses) -> [`surface`] selects the
//! candidate surface (nodes with z = z_top, or a named node set), extracts its faces and resamples
//! every mode's vertical displacement onto a tensor grid by the faces' own shape functions ->
//! [`rigid`] builds the three out-of-plane rigid modes from the file's rigid-body modes or from given
//! mass properties -> [`model`] ties it together from a small TOML modal-model file.
//!
//! Its place in the pipeline: beside `stage-fe` (the tool's own FE model), at the same layer; its
//! [`ImportedModel`] feeds `stage-codesign`'s placement, reduced model and control design, and
//! the `optimizer` commands `place`, `control` and `study` take it with `--modes FILE`.
//!
//! The main entry point is [`import`] (or [`import_file`] for a path). The free-free
//! 400 x 20 x 10 mm aluminium beam of the tests, computed by CalculiX (40 C3D20R, lengths in mm,
//! masses in t; `scripts/external-modes/free_beam.py`), against its closed-form mass and the
//! Euler-Bernoulli frequency of its first bending mode:
//!
//! ```
//! use modal_import::model::{LengthUnit, MassUnit, ModalModelSpec};
//! let frd = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/free-beam/free_beam.frd");
//! let mut spec = ModalModelSpec::for_file(std::path::Path::new(frd));
//! (spec.units.length, spec.units.mass) = (LengthUnit::Mm, MassUnit::T);
//! spec.placement.retained_flexible = 4;
//! let model = modal_import::import(&spec)?;
//! let (l_m, b_m, h_m, e_pa, rho_kg_m3) = (0.4, 0.02, 0.01, 68.9e9, 2700.0);
//! let mass_kg = rho_kg_m3 * l_m * b_m * h_m;
//! assert!((model.mass.mass_kg / mass_kg - 1.0).abs() < 1e-6);
//! assert_eq!(model.rigid_hz.len(), 6); // the file's six rigid-body modes
//! // f_1 = 4.730041^2 / (2 pi L^2) sqrt(E I / (rho A)); shear and rotary inertia lower the
//! // solid model's by about 0.2 %.
//! let inertia_m4 = b_m * h_m.powi(3) / 12.0;
//! let area_m2 = b_m * h_m;
//! let f1_hz = 4.730041_f64.powi(2) / (2.0 * std::f64::consts::PI * l_m * l_m)
//!     * (e_pa * inertia_m4 / (rho_kg_m3 * area_m2)).sqrt();
//! assert!((model.flexible_hz[0] / f1_hz - 1.0).abs() < 5e-3, "{}", model.flexible_hz[0]);
//! # Ok::<(), modal_import::ImportError>(())
//! ```

pub mod error;
pub mod frd;
pub mod mesh;
pub mod model;
pub mod nset;
pub mod polygon;
pub mod rigid;
pub mod surface;
pub mod vtu;

pub use error::ImportError;
pub use mesh::{Cell, CellKind, MeshModes, RawMode};
pub use model::{import, import_file, ImportedModel, ModalModelSpec};
pub use polygon::Polygon;
