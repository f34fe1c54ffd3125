//! The placement step behind `optimizer place`: load a modal result, place actuators and
//! sensors, return the report (the command, `commands/place.rs`, prints it as text or one JSON
//! object), and optionally write the result and the gamma-sweep picture.

use crate::pictures::placement as figures;
use anyhow::{ensure, Context, Result};
use design_point::Point;
use serde::Serialize;
use stage_codesign::placement::rerank::{rerank, Rerank, RerankSettings, DEFAULT_CANDIDATES};
use stage_codesign::placement::{gamma_sweep, place, Placement, PlacementSettings, Search};
use stage_codesign::{ReducedModel, ReducedSettings};
use stage_fe::{Layout, LayoutInstance};
use stage_fe::{ModalAnalysis, ModalAnalyzer, SurfaceModes};
use stage_spec::ControlSpec;
use stage_spec::{Spec, ThetaP};
use std::path::{Path, PathBuf};

/// Where the modal result comes from.
#[derive(Debug, Clone)]
pub enum ModesSource {
    /// A stage spec (its `[placement]` section gives the settings) at design `theta` (see
    /// [`parse_design`]; the spec's own design when absent), analyzed by the FE model.
    Spec {
        path: PathBuf,
        theta: Option<String>,
    },
    /// A modal result written as JSON (`SurfaceModes`), placed with default settings; or a modal
    /// model of an external FE tool (`.frd`, `.vtu`, modal-model `.toml`: crate `modal-import`),
    /// placed with its settings and domains.
    File(PathBuf),
}

impl Default for ModesSource {
    fn default() -> Self {
        ModesSource::File(PathBuf::new())
    }
}

/// What the command line asks for.
#[derive(Debug, Clone, Default)]
pub struct PlaceRequest {
    pub source: ModesSource,
    pub gamma: Option<f64>,
    pub general: bool,
    /// Gammas of a sweep (picture `gamma_sweep.png` in `out`).
    pub sweep: Vec<f64>,
    pub json: bool,
    pub out: Option<PathBuf>,
    /// Symmetric candidates re-ranked by the bandwidth the control design reaches (spec sources
    /// only: the target is the spec's `[control]`); None: [`DEFAULT_CANDIDATES`], 0: off.
    pub rerank: Option<usize>,
}

/// The JSON the command prints: the contract `actuators`, `sensors`, `objective` (+ `bound`, `gap`
/// with the general search), then the details.
#[derive(Debug, Clone, Serialize)]
pub struct PlaceReport {
    pub actuators: Vec<Point>,
    pub sensors: Vec<Point>,
    /// J_a + J_o.
    pub objective: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub bound: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gap: Option<f64>,
    pub placement: Placement,
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub sweep: Vec<Placement>,
    /// The control re-ranking of the symmetric candidates (spec sources): the gramian choice,
    /// the re-ranked choice and the bandwidths both reach.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rerank: Option<Rerank>,
}

impl PlaceReport {
    fn new(placement: Placement, sweep: Vec<Placement>) -> Self {
        let bound = placement.bound();
        Self {
            actuators: placement.actuators.selection.points.clone(),
            sensors: placement.sensors.selection.points.clone(),
            objective: placement.objective,
            gap: bound.map(|b| (b - placement.objective).max(0.0)),
            bound,
            placement,
            sweep,
            rerank: None,
        }
    }
}

/// What [`run`] found, for the command to print: the report and, for a modal model of an
/// external FE tool, what was imported.
#[derive(Debug, Clone)]
pub struct PlaceOutcome {
    pub report: PlaceReport,
    pub import: Option<crate::imported::ImportSummary>,
}

/// Runs the placement of `req` (and writes its outputs to `req.out`); prints nothing.
pub fn run(req: &PlaceRequest) -> Result<PlaceOutcome> {
    let (modes, mut settings, imported, control) = resolve(&req.source)?;
    let modes = &modes;
    if let Some(g) = req.gamma {
        settings.gamma = g;
    }
    if req.general {
        settings.search = Search::General;
    }
    // The report's points are the gramian choice (the paper's method); the control re-ranking
    // (spec sources, which carry the target) is reported beside it. An imported model's domains
    // (polygons, the surface's extent) are searched by its own placement, without re-ranking.
    let (placement, sweep, reranked) = match (&imported, &control) {
        (Some(m), _) => {
            let at = |gamma: f64| {
                crate::imported::place_imported(
                    m,
                    &PlacementSettings {
                        gamma,
                        ..settings.clone()
                    },
                )
                .with_context(|| format!("placement at gamma = {gamma}"))
            };
            let sweep = req
                .sweep
                .iter()
                .map(|&g| at(g))
                .collect::<Result<Vec<_>>>()?;
            (crate::imported::place_imported(m, &settings)?, sweep, None)
        }
        (None, Some(control)) => {
            let candidates = req.rerank.unwrap_or(DEFAULT_CANDIDATES);
            let found = place_for_control(modes, &settings, control, candidates)?;
            let sweep = gamma_sweep(modes, &settings, &req.sweep)?;
            (found.gramian, sweep, found.rerank)
        }
        (None, None) => (
            place(modes, &settings)?,
            gamma_sweep(modes, &settings, &req.sweep)?,
            None,
        ),
    };
    let mut report = PlaceReport::new(placement, sweep);
    report.rerank = reranked;
    if let Some(dir) = &req.out {
        let mask = imported.as_ref().map(|m| m.on_surface.as_slice());
        write_outputs(dir, modes, &settings, &report, mask)?;
    }
    Ok(PlaceOutcome {
        report,
        import: imported.as_ref().map(crate::imported::ImportSummary::new),
    })
}

/// What a source gives placement: the modal result, the placement settings, the imported model
/// (a modal model of an external FE tool) and the control target (spec sources).
type Resolved = (
    SurfaceModes,
    PlacementSettings,
    Option<modal_import::ImportedModel>,
    Option<ControlSpec>,
);

fn resolve(source: &ModesSource) -> Result<Resolved> {
    match source {
        ModesSource::File(path) if crate::imported::is_modal_model(path) => {
            let model = crate::imported::load(path)?;
            Ok((
                model.surface.clone(),
                model.placement.clone(),
                Some(model),
                None,
            ))
        }
        ModesSource::File(path) => {
            Ok((load_modes(path)?, PlacementSettings::default(), None, None))
        }
        ModesSource::Spec { path, theta } => {
            let analyzed = analyze_spec(path, theta.as_deref())?;
            Ok((
                analyzed.analysis.surface,
                analyzed.placement,
                None,
                Some(analyzed.spec.control),
            ))
        }
    }
}

/// A spec analyzed at one design: what `place` and the later pipeline steps start from.
pub struct AnalyzedSpec {
    pub spec: Spec,
    /// The design variables, mm (the layout's order; theta_p for the grid family).
    pub design_mm: Vec<f64>,
    pub analysis: ModalAnalysis,
    /// The spec's `[placement]` settings with `actuators_at_magnets` resolved to the magnet centres.
    pub placement: PlacementSettings,
}

/// Loads the spec at `path`; a spec without a `name` is named after its file ("my.toml": "my"),
/// so every report, design point, FMU and legend carries the same name.
pub fn load_spec(path: &Path) -> Result<Spec> {
    let mut spec = Spec::load(path)?;
    if spec.name.trim().is_empty() {
        spec.name = path
            .file_stem()
            .map_or_else(|| "stage".into(), |s| s.to_string_lossy().into_owned());
    }
    Ok(spec)
}

/// The design `--theta` asks for, checked against the bounds and constraints: the grid family
/// "t_b,w_e,s,w_i,h_r" (mm); a layout "name=value,..." (mm) over its variables' initial values.
/// None: the spec's own design.
pub fn parse_design(spec: &Spec, layout: &Layout, text: Option<&str>) -> Result<Vec<f64>> {
    let design = match (text, spec.geometry.family.as_str()) {
        (None, _) => layout.initial_mm.clone(),
        (Some(text), "layout") => {
            let mut design = layout.initial_mm.clone();
            for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
                let (name, value) = part.split_once('=').with_context(|| {
                    format!(
                        "--theta for a layout is name=value,... over its variables ({}); \
                         \"{part}\" has no '='",
                        layout.names.join(", ")
                    )
                })?;
                let k = layout
                    .names
                    .iter()
                    .position(|n| n == name.trim())
                    .with_context(|| {
                        format!(
                            "--theta names \"{}\", which is not a variable of the layout ({})",
                            name.trim(),
                            layout.names.join(", ")
                        )
                    })?;
                design[k] = value.trim().parse().with_context(|| {
                    format!("--theta: {name} = \"{}\" is not a number", value.trim())
                })?;
            }
            design
        }
        (Some(text), _) => ThetaP::parse_csv(text)?.to_array().to_vec(),
    };
    layout.check(&design).context("--theta")?;
    Ok(design)
}

/// Loads `path` ([`load_spec`]), analyzes it at `theta` ([`parse_design`]; the spec's own design
/// when absent) and resolves the placement settings against the stage geometry.
pub fn analyze_spec(path: &Path, theta: Option<&str>) -> Result<AnalyzedSpec> {
    let spec = load_spec(path)?;
    let layout = Layout::of_spec(&spec)?;
    let design_mm = parse_design(&spec, &layout, theta)?;
    let placement = resolve_placement(&spec, &design_mm)?;
    let analysis = ModalAnalyzer::new(&spec).analyze_design(&design_mm, None)?;
    Ok(AnalyzedSpec {
        spec,
        design_mm,
        analysis,
        placement,
    })
}

/// The spec's `[placement]` settings at design `design_mm`, with `actuators_at_magnets` resolved
/// to the centres of the stage's actuator blocks (the grid family's magnets).
pub fn resolve_placement(spec: &Spec, design_mm: &[f64]) -> Result<PlacementSettings> {
    let mut placement = spec.placement.clone();
    if placement.actuators_at_magnets {
        let geometry = Layout::of_spec(spec)?.instantiate(design_mm)?;
        ensure!(
            geometry.actuator_blocks().next().is_some(),
            "placement.actuators_at_magnets is set but the stage has no actuator blocks (the grid \
             family's [magnets], or [[geometry.layout.blocks]] with actuator = true)"
        );
        let centres = geometry.actuator_blocks().map(|m| {
            let [x_m, y_m, _] = m.centre_m();
            Point { x_m, y_m }
        });
        placement.fixed_actuators = Some(centres.collect());
    }
    Ok(placement)
}

/// The placement the control step uses: the gramian search (`place`), then, with `candidates` > 0
/// and the symmetric search, its best `candidates` symmetric sets re-ranked by the bandwidth the
/// control design reaches on the reduced model (`stage_codesign::placement::rerank`). Returns the
/// gramian placement, the re-ranking (None when not applicable) and the placement to use.
pub fn place_for_control(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    control: &ControlSpec,
    candidates: usize,
) -> Result<ControlPlacement> {
    let gramian = place(modes, settings)?;
    let options = RerankSettings::new(settings, control.target_bandwidth_hz, control.sample_time_s)
        .with_candidates(candidates);
    let (report, chosen) = match rerank(modes, settings, &gramian, &options)? {
        Some((report, chosen)) => (Some(report), chosen),
        None => (None, gramian.clone()),
    };
    Ok(ControlPlacement {
        gramian,
        rerank: report,
        chosen,
    })
}

/// What [`place_for_control`] found.
#[derive(Debug, Clone)]
pub struct ControlPlacement {
    /// The gramian search's choice (paper eqs. 3-5).
    pub gramian: Placement,
    /// The control re-ranking of the gramian candidates, when applicable.
    pub rerank: Option<Rerank>,
    /// The placement the control step uses (the gramian one unless the re-ranking found a layout
    /// that reaches more bandwidth).
    pub chosen: Placement,
}

/// Loads a modal result written as JSON.
fn load_modes(path: &Path) -> Result<SurfaceModes> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    serde_json::from_str(&text).with_context(|| {
        format!(
            "{} is not a modal result (SurfaceModes JSON)",
            path.display()
        )
    })
}

fn write_outputs(
    dir: &Path,
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    report: &PlaceReport,
    on_surface: Option<&[bool]>,
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    stage_files::write_atomically(
        &dir.join("placement.json"),
        serde_json::to_string_pretty(report)?.as_bytes(),
    )?;
    let panels = if report.sweep.is_empty() {
        std::slice::from_ref(&report.placement)
    } else {
        &report.sweep[..]
    };
    let name = if report.sweep.is_empty() {
        "placement.png"
    } else {
        "gamma_sweep.png"
    };
    figures::plot_gamma_sweep_on(modes, settings, panels, on_surface, &dir.join(name))?;
    plot_plants(
        modes,
        settings,
        panels,
        &dir.join(name.replace(".png", "_bode.png")),
    )
}

/// Decoupled open-loop plant of each placement (paper Fig. "case_1_bode"), drawn by the control
/// stage's Bode plot.
fn plot_plants(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    placements: &[Placement],
    path: &Path,
) -> Result<()> {
    let reduced = ReducedSettings::for_placement(settings);
    let models = placements
        .iter()
        .map(|p| {
            let (a, s) = (&p.actuators.selection.points, &p.sensors.selection.points);
            let model = ReducedModel::from_surface_modes(modes, a, s, &reduced)?;
            Ok((format!("gamma = {}", p.gamma), model))
        })
        .collect::<Result<Vec<_>>>()?;
    let labelled: Vec<(&str, &ReducedModel)> =
        models.iter().map(|(l, m)| (l.as_str(), m)).collect();
    crate::pictures::control::plot_plant_bode(&labelled, path)
}

/// Parses "0,1,5" into gammas.
pub fn parse_gammas(text: &str) -> Result<Vec<f64>> {
    let g: Vec<f64> = text
        .split(',')
        .map(|t| {
            t.trim()
                .parse::<f64>()
                .with_context(|| format!("bad gamma {t:?}"))
        })
        .collect::<Result<_>>()?;
    ensure!(!g.is_empty(), "empty gamma list");
    Ok(g)
}

#[cfg(test)]
mod tests {
    use super::*;
    use stage_codesign::fixtures::plate_modes;

    /// The output contract of `place --json --general` (issue #4 item 6): actuators, sensors as
    /// {x_m, y_m} lists, objective = J_a + J_o, bound >= objective, gap = bound - objective.
    #[test]
    fn general_run_writes_the_json_contract() {
        let dir = std::env::temp_dir().join(format!("place-cmd-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let modes_path = dir.join("modes.json");
        std::fs::write(
            &modes_path,
            serde_json::to_string(&plate_modes(9, 0.3, 0.34, 0.0)).unwrap(),
        )
        .unwrap();
        let req = PlaceRequest {
            source: ModesSource::File(modes_path),
            general: true,
            sweep: vec![0.0, 50.0],
            out: Some(dir.clone()),
            ..Default::default()
        };
        run(&req).unwrap();
        let v: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("placement.json")).unwrap())
                .unwrap();
        for side in ["actuators", "sensors"] {
            let pts = v[side].as_array().unwrap();
            assert_eq!(pts.len(), 4);
            assert!(pts.iter().all(|p| p["x_m"].is_f64() && p["y_m"].is_f64()));
        }
        let (j, b, g) = (
            v["objective"].as_f64().unwrap(),
            v["bound"].as_f64().unwrap(),
            v["gap"].as_f64().unwrap(),
        );
        assert!(b >= j && (g - (b - j)).abs() <= 1e-12 * b.abs());
        assert!(dir.join("gamma_sweep.png").exists());
        assert!(dir.join("gamma_sweep_bode.png").exists());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn gamma_lists_parse_and_reject_garbage() {
        assert_eq!(parse_gammas("0, 1,50").unwrap(), vec![0.0, 1.0, 50.0]);
        assert!(parse_gammas("1,x").is_err());
    }
}
