//! Modal analysis of a stage design: spec + theta_p -> mesh -> FE matrices -> eigenpairs, and the
//! plain-data result the later stages (placement, reduced model, control) use.

use crate::assembly::{AssemblyPattern, SystemMatrices};
use crate::geometry::{MassProperties, StageGeometry};
use crate::layout::{Layout, LayoutInstance};
use crate::mesh::{Element, Mesh, MeshModel, MeshTopology};
use crate::solid::NODE_XI;
use crate::symmetry::{image_count, mirrored_lines, mirrored_surface, Parity, SymmetryClass};
use anyhow::{anyhow, bail, Context, Result};
use faer::{ColRef, Mat, MatRef};
use serde::{Deserialize, Serialize};
use stage_spec::{ModelChoice, Spec, ThetaP};
use std::sync::Arc;
use std::time::Instant;

mod sparse;
pub use sparse::sparse_solver;

/// A mode's vertical (z) displacement sampled on the top surface of the stage.
///
/// The top surface is the tensor grid `x_m` x `y_m` of the plate mesh's node lines; `w[iy * nx + ix]`
/// is the mass-normalized mode's vertical displacement at `(x_m[ix], y_m[iy])`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfaceMode {
    /// "z", "theta_x", "theta_y" for the rigid modes; "flex1", "flex2", ... for flexible modes.
    pub label: String,
    /// Natural frequency (0 for the rigid modes).
    pub omega_rad_s: f64,
    pub w: Vec<f64>,
    /// The mode's mirror-symmetry class, when the analysis knows it (the quarter-model path).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub symmetry: Option<SymmetryClass>,
}

/// The top-surface view of a modal analysis: what placement and the reduced model need.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfaceModes {
    /// Grid lines of the top surface (ascending, metres, origin at the plate centre).
    pub x_m: Vec<f64>,
    pub y_m: Vec<f64>,
    /// The three out-of-plane rigid modes, mass-normalized: z translation, rotation theta_x about
    /// the x axis and theta_y about the y axis, both through the centre of mass.
    pub rigid: Vec<SurfaceMode>,
    /// Flexible modes, ascending frequency.
    pub flexible: Vec<SurfaceMode>,
    /// Total mass of the FE model and its centre of mass.
    pub mass_kg: f64,
    pub com_m: [f64; 3],
    /// Moments of inertia about the axes x and y through the centre of mass.
    pub ixx_kg_m2: f64,
    pub iyy_kg_m2: f64,
}

impl SurfaceModes {
    pub fn nx(&self) -> usize {
        self.x_m.len()
    }

    pub fn ny(&self) -> usize {
        self.y_m.len()
    }

    /// All top-surface grid nodes as (x_m, y_m), in the order of `SurfaceMode::w`.
    pub fn grid_points(&self) -> Vec<(f64, f64)> {
        self.y_m
            .iter()
            .flat_map(|&y| self.x_m.iter().map(move |&x| (x, y)))
            .collect()
    }

    /// Vertical displacement of `mode` at an arbitrary top-surface point, by bilinear interpolation
    /// in the grid cell that contains it (the hexahedron's own interpolation on its top face).
    /// Returns `None` outside the plate.
    pub fn w_at(&self, mode: &SurfaceMode, x_m: f64, y_m: f64) -> Option<f64> {
        let (ix, tx) = locate(&self.x_m, x_m)?;
        let (iy, ty) = locate(&self.y_m, y_m)?;
        let nx = self.nx();
        let w = |i: usize, j: usize| mode.w[j * nx + i];
        let (i1, j1) = ((ix + 1).min(nx - 1), (iy + 1).min(self.ny() - 1));
        Some(
            (1.0 - tx) * (1.0 - ty) * w(ix, iy)
                + tx * (1.0 - ty) * w(i1, iy)
                + (1.0 - tx) * ty * w(ix, j1)
                + tx * ty * w(i1, j1),
        )
    }
}

/// Index of the grid interval containing `v` and the local coordinate in [0, 1].
fn locate(lines: &[f64], v: f64) -> Option<(usize, f64)> {
    let (first, last) = (*lines.first()?, *lines.last()?);
    let tol = 1e-9 * (last - first).abs().max(1.0);
    if !(v >= first - tol && v <= last + tol) {
        return None;
    }
    if lines.len() == 1 {
        return Some((0, 0.0));
    }
    let i = lines.partition_point(|&l| l <= v).clamp(1, lines.len() - 1) - 1;
    let t = ((v - lines[i]) / (lines[i + 1] - lines[i])).clamp(0.0, 1.0);
    Some((i, t))
}

/// The eigen step of a modal analysis: the lowest `n_modes` eigenpairs of K phi = omega^2 M phi.
/// The production implementation is the sparse shift-invert solver of `crate::eigen`; tests plug in
/// independent reference solvers through the same interface.
pub trait EigenStep: Send {
    /// Buffers a solve may borrow and leave for the next one (any part's solver on the same
    /// worker thread): the analyzer keeps one per worker for its whole life.
    type Workspace: Default + Send;

    /// `rigid_basis` spans the rigid-body motions of the model (6 for the whole stage, 1 or 2
    /// for a symmetry class of the quarter model); `warm_start` holds a previous design's modes.
    fn solve(
        &mut self,
        workspace: &mut Self::Workspace,
        system: &SystemMatrices,
        n_modes: usize,
        rigid_basis: MatRef<'_, f64>,
        warm_start: Option<MatRef<'_, f64>>,
    ) -> Result<EigenSolution>;

    /// How many threads one solve may use (the quarter model runs its classes side by side).
    fn set_threads(&mut self, _threads: usize) {}
}

/// What an [`EigenStep`] returns.
pub struct EigenSolution {
    /// omega^2 ascending, the rigid modes first.
    pub eigenvalues: Vec<f64>,
    /// M-orthonormal vectors, n x n_modes.
    pub vectors: Mat<f64>,
    /// Time of the numeric factorization of K - sigma M (part of the solve).
    pub factorization_s: f64,
}

/// Builds the eigen step for a new assembly pattern (once per mesh topology: symbolic work).
pub type EigenStepFactory<S> = fn(&AssemblyPattern, usize) -> Result<S>;

/// Wall-clock time of the stages of one analysis.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// Topology, pattern and eigen-solver set-up (0 when reused): the wall time it adds, the
    /// solver's symbolic analysis running beside the assembly.
    pub setup_s: f64,
    pub mesh_s: f64,
    /// Assembly of K and M (the quarter model: summed over its classes, which assemble in
    /// parallel inside the eigen stage).
    pub assembly_s: f64,
    /// The whole eigen-solve, factorization included (the quarter model: the wall time of its
    /// parallel class solves, their assembly included).
    pub eigen_s: f64,
    /// Numeric factorizations of K - sigma M (summed over the classes).
    pub factorization_s: f64,
}

/// The `model` of a [`ModesSummary`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SolvedModel {
    /// The whole stage in one eigenproblem.
    Full,
    /// A quarter of the stage, one eigenproblem per symmetry class.
    Quarter,
    /// The half x >= 0 of a stage symmetric about x = 0 only: two eigenproblems.
    #[serde(rename = "half-x")]
    HalfX,
    /// The half y >= 0 of a stage symmetric about y = 0 only.
    #[serde(rename = "half-y")]
    HalfY,
}

impl SolvedModel {
    fn mesh_model(self) -> MeshModel {
        match self {
            SolvedModel::Full => MeshModel::Full,
            SolvedModel::Quarter => MeshModel::Quarter,
            SolvedModel::HalfX => MeshModel::HalfX,
            SolvedModel::HalfY => MeshModel::HalfY,
        }
    }

    fn of_mirrors(mirrors: [bool; 2]) -> Self {
        match MeshModel::of_mirrors(mirrors) {
            MeshModel::Full => SolvedModel::Full,
            MeshModel::Quarter => SolvedModel::Quarter,
            MeshModel::HalfX => SolvedModel::HalfX,
            MeshModel::HalfY => SolvedModel::HalfY,
        }
    }

    /// The mirror planes (x = 0, y = 0) that cut the solved mesh.
    pub fn mirrors(self) -> [bool; 2] {
        self.mesh_model().mirrors()
    }

    /// Copies of the solved mesh in the whole stage.
    fn multiplicity(self) -> f64 {
        self.mirrors()
            .iter()
            .map(|&c| if c { 2.0 } else { 1.0 })
            .product()
    }

    /// How the CLI describes it.
    pub fn describe(self) -> &'static str {
        match self {
            SolvedModel::Full => "the whole stage",
            SolvedModel::Quarter => "four quarter models, one per symmetry class",
            SolvedModel::HalfX => "two half models (x >= 0), even and odd about x = 0",
            SolvedModel::HalfY => "two half models (y >= 0), even and odd about y = 0",
        }
    }
}

/// One eigenproblem of an analysis: the whole stage, or one symmetry class of its quarter.
#[derive(Clone)]
pub struct ModelPart {
    /// The quarter model's symmetry class of the part.
    pub symmetry: Option<SymmetryClass>,
    /// The part's parities about the planes that cut the model (quarter or half).
    pub parity: Parity,
    pub pattern: Arc<AssemblyPattern>,
    /// omega^2: the part's rigid modes first, then its flexible modes ascending.
    pub eigenvalues: Vec<f64>,
    /// Mode vectors over the part's DOFs, orthonormal in the part's own mass matrix (a quarter's
    /// vectors have mass 1/4 over the whole stage); a warm start for the next analysis.
    pub vectors: Mat<f64>,
    pub n_rigid: usize,
}

/// Where a mode of the merged spectrum lives.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ModeRef {
    pub part: usize,
    pub column: usize,
}

/// The result of one modal analysis.
#[derive(Clone)]
pub struct ModalAnalysis {
    /// The grid family's design (all zero for a layout).
    pub theta: ThetaP,
    /// The design variables' values in the layout's variable order (the grid family: theta_p).
    pub design_mm: Vec<f64>,
    /// Closed-form mass of the solid.
    pub mass_kg: f64,
    /// Total mass of the FE model (the whole stage).
    pub fe_mass_kg: f64,
    pub mass_properties: MassProperties,
    pub rigid_hz: Vec<f64>,
    pub flexible_hz: Vec<f64>,
    /// DOFs of the whole stage's mesh (the quarter path solves about a quarter of them per class).
    pub dofs: usize,
    pub seconds: f64,
    pub timings: Timings,
    /// The top-surface view (placement candidates are `surface.grid_points()`).
    pub surface: SurfaceModes,
    /// omega^2 of the merged spectrum: the 6 rigid modes, then the lowest flexible modes.
    pub eigenvalues: Vec<f64>,
    /// The part and column of each entry of `eigenvalues`.
    pub modes: Vec<ModeRef>,
    pub model: SolvedModel,
    /// The solved mesh: the whole stage or its quarter x >= 0, y >= 0.
    pub mesh: Mesh,
    pub parts: Vec<ModelPart>,
}

impl std::fmt::Debug for ModalAnalysis {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ModalAnalysis")
            .field("theta", &self.theta)
            .field("mass_kg", &self.mass_kg)
            .field("flexible_hz", &self.flexible_hz)
            .field("dofs", &self.dofs)
            .field("model", &self.model)
            .finish_non_exhaustive()
    }
}

/// Per mode, per element of the solved mesh, per box dimension: `phi^T dK_e/ds phi` and
/// `phi^T dM_e/ds phi` (see [`ModalAnalysis::rayleigh_gradients`]).
#[derive(Debug, Clone)]
pub struct RayleighGradients {
    forms: Vec<Vec<[(f64, f64); 3]>>,
}

impl RayleighGradients {
    /// The forms summed per node-line interval of the solved mesh (`lines`: its node lines, see
    /// [`MeshTopology::model_lines`]): the mesh is a tensor grid, so an element's size along an
    /// axis is the length of its interval there, and a design change under the same topology
    /// moves the sizes only through the lines. The sums are computed once per analysis; each
    /// design variable then costs a pass over the intervals ([`LineForms::slopes`]) instead of
    /// one over the elements.
    pub fn line_forms(&self, mesh: &Mesh, lines: &[Vec<f64>; 3]) -> Result<LineForms> {
        let interval = |axis: usize, x: f64| -> Result<usize> {
            let l = &lines[axis];
            match l.binary_search_by(|v| v.total_cmp(&x)) {
                Ok(i) if i + 1 < l.len() => Ok(i),
                _ => anyhow::bail!("a mesh node at {x} m is not on a node line along axis {axis}"),
            }
        };
        // The element's lowest corner is its node 0 (NODE_XI[0] = (-1, -1, -1)).
        let cells: Vec<[usize; 3]> = mesh
            .elements
            .iter()
            .map(|e| {
                let p = mesh.nodes_m[e.nodes[0]];
                Ok([interval(0, p[0])?, interval(1, p[1])?, interval(2, p[2])?])
            })
            .collect::<Result<_>>()?;
        let sums = self
            .forms
            .iter()
            .map(|elements| {
                let mut per_axis: [Vec<(f64, f64)>; 3] =
                    std::array::from_fn(|a| vec![(0.0, 0.0); lines[a].len() - 1]);
                for (terms, cell) in elements.iter().zip(&cells) {
                    for d in 0..3 {
                        let slot = &mut per_axis[d][cell[d]];
                        slot.0 += terms[d].0;
                        slot.1 += terms[d].1;
                    }
                }
                per_axis
            })
            .collect();
        Ok(LineForms { sums })
    }
}

/// [`RayleighGradients`] summed per node-line interval (see [`RayleighGradients::line_forms`]).
#[derive(Debug, Clone)]
pub struct LineForms {
    /// Per mode, per axis, per interval: the sums of `phi^T dK_e/ds phi`, `phi^T dM_e/ds phi`.
    sums: Vec<[Vec<(f64, f64)>; 3]>,
}

impl LineForms {
    /// `d(phi^T K phi)/dp` and `d(phi^T M phi)/dp` of each mode for a design change dp = `h`
    /// that moves the solved mesh's node lines from `minus` to `plus` (the same topology at both
    /// ends, so the interval lengths change linearly in between).
    pub fn slopes(&self, minus: &[Vec<f64>; 3], plus: &[Vec<f64>; 3], h: f64) -> Vec<(f64, f64)> {
        let length_slopes: [Vec<f64>; 3] = std::array::from_fn(|a| {
            minus[a]
                .windows(2)
                .zip(plus[a].windows(2))
                .map(|(m, p)| ((p[1] - p[0]) - (m[1] - m[0])) / h)
                .collect()
        });
        self.sums
            .iter()
            .map(|per_axis| {
                (0..3).fold((0.0, 0.0), |acc, a| {
                    per_axis[a]
                        .iter()
                        .zip(&length_slopes[a])
                        .fold(acc, |(k, m), (t, ds)| (k + t.0 * ds, m + t.1 * ds))
                })
            })
            .collect()
    }
}

impl ModalAnalysis {
    /// The symmetry class of mode `mode` (index into `eigenvalues`), if the analysis knows it.
    pub fn symmetry(&self, mode: usize) -> Option<SymmetryClass> {
        self.parts[self.modes[mode].part].symmetry
    }

    /// The solved mesh of `geometry` under `topology` for this analysis' model: what a
    /// re-analysis of a changed design assembles with `parts`' patterns.
    pub fn model_mesh(&self, topology: &MeshTopology, geometry: &StageGeometry) -> Result<Mesh> {
        topology.model_mesh(geometry, self.model.mesh_model())
    }

    /// The node lines of [`ModalAnalysis::model_mesh`] (see [`MeshTopology::model_lines`]).
    pub fn model_lines(
        &self,
        topology: &MeshTopology,
        geometry: &StageGeometry,
    ) -> Result<[Vec<f64>; 3]> {
        topology.model_lines(geometry, self.model.mesh_model())
    }

    /// The element-size derivatives of the Rayleigh quotient's terms of the flexible modes
    /// `flexible` (0-based), each with its part's matrices: what the eigenvalues' design
    /// derivatives follow from ([`RayleighGradients::line_forms`], [`LineForms::slopes`]).
    pub fn rayleigh_gradients(&self, flexible: &[usize]) -> RayleighGradients {
        let mut forms = vec![Vec::new(); flexible.len()];
        for (p, part) in self.parts.iter().enumerate() {
            let (slots, vectors): (Vec<usize>, Vec<ColRef<'_, f64>>) = flexible
                .iter()
                .enumerate()
                .filter_map(|(slot, &f)| {
                    let ModeRef { part, column } = self.modes[6 + f];
                    (part == p).then(|| (slot, self.parts[p].vectors.col(column)))
                })
                .unzip();
            if slots.is_empty() {
                continue;
            }
            for (slot, f) in slots
                .into_iter()
                .zip(part.pattern.size_gradient_forms(&self.mesh, &vectors))
            {
                forms[slot] = f;
            }
        }
        RayleighGradients { forms }
    }

    /// The whole stage's mesh, and the displacements of its nodes in each mode.
    pub fn full_view(&self) -> FullView<'_> {
        FullView::new(self)
    }

    /// The JSON summary the CLI prints (the contract other tools read).
    pub fn summary(&self, spec_name: &str) -> ModesSummary {
        ModesSummary {
            spec: spec_name.to_string(),
            theta_p_mm: self.theta.to_array(),
            mass_kg: self.mass_kg,
            fe_mass_kg: self.fe_mass_kg,
            com_m: self.mass_properties.com_m,
            rigid_hz: self.rigid_hz.clone(),
            flexible_hz: self.flexible_hz.clone(),
            flexible_symmetry: (6..self.eigenvalues.len())
                .map(|m| self.symmetry(m))
                .collect::<Option<Vec<_>>>(),
            model: self.model,
            dofs: self.dofs,
            seconds: self.seconds,
            timings: self.timings,
            variables_mm: Default::default(),
        }
    }
}

/// The whole stage's mesh with, per node, the solved node it images (a quarter model's nodes
/// mirrored into the other three quarters).
pub struct FullView<'a> {
    analysis: &'a ModalAnalysis,
    pub mesh: Mesh,
    /// Per whole-mesh node: (solved node, mirrored in x = 0, mirrored in y = 0).
    source: Vec<(usize, bool, bool)>,
}

impl<'a> FullView<'a> {
    fn new(analysis: &'a ModalAnalysis) -> Self {
        let solved = &analysis.mesh;
        if analysis.model == SolvedModel::Full {
            return FullView {
                analysis,
                mesh: solved.clone(),
                source: (0..solved.nodes_m.len())
                    .map(|n| (n, false, false))
                    .collect(),
            };
        }
        let cut = analysis.model.mirrors();
        // The images: slot mx + 2 my, only for the planes that cut the model.
        let images: Vec<(usize, bool, bool)> =
            [(false, false), (true, false), (false, true), (true, true)]
                .into_iter()
                .enumerate()
                .filter(|&(_, (mx, my))| (!mx || cut[0]) && (!my || cut[1]))
                .map(|(k, (mx, my))| (k, mx, my))
                .collect();
        let mut image_of = vec![[usize::MAX; 4]; solved.nodes_m.len()];
        let mut nodes_m = Vec::new();
        let mut source = Vec::new();
        for &(k, mx, my) in &images {
            for (n, p) in solved.nodes_m.iter().enumerate() {
                let on_plane = (mx && p[0] == 0.0) || (my && p[1] == 0.0);
                image_of[n][k] = if on_plane {
                    // The node is its own image in that plane.
                    let base = usize::from(mx && p[0] != 0.0) + 2 * usize::from(my && p[1] != 0.0);
                    image_of[n][base]
                } else {
                    nodes_m.push([
                        if mx { -p[0] } else { p[0] },
                        if my { -p[1] } else { p[1] },
                        p[2],
                    ]);
                    source.push((n, mx, my));
                    nodes_m.len() - 1
                };
            }
        }
        let mut elements = Vec::with_capacity(4 * solved.elements.len());
        for &(k, mx, my) in &images {
            for e in &solved.elements {
                // Corner c of the image box is the image of the solved corner whose local
                // coordinates are c's reflected.
                let nodes = std::array::from_fn(|c| {
                    let xi = NODE_XI[c];
                    let want = [
                        if mx { -xi[0] } else { xi[0] },
                        if my { -xi[1] } else { xi[1] },
                        xi[2],
                    ];
                    let from = NODE_XI
                        .iter()
                        .position(|x| *x == want)
                        .expect("a hexahedron corner");
                    image_of[e.nodes[from]][k]
                });
                elements.push(Element {
                    nodes,
                    material: e.material,
                });
            }
        }
        FullView {
            analysis,
            mesh: Mesh {
                nodes_m,
                elements,
                materials: solved.materials.clone(),
                material_names: solved.material_names.clone(),
                surface: None,
            },
            source,
        }
    }

    /// The displacement of every whole-mesh node in mode `mode` (index into `eigenvalues`),
    /// mass-normalized over the whole stage.
    pub fn node_displacements(&self, mode: usize) -> Vec<[f64; 3]> {
        let a = self.analysis;
        let ModeRef { part, column } = a.modes[mode];
        let part = &a.parts[part];
        let x: Vec<f64> = part.vectors.col(column).iter().copied().collect();
        let scale = 1.0 / a.model.multiplicity().sqrt();
        self.source
            .iter()
            .map(|&(n, mx, my)| {
                let u = part.pattern.node_dofs(&x, n).map(|v| v * scale);
                part.parity.image_displacement(u, [mx, my])
            })
            .collect()
    }
}

/// What `optimizer modes --json` prints.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModesSummary {
    pub spec: String,
    pub theta_p_mm: [f64; 5],
    pub mass_kg: f64,
    pub fe_mass_kg: f64,
    pub com_m: [f64; 3],
    pub rigid_hz: Vec<f64>,
    pub flexible_hz: Vec<f64>,
    /// The symmetry class of each flexible mode (the quarter path; absent for the full model).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub flexible_symmetry: Option<Vec<SymmetryClass>>,
    pub model: SolvedModel,
    pub dofs: usize,
    pub seconds: f64,
    pub timings: Timings,
    /// The layout family's design variables by name (absent for the grid family, whose design
    /// is `theta_p_mm`).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub variables_mm: std::collections::BTreeMap<String, f64>,
}

/// A reusable modal analyzer: keeps the mesh topology, the assembly patterns and the eigen-solvers'
/// symbolic factorizations while theta_p changes, so an optimization loop only pays for values.
pub struct ModalAnalyzer<S: EigenStep> {
    spec: Spec,
    /// The spec's stage description, compiled on first use.
    layout: Option<Layout>,
    factory: EigenStepFactory<S>,
    state: Option<TopologyState<S>>,
    /// One per worker thread; kept across designs and topologies when `keep_workspaces`.
    workspaces: Vec<S::Workspace>,
    keep_workspaces: bool,
}

struct TopologyState<S> {
    topology: MeshTopology,
    model: SolvedModel,
    parts: Vec<PartState<S>>,
}

struct PartState<S> {
    symmetry: Option<SymmetryClass>,
    parity: Parity,
    pattern: Arc<AssemblyPattern>,
    solver: S,
    /// Modes (rigid included) the next solve asks for: adapted from solve to solve.
    n_modes: usize,
}

/// What one part's solve returns.
struct PartSolution {
    eigenvalues: Vec<f64>,
    vectors: Mat<f64>,
    factorization_s: f64,
    assembly_s: f64,
    /// `r^T M r` of each rigid-basis column of the part (index into the 6 rigid motions).
    rigid_mass: Vec<(usize, f64)>,
    /// The rigid-basis columns of the part, over its DOFs (for the surface view).
    rigid_basis: Mat<f64>,
}

impl PartSolution {
    /// The flexible columns of `vectors` (after the rigid basis).
    fn flexible_vectors(&self) -> MatRef<'_, f64> {
        let r = self.rigid_basis.ncols();
        self.vectors.as_ref().subcols(r, self.vectors.ncols() - r)
    }
}

/// Frequencies below this are rigid-body modes; one more mode below it means a mechanism.
const RIGID_LIMIT_HZ: f64 = 1.0;
/// Extra modes each symmetry class computes beyond its share of the merged spectrum.
const CLASS_MARGIN_MODES: usize = 2;
/// Rounds of "ask a class for more modes" before giving up (each round at least doubles the
/// shortfall's margin; two suffice in practice).
const MAX_CLASS_ROUNDS: usize = 6;

impl<S: EigenStep> ModalAnalyzer<S> {
    pub fn with_solver(spec: &Spec, factory: EigenStepFactory<S>) -> Self {
        ModalAnalyzer {
            spec: spec.clone(),
            layout: None,
            factory,
            state: None,
            workspaces: Vec::new(),
            keep_workspaces: false,
        }
    }

    /// Keeps the eigen-solves' buffers between analyses (a design loop: no fresh pages mapped and
    /// cleared for every solve, a third of an optimization's time on the 2-core machine). By
    /// default each solve allocates them and frees them after it, so a single analysis peaks
    /// lower (the case-1 CLI run: 373-394 against 440-510 MB).
    pub fn keep_workspaces(mut self, keep: bool) -> Self {
        self.keep_workspaces = keep;
        self
    }

    pub fn spec(&self) -> &Spec {
        &self.spec
    }

    /// The mesh topology of the last analysis (None before the first): later designs are meshed
    /// under it until their feature lines reorder.
    pub fn topology(&self) -> Option<&MeshTopology> {
        self.state.as_ref().map(|s| &s.topology)
    }

    /// Modal analysis of design `theta`; `warm_start` (a previous result of this analyzer) speeds
    /// up the eigen-solve after a small design change.
    pub fn analyze(
        &mut self,
        theta: &ThetaP,
        warm_start: Option<&ModalAnalysis>,
    ) -> Result<ModalAnalysis> {
        let geometry = StageGeometry::new(&self.spec, theta)?;
        self.analyze_geometry(&geometry, theta, warm_start)
    }

    /// The spec's stage description (compiled once).
    pub fn layout(&mut self) -> Result<&Layout> {
        if self.layout.is_none() {
            let mut layout = Layout::of_spec(&self.spec)?;
            // The linear constraints between variables are the optimizer's: a design outside
            // them is still a stage (COBYLA probes there), only not an admissible one.
            layout.constraints.clear();
            self.layout = Some(layout);
        }
        Ok(self.layout.as_ref().expect("set above"))
    }

    /// Modal analysis of the spec's stage (either family) at the design variables `values_mm`
    /// (the layout's variable order; the grid family's is theta_p's).
    pub fn analyze_design(
        &mut self,
        values_mm: &[f64],
        warm_start: Option<&ModalAnalysis>,
    ) -> Result<ModalAnalysis> {
        let geometry = self.layout()?.instantiate(values_mm)?;
        let theta = match <[f64; 5]>::try_from(values_mm) {
            Ok(v) if self.spec.geometry.family == "grid" => ThetaP::from_array(v),
            _ => ThetaP::default(),
        };
        let mut analysis = self.analyze_geometry(&geometry, &theta, warm_start)?;
        analysis.design_mm = values_mm.to_vec();
        Ok(analysis)
    }

    /// Modal analysis of a stage layout (`theta` labels the result). The quarter path needs a
    /// layout symmetric about x = 0 and y = 0; any other is solved whole.
    pub fn analyze_geometry(
        &mut self,
        geometry: &StageGeometry,
        theta: &ThetaP,
        warm_start: Option<&ModalAnalysis>,
    ) -> Result<ModalAnalysis> {
        let start = Instant::now();
        let mut timings = Timings::default();
        let n_flexible = self.spec.modes.flexible_modes;
        let reuse = self
            .state
            .as_ref()
            .is_some_and(|s| s.topology.matches(geometry));
        let t = Instant::now();
        if !reuse {
            let topology = MeshTopology::new(geometry, &self.spec.mesh);
            topology.check_size(self.spec.mesh.max_dofs)?;
            let model = match self.spec.modes.model {
                ModelChoice::Auto => SolvedModel::of_mirrors(topology.mirrors()),
                ModelChoice::Full => SolvedModel::Full,
            };
            let mesh = topology.model_mesh(geometry, model.mesh_model())?;
            timings.mesh_s = t.elapsed().as_secs_f64();
            let parts = self.set_up_parts(&mesh, model, n_flexible)?;
            self.state = Some(TopologyState {
                topology,
                model,
                parts,
            });
            timings.setup_s = t.elapsed().as_secs_f64() - timings.mesh_s;
        }
        let state = self.state.as_mut().expect("state set above");
        let t = Instant::now();
        let mesh = state
            .topology
            .model_mesh(geometry, state.model.mesh_model())?;
        if reuse {
            timings.mesh_s = t.elapsed().as_secs_f64();
        }
        let mass_properties = geometry.mass_properties();
        let t = Instant::now();
        let solved = solve_parts(
            &mut state.parts,
            self.keep_workspaces.then_some(&mut self.workspaces),
            &mesh,
            mass_properties.com_m,
            n_flexible,
            warm_start,
        )
        .with_context(|| {
            format!(
                "modal analysis of theta_p = {:?} mm ({} DOFs)",
                theta.to_array(),
                state.parts.iter().map(|p| p.pattern.dofs()).sum::<usize>()
            )
        })?;
        timings.eigen_s = t.elapsed().as_secs_f64();
        timings.assembly_s = solved.iter().map(|s| s.assembly_s).sum();
        timings.factorization_s = solved.iter().map(|s| s.factorization_s).sum();
        if state.model == SolvedModel::Full {
            timings.eigen_s -= timings.assembly_s;
        }
        let modes = merged_spectrum(&solved, n_flexible);
        let eigenvalues: Vec<f64> = modes
            .iter()
            .map(|m| solved[m.part].eigenvalues[m.column])
            .collect();
        let hz: Vec<f64> = eigenvalues.iter().map(|&l| hz_of(l)).collect();
        let model = state.model;
        let surface = surface_modes(
            &mesh,
            model,
            &state.parts,
            &solved,
            &modes,
            &eigenvalues,
            &mass_properties,
        )?;
        let parts: Vec<ModelPart> = state
            .parts
            .iter()
            .zip(solved)
            .map(|(p, s)| ModelPart {
                symmetry: p.symmetry,
                parity: p.parity,
                pattern: p.pattern.clone(),
                n_rigid: s.rigid_basis.ncols(),
                eigenvalues: s.eigenvalues,
                vectors: s.vectors,
            })
            .collect();
        let multiplicity = model.multiplicity();
        let dofs = match model {
            SolvedModel::Full => parts[0].pattern.dofs(),
            _ => {
                let cut = model.mirrors();
                3 * mesh
                    .nodes_m
                    .iter()
                    .map(|&p| image_count(p, cut))
                    .sum::<usize>()
            }
        };
        Ok(ModalAnalysis {
            theta: *theta,
            design_mm: theta.to_array().to_vec(),
            mass_kg: mass_properties.mass_kg,
            fe_mass_kg: multiplicity * mesh.mass_kg(),
            mass_properties,
            rigid_hz: hz[..6].to_vec(),
            flexible_hz: hz[6..].to_vec(),
            dofs,
            seconds: start.elapsed().as_secs_f64(),
            timings,
            surface,
            eigenvalues,
            modes,
            model,
            mesh,
            parts,
        })
    }

    /// Patterns and eigen-solvers of the parts of a new topology (the solvers' symbolic work runs
    /// side by side).
    fn set_up_parts(
        &self,
        mesh: &Mesh,
        model: SolvedModel,
        n_flexible: usize,
    ) -> Result<Vec<PartState<S>>> {
        let classes = Parity::parts(model.mirrors());
        let factory = self.factory;
        let threads = worker_threads(classes.len());
        let n_classes = classes.len();
        let set_up = |parity: Parity| -> Result<PartState<S>> {
            let pattern = Arc::new(if model == SolvedModel::Full {
                AssemblyPattern::new(mesh)
            } else {
                AssemblyPattern::with_fixed(mesh, |n| parity.fixed_components(mesh.nodes_m[n]))
            });
            let n_modes = if model == SolvedModel::Full {
                6 + n_flexible
            } else {
                parity.rigid_columns().len() + n_flexible.div_ceil(n_classes) + CLASS_MARGIN_MODES
            };
            let mut solver = factory(&pattern, n_modes)?;
            solver.set_threads(threads.solve);
            Ok(PartState {
                symmetry: parity.class(),
                parity,
                pattern,
                solver,
                n_modes,
            })
        };
        std::thread::scope(|scope| {
            let handles: Vec<_> = classes
                .iter()
                .map(|&c| scope.spawn(move || set_up(c)))
                .collect();
            handles
                .into_iter()
                .map(|h| {
                    h.join()
                        .map_err(|_| anyhow!("eigen-solver set-up panicked"))?
                })
                .collect()
        })
    }
}

/// How the solves share the machine's cores.
struct WorkerThreads {
    /// Parts solved at once.
    workers: usize,
    /// Threads each solve may use.
    solve: usize,
}

fn worker_threads(parts: usize) -> WorkerThreads {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let workers = cores.min(parts).max(1);
    WorkerThreads {
        workers,
        solve: (cores / workers).max(1),
    }
}

fn hz_of(lambda: f64) -> f64 {
    lambda.max(0.0).sqrt() / (2.0 * std::f64::consts::PI)
}

/// Solves every part, then asks the symmetry classes whose computed modes stop below the merged
/// spectrum's cut-off for more, until the merged lowest `n_flexible` flexible modes provably
/// contain every class's modes below the cut-off: a class whose highest computed mode lies at or
/// above the cut-off has no uncomputed mode below it.
fn solve_parts<S: EigenStep>(
    parts: &mut [PartState<S>],
    mut workspaces: Option<&mut Vec<S::Workspace>>,
    mesh: &Mesh,
    com_m: [f64; 3],
    n_flexible: usize,
    warm_start: Option<&ModalAnalysis>,
) -> Result<Vec<PartSolution>> {
    let warm: Vec<Option<MatRef<'_, f64>>> =
        parts.iter().map(|p| warm_vectors(warm_start, p)).collect();
    let all: Vec<usize> = (0..parts.len()).collect();
    let mut solved: Vec<Option<PartSolution>> = (0..parts.len()).map(|_| None).collect();
    let mut pending = all.clone();
    for _round in 0..MAX_CLASS_ROUNDS {
        // A part solved before (a re-solve for more modes) starts from its own vectors.
        let starts: Vec<Option<MatRef<'_, f64>>> = solved
            .iter()
            .zip(&warm)
            .map(|(own, warm)| own.as_ref().map(PartSolution::flexible_vectors).or(*warm))
            .collect();
        let results = solve_in_parallel(
            parts,
            workspaces.as_deref_mut(),
            &pending,
            mesh,
            com_m,
            &starts,
        )?;
        drop(starts);
        for (i, r) in pending.iter().zip(results) {
            solved[*i] = Some(r);
        }
        let done: Vec<&PartSolution> = solved.iter().map(|s| s.as_ref().expect("solved")).collect();
        pending = short_parts(parts, &done, n_flexible);
        if pending.is_empty() {
            adapt_requests(parts, &done, n_flexible);
            return Ok(solved.into_iter().map(|s| s.expect("solved")).collect());
        }
        for &i in &pending {
            let have = parts[i].n_modes;
            parts[i].n_modes = have + (have / 2).max(CLASS_MARGIN_MODES);
        }
    }
    bail!("the symmetry classes did not cover the lowest {n_flexible} flexible modes after {MAX_CLASS_ROUNDS} rounds")
}

/// The previous analysis' flexible vectors of the same part, as a warm start. Only flexible
/// ones: its rigid modes are the rigid basis of a mesh whose nodes have moved, so after a larger
/// step they survive the solver's filter as junk columns that only widen the block.
fn warm_vectors<'a, S>(
    warm: Option<&'a ModalAnalysis>,
    part: &PartState<S>,
) -> Option<MatRef<'a, f64>> {
    let previous = warm?
        .parts
        .iter()
        .find(|w| w.parity == part.parity && w.pattern.dofs() == part.pattern.dofs())?;
    let v = previous.vectors.as_ref();
    (v.ncols() > previous.n_rigid)
        .then(|| v.subcols(previous.n_rigid, v.ncols() - previous.n_rigid))
}

/// Solves the parts `which` on the worker threads, each from its `starts` vectors.
/// With `workspaces` (kept by the analyzer), each worker lends its own to its solves; without,
/// every solve allocates its buffers and frees them after it (a lower peak for one analysis).
fn solve_in_parallel<S: EigenStep>(
    parts: &mut [PartState<S>],
    workspaces: Option<&mut Vec<S::Workspace>>,
    which: &[usize],
    mesh: &Mesh,
    com_m: [f64; 3],
    starts: &[Option<MatRef<'_, f64>>],
) -> Result<Vec<PartSolution>> {
    let threads = worker_threads(which.len());
    let mut jobs: Vec<(usize, &mut PartState<S>)> = parts
        .iter_mut()
        .enumerate()
        .filter(|(i, _)| which.contains(i))
        .collect();
    for (_, p) in jobs.iter_mut() {
        p.solver.set_threads(threads.solve);
    }
    let queue = std::sync::Mutex::new(jobs.iter_mut().collect::<Vec<_>>());
    let results = std::sync::Mutex::new(Vec::new());
    let mut lent: Vec<Option<&mut S::Workspace>> = match workspaces {
        Some(kept) => {
            if kept.len() < threads.workers {
                kept.resize_with(threads.workers, Default::default);
            }
            kept.iter_mut().take(threads.workers).map(Some).collect()
        }
        None => (0..threads.workers).map(|_| None).collect(),
    };
    std::thread::scope(|scope| {
        for mut kept in lent.drain(..) {
            let (queue, results) = (&queue, &results);
            scope.spawn(move || loop {
                let Some((i, part)) = queue.lock().expect("queue").pop() else {
                    break;
                };
                let mut own = S::Workspace::default();
                let workspace = kept.as_deref_mut().unwrap_or(&mut own);
                let result = solve_part(part, workspace, mesh, com_m, starts[*i]);
                results.lock().expect("results").push((*i, result));
            });
        }
    });
    let mut results = results.into_inner().expect("results");
    results.sort_by_key(|(i, _)| *i);
    results
        .into_iter()
        .map(|(i, r)| {
            r.with_context(|| match (parts[i].symmetry, parts[i].parity.mirrors()) {
                (Some(class), _) => format!("symmetry class {class} of the quarter model"),
                (None, [false, false]) => "the whole stage".to_string(),
                (None, _) => format!(
                    "symmetry class {} of the half model",
                    parts[i].parity.label()
                ),
            })
        })
        .collect()
}

/// Assembles and solves one part.
fn solve_part<S: EigenStep>(
    part: &mut PartState<S>,
    workspace: &mut S::Workspace,
    mesh: &Mesh,
    com_m: [f64; 3],
    warm: Option<MatRef<'_, f64>>,
) -> Result<PartSolution> {
    let t = Instant::now();
    let system = part.pattern.assemble(mesh);
    let assembly_s = t.elapsed().as_secs_f64();
    let all_rigid = part.pattern.rigid_body_modes(mesh, com_m);
    let columns = part.parity.rigid_columns();
    let rigid_basis = Mat::from_fn(all_rigid.nrows(), columns.len(), |i, j| {
        all_rigid[(i, columns[j])]
    });
    let rigid_mass = columns
        .iter()
        .enumerate()
        .map(|(j, &c)| {
            let r = rigid_basis.col(j);
            let mr = &system.m * r;
            (c, r.transpose() * &mr)
        })
        .collect();
    let warm = warm.filter(|v| v.nrows() == part.pattern.dofs());
    let EigenSolution {
        eigenvalues,
        vectors,
        factorization_s,
    } = part
        .solver
        .solve(workspace, &system, part.n_modes, rigid_basis.as_ref(), warm)?;
    if eigenvalues.len() < part.n_modes {
        bail!(
            "the eigen-solver returned {} modes, {} were asked for",
            eigenvalues.len(),
            part.n_modes
        );
    }
    let n_rigid = columns.len();
    if hz_of(eigenvalues[n_rigid]) < RIGID_LIMIT_HZ {
        bail!(
            "the FE model has more than its {n_rigid} rigid-body modes (a mechanism: frequencies {:?} Hz)",
            eigenvalues.iter().take(n_rigid + 2).map(|&l| hz_of(l)).collect::<Vec<_>>()
        );
    }
    Ok(PartSolution {
        eigenvalues,
        vectors,
        factorization_s,
        assembly_s,
        rigid_mass,
        rigid_basis,
    })
}

/// The flexible modes of all parts, ascending (ties: part order).
fn flexible_by_frequency(solved: &[&PartSolution]) -> Vec<(f64, ModeRef)> {
    let mut all: Vec<(f64, ModeRef)> = solved
        .iter()
        .enumerate()
        .flat_map(|(part, s)| {
            let r = s.rigid_basis.ncols();
            (r..s.eigenvalues.len())
                .map(move |column| (s.eigenvalues[column], ModeRef { part, column }))
        })
        .collect();
    all.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.part.cmp(&b.1.part)));
    all
}

/// The parts that may be missing modes below the cut-off (the `n_flexible`-th merged flexible
/// eigenvalue): their highest computed mode lies below it.
fn short_parts<S>(
    parts: &[PartState<S>],
    solved: &[&PartSolution],
    n_flexible: usize,
) -> Vec<usize> {
    let all = flexible_by_frequency(solved);
    let Some(&(cutoff, _)) = all.get(n_flexible.saturating_sub(1)) else {
        return (0..parts.len()).collect();
    };
    if parts.len() == 1 {
        return Vec::new();
    }
    solved
        .iter()
        .enumerate()
        .filter(|(_, s)| s.eigenvalues.last().is_some_and(|&top| top < cutoff))
        .map(|(i, _)| i)
        .collect()
}

/// Sets each class's next request to the modes it contributed plus a margin.
fn adapt_requests<S>(parts: &mut [PartState<S>], solved: &[&PartSolution], n_flexible: usize) {
    if parts.len() == 1 {
        return;
    }
    let all = flexible_by_frequency(solved);
    for (i, part) in parts.iter_mut().enumerate() {
        let used = all
            .iter()
            .take(n_flexible)
            .filter(|(_, m)| m.part == i)
            .count();
        part.n_modes = solved[i].rigid_basis.ncols() + used + CLASS_MARGIN_MODES;
    }
}

/// The merged spectrum: the rigid modes of every part (in the order of the 6 rigid motions),
/// then the lowest `n_flexible` flexible modes of all parts.
fn merged_spectrum(solved: &[PartSolution], n_flexible: usize) -> Vec<ModeRef> {
    let refs: Vec<&PartSolution> = solved.iter().collect();
    let mut rigid: Vec<(usize, ModeRef)> = solved
        .iter()
        .enumerate()
        .flat_map(|(part, s)| {
            s.rigid_mass
                .iter()
                .enumerate()
                .map(move |(column, &(motion, _))| (motion, ModeRef { part, column }))
        })
        .collect();
    rigid.sort_by_key(|(motion, _)| *motion);
    rigid
        .into_iter()
        .map(|(_, m)| m)
        .chain(
            flexible_by_frequency(&refs)
                .into_iter()
                .take(n_flexible)
                .map(|(_, m)| m),
        )
        .collect()
}

/// The top-surface view: the z = 0 node lines of the whole stage, the 3 out-of-plane rigid modes
/// about the centre of mass (mass-normalized with the FE mass matrix) and the flexible modes'
/// vertical displacement; the quarter model's mirrored into the whole surface.
fn surface_modes<S>(
    mesh: &Mesh,
    model: SolvedModel,
    parts: &[PartState<S>],
    solved: &[PartSolution],
    modes: &[ModeRef],
    eigenvalues: &[f64],
    mass: &MassProperties,
) -> Result<SurfaceModes> {
    let Some(grid) = &mesh.surface else {
        bail!("the mesh has no top-surface grid");
    };
    let multiplicity = model.multiplicity();
    // w over the whole surface of the part vector x, scaled by `scale`.
    let surface_w = |part: usize, x: ColRef<'_, f64>, scale: f64| -> Vec<f64> {
        let x: Vec<f64> = x.iter().map(|v| v * scale).collect();
        let w: Vec<f64> = grid
            .nodes
            .iter()
            .map(|&n| parts[part].pattern.node_dofs(&x, n)[2])
            .collect();
        if model == SolvedModel::Full {
            w
        } else {
            mirrored_surface(&w, grid.x_m.len(), grid.y_m.len(), parts[part].parity)
        }
    };
    // The rigid motion `motion` (0..6): its part, basis column and mass over the whole stage.
    let rigid_motion = |motion: usize| -> Result<(usize, usize, f64)> {
        solved
            .iter()
            .enumerate()
            .find_map(|(part, s)| {
                s.rigid_mass
                    .iter()
                    .position(|&(m, _)| m == motion)
                    .map(|j| (part, j, multiplicity * s.rigid_mass[j].1))
            })
            .ok_or_else(|| anyhow!("no part carries rigid motion {motion}"))
    };
    let rigid = [("z", 2), ("theta_x", 3), ("theta_y", 4)]
        .iter()
        .map(|&(label, motion)| {
            let (part, j, mass) = rigid_motion(motion)?;
            Ok(SurfaceMode {
                label: label.to_string(),
                omega_rad_s: 0.0,
                w: surface_w(part, solved[part].rigid_basis.col(j), 1.0 / mass.sqrt()),
                symmetry: parts[part].symmetry,
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let flexible = (6..modes.len())
        .map(|i| {
            let ModeRef { part, column } = modes[i];
            SurfaceMode {
                label: format!("flex{}", i - 5),
                omega_rad_s: eigenvalues[i].max(0.0).sqrt(),
                w: surface_w(
                    part,
                    solved[part].vectors.col(column),
                    1.0 / multiplicity.sqrt(),
                ),
                symmetry: parts[part].symmetry,
            }
        })
        .collect();
    let cut = model.mirrors();
    let lines = |l: &[f64], cut: bool| if cut { mirrored_lines(l) } else { l.to_vec() };
    Ok(SurfaceModes {
        x_m: lines(&grid.x_m, cut[0]),
        y_m: lines(&grid.y_m, cut[1]),
        rigid,
        flexible,
        mass_kg: multiplicity * mesh.mass_kg(),
        com_m: mass.com_m,
        ixx_kg_m2: rigid_motion(3)?.2,
        iyy_kg_m2: rigid_motion(4)?.2,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_interpolation_reproduces_a_bilinear_field() {
        let x_m = vec![-1.0, 0.0, 0.5, 1.0];
        let y_m = vec![-1.0, 1.0];
        let f = |x: f64, y: f64| 1.0 + 2.0 * x - 3.0 * y + 0.5 * x * y;
        let w = y_m
            .iter()
            .flat_map(|&y| x_m.iter().map(move |&x| f(x, y)))
            .collect();
        let mode = SurfaceMode {
            label: "t".into(),
            omega_rad_s: 1.0,
            w,
            symmetry: None,
        };
        let s = SurfaceModes {
            x_m,
            y_m,
            rigid: vec![],
            flexible: vec![mode.clone()],
            mass_kg: 1.0,
            com_m: [0.0; 3],
            ixx_kg_m2: 1.0,
            iyy_kg_m2: 1.0,
        };
        for (x, y) in [(0.25, 0.3), (-0.7, -0.9), (1.0, 1.0), (0.5, 0.0)] {
            assert!((s.w_at(&mode, x, y).unwrap() - f(x, y)).abs() < 1e-12);
        }
        assert!(s.w_at(&mode, 1.5, 0.0).is_none());
    }
}
