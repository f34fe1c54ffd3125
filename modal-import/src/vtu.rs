//! The neutral format: a VTK XML `.vtu` (UnstructuredGrid, ASCII data arrays) that any FE tool can
//! write with a short script (meshio: `meshio.write("modes.vtu", mesh, binary=False)` for the points,
//! cells and mode arrays; meshio writes no field data, `scripts/external-modes/neutral_vtu.py` adds
//! the frequencies and modal masses).
//!
//! ```text
//! <VTKFile type="UnstructuredGrid" version="1.0">
//!  <UnstructuredGrid>
//!   <FieldData>
//!    <DataArray type="Float64" Name="frequency_hz" NumberOfTuples="N" format="ascii"> f_1 .. f_N
//!    <DataArray type="Float64" Name="modal_mass" NumberOfTuples="N" format="ascii"> m_1 .. m_N
//!   </FieldData>
//!   <Piece NumberOfPoints="P" NumberOfCells="C">
//!    <Points> <DataArray NumberOfComponents="3" format="ascii"> x y z ...
//!    <Cells> connectivity, offsets, types (optional: C = 0 when the surface nodes form a grid)
//!    <PointData> <DataArray Name="mode_1" NumberOfComponents="3" format="ascii"> ux uy uz ...
//!                ... mode_N; optional scalar fields (a non-zero value marks a node-set member)
//! ```
//!
//! `frequency_hz[k-1]` belongs to `mode_k`. `modal_mass[k-1]` is phi^T M phi of `mode_k` as stored,
//! in the file's units (1 for mass-normalized modes); the import divides each mode by its square
//! root. Rigid-body modes may be included (frequencies below the rigid limit, 1 Hz by default).
//! Binary or appended data arrays are refused with a message (write ASCII).

use crate::error::{ImportError, Result};
use crate::mesh::{Cell, CellKind, MeshModes, RawMode};
use quick_xml::events::Event;
use quick_xml::Reader;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// One `<DataArray>` as read.
#[derive(Debug, Default)]
struct Array {
    name: String,
    components: usize,
    tuples: Option<usize>,
    text: String,
}

/// Reads a neutral-format `.vtu`.
pub fn read(path: &Path) -> Result<MeshModes> {
    let text = std::fs::read_to_string(path).map_err(|source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse(path, &text)
}

/// Parses the text of a neutral-format `.vtu` (`path` names it in errors).
pub fn parse(path: &Path, text: &str) -> Result<MeshModes> {
    let fmt = |what: String| ImportError::Format {
        path: path.to_path_buf(),
        what,
    };
    let missing = |what: String| ImportError::Missing {
        path: path.to_path_buf(),
        what,
    };
    let mut reader = Reader::from_str(text);
    let mut stack: Vec<String> = Vec::new();
    let mut sections: BTreeMap<&'static str, Vec<Array>> = BTreeMap::new();
    let mut current: Option<(&'static str, Array)> = None;
    let mut grid_type = None;
    let mut pieces = 0;
    loop {
        let event = reader
            .read_event()
            .map_err(|e| fmt(format!("not well-formed XML: {e}")))?;
        let (start, empty) = match &event {
            Event::Start(e) => (Some(e.clone()), false),
            Event::Empty(e) => (Some(e.clone()), true),
            _ => (None, false),
        };
        if let Some(e) = start {
            let name = String::from_utf8_lossy(e.name().as_ref()).into_owned();
            let attr = |key: &str| -> Option<String> {
                e.attributes().flatten().find_map(|a| {
                    (a.key.as_ref() == key.as_bytes())
                        .then(|| String::from_utf8_lossy(&a.value).into_owned())
                })
            };
            match name.as_str() {
                "VTKFile" => grid_type = attr("type"),
                "Piece" => pieces += 1,
                "DataArray" => {
                    let section = match stack.last().map(String::as_str) {
                        Some("FieldData") => "field",
                        Some("Points") => "points",
                        Some("Cells") => "cells",
                        Some("PointData") => "point",
                        _ => "other",
                    };
                    let format = attr("format").unwrap_or_else(|| "ascii".into());
                    let array_name = attr("Name").unwrap_or_default();
                    if format != "ascii" && section != "other" {
                        return Err(fmt(format!(
                            "DataArray {array_name:?} is {format}: only ASCII data arrays are read (meshio: binary=False)"
                        )));
                    }
                    let number = |key: &str| -> Result<Option<usize>> {
                        attr(key)
                            .map(|v| {
                                v.trim().parse().map_err(|_| {
                                    fmt(format!("DataArray {array_name:?}: {key}={v:?}"))
                                })
                            })
                            .transpose()
                    };
                    let array = Array {
                        components: number("NumberOfComponents")?.unwrap_or(1),
                        tuples: number("NumberOfTuples")?,
                        name: array_name,
                        text: String::new(),
                    };
                    if empty {
                        sections.entry(section).or_default().push(array);
                    } else {
                        current = Some((section, array));
                    }
                }
                _ => {}
            }
            if !empty {
                stack.push(name);
            }
            continue;
        }
        match event {
            Event::Text(t) => {
                if let Some((_, a)) = current.as_mut() {
                    let decoded = t
                        .decode()
                        .map_err(|e| fmt(format!("DataArray {:?}: {e}", a.name)))?;
                    a.text.push_str(&decoded);
                }
            }
            Event::End(e) => {
                if e.name().as_ref() == b"DataArray" {
                    if let Some((section, a)) = current.take() {
                        sections.entry(section).or_default().push(a);
                    }
                }
                stack.pop();
            }
            Event::Eof => break,
            _ => {}
        }
    }
    if grid_type.as_deref() != Some("UnstructuredGrid") {
        return Err(fmt(format!(
            "not a VTK UnstructuredGrid file (VTKFile type = {grid_type:?})"
        )));
    }
    if pieces != 1 {
        return Err(fmt(format!(
            "{pieces} Pieces: the neutral format has exactly one"
        )));
    }
    let section = |s: &str| sections.get(s).map(Vec::as_slice).unwrap_or(&[]);
    let numbers = |a: &Array| -> Result<Vec<f64>> {
        a.text
            .split_ascii_whitespace()
            .enumerate()
            .map(|(i, t)| {
                let v: f64 = t
                    .parse()
                    .map_err(|_| fmt(format!("DataArray {:?}: {t:?} is not a number", a.name)))?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(ImportError::NotFinite {
                        path: path.to_path_buf(),
                        what: format!("value {} ({t}) of DataArray {:?}", i + 1, a.name),
                    })
                }
            })
            .collect()
    };
    // Points.
    let Some(points) = section("points").first() else {
        return Err(missing("no <Points> data array".into()));
    };
    let xyz = numbers(points)?;
    if points.components != 3 || xyz.len() % 3 != 0 {
        return Err(fmt("Points must have 3 components".into()));
    }
    let coords: Vec<[f64; 3]> = xyz.chunks(3).map(|c| [c[0], c[1], c[2]]).collect();
    let n_points = coords.len();
    check_duplicate_points(path, &coords)?;
    // Cells (optional).
    let cell_array = |name: &str| section("cells").iter().find(|a| a.name == name);
    let cells = match (
        cell_array("connectivity"),
        cell_array("offsets"),
        cell_array("types"),
    ) {
        (Some(c), Some(o), Some(t)) => {
            let (c, o, t) = (numbers(c)?, numbers(o)?, numbers(t)?);
            if o.len() != t.len() {
                return Err(fmt(format!(
                    "{} cell offsets but {} cell types",
                    o.len(),
                    t.len()
                )));
            }
            let mut start = 0usize;
            let mut cells = Vec::with_capacity(t.len());
            for (k, (&end, &ty)) in o.iter().zip(&t).enumerate() {
                let end = end as usize;
                if end < start || end > c.len() {
                    return Err(fmt(format!("cell {k}: offset {end} out of range")));
                }
                let nodes: Vec<usize> = c[start..end].iter().map(|&v| v as usize).collect();
                if let Some(&bad) = nodes.iter().find(|&&n| n >= n_points) {
                    return Err(fmt(format!(
                        "cell {k} refers to point {bad}, the file has {n_points}"
                    )));
                }
                let kind = CellKind::from_vtk(ty as u8);
                if kind.node_count().is_some_and(|n| n != nodes.len()) {
                    return Err(fmt(format!(
                        "cell {k} of VTK type {ty} has {} points",
                        nodes.len()
                    )));
                }
                cells.push(Cell { kind, nodes });
                start = end;
            }
            cells
        }
        (None, None, None) => Vec::new(),
        _ => return Err(fmt("<Cells> needs connectivity, offsets and types".into())),
    };
    // Frequencies and modal masses.
    let field = |name: &str| section("field").iter().find(|a| a.name == name);
    let Some(freq) = field("frequency_hz") else {
        return Err(missing(
            "no frequencies: the neutral format needs FieldData \"frequency_hz\" (one value per mode)".into(),
        ));
    };
    let frequencies = numbers(freq)?;
    if freq.tuples.is_some_and(|t| t != frequencies.len()) {
        return Err(fmt(format!(
            "frequency_hz says NumberOfTuples={} but holds {} values",
            freq.tuples.unwrap_or(0),
            frequencies.len()
        )));
    }
    let Some(masses) = field("modal_mass") else {
        return Err(missing(
            "no modal masses: FieldData \"modal_mass\" gives phi^T M phi per mode (1 for mass-normalized modes)".into(),
        ));
    };
    let masses = numbers(masses)?;
    if masses.len() != frequencies.len() {
        return Err(fmt(format!(
            "{} modal masses for {} frequencies",
            masses.len(),
            frequencies.len()
        )));
    }
    if let Some((k, m)) = masses.iter().enumerate().find(|(_, m)| **m <= 0.0) {
        return Err(fmt(format!(
            "modal_mass of mode_{} is {m}: must be > 0",
            k + 1
        )));
    }
    let point_data = section("point");
    let mut modes = Vec::with_capacity(frequencies.len());
    for (k, (&f, &m)) in frequencies.iter().zip(&masses).enumerate() {
        let name = format!("mode_{}", k + 1);
        let Some(a) = point_data.iter().find(|a| a.name == name) else {
            return Err(missing(format!(
                "no PointData \"{name}\" for frequency_hz[{k}] = {f} Hz"
            )));
        };
        let v = numbers(a)?;
        if a.components != 3 || v.len() != 3 * n_points {
            return Err(fmt(format!(
                "PointData {name:?} must have 3 components per point ({} values for {n_points} points)",
                v.len()
            )));
        }
        modes.push(RawMode {
            frequency_hz: f,
            modal_mass: Some(m),
            displacement: v.chunks(3).map(|c| Some([c[0], c[1], c[2]])).collect(),
        });
    }
    let point_scalars = point_data
        .iter()
        .filter(|a| a.components == 1 && !a.name.starts_with("mode_"))
        .map(|a| {
            let v = numbers(a)?;
            if v.len() != n_points {
                return Err(fmt(format!(
                    "PointData {:?} has {} values for {n_points} points",
                    a.name,
                    v.len()
                )));
            }
            Ok((a.name.clone(), v))
        })
        .collect::<Result<_>>()?;
    Ok(MeshModes {
        path: path.to_path_buf(),
        node_ids: (1..=n_points as u64).collect(),
        coords,
        cells,
        modes,
        point_scalars,
    })
}

/// Two points at exactly the same position (an unmerged mesh) are refused.
fn check_duplicate_points(path: &Path, coords: &[[f64; 3]]) -> Result<()> {
    let mut order: Vec<usize> = (0..coords.len()).collect();
    let key = |i: usize| coords[i].map(|v| (v + 0.0).to_bits());
    order.sort_by_key(|&i| key(i));
    for w in order.windows(2) {
        if key(w[0]) == key(w[1]) {
            let c = coords[w[0]];
            return Err(ImportError::DuplicateNodes {
                path: path.to_path_buf(),
                what: format!(
                    "points {} and {} are both at ({}, {}, {}) (merge coincident points)",
                    w[0].min(w[1]),
                    w[0].max(w[1]),
                    c[0],
                    c[1],
                    c[2]
                ),
            });
        }
    }
    Ok(())
}

/// One mode to write: frequency (Hz), modal mass of the vectors as given, displacement per point.
pub struct ModeOut<'a> {
    pub frequency_hz: f64,
    pub modal_mass: f64,
    pub displacement: &'a [[f64; 3]],
}

/// Writes the neutral format (ASCII, every number in shortest round-trip form, so a read gives
/// back the same bits), atomically.
pub fn write(
    path: &Path,
    coords: &[[f64; 3]],
    cells: &[Cell],
    modes: &[ModeOut],
    point_scalars: &[(&str, &[f64])],
) -> Result<()> {
    let mut s = String::new();
    let n = modes.len();
    let join = |v: &mut dyn Iterator<Item = f64>| -> String {
        let mut out = String::new();
        for (i, x) in v.enumerate() {
            if i > 0 {
                out.push(' ');
            }
            let _ = write!(out, "{x:e}");
        }
        out
    };
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n<FieldData>\n");
    for (name, values) in [
        (
            "frequency_hz",
            modes.iter().map(|m| m.frequency_hz).collect::<Vec<_>>(),
        ),
        ("modal_mass", modes.iter().map(|m| m.modal_mass).collect()),
    ] {
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfTuples=\"{n}\" format=\"ascii\">{}</DataArray>",
            join(&mut values.into_iter())
        );
    }
    let _ = writeln!(
        s,
        "</FieldData>\n<Piece NumberOfPoints=\"{}\" NumberOfCells=\"{}\">\n<Points>\n<DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">{}</DataArray>\n</Points>",
        coords.len(),
        cells.len(),
        join(&mut coords.iter().flatten().copied())
    );
    if !cells.is_empty() {
        let mut conn = String::new();
        let mut offsets = String::new();
        let mut types = String::new();
        let mut off = 0;
        for (i, c) in cells.iter().enumerate() {
            let sep = if i > 0 { " " } else { "" };
            for (j, n) in c.nodes.iter().enumerate() {
                let _ = write!(conn, "{}{n}", if i > 0 || j > 0 { " " } else { "" });
            }
            off += c.nodes.len();
            let _ = write!(offsets, "{sep}{off}");
            let _ = write!(types, "{sep}{}", c.kind.vtk_type());
        }
        let _ = writeln!(
            s,
            "<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">{conn}</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">{offsets}</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">{types}</DataArray>\n</Cells>"
        );
    }
    s.push_str("<PointData>\n");
    for (k, m) in modes.iter().enumerate() {
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" Name=\"mode_{}\" NumberOfComponents=\"3\" format=\"ascii\">{}</DataArray>",
            k + 1,
            join(&mut m.displacement.iter().flatten().copied())
        );
    }
    for (name, values) in point_scalars {
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">{}</DataArray>",
            join(&mut values.iter().copied())
        );
    }
    s.push_str("</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    stage_files::write_atomically(path, s.as_bytes()).map_err(|source| ImportError::Write {
        path: path.to_path_buf(),
        source,
    })
}
