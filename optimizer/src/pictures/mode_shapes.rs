//! PNG pictures of mode shapes: the top-surface vertical displacement as a colour map (blue
//! negative, red positive, with its colour bar) with the nodal lines (w = 0) in black and the
//! ribs under the plate outlined in grey.

use crate::pictures::{write_png, Canvas, FONT};
use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;
use stage_fe::{RibPlane, StageGeometry};
use stage_fe::{SurfaceMode, SurfaceModes};
use std::path::{Path, PathBuf};

/// A rectangle on the top surface, (x, y) corners in metres, min then max.
pub type Outline = [(f64, f64); 2];

/// The footprints of `geometry`'s ribs on the top surface (they lie under the plate).
pub fn rib_outline(geometry: &StageGeometry) -> Vec<Outline> {
    let [hx, hy] = geometry.half_m;
    geometry
        .ribs
        .iter()
        .map(|rib| {
            let [a, b] = rib.across_m();
            match rib.plane {
                RibPlane::X => {
                    let [start, end] = rib.extent_m.unwrap_or([-hy, hy]);
                    [(a, start), (b, end)]
                }
                RibPlane::Y => {
                    let [start, end] = rib.extent_m.unwrap_or([-hx, hx]);
                    [(start, a), (end, b)]
                }
            }
        })
        .collect()
}

/// Writes `flex01.png`, ... for the first `count` flexible modes into `dir`, each with the rib
/// footprints `ribs` outlined (none for an imported surface); returns the paths.
pub fn plot_flexible_modes(
    surface: &SurfaceModes,
    ribs: &[Outline],
    dir: &Path,
    count: usize,
) -> Result<Vec<PathBuf>> {
    if dir.exists() && !dir.is_dir() {
        anyhow::bail!(
            "cannot write the mode pictures into {}: it is a file, not a folder",
            dir.display()
        );
    }
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut paths = Vec::new();
    for (i, mode) in surface.flexible.iter().take(count).enumerate() {
        let path = dir.join(format!("flex{:02}.png", i + 1));
        write_png(&path, (760, 660), |root| {
            let (map, bar) = root.split_horizontally(660);
            draw_mode(surface, mode, i + 1, ribs, &path, &map)?;
            draw_colour_bar(&bar, &path)
        })?;
        paths.push(path);
    }
    Ok(paths)
}

fn draw_mode(
    s: &SurfaceModes,
    mode: &SurfaceMode,
    number: usize,
    ribs: &[Outline],
    path: &Path,
    root: &Canvas,
) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| anyhow!("plotting {}: {e}", path.display());
    let mm = |v: f64| v * 1e3;
    let (x0, x1) = (mm(s.x_m[0]), mm(*s.x_m.last().unwrap()));
    let (y0, y1) = (mm(s.y_m[0]), mm(*s.y_m.last().unwrap()));
    let hz = mode.omega_rad_s / (2.0 * std::f64::consts::PI);
    let mut chart = ChartBuilder::on(root)
        .caption(
            match mode.symmetry {
                Some(class) => {
                    format!("flexible mode {number}: {hz:.1} Hz, symmetry {class} (top surface w)")
                }
                None => format!("flexible mode {number}: {hz:.1} Hz (top surface w)"),
            },
            (FONT, 20),
        )
        .margin(12)
        // Room for the last tick label ("150.0") past the right edge of the map.
        .margin_right(28)
        .x_label_area_size(40)
        .y_label_area_size(56)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x [mm]")
        .y_desc("y [mm]")
        .label_style((FONT, 14))
        .draw()
        .map_err(|e| err(&e))?;
    let nx = s.nx();
    let w = |ix: usize, iy: usize| mode.w[iy * nx + ix];
    let peak = mode
        .w
        .iter()
        .fold(0.0_f64, |m, v| m.max(v.abs()))
        .max(f64::MIN_POSITIVE);
    let cells = (0..s.ny() - 1).flat_map(|iy| (0..nx - 1).map(move |ix| (ix, iy)));
    chart
        .draw_series(cells.clone().map(|(ix, iy)| {
            let mean = 0.25 * (w(ix, iy) + w(ix + 1, iy) + w(ix, iy + 1) + w(ix + 1, iy + 1));
            Rectangle::new(
                [
                    (mm(s.x_m[ix]), mm(s.y_m[iy])),
                    (mm(s.x_m[ix + 1]), mm(s.y_m[iy + 1])),
                ],
                diverging(mean / peak).filled(),
            )
        }))
        .map_err(|e| err(&e))?;
    // Nodal lines by marching squares on each cell.
    let segments = cells.filter_map(|(ix, iy)| {
        let corners = [(ix, iy), (ix + 1, iy), (ix + 1, iy + 1), (ix, iy + 1)];
        let mut hits = Vec::new();
        for k in 0..4 {
            let (a, b) = (corners[k], corners[(k + 1) % 4]);
            let (wa, wb) = (w(a.0, a.1), w(b.0, b.1));
            if (wa < 0.0) != (wb < 0.0) {
                let t = wa / (wa - wb);
                let p = |i: usize, j: usize| (mm(s.x_m[i]), mm(s.y_m[j]));
                let (pa, pb) = (p(a.0, a.1), p(b.0, b.1));
                hits.push((pa.0 + t * (pb.0 - pa.0), pa.1 + t * (pb.1 - pa.1)));
            }
        }
        (hits.len() >= 2).then(|| PathElement::new(hits[..2].to_vec(), BLACK.stroke_width(2)))
    });
    chart.draw_series(segments).map_err(|e| err(&e))?;
    let grey = RGBColor(90, 90, 90).stroke_width(1);
    chart
        .draw_series(
            ribs.iter()
                .map(|[lo, hi]| Rectangle::new([(mm(lo.0), mm(lo.1)), (mm(hi.0), mm(hi.1))], grey)),
        )
        .map_err(|e| err(&e))?;
    Ok(())
}

/// The colour scale of the map: w / max|w| from -1 (blue) to +1 (red).
fn draw_colour_bar(area: &Canvas, path: &Path) -> Result<()> {
    let err = |e: &dyn std::fmt::Display| anyhow!("plotting {}: {e}", path.display());
    let mut chart = ChartBuilder::on(area)
        .margin_top(48)
        .margin_bottom(52)
        .margin_right(8)
        .y_label_area_size(44)
        .caption("w / max|w|", (FONT, 14))
        .build_cartesian_2d(0.0..1.0, -1.0..1.0)
        .map_err(|e| err(&e))?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(5)
        .label_style((FONT, 13))
        .draw()
        .map_err(|e| err(&e))?;
    let steps = 100;
    chart
        .draw_series((0..steps).map(|k| {
            let (a, b) = (
                -1.0 + 2.0 * k as f64 / steps as f64,
                -1.0 + 2.0 * (k + 1) as f64 / steps as f64,
            );
            Rectangle::new([(0.0, a), (1.0, b)], diverging(0.5 * (a + b)).filled())
        }))
        .map_err(|e| err(&e))?;
    Ok(())
}

/// Blue (-1) - white (0) - red (+1).
fn diverging(v: f64) -> RGBColor {
    let v = v.clamp(-1.0, 1.0);
    let fade = |c: f64| (255.0 * (1.0 - v.abs()) + c * v.abs()) as u8;
    if v >= 0.0 {
        RGBColor(fade(200.0), fade(30.0), fade(30.0))
    } else {
        RGBColor(fade(30.0), fade(60.0), fade(200.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use stage_fe::{Rib, StageGeometry};

    /// Width and height of a PNG, from its IHDR chunk.
    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).unwrap();
        let be = |k: usize| u32::from_be_bytes(bytes[k..k + 4].try_into().unwrap());
        (be(16), be(20))
    }

    #[test]
    fn ribs_are_outlined_where_they_stand_and_the_picture_has_room_for_its_colour_bar() {
        let rib = |plane, centre_m, extent_m| Rib {
            plane,
            centre_m,
            width_m: 0.004,
            height_m: 0.02,
            extent_m,
        };
        let geometry = StageGeometry {
            half_m: [0.15, 0.15],
            t_b_m: 0.002,
            material: stage_spec::Material {
                name: String::new(),
                e_pa: 70e9,
                nu: 0.33,
                rho_kg_m3: 2700.0,
            },
            ribs: vec![
                rib(RibPlane::X, 0.05, None),
                rib(RibPlane::Y, -0.148, Some([-0.1, 0.05])),
            ],
            blocks: Vec::new(),
        };
        let outline = rib_outline(&geometry);
        let close = |a: Outline, b: Outline| {
            a.iter()
                .zip(&b)
                .all(|(p, q)| (p.0 - q.0).abs() < 1e-12 && (p.1 - q.1).abs() < 1e-12)
        };
        assert!(
            close(outline[0], [(0.048, -0.15), (0.052, 0.15)]),
            "{outline:?}"
        );
        assert!(
            close(outline[1], [(-0.1, -0.15), (0.05, -0.146)]),
            "{outline:?}"
        );
        let modes = stage_codesign::fixtures::plate_modes(15, 0.3, 0.3, 0.0);
        let dir = std::env::temp_dir().join(format!("mode-pictures-{}", std::process::id()));
        let paths = plot_flexible_modes(&modes, &outline, &dir, 2).unwrap();
        assert_eq!(paths.len(), 2);
        // The map (660 px) and its colour bar (100 px) side by side.
        assert_eq!(png_size(&paths[0]), (760, 660));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
