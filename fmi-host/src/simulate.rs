//! Fixed-step co-simulation of one FMU through the importer, with inputs from a CSV table and
//! every output recorded at every communication point.
//!
//! Input table: header `time,<input names>`, then rows of numbers. Inputs are piecewise constant:
//! at communication point t the row in force is the last one with time <= t (so of two rows with
//! the same time, the later applies from that time on: a step). The first row must be at t <= 0
//! (a table starting later is refused rather than applied from t = 0 unannounced), and every
//! input column appears once.

use crate::binary::Instance;
use crate::error::{bail, invalid, Context, Result, WithContext};
use crate::import::Fmu;
use model_description::{BaseType, Causality, ScalarVariable};

/// A piecewise-constant input table.
#[derive(Debug, Clone, PartialEq)]
pub struct InputTable {
    pub names: Vec<String>,
    /// (time, one value per name), times non-decreasing.
    pub rows: Vec<(f64, Vec<f64>)>,
}

impl InputTable {
    /// Parses CSV text (the `csv` crate: quoted fields, surrounding blanks trimmed, blank lines
    /// skipped) with a `time,<names>` header; errors name the line.
    pub fn parse_csv(text: &str) -> Result<InputTable> {
        let mut reader = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let mut records = reader.records().filter(|record| {
            // A line of blanks only (one empty field after trimming) is no row.
            !matches!(record, Ok(r) if r.len() == 1 && r[0].is_empty())
        });
        let line_of = |record: &csv::StringRecord| record.position().map_or(0, |p| p.line());
        let header = records
            .next()
            .ok_or_else(|| invalid!("input CSV is empty (expected a header time,<input names>)"))?
            .context("input CSV line 1")?;
        let columns: Vec<&str> = header.iter().collect();
        let line_no = line_of(&header);
        if columns.first() != Some(&"time") {
            bail!(
                "input CSV line {line_no}: the first column must be \"time\", got {:?}",
                columns.first().unwrap_or(&"")
            );
        }
        let names: Vec<String> = columns[1..].iter().map(|s| s.to_string()).collect();
        if names.is_empty() {
            bail!("input CSV line {line_no}: no input columns after \"time\"");
        }
        for (k, name) in names.iter().enumerate() {
            if name.is_empty() || name == "time" || names[..k].contains(name) {
                bail!(
                    "input CSV line {line_no}: column {} {name:?} is empty, \"time\" again or a \
                     duplicate (each input appears once)",
                    k + 2
                );
            }
        }
        let mut rows: Vec<(f64, Vec<f64>)> = Vec::new();
        for record in records {
            let record = record.map_err(|e| {
                let line = e.position().map_or(0, |p| p.line());
                e.with(format!("input CSV line {line}"))
            })?;
            let line_no = line_of(&record);
            if record.len() != columns.len() {
                bail!(
                    "input CSV line {line_no}: {} fields, the header has {}",
                    record.len(),
                    columns.len()
                );
            }
            let numbers = record
                .iter()
                .zip(&columns)
                .map(|(f, column)| {
                    f.parse::<f64>()
                        .ok()
                        .filter(|v| v.is_finite())
                        .ok_or_else(|| {
                            invalid!(
                                "input CSV line {line_no}: {column} = {f:?} is not a finite number"
                            )
                        })
                })
                .collect::<Result<Vec<f64>>>()?;
            let time = numbers[0];
            if rows.is_empty() && time > 0.0 {
                bail!(
                    "input CSV line {line_no}: the first row is at t = {time} s; the simulation \
                     starts at 0, so add a row at time 0 with the initial values"
                );
            }
            if let Some((previous, _)) = rows.last() {
                if time < *previous {
                    bail!("input CSV line {line_no}: time {time} is earlier than the previous row's {previous} (times must not decrease)");
                }
            }
            rows.push((time, numbers[1..].to_vec()));
        }
        if rows.is_empty() {
            bail!("input CSV has a header but no rows");
        }
        Ok(InputTable { names, rows })
    }

    /// The values in force at `time_s` (last row with time <= t; the first row before it).
    /// A row within 1e-9 relative of t counts as reached, as in fmpy (`math.isclose`), so a
    /// communication point k h that rounds just below an event time still sees the event.
    pub fn values_at(&self, time_s: f64) -> &[f64] {
        let reached = time_s + 1e-9 * time_s.abs();
        let after = self.rows.partition_point(|(t, _)| *t <= reached);
        &self.rows[after.saturating_sub(1)].1
    }
}

/// What to simulate.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationSettings {
    pub stop_time_s: f64,
    /// Communication step; the last step is shortened to end exactly at `stop_time_s`.
    pub step_s: f64,
    /// (name, value) pairs set before initialization: Real as numbers, Boolean as true/false/1/0.
    pub parameters: Vec<(String, String)>,
}

/// Every output at every communication point.
#[derive(Debug, Clone, PartialEq)]
pub struct SimulationResult {
    pub names: Vec<String>,
    pub time_s: Vec<f64>,
    /// One row per time, one value per name.
    pub rows: Vec<Vec<f64>>,
}

impl SimulationResult {
    /// The time series of output `name`.
    pub fn column(&self, name: &str) -> Result<Vec<f64>> {
        let index = self
            .names
            .iter()
            .position(|n| n == name)
            .ok_or_else(|| invalid!("the simulation has no output {name:?}"))?;
        Ok(self.rows.iter().map(|r| r[index]).collect())
    }

    /// CSV text (the `csv` crate: a name with a comma or quote is quoted): header
    /// `time,<output names>`, values in shortest round-trip form (time plain, outputs scientific).
    pub fn to_csv(&self) -> String {
        let mut writer = csv::Writer::from_writer(Vec::new());
        let header = std::iter::once("time").chain(self.names.iter().map(String::as_str));
        // Writing to memory cannot fail: the only errors of a csv::Writer are its writer's.
        writer.write_record(header).expect("writing to memory");
        for (t, row) in self.time_s.iter().zip(&self.rows) {
            let fields = std::iter::once(t.to_string()).chain(row.iter().map(|v| format!("{v:e}")));
            writer.write_record(fields).expect("writing to memory");
        }
        let bytes = writer.into_inner().expect("writing to memory");
        String::from_utf8(bytes).expect("CSV of UTF-8 names and numbers is UTF-8")
    }
}

/// Most communication steps of one simulation (each is a row of outputs held in memory).
pub const MAX_COMMUNICATION_STEPS: usize = 10_000_000;
/// Most controller ticks a simulation of a stage FMU may take in total (stop time / the design
/// point's sample time): bounds the run time whatever the communication step.
pub const MAX_SIMULATED_TICKS: f64 = 1e8;

/// Communication points 0, h, 2h, ..., stop (computed as k h, so they do not drift; the last
/// interval is shorter when stop is not a multiple of h).
pub fn communication_points(stop_time_s: f64, step_s: f64) -> Result<Vec<f64>> {
    if !(step_s.is_finite() && step_s > 0.0) {
        bail!("--step must be a positive number of seconds, got {step_s}");
    }
    if !(stop_time_s.is_finite() && stop_time_s > 0.0) {
        bail!("--stop-time must be a positive number of seconds, got {stop_time_s}");
    }
    let ratio = stop_time_s / step_s;
    let whole = ratio.round();
    // Within rounding of a whole number of steps: land on stop exactly with equal steps.
    let n_full = if (ratio - whole).abs() <= 1e-9 * ratio.max(1.0) {
        whole as usize
    } else {
        ratio.floor() as usize
    };
    if n_full > MAX_COMMUNICATION_STEPS {
        bail!(
            "{n_full} communication steps are too many (stop time / step; limit \
             MAX_COMMUNICATION_STEPS = {MAX_COMMUNICATION_STEPS}: every point is a row of the result)"
        );
    }
    let mut points: Vec<f64> = (0..=n_full).map(|k| k as f64 * step_s).collect();
    let last = *points.last().expect("at least t = 0");
    if last < stop_time_s * (1.0 - 1e-12) {
        points.push(stop_time_s);
    } else if let Some(end) = points.last_mut() {
        *end = stop_time_s;
    }
    Ok(points)
}

/// Sets each `name=value` parameter through the matching fmi2Set function.
pub fn set_parameters(
    fmu: &Fmu,
    instance: &mut Instance,
    parameters: &[(String, String)],
) -> Result<()> {
    for (name, text) in parameters {
        let variable = fmu.variable(name)?;
        if !matches!(variable.causality, Causality::Parameter | Causality::Input) {
            bail!(
                "{name} is not a parameter or input of the FMU (causality {:?})",
                variable.causality
            );
        }
        let reference = [variable.value_reference];
        match variable.kind.base_type() {
            BaseType::Real => {
                let value: f64 = text
                    .parse()
                    .map_err(|_| invalid!("parameter {name}: {text:?} is not a number"))?;
                instance.set_real(&reference, &[value])?;
            }
            BaseType::Boolean => {
                let value = match text.as_str() {
                    "true" | "1" => true,
                    "false" | "0" => false,
                    _ => bail!("parameter {name} is Boolean: use true/false, got {text:?}"),
                };
                instance.set_boolean(&reference, &[value])?;
            }
            BaseType::Integer => {
                let value: i32 = text
                    .parse()
                    .map_err(|_| invalid!("parameter {name} is Integer: {text:?} is not one"))?;
                instance.set_integer(&reference, &[value])?;
            }
            BaseType::String => bail!("parameter {name}: String parameters are not supported"),
        }
    }
    Ok(())
}

/// Value references of the input table's columns (each must be an input of the FMU).
fn input_references(fmu: &Fmu, table: &InputTable) -> Result<Typed> {
    let variables = table
        .names
        .iter()
        .map(|name| {
            let variable = fmu
                .variable(name)
                .with_context(|| format!("input CSV column {name:?}"))?;
            if variable.causality != Causality::Input {
                bail!("input CSV column {name:?} is not an input of the FMU");
            }
            Ok(variable)
        })
        .collect::<Result<Vec<_>>>()?;
    Typed::of(&variables, |v| format!("input CSV column {:?}", v.name))
}

/// Variables read or written together, by base type: for Real, Integer and Boolean, the
/// positions in a row of numbers and the value references. Integers are rows' numbers as
/// written, Booleans 0/1 (nonzero is true), as in fmpy's results and input tables.
#[derive(Default)]
struct Typed {
    slots: [Vec<usize>; 3],
    references: [Vec<u32>; 3],
}

impl Typed {
    fn of(
        variables: &[&ScalarVariable],
        what: impl Fn(&ScalarVariable) -> String,
    ) -> Result<Typed> {
        let mut typed = Typed::default();
        for (slot, v) in variables.iter().enumerate() {
            let k = match v.kind.base_type() {
                BaseType::Real => 0,
                BaseType::Integer => 1,
                BaseType::Boolean => 2,
                BaseType::String => bail!("{}: String variables are not supported", what(v)),
            };
            typed.slots[k].push(slot);
            typed.references[k].push(v.value_reference);
        }
        Ok(typed)
    }

    fn read(&self, instance: &mut Instance, row: &mut [f64]) -> Result<()> {
        let [real, integer, boolean] = &self.references;
        // Types without variables are not called (the FMU sees only the calls it needs).
        let mut reals = vec![0.0; real.len()];
        if !real.is_empty() {
            instance.get_real(real, &mut reals)?;
        }
        let mut integers = vec![0; integer.len()];
        if !integer.is_empty() {
            instance.get_integer(integer, &mut integers)?;
        }
        let mut booleans = vec![false; boolean.len()];
        if !boolean.is_empty() {
            instance.get_boolean(boolean, &mut booleans)?;
        }
        let values = reals
            .into_iter()
            .chain(integers.into_iter().map(f64::from))
            .chain(booleans.into_iter().map(|b| f64::from(u8::from(b))));
        for (slot, value) in self.slots.iter().flatten().zip(values) {
            row[*slot] = value;
        }
        Ok(())
    }

    fn write(&self, instance: &mut Instance, row: &[f64]) -> Result<()> {
        let [real_slots, integer_slots, boolean_slots] = &self.slots;
        let [real, integer, boolean] = &self.references;
        let reals: Vec<f64> = real_slots.iter().map(|&s| row[s]).collect();
        if !real.is_empty() {
            instance.set_real(real, &reals)?;
        }
        let integers = integer_slots
            .iter()
            .map(|&s| {
                let v = row[s];
                let whole = v.fract() == 0.0 && v.abs() <= f64::from(i32::MAX);
                // Checked above: a whole number within the i32 range.
                #[allow(clippy::cast_possible_truncation)]
                whole
                    .then_some(v as i32)
                    .ok_or_else(|| invalid!("{v} is no value for an Integer input"))
            })
            .collect::<Result<Vec<i32>>>()?;
        if !integer.is_empty() {
            instance.set_integer(integer, &integers)?;
        }
        let booleans: Vec<bool> = boolean_slots.iter().map(|&s| row[s] != 0.0).collect();
        if !boolean.is_empty() {
            instance.set_boolean(boolean, &booleans)?;
        }
        Ok(())
    }
}

/// Runs the FMU from 0 to `settings.stop_time_s`: inputs set at every communication point before
/// fmi2DoStep, all outputs read after initialization and after every step.
pub fn simulate(
    fmu: &Fmu,
    settings: &SimulationSettings,
    input: Option<&InputTable>,
) -> Result<SimulationResult> {
    let points = communication_points(settings.stop_time_s, settings.step_s)?;
    if let Ok(point) = fmu.design_point() {
        let ticks = settings.stop_time_s / point.sample_time_s;
        if ticks > MAX_SIMULATED_TICKS {
            bail!(
                "a stop time of {} s is {ticks:.3e} controller ticks of {} s (limit \
                 MAX_SIMULATED_TICKS = {MAX_SIMULATED_TICKS:e})",
                settings.stop_time_s,
                point.sample_time_s
            );
        }
    }
    let outputs = fmu.variables_with(Causality::Output);
    let output_names: Vec<String> = outputs.iter().map(|v| v.name.clone()).collect();
    let output_refs = Typed::of(&outputs, |v| format!("output {:?}", v.name))?;
    let input_refs = match input {
        Some(table) => input_references(fmu, table)?,
        None => Typed::default(),
    };
    let mut instance = fmu.instantiate("simulation")?;
    set_parameters(fmu, &mut instance, &settings.parameters)?;
    instance.enter_initialization(0.0, Some(settings.stop_time_s))?;
    if let Some(table) = input {
        input_refs.write(&mut instance, table.values_at(0.0))?;
    }
    instance.exit_initialization()?;
    let mut result = SimulationResult {
        names: output_names,
        time_s: Vec::with_capacity(points.len()),
        rows: Vec::with_capacity(points.len()),
    };
    let mut values = vec![0.0; outputs.len()];
    output_refs.read(&mut instance, &mut values)?;
    result.time_s.push(points[0]);
    result.rows.push(values.clone());
    for window in points.windows(2) {
        let (t, t_next) = (window[0], window[1]);
        if let Some(table) = input {
            input_refs.write(&mut instance, table.values_at(t))?;
        }
        instance
            .do_step(t, t_next - t)
            .with_context(|| format!("stepping from t = {t} s"))?;
        output_refs.read(&mut instance, &mut values)?;
        result.time_s.push(t_next);
        result.rows.push(values.clone());
    }
    instance.terminate()?;
    Ok(result)
}

/// A step of `amplitude` in `setpoint.<channel>` at t = 0, `n_steps` communication steps of
/// `step_s`: every output at every point.
pub fn setpoint_step(
    fmu: &Fmu,
    channel: &str,
    amplitude: f64,
    step_s: f64,
    n_steps: usize,
) -> Result<SimulationResult> {
    let table = InputTable {
        names: vec![format!("setpoint.{channel}")],
        rows: vec![(0.0, vec![amplitude])],
    };
    let settings = SimulationSettings {
        stop_time_s: n_steps as f64 * step_s,
        step_s,
        parameters: Vec::new(),
    };
    simulate(fmu, &settings, Some(&table))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_time_is_a_step_and_values_hold_between_rows() {
        let table = InputTable::parse_csv("time,u\n0,1\n0.5,1\n0.5,2\n1,3\n").unwrap();
        assert_eq!(table.values_at(-1.0), &[1.0]);
        assert_eq!(table.values_at(0.49), &[1.0]);
        assert_eq!(table.values_at(0.5), &[2.0]);
        assert_eq!(table.values_at(0.99), &[2.0]);
        assert_eq!(table.values_at(7.0), &[3.0]);
    }

    #[test]
    fn malformed_tables_are_refused_with_the_line() {
        let cases = [
            ("", "empty"),
            ("t,u\n0,1\n", "first column must be \"time\""),
            ("time,u\n0,1\n0.2\n", "line 3: 1 fields"),
            ("time,u\n0,x\n", "u = \"x\" is not a finite number"),
            ("time,u\n0,0\n1,0\n0.5,0\n", "line 4: time 0.5 is earlier"),
            // Issue 17 item 8: a duplicated column was accepted (the last won) and a first row
            // at t = 0.005 was applied from t = 0.
            (
                "time,u,u\n0,1,2\n",
                "column 3 \"u\" is empty, \"time\" again or a duplicate",
            ),
            ("time,u,time\n0,1,2\n", "a duplicate"),
            (
                "time,u\n0.005,1\n",
                "line 2: the first row is at t = 0.005 s",
            ),
            ("time,u\n", "no rows"),
        ];
        for (text, expected) in cases {
            let err = InputTable::parse_csv(text).unwrap_err().to_string();
            assert!(err.contains(expected), "{text:?}: {err}");
        }
    }

    #[test]
    fn quoted_fields_crlf_and_blank_lines_are_read_by_the_csv_reader() {
        let table =
            InputTable::parse_csv("\"time\",\"u\"\r\n\r\n0,1\r\n  \r\n1,\"2\"\r\n").unwrap();
        assert_eq!(table.names, vec!["u".to_string()]);
        assert_eq!(table.rows, vec![(0.0, vec![1.0]), (1.0, vec![2.0])]);
        let err = InputTable::parse_csv("time,u\n\n0,1\n0,nan\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("line 4: u = \"nan\" is not a finite number"),
            "{err}"
        );
    }

    #[test]
    fn a_row_of_empty_fields_is_refused() {
        let err = InputTable::parse_csv("time,u\n0,1\n,\n")
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("line 3: time = \"\" is not a finite number"),
            "{err}"
        );
    }

    #[test]
    fn result_csv_quotes_names_that_need_it() {
        let result = SimulationResult {
            names: vec!["a.b".into(), "c,d".into()],
            time_s: vec![0.0, 0.5],
            rows: vec![vec![1.0, -2.5], vec![0.125, 3.0]],
        };
        assert_eq!(
            result.to_csv(),
            "time,a.b,\"c,d\"\n0,1e0,-2.5e0\n0.5,1.25e-1,3e0\n"
        );
    }

    #[test]
    fn communication_points_do_not_drift_and_end_at_stop() {
        let p = communication_points(0.1, 1e-4).unwrap();
        assert_eq!(p.len(), 1001);
        assert_eq!(p[777], 777.0 * 1e-4);
        assert_eq!(*p.last().unwrap(), 0.1);
        let q = communication_points(0.25, 0.1).unwrap();
        assert_eq!(q, vec![0.0, 0.1, 0.2, 0.25]);
        assert!(communication_points(1.0, 0.0).is_err());
    }
}
