//! The ready-made system of `optimizer cosim --example`: the stage FMU of a design point with
//! external actuation, and one voice-coil drive FMU per actuator.
//!
//! Wiring, for actuator j = 1..n: `stage.force_cmd[j] -> drive<j>.force_cmd`,
//! `stage.velocity[j] -> drive<j>.velocity` (back-EMF), `drive<j>.force -> stage.force_ext[j]`.
//! Parameters (system-level bindings): `stage.internal_actuation = false`, the setpoint steps
//! (`stage.setpoint.<channel>`, start values of the unconnected setpoint inputs, so they act from
//! t = 0) and every drive parameter.

use crate::export::{binary_or_override, fmu_binary, fmu_entries};
use anyhow::{anyhow, bail, Context, Result};
use design_point::DesignPoint;
use fmi_host::ssp::{
    Component, Connection, Connector, Kind, Parameter, ParameterValue, SignalType, SystemStructure,
    SSD_ENTRY,
};
use fmi_host::{binary_entry, write_zip_atomically, MODEL_DESCRIPTION};
use fmu_drive::DriveParameters;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// Environment variable naming a drive FMU binary (.so) that overrides the embedded one.
pub const DRIVE_BINARY_OVERRIDE: &str = "DRIVE_FMU_BINARY";

/// Where the FMUs ride in the SSP.
pub const STAGE_SOURCE: &str = "resources/stage.fmu";
pub const DRIVE_SOURCE: &str = "resources/drive.fmu";

/// What the example system contains besides the design point.
#[derive(Debug, Clone, PartialEq)]
pub struct ExampleOptions {
    pub drive: DriveParameters,
    /// Unity drives without lag (force = force_cmd).
    pub ideal_drives: bool,
    /// (channel name, setpoint in the channel's unit) steps at t = 0.
    pub setpoints: Vec<(String, f64)>,
    /// `DefaultExperiment/@stopTime` (s).
    pub stop_time_s: f64,
}

impl Default for ExampleOptions {
    /// Default drives, a 1 um z step, 20 ms.
    fn default() -> Self {
        ExampleOptions {
            drive: DriveParameters::default(),
            ideal_drives: false,
            setpoints: vec![("z".into(), 1e-6)],
            stop_time_s: 0.02,
        }
    }
}

/// The drive FMU binary: `DRIVE_FMU_BINARY` if set, else the one embedded at build time.
pub fn drive_binary() -> Result<Cow<'static, [u8]>> {
    binary_or_override(
        DRIVE_BINARY_OVERRIDE,
        EMBEDDED_DRIVE_BINARY,
        "this optimizer carries no drive FMU binary (built with STAGE_FMU_EMBED=0 or the nested \
         build failed). Build it with `cargo build -p fmu-drive-cdylib --release` and set \
         DRIVE_FMU_BINARY=target/release/libfmu_drive_binary.so",
    )
}

#[cfg(embedded_fmu_binary)]
const EMBEDDED_DRIVE_BINARY: Option<&[u8]> = Some(include_bytes!(env!("DRIVE_FMU_EMBEDDED_PATH")));
#[cfg(not(embedded_fmu_binary))]
const EMBEDDED_DRIVE_BINARY: Option<&[u8]> = None;

/// The entries of the drive FMU: model description and binary.
pub fn drive_fmu_entries(binary: &[u8]) -> Result<Vec<(String, Vec<u8>)>> {
    let description = fmu_drive::variables::model_description();
    description
        .validate()
        .context("the drive's model description is invalid")?;
    let xml = model_description::write(&description)?;
    Ok(vec![
        (MODEL_DESCRIPTION.to_string(), xml.into_bytes()),
        (
            binary_entry(fmu_drive::variables::MODEL_IDENTIFIER),
            binary.to_vec(),
        ),
    ])
}

/// Zips entries in memory (the FMUs inside the SSP).
fn zip_bytes(entries: &[(String, Vec<u8>)]) -> Result<Vec<u8>> {
    use std::io::Write;
    let mut zip = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = zip::write::SimpleFileOptions::default()
        .compression_method(zip::CompressionMethod::Deflated)
        .unix_permissions(0o644);
    for (name, bytes) in entries {
        zip.start_file(name.as_str(), options)?;
        zip.write_all(bytes)?;
    }
    Ok(zip.finish()?.into_inner())
}

fn real_connector(name: String, kind: Kind) -> Connector {
    Connector {
        name,
        kind,
        signal_type: Some(SignalType::Real),
    }
}

fn connection(start: (&str, &str), end: (&str, &str)) -> Connection {
    Connection {
        start_element: start.0.into(),
        start_connector: start.1.into(),
        end_element: end.0.into(),
        end_connector: end.1.into(),
    }
}

/// The drive parameters as bindings of component `drive`.
fn drive_parameters(drive: &str, options: &ExampleOptions) -> Vec<Parameter> {
    let mut parameters: Vec<Parameter> = options
        .drive
        .named()
        .into_iter()
        .map(|(name, value)| Parameter {
            component: drive.into(),
            variable: name.into(),
            value: ParameterValue::Real(value),
        })
        .collect();
    parameters.push(Parameter {
        component: drive.into(),
        variable: "ideal".into(),
        value: ParameterValue::Boolean(options.ideal_drives),
    });
    parameters
}

/// The system structure of the stage of `point` with one drive per actuator.
pub fn example_system(point: &DesignPoint, options: &ExampleOptions) -> Result<SystemStructure> {
    options
        .drive
        .validate()
        .map_err(|e| anyhow!("drive parameters: {e}"))?;
    let stage_vars = fmu_stage::variables::variables(point);
    for (channel, _) in &options.setpoints {
        let name = format!("setpoint.{channel}");
        if stage_vars.real_vr(&name).is_none() {
            bail!("the design point has no setpoint input {name:?} (rigid channels only)");
        }
    }
    let n = point.n_actuators();
    let drive_names: Vec<String> = (1..=n).map(|j| format!("drive{j}")).collect();
    let mut stage_connectors = Vec::new();
    let mut components = Vec::new();
    let mut connections = Vec::new();
    let mut parameters = vec![Parameter {
        component: "stage".into(),
        variable: "internal_actuation".into(),
        value: ParameterValue::Boolean(false),
    }];
    for (channel, value) in &options.setpoints {
        parameters.push(Parameter {
            component: "stage".into(),
            variable: format!("setpoint.{channel}"),
            value: ParameterValue::Real(*value),
        });
    }
    for (j, drive) in drive_names.iter().enumerate() {
        let (cmd, vel, ext) = (
            format!("force_cmd[{}]", j + 1),
            format!("velocity[{}]", j + 1),
            format!("force_ext[{}]", j + 1),
        );
        stage_connectors.push(real_connector(ext.clone(), Kind::Input));
        stage_connectors.push(real_connector(cmd.clone(), Kind::Output));
        stage_connectors.push(real_connector(vel.clone(), Kind::Output));
        components.push(Component {
            name: drive.clone(),
            source: DRIVE_SOURCE.into(),
            connectors: vec![
                real_connector("force_cmd".into(), Kind::Input),
                real_connector("velocity".into(), Kind::Input),
                real_connector("force".into(), Kind::Output),
            ],
        });
        connections.push(connection(("stage", &cmd), (drive, "force_cmd")));
        connections.push(connection(("stage", &vel), (drive, "velocity")));
        connections.push(connection((drive, "force"), ("stage", &ext)));
        parameters.extend(drive_parameters(drive, options));
    }
    components.insert(
        0,
        Component {
            name: "stage".into(),
            source: STAGE_SOURCE.into(),
            connectors: stage_connectors,
        },
    );
    Ok(SystemStructure {
        name: "stage-with-drives".into(),
        description: Some(format!(
            "Stage design point {:?} with external actuation through {n} voice-coil drives",
            point.name
        )),
        components,
        connections,
        parameters,
        start_time_s: Some(0.0),
        stop_time_s: Some(options.stop_time_s),
    })
}

/// Every entry of the example `.ssp`: the SSD and both FMUs.
pub fn example_entries(
    point: &DesignPoint,
    options: &ExampleOptions,
) -> Result<Vec<(String, Vec<u8>)>> {
    let system = example_system(point, options)?;
    let tool = format!("optimizer {}", env!("CARGO_PKG_VERSION"));
    let stage = zip_bytes(&fmu_entries(point, &fmu_binary()?)?)?;
    let drive = zip_bytes(&drive_fmu_entries(&drive_binary()?)?)?;
    Ok(vec![
        (
            SSD_ENTRY.to_string(),
            fmi_host::ssp::write_ssd(&system, &tool).into_bytes(),
        ),
        (STAGE_SOURCE.to_string(), stage),
        (DRIVE_SOURCE.to_string(), drive),
    ])
}

/// Writes `dir/system.ssp` for `point` (atomically) and returns its path.
pub fn write_example(dir: &Path, point: &DesignPoint, options: &ExampleOptions) -> Result<PathBuf> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let path = dir.join("system.ssp");
    write_zip_atomically(&path, &example_entries(point, options)?)?;
    Ok(path)
}

/// The design point and options of an example system, read back from its `.ssp` at `path`
/// (whose SSD is `structure`), so a run can be checked against the monolithic reference; `None`
/// for any other system: the example is recognized only when rebuilding it from what was read
/// gives this very structure (components, wiring and every parameter).
pub fn read_back(
    path: &Path,
    structure: &SystemStructure,
) -> Result<Option<(DesignPoint, ExampleOptions)>> {
    let is_stage = |c: &Component| c.name == "stage" && c.source == STAGE_SOURCE;
    if !structure.components.iter().any(is_stage) {
        return Ok(None);
    }
    let mut archive = fmi_host::Archive::open(path)?;
    let Ok(point) = design_point_in(&archive.read(STAGE_SOURCE)?) else {
        return Ok(None);
    };
    let mut options = ExampleOptions {
        setpoints: Vec::new(),
        stop_time_s: structure
            .stop_time_s
            .unwrap_or(ExampleOptions::default().stop_time_s),
        ..ExampleOptions::default()
    };
    let names = options.drive.named().map(|(name, _)| name);
    for p in &structure.parameters {
        match (p.component.as_str(), &p.value) {
            ("stage", ParameterValue::Real(v)) => {
                if let Some(channel) = p.variable.strip_prefix("setpoint.") {
                    options.setpoints.push((channel.to_string(), *v));
                }
            }
            ("drive1", ParameterValue::Real(v)) => {
                let slot = names.iter().position(|n| *n == p.variable);
                if let Some(value) = slot.and_then(|i| options.drive.slot_mut(i)) {
                    *value = *v;
                }
            }
            ("drive1", ParameterValue::Boolean(b)) if p.variable == "ideal" => {
                options.ideal_drives = *b;
            }
            _ => {}
        }
    }
    let same = example_system(&point, &options).is_ok_and(|rebuilt| {
        rebuilt.components == structure.components
            && rebuilt.connections == structure.connections
            && rebuilt.parameters == structure.parameters
    });
    Ok(same.then_some((point, options)))
}

/// The design point inside the bytes of a stage FMU.
fn design_point_in(fmu: &[u8]) -> Result<DesignPoint> {
    use std::io::Read;
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(fmu))?;
    let mut text = String::new();
    zip.by_name(fmi_host::DESIGN_ENTRY)?
        .read_to_string(&mut text)?;
    Ok(DesignPoint::from_json(&text)?)
}
