//! Assembly of element matrices into faer sparse K and M, with the sparsity pattern computed once per mesh topology.
//!
//! DOFs: 6 per *reduced* node (u_x, u_y, u_z, theta_x, theta_y, theta_z). Nodes slaved to a rigid
//! body are eliminated: their DOFs are the master's through the rigid link
//! u_s = u_m + theta_m x (x_s - x_m), theta_s = theta_m, applied to each element block
//! (K' = A^T K A). K and M share one pattern (both triangles, sorted row indices), so the eigen-solver
//! can form K - sigma M value by value. The pattern and the element-to-value scatter map depend
//! only on the mesh connectivity; [`AssemblyPattern::assemble`] refills the values for moved nodes.

use crate::mesh::Mesh;
use crate::shell::{mitc4, ElementMatrix};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::Mat;
use std::collections::HashMap;

/// DOFs per node.
pub const NODE_DOFS: usize = 6;

/// How a mesh node's DOFs map to the reduced DOFs.
#[derive(Debug, Clone, Copy, PartialEq)]
enum NodeMap {
    Free(usize),
    /// Slaved to reduced node `master` (mesh node `master_node`). The link's lever arm
    /// x_slave - x_master is taken from the mesh being assembled: the nodes move with theta_p,
    /// and a lever arm frozen at the pattern's mesh breaks the rigid-body null space of K (two
    /// rotations at omega^2 = 0.56 instead of 1e-6 after a 1 micrometre change of t_b, case 2).
    Slave {
        master: usize,
        master_node: usize,
    },
}

impl NodeMap {
    fn target(&self) -> usize {
        match *self {
            NodeMap::Free(t) => t,
            NodeMap::Slave { master, .. } => master,
        }
    }
}

/// The sparsity pattern of K and M and the scatter map of every element.
pub struct AssemblyPattern {
    symbolic: SymbolicSparseColMat<usize>,
    node_map: Vec<NodeMap>,
    /// Mesh node of each reduced node.
    reduced_nodes: Vec<usize>,
    /// Per element: reduced node of each element node.
    targets: Vec<[usize; 4]>,
    /// Per element: value offset of block (i, j): column 6 t_j + d_j starts at col_ptr, then
    /// `6 * pos[i][j]` is the position of node t_i in that column.
    pos: Vec<[[usize; 4]; 4]>,
    /// Value offset of each rigid body master's diagonal block (same layout as `pos`).
    masters: Vec<(usize, usize)>,
}

/// Assembled global matrices (identical patterns).
pub struct SystemMatrices {
    pub k: SparseColMat<usize, f64>,
    pub m: SparseColMat<usize, f64>,
}

impl AssemblyPattern {
    /// The pattern of `mesh` (depends only on its connectivity and rigid bodies).
    pub fn new(mesh: &Mesh) -> Self {
        let (node_map, reduced_nodes) = map_nodes(mesh);
        let n_red = reduced_nodes.len();
        let targets: Vec<[usize; 4]> = mesh
            .elements
            .iter()
            .map(|e| e.nodes.map(|n| node_map[n].target()))
            .collect();
        // Node adjacency (including the diagonal), sorted.
        let mut adj: Vec<Vec<usize>> = (0..n_red).map(|i| vec![i]).collect();
        for t in &targets {
            for &a in t {
                adj[a].extend_from_slice(t);
            }
        }
        for list in &mut adj {
            list.sort_unstable();
            list.dedup();
        }
        let mut col_ptr = Vec::with_capacity(NODE_DOFS * n_red + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for list in &adj {
            for _ in 0..NODE_DOFS {
                row_idx.extend(
                    list.iter()
                        .flat_map(|&a| (0..NODE_DOFS).map(move |d| NODE_DOFS * a + d)),
                );
                col_ptr.push(row_idx.len());
            }
        }
        let position = |a: usize, b: usize| adj[b].binary_search(&a).expect("adjacent");
        let pos = targets
            .iter()
            .map(|t| std::array::from_fn(|i| std::array::from_fn(|j| position(t[i], t[j]))))
            .collect();
        let masters = mesh
            .rigid_bodies
            .iter()
            .map(|b| {
                let t = node_map[b.master].target();
                (t, position(t, t))
            })
            .collect();
        let n = NODE_DOFS * n_red;
        let symbolic = SymbolicSparseColMat::new_checked(n, n, col_ptr, None, row_idx);
        AssemblyPattern {
            symbolic,
            node_map,
            reduced_nodes,
            targets,
            pos,
            masters,
        }
    }

    /// Number of DOFs of the assembled system.
    pub fn dofs(&self) -> usize {
        NODE_DOFS * self.reduced_nodes.len()
    }

    pub fn symbolic(&self) -> &SymbolicSparseColMat<usize> {
        &self.symbolic
    }

    /// K and M of `mesh` (same connectivity as the mesh this pattern was built from).
    pub fn assemble(&self, mesh: &Mesh) -> SystemMatrices {
        assert_eq!(
            mesh.elements.len(),
            self.targets.len(),
            "mesh does not match the pattern"
        );
        let nnz = self.symbolic.row_idx().len();
        let mut kv = vec![0.0; nnz];
        let mut mv = vec![0.0; nnz];
        let col_ptr = self.symbolic.col_ptr();
        // Identical elements (same shape, section, orientation) share their matrices: a structured
        // mesh has few distinct ones.
        let mut cache: HashMap<ElementKey, usize> = HashMap::new();
        let mut library: Vec<(Box<ElementMatrix>, Box<ElementMatrix>)> = Vec::new();
        for (e, el) in mesh.elements.iter().enumerate() {
            let x = el.nodes.map(|n| mesh.nodes_m[n]);
            let key = ElementKey::new(&x, el);
            let slot = *cache.entry(key).or_insert_with(|| {
                let em = mitc4(&x, &el.section);
                library.push((Box::new(em.k), Box::new(em.m)));
                library.len() - 1
            });
            let (ke, me) = &library[slot];
            let slaved = el
                .nodes
                .iter()
                .any(|&n| matches!(self.node_map[n], NodeMap::Slave { .. }));
            let linked;
            let (ke, me): (&ElementMatrix, &ElementMatrix) = if slaved {
                let links = el.nodes.map(|n| self.lever_arm(mesh, n));
                linked = (condense_links(ke, &links), condense_links(me, &links));
                (&linked.0, &linked.1)
            } else {
                (ke, me)
            };
            let t = &self.targets[e];
            let p = &self.pos[e];
            let f = el.density_factor;
            for j in 0..4 {
                for dj in 0..NODE_DOFS {
                    let col = NODE_DOFS * t[j] + dj;
                    for i in 0..4 {
                        let base = col_ptr[col] + NODE_DOFS * p[i][j];
                        let (kr, mr) = (&ke[NODE_DOFS * j + dj], &me[NODE_DOFS * j + dj]);
                        for di in 0..NODE_DOFS {
                            // Element matrices are symmetric: row (i, di) of column (j, dj).
                            kv[base + di] += kr[NODE_DOFS * i + di];
                            mv[base + di] += f * mr[NODE_DOFS * i + di];
                        }
                    }
                }
            }
        }
        for (body, &(t, p)) in mesh.rigid_bodies.iter().zip(&self.masters) {
            let diag = [
                body.mass_kg,
                body.mass_kg,
                body.mass_kg,
                body.inertia_kg_m2[0],
                body.inertia_kg_m2[1],
                body.inertia_kg_m2[2],
            ];
            for (d, &v) in diag.iter().enumerate() {
                mv[col_ptr[NODE_DOFS * t + d] + NODE_DOFS * p + d] += v;
            }
        }
        SystemMatrices {
            k: SparseColMat::new(self.symbolic.clone(), kv),
            m: SparseColMat::new(self.symbolic.clone(), mv),
        }
    }

    /// The 6 rigid-body motions of the assembled model (translations x, y, z; rotations about the
    /// x, y, z axes through `centre_m`), as an n x 6 matrix.
    pub fn rigid_body_modes(&self, mesh: &Mesh, centre_m: [f64; 3]) -> Mat<f64> {
        let mut r = Mat::zeros(self.dofs(), 6);
        for (t, &node) in self.reduced_nodes.iter().enumerate() {
            let p: [f64; 3] = std::array::from_fn(|k| mesh.nodes_m[node][k] - centre_m[k]);
            for k in 0..3 {
                r[(NODE_DOFS * t + k, k)] = 1.0;
                // Rotation about axis k: u = e_k x p, theta = e_k.
                let e: [f64; 3] = std::array::from_fn(|i| if i == k { 1.0 } else { 0.0 });
                let u = cross(e, p);
                for i in 0..3 {
                    r[(NODE_DOFS * t + i, 3 + k)] = u[i];
                }
                r[(NODE_DOFS * t + 3 + k, 3 + k)] = 1.0;
            }
        }
        r
    }

    /// x_slave - x_master of a slaved node of `mesh`, `None` for a free node.
    fn lever_arm(&self, mesh: &Mesh, node: usize) -> Option<[f64; 3]> {
        match self.node_map[node] {
            NodeMap::Free(_) => None,
            NodeMap::Slave { master_node, .. } => Some(std::array::from_fn(|k| {
                mesh.nodes_m[node][k] - mesh.nodes_m[master_node][k]
            })),
        }
    }

    /// The 6 DOFs of node `node` of `mesh` in the reduced vector `x` (slaves through their rigid
    /// link).
    pub fn node_dofs(&self, mesh: &Mesh, x: &[f64], node: usize) -> [f64; 6] {
        match self.node_map[node] {
            NodeMap::Free(t) => std::array::from_fn(|d| x[NODE_DOFS * t + d]),
            NodeMap::Slave { master, .. } => {
                let r_m = self.lever_arm(mesh, node).expect("slaved node");
                let um: [f64; 6] = std::array::from_fn(|d| x[NODE_DOFS * master + d]);
                let rot = [um[3], um[4], um[5]];
                let w = cross(rot, r_m);
                [
                    um[0] + w[0],
                    um[1] + w[1],
                    um[2] + w[2],
                    um[3],
                    um[4],
                    um[5],
                ]
            }
        }
    }
}

/// Numbers the reduced nodes: every node not slaved to a rigid body, in mesh order.
fn map_nodes(mesh: &Mesh) -> (Vec<NodeMap>, Vec<usize>) {
    let mut master_of: Vec<Option<usize>> = vec![None; mesh.nodes_m.len()];
    for b in &mesh.rigid_bodies {
        for &s in &b.slaves {
            master_of[s] = Some(b.master);
        }
    }
    let mut reduced_of = vec![usize::MAX; mesh.nodes_m.len()];
    let mut reduced_nodes = Vec::new();
    for n in 0..mesh.nodes_m.len() {
        if master_of[n].is_none() {
            reduced_of[n] = reduced_nodes.len();
            reduced_nodes.push(n);
        }
    }
    let map = (0..mesh.nodes_m.len())
        .map(|n| match master_of[n] {
            None => NodeMap::Free(reduced_of[n]),
            Some(m) => NodeMap::Slave {
                master: reduced_of[m],
                master_node: m,
            },
        })
        .collect();
    (map, reduced_nodes)
}

/// A^T E A for the block-diagonal rigid-link transformation A of the element's nodes (`links`:
/// the lever arm of each slaved node).
fn condense_links(e: &ElementMatrix, links: &[Option<[f64; 3]>; 4]) -> ElementMatrix {
    // a[i]: 6x6 map from the target node's DOFs to element node i's DOFs.
    let a: [[[f64; 6]; 6]; 4] = links.map(|l| {
        let mut a = [[0.0; 6]; 6];
        for (d, row) in a.iter_mut().enumerate() {
            row[d] = 1.0;
        }
        if let Some(r) = l {
            // u_s = u_m + theta x r = u_m - [r]x theta.
            let rx = [[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]];
            for i in 0..3 {
                for j in 0..3 {
                    a[i][3 + j] = -rx[i][j];
                }
            }
        }
        a
    });
    let mut ea = [[0.0; 24]; 24];
    for r in 0..24 {
        for j in 0..4 {
            for c in 0..6 {
                ea[r][6 * j + c] = (0..6).map(|k| e[r][6 * j + k] * a[j][k][c]).sum();
            }
        }
    }
    let mut out = [[0.0; 24]; 24];
    for i in 0..4 {
        for r in 0..6 {
            for c in 0..24 {
                out[6 * i + r][c] = (0..6).map(|k| a[i][k][r] * ea[6 * i + k][c]).sum();
            }
        }
    }
    out
}

/// Identity of an element's matrices: node offsets from node 0, section; bit-exact.
#[derive(Hash, PartialEq, Eq)]
struct ElementKey([u64; 13]);

impl ElementKey {
    fn new(x: &[[f64; 3]; 4], el: &crate::mesh::Element) -> Self {
        let mut k = [0u64; 13];
        for a in 1..4 {
            for d in 0..3 {
                // Round away last-bit noise of differences of equal-spaced coordinates.
                k[3 * (a - 1) + d] = round_bits(x[a][d] - x[0][d]);
            }
        }
        k[9] = el.section.thickness_m.to_bits();
        k[10] = el.section.e_pa.to_bits();
        k[11] = el.section.nu.to_bits();
        k[12] = el.section.rho_kg_m3.to_bits();
        ElementKey(k)
    }
}

fn round_bits(v: f64) -> u64 {
    ((v * 1e12).round() / 1e12 + 0.0).to_bits()
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
