//! The candidate surface of an imported model and the resampling of mode shapes onto the tensor
//! grid that [`SurfaceModes`](stage_fe::SurfaceModes) (placement, the reduced model) uses.
//!
//! Why resample: placement and the reduced model read mode shapes through `SurfaceModes`, a tensor
//! grid `x_m` x `y_m` with bilinear `w_at`; an imported surface is any set of element faces
//! (quadratic bricks, tetrahedra, shells, holes, non-rectangular outlines). The grid lines are the
//! surface nodes' own coordinate lines by default, so every surface node is a grid node and keeps
//! its value exactly; grid nodes that are no FE node (the face centres of 20-node bricks, crossings
//! of lines of different faces) get the value of the FE field itself, the face's own shape
//! functions (3/6-node triangles, 4/8-node quadrilaterals) at that point. Grid nodes outside every
//! face are off the surface: they are never placement candidates ([`Resampled::on_surface`]), and
//! carry the nearest surface node's value only so that bilinear interpolation next to the boundary
//! stays bounded.

use crate::error::{ImportError, Result};
use crate::mesh::{CellKind, MeshModes};
use std::collections::{BTreeSet, HashMap};

/// A face's interpolation family.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaceKind {
    Tri3,
    Tri6,
    Quad4,
    Quad8,
}

/// A surface face: kind, node indices (corners then mid-edge nodes) and in-plane coordinates of
/// the nodes in the placement frame (metres).
#[derive(Debug, Clone, PartialEq)]
pub struct Face {
    pub kind: FaceKind,
    pub nodes: Vec<usize>,
    pub points: Vec<[f64; 2]>,
    bbox: [f64; 4],
}

/// The faces of a cell (VTK node order), as (kind, local node indices).
fn cell_faces(kind: CellKind) -> Vec<(FaceKind, Vec<usize>)> {
    use FaceKind::*;
    let v = |k, n: &[usize]| (k, n.to_vec());
    match kind {
        CellKind::Triangle => vec![v(Tri3, &[0, 1, 2])],
        CellKind::Quad => vec![v(Quad4, &[0, 1, 2, 3])],
        CellKind::QuadraticTriangle => vec![v(Tri6, &[0, 1, 2, 3, 4, 5])],
        CellKind::QuadraticQuad => vec![v(Quad8, &[0, 1, 2, 3, 4, 5, 6, 7])],
        CellKind::Tetra => vec![
            v(Tri3, &[0, 1, 2]),
            v(Tri3, &[0, 1, 3]),
            v(Tri3, &[1, 2, 3]),
            v(Tri3, &[2, 0, 3]),
        ],
        CellKind::QuadraticTetra => vec![
            v(Tri6, &[0, 1, 2, 4, 5, 6]),
            v(Tri6, &[0, 1, 3, 4, 8, 7]),
            v(Tri6, &[1, 2, 3, 5, 9, 8]),
            v(Tri6, &[2, 0, 3, 6, 7, 9]),
        ],
        CellKind::Wedge => vec![
            v(Tri3, &[0, 1, 2]),
            v(Tri3, &[3, 4, 5]),
            v(Quad4, &[0, 1, 4, 3]),
            v(Quad4, &[1, 2, 5, 4]),
            v(Quad4, &[2, 0, 3, 5]),
        ],
        CellKind::Hexahedron => vec![
            v(Quad4, &[0, 1, 2, 3]),
            v(Quad4, &[4, 5, 6, 7]),
            v(Quad4, &[0, 1, 5, 4]),
            v(Quad4, &[1, 2, 6, 5]),
            v(Quad4, &[2, 3, 7, 6]),
            v(Quad4, &[3, 0, 4, 7]),
        ],
        CellKind::QuadraticHexahedron => vec![
            v(Quad8, &[0, 1, 2, 3, 8, 9, 10, 11]),
            v(Quad8, &[4, 5, 6, 7, 12, 13, 14, 15]),
            v(Quad8, &[0, 1, 5, 4, 8, 17, 12, 16]),
            v(Quad8, &[1, 2, 6, 5, 9, 18, 13, 17]),
            v(Quad8, &[2, 3, 7, 6, 10, 19, 14, 18]),
            v(Quad8, &[3, 0, 4, 7, 11, 16, 15, 19]),
        ],
        CellKind::Other(_) => Vec::new(),
    }
}

/// Shape functions of a face at local coordinates `(r, s)` (triangles: area coordinates r, s;
/// quadrilaterals: [-1, 1]^2).
fn shape(kind: FaceKind, r: f64, s: f64) -> Vec<f64> {
    match kind {
        FaceKind::Tri3 => vec![1.0 - r - s, r, s],
        FaceKind::Tri6 => {
            let l = [1.0 - r - s, r, s];
            vec![
                l[0] * (2.0 * l[0] - 1.0),
                l[1] * (2.0 * l[1] - 1.0),
                l[2] * (2.0 * l[2] - 1.0),
                4.0 * l[0] * l[1],
                4.0 * l[1] * l[2],
                4.0 * l[2] * l[0],
            ]
        }
        FaceKind::Quad4 => QUAD_CORNERS
            .iter()
            .map(|&[a, b]| 0.25 * (1.0 + a * r) * (1.0 + b * s))
            .collect(),
        FaceKind::Quad8 => {
            let mut n: Vec<f64> = QUAD_CORNERS
                .iter()
                .map(|&[a, b]| 0.25 * (1.0 + a * r) * (1.0 + b * s) * (a * r + b * s - 1.0))
                .collect();
            n.push(0.5 * (1.0 - r * r) * (1.0 - s));
            n.push(0.5 * (1.0 + r) * (1.0 - s * s));
            n.push(0.5 * (1.0 - r * r) * (1.0 + s));
            n.push(0.5 * (1.0 - r) * (1.0 - s * s));
            n
        }
    }
}

const QUAD_CORNERS: [[f64; 2]; 4] = [[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]];

impl Face {
    fn new(kind: FaceKind, nodes: Vec<usize>, points: Vec<[f64; 2]>) -> Self {
        let mut bbox = [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for p in &points {
            bbox[0] = bbox[0].min(p[0]);
            bbox[1] = bbox[1].max(p[0]);
            bbox[2] = bbox[2].min(p[1]);
            bbox[3] = bbox[3].max(p[1]);
        }
        Face {
            kind,
            nodes,
            points,
            bbox,
        }
    }

    /// The face's shape-function weights at `p`, when `p` lies on the face (within `tol` metres).
    pub fn weights_at(&self, p: [f64; 2], tol: f64) -> Option<Vec<f64>> {
        let b = &self.bbox;
        if p[0] < b[0] - tol || p[0] > b[1] + tol || p[1] < b[2] - tol || p[1] > b[3] + tol {
            return None;
        }
        let map = |r: f64, s: f64| {
            let n = shape(self.kind, r, s);
            let mut x = [0.0; 2];
            for (w, q) in n.iter().zip(&self.points) {
                x[0] += w * q[0];
                x[1] += w * q[1];
            }
            x
        };
        let triangle = matches!(self.kind, FaceKind::Tri3 | FaceKind::Tri6);
        let (mut r, mut s) = if triangle {
            (1.0 / 3.0, 1.0 / 3.0)
        } else {
            (0.0, 0.0)
        };
        let size = (b[1] - b[0]).max(b[3] - b[2]).max(f64::MIN_POSITIVE);
        let h = 1e-6;
        // Newton on the face's map; stop at rounding level or when the residual stops falling.
        let mut last = f64::INFINITY;
        for _ in 0..40 {
            let x = map(r, s);
            let f = [x[0] - p[0], x[1] - p[1]];
            let res = f[0].hypot(f[1]);
            if res <= 4.0 * f64::EPSILON * size || res >= last {
                break;
            }
            last = res;
            let (xr1, xr0) = (map(r + h, s), map(r - h, s));
            let (xs1, xs0) = (map(r, s + h), map(r, s - h));
            let j = [
                [(xr1[0] - xr0[0]) / (2.0 * h), (xs1[0] - xs0[0]) / (2.0 * h)],
                [(xr1[1] - xr0[1]) / (2.0 * h), (xs1[1] - xs0[1]) / (2.0 * h)],
            ];
            let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
            if det.abs() <= f64::MIN_POSITIVE || !det.is_finite() {
                return None; // a face seen edge-on (perpendicular to the surface plane)
            }
            r -= (j[1][1] * f[0] - j[0][1] * f[1]) / det;
            s -= (-j[1][0] * f[0] + j[0][0] * f[1]) / det;
            if !(r.is_finite() && s.is_finite()) || r.abs() > 10.0 || s.abs() > 10.0 {
                return None;
            }
        }
        let x = map(r, s);
        if (x[0] - p[0]).hypot(x[1] - p[1]) > tol.max(1e-9 * size) {
            return None;
        }
        let eps = tol / size + 1e-9;
        let inside = if triangle {
            r >= -eps && s >= -eps && r + s <= 1.0 + eps
        } else {
            r.abs() <= 1.0 + eps && s.abs() <= 1.0 + eps
        };
        inside.then(|| shape(self.kind, r, s))
    }
}

/// How the resampling grid is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GridChoice {
    /// The distinct x and y coordinates of the surface nodes (default).
    NodeLines,
    /// Uniform lines at this spacing (metres) over the surface's bounding box.
    Step(f64),
}

/// The selected surface: nodes, in-plane coordinates in the placement frame, faces.
#[derive(Debug, Clone)]
pub struct Surface {
    /// Indices into the mesh of the surface nodes.
    pub nodes: Vec<usize>,
    /// In-plane coordinates (metres, placement frame) of `nodes`.
    pub points: Vec<[f64; 2]>,
    pub faces: Vec<Face>,
    /// Placement frame origin in file coordinates (file length units).
    pub origin: [f64; 2],
    /// Height of the surface plane (file length units).
    pub z: f64,
    /// Geometric tolerance in metres.
    pub tol_m: f64,
    index: FaceIndex,
}

/// The largest resampling grid (nodes) the import builds.
pub const MAX_GRID_NODES: usize = 250_000;

/// Buckets of a uniform grid over the faces' bounding boxes: the faces a point may lie on.
#[derive(Debug, Clone, Default)]
struct FaceIndex {
    lo: [f64; 2],
    cell: f64,
    n: [usize; 2],
    buckets: Vec<Vec<usize>>,
}

impl FaceIndex {
    fn new(faces: &[Face], tol: f64) -> Self {
        if faces.is_empty() {
            return FaceIndex::default();
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for f in faces {
            lo = [lo[0].min(f.bbox[0]), lo[1].min(f.bbox[2])];
            hi = [hi[0].max(f.bbox[1]), hi[1].max(f.bbox[3])];
        }
        let span = [(hi[0] - lo[0]).max(tol), (hi[1] - lo[1]).max(tol)];
        let cell = (span[0] * span[1] / faces.len() as f64).sqrt().max(tol);
        let n = [
            ((span[0] / cell).ceil() as usize).clamp(1, 1024),
            ((span[1] / cell).ceil() as usize).clamp(1, 1024),
        ];
        let cell = (span[0] / n[0] as f64).max(span[1] / n[1] as f64);
        let mut index = FaceIndex {
            lo,
            cell,
            n,
            buckets: vec![Vec::new(); n[0] * n[1]],
        };
        for (k, f) in faces.iter().enumerate() {
            let (i0, j0) = index.bucket(f.bbox[0] - tol, f.bbox[2] - tol);
            let (i1, j1) = index.bucket(f.bbox[1] + tol, f.bbox[3] + tol);
            for j in j0..=j1 {
                for i in i0..=i1 {
                    index.buckets[j * n[0] + i].push(k);
                }
            }
        }
        index
    }

    fn bucket(&self, x: f64, y: f64) -> (usize, usize) {
        let at = |v: f64, lo: f64, n: usize| {
            (((v - lo) / self.cell).floor().max(0.0) as usize).min(n - 1)
        };
        (at(x, self.lo[0], self.n[0]), at(y, self.lo[1], self.n[1]))
    }

    fn candidates(&self, p: [f64; 2]) -> &[usize] {
        if self.buckets.is_empty() {
            return &[];
        }
        let (i, j) = self.bucket(p[0], p[1]);
        &self.buckets[j * self.n[0] + i]
    }
}

impl Surface {
    /// The face `p` lies on and its shape-function weights there.
    pub fn face_at(&self, p: [f64; 2]) -> Option<(&Face, Vec<f64>)> {
        self.index.candidates(p).iter().find_map(|&k| {
            let f = &self.faces[k];
            f.weights_at(p, self.tol_m).map(|w| (f, w))
        })
    }

    /// The surface of nodes `nodes` of `mesh`: faces of the cells whose nodes all belong to it.
    /// `scale` converts file lengths to metres; `origin` (file units) defaults to the centre of the
    /// nodes' bounding box.
    pub fn new(
        mesh: &MeshModes,
        nodes: Vec<usize>,
        scale: f64,
        origin: Option<[f64; 2]>,
        tol_m: f64,
    ) -> Result<Self> {
        if nodes.len() < 3 {
            return Err(ImportError::Missing {
                path: mesh.path.clone(),
                what: format!(
                    "the surface selection has {} node(s); at least 3 are needed",
                    nodes.len()
                ),
            });
        }
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        let mut z = 0.0;
        for &n in &nodes {
            let c = mesh.coords[n];
            for k in 0..2 {
                lo[k] = lo[k].min(c[k]);
                hi[k] = hi[k].max(c[k]);
            }
            z += c[2];
        }
        z /= nodes.len() as f64;
        let origin = origin.unwrap_or([0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])]);
        let to_frame = |c: [f64; 3]| [(c[0] - origin[0]) * scale, (c[1] - origin[1]) * scale];
        let points: Vec<[f64; 2]> = nodes.iter().map(|&n| to_frame(mesh.coords[n])).collect();
        check_distinct(mesh, &nodes, &points, tol_m)?;
        let member: BTreeSet<usize> = nodes.iter().copied().collect();
        let mut seen = BTreeSet::new();
        let mut faces = Vec::new();
        for cell in &mesh.cells {
            for (kind, local) in cell_faces(cell.kind) {
                let face_nodes: Vec<usize> = local.iter().map(|&i| cell.nodes[i]).collect();
                if !face_nodes.iter().all(|n| member.contains(n)) {
                    continue;
                }
                let mut key = face_nodes.clone();
                key.sort_unstable();
                if !seen.insert(key) {
                    continue;
                }
                let pts = face_nodes
                    .iter()
                    .map(|&n| to_frame(mesh.coords[n]))
                    .collect();
                faces.push(Face::new(kind, face_nodes, pts));
            }
        }
        let index = FaceIndex::new(&faces, tol_m);
        Ok(Surface {
            nodes,
            points,
            faces,
            origin,
            z,
            tol_m,
            index,
        })
    }

    /// Whether the in-plane point lies on the surface: on a face, or, for a surface without faces
    /// (a file without cells whose nodes form a complete tensor grid), inside its bounding box.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        if self.faces.is_empty() {
            let (lo, hi) = self.bbox();
            return p[0] >= lo[0] - self.tol_m
                && p[0] <= hi[0] + self.tol_m
                && p[1] >= lo[1] - self.tol_m
                && p[1] <= hi[1] + self.tol_m;
        }
        self.face_at(p).is_some()
    }

    fn bbox(&self) -> ([f64; 2], [f64; 2]) {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in &self.points {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        (lo, hi)
    }

    /// Resamples nodal fields (one value per surface node, per field) onto a tensor grid.
    pub fn resample(
        &self,
        mesh: &MeshModes,
        grid: GridChoice,
        fields: &[Vec<f64>],
    ) -> Result<Resampled> {
        let (lo, hi) = self.bbox();
        let (x_m, y_m) = match grid {
            GridChoice::NodeLines => (
                cluster(self.points.iter().map(|p| p[0]), self.tol_m),
                cluster(self.points.iter().map(|p| p[1]), self.tol_m),
            ),
            GridChoice::Step(h) => {
                let count = |a: f64, b: f64| ((b - a) / h).round().max(1.0) + 1.0;
                if count(lo[0], hi[0]) * count(lo[1], hi[1]) > MAX_GRID_NODES as f64 {
                    return Err(ImportError::Spec {
                        path: mesh.path.clone(),
                        what: format!(
                            "surface.grid_step = {h} m makes a grid of more than {MAX_GRID_NODES} nodes: choose a coarser step"
                        ),
                    });
                }
                (uniform(lo[0], hi[0], h), uniform(lo[1], hi[1], h))
            }
        };
        let (nx, ny) = (x_m.len(), y_m.len());
        if nx * ny > MAX_GRID_NODES {
            return Err(ImportError::Spec {
                path: mesh.path.clone(),
                what: format!(
                    "the surface nodes' coordinate lines make a {nx} x {ny} grid (more than {MAX_GRID_NODES} nodes: an unstructured surface mesh): set surface.grid_step"
                ),
            });
        }
        if nx < 2 || ny < 2 {
            return Err(ImportError::Missing {
                path: mesh.path.clone(),
                what: format!(
                    "the surface spans {nx} x {ny} grid line(s): it must extend in x and in y (is the surface plane horizontal, z = const?)"
                ),
            });
        }
        // Surface nodes sitting on grid nodes keep their own values.
        let mut at_node: HashMap<(usize, usize), usize> = HashMap::new();
        for (k, p) in self.points.iter().enumerate() {
            if let (Some(i), Some(j)) = (
                find_line(&x_m, p[0], self.tol_m),
                find_line(&y_m, p[1], self.tol_m),
            ) {
                at_node.entry((i, j)).or_insert(k);
            }
        }
        let local: HashMap<usize, usize> = self
            .nodes
            .iter()
            .enumerate()
            .map(|(k, &n)| (n, k))
            .collect();
        let n_grid = nx * ny;
        let mut values = vec![vec![0.0; n_grid]; fields.len()];
        let mut on_surface = vec![true; n_grid];
        let mut missing = Vec::new();
        for (j, &y) in y_m.iter().enumerate() {
            for (i, &x) in x_m.iter().enumerate() {
                let g = j * nx + i;
                if let Some(&k) = at_node.get(&(i, j)) {
                    for (v, f) in values.iter_mut().zip(fields) {
                        v[g] = f[k];
                    }
                    continue;
                }
                let p = [x, y];
                let hit = self.face_at(p);
                match hit {
                    Some((face, w)) => {
                        for (v, f) in values.iter_mut().zip(fields) {
                            v[g] = face
                                .nodes
                                .iter()
                                .zip(&w)
                                .map(|(n, wi)| wi * f[local[n]])
                                .sum();
                        }
                    }
                    None => {
                        on_surface[g] = false;
                        missing.push(g);
                    }
                }
            }
        }
        if self.faces.is_empty() && !missing.is_empty() {
            return Err(ImportError::Missing {
                path: mesh.path.clone(),
                what: format!(
                    "the {} surface nodes do not form a complete tensor grid ({} of its {n_grid} grid points have no node) and the file has no cells to interpolate over: add the cells",
                    self.nodes.len(),
                    missing.len()
                ),
            });
        }
        for &g in &missing {
            let p = [x_m[g % nx], y_m[g / nx]];
            let nearest = (0..self.points.len())
                .min_by(|&a, &b| {
                    let d = |k: usize| (self.points[k][0] - p[0]).hypot(self.points[k][1] - p[1]);
                    d(a).total_cmp(&d(b))
                })
                .expect("at least 3 surface nodes");
            for (v, f) in values.iter_mut().zip(fields) {
                v[g] = f[nearest];
            }
        }
        Ok(Resampled {
            x_m,
            y_m,
            values,
            on_surface,
        })
    }
}

/// Fields on the resampling grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Resampled {
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    /// Per field, `values[f][iy * nx + ix]`.
    pub values: Vec<Vec<f64>>,
    /// Whether each grid node lies on the imported surface (a placement candidate).
    pub on_surface: Vec<bool>,
}

/// Sorted distinct values, merging neighbours closer than `tol` (the first of a run represents it).
fn cluster(values: impl Iterator<Item = f64>, tol: f64) -> Vec<f64> {
    let mut v: Vec<f64> = values.collect();
    v.sort_by(f64::total_cmp);
    let mut out: Vec<f64> = Vec::new();
    let mut run_start = f64::NEG_INFINITY;
    for x in v {
        if x - run_start > tol {
            out.push(x);
            run_start = x;
        }
    }
    out
}

fn uniform(a: f64, b: f64, h: f64) -> Vec<f64> {
    let n = ((b - a) / h).round().max(1.0) as usize;
    (0..=n).map(|k| a + (b - a) * k as f64 / n as f64).collect()
}

fn find_line(lines: &[f64], v: f64, tol: f64) -> Option<usize> {
    let i = lines.partition_point(|&l| l < v - tol);
    (i < lines.len() && (lines[i] - v).abs() <= tol).then_some(i)
}

/// Two surface nodes at one in-plane position make the field ambiguous (an unmerged mesh).
fn check_distinct(mesh: &MeshModes, nodes: &[usize], points: &[[f64; 2]], tol: f64) -> Result<()> {
    let cell = tol.max(f64::MIN_POSITIVE) * 4.0;
    let mut buckets: HashMap<(i64, i64), Vec<usize>> = HashMap::new();
    for (k, p) in points.iter().enumerate() {
        let key = ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64);
        for dx in -1..=1 {
            for dy in -1..=1 {
                if let Some(others) = buckets.get(&(key.0 + dx, key.1 + dy)) {
                    for &o in others {
                        let q = points[o];
                        if (q[0] - p[0]).hypot(q[1] - p[1]) <= tol {
                            let (a, b) = (mesh.node_ids[nodes[o]], mesh.node_ids[nodes[k]]);
                            let c = mesh.coords[nodes[k]];
                            return Err(ImportError::DuplicateNodes {
                                path: mesh.path.clone(),
                                what: format!(
                                    "surface nodes {a} and {b} coincide at ({}, {}, {}) (merge the mesh's coincident nodes)",
                                    c[0], c[1], c[2]
                                ),
                            });
                        }
                    }
                }
            }
        }
        buckets.entry(key).or_default().push(k);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shape_functions_are_partitions_of_unity_and_interpolate_their_nodes() {
        let nodes: [(FaceKind, Vec<[f64; 2]>); 4] = [
            (FaceKind::Tri3, vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
            (
                FaceKind::Tri6,
                vec![
                    [0.0, 0.0],
                    [1.0, 0.0],
                    [0.0, 1.0],
                    [0.5, 0.0],
                    [0.5, 0.5],
                    [0.0, 0.5],
                ],
            ),
            (FaceKind::Quad4, QUAD_CORNERS.to_vec()),
            (
                FaceKind::Quad8,
                [
                    QUAD_CORNERS.to_vec(),
                    vec![[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]],
                ]
                .concat(),
            ),
        ];
        for (kind, local) in nodes {
            for (i, p) in local.iter().enumerate() {
                let n = shape(kind, p[0], p[1]);
                for (j, v) in n.iter().enumerate() {
                    assert!(
                        (v - if i == j { 1.0 } else { 0.0 }).abs() < 1e-14,
                        "{kind:?}"
                    );
                }
            }
            let s: f64 = shape(kind, 0.2, 0.3).iter().sum();
            assert!((s - 1.0).abs() < 1e-14);
        }
    }

    #[test]
    fn a_distorted_quad8_face_reproduces_a_quadratic_field() {
        // An 8-node parallelogram face (affine map): every quadratic in (x, y) is quadratic in the
        // local coordinates, so the serendipity face reproduces it exactly.
        let corners = [[0.0, 0.0], [2.0, 0.2], [2.5, 1.7], [0.5, 1.5]];
        let mid = |a: [f64; 2], b: [f64; 2]| [0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])];
        let mut pts = corners.to_vec();
        for k in 0..4 {
            pts.push(mid(corners[k], corners[(k + 1) % 4]));
        }
        let face = Face::new(FaceKind::Quad8, (0..8).collect(), pts.clone());
        let f = |p: [f64; 2]| 1.0 + 0.5 * p[0] - 2.0 * p[1] + 0.7 * p[0] * p[1] + 0.3 * p[0] * p[0];
        let nodal: Vec<f64> = pts.iter().map(|&p| f(p)).collect();
        for p in [[1.0, 0.8], [0.3, 0.2], [2.1, 1.2]] {
            let w = face.weights_at(p, 1e-12).expect("inside");
            let v: f64 = w.iter().zip(&nodal).map(|(a, b)| a * b).sum();
            assert!((v - f(p)).abs() < 1e-9, "{p:?}: {v} vs {}", f(p));
        }
        assert!(face.weights_at([3.0, 0.5], 1e-9).is_none());
        assert!(face.weights_at([-0.5, 0.1], 1e-9).is_none());
    }
}
