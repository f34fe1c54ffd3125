//! Closed-form geometry of the ribbed stage: solid layout, exact mass, centre of mass, inertia tensor.
//!
//! Coordinates in metres, origin at the centre of the plate's top surface, z up: the plate occupies
//! -t_b <= z <= 0, the ribs -t_b - h_r <= z <= -t_b, corner magnets -t_b - h_m <= z <= -t_b.
//! The solid is a union of axis-aligned boxes; its mass properties are computed exactly as a signed sum
//! of boxes (inclusion-exclusion: rib crossings once, magnets replace the rib volume they overlap).

use anyhow::Result;
use stage_spec::{Material, Spec, ThetaP};

/// Which way a rib's centre plane faces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RibPlane {
    /// Centre plane x = centre: a wall running along y.
    X,
    /// Centre plane y = centre: a wall running along x.
    Y,
}

/// One straight rib running edge to edge under the plate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rib {
    pub plane: RibPlane,
    pub centre_m: f64,
    pub width_m: f64,
}

impl Rib {
    /// The rib's extent across its centre plane.
    pub fn across_m(&self) -> [f64; 2] {
        [
            self.centre_m - 0.5 * self.width_m,
            self.centre_m + 0.5 * self.width_m,
        ]
    }
}

/// A magnet array: a solid box glued under the plate.
#[derive(Debug, Clone, PartialEq)]
pub struct MagnetBody {
    pub min_m: [f64; 3],
    pub max_m: [f64; 3],
    pub material: Material,
}

impl MagnetBody {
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
}

/// The solid layout of one design.
#[derive(Debug, Clone, PartialEq)]
pub struct StageGeometry {
    pub side_m: f64,
    pub t_b_m: f64,
    pub h_r_m: f64,
    /// Plate and rib material.
    pub material: Material,
    /// The perimeter and inner ribs, planes X first, each sorted by centre.
    pub ribs: Vec<Rib>,
    pub magnets: Vec<MagnetBody>,
}

/// Mass, centre of mass and inertia tensor about the centre of mass.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MassProperties {
    pub mass_kg: f64,
    pub com_m: [f64; 3],
    pub inertia_kg_m2: [[f64; 3]; 3],
}

impl StageGeometry {
    /// The "grid" stage of `spec` at design `theta` (checked against the spec's bounds).
    pub fn new(spec: &Spec, theta: &ThetaP) -> Result<Self> {
        spec.geometry.bounds.check(theta)?;
        let mm = 1e-3;
        let side_m = spec.geometry.plate_side_mm * mm;
        let half = 0.5 * side_m;
        let (w_e, w_i, s) = (theta.w_e_mm * mm, theta.w_i_mm * mm, theta.s_mm * mm);
        let t_b_m = theta.t_b_mm * mm;
        let mut ribs = Vec::new();
        for plane in [RibPlane::X, RibPlane::Y] {
            let perimeter = half - 0.5 * w_e;
            for (centre_m, width_m) in [
                (-perimeter, w_e),
                (-s, w_i),
                (0.0, w_i),
                (s, w_i),
                (perimeter, w_e),
            ] {
                ribs.push(Rib {
                    plane,
                    centre_m,
                    width_m,
                });
            }
        }
        let magnets = match &spec.magnets {
            None => Vec::new(),
            Some(m) => {
                let [ax, ay, h] = m.size_mm.map(|v| v * mm);
                let z = [-t_b_m - h, -t_b_m];
                [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .iter()
                    .map(|&(sx, sy): &(f64, f64)| {
                        let xs = order(sx * half, sx * (half - ax));
                        let ys = order(sy * half, sy * (half - ay));
                        MagnetBody {
                            min_m: [xs[0], ys[0], z[0]],
                            max_m: [xs[1], ys[1], z[1]],
                            material: m.material.clone(),
                        }
                    })
                    .collect()
            }
        };
        Ok(StageGeometry {
            side_m,
            t_b_m,
            h_r_m: theta.h_r_mm * mm,
            material: spec.material.clone(),
            ribs,
            magnets,
        })
    }

    pub fn half_side_m(&self) -> f64 {
        0.5 * self.side_m
    }

    /// z range [bottom, top] of the ribs.
    pub fn rib_z_m(&self) -> [f64; 2] {
        [-self.t_b_m - self.h_r_m, -self.t_b_m]
    }

    pub fn ribs_in(&self, plane: RibPlane) -> impl Iterator<Item = &Rib> {
        self.ribs.iter().filter(move |r| r.plane == plane)
    }

    /// Is `p` strictly inside the base plate?
    pub fn in_plate(&self, p: [f64; 3]) -> bool {
        let h = self.half_side_m();
        p[0].abs() < h && p[1].abs() < h && p[2] > -self.t_b_m && p[2] < 0.0
    }

    /// Number of rib solids that contain `p` (crossings count 2).
    pub fn rib_count(&self, p: [f64; 3]) -> usize {
        let h = self.half_side_m();
        let [zb, zt] = self.rib_z_m();
        if !(p[2] > zb && p[2] < zt && p[0].abs() < h && p[1].abs() < h) {
            return 0;
        }
        self.ribs
            .iter()
            .filter(|r| {
                let [a, b] = r.across_m();
                let c = if r.plane == RibPlane::X { p[0] } else { p[1] };
                c > a && c < b
            })
            .count()
    }

    pub fn in_magnet(&self, p: [f64; 3]) -> bool {
        self.magnets.iter().any(|m| m.contains(p))
    }

    /// Exact mass properties of the solid (closed form).
    pub fn mass_properties(&self) -> MassProperties {
        let mut acc = Moments::default();
        for b in self.signed_boxes() {
            acc.add_box(&b);
        }
        acc.properties()
    }

    /// The solid as a signed sum of boxes (sign folded into the density).
    fn signed_boxes(&self) -> Vec<SignedBox> {
        let h = self.half_side_m();
        let rho = self.material.rho_kg_m3;
        let full = [-h, h];
        let mut boxes = vec![SignedBox {
            lo: [-h, -h, -self.t_b_m],
            hi: [h, h, 0.0],
            rho_kg_m3: rho,
        }];
        let bands_x = union_of(self.ribs_in(RibPlane::X).map(|r| clip(r.across_m(), full)));
        let bands_y = union_of(self.ribs_in(RibPlane::Y).map(|r| clip(r.across_m(), full)));
        // Ribs: x bands + y bands - crossings, over the rib height.
        let rib_z = self.rib_z_m();
        push_grid_union(&mut boxes, &bands_x, &bands_y, full, full, rib_z, rho);
        for m in &self.magnets {
            let (fx, fy) = ([m.min_m[0], m.max_m[0]], [m.min_m[1], m.max_m[1]]);
            // Magnets win: remove the rib volume inside the magnet, then add the magnet.
            let z = [rib_z[0].max(m.min_m[2]), rib_z[1].min(m.max_m[2])];
            if z[1] > z[0] {
                let bx = bands_x
                    .iter()
                    .filter_map(|&b| intersect(b, fx))
                    .collect::<Vec<_>>();
                let by = bands_y
                    .iter()
                    .filter_map(|&b| intersect(b, fy))
                    .collect::<Vec<_>>();
                push_grid_union(&mut boxes, &bx, &by, fx, fy, z, -rho);
            }
            boxes.push(SignedBox {
                lo: m.min_m,
                hi: m.max_m,
                rho_kg_m3: m.material.rho_kg_m3,
            });
        }
        boxes
    }
}

fn order(a: f64, b: f64) -> [f64; 2] {
    if a <= b {
        [a, b]
    } else {
        [b, a]
    }
}

/// Boxes of the union of the bands `bx` x `span_y` and `span_x` x `by` (disjoint bands each way).
fn push_grid_union(
    boxes: &mut Vec<SignedBox>,
    bx: &[[f64; 2]],
    by: &[[f64; 2]],
    span_x: [f64; 2],
    span_y: [f64; 2],
    z: [f64; 2],
    rho_kg_m3: f64,
) {
    let mk = |x: [f64; 2], y: [f64; 2], rho_kg_m3: f64| SignedBox {
        lo: [x[0], y[0], z[0]],
        hi: [x[1], y[1], z[1]],
        rho_kg_m3,
    };
    boxes.extend(bx.iter().map(|&x| mk(x, span_y, rho_kg_m3)));
    boxes.extend(by.iter().map(|&y| mk(span_x, y, rho_kg_m3)));
    for &x in bx {
        boxes.extend(by.iter().map(|&y| mk(x, y, -rho_kg_m3)));
    }
}

fn clip(a: [f64; 2], to: [f64; 2]) -> [f64; 2] {
    [a[0].max(to[0]), a[1].min(to[1])]
}

fn intersect(a: [f64; 2], b: [f64; 2]) -> Option<[f64; 2]> {
    let c = clip(a, b);
    (c[1] > c[0]).then_some(c)
}

/// Union of intervals as a sorted list of disjoint intervals.
fn union_of(intervals: impl Iterator<Item = [f64; 2]>) -> Vec<[f64; 2]> {
    let mut v: Vec<[f64; 2]> = intervals.filter(|i| i[1] > i[0]).collect();
    v.sort_by(|a, b| a[0].total_cmp(&b[0]));
    let mut out: Vec<[f64; 2]> = Vec::new();
    for i in v {
        match out.last_mut() {
            Some(last) if i[0] <= last[1] => last[1] = last[1].max(i[1]),
            _ => out.push(i),
        }
    }
    out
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
    fn union_merges_overlaps() {
        let u = union_of([[0.0, 1.0], [3.0, 4.0], [0.5, 2.0]].into_iter());
        assert_eq!(u, vec![[0.0, 2.0], [3.0, 4.0]]);
    }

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
