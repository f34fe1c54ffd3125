//! The sweep's results on disk: `sweep.jsonl`, one JSON object per finished point, appended
//! atomically, and its CSV twin.
//!
//! Append protocol: the file is opened with O_APPEND and each record goes out as one complete
//! line in a single `write` followed by `fsync`, so a killed run (even SIGKILL) leaves at most
//! one unterminated tail. Opening the store for appending truncates such a tail (it is a point
//! that never finished; it gets recomputed); readers that only look ignore it.

use crate::chain::DesignResult;
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// The results file of a sweep directory.
pub const RESULTS_FILE: &str = "sweep.jsonl";
/// Its CSV twin.
pub const CSV_FILE: &str = "sweep.csv";

/// One finished point of one chain: what it was asked (chain, omega_high, start) and either the
/// design chain's result or why it failed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRecord {
    pub chain: String,
    /// Position of the point in the sweep (0 = the highest omega_high).
    pub index: usize,
    pub omega_high_hz: f64,
    pub gamma: f64,
    pub target_bandwidth_hz: f64,
    /// Where the geometry optimization started (the previous optimum with warm start).
    pub start_theta_mm: Vec<f64>,
    /// Whether `start_theta_mm` came from the previous point.
    pub warm_started: bool,
    /// Why the point failed (e.g. an infeasible omega_high); `None` for a design.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
    /// The design (paths relative to the sweep directory).
    #[serde(flatten)]
    pub design: Option<DesignResult>,
}

impl SweepRecord {
    /// The identity of a point across runs, resumes and shards.
    pub fn key(&self) -> (String, usize) {
        (self.chain.clone(), self.index)
    }

    /// A record must be either a design or a failure.
    fn check(&self) -> Result<()> {
        match (&self.design, &self.error) {
            (Some(_), None) | (None, Some(_)) => Ok(()),
            (None, None) => bail!("neither a design nor an error"),
            (Some(_), Some(_)) => bail!("both a design and an error"),
        }
    }
}

/// The append side of `sweep.jsonl`, holding an exclusive lock so two runs cannot interleave.
pub struct ResultStore {
    path: PathBuf,
    file: File,
}

impl ResultStore {
    /// Opens (creating) `path` for appending and returns the complete records already in it. A
    /// trailing partial line (a run killed mid-write) is cut off first.
    pub fn open(path: &Path) -> Result<(Self, Vec<SweepRecord>)> {
        let mut file = OpenOptions::new()
            .read(true)
            .append(true)
            .create(true)
            .open(path)
            .with_context(|| format!("opening {}", path.display()))?;
        file.try_lock().map_err(|_| {
            anyhow::anyhow!(
                "{} is locked: another sweep is writing this directory",
                path.display()
            )
        })?;
        let mut bytes = Vec::new();
        file.read_to_end(&mut bytes)
            .with_context(|| format!("reading {}", path.display()))?;
        let complete = complete_prefix(&bytes);
        if complete < bytes.len() {
            file.set_len(complete as u64)
                .with_context(|| format!("cutting the partial last line of {}", path.display()))?;
            file.sync_all()?;
        }
        let records = parse_lines(&bytes[..complete], path)?;
        Ok((
            ResultStore {
                path: path.to_path_buf(),
                file,
            },
            records,
        ))
    }

    /// Appends one record as one line (a single write of the whole line, then fsync).
    pub fn append(&mut self, record: &SweepRecord) -> Result<()> {
        record
            .check()
            .context("refusing to store an invalid record")?;
        let mut line = serde_json::to_vec(record)?;
        line.push(b'\n');
        // A regular file takes the whole buffer in one write(2) unless the disk is full; a short
        // write would leave a partial line, which `open` cuts off, so report it as an error.
        let written = self
            .file
            .write(&line)
            .with_context(|| format!("appending to {}", self.path.display()))?;
        if written != line.len() {
            bail!(
                "short write to {} ({written} of {} bytes; disk full?)",
                self.path.display(),
                line.len()
            );
        }
        self.file
            .sync_data()
            .with_context(|| format!("syncing {}", self.path.display()))
    }
}

/// The complete records of a results file, ignoring a trailing partial line (read-only).
pub fn read_records(path: &Path) -> Result<Vec<SweepRecord>> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    parse_lines(&bytes[..complete_prefix(&bytes)], path)
}

/// Writes a whole results file at once (for `merge`), atomically.
pub fn write_records(path: &Path, records: &[SweepRecord]) -> Result<()> {
    let mut bytes = Vec::new();
    for record in records {
        record.check()?;
        serde_json::to_writer(&mut bytes, record)?;
        bytes.push(b'\n');
    }
    Ok(stage_files::write_atomically(path, &bytes)?)
}

/// The length of the newline-terminated part of `bytes`.
fn complete_prefix(bytes: &[u8]) -> usize {
    bytes
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |last| last + 1)
}

fn parse_lines(bytes: &[u8], path: &Path) -> Result<Vec<SweepRecord>> {
    let text = std::str::from_utf8(bytes)
        .with_context(|| format!("{} is not UTF-8 text", path.display()))?;
    let mut records = Vec::new();
    for (n, line) in text.lines().enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let record: SweepRecord = serde_json::from_str(line)
            .with_context(|| format!("{} line {}: not a sweep record", path.display(), n + 1))?;
        record
            .check()
            .with_context(|| format!("{} line {}", path.display(), n + 1))?;
        records.push(record);
    }
    Ok(records)
}

/// The CSV twin: one row per record, in the given order, one bandwidth and sensitivity column per
/// channel name met in any record.
pub fn csv_text(records: &[SweepRecord]) -> String {
    let mut channels: Vec<&str> = records
        .iter()
        .filter_map(|r| r.design.as_ref())
        .flat_map(|d| d.channels.keys().map(String::as_str))
        .collect();
    channels.sort_unstable();
    channels.dedup();
    let modes = records
        .iter()
        .filter_map(|r| r.design.as_ref())
        .map(|d| d.flexible_hz.len())
        .max()
        .unwrap_or(0);
    let mut header: Vec<String> = [
        "chain",
        "index",
        "omega_high_hz",
        "gamma",
        "target_bandwidth_hz",
        "warm_started",
    ]
    .map(String::from)
    .to_vec();
    header.extend(design_variable_names(records).iter().map(|n| {
        if n.ends_with("_mm") {
            n.clone()
        } else {
            format!("{n}_mm")
        }
    }));
    header.push("mass_kg".into());
    header.extend((1..=modes).map(|i| format!("f{i}_hz")));
    header.push("placement_objective".into());
    for c in &channels {
        header.push(format!("{c}_bandwidth_hz"));
        header.push(format!("{c}_max_sensitivity"));
    }
    header.extend(
        [
            "mimo_stable",
            "mimo_max_sensitivity",
            "fmu_validated",
            "fe_evaluations",
            "seconds",
            "design_point",
            "fmu",
            "error",
        ]
        .map(String::from),
    );
    let mut out = header.join(",") + "\n";
    for r in records {
        let mut row = vec![
            csv_field(&r.chain),
            r.index.to_string(),
            r.omega_high_hz.to_string(),
            r.gamma.to_string(),
            r.target_bandwidth_hz.to_string(),
            r.warm_started.to_string(),
        ];
        let blanks = header.len() - row.len() - 1;
        match &r.design {
            Some(d) => {
                row.extend(d.theta_mm.iter().map(f64::to_string));
                row.push(d.mass_kg.to_string());
                row.extend(
                    (0..modes).map(|i| d.flexible_hz.get(i).map_or(String::new(), f64::to_string)),
                );
                row.push(d.placement_objective.to_string());
                for c in &channels {
                    let ch = d.channels.get(*c);
                    row.push(ch.map_or(String::new(), |c| c.bandwidth_hz.to_string()));
                    row.push(ch.map_or(String::new(), |c| c.max_sensitivity.to_string()));
                }
                row.push(d.mimo_stable.to_string());
                row.push(d.mimo_max_sensitivity.to_string());
                row.push(d.fmu_validated.to_string());
                row.push(d.fe_evaluations.to_string());
                row.push(d.seconds.to_string());
                row.push(csv_field(&d.design_point.to_string_lossy()));
                row.push(csv_field(&d.fmu.to_string_lossy()));
            }
            None => row.extend(std::iter::repeat_n(String::new(), blanks)),
        }
        row.push(csv_field(r.error.as_deref().unwrap_or("")));
        out += &(row.join(",") + "\n");
    }
    out
}

/// Quotes a CSV field when it holds a separator, a quote or a line break (RFC 4180).
fn csv_field(text: &str) -> String {
    if text.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", text.replace('"', "\"\""))
    } else {
        text.to_string()
    }
}

/// The design variables' names of the records' designs: a layout's, else theta_p's.
pub fn design_variable_names(records: &[SweepRecord]) -> Vec<String> {
    records
        .iter()
        .filter_map(|r| r.design.as_ref())
        .find(|d| !d.variables.is_empty())
        .map_or_else(
            || stage_spec::THETA_NAMES.map(String::from).to_vec(),
            |d| d.variables.clone(),
        )
}
