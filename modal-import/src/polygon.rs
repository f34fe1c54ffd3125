//! Placement domains: simple polygons in the surface plane.

use serde::{Deserialize, Serialize};

/// A simple polygon (vertices in order, either orientation, not repeated at the end).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Polygon {
    pub vertices: Vec<[f64; 2]>,
}

impl Polygon {
    /// Whether (x, y) lies inside or on the boundary (within `tol`).
    pub fn contains(&self, x: f64, y: f64, tol: f64) -> bool {
        let v = &self.vertices;
        let n = v.len();
        if n < 3 {
            return false;
        }
        // On an edge counts as inside.
        for i in 0..n {
            let (a, b) = (v[i], v[(i + 1) % n]);
            if segment_distance([x, y], a, b) <= tol {
                return true;
            }
        }
        let mut inside = false;
        for i in 0..n {
            let (a, b) = (v[i], v[(i + 1) % n]);
            if (a[1] > y) != (b[1] > y) {
                let xc = a[0] + (y - a[1]) / (b[1] - a[1]) * (b[0] - a[0]);
                if x < xc {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Whether the polygon maps onto itself under x -> -x and under y -> -y (within `tol`), as the
    /// symmetric search needs: every vertex's mirror images lie on the polygon's boundary.
    pub fn is_centred(&self, tol: f64) -> bool {
        self.vertices.iter().all(|&[x, y]| {
            [[-x, y], [x, -y]].iter().all(|&[mx, my]| {
                let n = self.vertices.len();
                (0..n).any(|i| {
                    segment_distance([mx, my], self.vertices[i], self.vertices[(i + 1) % n]) <= tol
                })
            })
        })
    }

    /// The polygon moved by `-origin` and scaled by `scale`.
    pub fn transformed(&self, origin: [f64; 2], scale: f64) -> Polygon {
        Polygon {
            vertices: self
                .vertices
                .iter()
                .map(|&[x, y]| [(x - origin[0]) * scale, (y - origin[1]) * scale])
                .collect(),
        }
    }
}

fn segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let q = [a[0] + t * d[0] - p[0], a[1] + t * d[1] - p[1]];
    (q[0] * q[0] + q[1] * q[1]).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn l_shape_contains_and_symmetry() {
        let l = Polygon {
            vertices: vec![
                [0.0, 0.0],
                [2.0, 0.0],
                [2.0, 1.0],
                [1.0, 1.0],
                [1.0, 2.0],
                [0.0, 2.0],
            ],
        };
        assert!(l.contains(0.5, 1.5, 1e-9));
        assert!(l.contains(1.5, 0.5, 1e-9));
        assert!(!l.contains(1.5, 1.5, 1e-9));
        assert!(l.contains(2.0, 0.5, 1e-9), "boundary counts");
        assert!(!l.contains(-0.1, 0.5, 1e-9));
        assert!(!l.is_centred(1e-9));
        let square = Polygon {
            vertices: vec![[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]],
        };
        assert!(square.is_centred(1e-9));
        assert!(!square.transformed([0.5, 0.0], 1.0).is_centred(1e-9));
    }
}
