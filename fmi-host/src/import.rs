//! Opening an FMU for simulation: unzip to a temporary directory, read and check
//! `modelDescription.xml`, load `binaries/linux64/<modelIdentifier>.so` with all 34 functions,
//! and instantiate it as Co-Simulation with the resources folder's `file:` URI.

use crate::archive::{self, Archive, TempDir};
use crate::binary::{Binary, Instance, InstanceSpec};
use crate::error::{bail, invalid, Context, Result};
use design_point::DesignPoint;
use model_description::{Causality, ModelDescription, Problem, ScalarVariable};
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// An FMU extracted and loaded, ready to instantiate (any number of times).
pub struct Fmu {
    description: ModelDescription,
    /// The conformance warnings of the model description (none under `strict`).
    warnings: Vec<Problem>,
    model_identifier: String,
    resource_uri: String,
    binary: Arc<Binary>,
    path: PathBuf,
    // Dropped last: the loaded library is mapped from a file inside it.
    dir: TempDir,
}

/// Reads and parses `modelDescription.xml` of an opened archive.
pub fn read_model_description(archive: &mut Archive) -> Result<ModelDescription> {
    let xml = archive.read_text(archive::MODEL_DESCRIPTION)?;
    Ok(model_description::read(&xml)?)
}

impl Fmu {
    /// Opens the FMU at `path`, accepting conformance warnings (see [`Fmu::open_checked`]).
    pub fn open(path: &Path) -> Result<Fmu> {
        Fmu::open_checked(path, false)
    }

    /// Opens the FMU at `path`. Errors name the problem: not a zip, no modelDescription.xml,
    /// a model description with an error (with `strict`: with any problem; see
    /// `ModelDescription::validate_for_run`), no linux64 binary, a binary that does not load or
    /// misses an FMI function. The warnings of a lenient open are kept in [`Fmu::warnings`].
    pub fn open_checked(path: &Path, strict: bool) -> Result<Fmu> {
        let mut archive = Archive::open(path)?;
        let description = read_model_description(&mut archive)
            .with_context(|| format!("reading the model description of {}", path.display()))?;
        // Errors make a run impossible or unsafe (what validate-fmu fails on too); warnings are
        // conformance gaps a master runs through, as fmpy does.
        let warnings = description.validate_for_run(strict).with_context(|| {
            let refused = if strict {
                " (--strict: warnings refused too)"
            } else {
                ""
            };
            format!(
                "the model description of {} is invalid{refused}",
                path.display()
            )
        })?;
        let model_identifier = description
            .co_simulation
            .as_ref()
            .map(|cs| cs.model_identifier.clone())
            .ok_or_else(|| {
                invalid!(
                    "{} has no CoSimulation interface (FMI 2.0 CS required)",
                    path.display()
                )
            })?;
        let binary_entry = archive::binary_entry(&model_identifier);
        if !archive.contains(&binary_entry) {
            bail!(
                "{} has no {binary_entry} (the FMU has no binary for this platform)",
                path.display()
            );
        }
        let dir = TempDir::new("stage-fmu")?;
        archive.extract(dir.path())?;
        let binary = Binary::load(&dir.path().join(&binary_entry))?;
        let resource_uri = archive::file_uri(&dir.path().join("resources"))?;
        Ok(Fmu {
            description,
            warnings,
            model_identifier,
            resource_uri,
            binary,
            path: path.to_path_buf(),
            dir,
        })
    }

    pub fn description(&self) -> &ModelDescription {
        &self.description
    }

    /// The model description's conformance warnings (empty for a valid one or a strict open).
    pub fn warnings(&self) -> &[Problem] {
        &self.warnings
    }

    pub fn model_identifier(&self) -> &str {
        &self.model_identifier
    }

    pub fn binary(&self) -> &Arc<Binary> {
        &self.binary
    }

    /// The `file:///.../resources/` URI passed to fmi2Instantiate.
    pub fn resource_uri(&self) -> &str {
        &self.resource_uri
    }

    /// The directory the FMU was extracted to (removed when the `Fmu` is dropped).
    pub fn extracted_dir(&self) -> &Path {
        self.dir.path()
    }

    /// The design point the FMU carries in `resources/design.json`.
    pub fn design_point(&self) -> Result<DesignPoint> {
        let path = self.dir.path().join(archive::DESIGN_ENTRY);
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("{} has no {}", self.path.display(), archive::DESIGN_ENTRY))?;
        DesignPoint::from_json(&text)
            .with_context(|| format!("{} in {}", archive::DESIGN_ENTRY, self.path.display()))
    }

    /// fmi2Instantiate (Co-Simulation) with the model description's GUID.
    pub fn instantiate(&self, instance_name: &str) -> Result<Instance> {
        self.instantiate_with_guid(instance_name, &self.description.guid)
    }

    /// fmi2Instantiate with an explicit GUID (a wrong one must be refused by the FMU).
    pub fn instantiate_with_guid(&self, instance_name: &str, guid: &str) -> Result<Instance> {
        let spec = InstanceSpec {
            instance_name,
            guid,
            resource_uri: &self.resource_uri,
            logging_on: false,
        };
        Instance::new(self.binary.clone(), &spec)
            .with_context(|| format!("instantiating {}", self.path.display()))
    }

    /// The variable called `name`; an unknown name is an error listing what there is.
    pub fn variable(&self, name: &str) -> Result<&ScalarVariable> {
        self.description
            .variables()
            .iter()
            .find(|v| v.name == name)
            .ok_or_else(|| {
                let known: Vec<&str> = self
                    .description
                    .variables()
                    .iter()
                    .map(|v| v.name.as_str())
                    .collect();
                invalid!(
                    "the FMU has no variable {name:?} (it has: {})",
                    known.join(", ")
                )
            })
    }

    /// Variables of the given causality, in model description order.
    pub fn variables_with(&self, causality: Causality) -> Vec<&ScalarVariable> {
        self.description
            .variables()
            .iter()
            .filter(|v| v.causality == causality)
            .collect()
    }
}

/// The conformance warnings of one FMU as the commands print them (once per FMU), or `None`
/// when there are none: a headline naming the FMU (`label`), then one line per warning with its
/// rule.
pub fn warnings_text(label: &str, warnings: &[Problem]) -> Option<String> {
    if warnings.is_empty() {
        return None;
    }
    let n = warnings.len();
    let mut text = format!(
        "warning: {label}: {n} conformance warning{} in modelDescription.xml (the FMU runs, as in \
         fmpy; `optimizer validate-fmu` fails it, --strict refuses it):\n",
        if n == 1 { "" } else { "s" }
    );
    for w in warnings {
        text.push_str(&format!("  - {w}\n"));
    }
    Some(text)
}
