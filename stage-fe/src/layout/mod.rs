//! The FE side of the general stage description: a compiled [`Layout`] (schema and compiler in
//! `stage_spec::layout`) instantiated into the [`StageGeometry`] the one mesher meshes.

pub use stage_spec::layout::{Affine, Layout, MAX_BLOCKS, MAX_RIBS, VANISHED_RIB_MM};

use crate::geometry::{Block, Rib, StageGeometry};
use anyhow::Result;

/// A compiled layout turned into the solid of one design.
pub trait LayoutInstance {
    /// The stage at `values_mm` (checked against bounds and constraints); a rib whose height is
    /// 0 (at most [`VANISHED_RIB_MM`]) is left out.
    fn instantiate(&self, values_mm: &[f64]) -> Result<StageGeometry>;
}

impl LayoutInstance for Layout {
    fn instantiate(&self, values_mm: &[f64]) -> Result<StageGeometry> {
        self.check(values_mm)?;
        let v = values_mm;
        // A rib at height 0 is absent: no elements and no feature lines, so the mesh is the one of
        // the layout without it.
        let ribs = self
            .ribs
            .iter()
            .enumerate()
            .filter(|&(i, _)| !self.rib_is_absent(i, v))
            .map(|(_, r)| Rib {
                plane: r.plane,
                centre_m: r.centre.eval_m(v),
                width_m: r.width.eval_m(v),
                height_m: r.height.eval_m(v),
                extent_m: r.extent.as_ref().map(|[s, e]| [s.eval_m(v), e.eval_m(v)]),
            })
            .collect();
        let t_b_m = self.thickness.eval_m(v);
        let blocks: Vec<Block> = self
            .block_boxes_m(v)?
            .into_iter()
            .zip(&self.blocks)
            .map(|((min_m, max_m), b)| Block {
                min_m,
                max_m,
                material: b.material.clone(),
                actuator: b.actuator,
            })
            .collect();
        Ok(StageGeometry {
            half_m: std::array::from_fn(|a| 0.5 * self.plate[a].eval_m(v)),
            t_b_m,
            material: self.material.clone(),
            ribs,
            blocks,
        })
    }
}

#[cfg(test)]
mod tests;
