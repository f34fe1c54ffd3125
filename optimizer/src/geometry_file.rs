//! The instantiated solid as a list of disjoint boxes (`optimizer modes --geometry FILE.json`,
//! and `geometry.json` beside every design a study or sweep delivers), so that CAD or another FE
//! code rebuilds exactly the solid that was analyzed; the format is in docs/01-spec-and-geometry.md.

use anyhow::Result;
use stage_fe::StageGeometry;
use std::path::Path;

/// What the geometry file holds.
#[derive(serde::Serialize)]
struct GeometryFile<'a> {
    /// Always "mm" (corners) with SI material values.
    units: &'static str,
    spec: &'a str,
    /// Closed-form mass of the solid.
    mass_kg: f64,
    boxes: Vec<stage_fe::SolidBox>,
}

/// Writes `geometry` (of the spec named `spec_name`) to `path` as JSON boxes (atomically).
pub fn write_geometry(path: &Path, spec_name: &str, geometry: &StageGeometry) -> Result<()> {
    let file = GeometryFile {
        units: "mm",
        spec: spec_name,
        mass_kg: geometry.mass_properties().mass_kg,
        boxes: geometry.solid_boxes(),
    };
    stage_files::write_atomically(path, serde_json::to_string_pretty(&file)?.as_bytes())?;
    Ok(())
}
