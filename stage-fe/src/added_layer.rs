//! The derivative of the modes across a topology change: a rib of height h -> 0+ growing under
//! the plate where there is none (a ground-structure candidate at its lower bound 0, absent from
//! the mesh).
//!
//! To first order in h, a thin layer bonded to the plate's bottom face with a free lower face
//! follows the face's in-plane strains and carries no normal or transverse shear stress: it is
//! in plane stress. Its energy and kinetic-energy forms per metre of height are
//!
//! ```text
//! d(phi^T K phi)/dh = integral over the footprint of eps^T D_ps eps,  eps = (e_xx, e_yy, g_xy)
//! d(phi^T M phi)/dh = rho * integral over the footprint of |phi|^2   (all three components)
//! ```
//!
//! of the mode on the face z = -t_b, so d lambda / dh = dK - lambda dM for a mass-normalized
//! mode. The face field is the bilinear interpolation of the face's four nodes (what the FE
//! layer element converges to as its height goes to 0, up to its incompatible modes relaxing the
//! in-plane shear of a bilinear field: a relative error of order (element size / wavelength)^2).
//! The footprint need not align with the elements (the absent rib has no feature lines): each
//! exposed plate-bottom face is integrated over its intersection with the footprint, 2 x 2 Gauss
//! points on that sub-rectangle, exact for the bilinear field's quadratic integrands. Where the
//! plate bottom is covered (a crossing rib, a block) the layer adds nothing: it lies inside the
//! solid already.

use crate::mesh::Mesh;
use crate::modes::{ModalAnalysis, ModeRef};
use crate::solid::NODE_XI;
use stage_spec::Material;
use std::collections::HashSet;

/// Faces closer than this (m) are on the same plane.
const PLANE_TOL_M: f64 = 1e-9;

/// An exposed plate-bottom face's piece under a footprint: the face's corner nodes (`NODE_XI`
/// order of an element's bottom face), its box and the piece's box.
struct FacePiece {
    nodes: [usize; 4],
    face: [[f64; 2]; 2],
    piece: [[f64; 2]; 2],
}

impl ModalAnalysis {
    /// d(phi^T K phi)/dh and d(phi^T M phi)/dh at h = 0+ (per metre of height) of the flexible
    /// modes `flexible` (0-based) for a layer of height h of `material` added under the plate
    /// bottom (z = -t_b) over the rectangle `footprint_m` = [[x0, x1], [y0, y1]] (metres,
    /// whole-stage coordinates).
    ///
    /// The forms are over the solved mesh with its own mode vectors, like
    /// [`ModalAnalysis::rayleigh_gradients`]: a quarter or half model integrates the footprint's
    /// part in its region (x >= 0 and/or y >= 0) only, so the derivative of a variable that sets
    /// several ribs is the sum of the rates of its distinct ribs, each footprint whole (a rib
    /// centred on a mirror plane counts once); then d lambda = dK - lambda dM.
    pub fn added_layer_rates(
        &self,
        flexible: &[usize],
        footprint_m: [[f64; 2]; 2],
        material: &Material,
    ) -> Vec<(f64, f64)> {
        self.added_layer_rates_at(flexible, footprint_m, None, material)
    }

    /// [`ModalAnalysis::added_layer_rates`] for a layer under the exposed bottom faces at
    /// z = `z_m` (`None`: the plate bottom), e.g. a rib's bottom face: the one-sided derivative
    /// of making a rib deeper than the ribs whose bottom z line it shares (a line shared by
    /// equal heights splits when one of them grows, a topology change like a rib appearing).
    pub fn added_layer_rates_at(
        &self,
        flexible: &[usize],
        footprint_m: [[f64; 2]; 2],
        z_m: Option<f64>,
        material: &Material,
    ) -> Vec<(f64, f64)> {
        let cut = self.model.mirrors();
        let mut region = footprint_m;
        for a in 0..2 {
            if cut[a] {
                region[a][0] = region[a][0].max(0.0);
            }
        }
        let pieces = bottom_pieces(&self.mesh, region, z_m);
        let d = plane_stress(material);
        flexible
            .iter()
            .map(|&f| {
                let ModeRef { part, column } = self.modes[6 + f];
                let part = &self.parts[part];
                let x: Vec<f64> = part.vectors.col(column).iter().copied().collect();
                let u = |node: usize| part.pattern.node_dofs(&x, node);
                pieces.iter().fold((0.0, 0.0), |(k, m), p| {
                    let (dk, dm) = piece_forms(p, &u, &d);
                    (k + dk, m + material.rho_kg_m3 * dm)
                })
            })
            .collect()
    }
}

/// The pieces of the exposed bottom faces at z = `z_m` under `region`; `None`: the plate
/// bottom, the highest exposed bottom face of the mesh (below it hang only ribs and blocks).
fn bottom_pieces(mesh: &Mesh, region: [[f64; 2]; 2], z_m: Option<f64>) -> Vec<FacePiece> {
    if (0..2).any(|a| region[a][1] <= region[a][0]) {
        return Vec::new();
    }
    // A tensor grid's node is the first top corner of at most one element and the first bottom
    // corner of at most one: an element's bottom is covered when its first corner is one's top.
    let covered: HashSet<usize> = mesh.elements.iter().map(|e| e.nodes[4]).collect();
    let exposed: Vec<_> = mesh
        .elements
        .iter()
        .filter(|e| !covered.contains(&e.nodes[0]))
        .collect();
    let Some(z_bottom) = z_m.or_else(|| {
        exposed
            .iter()
            .map(|e| mesh.nodes_m[e.nodes[0]][2])
            .max_by(f64::total_cmp)
    }) else {
        return Vec::new();
    };
    exposed
        .into_iter()
        .filter(|e| (mesh.nodes_m[e.nodes[0]][2] - z_bottom).abs() <= PLANE_TOL_M)
        .filter_map(|e| {
            let (lo, hi) = (mesh.nodes_m[e.nodes[0]], mesh.nodes_m[e.nodes[6]]);
            let face = [[lo[0], hi[0]], [lo[1], hi[1]]];
            let piece: [[f64; 2]; 2] = std::array::from_fn(|a| {
                [face[a][0].max(region[a][0]), face[a][1].min(region[a][1])]
            });
            (0..2)
                .all(|a| piece[a][1] > piece[a][0])
                .then(|| FacePiece {
                    nodes: std::array::from_fn(|c| e.nodes[c]),
                    face,
                    piece,
                })
        })
        .collect()
}

/// The plane-stress elasticity matrix of `m` for (e_xx, e_yy, g_xy).
fn plane_stress(m: &Material) -> [[f64; 3]; 3] {
    let c = m.e_pa / (1.0 - m.nu * m.nu);
    [
        [c, c * m.nu, 0.0],
        [c * m.nu, c, 0.0],
        [0.0, 0.0, c * 0.5 * (1.0 - m.nu)],
    ]
}

/// integral of eps^T D eps and of |u|^2 over the piece, for the face's bilinear field of the
/// node displacements `u` with the in-plane incompatible modes of the piece relaxed.
///
/// The FE layer element under the piece (8-node hex with Wilson's incompatible modes) adds
/// (1 - xi^2) and (1 - eta^2) to its in-plane displacements and picks their amplitudes to
/// minimize its energy: that removes the parasitic shear of a bilinear field in bending and lets
/// e_xx vary along x. On a rectangle with 2 x 2 Gauss points the four modes are uncoupled
/// (their strains are xi or eta in distinct components), so each is relaxed on its own:
/// E = E_c - sum g_i^2 / H_ii.
fn piece_forms(p: &FacePiece, u: &impl Fn(usize) -> [f64; 3], d: &[[f64; 3]; 3]) -> (f64, f64) {
    const G: f64 = 0.577_350_269_189_625_8;
    let disp: [[f64; 3]; 4] = p.nodes.map(u);
    let len: [f64; 2] = std::array::from_fn(|a| p.face[a][1] - p.face[a][0]);
    let piece_len: [f64; 2] = std::array::from_fn(|a| p.piece[a][1] - p.piece[a][0]);
    let weight = 0.25 * piece_len[0] * piece_len[1];
    let quad = |a: &[f64; 3], b: &[f64; 3]| -> f64 {
        (0..3)
            .map(|i| (0..3).map(|j| a[i] * d[i][j] * b[j]).sum::<f64>())
            .sum()
    };
    let mut energy = 0.0;
    let mut kinetic = 0.0;
    // Per incompatible mode: H_ii and g_i.
    let mut h = [0.0; 4];
    let mut g = [0.0; 4];
    for gx in [-G, G] {
        for gy in [-G, G] {
            // The Gauss point of the piece in the face's local coordinates.
            let at = |a: usize, q: f64| {
                let [s, e] = p.piece[a];
                let v = 0.5 * (s + e) + 0.5 * q * (e - s);
                (2.0 * v - p.face[a][0] - p.face[a][1]) / len[a]
            };
            let (xi, eta) = (at(0, gx), at(1, gy));
            let mut field = [0.0; 3];
            let mut grad = [[0.0; 2]; 3]; // grad[component][axis]
            for (c, n) in disp.iter().enumerate() {
                let [sx, sy, _] = NODE_XI[c];
                let (nx, ny) = (0.5 * (1.0 + sx * xi), 0.5 * (1.0 + sy * eta));
                let dn = [sx / len[0] * ny, sy / len[1] * nx];
                for k in 0..3 {
                    field[k] += nx * ny * n[k];
                    grad[k][0] += dn[0] * n[k];
                    grad[k][1] += dn[1] * n[k];
                }
            }
            let eps = [grad[0][0], grad[1][1], grad[0][1] + grad[1][0]];
            energy += quad(&eps, &eps);
            kinetic += field.iter().map(|v| v * v).sum::<f64>();
            // Strains of u += (1 - xi^2), u += (1 - eta^2), v += (1 - xi^2), v += (1 - eta^2),
            // in the piece's own coordinates (gx, gy).
            let (dx, dy) = (-4.0 * gx / piece_len[0], -4.0 * gy / piece_len[1]);
            let modes = [
                [dx, 0.0, 0.0],
                [0.0, 0.0, dy],
                [0.0, 0.0, dx],
                [0.0, dy, 0.0],
            ];
            for (i, b) in modes.iter().enumerate() {
                h[i] += quad(b, b);
                g[i] += quad(b, &eps);
            }
        }
    }
    let relaxed: f64 = (0..4)
        .filter(|&i| h[i] > 0.0)
        .map(|i| g[i] * g[i] / h[i])
        .sum();
    (weight * (energy - relaxed), weight * kinetic)
}
