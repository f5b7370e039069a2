//! The bench plots, log-log, drawn by `plotters` with the bundled font
//! (`crate::draw::chart`): error against wall time with the Pareto front joined, and error
//! against particle spacing for the base resolution series with the fitted convergence order
//! per backend. The legend has a column of its own right of the axes, so it never hides a
//! run.

use std::path::Path;

use plotters::coord::combinators::WithKeyPoints;
use plotters::prelude::*;

use super::{RunResult, convergence_order, pareto_front};
use crate::Result;
use crate::draw::chart::{self, Area, LogAxis, Painted};

const INK: RGBColor = RGBColor(20, 20, 20);
const GREY: RGBColor = RGBColor(110, 110, 110);
const GRID: RGBColor = RGBColor(215, 215, 215);
const FINE_GRID: RGBColor = RGBColor(240, 240, 240);
/// Backend colours (gpu, cpu) and the front's.
const GPU: RGBColor = RGBColor(30, 80, 200);
const CPU: RGBColor = RGBColor(210, 100, 20);
const FRONT: RGBColor = RGBColor(20, 140, 40);

const W: usize = 900;
const H: usize = 560;
/// The legend's column on the right.
const LEGEND_W: u32 = 280;

fn color(backend: &str) -> RGBColor {
    if backend == "gpu" { GPU } else { CPU }
}

/// Whether a point can sit on log-log axes.
fn positive(x: f64, y: f64) -> bool {
    x.is_finite() && y.is_finite() && x > 0.0 && y > 0.0
}

type LogLog<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<WithKeyPoints<LogCoord<f64>>, WithKeyPoints<LogCoord<f64>>>>;

/// The titled log-log axes over `x` and `y`, with their ticks, labels and grid drawn.
fn axes<'a, 'b>(
    area: &'a Area<'b>,
    title: &str,
    (x, y): (&LogAxis, &LogAxis),
    (x_name, y_name): (&str, &str),
) -> std::result::Result<LogLog<'a, 'b>, Box<dyn std::error::Error>> {
    let mut chart = ChartBuilder::on(area)
        .caption(title, chart::text(22.0, INK))
        .margin(14)
        .x_label_area_size(48)
        .y_label_area_size(72)
        .build_cartesian_2d(x.coord(), y.coord())?;
    chart
        .configure_mesh()
        .x_label_formatter(&chart::log_label)
        .y_label_formatter(&chart::log_label)
        .x_desc(x_name)
        .y_desc(y_name)
        .label_style(chart::text(14.0, INK))
        .axis_desc_style(chart::text(14.0, GREY))
        .bold_line_style(GRID)
        .light_line_style(FINE_GRID)
        .axis_style(GREY)
        .draw()?;
    Ok(chart)
}

/// What a legend line shows before its text.
enum Swatch {
    Marker(RGBColor),
    Line(RGBColor),
    Nothing,
}

/// The legend column: one line per entry, from the top.
fn legend(area: &Area, entries: &[(Swatch, String)]) -> Painted {
    let style = chart::text(14.0, INK);
    for (k, (swatch, text)) in entries.iter().enumerate() {
        let y = 80 + 20 * k as i32;
        match swatch {
            Swatch::Marker(c) => area.draw(&Circle::new((10, y + 7), 4, c.filled()))?,
            Swatch::Line(c) => area.draw(&PathElement::new(vec![(2, y + 7), (18, y + 7)], c.stroke_width(2)))?,
            Swatch::Nothing => {}
        }
        area.draw_text(text, &style, (26, y))?;
    }
    Ok(())
}

/// The study name and error measure of a study's rows.
fn names<'r>(rows: &[&'r RunResult]) -> (&'r str, &'r str) {
    rows.first().map_or(("", "error"), |r| (r.study.as_str(), r.error_measure.as_str()))
}

/// Error against wall time, every run a marker (backend colour), the Pareto front joined and
/// its runs numbered beside their markers and named in the legend (the table names every
/// run; names beside close markers would pile up).
pub fn pareto(rows: &[&RunResult], path: &Path) -> Result<()> {
    let (study, measure) = names(rows);
    let x = LogAxis::of(rows.iter().map(|r| r.wall_seconds));
    let y = LogAxis::of(rows.iter().map(|r| r.error));
    let front: Vec<usize> =
        pareto_front(rows).into_iter().filter(|&i| positive(rows[i].wall_seconds, rows[i].error)).collect();
    let canvas = chart::paint(W, H, "the bench's Pareto plot", |root| {
        let (plot, side) = root.split_horizontally(W as u32 - LEGEND_W);
        let mut chart = axes(&plot, &format!("{study}: error vs wall time"), (&x, &y), ("wall time [s]", measure))?;
        chart.draw_series(LineSeries::new(
            front.iter().map(|&i| (rows[i].wall_seconds, rows[i].error)),
            FRONT.stroke_width(2),
        ))?;
        chart.draw_series(rows.iter().enumerate().filter(|(_, r)| positive(r.wall_seconds, r.error)).map(
            |(i, r)| {
                Circle::new(
                    (r.wall_seconds, r.error),
                    if front.contains(&i) { 5 } else { 4 },
                    color(&r.backend).filled(),
                )
            },
        ))?;
        let number_style = chart::text(14.0, INK);
        chart.draw_series(front.iter().enumerate().map(|(k, &i)| {
            EmptyElement::at((rows[i].wall_seconds, rows[i].error))
                + Text::new(format!("{}", k + 1), (7, 2), number_style.clone())
        }))?;
        let mut entries = vec![
            (Swatch::Marker(GPU), "gpu".to_string()),
            (Swatch::Marker(CPU), "cpu".to_string()),
            (Swatch::Line(FRONT), "Pareto front:".to_string()),
        ];
        entries.extend(front.iter().enumerate().map(|(k, &i)| {
            let r = rows[i];
            (Swatch::Nothing, format!("{} {} {} n{}", k + 1, r.variant, r.backend, r.across))
        }));
        legend(&side, &entries)
    })?;
    canvas.save(path)
}

/// Error against spacing for the base series, one line per backend, with its fitted order.
pub fn convergence(rows: &[&RunResult], path: &Path) -> Result<()> {
    let (study, measure) = names(rows);
    let series: Vec<&&RunResult> = rows.iter().filter(|r| r.series).collect();
    let x = LogAxis::of(series.iter().map(|r| r.spacing));
    let y = LogAxis::of(series.iter().map(|r| r.error));
    let canvas = chart::paint(W, H, "the bench's convergence plot", |root| {
        let (plot, side) = root.split_horizontally(W as u32 - LEGEND_W);
        let mut chart = axes(
            &plot,
            &format!("{study}: error vs particle spacing"),
            (&x, &y),
            ("particle spacing dx [m]", measure),
        )?;
        let mut entries = Vec::new();
        for b in ["gpu", "cpu"] {
            let mut pts: Vec<(f64, f64)> =
                series.iter().filter(|r| r.backend == b).map(|r| (r.spacing, r.error)).collect();
            if pts.is_empty() {
                continue;
            }
            pts.sort_by(|a, b| a.0.total_cmp(&b.0));
            let order = convergence_order(&pts).map_or("n/a".to_string(), |p| format!("{p:.2}"));
            pts.retain(|&(x, y)| positive(x, y));
            // The GPU's line and markers are drawn wider, so where both backends agree (they
            // should, to f32 rounding) both stay visible.
            let (width, radius) = if b == "gpu" { (5, 7) } else { (2, 4) };
            chart.draw_series(LineSeries::new(pts.iter().copied(), color(b).stroke_width(width)))?;
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, radius, color(b).filled())))?;
            entries.push((Swatch::Marker(color(b)), format!("{b}: order {order}")));
        }
        legend(&side, &entries)
    })?;
    canvas.save(path)
}
