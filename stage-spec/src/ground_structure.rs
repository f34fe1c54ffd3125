//! The rib ground structure (`[geometry.layout.ground_structure]`): candidate rib lines on a
//! grid under the plate, each line (or mirror pair of lines) with its own height and width
//! variable. A candidate whose height reaches 0 is absent from the solid, so an optimizer over
//! the heights chooses which ribs exist.
//!
//! The generator only writes variables and ribs into the layout (before it is compiled): the
//! generated layout passes exactly the checks of a hand-written one.

use crate::layout::{Along, Dim, LayoutSpec, RibSpec, VariableSpec, MAX_RIBS};
use anyhow::{bail, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// `[geometry.layout.ground_structure]`.
///
/// Candidate ribs along y stand at x = 0, +-p, +-2p, ... (p = `pitch_mm[0]`); candidate ribs
/// along x at y = 0, +-q, ... (q = `pitch_mm[1]`); only centres at least `margin_mm` inside the plate's
/// edges (the perimeter rib is the user's). Every candidate runs edge to edge. Variables, per
/// line (`mirror = false`) or per mirror pair (`mirror = true`, the default):
/// `gx<c>_h`, `gx<c>_w` (height and width of the rib along y at x = +-c mm) and `gy<c>_h`,
/// `gy<c>_w` (the rib along x at y = +-c mm); `c` is written without sign, a decimal point as
/// `p` (`gx17p5_h`); without mirroring a negative position gets an `m` (`gxm20_h` at x = -20).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroundStructureSpec {
    /// Spacing of the candidate lines [along x, along y], mm.
    pub pitch_mm: [f64; 2],
    /// Least distance of a candidate's centre plane from the plate's edges, mm.
    pub margin_mm: f64,
    /// Every candidate's height variable: initial value and bounds (lower bound 0: it may vanish).
    pub height_mm: VariableSpec,
    /// Every candidate's width variable.
    pub width_mm: VariableSpec,
    /// One height and one width variable per mirror pair x <-> -x, y <-> -y (the instance stays
    /// doubly symmetric, so the quarter model applies).
    #[serde(default = "mirror_default")]
    pub mirror: bool,
    /// Initial values of single generated variables by name (`gx30_h = 0`), overriding
    /// `height_mm.value` / `width_mm.value`: a design (an optimum) written back into the spec.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub values: BTreeMap<String, f64>,
}

fn mirror_default() -> bool {
    true
}

const KEY: &str = "geometry.layout.ground_structure";

/// A candidate line: which way it runs, its centre, the name stem of its variables.
struct Candidate {
    along: Along,
    centre_mm: f64,
    stem: String,
}

impl GroundStructureSpec {
    /// `layout` with the ground structure's variables and ribs added (its own ribs first, then
    /// the candidates along y by x, then along x by y); the smallest plate side over the bounds
    /// places the candidates.
    pub(crate) fn generate(
        &self,
        layout: &LayoutSpec,
        smallest_half_mm: [f64; 2],
    ) -> Result<LayoutSpec> {
        self.validate()?;
        let candidates = self.candidates(smallest_half_mm)?;
        let mut out = layout.clone();
        out.ground_structure = None;
        let total = out.ribs.len() + candidates.len();
        if total > MAX_RIBS {
            bail!(
                "{KEY}: {} candidate ribs and the {} written ones make {total}, above the limit \
                 of {MAX_RIBS} ribs; raise pitch_mm or margin_mm",
                candidates.len(),
                layout.ribs.len()
            );
        }
        let mut generated = BTreeMap::new();
        for c in &candidates {
            for (suffix, v) in [("_h", &self.height_mm), ("_w", &self.width_mm)] {
                let name = format!("{}{suffix}", c.stem);
                if layout.variables.contains_key(&name) {
                    bail!(
                        "{KEY}: the generated variable {name} is also in \
                         [geometry.layout.variables]; rename yours (the ground structure names \
                         its variables gx<position>_h/_w and gy<position>_h/_w)"
                    );
                }
                let mut v = v.clone();
                if let Some(&value) = self.values.get(&name) {
                    v.value = value;
                }
                generated.insert(name, v);
            }
            out.ribs.push(RibSpec {
                along: c.along,
                centre_mm: Dim::Number(c.centre_mm),
                width_mm: Dim::Expr(format!("{}_w", c.stem)),
                height_mm: Dim::Expr(format!("{}_h", c.stem)),
                extent_mm: None,
            });
        }
        if let Some(unknown) = self.values.keys().find(|n| !generated.contains_key(*n)) {
            bail!(
                "{KEY}.values.{unknown} is not a generated variable (these are: {})",
                generated.keys().cloned().collect::<Vec<_>>().join(", ")
            );
        }
        out.variables.extend(generated);
        Ok(out)
    }

    fn validate(&self) -> Result<()> {
        for (a, &p) in self.pitch_mm.iter().enumerate() {
            if !(p.is_finite() && p > 0.0) {
                bail!("{KEY}.pitch_mm[{a}] = {p} must be a positive number of mm");
            }
        }
        let m = self.margin_mm;
        if !(m.is_finite() && m >= 0.0) {
            bail!("{KEY}.margin_mm = {m} must be >= 0 mm");
        }
        for (what, v) in [("height_mm", &self.height_mm), ("width_mm", &self.width_mm)] {
            let [lo, hi] = v.bounds;
            if !(lo.is_finite() && hi.is_finite() && v.value.is_finite()) || lo > hi {
                bail!(
                    "{KEY}.{what}: value {} and bounds [{lo}, {hi}] must be finite, lower <= upper",
                    v.value
                );
            }
            if v.value < lo || v.value > hi {
                bail!(
                    "{KEY}.{what}.value = {} is outside its bounds [{lo}, {hi}]",
                    v.value
                );
            }
        }
        let [h_lo, _] = self.height_mm.bounds;
        if h_lo < 0.0 {
            bail!(
                "{KEY}.height_mm.bounds = [{h_lo}, ..]: a rib height cannot go below 0 (0: the \
                 candidate is absent)"
            );
        }
        let [w_lo, w_hi] = self.width_mm.bounds;
        if w_lo <= 0.0 {
            bail!("{KEY}.width_mm.bounds = [{w_lo}, ..]: a rib width must stay > 0 (a wall of at least 1 mm is the usual manufacturing bound)");
        }
        if 0.5 * w_hi > m {
            bail!(
                "{KEY}.margin_mm = {m} is less than half the widest candidate (width_mm.bounds \
                 upper {w_hi} mm): an outer candidate's face would leave the plate; raise \
                 margin_mm to at least {} or lower the width bound",
                0.5 * w_hi
            );
        }
        Ok(())
    }

    /// The candidate lines inside the margin of a plate of half sides `half_mm`.
    fn candidates(&self, half_mm: [f64; 2]) -> Result<Vec<Candidate>> {
        let mut out = Vec::new();
        for (axis, along, prefix) in [(0, Along::Y, "gx"), (1, Along::X, "gy")] {
            let reach = half_mm[axis] - self.margin_mm;
            if reach < 0.0 {
                bail!(
                    "{KEY}.margin_mm = {} is more than half the plate's side along {} ({} mm): \
                     no candidate fits",
                    self.margin_mm,
                    ["x", "y"][axis],
                    half_mm[axis]
                );
            }
            let pitch = self.pitch_mm[axis];
            let n = (reach / pitch + 1e-9).floor() as i64;
            for k in -n..=n {
                let centre_mm = k as f64 * pitch;
                let tag = position_tag(centre_mm.abs());
                let stem = if self.mirror || k >= 0 {
                    format!("{prefix}{tag}")
                } else {
                    format!("{prefix}m{tag}")
                };
                out.push(Candidate {
                    along,
                    centre_mm,
                    stem,
                });
            }
        }
        Ok(out)
    }
}

/// A position in mm as a name part: `20`, `17p5`.
fn position_tag(mm: f64) -> String {
    let text = format!("{}", (mm * 1e6).round() / 1e6);
    text.replace('.', "p")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::layout::Layout;
    use crate::Material;

    fn structure() -> Material {
        Material {
            name: "al".into(),
            e_pa: 68.9e9,
            nu: 0.33,
            rho_kg_m3: 2700.0,
        }
    }

    /// The case-1 plate with t_b, the perimeter rib (w_e, h_e) and a ground structure.
    fn case1(ground: &str) -> String {
        format!(
            r#"
            plate = {{ size_mm = [300, 300], thickness_mm = "t_b" }}
            [variables]
            t_b = {{ value = 2, bounds = [1, 12] }}
            w_e = {{ value = 2, bounds = [1, 10] }}
            h_e = {{ value = 15, bounds = [1, 60] }}
            [[ribs]]
            along = "y"
            centre_mm = "-(150 - 0.5*w_e)"
            width_mm = "w_e"
            height_mm = "h_e"
            [[ribs]]
            along = "y"
            centre_mm = "150 - 0.5*w_e"
            width_mm = "w_e"
            height_mm = "h_e"
            [ground_structure]
            {ground}
            "#
        )
    }

    const GROUND: &str = r#"
        pitch_mm = [15, 15]
        margin_mm = 15
        height_mm = { value = 8, bounds = [0, 40] }
        width_mm = { value = 3, bounds = [1, 10] }
    "#;

    fn compile(text: &str) -> Result<Layout> {
        let spec: LayoutSpec = toml::from_str(text)?;
        spec.compile(&structure())
    }

    fn error(text: &str) -> String {
        format!("{:#}", compile(text).unwrap_err())
    }

    #[test]
    fn positions_become_name_parts() {
        assert_eq!(position_tag(20.0), "20");
        assert_eq!(position_tag(17.5), "17p5");
        assert_eq!(position_tag(0.0), "0");
        assert_eq!(position_tag(3.0 * 0.1 * 100.0), "30");
    }

    #[test]
    fn mirror_pairs_share_one_height_and_one_width() {
        let l = compile(&case1(GROUND)).unwrap();
        // Centres 0, +-15, ..., +-135 (150 - 15) both ways: 10 pairs each way, 2 variables each.
        assert_eq!(l.names.len(), 3 + 2 * 2 * 10);
        for stem in ["gx0", "gx15", "gx135", "gy0", "gy75", "gy135"] {
            for suffix in ["_h", "_w"] {
                assert!(l.names.contains(&format!("{stem}{suffix}")), "{stem}");
            }
        }
        assert!(!l.names.iter().any(|n| n.starts_with("gx150")));
        // The two perimeter ribs, then 19 candidates along y and 19 along x.
        assert_eq!(l.ribs.len(), 2 + 2 * 19);
        let gx15_h = l.names.iter().position(|n| n == "gx15_h").unwrap();
        let at = |c: f64| {
            l.ribs
                .iter()
                .find(|r| r.plane == crate::layout::RibPlane::X && r.centre.constant_mm == c)
                .unwrap()
        };
        // x = -15 and x = +15 are one pair: the same height variable.
        assert_eq!(at(-15.0).height.terms, vec![(gx15_h, 1.0)]);
        assert_eq!(at(15.0).height.terms, vec![(gx15_h, 1.0)]);
        assert_eq!(l.initial_mm[gx15_h], 8.0);
        assert_eq!(l.bounds_mm[gx15_h], [0.0, 40.0]);
    }

    #[test]
    fn without_mirroring_every_line_has_its_own_variables() {
        let l = compile(&case1(&format!("{GROUND}\nmirror = false"))).unwrap();
        assert_eq!(l.names.len(), 3 + 2 * 2 * 19);
        assert!(l.names.contains(&"gxm15_h".to_string()));
        assert!(l.names.contains(&"gy135_w".to_string()));
        assert!(l.names.contains(&"gym135_w".to_string()));
    }

    #[test]
    fn single_initial_values_can_be_written_by_name() {
        let text = case1(&format!("{GROUND}\nvalues = {{ gx30_h = 0, gy0_w = 2.5 }}"));
        let l = compile(&text).unwrap();
        let value = |n: &str| l.initial_mm[l.names.iter().position(|m| m == n).unwrap()];
        assert_eq!(
            (value("gx30_h"), value("gy0_w"), value("gx45_h")),
            (0.0, 2.5, 8.0)
        );
        let err = error(&text.replace("gx30_h = 0", "gx31_h = 0"));
        assert!(
            err.contains("values.gx31_h is not a generated variable"),
            "{err}"
        );
        let err = error(&text.replace("gx30_h = 0", "gx30_h = 50"));
        assert!(
            err.contains("gx30_h = 50") && err.contains("bounds"),
            "{err}"
        );
    }

    #[test]
    fn the_expanded_layout_is_the_hand_written_one() {
        let spec: LayoutSpec = toml::from_str(&case1(GROUND)).unwrap();
        let expanded = spec.expanded().unwrap();
        assert!(expanded.ground_structure.is_none());
        // Written out and read back, it compiles to the same layout.
        let text = toml::to_string(&expanded).unwrap();
        let again: LayoutSpec = toml::from_str(&text).unwrap();
        assert_eq!(
            again.compile(&structure()).unwrap(),
            spec.compile(&structure()).unwrap()
        );
    }

    #[test]
    fn bad_ground_structures_are_refused_with_what_to_change() {
        let clash = case1(GROUND).replace(
            "h_e = {",
            "gx30_h = { value = 1, bounds = [0, 2] }\n h_e = {",
        );
        let err = error(&clash);
        assert!(err.contains("gx30_h") && err.contains("rename"), "{err}");
        let err = error(&case1(&GROUND.replace("[15, 15]", "[0, 15]")));
        assert!(err.contains("pitch_mm[0] = 0"), "{err}");
        let err = error(&case1(&GROUND.replace("margin_mm = 15", "margin_mm = 4")));
        assert!(
            err.contains("margin_mm = 4") && err.contains("at least 5"),
            "{err}"
        );
        let err = error(&case1(&GROUND.replace("margin_mm = 15", "margin_mm = 151")));
        assert!(err.contains("no candidate fits"), "{err}");
        let err = error(&case1(
            &GROUND.replace("bounds = [0, 40]", "bounds = [-1, 40]"),
        ));
        assert!(err.contains("below 0"), "{err}");
        let err = error(&case1(
            &GROUND.replace("bounds = [1, 10]", "bounds = [0, 10]"),
        ));
        assert!(err.contains("width must stay > 0"), "{err}");
        let err = error(&case1(&GROUND.replace("[15, 15]", "[1, 1]")));
        assert!(err.contains("above the limit of 300 ribs"), "{err}");
    }

    #[test]
    fn a_written_rib_may_reach_height_zero_but_not_below() {
        let rib = "[[ribs]]\nalong = \"x\"\ncentre_mm = 0\nwidth_mm = 2\nheight_mm = \"h_e - 1\"\n";
        let text = case1(GROUND).replace("[ground_structure]", &format!("{rib}[ground_structure]"));
        assert!(compile(&text).is_ok());
        let text = text.replace("\"h_e - 1\"", "\"h_e - 2\"");
        let err = error(&text);
        assert!(
            err.contains("ribs[2].height_mm = -2 + h_e")
                && err.contains("-1 mm")
                && err.contains("variables.h_e.bounds"),
            "{err}"
        );
    }
}
