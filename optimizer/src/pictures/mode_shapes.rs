//! PNG pictures of mode shapes: the top-surface vertical displacement as a colour map (blue
//! negative, red positive) with the nodal lines (w = 0) in black.

use crate::pictures::{write_png, Canvas, FONT};
use anyhow::{anyhow, Context, Result};
use plotters::prelude::*;
use stage_fe::{SurfaceMode, SurfaceModes};
use std::path::{Path, PathBuf};

/// Writes `flex01.png`, ... for the first `count` flexible modes into `dir`; returns the paths.
pub fn plot_flexible_modes(
    surface: &SurfaceModes,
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
        write_png(&path, (640, 640), |root| {
            draw_mode(surface, mode, i + 1, &path, root)
        })?;
        paths.push(path);
    }
    Ok(paths)
}

fn draw_mode(
    s: &SurfaceModes,
    mode: &SurfaceMode,
    number: usize,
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
        .x_label_area_size(36)
        .y_label_area_size(48)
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
