//! The fixed-step co-simulation master: loads the FMUs of an SSP system, checks the structure
//! against their model descriptions, and steps them with a Jacobi or Gauss-Seidel scheme.
//!
//! Signals. Every connection's start connector (an FMU output) is one signal, named
//! `<component>.<connector>`; the exchange buffer holds one value per signal, and a connected
//! input reads the buffer value of its signal before every step.
//!
//! Schemes, at communication point t_k with step h (points from
//! [`communication_points`]: k h, no drift, last step ends at stop):
//! - Jacobi: every component gets its inputs from the buffer (outputs at t_k), every component
//!   steps, then all outputs are read into the buffer.
//! - Gauss-Seidel: components in order; each gets its inputs from the buffer, steps, and its
//!   outputs go into the buffer at once, so later components see outputs at t_{k+1}.
//!
//! Initial exchange. With `initial_exchange` (the default) the buffer starts from the outputs
//! after initialization. Without it every signal starts at 0 and the first exchange happens after
//! the first step: that is what fmpy's `simulate_ssp` does (it also labels each result row with
//! the time at the start of the step whose results it holds; our rows carry the time they hold).

use crate::archive::{Archive, TempDir};
use crate::binary::Instance;
use crate::error::{bail, invalid, Context, Result};
use crate::import::Fmu;
use crate::simulate::{communication_points, set_parameters, SimulationResult};
use crate::ssp::{self, Kind, ParameterValue, SignalType, SystemStructure};
use model_description::{BaseType, Causality, Problem};
use std::collections::HashMap;
use std::path::Path;

/// The coupling scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    Jacobi,
    GaussSeidel,
}

/// How to run the system.
#[derive(Debug, Clone, PartialEq)]
pub struct CosimSettings {
    pub stop_time_s: f64,
    pub step_s: f64,
    pub scheme: Scheme,
    /// Start the exchange buffer from the outputs after initialization (else 0, like fmpy).
    pub initial_exchange: bool,
    /// Gauss-Seidel order by component name; `None`: the SSD order.
    pub order: Option<Vec<String>>,
    /// Further outputs to record, `<component>.<variable>` (not exchanged).
    pub record: Vec<String>,
    /// Show a progress bar on standard error.
    pub progress: bool,
}

impl CosimSettings {
    /// Jacobi with the initial exchange, SSD order, no progress bar.
    pub fn new(stop_time_s: f64, step_s: f64) -> CosimSettings {
        CosimSettings {
            stop_time_s,
            step_s,
            scheme: Scheme::Jacobi,
            initial_exchange: true,
            order: None,
            record: Vec::new(),
            progress: false,
        }
    }

    pub fn scheme(mut self, scheme: Scheme) -> Self {
        self.scheme = scheme;
        self
    }

    pub fn initial_exchange(mut self, on: bool) -> Self {
        self.initial_exchange = on;
        self
    }

    pub fn order(mut self, names: &[&str]) -> Self {
        self.order = Some(names.iter().map(|n| n.to_string()).collect());
        self
    }

    pub fn record(mut self, names: &[&str]) -> Self {
        self.record = names.iter().map(|n| n.to_string()).collect();
        self
    }
}

/// One component's wiring: value references and the signal each one reads or writes.
#[derive(Debug, Clone)]
struct Wiring {
    fmu: usize,
    input_refs: Vec<u32>,
    input_signals: Vec<usize>,
    output_refs: Vec<u32>,
    output_signals: Vec<usize>,
    /// (variable name, value text) set before initialization.
    parameters: Vec<(String, String)>,
}

/// An SSP system with its FMUs loaded and its structure checked.
pub struct System {
    pub structure: SystemStructure,
    signal_names: Vec<String>,
    wiring: Vec<Wiring>,
    fmus: Vec<Fmu>,
    // Dropped last: the FMUs were extracted from files inside it.
    _dir: TempDir,
}

fn base_type_of(t: SignalType) -> BaseType {
    match t {
        SignalType::Real => BaseType::Real,
        SignalType::Integer => BaseType::Integer,
        SignalType::Boolean => BaseType::Boolean,
    }
}

impl System {
    /// Opens `path` (an `.ssp`): reads the SSD, extracts the archive, loads every FMU and checks
    /// every connector, connection and parameter against the FMUs. Conformance warnings of the
    /// FMUs are accepted (see [`System::warnings`]).
    pub fn open(path: &Path) -> Result<System> {
        System::open_checked(path, false)
    }

    /// As [`System::open`]; with `strict` an FMU with a conformance warning is refused
    /// (`Fmu::open_checked`).
    pub fn open_checked(path: &Path, strict: bool) -> Result<System> {
        if path.is_dir() {
            bail!(
                "{} is a directory; cosim runs an .ssp file (write one with `optimizer cosim \
                 --example DIR`, then run DIR/system.ssp)",
                path.display()
            );
        }
        let mut archive = Archive::open(path)?;
        let xml = archive
            .read_text(ssp::SSD_ENTRY)
            .with_context(|| format!("{} is not an SSP", path.display()))?;
        let structure =
            ssp::parse_ssd(&xml).with_context(|| format!("reading {}", path.display()))?;
        let dir = TempDir::new("cosim-ssp")?;
        archive.extract(dir.path())?;
        System::load(structure, dir, strict).with_context(|| format!("in {}", path.display()))
    }

    fn load(structure: SystemStructure, dir: TempDir, strict: bool) -> Result<System> {
        let mut fmus: Vec<Fmu> = Vec::new();
        let mut fmu_of_source: HashMap<&str, usize> = HashMap::new();
        let mut component_index: HashMap<&str, usize> = HashMap::new();
        for (i, c) in structure.components.iter().enumerate() {
            if component_index.insert(&c.name, i).is_some() {
                bail!("two components are named {:?}", c.name);
            }
            if !fmu_of_source.contains_key(c.source.as_str()) {
                let file = dir.path().join(&c.source);
                if !file.is_file() {
                    bail!(
                        "component {:?}: its source {:?} is not in the SSP archive",
                        c.name,
                        c.source
                    );
                }
                let fmu = Fmu::open_checked(&file, strict)
                    .with_context(|| format!("component {:?}", c.name))?;
                fmu_of_source.insert(&c.source, fmus.len());
                fmus.push(fmu);
            }
        }
        let fmu_index: Vec<usize> = structure
            .components
            .iter()
            .map(|c| fmu_of_source[c.source.as_str()])
            .collect();
        // The base type of every declared connector, checked against its FMU variable.
        let mut connector_types: HashMap<(&str, &str), (Kind, BaseType, u32)> = HashMap::new();
        for (c, &f) in structure.components.iter().zip(&fmu_index) {
            for k in &c.connectors {
                let variable = fmus[f]
                    .variable(&k.name)
                    .with_context(|| format!("component {:?}: connector {:?}", c.name, k.name))?;
                let expected = match k.kind {
                    Kind::Input => Causality::Input,
                    Kind::Output => Causality::Output,
                };
                if variable.causality != expected {
                    bail!(
                        "connector {}.{} is declared {:?} but the FMU variable has causality {:?}",
                        c.name,
                        k.name,
                        k.kind,
                        variable.causality
                    );
                }
                let fmu_type = variable.kind.base_type();
                if let Some(declared) = k.signal_type.map(base_type_of) {
                    if declared != fmu_type {
                        bail!(
                            "type mismatch: connector {}.{} is declared {declared:?} but the FMU variable is {fmu_type:?}",
                            c.name,
                            k.name
                        );
                    }
                }
                connector_types.insert(
                    (&c.name, &k.name),
                    (k.kind, fmu_type, variable.value_reference),
                );
            }
        }
        let mut signal_names: Vec<String> = Vec::new();
        let mut signal_of: HashMap<(&str, &str), usize> = HashMap::new();
        let mut wiring: Vec<Wiring> = fmu_index
            .iter()
            .map(|&fmu| Wiring {
                fmu,
                input_refs: vec![],
                input_signals: vec![],
                output_refs: vec![],
                output_signals: vec![],
                parameters: vec![],
            })
            .collect();
        let mut connected_inputs: HashMap<(&str, &str), String> = HashMap::new();
        for con in &structure.connections {
            let text = format!(
                "connection {}.{} -> {}.{}",
                con.start_element, con.start_connector, con.end_element, con.end_connector
            );
            let lookup = |element: &str, connector: &str| -> Result<(Kind, BaseType, u32)> {
                if !component_index.contains_key(element) {
                    bail!("{text}: there is no component named {element:?}");
                }
                connector_types
                    .get(&(element, connector))
                    .copied()
                    .ok_or_else(|| {
                        invalid!(
                            "{text}: component {element:?} declares no connector {connector:?}"
                        )
                    })
            };
            let (start_kind, start_type, start_vr) =
                lookup(&con.start_element, &con.start_connector)?;
            let (end_kind, end_type, end_vr) = lookup(&con.end_element, &con.end_connector)?;
            if start_kind != Kind::Output || end_kind != Kind::Input {
                bail!("{text}: a connection runs from an output to an input");
            }
            if start_type != end_type {
                bail!("type mismatch in {text}: {start_type:?} output to {end_type:?} input");
            }
            if start_type != BaseType::Real {
                bail!("{text}: only Real signals are exchanged");
            }
            if let Some(other) =
                connected_inputs.insert((&con.end_element, &con.end_connector), text.clone())
            {
                bail!("{text}: the input is already driven by {other}");
            }
            let start_key = (con.start_element.as_str(), con.start_connector.as_str());
            let signal = *signal_of.entry(start_key).or_insert_with(|| {
                signal_names.push(format!("{}.{}", con.start_element, con.start_connector));
                let start = &mut wiring[component_index[con.start_element.as_str()]];
                start.output_refs.push(start_vr);
                start.output_signals.push(signal_names.len() - 1);
                signal_names.len() - 1
            });
            let end = &mut wiring[component_index[con.end_element.as_str()]];
            end.input_refs.push(end_vr);
            end.input_signals.push(signal);
        }
        for p in &structure.parameters {
            let index = *component_index.get(p.component.as_str()).ok_or_else(|| {
                invalid!(
                    "parameter {}.{}: there is no component named {:?}",
                    p.component,
                    p.variable,
                    p.component
                )
            })?;
            let text = match p.value {
                ParameterValue::Real(v) => format!("{v:e}"),
                ParameterValue::Integer(v) => v.to_string(),
                ParameterValue::Boolean(v) => v.to_string(),
            };
            let variable = fmus[fmu_index[index]]
                .variable(&p.variable)
                .with_context(|| format!("parameter {}.{}", p.component, p.variable))?;
            let value_type = match p.value {
                ParameterValue::Real(_) => BaseType::Real,
                ParameterValue::Integer(_) => BaseType::Integer,
                ParameterValue::Boolean(_) => BaseType::Boolean,
            };
            if variable.kind.base_type() != value_type {
                bail!(
                    "type mismatch: parameter {}.{} has a {value_type:?} value but the FMU variable is {:?}",
                    p.component,
                    p.variable,
                    variable.kind.base_type()
                );
            }
            wiring[index].parameters.push((p.variable.clone(), text));
        }
        Ok(System {
            structure,
            signal_names,
            wiring,
            fmus,
            _dir: dir,
        })
    }

    /// The conformance warnings of each FMU with any, once per FMU file: (its source in the
    /// archive, the components that use it, the warnings).
    pub fn warnings(&self) -> Vec<(String, Vec<&str>, &[Problem])> {
        let mut sources: Vec<(String, Vec<&str>, &[Problem])> = Vec::new();
        for (c, w) in self.structure.components.iter().zip(&self.wiring) {
            let warnings = self.fmus[w.fmu].warnings();
            if warnings.is_empty() {
                continue;
            }
            match sources.iter_mut().find(|(source, ..)| *source == c.source) {
                Some((_, components, _)) => components.push(&c.name),
                None => sources.push((c.source.clone(), vec![&c.name], warnings)),
            }
        }
        sources
    }

    /// The exchanged signals `<component>.<connector>`, in connection order.
    pub fn signal_names(&self) -> &[String] {
        &self.signal_names
    }

    /// The default communication step: the smallest `DefaultExperiment/@stepSize` of the FMUs.
    pub fn default_step_s(&self) -> Option<f64> {
        self.fmus
            .iter()
            .filter_map(|f| f.description().default_experiment.as_ref()?.step_size)
            .reduce(f64::min)
    }

    /// Component indices in stepping order.
    fn stepping_order(&self, order: Option<&[String]>) -> Result<Vec<usize>> {
        let n = self.structure.components.len();
        let Some(names) = order else {
            return Ok((0..n).collect());
        };
        let mut indices = Vec::with_capacity(n);
        for name in names {
            let index = self
                .structure
                .components
                .iter()
                .position(|c| &c.name == name)
                .ok_or_else(|| invalid!("--order: there is no component named {name:?}"))?;
            if indices.contains(&index) {
                bail!("--order names {name:?} twice");
            }
            indices.push(index);
        }
        if indices.len() != n {
            bail!(
                "--order must name every component ({} of {n} given)",
                indices.len()
            );
        }
        Ok(indices)
    }

    fn start(&self, settings: &CosimSettings) -> Result<Vec<Instance>> {
        let mut instances = Vec::with_capacity(self.wiring.len());
        for (c, w) in self.structure.components.iter().zip(&self.wiring) {
            let fmu = &self.fmus[w.fmu];
            let mut instance = fmu.instantiate(&c.name)?;
            set_parameters(fmu, &mut instance, &w.parameters)
                .with_context(|| format!("component {:?}", c.name))?;
            instance.enter_initialization(0.0, Some(settings.stop_time_s))?;
            instance.exit_initialization()?;
            instances.push(instance);
        }
        Ok(instances)
    }

    /// (component index, value reference) of every `<component>.<variable>` to record.
    fn recorded_outputs(&self, names: &[String]) -> Result<Vec<(usize, u32)>> {
        names
            .iter()
            .map(|full| {
                let (index, component) = self
                    .structure
                    .components
                    .iter()
                    .enumerate()
                    .filter(|(_, c)| full.starts_with(&format!("{}.", c.name)))
                    .max_by_key(|(_, c)| c.name.len())
                    .ok_or_else(|| invalid!("record {full:?}: no component of that name"))?;
                let name = &full[component.name.len() + 1..];
                let variable = self.fmus[self.wiring[index].fmu]
                    .variable(name)
                    .with_context(|| format!("record {full:?}"))?;
                if variable.causality != Causality::Output
                    || variable.kind.base_type() != BaseType::Real
                {
                    bail!("record {full:?}: not a Real output");
                }
                Ok((index, variable.value_reference))
            })
            .collect()
    }

    fn read_recorded(
        instances: &mut [Instance],
        recorded: &[(usize, u32)],
        row: &mut Vec<f64>,
    ) -> Result<()> {
        for &(index, vr) in recorded {
            let mut value = [0.0];
            instances[index].get_real(&[vr], &mut value)?;
            row.push(value[0]);
        }
        Ok(())
    }

    fn read_outputs(
        &self,
        index: usize,
        instance: &mut Instance,
        buffer: &mut [f64],
    ) -> Result<()> {
        let w = &self.wiring[index];
        let mut values = vec![0.0; w.output_refs.len()];
        instance.get_real(&w.output_refs, &mut values)?;
        for (&s, v) in w.output_signals.iter().zip(values) {
            buffer[s] = v;
        }
        Ok(())
    }

    fn step_component(
        &self,
        index: usize,
        instance: &mut Instance,
        buffer: &[f64],
        t: f64,
        h: f64,
    ) -> Result<()> {
        let w = &self.wiring[index];
        let inputs: Vec<f64> = w.input_signals.iter().map(|&s| buffer[s]).collect();
        instance.set_real(&w.input_refs, &inputs)?;
        instance.do_step(t, h).with_context(|| {
            format!(
                "component {:?}: stepping from t = {t} s",
                self.structure.components[index].name
            )
        })?;
        Ok(())
    }

    /// Runs the system from 0 to `settings.stop_time_s`; every signal at every point.
    pub fn simulate(&self, settings: &CosimSettings) -> Result<SimulationResult> {
        let points = communication_points(settings.stop_time_s, settings.step_s)?;
        let order = self.stepping_order(settings.order.as_deref())?;
        let extra = self.recorded_outputs(&settings.record)?;
        let mut instances = self.start(settings)?;
        let mut recorded = vec![0.0; self.signal_names.len()];
        for (i, instance) in instances.iter_mut().enumerate() {
            self.read_outputs(i, instance, &mut recorded)?;
        }
        let mut exchange = if settings.initial_exchange {
            recorded.clone()
        } else {
            vec![0.0; recorded.len()]
        };
        let mut first = recorded;
        Self::read_recorded(&mut instances, &extra, &mut first)?;
        let mut result = SimulationResult {
            names: [self.signal_names.as_slice(), settings.record.as_slice()].concat(),
            time_s: vec![points[0]],
            rows: vec![first],
        };
        let progress = progress_bar(settings.progress, points.len() - 1);
        for window in points.windows(2) {
            let (t, h) = (window[0], window[1] - window[0]);
            match settings.scheme {
                Scheme::Jacobi => {
                    for &i in &order {
                        self.step_component(i, &mut instances[i], &exchange, t, h)?;
                    }
                    for &i in &order {
                        self.read_outputs(i, &mut instances[i], &mut exchange)?;
                    }
                }
                Scheme::GaussSeidel => {
                    for &i in &order {
                        self.step_component(i, &mut instances[i], &exchange, t, h)?;
                        self.read_outputs(i, &mut instances[i], &mut exchange)?;
                    }
                }
            }
            let mut row = exchange.clone();
            Self::read_recorded(&mut instances, &extra, &mut row)?;
            result.time_s.push(window[1]);
            result.rows.push(row);
            progress.inc(1);
        }
        progress.finish_and_clear();
        for instance in &mut instances {
            instance.terminate()?;
        }
        Ok(result)
    }
}

fn progress_bar(visible: bool, steps: usize) -> indicatif::ProgressBar {
    stage_files::progress_bar(
        visible,
        steps,
        "co-simulation {bar:40} {pos}/{len} steps ({elapsed} elapsed, {eta} left)",
    )
}
