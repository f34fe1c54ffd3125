//! The sweep's pictures (paper Fig. "case_2_mass_gram" and the trade-off of Fig. "motivation"):
//! mass and J_p + J_o against omega_high, the theta_p history, and achieved bandwidth against mass,
//! one line per chain.

use super::plan::SweepPlan;
use super::store::SweepRecord;
use crate::chain::DesignResult;
use crate::pictures::FONT;
use anyhow::{anyhow, Context, Result};

/// Most design-variable panels of `theta-history.png`.
const MAX_DESIGN_PANELS: usize = 12;
use std::path::{Path, PathBuf};

/// One line of a panel.
struct Series {
    label: String,
    /// Colour slot (the chain's position in the grid).
    slot: usize,
    points: Vec<(f64, f64)>,
}

struct Panel {
    title: String,
    x_label: &'static str,
    y_label: String,
    series: Vec<Series>,
    /// A point to mark (the selected design) and its label.
    mark: Option<((f64, f64), String)>,
    /// Dashed horizontal lines (y, label, colour slot): the chains' control targets.
    levels: Vec<(f64, String, usize)>,
}

/// The design the sweep's selection picked, to mark in the pictures.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marked {
    pub omega_high_hz: f64,
    pub mass_kg: f64,
    pub lowest_bandwidth_hz: f64,
}

/// Draws every picture into `dir`; returns the files written. Failed points are left out; the
/// selected design (`pick`) is marked in the mass and trade-off pictures.
pub fn draw_all(
    plan: &SweepPlan,
    records: &[SweepRecord],
    dir: &Path,
    pick: Option<Marked>,
) -> Result<Vec<PathBuf>> {
    let chains = designs_by_chain(plan, records);
    if chains.is_empty() {
        return Ok(Vec::new());
    }
    let per_chain = |f: &dyn Fn(f64, &DesignResult) -> (f64, f64)| -> Vec<Series> {
        chains
            .iter()
            .map(|c| Series {
                label: c.id.clone(),
                slot: c.slot,
                points: c.points.iter().map(|(w, d)| f(*w, d)).collect(),
            })
            .collect()
    };
    let omega_axis = "omega_high [Hz]";
    let mass = Panel {
        title: "Stage mass".into(),
        x_label: omega_axis,
        y_label: "mass [kg]".into(),
        series: per_chain(&|w, d| (w, d.mass_kg)),
        levels: Vec::new(),
        mark: pick.map(|p| {
            let label = format!("pick: {} Hz, {:.3} kg", p.omega_high_hz, p.mass_kg);
            ((p.omega_high_hz, p.mass_kg), label)
        }),
    };
    let objective = Panel {
        title: "Placement objective J_p + J_o".into(),
        x_label: omega_axis,
        y_label: "J_p + J_o".into(),
        series: per_chain(&|w, d| (w, d.placement_objective)),
        mark: None,
        levels: Vec::new(),
    };
    // A layout's many variables: the first MAX_DESIGN_PANELS (the whole design is in sweep.csv).
    let names = super::store::design_variable_names(records);
    let theta: Vec<Panel> = names
        .iter()
        .take(MAX_DESIGN_PANELS)
        .enumerate()
        .map(|(k, name)| Panel {
            title: name.trim_end_matches("_mm").to_string(),
            x_label: omega_axis,
            y_label: format!("{name} [mm]"),
            series: per_chain(&|w, d| (w, d.theta_mm.get(k).copied().unwrap_or(f64::NAN))),
            mark: None,
            levels: Vec::new(),
        })
        .collect();
    let bandwidth = bandwidth_panel(&chains, pick);
    let files = [
        ("mass-vs-omega.png", "Mass vs omega_high", vec![mass], 1),
        (
            "objective-vs-omega.png",
            "J_p + J_o vs omega_high",
            vec![objective],
            1,
        ),
        (
            "theta-history.png",
            "design variables vs omega_high",
            theta,
            3,
        ),
        (
            "bandwidth-vs-mass.png",
            "Bandwidth vs mass",
            vec![bandwidth],
            1,
        ),
    ];
    let mut written = Vec::new();
    for (name, caption, panels, columns) in files {
        let path = dir.join(name);
        draw_figure(&path, caption, &panels, columns)
            .with_context(|| format!("drawing {}", path.display()))?;
        written.push(path);
    }
    Ok(written)
}

/// Achieved bandwidth against mass, per chain, with each chain's control target as a dashed line:
/// the control design stops at the target, so a design that reaches it sits on that line, and
/// the legend says so (a flat line there is the target met, not a limit of the stage). Where the
/// placement was re-ranked, what the gramian placement alone reaches: the paper's trade-off.
fn bandwidth_panel(chains: &[ChainDesigns], pick: Option<Marked>) -> Panel {
    let mut series = Vec::new();
    let mut levels = Vec::new();
    for c in chains {
        series.push(Series {
            label: format!(
                "{}: achieved (the design stops at the {} Hz target)",
                c.id, c.target_bandwidth_hz
            ),
            slot: c.slot,
            points: c
                .points
                .iter()
                .map(|(_, d)| (d.mass_kg, lowest_bandwidth_hz(d)))
                .collect(),
        });
        levels.push((
            c.target_bandwidth_hz,
            format!("{}: control target {} Hz", c.id, c.target_bandwidth_hz),
            c.slot,
        ));
        let gramian: Vec<(f64, f64)> = c
            .points
            .iter()
            .filter_map(|(_, d)| {
                let rr = d.placement_rerank.as_ref()?;
                Some((d.mass_kg, rr.gramian.lowest_bandwidth_hz))
            })
            .collect();
        if !gramian.is_empty() {
            series.push(Series {
                label: format!("{}: gramian placement before re-ranking", c.id),
                slot: c.slot + 40,
                points: gramian,
            });
        }
    }
    Panel {
        title: "Achieved bandwidth (lowest channel) vs mass".into(),
        x_label: "mass [kg]",
        y_label: "bandwidth [Hz]".into(),
        series,
        mark: pick.map(|p| {
            let label = format!(
                "pick: {} Hz, {:.3} kg, {:.0} Hz",
                p.omega_high_hz, p.mass_kg, p.lowest_bandwidth_hz
            );
            ((p.mass_kg, p.lowest_bandwidth_hz), label)
        }),
        levels,
    }
}

/// The lowest channel bandwidth of a design (what limits it).
pub fn lowest_bandwidth_hz(design: &DesignResult) -> f64 {
    design
        .channels
        .values()
        .map(|c| c.bandwidth_hz)
        .fold(f64::INFINITY, f64::min)
}

/// The designs of one chain in sweep order.
struct ChainDesigns<'a> {
    /// Colour slot (the chain's position in the grid).
    slot: usize,
    id: String,
    /// The chain's control target (the bandwidth its control design stops at).
    target_bandwidth_hz: f64,
    /// (omega_high, design).
    points: Vec<(f64, &'a DesignResult)>,
}

fn designs_by_chain<'a>(plan: &SweepPlan, records: &'a [SweepRecord]) -> Vec<ChainDesigns<'a>> {
    plan.chains
        .iter()
        .enumerate()
        .map(|(slot, chain)| {
            let mut points: Vec<(usize, f64, &DesignResult)> = records
                .iter()
                .filter(|r| r.chain == chain.id)
                .filter_map(|r| r.design.as_ref().map(|d| (r.index, r.omega_high_hz, d)))
                .collect();
            points.sort_by_key(|p| p.0);
            ChainDesigns {
                slot,
                id: chain.id.clone(),
                target_bandwidth_hz: chain.target_bandwidth_hz,
                points: points.into_iter().map(|(_, w, d)| (w, d)).collect(),
            }
        })
        .filter(|c| !c.points.is_empty())
        .collect()
}

fn draw_figure(path: &Path, caption: &str, panels: &[Panel], columns: usize) -> Result<()> {
    let rows = panels.len().div_ceil(columns);
    let (panel_w, panel_h) = (560u32, 380u32);
    let size = (panel_w * columns as u32, panel_h * rows as u32 + 40);
    crate::pictures::write_png(path, size, |root| {
        let root = root.titled(caption, (FONT, 24)).map_err(plot_error)?;
        let areas = root.split_evenly((rows, columns));
        for (k, (area, panel)) in areas.iter().zip(panels).enumerate() {
            // Every panel has the same chains: one legend is enough.
            draw_panel(area, panel, k == 0)?;
        }
        Ok(())
    })
}

fn draw_panel<DB: plotters::prelude::DrawingBackend>(
    area: &plotters::prelude::DrawingArea<DB, plotters::coord::Shift>,
    panel: &Panel,
    legend: bool,
) -> Result<()> {
    use plotters::prelude::*;
    let points = || panel.series.iter().flat_map(|s| s.points.iter());
    let (x_lo, x_hi) = padded_range(points().map(|p| p.0));
    let (y_lo, y_hi) = padded_range(
        points()
            .map(|p| p.1)
            .chain(panel.levels.iter().map(|l| l.0)),
    );
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 18))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(60)
        .build_cartesian_2d(x_lo..x_hi, y_lo..y_hi)
        .map_err(plot_error)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label)
        .y_desc(panel.y_label.as_str())
        .label_style((FONT, 13))
        .draw()
        .map_err(plot_error)?;
    for series in &panel.series {
        let color = Palette99::pick(series.slot).to_rgba();
        let finite: Vec<(f64, f64)> = series
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        chart
            .draw_series(LineSeries::new(finite.clone(), color.stroke_width(2)))
            .map_err(plot_error)?
            .label(series.label.clone())
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
            });
        chart
            .draw_series(finite.iter().map(|&p| Circle::new(p, 3, color.filled())))
            .map_err(plot_error)?;
    }
    for (y, label, slot) in &panel.levels {
        let color = Palette99::pick(*slot).to_rgba();
        let dashes =
            DashedLineSeries::new(vec![(x_lo, *y), (x_hi, *y)], 8, 6, color.stroke_width(1));
        chart
            .draw_series(dashes)
            .map_err(plot_error)?
            .label(label.clone())
            .legend(move |(x, y)| {
                PathElement::new(
                    vec![(x, y), (x + 6, y), (x + 10, y), (x + 16, y)],
                    color.stroke_width(1),
                )
            });
    }
    if let Some((point, label)) = &panel.mark {
        let red = RED.stroke_width(3);
        chart
            .draw_series(std::iter::once(Cross::new(*point, 9, red)))
            .map_err(plot_error)?
            .label(label.clone())
            .legend(move |(x, y)| Cross::new((x + 8, y), 6, red));
    }
    if !legend && panel.mark.is_none() {
        return Ok(());
    }
    chart
        .configure_series_labels()
        .label_font((FONT, 13))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(plot_error)?;
    Ok(())
}

/// [min, max] of the finite values with 5% padding. A (nearly) flat set, e.g. a design variable
/// resting on its bound with rounding noise, gets +-5% of its value, so the axis shows the value and
/// not the noise; an empty set gets [0, 1].
fn padded_range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let scale = lo.abs().max(hi.abs());
    if hi - lo <= 1e-3 * scale || scale == 0.0 {
        let mid = 0.5 * (lo + hi);
        let half = if scale > 0.0 { 0.05 * scale } else { 1.0 };
        return (mid - half, mid + half);
    }
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

fn plot_error<E: std::fmt::Debug>(e: E) -> anyhow::Error {
    anyhow!("plotting: {e:?}")
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::chain::ChannelResult;

    fn design(mass_kg: f64, bandwidth_hz: f64) -> DesignResult {
        let channel = ChannelResult {
            bandwidth_hz,
            max_sensitivity: 1.5,
        };
        DesignResult {
            theta_mm: vec![1.0; 5],
            variables: Vec::new(),
            mass_kg,
            flexible_hz: vec![50.0],
            placement_objective: 0.0,
            channels: [("z".to_string(), channel)].into_iter().collect(),
            mimo_stable: true,
            mimo_max_sensitivity: 1.5,
            sampled_mimo_criterion_met: true,
            design_point: "d.json".into(),
            fmu: "x.fmu".into(),
            fmu_validated: true,
            fe_evaluations: 1,
            seconds: 1.0,
            optimization_status: "converged".into(),
            placement_rerank: None,
        }
    }

    /// Every design meets the 120 Hz target: the line is flat at 120, and the picture says that
    /// this is the target (a dashed line of its own, named in the legend), not a limit.
    #[test]
    fn the_bandwidth_picture_names_the_target_the_flat_line_sits_on() {
        let (a, b) = (design(1.0, 120.0), design(0.9, 120.0));
        let chains = [ChainDesigns {
            slot: 0,
            id: "g50-bw120".into(),
            target_bandwidth_hz: 120.0,
            points: vec![(500.0, &a), (400.0, &b)],
        }];
        let panel = bandwidth_panel(&chains, None);
        assert_eq!(
            panel.series[0].label,
            "g50-bw120: achieved (the design stops at the 120 Hz target)"
        );
        assert_eq!(panel.series[0].points, [(1.0, 120.0), (0.9, 120.0)]);
        assert_eq!(
            panel.levels,
            [(120.0, "g50-bw120: control target 120 Hz".to_string(), 0)]
        );
        let dir = std::env::temp_dir().join(format!("bandwidth-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("bandwidth-vs-mass.png");
        draw_figure(&path, "Bandwidth vs mass", &[panel], 1).unwrap();
        assert!(std::fs::metadata(&path).unwrap().len() > 1000);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
