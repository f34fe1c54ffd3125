//! SSP 1.0 (System Structure and Parameterization, Modelica Association 2019): the
//! `SystemStructure.ssd` of an `.ssp` archive as plain data, read and written.
//!
//! Supported subset (what a flat co-simulation of FMUs needs, and what fmpy's `simulate_ssp`
//! runs): one root `ssd:System` with `ssd:Component`s of type `application/x-fmu-sharedlibrary`
//! (FMUs inside the archive, e.g. `resources/stage.fmu`), their `ssd:Connectors` (kind input or
//! output, optional type element `ssc:Real`/`ssc:Integer`/`ssc:Boolean`), `ssd:Connections`
//! between component connectors (no transformations), and inline parameter values
//! (`ssd:ParameterBindings/ssd:ParameterBinding/ssd:ParameterValues/ssv:ParameterSet`) on the
//! system, named `<component>.<variable>`. Anything else the reader meets (nested systems,
//! system connectors, signal dictionaries, referenced .ssv files, linear transformations) is
//! refused with an error naming it, never ignored. Elements are matched by local name (the
//! namespace prefix is not checked).

use crate::error::{bail, invalid, Context, Error, Result};
use quick_xml::events::{BytesStart, Event};
use std::fmt::Write as _;

/// The system structure file inside an `.ssp`.
pub const SSD_ENTRY: &str = "SystemStructure.ssd";

/// The MIME type of an FMU component.
pub const FMU_TYPE: &str = "application/x-fmu-sharedlibrary";

/// Connector (and parameter) base types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SignalType {
    Real,
    Integer,
    Boolean,
}

/// Connector kinds this reader accepts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Input,
    Output,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Connector {
    pub name: String,
    pub kind: Kind,
    /// `None`: the FMU variable's type applies.
    pub signal_type: Option<SignalType>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Component {
    pub name: String,
    /// Path of the FMU inside the archive.
    pub source: String,
    pub connectors: Vec<Connector>,
}

/// `start_element.start_connector -> end_element.end_connector`.
#[derive(Debug, Clone, PartialEq)]
pub struct Connection {
    pub start_element: String,
    pub start_connector: String,
    pub end_element: String,
    pub end_connector: String,
}

#[derive(Debug, Clone, PartialEq)]
pub enum ParameterValue {
    Real(f64),
    Integer(i64),
    Boolean(bool),
}

/// A parameter (or input start value) `component.variable = value`.
#[derive(Debug, Clone, PartialEq)]
pub struct Parameter {
    pub component: String,
    pub variable: String,
    pub value: ParameterValue,
}

/// The system structure of an `.ssp`.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SystemStructure {
    pub name: String,
    pub description: Option<String>,
    pub components: Vec<Component>,
    pub connections: Vec<Connection>,
    pub parameters: Vec<Parameter>,
    /// `ssd:DefaultExperiment` (start, stop) in seconds.
    pub start_time_s: Option<f64>,
    pub stop_time_s: Option<f64>,
}

/// A parsed XML element (local name, attributes, children).
#[derive(Debug, Clone, Default)]
struct Node {
    name: String,
    attributes: Vec<(String, String)>,
    children: Vec<Node>,
}

impl Node {
    fn attribute(&self, name: &str) -> Option<&str> {
        self.attributes
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_str())
    }

    fn required(&self, name: &str) -> Result<&str> {
        self.attribute(name)
            .ok_or_else(|| invalid!("<{}> has no {name} attribute", self.name))
    }

    fn children_named<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a Node> + 'a {
        self.children.iter().filter(move |c| c.name == name)
    }

    fn child(&self, name: &str) -> Option<&Node> {
        self.children.iter().find(|c| c.name == name)
    }
}

fn local_name(qualified: &[u8]) -> String {
    let name = String::from_utf8_lossy(qualified);
    name.rsplit(':').next().unwrap_or_default().to_string()
}

/// A quick-xml error as the source of `context`.
fn xml_error(context: &str, source: impl Into<quick_xml::Error>) -> Error {
    Error::Xml {
        context: context.to_string(),
        source: source.into(),
    }
}

fn node_of(start: &BytesStart) -> Result<Node> {
    let mut attributes = Vec::new();
    for attribute in start.attributes() {
        let attribute = attribute.map_err(|e| xml_error("malformed XML attribute", e))?;
        let key = String::from_utf8_lossy(attribute.key.as_ref()).into_owned();
        if key.starts_with("xmlns") {
            continue;
        }
        let value = attribute
            .unescape_value()
            .map_err(|e| xml_error("malformed XML attribute value", e))?
            .into_owned();
        attributes.push((local_name(key.as_bytes()), value));
    }
    Ok(Node {
        name: local_name(start.name().as_ref()),
        attributes,
        children: Vec::new(),
    })
}

/// The element tree of `xml` (text content is not needed by the SSD subset).
fn parse_tree(xml: &str) -> Result<Node> {
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut stack: Vec<Node> = vec![Node::default()];
    loop {
        let position = reader.buffer_position();
        match reader.read_event() {
            Ok(Event::Start(start)) => stack.push(node_of(&start)?),
            Ok(Event::Empty(start)) => {
                let node = node_of(&start)?;
                stack.last_mut().expect("root").children.push(node);
            }
            Ok(Event::End(_)) => {
                let node = stack.pop().expect("balanced by the reader");
                stack
                    .last_mut()
                    .ok_or_else(|| invalid!("unbalanced XML"))?
                    .children
                    .push(node);
            }
            Ok(Event::Eof) => break,
            Ok(_) => {}
            Err(e) => return Err(xml_error(&format!("malformed XML at byte {position}"), e)),
        }
    }
    let mut document = stack
        .pop()
        .filter(|_| stack.is_empty())
        .ok_or_else(|| invalid!("malformed XML: unclosed elements at the end of the document"))?;
    document
        .children
        .pop()
        .filter(|_| document.children.is_empty())
        .ok_or_else(|| invalid!("the XML document must have exactly one root element"))
}

fn signal_type_of(name: &str) -> Option<SignalType> {
    match name {
        "Real" => Some(SignalType::Real),
        "Integer" => Some(SignalType::Integer),
        "Boolean" => Some(SignalType::Boolean),
        _ => None,
    }
}

fn parse_connector(node: &Node, owner: &str) -> Result<Connector> {
    let name = node.required("name")?.to_string();
    let kind = match node.required("kind")? {
        "input" => Kind::Input,
        "output" => Kind::Output,
        other => {
            bail!("connector {owner}.{name}: kind {other:?} is not supported (input or output)")
        }
    };
    let mut signal_type = None;
    for child in &node.children {
        if let Some(t) = signal_type_of(&child.name) {
            signal_type = Some(t);
        } else if !matches!(child.name.as_str(), "ConnectorGeometry" | "Annotations") {
            bail!(
                "connector {owner}.{name}: type <{}> is not supported (Real, Integer, Boolean)",
                child.name
            );
        }
    }
    Ok(Connector {
        name,
        kind,
        signal_type,
    })
}

fn parse_component(node: &Node) -> Result<Component> {
    let name = node.required("name")?.to_string();
    let kind = node.attribute("type").unwrap_or(FMU_TYPE);
    if kind != FMU_TYPE {
        bail!("component {name:?}: type {kind:?} is not supported (only {FMU_TYPE})");
    }
    if node.child("ParameterBindings").is_some() {
        bail!("component {name:?}: parameter bindings on components are not supported; bind them on the system as \"{name}.<variable>\"");
    }
    let connectors = node
        .child("Connectors")
        .map(|c| {
            c.children_named("Connector")
                .map(|n| parse_connector(n, &name))
                .collect()
        })
        .transpose()?
        .unwrap_or_default();
    Ok(Component {
        name,
        source: node.required("source")?.to_string(),
        connectors,
    })
}

fn parse_connection(node: &Node) -> Result<Connection> {
    let attribute = |name: &str| -> Result<String> {
        node.attribute(name).map(str::to_string).ok_or_else(|| {
            invalid!(
                "a connection without {name}: connections to the system's own connectors are not supported"
            )
        })
    };
    let connection = Connection {
        start_element: attribute("startElement")?,
        start_connector: attribute("startConnector")?,
        end_element: attribute("endElement")?,
        end_connector: attribute("endConnector")?,
    };
    if node
        .children
        .iter()
        .any(|c| c.name.ends_with("Transformation"))
    {
        bail!(
            "connection {}.{} -> {}.{}: transformations are not supported",
            connection.start_element,
            connection.start_connector,
            connection.end_element,
            connection.end_connector
        );
    }
    Ok(connection)
}

fn parse_parameter(node: &Node) -> Result<Parameter> {
    let full = node.required("name")?;
    let (component, variable) = full.split_once('.').ok_or_else(|| {
        invalid!("parameter {full:?}: expected <component>.<variable> (system-level binding)")
    })?;
    let typed = node
        .children
        .iter()
        .find(|c| signal_type_of(&c.name).is_some())
        .ok_or_else(|| invalid!("parameter {full:?}: no Real, Integer or Boolean value"))?;
    let text = typed.required("value")?;
    let value = match signal_type_of(&typed.name).expect("checked") {
        SignalType::Real => ParameterValue::Real(
            text.parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| invalid!("parameter {full:?}: {text:?} is not a finite number"))?,
        ),
        SignalType::Integer => ParameterValue::Integer(
            text.parse()
                .map_err(|_| invalid!("parameter {full:?}: {text:?} is not an integer"))?,
        ),
        SignalType::Boolean => ParameterValue::Boolean(match text {
            "true" | "1" => true,
            "false" | "0" => false,
            _ => bail!("parameter {full:?}: {text:?} is not a Boolean (true/false)"),
        }),
    };
    Ok(Parameter {
        component: component.to_string(),
        variable: variable.to_string(),
        value,
    })
}

fn parse_parameter_bindings(system: &Node) -> Result<Vec<Parameter>> {
    let mut parameters = Vec::new();
    let Some(bindings) = system.child("ParameterBindings") else {
        return Ok(parameters);
    };
    for binding in bindings.children_named("ParameterBinding") {
        if binding.attribute("source").is_some_and(|s| !s.is_empty()) {
            bail!(
                "parameter bindings with a source file are not supported (give the values inline)"
            );
        }
        if binding.attribute("prefix").is_some_and(|p| !p.is_empty()) {
            bail!("parameter binding prefixes are not supported (name parameters <component>.<variable>)");
        }
        let sets = binding
            .child("ParameterValues")
            .map(|v| v.children_named("ParameterSet").collect::<Vec<_>>())
            .unwrap_or_default();
        for set in sets {
            for list in set.children_named("Parameters") {
                for p in list.children_named("Parameter") {
                    parameters.push(parse_parameter(p)?);
                }
            }
        }
    }
    Ok(parameters)
}

/// Parses `SystemStructure.ssd` text.
pub fn parse_ssd(xml: &str) -> Result<SystemStructure> {
    let root = parse_tree(xml).context("reading SystemStructure.ssd")?;
    if root.name != "SystemStructureDescription" {
        bail!(
            "SystemStructure.ssd: the root element is <{}>, expected <ssd:SystemStructureDescription>",
            root.name
        );
    }
    let version = root.required("version")?;
    if !version.starts_with("1.") {
        bail!("SystemStructure.ssd: SSD version {version:?} is not supported (1.x)");
    }
    let system = root
        .child("System")
        .ok_or_else(|| invalid!("SystemStructure.ssd has no <ssd:System>"))?;
    if system.child("Connectors").is_some() {
        bail!(
            "system {:?}: system-level connectors are not supported (connect components directly)",
            system.attribute("name").unwrap_or("")
        );
    }
    let mut components = Vec::new();
    if let Some(elements) = system.child("Elements") {
        for element in &elements.children {
            match element.name.as_str() {
                "Component" => components.push(parse_component(element)?),
                other => bail!("system element <{other}> is not supported (only <ssd:Component>)"),
            }
        }
    }
    let connections = system
        .child("Connections")
        .map(|c| {
            c.children_named("Connection")
                .map(parse_connection)
                .collect()
        })
        .transpose()?
        .unwrap_or_default();
    let experiment = root.child("DefaultExperiment");
    let time = |name: &str| -> Result<Option<f64>> {
        experiment
            .and_then(|e| e.attribute(name))
            .map(|t| {
                t.parse::<f64>()
                    .map_err(|_| invalid!("DefaultExperiment {name}={t:?} is not a number"))
            })
            .transpose()
    };
    Ok(SystemStructure {
        name: root.required("name")?.to_string(),
        description: system.attribute("description").map(str::to_string),
        components,
        connections,
        parameters: parse_parameter_bindings(system)?,
        start_time_s: time("startTime")?,
        stop_time_s: time("stopTime")?,
    })
}

fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

fn type_element(t: SignalType) -> &'static str {
    match t {
        SignalType::Real => "Real",
        SignalType::Integer => "Integer",
        SignalType::Boolean => "Boolean",
    }
}

/// `SystemStructure.ssd` text of `system` (SSP 1.0, schema-valid: fmpy validates it).
pub fn write_ssd(system: &SystemStructure, generation_tool: &str) -> String {
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" encoding="UTF-8"?>"#);
    let _ = writeln!(
        x,
        r#"<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon" xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" xmlns:ssv="http://ssp-standard.org/SSP1/SystemStructureParameterValues" version="1.0" name="{}" generationTool="{}">"#,
        escape(&system.name),
        escape(generation_tool)
    );
    let description = system
        .description
        .as_ref()
        .map(|d| format!(r#" description="{}""#, escape(d)))
        .unwrap_or_default();
    let _ = writeln!(
        x,
        r#"  <ssd:System name="{}"{description}>"#,
        escape(&system.name)
    );
    if !system.parameters.is_empty() {
        x.push_str("    <ssd:ParameterBindings>\n      <ssd:ParameterBinding>\n        <ssd:ParameterValues>\n");
        let _ = writeln!(
            x,
            r#"          <ssv:ParameterSet version="1.0" name="{}">"#,
            escape(&system.name)
        );
        x.push_str("            <ssv:Parameters>\n");
        for p in &system.parameters {
            let (element, value) = match p.value {
                ParameterValue::Real(v) => ("Real", format!("{v:e}")),
                ParameterValue::Integer(v) => ("Integer", v.to_string()),
                ParameterValue::Boolean(v) => ("Boolean", v.to_string()),
            };
            let _ = writeln!(
                x,
                r#"              <ssv:Parameter name="{}.{}"><ssv:{element} value="{value}"/></ssv:Parameter>"#,
                escape(&p.component),
                escape(&p.variable)
            );
        }
        x.push_str("            </ssv:Parameters>\n          </ssv:ParameterSet>\n        </ssd:ParameterValues>\n      </ssd:ParameterBinding>\n    </ssd:ParameterBindings>\n");
    }
    x.push_str("    <ssd:Elements>\n");
    for c in &system.components {
        let _ = writeln!(
            x,
            r#"      <ssd:Component name="{}" type="{FMU_TYPE}" source="{}">"#,
            escape(&c.name),
            escape(&c.source)
        );
        if !c.connectors.is_empty() {
            x.push_str("        <ssd:Connectors>\n");
            for k in &c.connectors {
                let kind = match k.kind {
                    Kind::Input => "input",
                    Kind::Output => "output",
                };
                let typed = k
                    .signal_type
                    .map(|t| format!("<ssc:{}/>", type_element(t)))
                    .unwrap_or_default();
                let _ = writeln!(
                    x,
                    r#"          <ssd:Connector name="{}" kind="{kind}">{typed}</ssd:Connector>"#,
                    escape(&k.name)
                );
            }
            x.push_str("        </ssd:Connectors>\n");
        }
        x.push_str("      </ssd:Component>\n");
    }
    x.push_str("    </ssd:Elements>\n");
    if !system.connections.is_empty() {
        x.push_str("    <ssd:Connections>\n");
        for c in &system.connections {
            let _ = writeln!(
                x,
                r#"      <ssd:Connection startElement="{}" startConnector="{}" endElement="{}" endConnector="{}"/>"#,
                escape(&c.start_element),
                escape(&c.start_connector),
                escape(&c.end_element),
                escape(&c.end_connector)
            );
        }
        x.push_str("    </ssd:Connections>\n");
    }
    x.push_str("  </ssd:System>\n");
    if system.start_time_s.is_some() || system.stop_time_s.is_some() {
        x.push_str("  <ssd:DefaultExperiment");
        if let Some(t) = system.start_time_s {
            let _ = write!(x, r#" startTime="{t:e}""#);
        }
        if let Some(t) = system.stop_time_s {
            let _ = write!(x, r#" stopTime="{t:e}""#);
        }
        x.push_str("/>\n");
    }
    x.push_str("</ssd:SystemStructureDescription>\n");
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small() -> SystemStructure {
        let connector = |name: &str, kind| Connector {
            name: name.into(),
            kind,
            signal_type: Some(SignalType::Real),
        };
        SystemStructure {
            name: "pair".into(),
            description: Some("a & b".into()),
            components: vec![
                Component {
                    name: "a".into(),
                    source: "resources/a.fmu".into(),
                    connectors: vec![connector("y[1]", Kind::Output)],
                },
                Component {
                    name: "b".into(),
                    source: "resources/b.fmu".into(),
                    connectors: vec![connector("u", Kind::Input)],
                },
            ],
            connections: vec![Connection {
                start_element: "a".into(),
                start_connector: "y[1]".into(),
                end_element: "b".into(),
                end_connector: "u".into(),
            }],
            parameters: vec![
                Parameter {
                    component: "a".into(),
                    variable: "gain".into(),
                    value: ParameterValue::Real(0.1),
                },
                Parameter {
                    component: "b".into(),
                    variable: "on".into(),
                    value: ParameterValue::Boolean(false),
                },
            ],
            start_time_s: Some(0.0),
            stop_time_s: Some(0.5),
        }
    }

    #[test]
    fn written_ssd_reads_back_identically() {
        let system = small();
        let xml = write_ssd(&system, "test");
        assert_eq!(parse_ssd(&xml).unwrap(), system);
    }

    #[test]
    fn unsupported_structures_are_named() {
        let xml = write_ssd(&small(), "test");
        let cases = [
            (
                xml.replace("<ssd:Elements>", "<ssd:Connectors><ssd:Connector name=\"x\" kind=\"input\"/></ssd:Connectors><ssd:Elements>"),
                "system-level connectors",
            ),
            (xml.replace("kind=\"input\"", "kind=\"parameter\""), "kind \"parameter\""),
            (xml.replace("<ssc:Real/>", "<ssc:String/>"), "type <String>"),
            (xml.replace(" endElement=\"b\"", ""), "without endElement"),
            (xml.replace("value=\"false\"", "value=\"maybe\""), "not a Boolean"),
            (xml.replace("version=\"1.0\" name=\"pair\"", "version=\"2.0\" name=\"pair\""), "version \"2.0\""),
            (xml.replace("</ssd:System>", ""), "malformed XML"),
        ];
        for (text, needle) in cases {
            let err = format!("{:#}", parse_ssd(&text).unwrap_err());
            assert!(err.contains(needle), "{needle}: {err}");
        }
    }
}
