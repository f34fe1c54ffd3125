//! The modal-model file (TOML) and the import pipeline: file -> mesh and modes -> surface ->
//! resampled [`SurfaceModes`] + rigid modes + domains + placement/control settings.
//!
//! ```toml
//! modes_file = "ribbed_plate.frd"   # relative to this file; .frd (CalculiX) or .vtu (neutral)
//! name = "ribbed-plate"             # design point name (default: the modes file's stem)
//! flexible_modes = 10               # flexible modes to keep (default: all, at least placement.retained_flexible)
//! rigid_limit_hz = 1.0              # modes below this are rigid-body modes
//!
//! [units]                           # of the modes file: length m | mm | cm, mass kg | t | g
//! length = "mm"
//! mass = "t"
//!
//! [surface]                         # lengths in the file's unit and coordinates
//! z_top = 0.0                       # nodes with |z - z_top| <= tolerance (default: the highest z)
//! tolerance = 1e-3                  # default 1e-6 x the model's size
//! # node_set = "NTOP"               # or a named set: a .vtu point field (non-zero = member), or a
//! # node_set_file = "plate.inp"     #   *NSET of this CalculiX/Abaqus deck
//! # origin = [0.0, 0.0]             # placement frame origin (default: the surface's bounding-box centre)
//! # grid_step = 10.0                # uniform resampling grid (default: the surface nodes' lines)
//!
//! [mass]                            # optional, instead of the file's six rigid modes (SI; com in file coordinates and length unit)
//! mass_kg = 1.1357
//! com = [0.0, 0.0, -4.7]
//! ixx_kg_m2 = 6.0e-3
//! iyy_kg_m2 = 1.5e-2
//!
//! [domains]                         # placement domains: polygons in the surface plane (file coordinates)
//! actuators = [[[-200, -125], [200, -125], [200, 125], [-200, 125]]]
//! sensors = [[[-200, -125], [200, -125], [200, 125], [-200, 125]]]
//!
//! [placement]                       # as in a stage spec (stage_spec::PlacementSettings)
//! [control]                         # target_bandwidth_hz, sample_time_s
//! ```

use crate::error::{ImportError, Result};
use crate::mesh::MeshModes;
use crate::polygon::Polygon;
use crate::rigid::{fit_rigid_modes, MassProperties, RigidFit};
use crate::surface::{GridChoice, Surface};
use serde::{Deserialize, Serialize};
use stage_fe::{SurfaceMode, SurfaceModes};
use stage_spec::{ControlSpec, PlacementSettings};
use std::path::{Path, PathBuf};

/// Length unit of a modes file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    #[default]
    M,
    Cm,
    Mm,
}

impl LengthUnit {
    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::M => 1.0,
            LengthUnit::Cm => 1e-2,
            LengthUnit::Mm => 1e-3,
        }
    }
}

/// Mass unit of a modes file (the unit its mass normalization is in).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MassUnit {
    #[default]
    Kg,
    /// Tonne (CalculiX/Abaqus decks in mm, N, t, s).
    T,
    G,
}

impl MassUnit {
    pub fn kilograms(self) -> f64 {
        match self {
            MassUnit::Kg => 1.0,
            MassUnit::T => 1e3,
            MassUnit::G => 1e-3,
        }
    }
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Units {
    pub length: LengthUnit,
    pub mass: MassUnit,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SurfaceSpec {
    pub z_top: Option<f64>,
    pub tolerance: Option<f64>,
    pub node_set: Option<String>,
    pub node_set_file: Option<PathBuf>,
    pub origin: Option<[f64; 2]>,
    pub grid_step: Option<f64>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MassSpec {
    pub mass_kg: f64,
    pub com: [f64; 3],
    pub ixx_kg_m2: f64,
    pub iyy_kg_m2: f64,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DomainsSpec {
    pub actuators: Vec<Vec<[f64; 2]>>,
    pub sensors: Vec<Vec<[f64; 2]>>,
}

fn default_rigid_limit() -> f64 {
    1.0
}

/// The modal-model TOML.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModalModelSpec {
    pub modes_file: PathBuf,
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub flexible_modes: Option<usize>,
    #[serde(default = "default_rigid_limit")]
    pub rigid_limit_hz: f64,
    #[serde(default)]
    pub units: Units,
    #[serde(default)]
    pub surface: SurfaceSpec,
    #[serde(default)]
    pub mass: Option<MassSpec>,
    #[serde(default)]
    pub domains: DomainsSpec,
    #[serde(default)]
    pub placement: PlacementSettings,
    #[serde(default)]
    pub control: ControlSpec,
}

impl ModalModelSpec {
    /// Defaults for a bare modes file: SI units, the top surface, the file's rigid modes.
    pub fn for_file(path: &Path) -> Self {
        ModalModelSpec {
            modes_file: path.to_path_buf(),
            name: None,
            flexible_modes: None,
            rigid_limit_hz: default_rigid_limit(),
            units: Units::default(),
            surface: SurfaceSpec::default(),
            mass: None,
            domains: DomainsSpec::default(),
            placement: PlacementSettings::default(),
            control: ControlSpec::default(),
        }
    }

    /// Reads a modal-model TOML; `modes_file` and `surface.node_set_file` become relative to it.
    pub fn load(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| ImportError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut spec: ModalModelSpec = toml::from_str(&text).map_err(|e| ImportError::Spec {
            path: path.to_path_buf(),
            what: e.to_string(),
        })?;
        let dir = path.parent().unwrap_or(Path::new(""));
        spec.modes_file = dir.join(&spec.modes_file);
        if let Some(f) = &spec.surface.node_set_file {
            spec.surface.node_set_file = Some(dir.join(f));
        }
        Ok(spec)
    }
}

/// Where the three rigid modes came from.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RigidSource {
    /// Fitted from the file's six rigid-body modes.
    FileRigidModes,
    /// The modal-model TOML's `[mass]` table.
    MassTable,
}

/// An imported modal model, ready for placement, the reduced model and control design.
#[derive(Debug, Clone)]
pub struct ImportedModel {
    pub name: String,
    pub modes_file: PathBuf,
    /// The top-surface view on the resampling grid (placement frame: metres, origin `origin_m`).
    pub surface: SurfaceModes,
    /// Per grid node (the order of `SurfaceMode::w`): whether it lies on the imported surface.
    pub on_surface: Vec<bool>,
    /// The imported surface (faces) for point queries.
    pub outline: Surface,
    /// Placement frame origin in file coordinates, metres; the surface plane's height (metres).
    pub origin_m: [f64; 2],
    pub surface_z_m: f64,
    /// Domains in the placement frame (metres); empty: the whole surface.
    pub actuator_domain: Vec<Polygon>,
    pub sensor_domain: Vec<Polygon>,
    pub placement: PlacementSettings,
    pub control: ControlSpec,
    /// Mass properties (centre of mass in file coordinates, metres) and their source.
    pub mass: MassProperties,
    pub rigid_source: RigidSource,
    /// The fit of the file's rigid modes, when it had six.
    pub rigid_fit: Option<RigidFit>,
    /// Frequencies of the file's rigid modes (Hz).
    pub rigid_hz: Vec<f64>,
    pub flexible_hz: Vec<f64>,
    /// Surface nodes and faces found.
    pub surface_nodes: usize,
    pub surface_faces: usize,
}

impl ImportedModel {
    /// Whether (x, y) (placement frame, metres) lies on the imported surface.
    pub fn contains(&self, x_m: f64, y_m: f64) -> bool {
        self.outline.contains([x_m, y_m])
    }

    /// Whether (x, y) is an admissible actuator (`sensor` false) or sensor point: on the surface and
    /// inside one of the side's domain polygons (if any).
    pub fn admissible(&self, sensor: bool, x_m: f64, y_m: f64) -> bool {
        let domain = if sensor {
            &self.sensor_domain
        } else {
            &self.actuator_domain
        };
        let tol = self.outline.tol_m;
        self.contains(x_m, y_m)
            && (domain.is_empty() || domain.iter().any(|p| p.contains(x_m, y_m, tol)))
    }

    /// The design point's provenance spec string.
    pub fn provenance(&self) -> String {
        format!("imported:{}", self.modes_file.display())
    }
}

/// Imports from a path: a modal-model TOML, or a modes file (`.frd`, `.vtu`) with an optional
/// TOML of the same stem next to it.
pub fn import_file(path: &Path) -> Result<ImportedModel> {
    let ext = extension(path);
    let spec = if ext == "toml" {
        ModalModelSpec::load(path)?
    } else {
        let sibling = path.with_extension("toml");
        if sibling.is_file() {
            ModalModelSpec {
                modes_file: path.to_path_buf(),
                ..ModalModelSpec::load(&sibling)?
            }
        } else {
            ModalModelSpec::for_file(path)
        }
    };
    import(&spec)
}

fn extension(path: &Path) -> String {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .unwrap_or_default()
}

/// Reads the modes file of `spec` by its extension.
pub fn read_modes_file(path: &Path) -> Result<MeshModes> {
    match extension(path).as_str() {
        "frd" => crate::frd::read(path),
        "vtu" => crate::vtu::read(path),
        other => Err(ImportError::Format {
            path: path.to_path_buf(),
            what: format!(
                "unknown modes file type {other:?}: .frd (CalculiX) or .vtu (the neutral format)"
            ),
        }),
    }
}

/// The import pipeline for a modal-model spec.
pub fn import(spec: &ModalModelSpec) -> Result<ImportedModel> {
    let mesh = read_modes_file(&spec.modes_file)?;
    import_mesh(spec, &mesh)
}

/// The import pipeline on an already read mesh.
pub fn import_mesh(spec: &ModalModelSpec, mesh: &MeshModes) -> Result<ImportedModel> {
    let path = &mesh.path;
    let spec_err = |what: String| ImportError::Spec {
        path: path.clone(),
        what,
    };
    let missing = |what: String| ImportError::Missing {
        path: path.clone(),
        what,
    };
    spec.placement
        .validate()
        .map_err(|e| spec_err(format!("{e:#}")))?;
    if !(spec.rigid_limit_hz.is_finite() && spec.rigid_limit_hz > 0.0) {
        return Err(spec_err(format!(
            "rigid_limit_hz = {} must be positive",
            spec.rigid_limit_hz
        )));
    }
    let scale = spec.units.length.metres();
    let kg = spec.units.mass.kilograms();
    // Split rigid / flexible, normalize to unit modal mass in SI.
    let normalized = |m: &crate::mesh::RawMode| -> Vec<Option<[f64; 3]>> {
        let f = 1.0 / (m.modal_mass.unwrap_or(1.0) * kg).sqrt();
        m.displacement
            .iter()
            .map(|d| d.map(|u| [u[0] * f, u[1] * f, u[2] * f]))
            .collect()
    };
    let (rigid, flexible): (Vec<_>, Vec<_>) = mesh
        .modes
        .iter()
        .partition(|m| m.frequency_hz.abs() < spec.rigid_limit_hz);
    let mut flexible = flexible;
    if flexible.iter().any(|m| m.frequency_hz < 0.0) {
        return Err(missing(format!(
            "a mode at {} Hz: negative frequencies beyond the rigid limit",
            flexible
                .iter()
                .find(|m| m.frequency_hz < 0.0)
                .map_or(0.0, |m| m.frequency_hz)
        )));
    }
    flexible.sort_by(|a, b| a.frequency_hz.total_cmp(&b.frequency_hz));
    let wanted = spec.flexible_modes.unwrap_or(flexible.len());
    let needed = wanted.max(spec.placement.retained_flexible);
    if flexible.len() < needed {
        let why = if spec
            .flexible_modes
            .is_some_and(|n| n >= spec.placement.retained_flexible)
        {
            "flexible_modes"
        } else {
            "placement.retained_flexible"
        };
        return Err(missing(format!(
            "fewer modes than asked: {} flexible modes (above {} Hz) in the file, {needed} asked ({why}); compute more modes",
            flexible.len(),
            spec.rigid_limit_hz
        )));
    }
    flexible.truncate(wanted);
    let flex_vectors: Vec<Vec<Option<[f64; 3]>>> = flexible.iter().map(|m| normalized(m)).collect();
    // Surface nodes: with values in every flexible mode.
    let has_values = |n: usize| flex_vectors.iter().all(|v| v[n].is_some());
    let extent = model_size(mesh);
    let tol_file = spec.surface.tolerance.unwrap_or(1e-6 * extent);
    if !(tol_file.is_finite() && tol_file > 0.0) {
        return Err(spec_err(format!(
            "surface.tolerance = {tol_file} must be positive"
        )));
    }
    let nodes = select_surface(spec, mesh, &has_values, tol_file)?;
    let surface = Surface::new(mesh, nodes, scale, spec.surface.origin, tol_file * scale)?;
    let grid = match spec.surface.grid_step {
        Some(h) if h.is_finite() && h > 0.0 => GridChoice::Step(h * scale),
        Some(h) => {
            return Err(spec_err(format!(
                "surface.grid_step = {h} must be positive"
            )))
        }
        None => GridChoice::NodeLines,
    };
    let fields: Vec<Vec<f64>> = flex_vectors
        .iter()
        .map(|v| {
            surface
                .nodes
                .iter()
                .map(|&n| v[n].expect("selected")[2])
                .collect()
        })
        .collect();
    let resampled = surface.resample(mesh, grid, &fields)?;
    // Rigid modes.
    let coords_m: Vec<[f64; 3]> = mesh.coords.iter().map(|c| c.map(|v| v * scale)).collect();
    let rigid_vectors: Vec<_> = rigid.iter().map(|m| normalized(m)).collect();
    let (mass, rigid_source, rigid_fit) = match &spec.mass {
        Some(m) => {
            let props = MassProperties {
                mass_kg: m.mass_kg,
                com_m: m.com.map(|v| v * scale),
                ixx_kg_m2: m.ixx_kg_m2,
                iyy_kg_m2: m.iyy_kg_m2,
            };
            props.validate(path)?;
            let fit = (rigid_vectors.len() == 6)
                .then(|| fit_rigid_modes(path, &coords_m, &rigid_vectors).ok())
                .flatten();
            (props, RigidSource::MassTable, fit)
        }
        None => {
            if rigid_vectors.is_empty() {
                return Err(missing(format!(
                    "no rigid-body modes (below {} Hz) in the file and no [mass] table: give mass_kg, com, ixx_kg_m2, iyy_kg_m2 in the modal-model TOML",
                    spec.rigid_limit_hz
                )));
            }
            let fit = fit_rigid_modes(path, &coords_m, &rigid_vectors)?;
            fit.properties.validate(path)?;
            (fit.properties, RigidSource::FileRigidModes, Some(fit))
        }
    };
    let origin_m = [surface.origin[0] * scale, surface.origin[1] * scale];
    let surface_z_m = surface.z * scale;
    let com_frame = [
        mass.com_m[0] - origin_m[0],
        mass.com_m[1] - origin_m[1],
        mass.com_m[2] - surface_z_m,
    ];
    let frame_mass = MassProperties {
        com_m: com_frame,
        ..mass
    };
    let (x_m, y_m) = (resampled.x_m.clone(), resampled.y_m.clone());
    let grid_points: Vec<(f64, f64)> = y_m
        .iter()
        .flat_map(|&y| x_m.iter().map(move |&x| (x, y)))
        .collect();
    let rigid_modes = ["z", "theta_x", "theta_y"]
        .iter()
        .enumerate()
        .map(|(k, label)| SurfaceMode {
            label: label.to_string(),
            omega_rad_s: 0.0,
            w: grid_points
                .iter()
                .map(|&(x, y)| frame_mass.rigid_w(x, y)[k])
                .collect(),
            symmetry: None,
        })
        .collect();
    let flexible_modes = flexible
        .iter()
        .zip(resampled.values)
        .enumerate()
        .map(|(i, (m, w))| SurfaceMode {
            label: format!("flex{}", i + 1),
            omega_rad_s: 2.0 * std::f64::consts::PI * m.frequency_hz,
            w,
            symmetry: None,
        })
        .collect();
    let surface_modes = SurfaceModes {
        x_m,
        y_m,
        rigid: rigid_modes,
        flexible: flexible_modes,
        mass_kg: mass.mass_kg,
        com_m: com_frame,
        ixx_kg_m2: mass.ixx_kg_m2,
        iyy_kg_m2: mass.iyy_kg_m2,
    };
    let polygons = |list: &[Vec<[f64; 2]>], side: &str| -> Result<Vec<Polygon>> {
        list.iter()
            .enumerate()
            .map(|(k, v)| {
                if v.len() < 3 {
                    return Err(spec_err(format!(
                        "domains.{side}[{k}] has {} vertices, a polygon needs 3",
                        v.len()
                    )));
                }
                if v.iter().flatten().any(|c| !c.is_finite()) {
                    return Err(spec_err(format!(
                        "domains.{side}[{k}] has a non-finite vertex"
                    )));
                }
                Ok(Polygon {
                    vertices: v.clone(),
                }
                .transformed(surface.origin, scale))
            })
            .collect()
    };
    let actuator_domain = polygons(&spec.domains.actuators, "actuators")?;
    let sensor_domain = polygons(&spec.domains.sensors, "sensors")?;
    let name = spec.name.clone().unwrap_or_else(|| {
        spec.modes_file
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .unwrap_or_else(|| "imported".into())
    });
    Ok(ImportedModel {
        name,
        modes_file: spec.modes_file.clone(),
        surface_nodes: surface.nodes.len(),
        surface_faces: surface.faces.len(),
        surface: surface_modes,
        on_surface: resampled.on_surface,
        outline: surface,
        origin_m,
        surface_z_m,
        actuator_domain,
        sensor_domain,
        placement: spec.placement.clone(),
        control: spec.control.clone(),
        mass,
        rigid_source,
        rigid_fit,
        rigid_hz: rigid.iter().map(|m| m.frequency_hz).collect(),
        flexible_hz: flexible.iter().map(|m| m.frequency_hz).collect(),
    })
}

fn model_size(mesh: &MeshModes) -> f64 {
    let mut size: f64 = 0.0;
    for k in 0..3 {
        let (lo, hi) = mesh
            .coords
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), c| {
                (a.min(c[k]), b.max(c[k]))
            });
        if hi > lo {
            size = size.max(hi - lo);
        }
    }
    if size > 0.0 {
        size
    } else {
        1.0
    }
}

/// The surface node indices: a named node set, or the nodes at z = z_top.
fn select_surface(
    spec: &ModalModelSpec,
    mesh: &MeshModes,
    has_values: &dyn Fn(usize) -> bool,
    tol: f64,
) -> Result<Vec<usize>> {
    let path = &mesh.path;
    let missing = |what: String| ImportError::Missing {
        path: path.clone(),
        what,
    };
    if let Some(set) = &spec.surface.node_set {
        let members: Vec<usize> = match &spec.surface.node_set_file {
            Some(deck) => crate::nset::read_node_set(deck, set)?
                .into_iter()
                .map(|id| {
                    mesh.index_of(id).ok_or_else(|| {
                        missing(format!(
                            "node {id} of set {set} ({}) is not in the file",
                            deck.display()
                        ))
                    })
                })
                .collect::<Result<_>>()?,
            None => {
                let Some((_, field)) = mesh.point_scalars.iter().find(|(n, _)| n == set) else {
                    let names: Vec<&str> =
                        mesh.point_scalars.iter().map(|(n, _)| n.as_str()).collect();
                    return Err(missing(format!(
                        "no node set {set:?}: no point field of that name (fields: {names:?}); for a CalculiX file give surface.node_set_file (the .inp with the *NSET)"
                    )));
                };
                (0..field.len()).filter(|&i| field[i] != 0.0).collect()
            }
        };
        if let Some(&n) = members.iter().find(|&&n| !has_values(n)) {
            return Err(missing(format!(
                "node {} of surface set {set} has no displacement in every mode",
                mesh.node_ids[n]
            )));
        }
        return Ok(members);
    }
    let candidates: Vec<usize> = (0..mesh.coords.len()).filter(|&n| has_values(n)).collect();
    if candidates.is_empty() {
        return Err(missing("no node has a displacement in every mode".into()));
    }
    let z_top = spec.surface.z_top.unwrap_or_else(|| {
        candidates
            .iter()
            .map(|&n| mesh.coords[n][2])
            .fold(f64::NEG_INFINITY, f64::max)
    });
    let nodes: Vec<usize> = candidates
        .into_iter()
        .filter(|&n| (mesh.coords[n][2] - z_top).abs() <= tol)
        .collect();
    if nodes.is_empty() {
        return Err(missing(format!(
            "no node with mode shapes at z = {z_top} (tolerance {tol})"
        )));
    }
    Ok(nodes)
}
