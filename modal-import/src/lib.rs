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
