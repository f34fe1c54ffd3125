//! Structured shell mesh of the stage that morphs with theta_p (node lines at every rib face and centre line).
//!
//! The plate is meshed at its mid-surface z = -t_b/2 on the tensor grid of its node lines `x_m` x `y_m`.
//! Node lines sit at every feature: plate edges, rib faces and centre lines, magnet edges and centres.
//! Each rib is a vertical shell strip on its centre plane hanging from the plate's node line, its node
//! rows at z = -t_b/2 (shared with the plate), -t_b, [magnet bottom], -t_b - h_r. Strip elements get
//! a density factor so the FE mass equals the solid's exactly: the rows inside the plate get 0, the
//! volume two crossing ribs share is split between them, the volume a magnet occupies gets 0. Their
//! stiffness is kept (the row inside the plate carries the rib's offset from the mid-surface).
//! Magnets are rigid bodies: a master node at the magnet's centroid carries its 6x6 rigid mass, and
//! every plate/rib node inside or on the magnet is slaved to it by a rigid link.
//!
//! A [`MeshTopology`] fixes the order of the feature lines and the element count of every segment
//! (from the spec's mesh density, evaluated once). While theta_p changes without reordering the
//! features, the same topology yields meshes with identical connectivity whose nodes just move:
//! the optimizer sees a smooth objective, and assembly reuses its sparsity pattern.

use crate::geometry::{RibPlane, StageGeometry};
use crate::shell::ShellSection;
use crate::spec::MeshSpec;
use anyhow::Result;

/// Coordinates closer than this are the same feature line.
const MERGE_TOL_M: f64 = 1e-9;

/// One shell element.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Element {
    pub nodes: [usize; 4],
    pub section: ShellSection,
    /// Fraction of the element's solid volume whose mass it carries (see module doc).
    pub density_factor: f64,
}

/// A rigid body (magnet): master node and the nodes rigidly linked to it.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBody {
    pub master: usize,
    pub mass_kg: f64,
    /// Principal moments about the centroid (the body's axes are the global axes).
    pub inertia_kg_m2: [f64; 3],
    pub slaves: Vec<usize>,
}

/// The top-surface grid of a stage mesh: the plate's node lines.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceGrid {
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    /// Node id of plate node (ix, iy) is `nodes[iy * x_m.len() + ix]`.
    pub nodes: Vec<usize>,
}

/// A shell mesh with optional rigid bodies.
#[derive(Debug, Clone, PartialEq)]
pub struct Mesh {
    pub nodes_m: Vec<[f64; 3]>,
    pub elements: Vec<Element>,
    pub rigid_bodies: Vec<RigidBody>,
    /// Present for stage meshes.
    pub surface: Option<SurfaceGrid>,
}

impl Mesh {
    /// A flat rectangle `origin + i/nu edge_u + j/nv edge_v` meshed nu x nv (verification
    /// meshes: plates, strips in any orientation).
    pub fn flat_rectangle(
        origin_m: [f64; 3],
        edge_u_m: [f64; 3],
        edge_v_m: [f64; 3],
        nu: usize,
        nv: usize,
        section: ShellSection,
    ) -> Mesh {
        let mut nodes_m = Vec::with_capacity((nu + 1) * (nv + 1));
        for j in 0..=nv {
            for i in 0..=nu {
                let (a, b) = (i as f64 / nu as f64, j as f64 / nv as f64);
                nodes_m.push(std::array::from_fn(|k| {
                    origin_m[k] + a * edge_u_m[k] + b * edge_v_m[k]
                }));
            }
        }
        let id = |i: usize, j: usize| j * (nu + 1) + i;
        let elements = (0..nv)
            .flat_map(|j| (0..nu).map(move |i| (i, j)))
            .map(|(i, j)| Element {
                nodes: [id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)],
                section,
                density_factor: 1.0,
            })
            .collect();
        Mesh {
            nodes_m,
            elements,
            rigid_bodies: Vec::new(),
            surface: None,
        }
    }

    /// Total mass of the elements and rigid bodies.
    pub fn mass_kg(&self) -> f64 {
        let shells: f64 = self
            .elements
            .iter()
            .map(|e| {
                let x = e.nodes.map(|n| self.nodes_m[n]);
                e.section.rho_kg_m3 * e.density_factor * e.section.thickness_m * quad_area(&x)
            })
            .sum();
        shells + self.rigid_bodies.iter().map(|b| b.mass_kg).sum::<f64>()
    }
}

/// Area of a flat quadrilateral (half the cross product of its diagonals).
pub fn quad_area(x: &[[f64; 3]; 4]) -> f64 {
    let d1: [f64; 3] = std::array::from_fn(|k| x[2][k] - x[0][k]);
    let d2: [f64; 3] = std::array::from_fn(|k| x[3][k] - x[1][k]);
    let c = [
        d1[1] * d2[2] - d1[2] * d2[1],
        d1[2] * d2[0] - d1[0] * d2[2],
        d1[0] * d2[1] - d1[1] * d2[0],
    ];
    0.5 * (c[0] * c[0] + c[1] * c[1] + c[2] * c[2]).sqrt()
}

/// Ordered, merged feature lines along one axis with the element count of each segment.
#[derive(Debug, Clone, PartialEq)]
struct AxisTopology {
    /// Feature labels of each line, in ascending coordinate order.
    labels: Vec<Vec<u32>>,
    counts: Vec<usize>,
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

impl AxisTopology {
    fn new(features: Vec<Feature>, counts_of: impl Fn(&[f64]) -> Vec<usize>) -> Self {
        let (labels, coords) = merge_features(features);
        let counts = counts_of(&coords);
        AxisTopology { labels, counts }
    }

    /// Node coordinates of the features `features` under this topology, or `None` when their order
    /// differs from the topology's.
    fn nodes(&self, features: Vec<Feature>) -> Option<Vec<f64>> {
        let (labels, coords) = merge_features(features);
        if labels != self.labels {
            return None;
        }
        let mut out = vec![coords[0]];
        for (seg, &n) in self.counts.iter().enumerate() {
            let (a, b) = (coords[seg], coords[seg + 1]);
            out.extend((1..n).map(|j| a + (b - a) * j as f64 / n as f64));
            out.push(b);
        }
        Some(out)
    }
}

/// Element counts of the segments between `coords` at a target size.
fn uniform_counts(coords: &[f64], size_m: f64) -> Vec<usize> {
    coords
        .windows(2)
        .map(|w| ((w[1] - w[0]) / size_m - 1e-6).ceil().max(1.0) as usize)
        .collect()
}

/// Feature labels (stable identities, so a topology can recognise a reordering).
mod label {
    pub const EDGE: u32 = 0;
    pub const RIB: u32 = 100; // + 3 * rib index + {0: low face, 1: centre, 2: high face}
    pub const MAGNET: u32 = 1000; // + 3 * magnet index + {0: low edge, 1: centre, 2: high edge}
    pub const PLATE_MID: u32 = 0;
    pub const PLATE_BOTTOM: u32 = 1;
    pub const RIB_BOTTOM: u32 = 2;
    pub const MAGNET_BOTTOM: u32 = 3;
}

fn in_plane_features(g: &StageGeometry, plane: RibPlane) -> Vec<Feature> {
    let h = g.half_side_m();
    let axis = if plane == RibPlane::X { 0 } else { 1 };
    let mut f = vec![(label::EDGE, -h), (label::EDGE + 1, h)];
    for (i, r) in g.ribs.iter().enumerate().filter(|(_, r)| r.plane == plane) {
        let [lo, hi] = r.across_m();
        let base = label::RIB + 3 * i as u32;
        f.extend([
            (base, lo.max(-h)),
            (base + 1, r.centre_m),
            (base + 2, hi.min(h)),
        ]);
    }
    for (i, m) in g.magnets.iter().enumerate() {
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
    let mut f = vec![
        (label::PLATE_MID, -0.5 * g.t_b_m),
        (label::PLATE_BOTTOM, -g.t_b_m),
        (label::RIB_BOTTOM, -g.t_b_m - g.h_r_m),
    ];
    // The magnets' bottom is a rib row only while it cuts the rib (all magnets share it).
    if let Some(m) = g.magnets.first() {
        if m.min_m[2] > -g.t_b_m - g.h_r_m + MERGE_TOL_M {
            f.push((label::MAGNET_BOTTOM, m.min_m[2]));
        }
    }
    f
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
        let plane = |p| {
            AxisTopology::new(in_plane_features(geometry, p), |c| {
                uniform_counts(c, size_m)
            })
        };
        let z = AxisTopology::new(z_features(geometry), |c| rib_row_counts(c, size_m, mesh));
        MeshTopology {
            x: plane(RibPlane::X),
            y: plane(RibPlane::Y),
            z,
        }
    }

    /// Does `geometry` have this topology (same feature order)?
    pub fn matches(&self, geometry: &StageGeometry) -> bool {
        self.x
            .nodes(in_plane_features(geometry, RibPlane::X))
            .is_some()
            && self
                .y
                .nodes(in_plane_features(geometry, RibPlane::Y))
                .is_some()
            && self.z.nodes(z_features(geometry)).is_some()
    }

    /// The mesh of `geometry` under this topology.
    pub fn mesh(&self, geometry: &StageGeometry) -> Result<Mesh> {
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
        let z_desc = axis(&self.z, z_features(geometry), "z")?;
        Ok(StageMesher::new(geometry, x_m, y_m, z_desc.into_iter().rev().collect()).build())
    }
}

/// Rows through the rib: one row inside the plate (mid-surface to bottom), then the rib height split
/// into at least `min_rib_height_elements`, shared between the segments by length.
fn rib_row_counts(z_ascending: &[f64], size_m: f64, mesh: &MeshSpec) -> Vec<usize> {
    let n = z_ascending.len();
    // Ascending: rib bottom, [magnet bottom], plate bottom, plate mid.
    let height = z_ascending[n - 2] - z_ascending[0];
    let total = ((height / size_m - 1e-6).ceil() as usize).max(mesh.min_rib_height_elements);
    let mut counts: Vec<usize> = z_ascending[..n - 1]
        .windows(2)
        .map(|w| ((total as f64 * (w[1] - w[0]) / height).round() as usize).max(1))
        .collect();
    let short = total.saturating_sub(counts.iter().sum());
    counts[0] += short;
    counts.push(1);
    counts
}

/// Builds the node and element lists of one stage mesh.
struct StageMesher<'a> {
    g: &'a StageGeometry,
    x_m: Vec<f64>,
    y_m: Vec<f64>,
    /// Rib node rows, z_rows[0] = plate mid-surface, descending.
    z_rows: Vec<f64>,
    nodes_m: Vec<[f64; 3]>,
    /// Rib column id of each plate node on a rib line.
    column: Vec<Option<usize>>,
}

impl<'a> StageMesher<'a> {
    fn new(g: &'a StageGeometry, x_m: Vec<f64>, y_m: Vec<f64>, z_rows: Vec<f64>) -> Self {
        let mut nodes_m = Vec::with_capacity(x_m.len() * y_m.len());
        for &y in &y_m {
            for &x in &x_m {
                nodes_m.push([x, y, z_rows[0]]);
            }
        }
        let column = vec![None; x_m.len() * y_m.len()];
        StageMesher {
            g,
            x_m,
            y_m,
            z_rows,
            nodes_m,
            column,
        }
    }

    fn plate_node(&self, ix: usize, iy: usize) -> usize {
        iy * self.x_m.len() + ix
    }

    /// Node at row `k` below plate node (ix, iy) (row 0 is the plate node itself).
    fn column_node(&mut self, ix: usize, iy: usize, k: usize) -> usize {
        let p = self.plate_node(ix, iy);
        if k == 0 {
            return p;
        }
        let first = match self.column[p] {
            Some(first) => first,
            None => {
                let first = self.nodes_m.len();
                let [x, y, _] = self.nodes_m[p];
                for &z in &self.z_rows[1..] {
                    self.nodes_m.push([x, y, z]);
                }
                self.column[p] = Some(first);
                first
            }
        };
        first + k - 1
    }

    fn build(mut self) -> Mesh {
        let g = self.g;
        let material = &g.material;
        let section = |t: f64| ShellSection {
            thickness_m: t,
            e_pa: material.e_pa,
            nu: material.nu,
            rho_kg_m3: material.rho_kg_m3,
        };
        let (nx, ny) = (self.x_m.len(), self.y_m.len());
        let mut elements = Vec::new();
        for iy in 0..ny - 1 {
            for ix in 0..nx - 1 {
                elements.push(Element {
                    nodes: [
                        self.plate_node(ix, iy),
                        self.plate_node(ix + 1, iy),
                        self.plate_node(ix + 1, iy + 1),
                        self.plate_node(ix, iy + 1),
                    ],
                    section: section(g.t_b_m),
                    density_factor: 1.0,
                });
            }
        }
        for rib in g.ribs.clone() {
            let (lines, along_len) = match rib.plane {
                RibPlane::X => (&self.x_m, ny),
                RibPlane::Y => (&self.y_m, nx),
            };
            let line = lines
                .iter()
                .position(|&c| (c - rib.centre_m).abs() <= MERGE_TOL_M)
                .expect("every rib centre is a node line");
            let at = |j: usize| match rib.plane {
                RibPlane::X => (line, j),
                RibPlane::Y => (j, line),
            };
            for j in 0..along_len - 1 {
                for k in 0..self.z_rows.len() - 1 {
                    let (a, b) = (at(j), at(j + 1));
                    let nodes = [
                        self.column_node(a.0, a.1, k),
                        self.column_node(b.0, b.1, k),
                        self.column_node(b.0, b.1, k + 1),
                        self.column_node(a.0, a.1, k + 1),
                    ];
                    let density_factor = self.rib_density_factor(&rib, nodes[0], nodes[2]);
                    elements.push(Element {
                        nodes,
                        section: section(rib.width_m),
                        density_factor,
                    });
                }
            }
        }
        let rigid_bodies = self.rigid_bodies();
        let surface = SurfaceGrid {
            nodes: (0..ny)
                .flat_map(|iy| (0..nx).map(move |ix| iy * nx + ix))
                .collect(),
            x_m: self.x_m,
            y_m: self.y_m,
        };
        Mesh {
            nodes_m: self.nodes_m,
            elements,
            rigid_bodies,
            surface: Some(surface),
        }
    }

    /// Mass share of a rib strip element spanning the opposite corner nodes `a`, `b`: its solid box
    /// (the element extruded across the rib width) is cut at every feature plane, and each piece
    /// counts 0 inside the plate or a magnet, else 1 / (number of ribs sharing it).
    fn rib_density_factor(&self, rib: &crate::geometry::Rib, a: usize, b: usize) -> f64 {
        let (pa, pb) = (self.nodes_m[a], self.nodes_m[b]);
        let mut lo: [f64; 3] = std::array::from_fn(|k| pa[k].min(pb[k]));
        let mut hi: [f64; 3] = std::array::from_fn(|k| pa[k].max(pb[k]));
        let across = if rib.plane == RibPlane::X { 0 } else { 1 };
        let [c0, c1] = rib.across_m();
        (lo[across], hi[across]) = (c0.max(-self.g.half_side_m()), c1.min(self.g.half_side_m()));
        let cuts: [Vec<f64>; 3] = [
            cut_points(lo[0], hi[0], &self.x_m),
            cut_points(lo[1], hi[1], &self.y_m),
            cut_points(lo[2], hi[2], &self.z_rows),
        ];
        let volume = (0..3).map(|k| hi[k] - lo[k]).product::<f64>();
        let mut owned = 0.0;
        for wx in cuts[0].windows(2) {
            for wy in cuts[1].windows(2) {
                for wz in cuts[2].windows(2) {
                    let p = [
                        0.5 * (wx[0] + wx[1]),
                        0.5 * (wy[0] + wy[1]),
                        0.5 * (wz[0] + wz[1]),
                    ];
                    let count = self.g.rib_count(p);
                    if count > 0 && !self.g.in_plate(p) && !self.g.in_magnet(p) {
                        owned += (wx[1] - wx[0]) * (wy[1] - wy[0]) * (wz[1] - wz[0]) / count as f64;
                    }
                }
            }
        }
        owned / volume
    }

    /// Slaves every node inside or on a magnet to a new master node at the magnet's centroid.
    fn rigid_bodies(&mut self) -> Vec<RigidBody> {
        let tol = 1e-9;
        let mut bodies = Vec::new();
        for m in &self.g.magnets {
            let [a, b, h] = m.size_m();
            let mass = m.mass_kg();
            let slaves = (0..self.nodes_m.len())
                .filter(|&n| {
                    let p = self.nodes_m[n];
                    (0..2).all(|k| p[k] >= m.min_m[k] - tol && p[k] <= m.max_m[k] + tol)
                        && p[2] >= m.min_m[2] - tol
                })
                .collect();
            bodies.push(RigidBody {
                master: self.nodes_m.len(),
                mass_kg: mass,
                inertia_kg_m2: [
                    mass * (b * b + h * h) / 12.0,
                    mass * (a * a + h * h) / 12.0,
                    mass * (a * a + b * b) / 12.0,
                ],
                slaves,
            });
            self.nodes_m.push(m.centre_m());
        }
        bodies
    }
}

/// `lo`, the lines strictly inside (lo, hi), `hi`.
fn cut_points(lo: f64, hi: f64, lines: &[f64]) -> Vec<f64> {
    let mut v = vec![lo];
    let mut inner: Vec<f64> = lines
        .iter()
        .copied()
        .filter(|&c| c > lo + MERGE_TOL_M && c < hi - MERGE_TOL_M)
        .collect();
    inner.sort_by(f64::total_cmp);
    v.extend(inner);
    v.push(hi);
    v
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
