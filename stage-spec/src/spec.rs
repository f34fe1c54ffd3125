//! The stage spec (TOML): geometry family, design vector bounds, material, magnets, mesh density, and the later stages' settings.
//!
//! Every table rejects unknown keys (`deny_unknown_fields`) so a typo is an error naming the key, and
//! every value is range-checked after parsing with a message naming its key. Later stages add their
//! own optional sections (constraints, placement, control, sweep) as new `Option`/`default` fields of
//! [`Spec`], so the files written for this stage stay valid.

use anyhow::{bail, Context, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// A whole stage spec.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Spec {
    /// A short name for reports ("case1-proposed").
    #[serde(default)]
    pub name: String,
    pub geometry: GeometrySpec,
    pub material: Material,
    /// Corner magnet arrays (case 2); absent for a bare ribbed stage.
    #[serde(default)]
    pub magnets: Option<MagnetSpec>,
    #[serde(default)]
    pub mesh: MeshSpec,
    #[serde(default)]
    pub modes: ModesSpec,
    /// The geometry optimization's constraints and method (`[optimization]`, see `optimize`).
    #[serde(default)]
    pub optimization: Option<crate::settings::OptimizationSpec>,
    /// Actuator/sensor placement settings (`[placement]`, all keys optional).
    #[serde(default)]
    pub placement: crate::settings::PlacementSettings,
    /// Control design settings (`[control]`: target bandwidth, controller sample time).
    #[serde(default)]
    pub control: crate::settings::ControlSpec,
    /// The omega_high sweep (`[sweep]`, see `optimizer::sweep`): range, step and chain grid.
    #[serde(default)]
    pub sweep: Option<SweepSpec>,
}

/// The `[sweep]` table: omega_high from `from_hz` down to `to_hz` in `step_hz` steps, once per
/// chain of the grid `gammas` x `bandwidths_hz` (an empty list means the spec's own
/// placement.gamma / control.target_bandwidth_hz).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The first (highest) omega_high.
    pub from_hz: f64,
    /// The last (lowest) omega_high.
    pub to_hz: f64,
    /// The decrement; (from_hz - to_hz) / step_hz must be a whole number.
    pub step_hz: f64,
    /// Placement weights gamma, one chain each.
    #[serde(default)]
    pub gammas: Vec<f64>,
    /// Control target bandwidths, one chain each.
    #[serde(default)]
    pub bandwidths_hz: Vec<f64>,
}

impl SweepSpec {
    /// Range checks; the messages name the key.
    pub fn validate(&self) -> Result<()> {
        positive("sweep.from_hz", self.from_hz)?;
        positive("sweep.to_hz", self.to_hz)?;
        positive("sweep.step_hz", self.step_hz)?;
        if self.to_hz > self.from_hz {
            bail!(
                "sweep.to_hz = {} must not exceed sweep.from_hz = {} (the sweep runs from high to low)",
                self.to_hz,
                self.from_hz
            );
        }
        let steps = (self.from_hz - self.to_hz) / self.step_hz;
        if (steps - steps.round()).abs() > 1e-6 {
            bail!(
                "sweep.step_hz = {} does not divide sweep.from_hz - sweep.to_hz = {} into whole steps",
                self.step_hz,
                self.from_hz - self.to_hz
            );
        }
        for (i, &g) in self.gammas.iter().enumerate() {
            if !(g.is_finite() && g >= 0.0) {
                bail!("sweep.gammas[{i}] = {g} must be a finite number >= 0");
            }
        }
        for (i, &b) in self.bandwidths_hz.iter().enumerate() {
            positive(&format!("sweep.bandwidths_hz[{i}]"), b)?;
        }
        Ok(())
    }
}

/// The stage's geometry family and design vector.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometrySpec {
    /// "grid" (square plate, perimeter rib, inner ribs at 0 and +-s both ways; the keys below)
    /// or "layout" (any plate, ribs and blocks over named variables: `[geometry.layout]`).
    pub family: String,
    /// Side of the square base plate (grid).
    #[serde(default)]
    pub plate_side_mm: f64,
    /// The initial design (grid).
    #[serde(default)]
    pub theta_p: ThetaP,
    /// Lower and upper bound of every design variable (grid).
    #[serde(default)]
    pub bounds: ThetaBounds,
    /// The general stage description (layout).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub layout: Option<crate::layout::LayoutSpec>,
}

/// The design vector theta_p = [t_b, w_e, s, w_i, h_r] in mm (the paper's order).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThetaP {
    /// Base plate thickness.
    pub t_b_mm: f64,
    /// Perimeter (edge) rib width.
    pub w_e_mm: f64,
    /// Offset of the outer inner ribs from the centre lines (ribs at 0 and +-s).
    pub s_mm: f64,
    /// Inner rib width.
    pub w_i_mm: f64,
    /// Rib height below the plate.
    pub h_r_mm: f64,
}

/// Names of the design variables in the order of [`ThetaP::to_array`].
pub const THETA_NAMES: [&str; 5] = ["t_b_mm", "w_e_mm", "s_mm", "w_i_mm", "h_r_mm"];

impl ThetaP {
    pub fn from_array(v: [f64; 5]) -> Self {
        ThetaP {
            t_b_mm: v[0],
            w_e_mm: v[1],
            s_mm: v[2],
            w_i_mm: v[3],
            h_r_mm: v[4],
        }
    }

    pub fn to_array(&self) -> [f64; 5] {
        [
            self.t_b_mm,
            self.w_e_mm,
            self.s_mm,
            self.w_i_mm,
            self.h_r_mm,
        ]
    }

    /// Parses "t_b,w_e,s,w_i,h_r" (mm), as the CLI's `--theta` takes it.
    pub fn parse_csv(text: &str) -> Result<Self> {
        let values = text
            .split(',')
            .map(|p| {
                p.trim()
                    .parse::<f64>()
                    .with_context(|| format!("theta_p: '{p}' is not a number"))
            })
            .collect::<Result<Vec<f64>>>()?;
        let array: [f64; 5] = values.as_slice().try_into().map_err(|_| {
            anyhow::anyhow!(
                "theta_p needs 5 values (t_b, w_e, s, w_i, h_r in mm), got {}",
                values.len()
            )
        })?;
        Ok(Self::from_array(array))
    }
}

/// [lower, upper] bounds of every design variable, mm.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ThetaBounds {
    pub t_b_mm: [f64; 2],
    pub w_e_mm: [f64; 2],
    pub s_mm: [f64; 2],
    pub w_i_mm: [f64; 2],
    pub h_r_mm: [f64; 2],
}

impl ThetaBounds {
    /// Bounds in the order of [`ThetaP::to_array`].
    pub fn to_array(&self) -> [[f64; 2]; 5] {
        [
            self.t_b_mm,
            self.w_e_mm,
            self.s_mm,
            self.w_i_mm,
            self.h_r_mm,
        ]
    }

    pub fn lower(&self) -> [f64; 5] {
        self.to_array().map(|b| b[0])
    }

    pub fn upper(&self) -> [f64; 5] {
        self.to_array().map(|b| b[1])
    }

    /// Checks that `theta` is finite and inside the bounds; the error names the variable.
    /// Every stage that receives a design vector (CLI, optimizer, sweep) calls this.
    pub fn check(&self, theta: &ThetaP) -> Result<()> {
        for ((name, value), [lo, hi]) in THETA_NAMES
            .iter()
            .zip(theta.to_array())
            .zip(self.to_array())
        {
            if !value.is_finite() {
                bail!("theta_p.{name} = {value} is not a finite number");
            }
            let tol = 1e-9 * (hi - lo).abs().max(1.0);
            if value < lo - tol || value > hi + tol {
                bail!(
                    "theta_p.{name} = {value} mm is outside its bounds [{lo}, {hi}] mm \
                     (geometry.bounds.{name})"
                );
            }
        }
        Ok(())
    }
}

/// Isotropic linear-elastic material.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    #[serde(default)]
    pub name: String,
    pub e_pa: f64,
    pub nu: f64,
    pub rho_kg_m3: f64,
}

impl Material {
    pub fn shear_modulus_pa(&self) -> f64 {
        self.e_pa / (2.0 * (1.0 + self.nu))
    }

    pub(crate) fn validate(&self, key: &str) -> Result<()> {
        positive(&format!("{key}.e_pa"), self.e_pa)?;
        positive(&format!("{key}.rho_kg_m3"), self.rho_kg_m3)?;
        crate::material_check::check(key, self.e_pa, self.rho_kg_m3, self.nu)?;
        if !(self.nu > -1.0 && self.nu < 0.5) {
            bail!("{key}.nu = {} must lie in (-1, 0.5)", self.nu);
        }
        Ok(())
    }
}

/// Magnet arrays glued under the base plate.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagnetSpec {
    /// "corners": one magnet under each plate corner, outer faces flush with the plate edges.
    pub layout: String,
    /// Footprint side along x and y, and thickness (z), mm.
    pub size_mm: [f64; 3],
    pub material: Material,
}

/// Mesh density: evaluated once per mesh topology (see `mesh`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    /// Target element edge length.
    #[serde(default = "default_element_size_mm")]
    pub element_size_mm: f64,
    /// Minimum number of elements through the rib height.
    #[serde(default = "default_rib_height_elements")]
    pub min_rib_height_elements: usize,
    /// Largest mesh (DOFs of the whole stage, estimated before anything is allocated) the modal
    /// analysis accepts; a finer mesh is refused with its estimate.
    #[serde(default = "default_max_dofs")]
    pub max_dofs: usize,
}

/// 2 million DOFs: about 9x the finest stage of the bounds at the default mesh (thick plate,
/// wide deep ribs: 222,000 DOFs), some GB of memory for the factorizations.
fn default_max_dofs() -> usize {
    2_000_000
}

/// Fewest elements across the plate side a mesh may have: a coarser one resolves no mode shape.
pub const MIN_ELEMENTS_ACROSS: f64 = 4.0;
/// Below this many elements across the plate side, the spec gets a warning (the default 4 mm
/// mesh has 75 across the 300 mm plate and stays within 2% of the solid reference).
pub const WARN_ELEMENTS_ACROSS: f64 = 30.0;
/// Most elements through the rib height a spec may ask for.
pub const MAX_RIB_HEIGHT_ELEMENTS: usize = 64;

/// 4 mm: about 0.45% discretization error on the 10th flexible mode of the case-1 stage
/// (refinement study in tests/fe_stage.rs; 5 mm gives about 0.7%).
fn default_element_size_mm() -> f64 {
    4.0
}

fn default_rib_height_elements() -> usize {
    6
}

impl Default for MeshSpec {
    fn default() -> Self {
        MeshSpec {
            element_size_mm: default_element_size_mm(),
            min_rib_height_elements: default_rib_height_elements(),
            max_dofs: default_max_dofs(),
        }
    }
}

/// What the modal analysis computes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModesSpec {
    /// Number of flexible modes (at least 12).
    #[serde(default = "default_flexible_modes")]
    pub flexible_modes: usize,
    /// Which model is solved: "auto" (default) solves a stage symmetric about x = 0 and y = 0 as
    /// four quarter models, one per symmetry class, and any other as the whole; "full" always
    /// solves the whole stage (for checking).
    #[serde(default)]
    pub model: ModelChoice,
}

/// The `[modes] model` key.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ModelChoice {
    #[default]
    Auto,
    Full,
}

fn default_flexible_modes() -> usize {
    16
}

impl Default for ModesSpec {
    fn default() -> Self {
        ModesSpec {
            flexible_modes: default_flexible_modes(),
            model: ModelChoice::default(),
        }
    }
}

impl Spec {
    /// Parses and validates a spec from TOML text.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let spec: Spec = toml::from_str(text).context("invalid spec")?;
        spec.validate()?;
        Ok(spec)
    }

    /// Reads, parses and validates a spec file.
    pub fn load(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read spec {}", path.display()))?;
        Self::from_toml_str(&text).with_context(|| format!("spec {}", path.display()))
    }

    /// Whether `other` describes the same FE model: geometry family, plate, material, magnets,
    /// mesh and modes equal, so any design analyzes alike under both (the design vector, its
    /// bounds and the later stages' settings may differ, as between a sweep's points).
    pub fn same_fe_model(&self, other: &Spec) -> bool {
        self.geometry.family == other.geometry.family
            && self.geometry.plate_side_mm == other.geometry.plate_side_mm
            && self.geometry.layout == other.geometry.layout
            && self.material == other.material
            && self.magnets == other.magnets
            && self.mesh == other.mesh
            && self.modes == other.modes
    }

    /// Range checks of every value (the parser only checks types and key names).
    pub fn validate(&self) -> Result<()> {
        let g = &self.geometry;
        match g.family.as_str() {
            "grid" if g.layout.is_some() => {
                bail!("[geometry.layout] belongs to geometry.family = \"layout\", not \"grid\"")
            }
            "grid" => self.validate_grid()?,
            "layout" => crate::layout::validate_layout_spec(self)?,
            other => {
                bail!("geometry.family = \"{other}\" is unknown (supported: \"grid\", \"layout\")")
            }
        }
        self.validate_common()
    }

    /// The grid family's keys.
    fn validate_grid(&self) -> Result<()> {
        let g = &self.geometry;
        positive("geometry.plate_side_mm", g.plate_side_mm)?;
        for (name, [lo, hi]) in THETA_NAMES.iter().zip(g.bounds.to_array()) {
            if !(lo.is_finite() && hi.is_finite()) {
                bail!("geometry.bounds.{name} = [{lo}, {hi}] must be finite");
            }
            if lo <= 0.0 {
                bail!("geometry.bounds.{name} = [{lo}, {hi}]: the lower bound must be > 0 mm");
            }
            if lo > hi {
                bail!("geometry.bounds.{name} = [{lo}, {hi}] is inverted (lower > upper)");
            }
        }
        let half = 0.5 * g.plate_side_mm;
        let [_, w_e_hi] = g.bounds.w_e_mm;
        let [_, s_hi] = g.bounds.s_mm;
        let [_, w_i_hi] = g.bounds.w_i_mm;
        if s_hi + 0.5 * w_i_hi > half {
            bail!(
                "geometry.bounds: the outer inner ribs leave the {} mm plate at the upper bounds: \
                 s + w_i/2 = {s_hi} + {} = {} > {half} = L/2; lower geometry.bounds.s_mm (to at \
                 most {}) or geometry.bounds.w_i_mm, or raise geometry.plate_side_mm",
                g.plate_side_mm,
                0.5 * w_i_hi,
                s_hi + 0.5 * w_i_hi,
                half - 0.5 * w_i_hi
            );
        }
        if w_e_hi > half {
            bail!(
                "geometry.bounds: the perimeter rib is wider than half the {} mm plate at its \
                 upper bound: w_e = {w_e_hi} > {half} = L/2; lower geometry.bounds.w_e_mm",
                g.plate_side_mm
            );
        }
        g.bounds
            .check(&g.theta_p)
            .context("geometry.theta_p (initial design)")?;
        if let Some(m) = &self.magnets {
            if m.layout != "corners" {
                bail!(
                    "magnets.layout = \"{}\" is unknown (supported: \"corners\")",
                    m.layout
                );
            }
            for (i, v) in m.size_mm.iter().enumerate() {
                positive(&format!("magnets.size_mm[{i}]"), *v)?;
            }
            if m.size_mm[0] > half || m.size_mm[1] > half {
                bail!("magnets.size_mm: corner magnets wider than half the plate would overlap");
            }
            m.material.validate("magnets.material")?;
        }
        Ok(())
    }

    /// The checks every family shares.
    fn validate_common(&self) -> Result<()> {
        self.control.validate()?;
        self.material.validate("material")?;
        positive("mesh.element_size_mm", self.mesh.element_size_mm)?;
        let side = self.smallest_plate_side_mm();
        let across = side / self.mesh.element_size_mm;
        if across < MIN_ELEMENTS_ACROSS {
            bail!(
                "mesh.element_size_mm = {} is too coarse for the {side} mm plate: {across:.2} \
                 elements across it, at least {MIN_ELEMENTS_ACROSS} are needed (element_size_mm \
                 <= {}); the default 4 mm gives {:.0} across",
                self.mesh.element_size_mm,
                side / MIN_ELEMENTS_ACROSS,
                side / 4.0
            );
        }
        if !(1..=MAX_RIB_HEIGHT_ELEMENTS).contains(&self.mesh.min_rib_height_elements) {
            bail!(
                "mesh.min_rib_height_elements = {} must lie in [1, {MAX_RIB_HEIGHT_ELEMENTS}]",
                self.mesh.min_rib_height_elements
            );
        }
        if self.mesh.max_dofs < 1000 {
            bail!("mesh.max_dofs = {} must be >= 1000", self.mesh.max_dofs);
        }
        if self.modes.flexible_modes < 12 {
            bail!(
                "modes.flexible_modes = {} must be >= 12",
                self.modes.flexible_modes
            );
        }
        if let Some(sweep) = &self.sweep {
            sweep.validate()?;
        }
        Ok(())
    }
}

impl Spec {
    /// What is legal in the spec but likely not what the user wants (printed by the CLI).
    pub fn warnings(&self) -> Vec<String> {
        let mut out = Vec::new();
        let side = self.smallest_plate_side_mm();
        let across = side / self.mesh.element_size_mm;
        if across < WARN_ELEMENTS_ACROSS {
            out.push(format!(
                "mesh.element_size_mm = {} gives only {across:.1} elements across the {} mm plate \
                 (fewer than {WARN_ELEMENTS_ACROSS}): expect frequency errors of several percent \
                 or more; the default 4 mm gives {:.0} across and stays within 2% of the solid \
                 reference",
                self.mesh.element_size_mm,
                side,
                side / 4.0
            ));
        }
        out
    }
}

impl Spec {
    /// The plate's shortest side (the layout family: its smallest value inside the bounds).
    pub fn smallest_plate_side_mm(&self) -> f64 {
        match &self.geometry.layout {
            Some(l) if self.geometry.family == "layout" => {
                crate::layout::smallest_plate_side_mm(l).unwrap_or(0.0)
            }
            _ => self.geometry.plate_side_mm,
        }
    }
}

fn positive(key: &str, value: f64) -> Result<()> {
    if !(value.is_finite() && value > 0.0) {
        bail!("{key} = {value} must be a positive finite number");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    const MINIMAL: &str = r#"
        [geometry]
        family = "grid"
        plate_side_mm = 300.0
        theta_p = { t_b_mm = 1.0, w_e_mm = 1.0, s_mm = 65.87, w_i_mm = 1.0, h_r_mm = 12.74 }
        [geometry.bounds]
        t_b_mm = [1.0, 12.0]
        w_e_mm = [1.0, 10.0]
        s_mm = [20.0, 130.0]
        w_i_mm = [1.0, 10.0]
        h_r_mm = [1.0, 60.0]
        [material]
        e_pa = 68.9e9
        nu = 0.33
        rho_kg_m3 = 2700.0
    "#;

    #[test]
    fn minimal_spec_parses_with_defaults() {
        let spec = Spec::from_toml_str(MINIMAL).unwrap();
        assert_eq!(spec.mesh.element_size_mm, 4.0);
        assert_eq!(spec.mesh.min_rib_height_elements, 6);
        assert_eq!(spec.modes.flexible_modes, 16);
        assert!(spec.magnets.is_none());
    }

    #[test]
    fn unknown_key_is_named() {
        let text = MINIMAL.replace("nu = 0.33", "nu = 0.33\npoisson = 0.3");
        let err = format!("{:#}", Spec::from_toml_str(&text).unwrap_err());
        assert!(err.contains("poisson"), "{err}");
    }

    #[test]
    fn out_of_range_and_inverted_bounds_are_named() {
        let text = MINIMAL.replace("s_mm = 65.87", "s_mm = 150.0");
        let err = format!("{:#}", Spec::from_toml_str(&text).unwrap_err());
        assert!(err.contains("s_mm"), "{err}");
        let text = MINIMAL.replace("h_r_mm = [1.0, 60.0]", "h_r_mm = [60.0, 1.0]");
        let err = format!("{:#}", Spec::from_toml_str(&text).unwrap_err());
        assert!(err.contains("h_r_mm") && err.contains("inverted"), "{err}");
        let text = MINIMAL.replace("nu = 0.33", "nu = 0.7");
        let err = format!("{:#}", Spec::from_toml_str(&text).unwrap_err());
        assert!(err.contains("material.nu"), "{err}");
    }

    #[test]
    fn ribs_off_the_plate_give_the_numbers_and_the_key() {
        // #29 row 9: a 250 mm plate with the case-1 bounds (s up to 130, w_i up to 10).
        let text = MINIMAL.replace("plate_side_mm = 300.0", "plate_side_mm = 250.0");
        let err = format!("{:#}", Spec::from_toml_str(&text).unwrap_err());
        assert!(err.contains("130 + 5 = 135 > 125"), "{err}");
        assert!(err.contains("geometry.bounds.s_mm"), "{err}");
    }

    #[test]
    fn theta_check_rejects_nan_and_names_the_variable() {
        let spec = Spec::from_toml_str(MINIMAL).unwrap();
        let mut theta = spec.geometry.theta_p;
        theta.w_i_mm = f64::NAN;
        let err = spec.geometry.bounds.check(&theta).unwrap_err().to_string();
        assert!(err.contains("w_i_mm"), "{err}");
        assert!(ThetaP::parse_csv("1,2,3").is_err());
        assert_eq!(
            ThetaP::parse_csv("1, 2,3,4,5").unwrap().to_array(),
            [1.0, 2.0, 3.0, 4.0, 5.0]
        );
    }
}
