//! VTK (.vtu) output of the mesh with every mode as point data, for ParaView.
//!
//! An UnstructuredGrid in ASCII XML: the shell elements as quads, the rigid-body masters (magnets) as
//! vertices, and per mode a 3-component point array of its mass-normalized displacement (use
//! ParaView's "Warp By Vector" to animate it). Cell data: thickness and mass density factor.

use crate::modes::ModalAnalysis;
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;

const VTK_VERTEX: u8 = 1;
const VTK_QUAD: u8 = 9;

/// Writes `analysis` to `path` atomically (temporary file, then rename).
pub fn write_vtu(path: &Path, analysis: &ModalAnalysis) -> Result<()> {
    let text = vtu_text(analysis);
    stage_files::write_atomically(path, text.as_bytes())
}

fn vtu_text(a: &ModalAnalysis) -> String {
    let mesh = &a.mesh;
    let masters: Vec<usize> = mesh.rigid_bodies.iter().map(|b| b.master).collect();
    let n_cells = mesh.elements.len() + masters.len();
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
        let _ = writeln!(
            s,
            "{} {} {} {}",
            e.nodes[0], e.nodes[1], e.nodes[2], e.nodes[3]
        );
    }
    for m in &masters {
        let _ = writeln!(s, "{m}");
    }
    let _ = writeln!(
        s,
        "</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">"
    );
    let quads = mesh.elements.len();
    for i in 0..quads {
        let _ = writeln!(s, "{}", 4 * (i + 1));
    }
    for i in 0..masters.len() {
        let _ = writeln!(s, "{}", 4 * quads + i + 1);
    }
    let _ = writeln!(
        s,
        "</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">"
    );
    for _ in 0..quads {
        let _ = writeln!(s, "{VTK_QUAD}");
    }
    for _ in &masters {
        let _ = writeln!(s, "{VTK_VERTEX}");
    }
    let _ = writeln!(
        s,
        "</DataArray>\n</Cells>\n<CellData Scalars=\"thickness_m\">"
    );
    cell_array(
        &mut s,
        "thickness_m",
        mesh.elements.iter().map(|e| e.section.thickness_m),
        masters.len(),
    );
    cell_array(
        &mut s,
        "density_factor",
        mesh.elements.iter().map(|e| e.density_factor),
        masters.len(),
    );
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
        for d in a.node_displacements(mode) {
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

fn cell_array(s: &mut String, name: &str, values: impl Iterator<Item = f64>, extra: usize) {
    let _ = writeln!(
        s,
        "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">"
    );
    for v in values {
        let _ = writeln!(s, "{v:e}");
    }
    for _ in 0..extra {
        let _ = writeln!(s, "0");
    }
    let _ = writeln!(s, "</DataArray>");
}
