//! The general stage description (`[geometry] family = "layout"`): a rectangular plate, any
//! number of straight ribs and attached blocks, every dimension a number or an affine expression
//! of named design variables with bounds, and linear constraints between the variables.
//!
//! [`LayoutSpec`] is the TOML schema (`[geometry.layout]`); [`Layout`] is its compiled form (the
//! expressions parsed to [`Affine`]s over the variables, checked over the whole bounds box). The
//! FE crate turns a [`Layout`] into the solid it meshes (`stage_fe::LayoutInstance`). The paper's
//! `grid` family is compiled into the same [`Layout`] ([`Layout::grid`]), so both families share
//! one pipeline.

pub use crate::affine::{Affine, ExprError};
pub use crate::ground_structure::GroundStructureSpec;

use crate::spec::{Material, Spec, THETA_NAMES};
use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which way a rib's centre plane faces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RibPlane {
    /// Centre plane x = centre: a wall running along y.
    X,
    /// Centre plane y = centre: a wall running along x.
    Y,
}

impl RibPlane {
    /// The axis across the rib (0 = x, 1 = y).
    pub fn across_axis(self) -> usize {
        match self {
            RibPlane::X => 0,
            RibPlane::Y => 1,
        }
    }
}

/// `[geometry.layout]`: the stage as plate, ribs and blocks over named variables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayoutSpec {
    pub plate: PlateSpec,
    /// The design variables by name (mm), in name order.
    #[serde(default)]
    pub variables: BTreeMap<String, VariableSpec>,
    /// Linear constraints between the variables, `"w_1 <= h_1"`, `"a + b >= 20"`.
    #[serde(default)]
    pub constraints: Vec<String>,
    #[serde(default)]
    pub ribs: Vec<RibSpec>,
    #[serde(default)]
    pub blocks: Vec<BlockSpec>,
    /// Block materials by name; a block without `material` is of the spec's `[material]`.
    #[serde(default)]
    pub materials: BTreeMap<String, Material>,
    /// Candidate ribs on a grid, each line its own height and width variable (generated into
    /// `variables` and `ribs` before compiling; see [`LayoutSpec::expanded`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ground_structure: Option<GroundStructureSpec>,
}

/// `[geometry.layout.plate]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlateSpec {
    /// Side lengths along x and y (the plate is centred on the origin).
    pub size_mm: [Dim; 2],
    pub thickness_mm: Dim,
}

/// One design variable: its initial value and [lower, upper] bounds, mm.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariableSpec {
    pub value: f64,
    pub bounds: [f64; 2],
}

/// Which way a rib runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Along {
    X,
    Y,
}

/// `[[geometry.layout.ribs]]`: a straight wall under the plate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RibSpec {
    /// The direction the rib runs: "y" is a wall whose centre plane is x = centre.
    pub along: Along,
    /// Position of the centre plane across the rib.
    pub centre_mm: Dim,
    pub width_mm: Dim,
    /// Height below the plate.
    pub height_mm: Dim,
    /// [start, end] along the rib; absent: edge to edge.
    #[serde(default)]
    pub extent_mm: Option<[Dim; 2]>,
}

/// `[[geometry.layout.blocks]]`: a box glued under the plate (magnet array, mount, mirror block).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockSpec {
    /// Centre of the footprint (x, y).
    pub centre_mm: [Dim; 2],
    /// Footprint (x, y) and thickness below the plate (z).
    pub size_mm: [Dim; 3],
    /// A name in `[geometry.layout.materials]`; absent: the spec's `[material]`.
    #[serde(default)]
    pub material: Option<String>,
    /// Whether the levitation/actuation force acts at the block's centre (placement's
    /// `actuators_at_magnets`).
    #[serde(default)]
    pub actuator: bool,
}

/// A dimension: a number (mm) or an affine expression of the variables (`"-s"`, `"h_r + 2"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Dim {
    Number(f64),
    Expr(String),
}

impl Dim {
    fn compile(&self, names: &[String], key: &str) -> Result<Affine> {
        match self {
            Dim::Number(v) if v.is_finite() => Ok(Affine::constant(*v)),
            Dim::Number(v) => bail!("{key} = {v} is not a finite number"),
            Dim::Expr(text) => {
                Affine::parse(text, names).with_context(|| format!("{key} = \"{text}\""))
            }
        }
    }
}

/// A rib's dimensions over the variables.
#[derive(Debug, Clone, PartialEq)]
pub struct RibDims {
    pub plane: RibPlane,
    pub centre: Affine,
    pub width: Affine,
    pub height: Affine,
    pub extent: Option<[Affine; 2]>,
}

/// A block's dimensions over the variables: footprint corners and thickness.
#[derive(Debug, Clone, PartialEq)]
pub struct BlockDims {
    pub min: [Affine; 2],
    pub max: [Affine; 2],
    pub height: Affine,
    pub material: Material,
    pub actuator: bool,
}

/// `lhs <= 0`, with the text the user wrote.
#[derive(Debug, Clone, PartialEq)]
pub struct LinearConstraint {
    pub text: String,
    pub lhs: Affine,
}

/// A compiled stage description: every dimension an [`Affine`] of the variables.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    pub names: Vec<String>,
    pub bounds_mm: Vec<[f64; 2]>,
    pub initial_mm: Vec<f64>,
    pub constraints: Vec<LinearConstraint>,
    pub plate: [Affine; 2],
    pub thickness: Affine,
    pub ribs: Vec<RibDims>,
    pub blocks: Vec<BlockDims>,
    /// Plate and rib material.
    pub material: Material,
}

/// Most ribs and blocks a layout may have (the mesher's feature labels).
pub const MAX_RIBS: usize = 300;
pub const MAX_BLOCKS: usize = 1000;

impl LayoutSpec {
    /// Compiles the expressions over the variables and checks the description (see
    /// [`Layout::check_description`]); `material` is the spec's plate and rib material.
    pub fn compile(&self, material: &Material) -> Result<Layout> {
        if self.ground_structure.is_some() {
            return self.expanded()?.compile(material);
        }
        let names: Vec<String> = self.variables.keys().cloned().collect();
        for (name, v) in &self.variables {
            check_variable(name, v)?;
        }
        let key = "geometry.layout";
        let dim = |d: &Dim, k: String| d.compile(&names, &k);
        let plate = [
            dim(&self.plate.size_mm[0], format!("{key}.plate.size_mm[0]"))?,
            dim(&self.plate.size_mm[1], format!("{key}.plate.size_mm[1]"))?,
        ];
        let thickness = dim(
            &self.plate.thickness_mm,
            format!("{key}.plate.thickness_mm"),
        )?;
        if self.ribs.len() > MAX_RIBS || self.blocks.len() > MAX_BLOCKS {
            bail!("{key}: at most {MAX_RIBS} ribs and {MAX_BLOCKS} blocks");
        }
        let ribs = self
            .ribs
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let k = format!("{key}.ribs[{i}]");
                Ok(RibDims {
                    plane: match r.along {
                        Along::Y => RibPlane::X,
                        Along::X => RibPlane::Y,
                    },
                    centre: dim(&r.centre_mm, format!("{k}.centre_mm"))?,
                    width: dim(&r.width_mm, format!("{k}.width_mm"))?,
                    height: dim(&r.height_mm, format!("{k}.height_mm"))?,
                    extent: match &r.extent_mm {
                        None => None,
                        Some([a, b]) => Some([
                            dim(a, format!("{k}.extent_mm[0]"))?,
                            dim(b, format!("{k}.extent_mm[1]"))?,
                        ]),
                    },
                })
            })
            .collect::<Result<Vec<_>>>()?;
        for (name, m) in &self.materials {
            m.validate(&format!("{key}.materials.{name}"))?;
        }
        let blocks = self
            .blocks
            .iter()
            .enumerate()
            .map(|(i, b)| self.compile_block(i, b, &names, material))
            .collect::<Result<Vec<_>>>()?;
        let constraints = self
            .constraints
            .iter()
            .enumerate()
            .map(|(i, text)| {
                parse_constraint(text, &names)
                    .with_context(|| format!("{key}.constraints[{i}] = \"{text}\""))
            })
            .collect::<Result<Vec<_>>>()?;
        let layout = Layout {
            bounds_mm: self.variables.values().map(|v| v.bounds).collect(),
            initial_mm: self.variables.values().map(|v| v.value).collect(),
            names,
            constraints,
            plate,
            thickness,
            ribs,
            blocks,
            material: material.clone(),
        };
        layout.check_description()?;
        layout
            .check(&layout.initial_mm)
            .context("geometry.layout.variables (the initial design)")?;
        Ok(layout)
    }

    /// The layout with its ground structure generated into plain variables and ribs (itself
    /// when it has none): what [`LayoutSpec::compile`] compiles, and a spec a user can edit
    /// line by line.
    pub fn expanded(&self) -> Result<LayoutSpec> {
        let Some(ground) = &self.ground_structure else {
            return Ok(self.clone());
        };
        for (name, v) in &self.variables {
            check_variable(name, v)?;
        }
        let names: Vec<String> = self.variables.keys().cloned().collect();
        let bounds: Vec<[f64; 2]> = self.variables.values().map(|v| v.bounds).collect();
        let mut half_mm = [0.0; 2];
        for (a, d) in self.plate.size_mm.iter().enumerate() {
            let side = d.compile(&names, &format!("geometry.layout.plate.size_mm[{a}]"))?;
            half_mm[a] = 0.5 * side.range_mm(&bounds)[0];
        }
        ground.generate(self, half_mm)
    }

    fn compile_block(
        &self,
        i: usize,
        b: &BlockSpec,
        names: &[String],
        structure: &Material,
    ) -> Result<BlockDims> {
        let k = format!("geometry.layout.blocks[{i}]");
        let dim = |d: &Dim, s: String| d.compile(names, &s);
        let centre = [
            dim(&b.centre_mm[0], format!("{k}.centre_mm[0]"))?,
            dim(&b.centre_mm[1], format!("{k}.centre_mm[1]"))?,
        ];
        let size: Vec<Affine> = (0..3)
            .map(|a| dim(&b.size_mm[a], format!("{k}.size_mm[{a}]")))
            .collect::<Result<_>>()?;
        let material = match &b.material {
            None => structure.clone(),
            Some(name) => {
                let mut m = self.materials.get(name).cloned().with_context(|| {
                    format!(
                        "{k}.material = \"{name}\" is not in [geometry.layout.materials] (there: {})",
                        self.materials.keys().cloned().collect::<Vec<_>>().join(", ")
                    )
                })?;
                if m.name.is_empty() {
                    m.name = name.clone();
                }
                m
            }
        };
        Ok(BlockDims {
            min: std::array::from_fn(|a| centre[a].plus(-0.5, &size[a])),
            max: std::array::from_fn(|a| centre[a].plus(0.5, &size[a])),
            height: size[2].clone(),
            material,
            actuator: b.actuator,
        })
    }
}

fn check_variable(name: &str, v: &VariableSpec) -> Result<()> {
    let key = format!("geometry.layout.variables.{name}");
    let ok_name = name
        .chars()
        .next()
        .is_some_and(|c| c.is_alphabetic() || c == '_')
        && name.chars().all(|c| c.is_alphanumeric() || c == '_');
    if !ok_name {
        bail!("{key}: a variable name is letters, digits and '_', not starting with a digit");
    }
    let [lo, hi] = v.bounds;
    if !(lo.is_finite() && hi.is_finite() && v.value.is_finite()) {
        bail!(
            "{key}: value {} and bounds [{lo}, {hi}] must be finite",
            v.value
        );
    }
    if lo > hi {
        bail!("{key}.bounds = [{lo}, {hi}] is inverted (lower > upper)");
    }
    Ok(())
}

/// `"a <= b"` or `"a >= b"` as `lhs <= 0`.
fn parse_constraint(text: &str, names: &[String]) -> Result<LinearConstraint> {
    let (parts, flip) = if let Some(p) = text.split_once("<=") {
        (p, false)
    } else if let Some(p) = text.split_once(">=") {
        (p, true)
    } else {
        bail!("a constraint is 'expression <= expression' or 'expression >= expression'");
    };
    let a = Affine::parse(parts.0, names)?;
    let b = Affine::parse(parts.1, names)?;
    let lhs = if flip {
        b.plus(-1.0, &a)
    } else {
        a.plus(-1.0, &b)
    };
    Ok(LinearConstraint {
        text: text.trim().to_string(),
        lhs,
    })
}

/// Tolerance of the bound and constraint checks, mm.
const CHECK_TOL_MM: f64 = 1e-9;

/// A rib whose height is at most this (mm) is absent from the instantiated solid: no elements,
/// no feature lines (a ground structure's candidate line at its lower bound 0). It is the
/// mesher's merge tolerance of feature lines (1e-9 m): a lower rib bottom would merge with the
/// plate bottom and leave the rib's side lines without elements.
pub const VANISHED_RIB_MM: f64 = 1e-6;

impl Layout {
    /// The paper's `grid` family: a square plate, a perimeter rib of width w_e, inner ribs of width
    /// w_i at 0 and +-s both ways, one rib height h_r, and (with `[magnets]`) four corner blocks
    /// flush with the plate edges; the variables are theta_p's, named as in `THETA_NAMES`.
    pub fn grid(spec: &Spec) -> Layout {
        let g = &spec.geometry;
        let var = |name: &str| {
            Affine::variable(
                THETA_NAMES
                    .iter()
                    .position(|n| *n == name)
                    .expect("a theta name"),
            )
        };
        let half = 0.5 * g.plate_side_mm;
        let perimeter = Affine::constant(half).plus(-0.5, &var("w_e_mm"));
        let mut ribs = Vec::new();
        for plane in [RibPlane::X, RibPlane::Y] {
            for (centre, width) in [
                (perimeter.scaled(-1.0), var("w_e_mm")),
                (var("s_mm").scaled(-1.0), var("w_i_mm")),
                (Affine::constant(0.0), var("w_i_mm")),
                (var("s_mm"), var("w_i_mm")),
                (perimeter.clone(), var("w_e_mm")),
            ] {
                ribs.push(RibDims {
                    plane,
                    centre,
                    width,
                    height: var("h_r_mm"),
                    extent: None,
                });
            }
        }
        let blocks = match &spec.magnets {
            None => Vec::new(),
            Some(m) => {
                let [ax, ay, h] = m.size_mm;
                [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
                    .iter()
                    .map(|&(sx, sy): &(f64, f64)| {
                        let span = |s: f64, a: f64| {
                            let ends = [s * half, s * (half - a)];
                            [ends[0].min(ends[1]), ends[0].max(ends[1])].map(Affine::constant)
                        };
                        let [x0, x1] = span(sx, ax);
                        let [y0, y1] = span(sy, ay);
                        BlockDims {
                            min: [x0, y0],
                            max: [x1, y1],
                            height: Affine::constant(h),
                            material: m.material.clone(),
                            actuator: true,
                        }
                    })
                    .collect()
            }
        };
        Layout {
            names: THETA_NAMES.iter().map(|s| s.to_string()).collect(),
            bounds_mm: g.bounds.to_array().to_vec(),
            initial_mm: g.theta_p.to_array().to_vec(),
            constraints: Vec::new(),
            plate: [
                Affine::constant(g.plate_side_mm),
                Affine::constant(g.plate_side_mm),
            ],
            thickness: var("t_b_mm"),
            ribs,
            blocks,
            material: spec.material.clone(),
        }
    }

    /// The stage description of `spec`: its layout, or the grid family compiled.
    pub fn of_spec(spec: &Spec) -> Result<Layout> {
        match &spec.geometry.layout {
            Some(l) if spec.geometry.family == "layout" => l.compile(&spec.material),
            _ => Ok(Layout::grid(spec)),
        }
    }

    /// Checks `values_mm` against the bounds and the constraints; the error names the variable
    /// or the constraint and by how much it is violated.
    pub fn check(&self, values_mm: &[f64]) -> Result<()> {
        if values_mm.len() != self.names.len() {
            bail!(
                "the design has {} values, the layout {} variables ({})",
                values_mm.len(),
                self.names.len(),
                self.names.join(", ")
            );
        }
        for ((name, &v), &[lo, hi]) in self.names.iter().zip(values_mm).zip(&self.bounds_mm) {
            if !v.is_finite() {
                bail!("{name} = {v} is not a finite number");
            }
            let tol = CHECK_TOL_MM * (hi - lo).abs().max(1.0);
            if v < lo - tol || v > hi + tol {
                bail!("{name} = {v} mm is outside its bounds [{lo}, {hi}] mm");
            }
        }
        for c in &self.constraints {
            let excess = c.lhs.eval_mm(values_mm);
            if excess > CHECK_TOL_MM {
                bail!("constraint \"{}\" is violated by {excess} mm", c.text);
            }
        }
        Ok(())
    }

    /// Checks that every design inside the bounds is a stage: positive plate, thickness, rib
    /// widths, heights and block sizes, ribs and blocks on the plate. Exact for affine
    /// dimensions over the bounds' box (conservative where constraints cut the box).
    pub fn check_description(&self) -> Result<()> {
        let b = &self.bounds_mm;
        let key = "geometry.layout";
        let hint = |a: &Affine| -> String {
            let vars: Vec<String> = a
                .terms
                .iter()
                .map(|&(i, _)| format!("variables.{}.bounds", self.names[i]))
                .collect();
            if vars.is_empty() {
                String::new()
            } else {
                format!("; change {}", vars.join(" or "))
            }
        };
        let positive = |a: &Affine, what: String| -> Result<()> {
            let [lo, _] = a.range_mm(b);
            if lo <= 0.0 {
                bail!(
                    "{key}.{what} = {} can reach {lo} mm inside the bounds; it must stay > 0{}",
                    a.display(&self.names),
                    hint(a)
                );
            }
            Ok(())
        };
        positive(&self.plate[0], "plate.size_mm[0]".into())?;
        positive(&self.plate[1], "plate.size_mm[1]".into())?;
        positive(&self.thickness, "plate.thickness_mm".into())?;
        let half: [f64; 2] = std::array::from_fn(|a| 0.5 * self.plate[a].range_mm(b)[0]);
        // An expression that must stay within [-half, half] of axis `axis`.
        let on_plate = |a: &Affine, axis: usize, what: String| -> Result<()> {
            let [lo, hi] = a.range_mm(b);
            let h = half[axis];
            let name = ["x", "y"][axis];
            if hi > h + CHECK_TOL_MM || lo < -h - CHECK_TOL_MM {
                let (v, limit) = if hi > h + CHECK_TOL_MM {
                    (hi, h)
                } else {
                    (lo, -h)
                };
                bail!(
                    "{key}.{what} = {} reaches {name} = {v} mm inside the bounds, off the plate \
                     (its edge at {limit} mm){}",
                    a.display(&self.names),
                    hint(a)
                );
            }
            Ok(())
        };
        for (i, r) in self.ribs.iter().enumerate() {
            positive(&r.width, format!("ribs[{i}].width_mm"))?;
            // A rib may vanish (height 0 at a bound: absent from the solid), never go negative.
            let [lo, _] = r.height.range_mm(b);
            if lo < -VANISHED_RIB_MM {
                bail!(
                    "{key}.ribs[{i}].height_mm = {} can reach {lo} mm inside the bounds; it must \
                     stay >= 0 (0: the rib is absent){}",
                    r.height.display(&self.names),
                    hint(&r.height)
                );
            }
            let across = usize::from(r.plane == RibPlane::Y);
            for (k, side) in [(-0.5, "low"), (0.5, "high")] {
                on_plate(
                    &r.centre.plus(k, &r.width),
                    across,
                    format!("ribs[{i}] {side} face"),
                )?;
            }
            if let Some([s, e]) = &r.extent {
                on_plate(s, 1 - across, format!("ribs[{i}].extent_mm[0]"))?;
                on_plate(e, 1 - across, format!("ribs[{i}].extent_mm[1]"))?;
                positive(
                    &e.plus(-1.0, s),
                    format!("ribs[{i}] length (extent_mm[1] - extent_mm[0])"),
                )?;
            }
        }
        for (i, bl) in self.blocks.iter().enumerate() {
            positive(&bl.height, format!("blocks[{i}].size_mm[2]"))?;
            for a in 0..2 {
                positive(
                    &bl.max[a].plus(-1.0, &bl.min[a]),
                    format!("blocks[{i}].size_mm[{a}]"),
                )?;
                on_plate(&bl.min[a], a, format!("blocks[{i}] low edge"))?;
                on_plate(&bl.max[a], a, format!("blocks[{i}] high edge"))?;
            }
        }
        Ok(())
    }

    /// Is rib `rib` absent at `values_mm` (its height at most [`VANISHED_RIB_MM`])?
    pub fn rib_is_absent(&self, rib: usize, values_mm: &[f64]) -> bool {
        self.ribs[rib].height.eval_mm(values_mm) <= VANISHED_RIB_MM
    }

    /// The footprint [[x0, x1], [y0, y1]] (metres, whole-stage coordinates) rib `rib` has under
    /// the plate at `values_mm`, clipped to the plate: where it would grow from when its height
    /// leaves 0 (`stage_fe::ModalAnalysis::added_layer_rates`).
    pub fn rib_footprint_m(&self, rib: usize, values_mm: &[f64]) -> [[f64; 2]; 2] {
        let r = &self.ribs[rib];
        let v = values_mm;
        let half: [f64; 2] = std::array::from_fn(|a| 0.5 * self.plate[a].eval_m(v));
        let across = r.plane.across_axis();
        let (c, w) = (r.centre.eval_m(v), r.width.eval_m(v));
        let along = match &r.extent {
            None => [-half[1 - across], half[1 - across]],
            Some([s, e]) => [s.eval_m(v), e.eval_m(v)],
        };
        let mut out = [[0.0; 2]; 2];
        out[across] = [c - 0.5 * w, c + 0.5 * w];
        out[1 - across] = along;
        for a in 0..2 {
            out[a] = [out[a][0].max(-half[a]), out[a][1].min(half[a])];
        }
        out
    }

    /// The blocks' boxes at `values_mm` as (min, max) corners in metres, refused where two share
    /// volume (the FE solid takes each cell's material from one block).
    pub fn block_boxes_m(&self, values_mm: &[f64]) -> Result<Vec<([f64; 3], [f64; 3])>> {
        let v = values_mm;
        let t_b_m = self.thickness.eval_m(v);
        let boxes: Vec<([f64; 3], [f64; 3])> = self
            .blocks
            .iter()
            .map(|b| {
                let bottom = Affine::constant(0.0)
                    .plus(-1.0, &self.thickness)
                    .plus(-1.0, &b.height);
                (
                    [b.min[0].eval_m(v), b.min[1].eval_m(v), bottom.eval_m(v)],
                    [b.max[0].eval_m(v), b.max[1].eval_m(v), -t_b_m],
                )
            })
            .collect();
        let overlaps = |a: &([f64; 3], [f64; 3]), b: &([f64; 3], [f64; 3])| {
            (0..3).all(|i| a.0[i] < b.1[i] && b.0[i] < a.1[i])
        };
        for (i, a) in boxes.iter().enumerate() {
            if let Some(j) = boxes[i + 1..].iter().position(|b| overlaps(a, b)) {
                bail!(
                    "geometry.layout.blocks[{i}] and blocks[{}] overlap at this design; blocks \
                     must not share volume",
                    i + 1 + j
                );
            }
        }
        Ok(boxes)
    }
}

/// The checks of a `family = "layout"` spec: the layout compiles and instantiates at its initial
/// values, and the grid family's keys are absent.
pub(crate) fn validate_layout_spec(spec: &Spec) -> Result<()> {
    let g = &spec.geometry;
    let Some(layout) = &g.layout else {
        bail!("geometry.family = \"layout\" needs a [geometry.layout] table (plate, variables, ribs, blocks)");
    };
    if g.plate_side_mm != 0.0 || g.theta_p != Default::default() || g.bounds != Default::default() {
        bail!(
            "geometry.plate_side_mm, theta_p and bounds belong to the grid family; a layout's \
             plate is [geometry.layout.plate], its variables [geometry.layout.variables]"
        );
    }
    if spec.magnets.is_some() {
        bail!("[magnets] belongs to the grid family; a layout's magnets are [[geometry.layout.blocks]]");
    }
    let compiled = layout.compile(&spec.material)?;
    compiled.check(&compiled.initial_mm)?;
    compiled.block_boxes_m(&compiled.initial_mm)?;
    Ok(())
}

/// The plate's shortest side over the variables' bounds, mm (`None` when it does not compile).
pub(crate) fn smallest_plate_side_mm(layout: &LayoutSpec) -> Option<f64> {
    let names: Vec<String> = layout.variables.keys().cloned().collect();
    let bounds: Vec<[f64; 2]> = layout.variables.values().map(|v| v.bounds).collect();
    layout
        .plate
        .size_mm
        .iter()
        .map(|d| d.compile(&names, "").ok().map(|a| a.range_mm(&bounds)[0]))
        .try_fold(f64::INFINITY, |m, v| v.map(|v| m.min(v)))
}
