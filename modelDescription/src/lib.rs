//! FMI 2.0 `modelDescription.xml` as plain Rust types: [`write`] produces the XML (elements in
//! XSD order), [`read`] parses it back, [`ModelDescription::validate`] runs the semantic checks of
//! the FMI 2.0 standard (section 2.2) that a schema cannot express. Every finding names its
//! [`Rule`]; a rule's [`Severity`] says whether it makes a run unsafe (error) or is a conformance
//! gap a master runs through (warning, see [`ModelDescription::validate_for_run`]).
//!
//! ```
//! use model_description::*;
//! let md = ModelDescription::new("m", "{guid}");
//! let xml = write(&md).unwrap();
//! assert_eq!(read(&xml).unwrap(), md);
//! ```

mod check;
mod naming;
mod types;

pub use check::{Problem, Rule, Severity, ValidationError};
pub use naming::is_structured_name;
pub use types::*;

/// The XML could not be written or read: quick-xml's error itself, which says where. It is
/// shown in the message and not also a `source`: quick-xml's errors show their own causes, so a
/// chain would repeat them.
#[derive(Debug, thiserror::Error)]
pub enum XmlError {
    /// Serializing the document failed.
    #[error("modelDescription.xml: {0}")]
    Write(quick_xml::SeError),
    /// The text is not XML or not an FMI 2.0 model description.
    #[error("modelDescription.xml: {0}")]
    Read(quick_xml::DeError),
}

const DECLARATION: &str = "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n";

/// The document as UTF-8 XML text (with declaration, two-space indentation).
pub fn write(md: &ModelDescription) -> Result<String, XmlError> {
    let mut body = String::new();
    let mut serializer = quick_xml::se::Serializer::new(&mut body);
    serializer.indent(' ', 2);
    serde::Serialize::serialize(md, serializer).map_err(XmlError::Write)?;
    Ok(format!("{DECLARATION}{body}\n"))
}

/// Parses a document written by us or any other FMI 2.0 tool (unknown elements such as
/// `VendorAnnotations`, `ModelExchange` or `Annotations` are skipped).
pub fn read(xml: &str) -> Result<ModelDescription, XmlError> {
    quick_xml::de::from_str(xml).map_err(XmlError::Read)
}

impl ModelDescription {
    /// An empty FMI 2.0 description (structured naming, no variables) to fill in.
    pub fn new(model_name: &str, guid: &str) -> Self {
        ModelDescription {
            fmi_version: "2.0".into(),
            model_name: model_name.into(),
            guid: guid.into(),
            description: None,
            author: None,
            version: None,
            copyright: None,
            license: None,
            generation_tool: None,
            generation_date_and_time: None,
            variable_naming_convention: NamingConvention::Structured,
            number_of_event_indicators: None,
            co_simulation: None,
            unit_definitions: None,
            type_definitions: None,
            log_categories: None,
            default_experiment: None,
            model_variables: ModelVariables::default(),
            model_structure: ModelStructure::default(),
        }
    }

    pub fn variables(&self) -> &[ScalarVariable] {
        &self.model_variables.variables
    }

    /// The variable at a 1-based ModelStructure index.
    pub fn variable_at(&self, index: u32) -> Option<&ScalarVariable> {
        let i = usize::try_from(index).ok()?.checked_sub(1)?;
        self.model_variables.variables.get(i)
    }

    /// The 1-based ModelStructure index of the variable named `name`.
    pub fn index_of(&self, name: &str) -> Option<u32> {
        let i = self.variables().iter().position(|v| v.name == name)?;
        u32::try_from(i + 1).ok()
    }

    /// Fills `ModelStructure` for a model without continuous states: every output in variable order
    /// (with the given dependencies), and the initial unknowns the standard requires (outputs with
    /// initial approx/calculated and calculated parameters; section 2.2.8).
    pub fn derive_model_structure(
        &mut self,
        output_dependencies: impl Fn(&ScalarVariable) -> Option<Vec<u32>>,
    ) {
        let mut structure = ModelStructure::default();
        for (i, v) in self.variables().iter().enumerate() {
            let index = u32::try_from(i + 1).expect("fewer than 2^32 variables");
            if v.causality == Causality::Output {
                structure.outputs.unknowns.push(Unknown {
                    index,
                    dependencies: output_dependencies(v),
                    dependencies_kind: None,
                });
            }
            if check::is_expected_initial_unknown(v) {
                structure.initial_unknowns.unknowns.push(Unknown {
                    index,
                    dependencies: None,
                    dependencies_kind: None,
                });
            }
        }
        self.model_structure = structure;
    }
}

impl ScalarVariable {
    /// The `initial` value in effect: the attribute, or the standard's default for this
    /// causality x variability (FMI 2.0 section 2.2.7, second table); `None` where none applies.
    pub fn effective_initial(&self) -> Option<Initial> {
        self.initial
            .or_else(|| check::default_initial(self.causality, self.variability))
    }
}
