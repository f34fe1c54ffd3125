//! Named node sets of a CalculiX/Abaqus input deck (`*NSET, NSET=NAME` with node numbers, or
//! `GENERATE` with first, last, increment), to choose the candidate surface by name.

use crate::error::{ImportError, Result};
use std::path::Path;

/// The node numbers of set `name` (case-insensitive, as CalculiX treats names) in deck `path`.
/// Several `*NSET` cards of one name add up; nested set names inside a set are resolved.
pub fn read_node_set(path: &Path, name: &str) -> Result<Vec<u64>> {
    let text = std::fs::read_to_string(path).map_err(|source| ImportError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    parse_node_set(path, &text, name, 0)
}

fn parse_node_set(path: &Path, text: &str, name: &str, depth: usize) -> Result<Vec<u64>> {
    let want = name.trim().to_ascii_uppercase();
    let mut ids = Vec::new();
    let mut found = false;
    let mut active: Option<bool> = None; // Some(generate) while inside the wanted set
    for (no, line) in text.lines().enumerate() {
        let t = line.trim();
        if t.starts_with("**") || t.is_empty() {
            continue;
        }
        if t.starts_with('*') {
            active = None;
            let upper = t.to_ascii_uppercase();
            if upper.starts_with("*NSET") {
                let params: Vec<String> = upper.split(',').map(|p| p.trim().to_string()).collect();
                let set = params
                    .iter()
                    .find_map(|p| p.strip_prefix("NSET=").map(|s| s.trim().to_string()));
                if set.as_deref() == Some(want.as_str()) {
                    found = true;
                    active = Some(params.iter().any(|p| p == "GENERATE"));
                }
            }
            continue;
        }
        let Some(generate) = active else { continue };
        let tokens: Vec<&str> = t
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .collect();
        let bad = |tok: &str| ImportError::Format {
            path: path.to_path_buf(),
            what: format!(
                "line {}: {tok:?} in *NSET {name} is not a node number",
                no + 1
            ),
        };
        if generate {
            let n: Vec<u64> = tokens
                .iter()
                .map(|s| s.parse().map_err(|_| bad(s)))
                .collect::<Result<_>>()?;
            let (a, b, step) = match n[..] {
                [a, b] => (a, b, 1),
                [a, b, s] if s > 0 => (a, b, s),
                _ => return Err(bad(t)),
            };
            ids.extend((a..=b).step_by(step as usize));
        } else {
            for tok in tokens {
                match tok.parse::<u64>() {
                    Ok(id) => ids.push(id),
                    Err(_) if depth < 8 && tok.chars().next().is_some_and(char::is_alphabetic) => {
                        ids.extend(parse_node_set(path, text, tok, depth + 1)?)
                    }
                    Err(_) => return Err(bad(tok)),
                }
            }
        }
    }
    if !found {
        return Err(ImportError::Missing {
            path: path.to_path_buf(),
            what: format!("no *NSET, NSET={name} in the deck"),
        });
    }
    ids.sort_unstable();
    ids.dedup();
    Ok(ids)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sets_by_list_generate_and_name() {
        let deck = "*NODE\n1,0,0,0\n*NSET, NSET=Top\n1, 2,\n3\n*nset,nset=TOP,generate\n10,14,2\n\
                    *NSET,NSET=BOTH\nTOP, 20\n*STEP\n";
        let p = Path::new("deck.inp");
        assert_eq!(
            parse_node_set(p, deck, "top", 0).unwrap(),
            vec![1, 2, 3, 10, 12, 14]
        );
        assert_eq!(
            parse_node_set(p, deck, "BOTH", 0).unwrap(),
            vec![1, 2, 3, 10, 12, 14, 20]
        );
        let e = parse_node_set(p, deck, "NOPE", 0).unwrap_err().to_string();
        assert!(e.contains("no *NSET, NSET=NOPE"), "{e}");
    }
}
