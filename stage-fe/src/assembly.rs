//! Assembly of element matrices into faer sparse K and M, with the sparsity pattern computed once per mesh topology.
//!
//! DOFs: 3 translations per node, `3 * node + d` (DOFs held at zero, the mirror-plane conditions
//! of a quarter model, are left out and the rest numbered in the same order). K and M share one pattern (both triangles, sorted
//! row indices), so the eigen-solver can form K - sigma M value by value. The pattern and the
//! element-to-value scatter map depend only on the mesh connectivity; [`AssemblyPattern::assemble`]
//! refills the values for moved nodes.

use crate::mesh::{Element, Mesh};
use crate::solid::{hex8_incompatible, hex8_incompatible_size_gradients, ElementMatrix};
use crate::solid::{SolidMaterial, SolidMatrices};
use faer::sparse::{SparseColMat, SymbolicSparseColMat};
use faer::{ColRef, Mat};
use std::collections::HashMap;

/// DOFs per node.
pub const NODE_DOFS: usize = 3;
/// Nodes per element.
const ELEMENT_NODES: usize = 8;

/// The sparsity pattern of K and M and the scatter map of every element.
pub struct AssemblyPattern {
    symbolic: SymbolicSparseColMat<usize>,
    /// Per node and direction: its DOF in the assembled system, or `None` where it is fixed
    /// (a mirror-plane condition of a quarter model).
    dof_of: Vec<[Option<usize>; NODE_DOFS]>,
    /// Per node and direction: its place among the node's free DOFs (rows of a column).
    rank: Vec<[usize; NODE_DOFS]>,
    /// Per element: value offset of block (i, j): every free column of node n_j starts at
    /// col_ptr, then `pos[i][j]` is where node n_i's free DOFs begin in that column.
    pos: Vec<[[usize; ELEMENT_NODES]; ELEMENT_NODES]>,
}

/// Assembled global matrices (identical patterns).
pub struct SystemMatrices {
    pub k: SparseColMat<usize, f64>,
    pub m: SparseColMat<usize, f64>,
}

impl AssemblyPattern {
    /// The pattern of `mesh` (depends only on its connectivity), every DOF free.
    pub fn new(mesh: &Mesh) -> Self {
        Self::with_fixed(mesh, |_| [false; NODE_DOFS])
    }

    /// The pattern of `mesh` with the DOFs `fixed(node)[d]` held at zero (eliminated).
    pub fn with_fixed(mesh: &Mesh, fixed: impl Fn(usize) -> [bool; NODE_DOFS]) -> Self {
        let n_nodes = mesh.nodes_m.len();
        let mut dof_of = vec![[None; NODE_DOFS]; n_nodes];
        let mut rank = vec![[0; NODE_DOFS]; n_nodes];
        let mut n_free = 0;
        for node in 0..n_nodes {
            let fixed = fixed(node);
            let mut r = 0;
            for d in 0..NODE_DOFS {
                rank[node][d] = r;
                if !fixed[d] {
                    dof_of[node][d] = Some(n_free);
                    n_free += 1;
                    r += 1;
                }
            }
        }
        let free_count = |a: usize| dof_of[a].iter().flatten().count();
        // Node adjacency (including the diagonal), sorted.
        let mut adj: Vec<Vec<usize>> = (0..n_nodes).map(|i| vec![i]).collect();
        for e in &mesh.elements {
            for &a in &e.nodes {
                adj[a].extend_from_slice(&e.nodes);
            }
        }
        for list in &mut adj {
            list.sort_unstable();
            list.dedup();
        }
        // Offset of each adjacent node's rows within a column of node b.
        let offsets: Vec<Vec<usize>> = adj
            .iter()
            .map(|list| {
                let mut at = 0;
                list.iter()
                    .map(|&a| {
                        let o = at;
                        at += free_count(a);
                        o
                    })
                    .collect()
            })
            .collect();
        let mut col_ptr = Vec::with_capacity(n_free + 1);
        let mut row_idx = Vec::new();
        col_ptr.push(0);
        for (b, list) in adj.iter().enumerate() {
            for _ in 0..free_count(b) {
                row_idx.extend(
                    list.iter()
                        .flat_map(|&a| dof_of[a].iter().flatten().copied()),
                );
                col_ptr.push(row_idx.len());
            }
        }
        let position = |a: usize, b: usize| offsets[b][adj[b].binary_search(&a).expect("adjacent")];
        let pos = mesh
            .elements
            .iter()
            .map(|e| {
                std::array::from_fn(|i| std::array::from_fn(|j| position(e.nodes[i], e.nodes[j])))
            })
            .collect();
        let symbolic = SymbolicSparseColMat::new_checked(n_free, n_free, col_ptr, None, row_idx);
        AssemblyPattern {
            symbolic,
            dof_of,
            rank,
            pos,
        }
    }

    /// Number of DOFs of the assembled system.
    pub fn dofs(&self) -> usize {
        self.symbolic.nrows()
    }

    pub fn symbolic(&self) -> &SymbolicSparseColMat<usize> {
        &self.symbolic
    }

    /// K and M of `mesh` (same connectivity as the mesh this pattern was built from).
    pub fn assemble(&self, mesh: &Mesh) -> SystemMatrices {
        assert_eq!(
            mesh.elements.len(),
            self.pos.len(),
            "mesh does not match the pattern"
        );
        let nnz = self.symbolic.row_idx().len();
        let mut kv = vec![0.0; nnz];
        let mut mv = vec![0.0; nnz];
        let col_ptr = self.symbolic.col_ptr();
        let mut library = ElementCache::new(hex8_incompatible);
        for (el, p) in mesh.elements.iter().zip(&self.pos) {
            let SolidMatrices { k: ke, m: me } = library.get(mesh, el);
            let t = &el.nodes;
            for j in 0..ELEMENT_NODES {
                for dj in 0..NODE_DOFS {
                    let Some(col) = self.dof_of[t[j]][dj] else {
                        continue;
                    };
                    let (kr, mr) = (&ke[NODE_DOFS * j + dj], &me[NODE_DOFS * j + dj]);
                    for i in 0..ELEMENT_NODES {
                        let base = col_ptr[col] + p[i][j];
                        let (free, rank) = (&self.dof_of[t[i]], &self.rank[t[i]]);
                        for di in 0..NODE_DOFS {
                            if free[di].is_some() {
                                // Element matrices are symmetric: row (i, di) of column (j, dj).
                                kv[base + rank[di]] += kr[NODE_DOFS * i + di];
                                mv[base + rank[di]] += mr[NODE_DOFS * i + di];
                            }
                        }
                    }
                }
            }
        }
        SystemMatrices {
            k: SparseColMat::new(self.symbolic.clone(), kv),
            m: SparseColMat::new(self.symbolic.clone(), mv),
        }
    }

    /// The Rayleigh-quotient terms' derivatives with respect to the element box sizes: for each
    /// of `vectors` (over the free DOFs; fixed DOFs count as zero), element e and box dimension d,
    /// `(phi^T dK_e/ds_d phi, phi^T dM_e/ds_d phi)`, indexed `[vector][element][d]`.
    ///
    /// Each element is differentiated exactly in its own size
    /// (`hex8_incompatible_size_gradients` in `solid.rs`), so a design derivative follows by the
    /// chain rule through the sizes, which are affine in the design under a fixed topology.
    /// Central differences of the element matrices at a design step do not do: next to a sliver
    /// (an element a few hundredths of a millimetre thin between two nearly coincident feature
    /// lines, e.g. ribs about as high as the magnets are thick) the matrices are far from linear
    /// over any useful step, and their rounding divided by a small one swamps the slope (the
    /// optimizer's h_r derivative was off by 16% at a 0.06 mm sliver, with the wrong sign at
    /// 0.01 mm).
    pub fn size_gradient_forms(
        &self,
        mesh: &Mesh,
        vectors: &[ColRef<'_, f64>],
    ) -> Vec<Vec<[(f64, f64); 3]>> {
        assert_eq!(
            mesh.elements.len(),
            self.pos.len(),
            "mesh does not match the pattern"
        );
        const N: usize = ELEMENT_NODES * NODE_DOFS;
        let mut library = ElementCache::new(hex8_incompatible_size_gradients);
        let mut forms = vec![Vec::with_capacity(mesh.elements.len()); vectors.len()];
        let mut local = [0.0; N];
        for el in &mesh.elements {
            let gradients = library.get(mesh, el);
            for (v, out) in vectors.iter().zip(&mut forms) {
                for (a, &node) in el.nodes.iter().enumerate() {
                    for (d, dof) in self.dof_of[node].iter().enumerate() {
                        local[NODE_DOFS * a + d] = dof.map_or(0.0, |i| v[i]);
                    }
                }
                out.push(std::array::from_fn(|d| {
                    let g = &gradients[d];
                    (quadratic_form(&g.k, &local), quadratic_form(&g.m, &local))
                }));
            }
        }
        forms
    }

    /// The 6 rigid-body motions of the assembled model (translations x, y, z; rotations about the
    /// x, y, z axes through `centre_m`), as an n x 6 matrix (their free DOFs).
    pub fn rigid_body_modes(&self, mesh: &Mesh, centre_m: [f64; 3]) -> Mat<f64> {
        let mut r = Mat::zeros(self.dofs(), 6);
        for (node, x) in mesh.nodes_m.iter().enumerate() {
            let p: [f64; 3] = std::array::from_fn(|k| x[k] - centre_m[k]);
            for k in 0..3 {
                // Rotation about axis k: u = e_k x p.
                let e: [f64; 3] = std::array::from_fn(|i| if i == k { 1.0 } else { 0.0 });
                let u = cross(e, p);
                for (i, (&u_i, dof)) in u.iter().zip(self.dof_of[node]).enumerate() {
                    if let Some(dof) = dof {
                        r[(dof, 3 + k)] = u_i;
                        if i == k {
                            r[(dof, k)] = 1.0;
                        }
                    }
                }
            }
        }
        r
    }

    /// The displacement of node `node` in the assembled vector `x`.
    /// Fixed DOFs read as zero.
    pub fn node_dofs(&self, x: &[f64], node: usize) -> [f64; NODE_DOFS] {
        std::array::from_fn(|d| self.dof_of[node][d].map_or(0.0, |dof| x[dof]))
    }
}

/// Identity of an element's matrices: box size and material; bit-exact after rounding away
/// last-bit noise of differences of equally spaced coordinates.
#[derive(Hash, PartialEq, Eq)]
struct ElementKey([u64; 4]);

/// Per-element data computed once per distinct element box and material: identical elements
/// share it, and a structured mesh has few distinct ones.
struct ElementCache<T> {
    slots: HashMap<ElementKey, usize>,
    items: Vec<Box<T>>,
    compute: fn([f64; 3], &SolidMaterial) -> T,
}

impl<T> ElementCache<T> {
    fn new(compute: fn([f64; 3], &SolidMaterial) -> T) -> Self {
        ElementCache {
            slots: HashMap::new(),
            items: Vec::new(),
            compute,
        }
    }

    fn get(&mut self, mesh: &Mesh, el: &Element) -> &T {
        let size = mesh.element_size_m(el);
        let (items, compute) = (&mut self.items, self.compute);
        let slot = *self
            .slots
            .entry(ElementKey::new(size, el))
            .or_insert_with(|| {
                items.push(Box::new(compute(size, &mesh.materials[el.material])));
                items.len() - 1
            });
        &self.items[slot]
    }
}

/// `x^T A x` of one element matrix.
fn quadratic_form(a: &ElementMatrix, x: &[f64; ELEMENT_NODES * NODE_DOFS]) -> f64 {
    a.iter()
        .zip(x)
        .map(|(row, xi)| xi * row.iter().zip(x).map(|(a, b)| a * b).sum::<f64>())
        .sum()
}

impl ElementKey {
    fn new(size_m: [f64; 3], el: &Element) -> Self {
        let r = |v: f64| ((v * 1e12).round() / 1e12 + 0.0).to_bits();
        ElementKey([r(size_m[0]), r(size_m[1]), r(size_m[2]), el.material as u64])
    }
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
