//! Pictures of placement: the per-point score field over the top surface, the chosen points and the
//! nodal lines (zero contours) of flexible modes 2-4, one panel per gamma (paper Fig. "case_1_gamma").

use crate::pictures::{write_png, FONT};
use anyhow::{anyhow, Result};
use plotters::prelude::*;
use stage_codesign::placement::{Candidates, Placement, PlacementSettings};
use stage_fe::{SurfaceMode, SurfaceModes};
use std::path::Path;

/// A straight piece of a contour line, (x, y) in metres.
pub type Segment = [(f64, f64); 2];

/// Zero contour of a mode on the surface grid by marching squares (linear interpolation on cell
/// edges; saddle cells resolved by the cell-centre average). Nodes with w = 0 count as positive.
pub fn nodal_lines(modes: &SurfaceModes, mode: &SurfaceMode) -> Vec<Segment> {
    let (x, y, nx) = (&modes.x_m, &modes.y_m, modes.nx());
    let w = |i: usize, j: usize| mode.w[j * nx + i];
    let cross = |p: (f64, f64), vp: f64, q: (f64, f64), vq: f64| {
        ((vp < 0.0) != (vq < 0.0)).then(|| {
            let t = vp / (vp - vq);
            (p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1))
        })
    };
    let mut segments = Vec::new();
    for j in 0..modes.ny().saturating_sub(1) {
        for i in 0..nx.saturating_sub(1) {
            let c = [
                (x[i], y[j]),
                (x[i + 1], y[j]),
                (x[i + 1], y[j + 1]),
                (x[i], y[j + 1]),
            ];
            let v = [w(i, j), w(i + 1, j), w(i + 1, j + 1), w(i, j + 1)];
            // Edges in order bottom, right, top, left: edge e joins corners e and e + 1.
            let e: Vec<Option<(f64, f64)>> = (0..4)
                .map(|k| cross(c[k], v[k], c[(k + 1) % 4], v[(k + 1) % 4]))
                .collect();
            let hits: Vec<(f64, f64)> = e.iter().flatten().copied().collect();
            match hits.len() {
                2 => segments.push([hits[0], hits[1]]),
                4 => {
                    let centre_like_first = (v.iter().sum::<f64>() < 0.0) == (v[0] < 0.0);
                    let pairs = if centre_like_first {
                        [(0, 1), (2, 3)]
                    } else {
                        [(3, 0), (1, 2)]
                    };
                    for (a, b) in pairs {
                        segments.push([e[a].expect("saddle"), e[b].expect("saddle")]);
                    }
                }
                _ => {}
            }
        }
    }
    segments
}

/// Diverging colour for t in [-1, 1]: blue (negative) - white - red (positive).
fn diverging(t: f64) -> RGBColor {
    let t = t.clamp(-1.0, 1.0);
    let fade = |c: f64| (255.0 * (1.0 - t.abs()) + c * t.abs()) as u8;
    if t >= 0.0 {
        RGBColor(fade(180.0), fade(20.0), fade(30.0))
    } else {
        RGBColor(fade(30.0), fade(60.0), fade(170.0))
    }
}

/// One panel per placement: the score field (score / max|score|, square-root compressed so the
/// sign pattern shows), nodal lines of flexible modes 2-4 (blue), actuators (red crosses) and
/// sensors (black circles). Written atomically to `path` (PNG).
pub fn plot_gamma_sweep(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    placements: &[Placement],
    path: &Path,
) -> Result<()> {
    plot_gamma_sweep_on(modes, settings, placements, None, path)
}

/// [`plot_gamma_sweep`] on a surface that need not fill its grid: grid nodes whose `on_surface`
/// entry is false (an imported surface's holes and outline) are drawn grey. Panels follow the
/// surface's aspect ratio.
pub fn plot_gamma_sweep_on(
    modes: &SurfaceModes,
    settings: &PlacementSettings,
    placements: &[Placement],
    on_surface: Option<&[bool]>,
    path: &Path,
) -> Result<()> {
    let cols = placements.len().clamp(1, 4);
    let rows = placements.len().div_ceil(cols).max(1);
    let span = |l: &[f64]| (l[l.len() - 1] - l[0]).abs().max(f64::MIN_POSITIVE);
    let ratio = (span(&modes.y_m) / span(&modes.x_m)).clamp(0.25, 4.0);
    let height = (560.0 * ratio).round() as u32 + 60;
    write_png(path, (cols as u32 * 600, rows as u32 * height), |root| {
        for (panel, p) in root.split_evenly((rows, cols)).iter().zip(placements) {
            let s = PlacementSettings {
                gamma: p.gamma,
                ..settings.clone()
            };
            let field = Candidates::on_grid(modes, &s, None)?;
            draw_panel(panel, modes, &field, p, on_surface)
                .map_err(|e| anyhow!("drawing gamma {}: {e}", p.gamma))?;
        }
        Ok(())
    })
}

type Panel<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

fn draw_panel(
    area: &Panel<'_>,
    modes: &SurfaceModes,
    field: &Candidates,
    p: &Placement,
    on_surface: Option<&[bool]>,
) -> Result<(), Box<dyn std::error::Error>> {
    let (x0, x1) = (modes.x_m[0], modes.x_m[modes.nx() - 1]);
    let (y0, y1) = (modes.y_m[0], modes.y_m[modes.ny() - 1]);
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("placement score field and choice, gamma = {}", p.gamma),
            (FONT, 18),
        )
        .margin(10)
        .margin_right(24)
        .x_label_area_size(36)
        .y_label_area_size(52)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc("x (m)")
        .y_desc("y (m)")
        .label_style((FONT, 13))
        .draw()?;

    // Score field: one rectangle per node, reaching halfway to its neighbours.
    let half = |lines: &[f64], i: usize| {
        let lo = if i == 0 {
            lines[0]
        } else {
            0.5 * (lines[i - 1] + lines[i])
        };
        let hi = if i + 1 == lines.len() {
            lines[i]
        } else {
            0.5 * (lines[i] + lines[i + 1])
        };
        (lo, hi)
    };
    let scale = field
        .score
        .iter()
        .fold(0.0f64, |a, s| a.max(s.abs()))
        .max(f64::MIN_POSITIVE);
    let nx = modes.nx();
    chart.draw_series(field.score.iter().enumerate().map(|(k, s)| {
        let ((xa, xb), (ya, yb)) = (half(&modes.x_m, k % nx), half(&modes.y_m, k / nx));
        let t = s / scale;
        let colour = if on_surface.is_some_and(|m| !m[k]) {
            RGBColor(200, 200, 200)
        } else {
            diverging(t.signum() * t.abs().sqrt())
        };
        Rectangle::new([(xa, ya), (xb, yb)], colour.filled())
    }))?;
    let blue = RGBColor(20, 60, 220).stroke_width(2);
    for (k, mode) in modes.flexible.iter().skip(1).take(3).enumerate() {
        let drawn = chart.draw_series(
            nodal_lines(modes, mode)
                .into_iter()
                .map(|s| PathElement::new(s.to_vec(), blue)),
        )?;
        if k == 0 {
            drawn
                .label("nodal lines of flexible modes 2-4")
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], blue));
        }
    }
    let pts = |side: &stage_codesign::placement::Side| {
        side.selection
            .points
            .iter()
            .map(|q| (q.x_m, q.y_m))
            .collect::<Vec<_>>()
    };
    chart
        .draw_series(
            pts(&p.sensors)
                .into_iter()
                .map(|c| Circle::new(c, 7, BLACK.stroke_width(2))),
        )?
        .label("sensors")
        .legend(|(x, y)| Circle::new((x + 8, y), 5, BLACK.stroke_width(2)));
    chart
        .draw_series(
            pts(&p.actuators)
                .into_iter()
                .map(|c| Cross::new(c, 6, RED.stroke_width(3))),
        )?
        .label("actuators")
        .legend(|(x, y)| Cross::new((x + 8, y), 5, RED.stroke_width(3)));
    // The score field's colours: what a point is worth (sqrt-compressed, sign kept).
    for (label, colour) in [
        ("score > 0 (red)", diverging(0.8)),
        ("score < 0 (blue)", diverging(-0.8)),
    ] {
        chart
            .draw_series(std::iter::empty::<Circle<(f64, f64), i32>>())?
            .label(label)
            .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 16, y + 5)], colour.filled()));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .label_font((FONT, 12))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use stage_codesign::fixtures::plate_modes;

    /// Mode 2 of the synthetic plate is X2(x) - X2(y) with X2 the first elastic free-free beam
    /// function, even and monotone on each half: it vanishes exactly on the diagonals |x| = |y|.
    /// The contour must lie on them and have their length, 2 sqrt(2) L.
    #[test]
    fn nodal_lines_of_the_saddle_mode_are_the_diagonals() {
        let modes = plate_modes(21, 0.3, 0.34, 0.0);
        let segs = nodal_lines(&modes, &modes.flexible[1]);
        let dx = modes.x_m[1] - modes.x_m[0];
        for &(x, y) in segs.iter().flatten() {
            assert!(
                (x.abs() - y.abs()).abs() < 1e-6 * dx,
                "({x}, {y}) off the diagonals"
            );
        }
        let length: f64 = segs.iter().map(|[a, b]| (a.0 - b.0).hypot(a.1 - b.1)).sum();
        let expected = 2.0 * 2f64.sqrt() * 0.3;
        assert!(
            (length - expected).abs() < 0.02 * expected,
            "length {length} vs {expected}"
        );
    }

    #[test]
    fn sweep_picture_is_written() {
        let modes = plate_modes(15, 0.3, 0.34, 0.0);
        let s = PlacementSettings::default();
        let placements: Vec<Placement> = [0.0, 50.0]
            .iter()
            .map(|&gamma| {
                stage_codesign::placement::place(&modes, &PlacementSettings { gamma, ..s.clone() })
                    .unwrap()
            })
            .collect();
        let dir = std::env::temp_dir().join(format!("placement-fig-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("gamma.png");
        plot_gamma_sweep(&modes, &s, &placements, &path).unwrap();
        assert!(std::fs::metadata(&path).unwrap().len() > 1000);
        // Two panels of 600 px (room for the legend) of a square plate.
        let bytes = std::fs::read(&path).unwrap();
        let be = |k: usize| u32::from_be_bytes(bytes[k..k + 4].try_into().unwrap());
        assert_eq!((be(16), be(20)), (1200, 620));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
