//! Packaging a design point as an FMI 2.0 Co-Simulation FMU: `modelDescription.xml` generated
//! from the design point, the generic `fmu-stage` binary as `binaries/linux64/<id>.so`, the design
//! point as `resources/design.json` and `documentation/index.html` listing the variables.
//!
//! The binary comes from `STAGE_FMU_BINARY` (a path to a built `libfmu_stage_binary.so`) when set, else
//! from the copy embedded into the optimizer at build time (see `build.rs`).

use anyhow::{anyhow, bail, Context, Result};
use design_point::DesignPoint;
use fmi_host::{binary_entry, write_zip_atomically, DESIGN_ENTRY, MODEL_DESCRIPTION};
use model_description::{ModelDescription, VariableKind};
use std::borrow::Cow;
use std::path::Path;

/// Environment variable naming an FMU binary (.so) that overrides the embedded one.
pub const BINARY_OVERRIDE: &str = "STAGE_FMU_BINARY";

/// The FMU binary: `STAGE_FMU_BINARY` if set, else the embedded build of `fmu-stage`.
pub fn fmu_binary() -> Result<Cow<'static, [u8]>> {
    binary_or_override(
        BINARY_OVERRIDE,
        EMBEDDED_STAGE_BINARY,
        "this optimizer carries no FMU binary (it was built with STAGE_FMU_EMBED=0 or the nested \
         build of fmu-stage failed; see the build warnings). Build one with \
         `cargo build -p fmu-stage-cdylib --release` and set STAGE_FMU_BINARY=target/release/libfmu_stage_binary.so",
    )
}

#[cfg(embedded_fmu_binary)]
const EMBEDDED_STAGE_BINARY: Option<&[u8]> = Some(include_bytes!(env!("STAGE_FMU_EMBEDDED_PATH")));
#[cfg(not(embedded_fmu_binary))]
const EMBEDDED_STAGE_BINARY: Option<&[u8]> = None;

/// An FMU binary: the file named by the environment variable `override_var` when set, else the
/// copy embedded at build time, else the error `missing`.
pub fn binary_or_override(
    override_var: &str,
    embedded: Option<&'static [u8]>,
    missing: &str,
) -> Result<Cow<'static, [u8]>> {
    if let Some(path) = std::env::var_os(override_var) {
        let bytes = std::fs::read(&path)
            .with_context(|| format!("reading {override_var}={}", Path::new(&path).display()))?;
        return Ok(Cow::Owned(bytes));
    }
    embedded
        .map(Cow::Borrowed)
        .ok_or_else(|| anyhow!("{missing}"))
}

/// Every entry of the FMU of `point`, in archive order.
pub fn fmu_entries(point: &DesignPoint, binary: &[u8]) -> Result<Vec<(String, Vec<u8>)>> {
    // Refuse what validate-fmu would refuse: the design point's own checks, and the three rigid
    // channels its stepping check steps (setpoint.z / theta_x / theta_y).
    point
        .validate()
        .map_err(|e| anyhow!("the design point cannot be exported: {e}"))?;
    let missing: Vec<&str> = design_point::RIGID_CHANNEL_NAMES
        .iter()
        .copied()
        .filter(|name| !point.channels.iter().any(|c| c.name == *name))
        .collect();
    if !missing.is_empty() {
        bail!(
            "the design point cannot be exported: no channel {} (an FMU has the rigid channels z, theta_x and theta_y)",
            missing.join(", ")
        );
    }
    let description = fmu_stage::variables::model_description(point);
    description
        .validate()
        .map_err(|e| anyhow!("the generated model description is invalid: {e}"))?;
    let model_identifier = description
        .co_simulation
        .as_ref()
        .map(|cs| cs.model_identifier.clone())
        .ok_or_else(|| anyhow!("the generated model description has no CoSimulation element"))?;
    let xml = model_description::write(&description)?;
    Ok(vec![
        (MODEL_DESCRIPTION.to_string(), xml.into_bytes()),
        (binary_entry(&model_identifier), binary.to_vec()),
        (
            DESIGN_ENTRY.to_string(),
            (point.to_json() + "\n").into_bytes(),
        ),
        (
            "documentation/index.html".to_string(),
            documentation(point, &description).into_bytes(),
        ),
    ])
}

/// Reads the design point at `design_path` and writes its FMU to `out_path` (atomically);
/// returns the line that reports it ([`written_message`]).
pub fn export_fmu(design_path: &Path, out_path: &Path) -> Result<String> {
    let point = read_design_point(design_path)?;
    write_fmu(&point, out_path)?;
    Ok(written_message(&point, out_path))
}

/// `wrote X.fmu (stage "name": N modes, M channels, A actuators, S sensors)`.
pub fn written_message(point: &DesignPoint, out_path: &Path) -> String {
    format!(
        "wrote {} (stage {:?}: {} modes, {} channels, {} actuators, {} sensors)",
        out_path.display(),
        point.name,
        point.n_modes(),
        point.n_channels(),
        point.n_actuators(),
        point.n_sensors()
    )
}

/// Reads a design point file. A file of another kind the tool writes (an FMU, a control or
/// placement report, a study or sweep file) is named as such, with the file to pass instead.
pub fn read_design_point(path: &Path) -> Result<DesignPoint> {
    let bytes =
        std::fs::read(path).with_context(|| format!("reading design point {}", path.display()))?;
    let instead = || {
        let next_to_it = path.with_file_name("design-point.json");
        if next_to_it.is_file() && next_to_it != path {
            format!("pass {}", next_to_it.display())
        } else {
            "pass a design-point.json (written by `optimizer control`)".to_string()
        }
    };
    if bytes.starts_with(b"PK\x03\x04") {
        bail!(
            "{} is a zip archive (an FMU or an SSP), not a design point; {}",
            path.display(),
            instead()
        );
    }
    let text = String::from_utf8(bytes).map_err(|_| {
        anyhow!(
            "{} is not a text file, so not a design point (JSON); {}",
            path.display(),
            instead()
        )
    })?;
    match DesignPoint::from_json(&text) {
        Ok(point) => Ok(point),
        Err(e) => match other_report(&text) {
            Some(kind) => bail!(
                "{} is {kind}, not a design point; {}",
                path.display(),
                instead()
            ),
            None => Err(anyhow::Error::new(e).context(format!(
                "{} is not a valid design point ({})",
                path.display(),
                instead()
            ))),
        },
    }
}

/// What a JSON file the tool writes is, when it is not a design point.
fn other_report(text: &str) -> Option<&'static str> {
    let value: serde_json::Value = serde_json::from_str(text).ok()?;
    let object = value.as_object()?;
    let has = |keys: &[&str]| keys.iter().all(|k| object.contains_key(*k));
    if object.get("schema").and_then(|s| s.as_str()) == Some(design_point::SCHEMA) {
        None
    } else if has(&["channels", "mimo_stable"]) {
        Some("a control report (control.json)")
    } else if has(&["gramian", "chosen"]) {
        Some("a placement report (placement.json)")
    } else if has(&["spec", "plan", "chains"]) {
        Some("a sweep manifest (sweep.json)")
    } else if has(&["case", "designs", "claims"]) {
        Some("a study report (study.json)")
    } else {
        None
    }
}

/// Writes the FMU of `point` to `out_path` (atomically; the name must end in `.fmu`).
pub fn write_fmu(point: &DesignPoint, out_path: &Path) -> Result<()> {
    if out_path.extension().and_then(|e| e.to_str()) != Some("fmu") {
        bail!("the output {} must end in .fmu", out_path.display());
    }
    stage_files::check_folder(out_path)?;
    let binary = fmu_binary()?;
    let entries = fmu_entries(point, &binary)?;
    Ok(write_zip_atomically(out_path, &entries)?)
}

fn escape_html(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A self-contained HTML page: what the FMU is and a table of its variables.
fn documentation(point: &DesignPoint, description: &ModelDescription) -> String {
    let mut rows = String::new();
    for v in description.variables() {
        let (type_name, unit) = match &v.kind {
            VariableKind::Real(r) => ("Real", r.unit.clone().unwrap_or_default()),
            VariableKind::Integer(_) => ("Integer", String::new()),
            VariableKind::Boolean(_) => ("Boolean", String::new()),
            VariableKind::String(_) => ("String", String::new()),
            VariableKind::Enumeration(_) => ("Enumeration", String::new()),
        };
        rows.push_str(&format!(
            "<tr><td><code>{}</code></td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            escape_html(&v.name),
            format!("{:?}", v.causality).to_lowercase(),
            type_name,
            escape_html(&unit),
            escape_html(v.description.as_deref().unwrap_or("")),
        ));
    }
    let flexible_hz: Vec<String> = point
        .modes
        .iter()
        .filter(|m| m.omega_rad_s > 0.0)
        .map(|m| format!("{:.1}", m.omega_rad_s / (2.0 * std::f64::consts::PI)))
        .collect();
    format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head><meta charset=\"utf-8\"><title>{name}</title></head>\n<body>\n\
         <h1>{name}</h1>\n<p>FMI 2.0 Co-Simulation model of a precision motion stage: a reduced modal plant \
         ({n_modes} modes; flexible modes at {flex} Hz) in closed loop with {n_channels} digital channel \
         controllers sampled every {ts} s. Actuators: {n_act}, sensors: {n_sens}. GUID <code>{guid}</code>.</p>\n\
         <p>Set <code>internal_actuation = false</code> to drive the plant only through <code>force_ext</code> \
         (e.g. from an external motor model fed by <code>force_cmd</code>).</p>\n\
         <table border=\"1\" cellspacing=\"0\" cellpadding=\"4\">\n\
         <tr><th>name</th><th>causality</th><th>type</th><th>unit</th><th>description</th></tr>\n{rows}</table>\n\
         </body>\n</html>\n",
        name = escape_html(&point.name),
        n_modes = point.n_modes(),
        flex = if flexible_hz.is_empty() { "none".into() } else { flexible_hz.join(", ") },
        n_channels = point.n_channels(),
        ts = point.sample_time_s,
        n_act = point.n_actuators(),
        n_sens = point.n_sensors(),
        guid = escape_html(&description.guid),
    )
}
