//! The imported mesh and its modes, as read from a file (before any surface selection).

use std::path::PathBuf;

/// The cell types the surface extraction understands (VTK numbering and node order).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CellKind {
    Triangle,
    Quad,
    QuadraticTriangle,
    QuadraticQuad,
    Tetra,
    QuadraticTetra,
    Wedge,
    Hexahedron,
    QuadraticHexahedron,
    /// Any other cell (beams, points, 15-node wedges, ...): kept, but gives no surface faces.
    Other(u8),
}

impl CellKind {
    /// From the VTK cell type number.
    pub fn from_vtk(t: u8) -> Self {
        match t {
            5 => CellKind::Triangle,
            9 => CellKind::Quad,
            22 => CellKind::QuadraticTriangle,
            23 => CellKind::QuadraticQuad,
            10 => CellKind::Tetra,
            24 => CellKind::QuadraticTetra,
            13 => CellKind::Wedge,
            12 => CellKind::Hexahedron,
            25 => CellKind::QuadraticHexahedron,
            other => CellKind::Other(other),
        }
    }

    /// The VTK cell type number.
    pub fn vtk_type(self) -> u8 {
        match self {
            CellKind::Triangle => 5,
            CellKind::Quad => 9,
            CellKind::QuadraticTriangle => 22,
            CellKind::QuadraticQuad => 23,
            CellKind::Tetra => 10,
            CellKind::QuadraticTetra => 24,
            CellKind::Wedge => 13,
            CellKind::Hexahedron => 12,
            CellKind::QuadraticHexahedron => 25,
            CellKind::Other(t) => t,
        }
    }

    /// Number of nodes, when fixed by the kind.
    pub fn node_count(self) -> Option<usize> {
        Some(match self {
            CellKind::Triangle => 3,
            CellKind::Quad => 4,
            CellKind::QuadraticTriangle => 6,
            CellKind::QuadraticQuad => 8,
            CellKind::Tetra => 4,
            CellKind::QuadraticTetra => 10,
            CellKind::Wedge => 6,
            CellKind::Hexahedron => 8,
            CellKind::QuadraticHexahedron => 20,
            CellKind::Other(_) => return None,
        })
    }
}

/// One cell: its kind and node indices (into [`MeshModes::coords`]), VTK node order.
#[derive(Debug, Clone, PartialEq)]
pub struct Cell {
    pub kind: CellKind,
    pub nodes: Vec<usize>,
}

/// One mode as the file gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct RawMode {
    /// Natural frequency in cycles per second (negative values: a rigid mode computed slightly
    /// below zero).
    pub frequency_hz: f64,
    /// phi^T M phi of the vectors as stored, in the file's units; `None`: mass-normalized.
    pub modal_mass: Option<f64>,
    /// Displacement per node (file length units per modal unit); `None` where the file gives none.
    pub displacement: Vec<Option<[f64; 3]>>,
}

/// Nodes, cells and modes of an external modal analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshModes {
    pub path: PathBuf,
    /// The file's node numbers (1-based in CalculiX; the point index + 1 in a .vtu).
    pub node_ids: Vec<u64>,
    /// Node coordinates in the file's length unit.
    pub coords: Vec<[f64; 3]>,
    pub cells: Vec<Cell>,
    /// In the order of the file (ascending frequency for every FE tool we know).
    pub modes: Vec<RawMode>,
    /// Per-point scalar fields of a .vtu (named node sets: non-zero marks a member).
    pub point_scalars: Vec<(String, Vec<f64>)>,
}

impl MeshModes {
    /// Index of node number `id`.
    pub fn index_of(&self, id: u64) -> Option<usize> {
        // Node numbers are usually 1..=n in order; fall back to a search.
        let guess = id.checked_sub(1).map(|g| g as usize);
        match guess {
            Some(g) if self.node_ids.get(g) == Some(&id) => Some(g),
            _ => self.node_ids.iter().position(|&n| n == id),
        }
    }
}
