//! Structured hexahedral mesh of the stage that morphs with theta_p.
//!
//! The stage is a union of axis-aligned boxes (plate, ribs, magnets), so it is meshed exactly by the
//! tensor grid of its feature lines: x and y lines at the plate edges, every rib face and every
//! magnet edge and centre (the actuator point), z lines at the top surface, the plate bottom, the
//! magnets' bottom and the ribs' bottom, each segment subdivided. Every grid cell is classified by
//! its centre: plate, magnet (the magnet wins where it overlaps a rib), rib, or void; the occupied
//! cells are the elements, so the FE mass equals the solid's exactly and every junction (rib-plate
//! T, rib crossings, ribs continuing below a magnet) is the solid's own.
//!
//! A [`MeshTopology`] fixes the order of the feature lines and the element count of every segment
//! (from the spec's mesh density, evaluated once). While theta_p changes without reordering the
//! features, the same topology yields meshes with identical connectivity whose nodes just move:
//! the optimizer sees a smooth objective, and assembly reuses its sparsity pattern.

use crate::geometry::{Occupant, RibPlane, StageGeometry};
use crate::solid::{SolidMaterial, NODE_XI};
use anyhow::Result;
use stage_spec::{Material, MeshSpec};

/// Coordinates closer than this are the same feature line.
const MERGE_TOL_M: f64 = 1e-9;

/// One 8-node hexahedron: an axis-aligned box (node order as `NODE_XI` in `solid.rs`: the bottom
/// face counter-clockwise, then the top).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Element {
    pub nodes: [usize; 8],
    /// Index into [`Mesh::materials`].
    pub material: usize,
}

/// The top-surface grid of a stage mesh: the nodes at z = 0.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceGrid {
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    /// Node id of top-surface node (ix, iy) is `nodes[iy * x_m.len() + ix]`.
    pub nodes: Vec<usize>,
}

/// A hexahedral mesh.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub nodes_m: Vec<[f64; 3]>,
    pub elements: Vec<Element>,
    pub materials: Vec<SolidMaterial>,
    /// Names of the materials, for output (same order).
    pub material_names: Vec<String>,
    /// Present for stage meshes.
    pub surface: Option<SurfaceGrid>,
}

impl Mesh {
    /// The box `origin + [0, size]` meshed `counts[0] x counts[1] x counts[2]` (verification meshes:
    /// plates, beams, walls).
    pub fn block(
        origin_m: [f64; 3],
        size_m: [f64; 3],
        counts: [usize; 3],
        material: SolidMaterial,
    ) -> Mesh {
        let lines: [Vec<f64>; 3] = std::array::from_fn(|k| {
            (0..=counts[k])
                .map(|i| origin_m[k] + size_m[k] * i as f64 / counts[k] as f64)
                .collect()
        });
        let grid = GridBuilder::new(&lines[0], &lines[1], &lines[2]);
        grid.build(|_| Some(0), vec![material], vec!["block".into()], false)
    }

    /// Total mass of the elements.
    pub fn mass_kg(&self) -> f64 {
        self.elements
            .iter()
            .map(|e| self.materials[e.material].rho_kg_m3 * self.element_volume_m3(e))
            .sum()
    }

    /// Edge lengths [dx, dy, dz] of an element's box.
    pub fn element_size_m(&self, e: &Element) -> [f64; 3] {
        let (lo, hi) = (self.nodes_m[e.nodes[0]], self.nodes_m[e.nodes[6]]);
        std::array::from_fn(|k| hi[k] - lo[k])
    }

    fn element_volume_m3(&self, e: &Element) -> f64 {
        self.element_size_m(e).iter().product()
    }
}

/// Builds a hexahedral mesh from occupied cells of a tensor grid.
struct GridBuilder<'a> {
    lines: [&'a [f64]; 3],
}

impl<'a> GridBuilder<'a> {
    fn new(x: &'a [f64], y: &'a [f64], z: &'a [f64]) -> Self {
        GridBuilder { lines: [x, y, z] }
    }

    /// The mesh of the cells whose centre `material_at` assigns a material. With `top_surface`,
    /// the nodes of the highest z line come first, numbered `iy * nx + ix` (all must be used).
    fn build(
        &self,
        material_at: impl Fn([f64; 3]) -> Option<usize>,
        materials: Vec<SolidMaterial>,
        material_names: Vec<String>,
        top_surface: bool,
    ) -> Mesh {
        let [x, y, z] = self.lines;
        let (nx, ny, nz) = (x.len(), y.len(), z.len());
        let grid_id = |i: usize, j: usize, k: usize| (k * ny + j) * nx + i;
        let mut cells = Vec::new();
        let mut used = vec![false; nx * ny * nz];
        for k in 0..nz - 1 {
            for j in 0..ny - 1 {
                for i in 0..nx - 1 {
                    let centre = [
                        0.5 * (x[i] + x[i + 1]),
                        0.5 * (y[j] + y[j + 1]),
                        0.5 * (z[k] + z[k + 1]),
                    ];
                    if let Some(material) = material_at(centre) {
                        let corners = NODE_XI.map(|xi| {
                            let o = |v: f64| usize::from(v > 0.0);
                            grid_id(i + o(xi[0]), j + o(xi[1]), k + o(xi[2]))
                        });
                        corners.iter().for_each(|&c| used[c] = true);
                        cells.push((corners, material));
                    }
                }
            }
        }
        let mut node_of = vec![usize::MAX; nx * ny * nz];
        let mut nodes_m = Vec::new();
        let mut number = |g: usize, nodes_m: &mut Vec<[f64; 3]>| {
            if used[g] && node_of[g] == usize::MAX {
                let (i, j, k) = (g % nx, (g / nx) % ny, g / (nx * ny));
                node_of[g] = nodes_m.len();
                nodes_m.push([x[i], y[j], z[k]]);
            }
        };
        if top_surface {
            for j in 0..ny {
                for i in 0..nx {
                    number(grid_id(i, j, nz - 1), &mut nodes_m);
                }
            }
        }
        for g in 0..nx * ny * nz {
            number(g, &mut nodes_m);
        }
        let elements = cells
            .into_iter()
            .map(|(corners, material)| Element {
                nodes: corners.map(|c| node_of[c]),
                material,
            })
            .collect();
        let surface = top_surface.then(|| SurfaceGrid {
            x_m: x.to_vec(),
            y_m: y.to_vec(),
            nodes: (0..nx * ny).collect(),
        });
        Mesh {
            nodes_m,
            elements,
            materials,
            material_names,
            surface,
        }
    }
}

/// Ordered, merged feature lines along one axis with the subdivision of each segment.
///
/// A mirrored axis (the in-plane axes of a stage symmetric about the origin) holds the half
/// `[0, h]` only, its first line the centre line 0, and its nodes are the half's mirrored: the
/// mesh is exactly symmetric and has a node line on the mirror plane, so a quarter of it is a
/// quarter model of the whole (see [`MeshTopology::quarter_mesh`]).
#[derive(Debug, Clone, PartialEq)]
struct AxisTopology {
    /// Feature labels of each line, in ascending coordinate order.
    labels: Vec<Vec<u32>>,
    /// Per segment: its interior node positions as fractions of its length (ascending in (0, 1)).
    fractions: Vec<Vec<f64>>,
    mirrored: bool,
}

/// A labelled feature coordinate.
type Feature = (u32, f64);

/// Sorts features and merges coincident ones: (labels per line, coordinate per line).
fn merge_features(mut features: Vec<Feature>) -> (Vec<Vec<u32>>, Vec<f64>) {
    features.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    let mut labels: Vec<Vec<u32>> = Vec::new();
    let mut coords: Vec<f64> = Vec::new();
    for (label, v) in features {
        match coords.last() {
            Some(&last) if (v - last).abs() <= MERGE_TOL_M => {
                labels.last_mut().unwrap().push(label)
            }
            _ => {
                labels.push(vec![label]);
                coords.push(v);
            }
        }
    }
    // Coincident features can arrive in either order (rounding), so a line's labels are a set.
    labels.iter_mut().for_each(|l| l.sort_unstable());
    (labels, coords)
}

/// The features of the half `[0, h]` with the centre line, when `features` are mirror-symmetric
/// about 0; `None` otherwise.
fn mirror_half(features: &[Feature]) -> Option<Vec<Feature>> {
    let (_, coords) = merge_features(features.to_vec());
    let n = coords.len();
    let symmetric = (0..n).all(|i| (coords[i] + coords[n - 1 - i]).abs() <= MERGE_TOL_M);
    symmetric.then(|| {
        let mut half: Vec<Feature> = features
            .iter()
            .copied()
            .filter(|f| f.1 > MERGE_TOL_M)
            .collect();
        half.push((label::CENTRE, 0.0));
        half
    })
}

impl AxisTopology {
    /// The topology of `features`; with `mirror`, a mirrored one when they are symmetric.
    fn new(
        features: Vec<Feature>,
        mirror: bool,
        fractions_of: impl Fn(&[Vec<u32>], &[f64]) -> Vec<Vec<f64>>,
    ) -> Self {
        let half = mirror.then(|| mirror_half(&features)).flatten();
        let mirrored = half.is_some();
        let (labels, coords) = merge_features(half.unwrap_or(features));
        let fractions = fractions_of(&labels, &coords);
        AxisTopology {
            labels,
            fractions,
            mirrored,
        }
    }

    /// Node lines along the axis (of the whole stage for a mirrored axis).
    fn line_count(&self) -> usize {
        let half = 1 + self.fractions.iter().map(|f| f.len() + 1).sum::<usize>();
        if self.mirrored {
            2 * half - 1
        } else {
            half
        }
    }

    /// Node lines from the line labelled `label` to the last one.
    fn lines_from(&self, label: u32) -> usize {
        let first = self
            .labels
            .iter()
            .position(|l| l.contains(&label))
            .unwrap_or(0);
        1 + self.fractions[first..]
            .iter()
            .map(|f| f.len() + 1)
            .sum::<usize>()
    }

    /// Node coordinates of the features `features` under this topology, or `None` when their order
    /// differs from the topology's (or a mirrored topology meets features that are not symmetric).
    fn nodes(&self, features: Vec<Feature>) -> Option<Vec<f64>> {
        let features = if self.mirrored {
            mirror_half(&features)?
        } else {
            features
        };
        let (labels, mut coords) = merge_features(features);
        if labels != self.labels {
            return None;
        }
        if self.mirrored {
            coords[0] = 0.0;
        }
        let mut out = vec![coords[0]];
        for (seg, fractions) in self.fractions.iter().enumerate() {
            let (a, b) = (coords[seg], coords[seg + 1]);
            out.extend(fractions.iter().map(|f| a + (b - a) * f));
            out.push(b);
        }
        if self.mirrored {
            let mut full: Vec<f64> = out[1..].iter().rev().map(|v| -v).collect();
            full.extend(out);
            return Some(full);
        }
        Some(out)
    }
}

/// `n` equal parts.
fn uniform_fractions(n: usize) -> Vec<f64> {
    (1..n).map(|j| j as f64 / n as f64).collect()
}

/// Element count of a length at a target element size.
fn count_at(length_m: f64, size_m: f64) -> usize {
    (length_m / size_m - 1e-6).ceil().max(1.0) as usize
}

/// Subdivision of a segment of `length_m` at the target `size_m`, graded towards either end whose
/// smallest element size is given (sizes doubling away from it up to `size_m`).
fn graded_fractions(length_m: f64, size_m: f64, start: Option<f64>, end: Option<f64>) -> Vec<f64> {
    let ramp = |h_min: Option<f64>| -> Vec<f64> {
        let mut sizes = Vec::new();
        let mut h = h_min.unwrap_or(size_m);
        while h < size_m * (1.0 - 1e-9) {
            sizes.push(h);
            h *= 2.0;
        }
        sizes
    };
    let (left, right) = (ramp(start), ramp(end));
    let graded: f64 = left.iter().chain(&right).sum();
    let middle = length_m - graded;
    if middle < size_m * 0.5 {
        // Too short to grade (a rib face or another feature line lies close by and bounds the
        // elements already): uniform at the element size, as lines through a rib cost its whole
        // length and height.
        return uniform_fractions(count_at(length_m, size_m));
    }
    let n_middle = count_at(middle, size_m);
    let sizes = left
        .iter()
        .copied()
        .chain(std::iter::repeat_n(middle / n_middle as f64, n_middle))
        .chain(right.iter().rev().copied());
    let mut at = 0.0;
    let mut fractions: Vec<f64> = sizes
        .map(|h| {
            at += h;
            at / length_m
        })
        .collect();
    fractions.pop();
    fractions
}

/// Smallest element at a magnet's inner edge relative to the element size. The thin plate bends
/// sharply where it leaves the stiff magnet (a re-entrant corner of the solid): with uniform 4 mm
/// elements the twisting first mode of a 1 mm plate converged only linearly (46.3, 46.0, 45.7 Hz
/// at 4, 3, 2 mm against the graded CalculiX solid's 44.9 Hz).
const MAGNET_EDGE_GRADING: f64 = 8.0;

/// In-plane subdivision: uniform at the element size, graded towards the magnets' inner edges.
fn in_plane_fractions(labels: &[Vec<u32>], coords: &[f64], size_m: f64) -> Vec<Vec<f64>> {
    let half = coords[coords.len() - 1];
    let refined = |i: usize| {
        let magnet_edge = labels[i]
            .iter()
            .any(|&l| (label::MAGNET..label::RIB_END).contains(&l) && (l - label::MAGNET) % 3 != 1);
        (magnet_edge && coords[i].abs() < half - MERGE_TOL_M)
            .then_some(size_m / MAGNET_EDGE_GRADING)
    };
    let inside_rib = |i: usize| {
        labels[i].iter().any(|&l| {
            (label::RIB..label::MAGNET).contains(&l)
                && (l - label::RIB).is_multiple_of(3)
                && labels[i + 1].contains(&(l + 2))
        })
    };
    // The half of a rib centred on the mirror plane (a mirrored axis): the centre line, then the
    // rib's high face.
    let inside_centre_rib = |i: usize| {
        labels[i].contains(&label::CENTRE)
            && labels[i + 1]
                .iter()
                .any(|&l| (label::RIB..label::MAGNET).contains(&l) && (l - label::RIB) % 3 == 2)
    };
    coords
        .windows(2)
        .enumerate()
        .map(|(i, w)| {
            if inside_rib(i) {
                return uniform_fractions(member_count(
                    w[1] - w[0],
                    size_m,
                    MAX_HALF_SIZE_ELEMENTS,
                ));
            }
            if inside_centre_rib(i) {
                let whole = member_count(2.0 * (w[1] - w[0]), size_m, MAX_HALF_SIZE_ELEMENTS);
                return uniform_fractions(whole.div_ceil(2));
            }
            graded_fractions(w[1] - w[0], size_m, refined(i), refined(i + 1))
        })
        .collect()
}

/// Up to this many elements, a member (rib width, rib height) is split into elements of at most
/// half the element size.
const MAX_HALF_SIZE_ELEMENTS: usize = 4;

/// Elements across a member of `length_m`: at the element size, and up to `max_half` of them no
/// larger than half of it. A wide rib twists as a thick section, whose warping one or two
/// elements across cannot follow (8 mm ribs, 4 mm elements: the twisting first mode 3% stiff
/// with two across, 1.5% with four); a thin rib keeps one element across.
fn member_count(length_m: f64, size_m: f64, max_half: usize) -> usize {
    count_at(length_m, size_m).max(count_at(length_m, 0.5 * size_m).min(max_half))
}

/// Feature labels (stable identities, so a topology can recognise a reordering).
mod label {
    pub const EDGE: u32 = 0;
    /// The mirror plane's line of a mirrored axis.
    pub const CENTRE: u32 = 50;
    pub const RIB: u32 = 100; // + 3 * rib index + {0: low face, 2: high face}
    pub const MAGNET: u32 = 1000; // + 3 * block index + {0: low edge, 1: centre, 2: high edge}
    /// The ends of ribs shorter than the plate: + 2 * rib index + {0: start, 1: end}.
    pub const RIB_END: u32 = 1000 + 3 * crate::layout::MAX_BLOCKS as u32;
    pub const TOP: u32 = 0;
    pub const PLATE_BOTTOM: u32 = 1;
    /// + rib index.
    pub const RIB_BOTTOM: u32 = 100;
    /// + block index.
    pub const MAGNET_BOTTOM: u32 = 1000;
}

fn in_plane_features(g: &StageGeometry, plane: RibPlane) -> Vec<Feature> {
    let axis = plane.across_axis();
    let h = g.half_m[axis];
    let mut f = vec![(label::EDGE, -h), (label::EDGE + 1, h)];
    for (i, r) in g.ribs.iter().enumerate() {
        if r.plane == plane {
            let [lo, hi] = r.across_m();
            let base = label::RIB + 3 * i as u32;
            f.extend([(base, lo.max(-h)), (base + 2, hi.min(h))]);
        } else if r.extent_m.is_some() {
            let [start, end] = r.along_m(g.half_m);
            let base = label::RIB_END + 2 * i as u32;
            f.extend([(base, start), (base + 1, end)]);
        }
    }
    for (i, m) in g.blocks.iter().enumerate() {
        let base = label::MAGNET + 3 * i as u32;
        f.extend([
            (base, m.min_m[axis]),
            (base + 1, m.centre_m()[axis]),
            (base + 2, m.max_m[axis]),
        ]);
    }
    f
}

fn z_features(g: &StageGeometry) -> Vec<Feature> {
    let mut f = vec![(label::TOP, 0.0), (label::PLATE_BOTTOM, -g.t_b_m)];
    for (i, r) in g.ribs.iter().enumerate() {
        f.push((label::RIB_BOTTOM + i as u32, -g.t_b_m - r.height_m));
    }
    for (i, b) in g.blocks.iter().enumerate() {
        f.push((label::MAGNET_BOTTOM + i as u32, b.min_m[2]));
    }
    f
}

/// Which model of the stage a mesh is: the whole stage, its quarter x >= 0, y >= 0, or its half
/// x >= 0 (`HalfX`, a stage symmetric about x = 0 only) or y >= 0 (`HalfY`), solved per
/// symmetry class.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshModel {
    Full,
    Quarter,
    HalfX,
    HalfY,
}

impl MeshModel {
    /// The model of a stage mirror-symmetric about x = 0 (`mirrors[0]`) and/or y = 0.
    pub fn of_mirrors(mirrors: [bool; 2]) -> Self {
        match mirrors {
            [true, true] => MeshModel::Quarter,
            [true, false] => MeshModel::HalfX,
            [false, true] => MeshModel::HalfY,
            [false, false] => MeshModel::Full,
        }
    }

    /// Which mirror planes (x = 0, y = 0) cut the model.
    pub fn mirrors(self) -> [bool; 2] {
        match self {
            MeshModel::Full => [false, false],
            MeshModel::Quarter => [true, true],
            MeshModel::HalfX => [true, false],
            MeshModel::HalfY => [false, true],
        }
    }
}

/// The fixed part of a stage mesh: feature order and element counts per segment.
#[derive(Debug, Clone, PartialEq)]
pub struct MeshTopology {
    x: AxisTopology,
    y: AxisTopology,
    z: AxisTopology,
}

impl MeshTopology {
    /// The topology of `geometry` with element counts from the mesh density `mesh`.
    pub fn new(geometry: &StageGeometry, mesh: &MeshSpec) -> Self {
        let size_m = mesh.element_size_mm * 1e-3;
        let plane = |p: RibPlane| {
            let mirror = geometry.is_mirror_symmetric(p.across_axis());
            AxisTopology::new(in_plane_features(geometry, p), mirror, |l, c| {
                in_plane_fractions(l, c, size_m)
            })
        };
        let t_b_m = geometry.t_b_m;
        let z = AxisTopology::new(z_features(geometry), false, |_, c| {
            z_counts(c, t_b_m, size_m, mesh)
                .into_iter()
                .map(uniform_fractions)
                .collect()
        });
        MeshTopology {
            x: plane(RibPlane::X),
            y: plane(RibPlane::Y),
            z,
        }
    }

    /// Does `geometry` have this topology (same feature order)?
    pub fn matches(&self, geometry: &StageGeometry) -> bool {
        // A mirrored axis needs the solid symmetric, not only its feature lines (a rib height or
        // a block material may differ between mirror images).
        let symmetric = [&self.x, &self.y]
            .iter()
            .enumerate()
            .all(|(axis, t)| !t.mirrored || geometry.is_mirror_symmetric(axis));
        symmetric
            && self
                .x
                .nodes(in_plane_features(geometry, RibPlane::X))
                .is_some()
            && self
                .y
                .nodes(in_plane_features(geometry, RibPlane::Y))
                .is_some()
            && self.z.nodes(z_features(geometry)).is_some()
    }

    /// Bounds on the whole stage's DOFs, from the node lines alone (before any mesh is built):
    /// the plate's nodes (every grid node from the top down to the plate bottom) and every grid
    /// node.
    pub fn dof_bounds(&self) -> (usize, usize) {
        let (nx, ny) = (self.x.line_count(), self.y.line_count());
        let plate = nx * ny * self.z.lines_from(label::PLATE_BOTTOM);
        let grid = nx * ny * self.z.line_count();
        (3 * plate, 3 * grid)
    }

    /// Refuses a topology whose mesh would exceed `max_dofs` (the plate's DOFs alone do).
    pub fn check_size(&self, max_dofs: usize) -> Result<()> {
        let (plate, grid) = self.dof_bounds();
        if plate > max_dofs {
            anyhow::bail!(
                "the mesh would have at least {plate} DOFs (the plate alone; up to {grid} with \
                 ribs and magnets), above the limit of {max_dofs} ([mesh] max_dofs, or \
                 `--max-dofs` of `optimizer modes`): coarsen mesh.element_size_mm or raise the limit"
            );
        }
        Ok(())
    }

    /// Is the mesh mirror-symmetric about x = 0 and y = 0 with node lines on both planes (so
    /// [`MeshTopology::quarter_mesh`] exists)?
    pub fn is_mirror_symmetric(&self) -> bool {
        self.x.mirrored && self.y.mirrored
    }

    /// The mirror planes x = 0, y = 0 the mesh is symmetric about (each with a node line on it).
    pub fn mirrors(&self) -> [bool; 2] {
        [self.x.mirrored, self.y.mirrored]
    }

    /// The mesh of `geometry` under this topology: whole, its quarter or a half.
    pub fn model_mesh(&self, geometry: &StageGeometry, model: MeshModel) -> Result<Mesh> {
        let cut = model.mirrors();
        let have = self.mirrors();
        if (0..2).any(|a| cut[a] && !have[a]) {
            let plane = if cut[0] && !have[0] { "x = 0" } else { "y = 0" };
            anyhow::bail!(
                "the stage is not mirror-symmetric about {plane}, so it has no {} model (use the \
                 full model)",
                if model == MeshModel::Quarter {
                    "quarter"
                } else {
                    "half"
                }
            );
        }
        let [x_m, y_m, z_m] = self.model_lines(geometry, model)?;
        Ok(stage_mesh(geometry, &x_m, &y_m, &z_m))
    }

    /// The node lines along x, y and z (ascending) of the `model` mesh of `geometry` under this
    /// topology: the mesh is their tensor grid, so a design change that keeps the topology
    /// changes the element sizes only through these lines (what the design sensitivities use).
    /// A cut axis keeps its half from the mirror plane on.
    pub fn model_lines(&self, geometry: &StageGeometry, model: MeshModel) -> Result<[Vec<f64>; 3]> {
        let cut = model.mirrors();
        let (x_m, y_m, z_m) = self.lines(geometry)?;
        let half = |lines: Vec<f64>, c: bool| {
            if c {
                lines[lines.len() / 2..].to_vec()
            } else {
                lines
            }
        };
        Ok([half(x_m, cut[0]), half(y_m, cut[1]), z_m])
    }

    /// The quarter x >= 0, y >= 0 of the mesh of `geometry` (a mirror-symmetric topology): its
    /// elements are exactly the whole mesh's in that quarter, cells on the mirror planes split
    /// by the centre lines.
    pub fn quarter_mesh(&self, geometry: &StageGeometry) -> Result<Mesh> {
        self.model_mesh(geometry, MeshModel::Quarter)
    }

    /// The mesh of `geometry` under this topology.
    pub fn mesh(&self, geometry: &StageGeometry) -> Result<Mesh> {
        let (x_m, y_m, z_m) = self.lines(geometry)?;
        Ok(stage_mesh(geometry, &x_m, &y_m, &z_m))
    }

    /// The node lines along x, y and z of `geometry` under this topology.
    fn lines(&self, geometry: &StageGeometry) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        let axis = |topology: &AxisTopology, features: Vec<Feature>, name: &str| {
            let (labels, coords) = merge_features(features.clone());
            topology.nodes(features).ok_or_else(|| {
                anyhow::anyhow!(
                    "the design's feature lines along {name} are ordered differently from the mesh \
                     topology (design: {labels:?} at {coords:?} m; topology: {:?})",
                    topology.labels
                )
            })
        };
        let x_m = axis(&self.x, in_plane_features(geometry, RibPlane::X), "x")?;
        let y_m = axis(&self.y, in_plane_features(geometry, RibPlane::Y), "y")?;
        let z_m = axis(&self.z, z_features(geometry), "z")?;
        Ok((x_m, y_m, z_m))
    }
}

/// Element counts of the z segments (`z_ascending`: the merged z feature lines). The plate is split
/// at the element size. Below the plate (ribs and magnets) the total height H is split into at
/// least `min_rib_height_elements`, but into elements no shorter than half the element size (a
/// 1 mm rib is a thickening of the plate, not a wall with web modes), shared by length.
fn z_counts(z_ascending: &[f64], t_b_m: f64, size_m: f64, mesh: &MeshSpec) -> Vec<usize> {
    let plate_bottom = -t_b_m;
    let below = |z: f64| z < plate_bottom - MERGE_TOL_M;
    let height = plate_bottom - z_ascending[0];
    let total = if height > MERGE_TOL_M {
        let by_size = (height / size_m - 1e-6).ceil() as usize;
        let by_min = mesh
            .min_rib_height_elements
            .min((2.0 * height / size_m - 1e-6).ceil() as usize);
        by_size.max(by_min).max(1)
    } else {
        0
    };
    let mut counts: Vec<usize> = z_ascending
        .windows(2)
        .map(|w| {
            if below(w[0]) {
                ((total as f64 * (w[1] - w[0]) / height).round() as usize).max(1)
            } else {
                ((w[1] - w[0]) / size_m - 1e-6).ceil().max(1.0) as usize
            }
        })
        .collect();
    let below_segments = z_ascending.windows(2).filter(|w| below(w[0])).count();
    if below_segments > 0 {
        let assigned: usize = counts[..below_segments].iter().sum();
        counts[0] = (counts[0] + total).saturating_sub(assigned).max(1);
    }
    counts
}

/// The hexahedral mesh of the stage on the grid lines `x_m`, `y_m`, `z_m` (ascending): the
/// structure material first, then each distinct block material in block order.
fn stage_mesh(g: &StageGeometry, x_m: &[f64], y_m: &[f64], z_m: &[f64]) -> Mesh {
    let as_solid = |m: &Material| SolidMaterial {
        e_pa: m.e_pa,
        nu: m.nu,
        rho_kg_m3: m.rho_kg_m3,
    };
    let mut distinct: Vec<&Material> = vec![&g.material];
    let block_material: Vec<usize> = g
        .blocks
        .iter()
        .map(|b| match distinct.iter().position(|m| **m == b.material) {
            Some(i) => i,
            None => {
                distinct.push(&b.material);
                distinct.len() - 1
            }
        })
        .collect();
    let materials = distinct.iter().map(|m| as_solid(m)).collect();
    let names = distinct.iter().map(|m| m.name.clone()).collect();
    let material_at = |p: [f64; 3]| {
        g.occupant(p).map(|o| match o {
            Occupant::Structure => 0,
            Occupant::Block(i) => block_material[i],
        })
    };
    GridBuilder::new(x_m, y_m, z_m).build(material_at, materials, names, true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coincident_features_merge_to_the_same_line_whatever_their_rounding() {
        // The perimeter rib's outer face, (half - w_e/2) + w_e/2, lands on the plate edge within
        // an ulp on either side; the line's identity must not depend on which (this broke a
        // sensitivity perturbation of the case-1 baseline optimization).
        let h = 0.15;
        let above = merge_features(vec![(label::EDGE + 1, h), (114, h + 1e-17)]);
        let below = merge_features(vec![(label::EDGE + 1, h), (114, h - 2.8e-17)]);
        assert_eq!(above.0, below.0);
        assert_eq!(above.0, vec![vec![1, 114]]);
    }
}
