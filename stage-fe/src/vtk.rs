//! VTK (.vtu) output of the mesh with every mode as point data, for ParaView.
//!
//! An UnstructuredGrid in ASCII XML: the hexahedra, and per mode a 3-component point array of its
//! mass-normalized displacement (use ParaView's "Warp By Vector" to animate it). Cell data: the
//! material index (0 structure, 1 magnets) and its density.

use crate::modes::ModalAnalysis;
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;

const VTK_HEXAHEDRON: u8 = 12;

/// Writes `analysis` to `path` atomically (temporary file, then rename).
pub fn write_vtu(path: &Path, analysis: &ModalAnalysis) -> Result<()> {
    let text = vtu_text(analysis);
    Ok(stage_files::write_atomically(path, text.as_bytes())?)
}

fn vtu_text(a: &ModalAnalysis) -> String {
    // The whole stage (a quarter model mirrored into the other three quarters).
    let view = a.full_view();
    let mesh = &view.mesh;
    let n_cells = mesh.elements.len();
    let mut s = String::new();
    let _ = writeln!(s, "<?xml version=\"1.0\"?>");
    let _ = writeln!(
        s,
        "<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">"
    );
    let _ = writeln!(s, "<UnstructuredGrid>");
    let _ = writeln!(
        s,
        "<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{n_cells}\">",
        mesh.nodes_m.len()
    );
    let _ = writeln!(
        s,
        "<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">"
    );
    for p in &mesh.nodes_m {
        let _ = writeln!(s, "{:e} {:e} {:e}", p[0], p[1], p[2]);
    }
    let _ = writeln!(s, "</DataArray>\n</Points>\n<Cells>");
    let _ = writeln!(
        s,
        "<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">"
    );
    for e in &mesh.elements {
        let ids: Vec<String> = e.nodes.iter().map(|n| n.to_string()).collect();
        let _ = writeln!(s, "{}", ids.join(" "));
    }
    let _ = writeln!(
        s,
        "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">"
    );
    for i in 0..n_cells {
        let _ = writeln!(s, "{}", 8 * (i + 1));
    }
    let _ = writeln!(
        s,
        "</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">"
    );
    for _ in 0..n_cells {
        let _ = writeln!(s, "{VTK_HEXAHEDRON}");
    }
    let _ = writeln!(s, "</DataArray>\n</Cells>\n<CellData Scalars=\"material\">");
    let _ = writeln!(
        s,
        "<DataArray type=\"Int32\" Name=\"material\" format=\"ascii\">"
    );
    for e in &mesh.elements {
        let _ = writeln!(s, "{}", e.material);
    }
    let _ = writeln!(s, "</DataArray>");
    let _ = writeln!(
        s,
        "<DataArray type=\"Float64\" Name=\"density_kg_m3\" format=\"ascii\">"
    );
    for e in &mesh.elements {
        let _ = writeln!(s, "{:e}", mesh.materials[e.material].rho_kg_m3);
    }
    let _ = writeln!(s, "</DataArray>");
    let _ = writeln!(
        s,
        "</CellData>\n<PointData Vectors=\"{}\">",
        mode_name(a, 6)
    );
    for mode in 0..a.eigenvalues.len() {
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" Name=\"{}\" NumberOfComponents=\"3\" format=\"ascii\">",
            mode_name(a, mode)
        );
        for d in view.node_displacements(mode) {
            let _ = writeln!(s, "{:e} {:e} {:e}", d[0], d[1], d[2]);
        }
        let _ = writeln!(s, "</DataArray>");
    }
    let _ = writeln!(s, "</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>");
    s
}

/// "rigid1", ..., "flex01_37.01Hz", ...
fn mode_name(a: &ModalAnalysis, mode: usize) -> String {
    let hz = a.eigenvalues[mode].max(0.0).sqrt() / (2.0 * std::f64::consts::PI);
    if mode < 6 {
        format!("rigid{}", mode + 1)
    } else {
        format!("flex{:02}_{hz:.2}Hz", mode - 5)
    }
}
