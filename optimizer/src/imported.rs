//! The design chain on a modal model imported from an external FE tool (crate `modal-import`):
//! placement on the imported surface within its polygon domains -> control design -> design point
//! -> FMU -> validation by stepping; the study chain without the geometry optimization.
//!
//! Placement reads mode shapes through the resampled tensor grid (`SurfaceModes`); its candidates
//! are the grid nodes that lie on the imported surface and inside the side's domain polygons. A
//! full rectangle without polygons is exactly the stage-FE case and goes through
//! `stage_codesign::placement::place` itself; otherwise [`place_imported`] runs the same searches
//! through `stage_codesign::placement::place_in` with the imported model's admissibility (the
//! paper's symmetric direct search, the general k-of-N search with the clarabel bound, fixed or
//! collocated sides).

use crate::control_step::{run_control, ControlOutcome, ControlRequest};
use crate::export::write_fmu;
use crate::pictures::mode_shapes::plot_flexible_modes;
use crate::pictures::placement::plot_gamma_sweep_on;
use crate::validation::{validate_fmu, FmuReport, SteppingSettings};
use anyhow::{bail, ensure, Context, Result};
use design_point::{Point, Provenance};
use modal_import::ImportedModel;
use serde::Serialize;
use stage_codesign::control::ControlSettings;
use stage_codesign::placement::{place, place_in, Placement, PlacementSettings, Search};
use stage_codesign::ReducedSettings;
use stage_files::write_atomically;
use std::path::{Path, PathBuf};

/// Loads a modal model: a modal-model TOML, or a `.frd` / `.vtu` (with an optional TOML of the
/// same stem next to it). Errors name the file and what is missing.
pub fn load(path: &Path) -> Result<ImportedModel> {
    modal_import::import_file(path)
        .with_context(|| format!("importing modes from {}", path.display()))
}

/// Whether the model needs the domain-aware search (polygons, or grid nodes off the surface).
fn restricted(model: &ImportedModel) -> bool {
    !model.actuator_domain.is_empty()
        || !model.sensor_domain.is_empty()
        || model.on_surface.iter().any(|&b| !b)
}

/// Places actuators and sensors on an imported model with `settings` (usually `model.placement`
/// with the command line's overrides).
pub fn place_imported(model: &ImportedModel, settings: &PlacementSettings) -> Result<Placement> {
    ensure!(
        !settings.actuators_at_magnets,
        "placement.actuators_at_magnets needs a stage spec with [magnets]; for an imported model give placement.fixed_actuators"
    );
    if !restricted(model) {
        return place(&model.surface, settings);
    }
    place_on_admissible(model, settings)
}

/// `stage_codesign::placement`'s searches over the admissible grid nodes only: on the imported
/// surface and inside the side's polygon domains.
pub fn place_on_admissible(
    model: &ImportedModel,
    settings: &PlacementSettings,
) -> Result<Placement> {
    settings.validate()?;
    if settings.search == Search::Symmetric {
        let tol = model.outline.tol_m;
        for (side, domain) in [
            ("actuators", &model.actuator_domain),
            ("sensors", &model.sensor_domain),
        ] {
            if let Some(k) = domain.iter().position(|p| !p.is_centred(tol)) {
                bail!(
                    "the symmetric search mirrors points about the placement frame's axes: {side} domain polygon {k} is not symmetric about x = 0 and y = 0 (set surface.origin or use search = \"general\")"
                );
            }
        }
    }
    if let Some(p) = settings
        .fixed_actuators
        .iter()
        .flatten()
        .find(|p| !model.contains(p.x_m, p.y_m))
    {
        bail!(
            "fixed actuators: point ({} m, {} m) lies off the imported surface",
            p.x_m,
            p.y_m
        );
    }
    // A grid node off the imported surface is never admitted (`ImportedModel::admissible` asks
    // the surface's faces, as the resampling's `on_surface` did).
    let actuator = |x: f64, y: f64| model.admissible(false, x, y);
    let sensor = |x: f64, y: f64| model.admissible(true, x, y);
    place_in(&model.surface, settings, Some(&actuator), Some(&sensor))
}

/// The import in numbers (written as `import.json`).
#[derive(Debug, Clone, Serialize)]
pub struct ImportSummary {
    pub name: String,
    pub modes_file: String,
    pub rigid_source: modal_import::model::RigidSource,
    pub mass_kg: f64,
    /// File coordinates, metres.
    pub com_m: [f64; 3],
    pub ixx_kg_m2: f64,
    pub iyy_kg_m2: f64,
    /// Residual of the fit of the file's rigid modes (when it had six).
    pub rigid_fit_residual: Option<f64>,
    pub rigid_hz: Vec<f64>,
    pub flexible_hz: Vec<f64>,
    pub surface_nodes: usize,
    pub surface_faces: usize,
    /// Resampling grid (placement frame, metres) and the file coordinates of its origin.
    pub grid: [usize; 2],
    pub origin_m: [f64; 2],
    pub grid_nodes_on_surface: usize,
}

impl ImportSummary {
    pub fn new(m: &ImportedModel) -> Self {
        ImportSummary {
            name: m.name.clone(),
            modes_file: m.modes_file.display().to_string(),
            rigid_source: m.rigid_source,
            mass_kg: m.mass.mass_kg,
            com_m: m.mass.com_m,
            ixx_kg_m2: m.mass.ixx_kg_m2,
            iyy_kg_m2: m.mass.iyy_kg_m2,
            rigid_fit_residual: m.rigid_fit.map(|f| f.residual),
            rigid_hz: m.rigid_hz.clone(),
            flexible_hz: m.flexible_hz.clone(),
            surface_nodes: m.surface_nodes,
            surface_faces: m.surface_faces,
            grid: [m.surface.nx(), m.surface.ny()],
            origin_m: m.origin_m,
            grid_nodes_on_surface: m.on_surface.iter().filter(|&&b| b).count(),
        }
    }

    /// A few readable lines.
    pub fn text(&self) -> String {
        let f: Vec<String> = self
            .flexible_hz
            .iter()
            .take(6)
            .map(|f| format!("{f:.2}"))
            .collect();
        format!(
            "imported {} ({}): mass {:.6} kg from {:?}, Ixx {:.4e}, Iyy {:.4e} kg m^2\n  surface: {} nodes, {} faces, grid {} x {} ({} on the surface)\n  flexible modes [Hz]: {} ...\n",
            self.name,
            self.modes_file,
            self.mass_kg,
            self.rigid_source,
            self.ixx_kg_m2,
            self.iyy_kg_m2,
            self.surface_nodes,
            self.surface_faces,
            self.grid[0],
            self.grid[1],
            self.grid_nodes_on_surface,
            f.join(", ")
        )
    }
}

/// What the chain on an imported model produces.
pub struct ImportedRun {
    pub placement: Placement,
    pub control: ControlOutcome,
    /// The FMU and its validation, when asked for.
    pub fmu: Option<(PathBuf, FmuReport)>,
}

/// Options of [`run_chain`].
#[derive(Debug, Clone, Default)]
pub struct ChainOptions {
    /// Write `<name>.fmu` in the out dir and validate it by stepping (`validation.json`).
    pub fmu: bool,
    pub progress: bool,
}

/// Placement -> control -> design point (-> FMU -> validation) on an imported model; writes
/// `import.json`, `placement.json`, `placement.png`, `modes/flex01..04.png`, `design-point.json`,
/// `control.json`, `loop-gains.png` (and `<name>.fmu`, `validation.json`) to `out_dir`.
pub fn run_chain(
    model: &ImportedModel,
    out_dir: &Path,
    options: &ChainOptions,
) -> Result<ImportedRun> {
    std::fs::create_dir_all(out_dir).with_context(|| format!("creating {}", out_dir.display()))?;
    let step = |what: &str| {
        if options.progress {
            eprintln!("[{}] {what}", model.name);
        }
    };
    write_atomically(
        &out_dir.join("import.json"),
        serde_json::to_string_pretty(&ImportSummary::new(model))?.as_bytes(),
    )?;
    step("actuator/sensor placement (eqs. 3-5)");
    let settings = &model.placement;
    let placement = place_imported(model, settings)
        .with_context(|| format!("placement on {}", model.modes_file.display()))?;
    write_atomically(
        &out_dir.join("placement.json"),
        serde_json::to_string_pretty(&placement)?.as_bytes(),
    )?;
    plot_gamma_sweep_on(
        &model.surface,
        settings,
        std::slice::from_ref(&placement),
        Some(&model.on_surface),
        &out_dir.join("placement.png"),
    )?;
    plot_flexible_modes(
        &model.surface,
        &[],
        &out_dir.join("modes"),
        4.min(model.surface.flexible.len()),
    )?;
    step("control design (eqs. 6-7)");
    let control = run_control(&control_request(model, &placement, Some(out_dir)))?;
    let fmu = if options.fmu {
        step("FMU export and validation by stepping");
        let path = out_dir.join(format!("{}.fmu", model.name));
        write_fmu(&control.point, &path)?;
        let report = validate_fmu(
            &path,
            &SteppingSettings {
                mimo_max_sensitivity: model.control.mimo_max_sensitivity,
                ..SteppingSettings::default()
            },
        );
        write_atomically(
            &out_dir.join("validation.json"),
            serde_json::to_string_pretty(&report)?.as_bytes(),
        )?;
        Some((path, report))
    } else {
        None
    };
    Ok(ImportedRun {
        placement,
        control,
        fmu,
    })
}

/// The control step's request for an imported model and its placement.
pub fn control_request<'a>(
    model: &'a ImportedModel,
    placement: &Placement,
    out_dir: Option<&Path>,
) -> ControlRequest<'a> {
    ControlRequest {
        name: model.name.clone(),
        modes: &model.surface,
        actuators: placement.actuators.selection.points.clone(),
        sensors: placement.sensors.selection.points.clone(),
        target_bandwidth_hz: model.control.target_bandwidth_hz,
        reduced: ReducedSettings::for_placement(&model.placement),
        control: ControlSettings::from_spec(&model.control),
        provenance: Provenance {
            spec: model.provenance(),
            theta_mm: Vec::new(),
            mass_kg: model.mass.mass_kg,
            ..Provenance::default()
        },
        out_dir: out_dir.map(Path::to_path_buf),
    }
}

/// One channel's result in `study.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelSummary {
    pub bandwidth_hz: f64,
    pub max_sensitivity: f64,
    pub stable: bool,
}

/// What `optimizer study --modes` writes as `study.json`: the chain without the geometry
/// optimization on an imported model.
#[derive(Debug, Clone, Serialize)]
pub struct ImportedStudy {
    pub import: ImportSummary,
    pub placement_objective: f64,
    pub actuators: Vec<Point>,
    pub sensors: Vec<Point>,
    pub channels: std::collections::BTreeMap<String, ChannelSummary>,
    pub mimo_stable: bool,
    pub mimo_max_sensitivity: f64,
    pub design_point: PathBuf,
    pub fmu: PathBuf,
    pub fmu_validated: bool,
}

/// `optimizer study --modes FILE`: [`run_chain`] with the FMU and its validation, plus
/// `study.json` in `out_dir`.
pub fn run_study(model: &ImportedModel, out_dir: &Path, progress: bool) -> Result<ImportedStudy> {
    let run = run_chain(
        model,
        out_dir,
        &ChainOptions {
            fmu: true,
            progress,
        },
    )?;
    let (fmu, validation) = run.fmu.expect("asked for the FMU");
    let report = &run.control.report;
    let study = ImportedStudy {
        import: ImportSummary::new(model),
        placement_objective: run.placement.objective,
        actuators: run.placement.actuators.selection.points.clone(),
        sensors: run.placement.sensors.selection.points.clone(),
        channels: report
            .channels
            .iter()
            .map(|(name, c)| {
                (
                    name.clone(),
                    ChannelSummary {
                        bandwidth_hz: c.bandwidth_hz,
                        max_sensitivity: c.max_sensitivity,
                        stable: c.stable,
                    },
                )
            })
            .collect(),
        mimo_stable: report.mimo_stable,
        mimo_max_sensitivity: report.mimo_max_sensitivity,
        design_point: PathBuf::from("design-point.json"),
        fmu: fmu.file_name().map(PathBuf::from).unwrap_or_default(),
        fmu_validated: validation.passed(),
    };
    write_atomically(
        &out_dir.join("study.json"),
        serde_json::to_string_pretty(&study)?.as_bytes(),
    )?;
    Ok(study)
}

/// Whether `path` names a modal model the import reads (`.frd`, `.vtu`, `.toml`) rather than a
/// `SurfaceModes` JSON.
pub fn is_modal_model(path: &Path) -> bool {
    path.extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase())
        .is_some_and(|e| matches!(e.as_str(), "frd" | "vtu" | "toml"))
}
