//! Control pictures: loop gains of design points, Bode plots of reduced plants.

use crate::pictures::{write_png, FONT};
use anyhow::{ensure, Context};
use design_point::DesignPoint;
use nalgebra::Complex;
use stage_codesign::control::*;
use stage_codesign::{ModalPlant, ReducedModel};
use std::f64::consts::PI;
use std::path::Path;

/// One curve of a Bode panel: legend label, series index (colour), (f_hz, value) points.
struct Curve {
    label: String,
    series: usize,
    points: Vec<(f64, f64)>,
}

/// One panel: title, y-axis label, curves and dashed horizontal reference lines.
struct Panel {
    title: String,
    y_label: &'static str,
    /// Largest y span shown (deep notches in dB would flatten the picture); None = all.
    max_span: Option<f64>,
    curves: Vec<Curve>,
    references: Vec<(f64, &'static str)>,
}

const SERIES_COLORS: [plotters::style::RGBColor; 6] = [
    plotters::style::RGBColor(31, 119, 180),
    plotters::style::RGBColor(214, 39, 40),
    plotters::style::RGBColor(44, 160, 44),
    plotters::style::RGBColor(148, 103, 189),
    plotters::style::RGBColor(255, 127, 14),
    plotters::style::RGBColor(23, 190, 207),
];

/// The legend labels of `labels`: a label that several designs share (two specs of one name)
/// gets its position, "my (1)", "my (2)", so the curves stay apart in the legend.
fn distinct_labels(labels: &[&str]) -> Vec<String> {
    labels
        .iter()
        .enumerate()
        .map(|(i, label)| {
            if labels.iter().filter(|l| *l == label).count() > 1 {
                format!("{label} ({})", i + 1)
            } else {
                label.to_string()
            }
        })
        .collect()
}

/// Loop-gain pictures like the paper's "loop gains" figures: per channel (rows) |L|, phase of L
/// and |S| of the continuous diagonal loop G_kk C_k, one colour per design point (overlay mode:
/// pass proposed and baseline together). Channels are matched by name; a design without a
/// channel simply has no curve in that row.
pub fn plot_loop_gains(designs: &[(&str, &DesignPoint)], path: &Path) -> anyhow::Result<()> {
    ensure!(!designs.is_empty(), "no design points to plot");
    let labels = distinct_labels(&designs.iter().map(|(l, _)| *l).collect::<Vec<_>>());
    let mut loops = Vec::new();
    for (series, ((_, point), label)) in designs.iter().zip(&labels).enumerate() {
        let plant = ModalPlant::from_design_point(point)
            .with_context(|| format!("design point {label:?}"))?;
        for (k, channel) in point.channels.iter().enumerate() {
            loops.push((
                series,
                label.as_str(),
                channel.name.clone(),
                plant.channel(k),
                channel.controller,
            ));
        }
    }
    let plants: Vec<&ModalPlant> = loops.iter().map(|l| &l.3).collect();
    let lowest_bw = loops
        .iter()
        .map(|l| tuned_bandwidth_rad_s(&l.4))
        .fold(f64::INFINITY, f64::min);
    let highest_bw = loops
        .iter()
        .map(|l| tuned_bandwidth_rad_s(&l.4))
        .fold(0.0, f64::max);
    let grid = plot_grid(&plants, lowest_bw / 30.0, 30.0 * highest_bw);
    let mut rows = Vec::new();
    for name in unique_in_order(loops.iter().map(|l| l.2.as_str())) {
        let mut magnitude = Vec::new();
        let mut phase = Vec::new();
        let mut sensitivity = Vec::new();
        for (series, label, _, plant, ctrl) in loops.iter().filter(|l| l.2 == name) {
            let response = loop_response(plant, ctrl, &grid);
            let curve = |values: Vec<f64>| Curve {
                label: label.to_string(),
                series: *series,
                points: response.f_hz.iter().copied().zip(values).collect(),
            };
            magnitude.push(curve(response.l.iter().map(|v| db(v.norm())).collect()));
            phase.push(curve(unwrapped_phase_deg(&response.l)));
            sensitivity.push(curve(response.s.iter().map(|v| db(v.norm())).collect()));
        }
        rows.push(vec![
            Panel {
                title: format!("{name}: |L|"),
                y_label: "dB",
                max_span: Some(200.0),
                curves: magnitude,
                references: vec![(0.0, "0 dB")],
            },
            Panel {
                title: format!("{name}: phase of L"),
                y_label: "deg",
                max_span: None,
                curves: phase,
                references: vec![(-180.0, "-180 deg")],
            },
            Panel {
                title: format!("{name}: |S|"),
                y_label: "dB",
                max_span: Some(200.0),
                curves: sensitivity,
                references: vec![(db(2.0), "|S| = 2")],
            },
        ]);
    }
    draw_panels(
        path,
        "Loop gains and sensitivities per channel",
        &rows,
        grid_range_hz(&grid),
    )
}

/// Bode plots (magnitude and phase) of the decoupled open-loop channel plants G_kk of several
/// reduced models (e.g. a placement gamma sweep, paper Fig. "case_1_bode"), one colour per model.
pub fn plot_plant_bode(models: &[(&str, &ReducedModel)], path: &Path) -> anyhow::Result<()> {
    ensure!(!models.is_empty(), "no reduced models to plot");
    let mut channels = Vec::new();
    for (series, (label, model)) in models.iter().enumerate() {
        let plant = model.decoupled_plant();
        for (k, ch) in model.channels.iter().enumerate() {
            channels.push((series, *label, ch.name.clone(), plant.channel(k)));
        }
    }
    let plants: Vec<&ModalPlant> = channels.iter().map(|c| &c.3).collect();
    let highest_mode = plants
        .iter()
        .flat_map(|p| p.omega_rad_s.iter().copied())
        .fold(2.0 * PI * 100.0, f64::max);
    let grid = plot_grid(&plants, 2.0 * PI, 2.0 * highest_mode);
    let mut rows = Vec::new();
    for name in unique_in_order(channels.iter().map(|c| c.2.as_str())) {
        let mut magnitude = Vec::new();
        let mut phase = Vec::new();
        for (series, label, _, plant) in channels.iter().filter(|c| c.2 == name) {
            let g: Vec<Complex<f64>> = grid
                .iter()
                .map(|&w| plant.response(Complex::new(0.0, w))[(0, 0)])
                .collect();
            let curve = |points: Vec<(f64, f64)>| Curve {
                label: label.to_string(),
                series: *series,
                points,
            };
            magnitude.push(curve(
                grid.iter()
                    .zip(&g)
                    .map(|(&w, v)| (hz(w), db(v.norm())))
                    .collect(),
            ));
            phase.push(curve(
                grid.iter()
                    .copied()
                    .map(hz)
                    .zip(unwrapped_phase_deg(&g))
                    .collect(),
            ));
        }
        rows.push(vec![
            Panel {
                title: format!("{name}: |G|"),
                y_label: "dB",
                max_span: Some(200.0),
                curves: magnitude,
                references: vec![],
            },
            Panel {
                title: format!("{name}: phase of G"),
                y_label: "deg",
                max_span: None,
                curves: phase,
                references: vec![],
            },
        ]);
    }
    draw_panels(
        path,
        "Decoupled open-loop plant per channel",
        &rows,
        grid_range_hz(&grid),
    )
}

fn db(magnitude: f64) -> f64 {
    20.0 * magnitude.max(1e-300).log10()
}

fn unique_in_order<'a>(names: impl Iterator<Item = &'a str>) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for name in names {
        if !out.iter().any(|n| n == name) {
            out.push(name.to_string());
        }
    }
    out
}

/// Phase in degrees, unwrapped along the frequency grid and shifted by a multiple of 360 so the
/// lowest-frequency value lies in (-360, 0] (a double integrator with a PI reads -270, not +90).
fn unwrapped_phase_deg(values: &[Complex<f64>]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(values.len());
    for v in values {
        let mut phase = v.arg().to_degrees();
        if let Some(&p) = out.last() {
            phase += 360.0 * ((p - phase) / 360.0).round();
        }
        out.push(phase);
    }
    if let Some(&first) = out.first() {
        let shift = -360.0 * (first / 360.0).ceil();
        out.iter_mut().for_each(|p| *p += shift);
    }
    out
}

/// A plotting grid from lo to hi (rad/s) with the resonance points of every plant.
fn plot_grid(plants: &[&ModalPlant], lo: f64, hi: f64) -> Vec<f64> {
    let mut grid = log_grid(lo, hi, 300);
    for plant in plants {
        grid.extend(
            frequency_grid(plant, lo * 1e3, None, 10)
                .into_iter()
                .filter(|&w| w > lo && w < hi),
        );
    }
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    grid
}

fn grid_range_hz(grid: &[f64]) -> (f64, f64) {
    (hz(grid[0]), hz(grid[grid.len() - 1]))
}

fn plot_error(e: impl std::fmt::Display) -> anyhow::Error {
    anyhow::anyhow!("drawing failed: {e}")
}

/// Draws rows x columns of log-frequency panels into a PNG, written atomically.
fn draw_panels(
    path: &Path,
    caption: &str,
    rows: &[Vec<Panel>],
    range_hz: (f64, f64),
) -> anyhow::Result<()> {
    let n_cols = rows.iter().map(Vec::len).max().unwrap_or(1);
    let (panel_w, panel_h) = (520u32, 300u32);
    let size = (panel_w * n_cols as u32, panel_h * rows.len() as u32 + 40);
    write_png(path, size, |root| {
        let root = root.titled(caption, (FONT, 24)).map_err(plot_error)?;
        let areas = root.split_evenly((rows.len(), n_cols));
        for (r, row) in rows.iter().enumerate() {
            for (c, panel) in row.iter().enumerate() {
                draw_panel(&areas[r * n_cols + c], panel, range_hz, c == 0)?;
            }
        }
        Ok(())
    })
}

fn draw_panel<DB: plotters::prelude::DrawingBackend>(
    area: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    panel: &Panel,
    (f_lo, f_hi): (f64, f64),
    legend: bool,
) -> anyhow::Result<()> {
    use plotters::prelude::*;
    let values = panel
        .curves
        .iter()
        .flat_map(|c| c.points.iter().map(|p| p.1))
        .chain(panel.references.iter().map(|r| r.0))
        .filter(|v| v.is_finite());
    let (mut lo, mut hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if !(lo.is_finite() && hi.is_finite()) {
        (lo, hi) = (-1.0, 1.0);
    }
    if let Some(span) = panel.max_span {
        lo = lo.max(hi - span);
    }
    let pad = 0.05 * (hi - lo).max(1.0);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 16))
        .margin(8)
        .x_label_area_size(34)
        .y_label_area_size(52)
        .build_cartesian_2d((f_lo..f_hi).log_scale(), (lo - pad)..(hi + pad))
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc("frequency [Hz]")
        .y_desc(panel.y_label)
        .label_style((FONT, 12))
        .draw()
        .map_err(plot_error)?;
    for &(value, label) in &panel.references {
        chart
            .draw_series(DashedLineSeries::new(
                [(f_lo, value), (f_hi, value)],
                6,
                4,
                BLACK.stroke_width(1),
            ))
            .map_err(plot_error)?
            .label(label)
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 16, y)], BLACK));
    }
    for curve in &panel.curves {
        let color = SERIES_COLORS[curve.series % SERIES_COLORS.len()];
        let points = curve.points.iter().map(|&(f, v)| (f, v.max(lo - pad)));
        chart
            .draw_series(LineSeries::new(points, color.stroke_width(2)))
            .map_err(plot_error)?
            .label(curve.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
            });
    }
    if legend {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 12))
            .draw()
            .map_err(plot_error)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_labels_are_told_apart() {
        assert_eq!(
            distinct_labels(&["my", "baseline", "my"]),
            ["my (1)", "baseline", "my (3)"]
        );
        assert_eq!(distinct_labels(&["a", "b"]), ["a", "b"]);
    }

    #[test]
    fn pictures_overlay_proposed_and_baseline() {
        use stage_codesign::fixtures::{corner_points, synthetic_surface};
        use stage_codesign::ReducedSettings;
        let surface = synthetic_surface();
        let reduced = ReducedSettings::default().with_n_flexible(5);
        let proposed = stage_codesign::fixtures::synthetic_model();
        // Baseline: rigid modes only, 3 actuators/sensors (exact constraint).
        let three = corner_points(0.12, 0.11)[..3].to_vec();
        let baseline = ReducedModel::from_surface_modes(
            &surface,
            &three,
            &three,
            &reduced.clone().with_n_controlled_flexible(0),
        )
        .unwrap();
        let settings = ControlSettings::default();
        let points: Vec<DesignPoint> = [(&proposed, 100.0), (&baseline, 50.0)]
            .iter()
            .map(|(model, target)| {
                let design =
                    design_controllers(model, &vec![*target; model.n_channels()], &settings)
                        .unwrap();
                stage_codesign::design_point(
                    "p",
                    model,
                    &design.controllers,
                    5e-5,
                    Default::default(),
                )
                .unwrap()
            })
            .collect();
        let dir = std::env::temp_dir().join(format!("optimizer-control-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let loops = dir.join("loop-gains.png");
        plot_loop_gains(
            &[("proposed", &points[0]), ("baseline", &points[1])],
            &loops,
        )
        .unwrap();
        let bode = dir.join("plant-bode.png");
        plot_plant_bode(&[("proposed", &proposed), ("baseline", &baseline)], &bode).unwrap();
        for file in [&loops, &bode] {
            let bytes = std::fs::read(file).unwrap();
            assert!(
                bytes.starts_with(b"\x89PNG") && bytes.len() > 20_000,
                "{}",
                file.display()
            );
        }
        assert!(!dir.join("loop-gains.tmp.png").exists());
        if std::env::var_os("KEEP_PICTURES").is_none() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }
}
