//! Modal analysis of a stage design: spec + theta_p -> mesh -> FE matrices -> eigenpairs, and the
//! plain-data result the later stages (placement, reduced model, control) use.

use crate::assembly::{AssemblyPattern, SystemMatrices};
use crate::geometry::{MassProperties, StageGeometry};
use crate::mesh::{Mesh, MeshTopology};
use crate::spec::{Spec, ThetaP};
use crate::symmetry::SymmetryClass;
use anyhow::{anyhow, bail, Context, Result};
use faer::{Mat, MatRef};
use serde::{Deserialize, Serialize};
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
    /// `rigid_basis` spans the 6 rigid-body motions; `warm_start` holds a previous design's modes.
    fn solve(
        &mut self,
        system: &SystemMatrices,
        n_modes: usize,
        rigid_basis: MatRef<'_, f64>,
        warm_start: Option<MatRef<'_, f64>>,
    ) -> Result<EigenSolution>;
}

/// What an [`EigenStep`] returns.
pub struct EigenSolution {
    /// omega^2 ascending, the 6 rigid modes first.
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
    pub assembly_s: f64,
    /// The whole eigen-solve, factorization included.
    pub eigen_s: f64,
    pub factorization_s: f64,
}

/// The result of one modal analysis.
#[derive(Clone)]
pub struct ModalAnalysis {
    pub theta: ThetaP,
    /// Closed-form mass of the solid.
    pub mass_kg: f64,
    /// Total mass of the FE model.
    pub fe_mass_kg: f64,
    pub mass_properties: MassProperties,
    pub rigid_hz: Vec<f64>,
    pub flexible_hz: Vec<f64>,
    pub dofs: usize,
    pub seconds: f64,
    pub timings: Timings,
    /// The top-surface view (placement candidates are `surface.grid_points()`).
    pub surface: SurfaceModes,
    /// omega^2 of every computed mode (6 rigid first).
    pub eigenvalues: Vec<f64>,
    /// Mode vectors over the assembled DOFs (n x (6 + flexible)), M-orthonormal; a warm start
    /// for the next analysis.
    pub vectors: Mat<f64>,
    /// The mesh and its DOF map, to expand vectors to mesh nodes (VTK, plots).
    pub mesh: Mesh,
    pub pattern: Arc<AssemblyPattern>,
}

impl ModalAnalysis {
    /// The displacement of every mesh node in mode `mode` (index into `eigenvalues`).
    pub fn node_displacements(&self, mode: usize) -> Vec<[f64; 3]> {
        let x: Vec<f64> = self.vectors.col(mode).iter().copied().collect();
        (0..self.mesh.nodes_m.len())
            .map(|n| self.pattern.node_dofs(&x, n))
            .collect()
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
            dofs: self.dofs,
            seconds: self.seconds,
            timings: self.timings,
        }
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
    pub dofs: usize,
    pub seconds: f64,
    pub timings: Timings,
}

/// A reusable modal analyzer: keeps the mesh topology, the assembly pattern and the eigen-solver's
/// symbolic factorization while theta_p changes, so an optimization loop only pays for values.
pub struct ModalAnalyzer<S: EigenStep> {
    spec: Spec,
    factory: EigenStepFactory<S>,
    state: Option<TopologyState<S>>,
}

struct TopologyState<S> {
    topology: MeshTopology,
    pattern: Arc<AssemblyPattern>,
    solver: S,
}

/// Frequencies below this are rigid-body modes; a 7th mode below it means a mechanism.
const RIGID_LIMIT_HZ: f64 = 1.0;

impl<S: EigenStep> ModalAnalyzer<S> {
    pub fn with_solver(spec: &Spec, factory: EigenStepFactory<S>) -> Self {
        ModalAnalyzer {
            spec: spec.clone(),
            factory,
            state: None,
        }
    }

    pub fn spec(&self) -> &Spec {
        &self.spec
    }

    /// Modal analysis of design `theta`; `warm_start` (a previous result of this analyzer) speeds
    /// up the eigen-solve after a small design change.
    pub fn analyze(
        &mut self,
        theta: &ThetaP,
        warm_start: Option<&ModalAnalysis>,
    ) -> Result<ModalAnalysis> {
        let start = Instant::now();
        let mut timings = Timings::default();
        let geometry = StageGeometry::new(&self.spec, theta)?;
        let n_flexible = self.spec.modes.flexible_modes;
        let n_modes = 6 + n_flexible;
        let reuse = self
            .state
            .as_ref()
            .is_some_and(|s| s.topology.matches(&geometry));
        let (mesh, system) = if reuse {
            let state = self.state.as_ref().expect("checked above");
            let t = Instant::now();
            let mesh = state.topology.mesh(&geometry)?;
            timings.mesh_s = t.elapsed().as_secs_f64();
            let t = Instant::now();
            let system = state.pattern.assemble(&mesh);
            timings.assembly_s = t.elapsed().as_secs_f64();
            (mesh, system)
        } else {
            let t = Instant::now();
            let topology = MeshTopology::new(&geometry, &self.spec.mesh);
            let mesh = topology.mesh(&geometry)?;
            timings.mesh_s = t.elapsed().as_secs_f64();
            let pattern = Arc::new(AssemblyPattern::new(&mesh));
            // The eigen-solver's symbolic work needs only the pattern: it runs on a second thread
            // while this one assembles.
            let factory = self.factory;
            let (solver, system, assembly_s) = std::thread::scope(|scope| {
                let setup = scope.spawn(|| factory(&pattern, n_modes));
                let t = Instant::now();
                let system = pattern.assemble(&mesh);
                let assembly_s = t.elapsed().as_secs_f64();
                let solver = setup
                    .join()
                    .map_err(|_| anyhow!("eigen-solver set-up panicked"));
                (solver, system, assembly_s)
            });
            self.state = Some(TopologyState {
                topology,
                pattern,
                solver: solver??,
            });
            timings.assembly_s = assembly_s;
            timings.setup_s = t.elapsed().as_secs_f64() - timings.mesh_s - assembly_s;
            (mesh, system)
        };
        let state = self.state.as_mut().expect("state set above");
        let mass_properties = geometry.mass_properties();
        let rigid = state.pattern.rigid_body_modes(&mesh, mass_properties.com_m);
        let dofs = state.pattern.dofs();
        // Only the previous flexible modes: its rigid modes are the rigid basis of a mesh whose
        // nodes have moved, so after a larger step they survive the solver's filter as junk
        // columns that only widen the block (19 instead of 16 columns per solve).
        let warm = warm_start
            .map(|w| w.vectors.as_ref())
            .filter(|v| v.nrows() == dofs && v.ncols() > 6)
            .map(|v| v.subcols(6, v.ncols() - 6));
        let t = Instant::now();
        let EigenSolution {
            eigenvalues,
            vectors,
            factorization_s,
        } = state
            .solver
            .solve(&system, n_modes, rigid.as_ref(), warm)
            .with_context(|| {
                format!(
                    "modal analysis of theta_p = {:?} mm ({dofs} DOFs)",
                    theta.to_array()
                )
            })?;
        timings.eigen_s = t.elapsed().as_secs_f64();
        timings.factorization_s = factorization_s;
        let hz: Vec<f64> = eigenvalues
            .iter()
            .map(|&l| l.max(0.0).sqrt() / (2.0 * std::f64::consts::PI))
            .collect();
        if hz.len() < n_modes {
            bail!(
                "the eigen-solver returned {} modes, {n_modes} were asked for",
                hz.len()
            );
        }
        if hz[6] < RIGID_LIMIT_HZ || hz[5] >= RIGID_LIMIT_HZ {
            bail!(
                "the FE model does not have exactly 6 rigid-body modes (frequencies {:?} Hz)",
                &hz[..8]
            );
        }
        let surface = surface_modes(
            &mesh,
            &state.pattern,
            &system,
            &rigid,
            &eigenvalues,
            &vectors,
            &mass_properties,
        )?;
        Ok(ModalAnalysis {
            theta: *theta,
            mass_kg: mass_properties.mass_kg,
            fe_mass_kg: mesh.mass_kg(),
            mass_properties,
            rigid_hz: hz[..6].to_vec(),
            flexible_hz: hz[6..n_modes].to_vec(),
            dofs,
            seconds: start.elapsed().as_secs_f64(),
            timings,
            surface,
            eigenvalues,
            vectors,
            mesh,
            pattern: state.pattern.clone(),
        })
    }
}

/// The top-surface view: the z = 0 node lines, the 3 out-of-plane rigid modes about the centre of
/// mass (mass-normalized with the FE mass matrix) and the flexible modes' vertical displacement.
fn surface_modes(
    mesh: &Mesh,
    pattern: &AssemblyPattern,
    system: &SystemMatrices,
    rigid: &Mat<f64>,
    eigenvalues: &[f64],
    vectors: &Mat<f64>,
    mass: &MassProperties,
) -> Result<SurfaceModes> {
    let Some(grid) = &mesh.surface else {
        bail!("the mesh has no top-surface grid");
    };
    let w_of = |x: &[f64]| -> Vec<f64> {
        grid.nodes
            .iter()
            .map(|&n| pattern.node_dofs(x, n)[2])
            .collect()
    };
    let m_norm2 = |c: usize| -> f64 {
        let mc = &system.m * rigid.col(c);
        rigid.col(c).transpose() * &mc
    };
    // Rigid basis columns: 2 = z translation, 3 = rotation about x, 4 = rotation about y.
    let rigid_modes = [("z", 2), ("theta_x", 3), ("theta_y", 4)]
        .iter()
        .map(|&(label, c)| {
            let norm = m_norm2(c).sqrt();
            let x: Vec<f64> = rigid.col(c).iter().map(|v| v / norm).collect();
            SurfaceMode {
                label: label.to_string(),
                omega_rad_s: 0.0,
                w: w_of(&x),
                symmetry: None,
            }
        })
        .collect();
    let flexible = (6..eigenvalues.len())
        .map(|i| {
            let x: Vec<f64> = vectors.col(i).iter().copied().collect();
            SurfaceMode {
                label: format!("flex{}", i - 5),
                omega_rad_s: eigenvalues[i].max(0.0).sqrt(),
                w: w_of(&x),
                symmetry: None,
            }
        })
        .collect();
    Ok(SurfaceModes {
        x_m: grid.x_m.clone(),
        y_m: grid.y_m.clone(),
        rigid: rigid_modes,
        flexible,
        mass_kg: mesh.mass_kg(),
        com_m: mass.com_m,
        ixx_kg_m2: m_norm2(3),
        iyy_kg_m2: m_norm2(4),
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
