//! Closed-form geometry of the ribbed stage: solid layout, exact mass, centre of mass, inertia tensor.
//!
//! Coordinates in metres, origin at the centre of the plate's top surface, z up: the plate occupies
//! -t_b <= z <= 0, each rib -t_b - h_i <= z <= -t_b, each block -t_b - h <= z <= -t_b.
//! The solid is a union of axis-aligned boxes (blocks win where they overlap a rib); its mass
//! properties are computed exactly over the disjoint cells of the tensor grid of its faces.

use crate::layout::{Layout, LayoutInstance};
use anyhow::Result;
use serde::{Deserialize, Serialize};
pub use stage_spec::layout::RibPlane;
use stage_spec::{Material, Spec, ThetaP};
/// One straight rib under the plate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rib {
    pub plane: RibPlane,
    pub centre_m: f64,
    pub width_m: f64,
    /// Height below the plate.
    pub height_m: f64,
    /// [start, end] along the rib; `None`: edge to edge.
    pub extent_m: Option<[f64; 2]>,
}

impl Rib {
    /// The rib's extent across its centre plane.
    pub fn across_m(&self) -> [f64; 2] {
        [
            self.centre_m - 0.5 * self.width_m,
            self.centre_m + 0.5 * self.width_m,
        ]
    }

    /// The rib's extent along its length on a plate of half sides `half_m`.
    pub fn along_m(&self, half_m: [f64; 2]) -> [f64; 2] {
        let h = half_m[1 - self.plane.across_axis()];
        match self.extent_m {
            None => [-h, h],
            Some([a, b]) => [a.max(-h), b.min(h)],
        }
    }

    /// The rib's solid as [min, max] corners.
    pub fn solid_box_m(&self, half_m: [f64; 2], t_b_m: f64) -> ([f64; 3], [f64; 3]) {
        let a = self.plane.across_axis();
        let across = self.across_m();
        let across = [across[0].max(-half_m[a]), across[1].min(half_m[a])];
        let along = self.along_m(half_m);
        let z = [-t_b_m - self.height_m, -t_b_m];
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        (lo[a], hi[a]) = (across[0], across[1]);
        (lo[1 - a], hi[1 - a]) = (along[0], along[1]);
        (lo[2], hi[2]) = (z[0], z[1]);
        (lo, hi)
    }
}

/// A block glued under the plate: a magnet array, a mount, a mirror block.
#[derive(Debug, Clone, PartialEq)]
pub struct Block {
    pub min_m: [f64; 3],
    pub max_m: [f64; 3],
    pub material: Material,
    /// Whether the levitation/actuation force acts at its centre.
    pub actuator: bool,
}

impl Block {
    pub fn centre_m(&self) -> [f64; 3] {
        std::array::from_fn(|i| 0.5 * (self.min_m[i] + self.max_m[i]))
    }

    pub fn size_m(&self) -> [f64; 3] {
        std::array::from_fn(|i| self.max_m[i] - self.min_m[i])
    }

    pub fn mass_kg(&self) -> f64 {
        self.material.rho_kg_m3 * self.size_m().iter().product::<f64>()
    }

    pub fn contains(&self, p: [f64; 3]) -> bool {
        (0..3).all(|i| p[i] > self.min_m[i] && p[i] < self.max_m[i])
    }

    /// Do the two blocks share volume?
    pub fn overlaps(&self, other: &Block) -> bool {
        (0..3).all(|i| self.min_m[i] < other.max_m[i] && other.min_m[i] < self.max_m[i])
    }
}

/// The solid layout of one design.
#[derive(Debug, Clone, PartialEq)]
pub struct StageGeometry {
    /// Half the plate's sides along x and y.
    pub half_m: [f64; 2],
    pub t_b_m: f64,
    /// Plate and rib material.
    pub material: Material,
    /// The ribs (the grid family: planes X first, each sorted by centre).
    pub ribs: Vec<Rib>,
    /// The attached blocks (the grid family's corner magnets).
    pub blocks: Vec<Block>,
}

/// Mass, centre of mass and inertia tensor about the centre of mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    pub mass_kg: f64,
    pub com_m: [f64; 3],
    pub inertia_kg_m2: [[f64; 3]; 3],
}

/// One box of the instantiated solid, as `optimizer modes --geometry` writes it: the boxes are
/// disjoint and their union is the solid.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SolidBox {
    pub min_mm: [f64; 3],
    pub max_mm: [f64; 3],
    pub material: String,
    pub rho_kg_m3: f64,
    pub e_pa: f64,
    pub nu: f64,
}

/// What a point of the stage is made of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Occupant {
    /// The plate or a rib (the structure material).
    Structure,
    /// Block `i` (its own material).
    Block(usize),
}

impl StageGeometry {
    /// The "grid" stage of `spec` at design `theta` (checked against the spec's bounds).
    pub fn new(spec: &Spec, theta: &ThetaP) -> Result<Self> {
        spec.geometry.bounds.check(theta)?;
        Layout::grid(spec).instantiate(&theta.to_array())
    }

    /// The plate's sides [Lx, Ly].
    pub fn plate_m(&self) -> [f64; 2] {
        self.half_m.map(|h| 2.0 * h)
    }

    pub fn ribs_in(&self, plane: RibPlane) -> impl Iterator<Item = &Rib> {
        self.ribs.iter().filter(move |r| r.plane == plane)
    }

    /// The blocks the actuation forces act at.
    pub fn actuator_blocks(&self) -> impl Iterator<Item = &Block> {
        self.blocks.iter().filter(|b| b.actuator)
    }

    /// Is `p` strictly inside the base plate?
    pub fn in_plate(&self, p: [f64; 3]) -> bool {
        p[0].abs() < self.half_m[0]
            && p[1].abs() < self.half_m[1]
            && p[2] > -self.t_b_m
            && p[2] < 0.0
    }

    /// Number of rib solids that contain `p` (crossings count 2).
    pub fn rib_count(&self, p: [f64; 3]) -> usize {
        self.ribs
            .iter()
            .filter(|r| {
                let (lo, hi) = r.solid_box_m(self.half_m, self.t_b_m);
                (0..3).all(|k| p[k] > lo[k] && p[k] < hi[k])
            })
            .count()
    }

    /// The block containing `p`.
    pub fn block_at(&self, p: [f64; 3]) -> Option<usize> {
        self.blocks.iter().position(|b| b.contains(p))
    }

    /// What `p` is made of: plate, then block (a block wins over a rib), then rib; `None` in the void.
    pub fn occupant(&self, p: [f64; 3]) -> Option<Occupant> {
        if self.in_plate(p) {
            Some(Occupant::Structure)
        } else if let Some(i) = self.block_at(p) {
            Some(Occupant::Block(i))
        } else if self.rib_count(p) > 0 {
            Some(Occupant::Structure)
        } else {
            None
        }
    }

    fn occupant_material(&self, o: Occupant) -> &Material {
        match o {
            Occupant::Structure => &self.material,
            Occupant::Block(i) => &self.blocks[i].material,
        }
    }

    /// Every face coordinate of the solid along x, y and z, ascending, each once.
    pub fn face_lines_m(&self) -> [Vec<f64>; 3] {
        let mut lines: [Vec<f64>; 3] = [
            vec![-self.half_m[0], self.half_m[0]],
            vec![-self.half_m[1], self.half_m[1]],
            vec![0.0, -self.t_b_m],
        ];
        let mut add = |lo: [f64; 3], hi: [f64; 3]| {
            for k in 0..3 {
                lines[k].extend([lo[k], hi[k]]);
            }
        };
        for r in &self.ribs {
            let (lo, hi) = r.solid_box_m(self.half_m, self.t_b_m);
            add(lo, hi);
        }
        for b in &self.blocks {
            add(b.min_m, b.max_m);
        }
        for l in lines.iter_mut() {
            l.sort_by(f64::total_cmp);
            l.dedup();
        }
        lines
    }

    /// The occupied cells of the tensor grid of the face lines: disjoint boxes whose union is
    /// the solid, each with its occupant.
    fn cells(&self) -> Vec<([f64; 3], [f64; 3], Occupant)> {
        grid_cells(&self.face_lines_m())
            .filter_map(|(lo, hi, c)| self.occupant(c).map(|o| (lo, hi, o)))
            .collect()
    }

    /// Exact mass properties of the solid (closed form over its disjoint cells).
    pub fn mass_properties(&self) -> MassProperties {
        let mut acc = Moments::default();
        for (lo, hi, o) in self.cells() {
            acc.add_box(&SignedBox {
                lo,
                hi,
                rho_kg_m3: self.occupant_material(o).rho_kg_m3,
            });
        }
        acc.properties()
    }

    /// The solid as disjoint boxes (the cells, runs along x merged), in mm with their materials.
    pub fn solid_boxes(&self) -> Vec<SolidBox> {
        let mut merged: Vec<([f64; 3], [f64; 3], Occupant)> = Vec::new();
        for (lo, hi, o) in self.cells() {
            match merged.last_mut() {
                Some(last)
                    if last.2 == o
                        && last.1[0] == lo[0]
                        && last.0[1..] == lo[1..]
                        && last.1[1..] == hi[1..] =>
                {
                    last.1[0] = hi[0]
                }
                _ => merged.push((lo, hi, o)),
            }
        }
        merged
            .into_iter()
            .map(|(lo, hi, o)| {
                let m = self.occupant_material(o);
                SolidBox {
                    min_mm: lo.map(|v| v * 1e3),
                    max_mm: hi.map(|v| v * 1e3),
                    material: m.name.clone(),
                    rho_kg_m3: m.rho_kg_m3,
                    e_pa: m.e_pa,
                    nu: m.nu,
                }
            })
            .collect()
    }

    /// Is the solid its own mirror image in the plane x = 0 (`axis` 0) or y = 0 (`axis` 1)?
    /// Checked cell by cell on the tensor grid of the face lines (mirrored lines included), so
    /// rib heights, extents and block materials count, not only the feature positions.
    pub fn is_mirror_symmetric(&self, axis: usize) -> bool {
        let lines = self.face_lines_m();
        let l = &lines[axis];
        let n = l.len();
        let tol = 1e-9;
        if !(0..n).all(|i| (l[i] + l[n - 1 - i]).abs() <= tol) {
            return false;
        }
        let material_at = |p: [f64; 3]| self.occupant(p).map(|o| self.occupant_material(o));
        let symmetric = grid_cells(&lines).all(|(_, _, c)| {
            let mut m = c;
            m[axis] = -m[axis];
            material_at(c) == material_at(m)
        });
        symmetric
    }
}

/// The cells of the tensor grid of `lines` (x fastest, then y, then z): lower corner, upper
/// corner and centre.
fn grid_cells(lines: &[Vec<f64>; 3]) -> impl Iterator<Item = ([f64; 3], [f64; 3], [f64; 3])> + '_ {
    let [x, y, z] = lines;
    z.windows(2).flat_map(move |k| {
        y.windows(2).flat_map(move |j| {
            x.windows(2).map(move |i| {
                let centre = [
                    0.5 * (i[0] + i[1]),
                    0.5 * (j[0] + j[1]),
                    0.5 * (k[0] + k[1]),
                ];
                ([i[0], j[0], k[0]], [i[1], j[1], k[1]], centre)
            })
        })
    })
}

struct SignedBox {
    lo: [f64; 3],
    hi: [f64; 3],
    rho_kg_m3: f64,
}

/// Accumulated mass moments: mass, first moments, second moments integral(rho x_i x_j dV).
#[derive(Default)]
struct Moments {
    m: f64,
    first: [f64; 3],
    second: [[f64; 3]; 3],
}

impl Moments {
    fn add_box(&mut self, b: &SignedBox) {
        // Per axis: integral of 1, x and x^2 over [lo, hi].
        let i0: [f64; 3] = std::array::from_fn(|k| b.hi[k] - b.lo[k]);
        let i1: [f64; 3] = std::array::from_fn(|k| 0.5 * (b.hi[k].powi(2) - b.lo[k].powi(2)));
        let i2: [f64; 3] = std::array::from_fn(|k| (b.hi[k].powi(3) - b.lo[k].powi(3)) / 3.0);
        let vol = i0[0] * i0[1] * i0[2];
        self.m += b.rho_kg_m3 * vol;
        for k in 0..3 {
            self.first[k] += b.rho_kg_m3 * vol / i0[k] * i1[k];
            for l in 0..3 {
                let v = if k == l {
                    vol / i0[k] * i2[k]
                } else {
                    vol / (i0[k] * i0[l]) * i1[k] * i1[l]
                };
                self.second[k][l] += b.rho_kg_m3 * v;
            }
        }
    }

    fn properties(&self) -> MassProperties {
        let c: [f64; 3] = std::array::from_fn(|k| self.first[k] / self.m);
        // Second moments about the centre of mass, then I = tr(S) 1 - S.
        let s: [[f64; 3]; 3] = std::array::from_fn(|k| {
            std::array::from_fn(|l| self.second[k][l] - self.m * c[k] * c[l])
        });
        let tr = s[0][0] + s[1][1] + s[2][2];
        let inertia = std::array::from_fn(|k| {
            std::array::from_fn(|l| if k == l { tr - s[k][l] } else { -s[k][l] })
        });
        MassProperties {
            mass_kg: self.m,
            com_m: c,
            inertia_kg_m2: inertia,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_box_inertia_is_the_textbook_value() {
        // A uniform box a x b x c: I_xx = m (b^2 + c^2) / 12 (any dynamics textbook).
        let mut acc = Moments::default();
        acc.add_box(&SignedBox {
            lo: [1.0, -2.0, 0.0],
            hi: [3.0, 1.0, 0.5],
            rho_kg_m3: 10.0,
        });
        let p = acc.properties();
        let m = 10.0 * 2.0 * 3.0 * 0.5;
        assert!((p.mass_kg - m).abs() < 1e-12);
        assert!((p.com_m[0] - 2.0).abs() < 1e-12 && (p.com_m[1] + 0.5).abs() < 1e-12);
        assert!((p.inertia_kg_m2[0][0] - m * (9.0 + 0.25) / 12.0).abs() < 1e-9);
        assert!((p.inertia_kg_m2[2][2] - m * (4.0 + 9.0) / 12.0).abs() < 1e-9);
        assert!(p.inertia_kg_m2[0][1].abs() < 1e-9);
    }
}
