//! Mirror symmetry of a stage: a stage symmetric about the plane x = 0 and/or y = 0 (detected from
//! the instantiated solid) has modes even or odd about each such plane, and is solved as a quarter
//! (both planes) or a half (one plane), one eigenproblem per combination of parities.

use serde::{Deserialize, Serialize};

/// Symmetry class of a mode of a stage symmetric about x = 0 and y = 0. The first letter is the
/// symmetry about the plane x = 0, the second about y = 0: S when the vertical displacement w is
/// even about that plane (w(-x, y) = w(x, y)), A when it is odd.
///
/// The rigid modes fall into: z translation SS, rotation theta_x (w = y) SA, theta_y (w = -x) AS.
/// With a four-point layout symmetric about both planes, a mode couples only into the channel of
/// its own class (and an AA mode into none).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum SymmetryClass {
    SS,
    SA,
    AS,
    AA,
}

impl SymmetryClass {
    pub const ALL: [SymmetryClass; 4] = [Self::SS, Self::SA, Self::AS, Self::AA];

    /// Is w odd about the plane x = 0?
    pub fn odd_in_x(self) -> bool {
        matches!(self, Self::AS | Self::AA)
    }

    /// Is w odd about the plane y = 0?
    pub fn odd_in_y(self) -> bool {
        matches!(self, Self::SA | Self::AA)
    }

    /// The class of a field with the given parities.
    pub fn from_parity(odd_in_x: bool, odd_in_y: bool) -> Self {
        match (odd_in_x, odd_in_y) {
            (false, false) => Self::SS,
            (false, true) => Self::SA,
            (true, false) => Self::AS,
            (true, true) => Self::AA,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Self::SS => "SS",
            Self::SA => "SA",
            Self::AS => "AS",
            Self::AA => "AA",
        }
    }
}

impl std::fmt::Display for SymmetryClass {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl SymmetryClass {
    /// The columns of the rigid-body basis (translations x, y, z, rotations about x, y, z; see
    /// [`crate::AssemblyPattern::rigid_body_modes`]) that belong to this class.
    pub fn rigid_columns(self) -> &'static [usize] {
        match self {
            Self::SS => &[2],
            Self::SA => &[1, 3],
            Self::AS => &[0, 4],
            Self::AA => &[5],
        }
    }

    /// The displacement components held at zero on a node of the quarter model lying on the
    /// plane x = 0 (`on_x0`) and/or y = 0. Even about a plane, the displacement normal to it
    /// vanishes there; odd about it, the two in-plane components do.
    pub fn fixed_components(self, on_x0: bool, on_y0: bool) -> [bool; 3] {
        let mut fixed = [false; 3];
        let mut hold = |on: bool, odd: bool, normal: usize| {
            if on {
                for (d, f) in fixed.iter_mut().enumerate() {
                    *f |= if odd { d != normal } else { d == normal };
                }
            }
        };
        hold(on_x0, self.odd_in_x(), 0);
        hold(on_y0, self.odd_in_y(), 1);
        fixed
    }

    /// The displacement at the mirror image of a point, from the displacement `u` at the point:
    /// `mirror_x` / `mirror_y` say which planes the image is reflected in.
    pub fn image_displacement(self, u: [f64; 3], mirror_x: bool, mirror_y: bool) -> [f64; 3] {
        let mut v = u;
        let mut reflect = |mirrored: bool, odd: bool, normal: usize| {
            if mirrored {
                v[normal] = -v[normal];
                if odd {
                    v.iter_mut().for_each(|c| *c = -*c);
                }
            }
        };
        reflect(mirror_x, self.odd_in_x(), 0);
        reflect(mirror_y, self.odd_in_y(), 1);
        v
    }
}

/// The parities of one part of a quarter or half model: per mirror plane (x = 0, y = 0) that
/// cuts the model, whether w is odd about it; `None` for a plane that does not cut it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Hash)]
pub struct Parity {
    pub odd: [Option<bool>; 2],
}

impl Parity {
    /// The parts of a model cut by the planes `mirrors` (x = 0, y = 0): one without any cut; the
    /// quarter's in the order of [`SymmetryClass::ALL`].
    pub fn parts(mirrors: [bool; 2]) -> Vec<Parity> {
        let options = |cut: bool| {
            if cut {
                vec![Some(false), Some(true)]
            } else {
                vec![None]
            }
        };
        options(mirrors[0])
            .into_iter()
            .flat_map(|x| {
                options(mirrors[1])
                    .into_iter()
                    .map(move |y| Parity { odd: [x, y] })
            })
            .collect()
    }

    /// The class of a quarter model's part.
    pub fn class(self) -> Option<SymmetryClass> {
        match self.odd {
            [Some(x), Some(y)] => Some(SymmetryClass::from_parity(x, y)),
            _ => None,
        }
    }

    /// "SS", "SA", ... for a quarter's part, "S-", "-A", ... for a half's, "full" for neither.
    pub fn label(self) -> String {
        if self.odd == [None, None] {
            return "full".into();
        }
        self.odd
            .iter()
            .map(|o| match o {
                None => '-',
                Some(false) => 'S',
                Some(true) => 'A',
            })
            .collect()
    }

    /// The columns of the rigid-body basis (translations x, y, z, rotations about x, y, z) of
    /// this part: even about x = 0 are y, z and theta_x, odd x, theta_y, theta_z; even about
    /// y = 0 are x, z and theta_y, odd y, theta_x, theta_z.
    pub fn rigid_columns(self) -> Vec<usize> {
        const EVEN: [[usize; 3]; 2] = [[1, 2, 3], [0, 2, 4]];
        const ODD: [[usize; 3]; 2] = [[0, 4, 5], [1, 3, 5]];
        (0..6)
            .filter(|c| {
                (0..2).all(|a| match self.odd[a] {
                    None => true,
                    Some(false) => EVEN[a].contains(c),
                    Some(true) => ODD[a].contains(c),
                })
            })
            .collect()
    }

    /// The displacement components held at zero at the node `p` of the model (see
    /// [`SymmetryClass::fixed_components`]; only the planes that cut the model count).
    pub fn fixed_components(self, p: [f64; 3]) -> [bool; 3] {
        let mut fixed = [false; 3];
        for a in 0..2 {
            if let Some(odd) = self.odd[a] {
                if p[a] == 0.0 {
                    for (d, f) in fixed.iter_mut().enumerate() {
                        *f |= if odd { d != a } else { d == a };
                    }
                }
            }
        }
        fixed
    }

    /// The displacement at the mirror image of a point (see
    /// [`SymmetryClass::image_displacement`]); `mirror` says which planes reflect it.
    pub fn image_displacement(self, u: [f64; 3], mirror: [bool; 2]) -> [f64; 3] {
        let mut v = u;
        for a in 0..2 {
            if mirror[a] {
                v[a] = -v[a];
                if self.odd[a] == Some(true) {
                    v.iter_mut().for_each(|c| *c = -*c);
                }
            }
        }
        v
    }

    /// The planes that cut the model.
    pub fn mirrors(self) -> [bool; 2] {
        self.odd.map(|o| o.is_some())
    }
}

/// The lines of the whole stage from the lines of its quarter (`quarter[0] == 0`, ascending).
pub fn mirrored_lines(quarter: &[f64]) -> Vec<f64> {
    let mut full: Vec<f64> = quarter[1..].iter().rev().map(|v| -v).collect();
    full.extend_from_slice(quarter);
    full
}

/// The vertical displacement on the whole top-surface grid (`w[iy * nx + ix]`, the mirrored
/// lines) from its values on the solved model's grid (`nx_q` x `ny_q`), for a field of parities
/// `parity` (an axis the model does not cut is copied as it is).
pub fn mirrored_surface(quarter_w: &[f64], nx_q: usize, ny_q: usize, parity: Parity) -> Vec<f64> {
    let whole = |n_q: usize, cut: bool| if cut { 2 * n_q - 1 } else { n_q };
    let (nx, ny) = (
        whole(nx_q, parity.odd[0].is_some()),
        whole(ny_q, parity.odd[1].is_some()),
    );
    let fold = |i: usize, n_q: usize, odd: Option<bool>| match odd {
        None => (i, 1.0),
        Some(odd) => {
            let centre = n_q - 1;
            let sign = if odd && i < centre { -1.0 } else { 1.0 };
            (i.abs_diff(centre), sign)
        }
    };
    let mut w = Vec::with_capacity(nx * ny);
    for iy in 0..ny {
        let (jy, sy) = fold(iy, ny_q, parity.odd[1]);
        for ix in 0..nx {
            let (jx, sx) = fold(ix, nx_q, parity.odd[0]);
            w.push(sx * sy * quarter_w[jy * nx_q + jx]);
        }
    }
    w
}

/// How many images a node of a model cut by the planes `mirrors` has in the whole stage: one
/// per cutting plane it does not lie on, doubled.
pub fn image_count(p: [f64; 3], mirrors: [bool; 2]) -> usize {
    (0..2)
        .map(|a| if mirrors[a] && p[a] != 0.0 { 2 } else { 1 })
        .product()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_six_rigid_motions_fall_into_the_classes_their_planes_allow() {
        // Rigid motion k at a point p (centre at the origin): translations, then e_k x p.
        let rigid = |k: usize, p: [f64; 3]| -> [f64; 3] {
            match k {
                0 => [1.0, 0.0, 0.0],
                1 => [0.0, 1.0, 0.0],
                2 => [0.0, 0.0, 1.0],
                3 => [0.0, -p[2], p[1]],
                4 => [p[2], 0.0, -p[0]],
                _ => [-p[1], p[0], 0.0],
            }
        };
        let points = [
            [0.0, 0.3, -0.2],
            [0.4, 0.0, 0.1],
            [0.0, 0.0, 0.5],
            [0.2, 0.7, -0.1],
        ];
        for class in SymmetryClass::ALL {
            for k in 0..6 {
                let allowed = points.iter().all(|&p| {
                    let fixed = class.fixed_components(p[0] == 0.0, p[1] == 0.0);
                    let u = rigid(k, p);
                    (0..3).all(|d| !fixed[d] || u[d] == 0.0)
                });
                // The motion is also the class's field: its image equals the motion there.
                let mirrors = points.iter().all(|&p| {
                    [(true, false), (false, true), (true, true)]
                        .iter()
                        .all(|&(mx, my)| {
                            let q = [
                                if mx { -p[0] } else { p[0] },
                                if my { -p[1] } else { p[1] },
                                p[2],
                            ];
                            class.image_displacement(rigid(k, p), mx, my) == rigid(k, q)
                        })
                });
                assert_eq!(
                    allowed,
                    class.rigid_columns().contains(&k),
                    "{class} motion {k}"
                );
                assert_eq!(
                    mirrors,
                    class.rigid_columns().contains(&k),
                    "{class} motion {k}"
                );
            }
        }
    }

    #[test]
    fn a_mirrored_surface_is_even_or_odd_as_its_class_says() {
        let (nx_q, ny_q) = (3, 2);
        let x_q = [0.0, 1.0, 2.0];
        let y_q = [0.0, 0.5];
        let f = |x: f64, y: f64| (1.0 + x * x) * (2.0 + y * y);
        for class in SymmetryClass::ALL {
            let odd = |v: f64, is_odd: bool| if is_odd { v } else { 1.0 };
            let g = |x: f64, y: f64| {
                f(x.abs(), y.abs()) * odd(x, class.odd_in_x()) * odd(y, class.odd_in_y())
            };
            let quarter: Vec<f64> = y_q
                .iter()
                .flat_map(|&y| x_q.iter().map(move |&x| g(x, y)))
                .collect();
            let parity = Parity {
                odd: [Some(class.odd_in_x()), Some(class.odd_in_y())],
            };
            assert_eq!(parity.class(), Some(class));
            assert_eq!(parity.rigid_columns(), class.rigid_columns());
            let w = mirrored_surface(&quarter, nx_q, ny_q, parity);
            let (x, y) = (mirrored_lines(&x_q), mirrored_lines(&y_q));
            let expect: Vec<f64> = y
                .iter()
                .flat_map(|&y| x.iter().map(move |&x| g(x, y)))
                .collect();
            assert_eq!(w, expect, "{class}");
        }
    }
}
