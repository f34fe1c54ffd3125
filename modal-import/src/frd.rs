//! CalculiX results (`.frd`, ASCII): node block (`2C`), element block (`3C`) and the `DISP`
//! result blocks of a `*FREQUENCY` step (one per mode, header `100CL` with the frequency, preceded
//! by `1PGM`, the generalized (modal) mass).
//!
//! Mass normalization: CalculiX scales every eigenvector to unit modal mass, phi^T M phi = 1 in the
//! deck's units, and writes that generalized mass on the `1PGM` line (1.000000E+00); we keep it as
//! the mode's `modal_mass`, so a file that says otherwise is normalized by it. The import checks the
//! normalization against the solid's mass where the file carries the rigid-body modes
//! ([`crate::rigid`]: the six rigid modes, mass-normalized, reproduce a unit translation with
//! coefficients whose squared norm is the mass).
//!
//! Fixed-width fields: `-1` records carry a node number (I5 or I10, the block header's format flag
//! 0 or 1) then E12.5 values that may touch (`-2.00000E+02-1.25000E+02`), so the values are cut by
//! column, not split on blanks.

use crate::error::{ImportError, Result};
use crate::mesh::{Cell, CellKind, MeshModes, RawMode};
use std::collections::HashMap;
use std::path::Path;

/// Reads a CalculiX `.frd` file.
pub fn read(path: &Path) -> Result<MeshModes> {
    let bytes = std::fs::read(path).map_err(|source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let text = String::from_utf8(bytes).map_err(|_| ImportError::Format {
        path: path.to_path_buf(),
        what: "not an ASCII .frd (binary results are not supported: leave *NODE FILE at its default ASCII output)".into(),
    })?;
    parse(path, &text)
}

/// Parses the text of a `.frd` file (`path` names it in errors).
pub fn parse(path: &Path, text: &str) -> Result<MeshModes> {
    let mut p = Parser {
        path,
        lines: text.lines().enumerate().peekable(),
    };
    let mut node_ids: Vec<u64> = Vec::new();
    let mut coords: Vec<[f64; 3]> = Vec::new();
    let mut index: HashMap<u64, usize> = HashMap::new();
    let mut cells = Vec::new();
    let mut modes = Vec::new();
    let mut modal_mass: Option<f64> = None;
    let mut seen_nodes = false;
    while let Some((no, line)) = p.lines.next() {
        let t = line.trim_start();
        if t.starts_with("2C") {
            if seen_nodes {
                return Err(p.format(no, "a second node block (2C)"));
            }
            seen_nodes = true;
            let long = block_format(line);
            for (no, line) in p.records()? {
                let (id, values) = p.record(no, line, long, 3)?;
                if index.insert(id, node_ids.len()).is_some() {
                    return Err(ImportError::DuplicateNodes {
                        path: path.to_path_buf(),
                        what: format!("node {id} is defined twice (line {})", no + 1),
                    });
                }
                node_ids.push(id);
                coords.push([values[0], values[1], values[2]]);
            }
        } else if t.starts_with("3C") {
            let long = block_format(line);
            cells = p.elements(long, &index)?;
        } else if t.starts_with("1PGM") {
            let v = t.split_whitespace().nth(1).unwrap_or("");
            modal_mass = Some(p.number(no, v, "generalized mass (1PGM)")?);
        } else if t.starts_with("100C") {
            let frequency = p.number(no, field(line, 12, 24), "the frequency of a 100CL header")?;
            let long = field(line, 73, 75).trim() != "0";
            let modal = field(line, 63, 73).trim().starts_with("MODAL");
            let Some((no4, head)) = p.lines.next() else {
                return Err(p.format(no, "a 100CL header without a result block"));
            };
            let name = field(head, 5, 13).trim().to_string();
            if !head.trim_start().starts_with("-4") {
                return Err(p.format(no4, "expected the -4 record after a 100CL header"));
            }
            let components: usize = field(head, 13, 18).trim().parse().unwrap_or(0);
            // Skip the -5 component descriptions.
            while p
                .lines
                .peek()
                .is_some_and(|(_, l)| l.trim_start().starts_with("-5"))
            {
                p.lines.next();
            }
            let is_disp = modal && name == "DISP";
            let mut displacement = vec![None; node_ids.len()];
            for (no, line) in p.records()? {
                if !is_disp {
                    continue;
                }
                let (id, values) = p.record(no, line, long, components.clamp(3, 6).min(3))?;
                let Some(&i) = index.get(&id) else {
                    return Err(p.format(
                        no,
                        &format!("displacement of node {id}, which the node block does not define"),
                    ));
                };
                if displacement[i].is_some() {
                    return Err(ImportError::DuplicateNodes {
                        path: path.to_path_buf(),
                        what: format!(
                            "node {id} has two displacements in mode {}",
                            modes.len() + 1
                        ),
                    });
                }
                displacement[i] = Some([values[0], values[1], values[2]]);
            }
            if is_disp {
                modes.push(RawMode {
                    frequency_hz: frequency,
                    modal_mass: modal_mass.take(),
                    displacement,
                });
            }
        }
    }
    if !seen_nodes {
        return Err(ImportError::Missing {
            path: path.to_path_buf(),
            what: "no node block (2C): not a CalculiX results file".into(),
        });
    }
    if modes.is_empty() {
        return Err(ImportError::Missing {
            path: path.to_path_buf(),
            what: "no mode shapes: no DISP result block of a *FREQUENCY step (add *NODE FILE with U to the step)".into(),
        });
    }
    Ok(MeshModes {
        path: path.to_path_buf(),
        node_ids,
        coords,
        cells,
        modes,
        point_scalars: Vec::new(),
    })
}

/// Columns `a..b` of `line` (empty past its end).
fn field(line: &str, a: usize, b: usize) -> &str {
    let b = b.min(line.len());
    line.get(a.min(b)..b).unwrap_or("")
}

/// The format flag at the end of a block header: 0 short (I5 numbers), 1 long (I10).
fn block_format(line: &str) -> bool {
    line.trim_end().ends_with('1')
}

struct Parser<'a, I: Iterator<Item = (usize, &'a str)>> {
    path: &'a Path,
    lines: std::iter::Peekable<I>,
}

impl<'a, I: Iterator<Item = (usize, &'a str)>> Parser<'a, I> {
    fn format(&self, no: usize, what: &str) -> ImportError {
        ImportError::Format {
            path: self.path.to_path_buf(),
            what: format!("line {}: {what}", no + 1),
        }
    }

    fn number(&self, no: usize, text: &str, what: &str) -> Result<f64> {
        let v: f64 = text
            .trim()
            .parse()
            .map_err(|_| self.format(no, &format!("{what}: {:?} is not a number", text.trim())))?;
        if !v.is_finite() {
            return Err(ImportError::NotFinite {
                path: self.path.to_path_buf(),
                what: format!("line {}: {what} ({})", no + 1, text.trim()),
            });
        }
        Ok(v)
    }

    /// The `-1` records of a block up to its `-3`.
    fn records(&mut self) -> Result<Vec<(usize, &'a str)>> {
        let mut out = Vec::new();
        loop {
            let Some((no, line)) = self.lines.next() else {
                return Err(ImportError::Format {
                    path: self.path.to_path_buf(),
                    what: "the file ends inside a block (no -3 record)".into(),
                });
            };
            let t = line.trim_start();
            if t.starts_with("-3") {
                return Ok(out);
            }
            if t.starts_with("-1") {
                out.push((no, line));
            } else if !t.starts_with("-2") && !t.starts_with("-5") && !t.is_empty() {
                return Err(self.format(no, "expected a -1 record or the block end -3"));
            }
        }
    }

    /// A `-1` record: number, then `n` E12.5 values.
    fn record(&self, no: usize, line: &str, long: bool, n: usize) -> Result<(u64, Vec<f64>)> {
        let width = if long { 10 } else { 5 };
        let id: u64 = field(line, 3, 3 + width)
            .trim()
            .parse()
            .map_err(|_| self.format(no, "a record without a node number"))?;
        let start = 3 + width;
        let values = (0..n)
            .map(|k| {
                let text = field(line, start + 12 * k, start + 12 * (k + 1));
                if text.trim().is_empty() {
                    return Err(self.format(no, &format!("node {id}: {} values expected", n)));
                }
                let v: f64 = text.trim().parse().map_err(|_| {
                    self.format(no, &format!("node {id}: {:?} is not a number", text.trim()))
                })?;
                if v.is_finite() {
                    Ok(v)
                } else {
                    Err(ImportError::NotFinite {
                        path: self.path.to_path_buf(),
                        what: format!("line {}: value {} of node {id}", no + 1, k + 1),
                    })
                }
            })
            .collect::<Result<_>>()?;
        Ok((id, values))
    }

    /// The element block: `-1` element header (number, type, group, material), `-2` node lines.
    fn elements(&mut self, long: bool, index: &HashMap<u64, usize>) -> Result<Vec<Cell>> {
        let width = if long { 10 } else { 5 };
        let mut cells = Vec::new();
        let mut current: Option<(usize, u32, Vec<u64>)> = None;
        loop {
            let Some((no, line)) = self.lines.next() else {
                return Err(self.format(0, "the file ends inside the element block"));
            };
            let t = line.trim_start();
            if t.starts_with("-3") {
                if let Some((no, t, ids)) = current.take() {
                    cells.push(self.cell(no, t, &ids, index)?);
                }
                return Ok(cells);
            } else if t.starts_with("-1") {
                if let Some((no, t, ids)) = current.take() {
                    cells.push(self.cell(no, t, &ids, index)?);
                }
                let ty: u32 = field(line, 3 + width, 8 + width)
                    .trim()
                    .parse()
                    .map_err(|_| self.format(no, "an element record without a type"))?;
                current = Some((no, ty, Vec::new()));
            } else if t.starts_with("-2") {
                let Some((_, _, ids)) = current.as_mut() else {
                    return Err(self.format(no, "element nodes before an element header"));
                };
                let mut k = 3;
                while k < line.len() {
                    let text = field(line, k, k + width).trim();
                    if !text.is_empty() {
                        ids.push(
                            text.parse()
                                .map_err(|_| self.format(no, "a bad element node number"))?,
                        );
                    }
                    k += width;
                }
            } else if !t.is_empty() {
                return Err(self.format(no, "expected an element record"));
            }
        }
    }

    fn cell(&self, no: usize, ty: u32, ids: &[u64], index: &HashMap<u64, usize>) -> Result<Cell> {
        let nodes = ids
            .iter()
            .map(|id| {
                index.get(id).copied().ok_or_else(|| {
                    self.format(no, &format!("element node {id} is not in the node block"))
                })
            })
            .collect::<Result<Vec<usize>>>()?;
        // frd element types (cgx): 1 he8, 2 pe6, 3 te4, 4 he20, 6 te10, 7 tr3, 8 tr6, 9 qu4, 10 qu8.
        let (kind, order): (CellKind, Option<Vec<usize>>) = match ty {
            1 => (CellKind::Hexahedron, None),
            2 => (CellKind::Wedge, None),
            3 => (CellKind::Tetra, None),
            // frd lists the 20-node brick's vertical-edge mid nodes before the top-face ones.
            4 => (
                CellKind::QuadraticHexahedron,
                Some((0..12).chain(16..20).chain(12..16).collect()),
            ),
            6 => (CellKind::QuadraticTetra, None),
            7 => (CellKind::Triangle, None),
            8 => (CellKind::QuadraticTriangle, None),
            9 => (CellKind::Quad, None),
            10 => (CellKind::QuadraticQuad, None),
            other => (CellKind::Other(other.min(255) as u8), None),
        };
        if let Some(n) = kind.node_count() {
            if nodes.len() != n {
                return Err(self.format(
                    no,
                    &format!(
                        "element of type {ty} with {} nodes, {n} expected",
                        nodes.len()
                    ),
                ));
            }
        }
        let nodes = match order {
            Some(order) => order.iter().map(|&i| nodes[i]).collect(),
            None => nodes,
        };
        Ok(Cell { kind, nodes })
    }
}
