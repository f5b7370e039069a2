//! `powder check --plot OUT.png`: every curve against its band, so a person sees why a
//! check failed. One row per curve: on the left the log's values (black, red where outside)
//! over the golden curve (blue) and its band (filled); on the right the deviation in units
//! of the band's half-width, where the band is always [-1, 1], so even a band too thin to
//! see on the left is plain. Drawn by `plotters` with the bundled font (`crate::draw::chart`).

use std::path::Path;

use plotters::prelude::*;

use super::Outcome;
use super::compare::{CurveResult, Sample};
use super::curves::LogCurves;
use super::format::Golden;
use crate::Result;
use crate::draw::chart::{self, Area, LinearAxis, Painted};
use crate::draw::number::sig;

const INK: RGBColor = RGBColor(20, 20, 20);
const GREY: RGBColor = RGBColor(110, 110, 110);
const GRID: RGBColor = RGBColor(225, 225, 225);
const FINE_GRID: RGBColor = RGBColor(242, 242, 242);
const BAND: RGBColor = RGBColor(196, 216, 246);
const GOLDEN: RGBColor = RGBColor(30, 80, 200);
const OUTSIDE: RGBColor = RGBColor(210, 30, 30);
const PASS: RGBColor = RGBColor(20, 140, 40);
const HEADER_FILL: RGBColor = RGBColor(246, 246, 246);

const WIDTH: usize = 1120;
/// The strip on top: file, scene, backends, verdict and the legend.
const HEADER: usize = 56;
/// One curve: its title strip and the two panels below.
const ROW: usize = 250;
const ROW_TITLE: u32 = 24;
/// Where the values panel ends and the deviation panel begins.
const SPLIT: u32 = 680;
/// Room for the value labels left of each panel, in pixels.
const VALUE_LABELS: u32 = 96;
const DEVIATION_LABELS: u32 = 45;
/// Room around each panel's axes: left of the labels, right of the plot.
const MARGIN_LEFT: u32 = 10;
const MARGIN_RIGHT: u32 = 24;
/// The height of tick labels, axis names and the legend's text, in pixels.
const LABEL_SIZE: f64 = 13.0;

/// Draws the check into `path`.
pub fn draw(golden: &Golden, log: &LogCurves, o: &Outcome, path: &Path) -> Result<()> {
    let rows = o.curves.len().max(1);
    let canvas = chart::paint(WIDTH, HEADER + rows * ROW, "the check plot", |root| {
        let (head, body) = root.split_vertically(HEADER as u32);
        header(&head, golden, log, o)?;
        for (area, c) in body.split_evenly((rows, 1)).iter().zip(&o.curves) {
            row(area, c)?;
        }
        Ok(())
    })?;
    canvas.save(path)
}

fn header(area: &Area, golden: &Golden, log: &LogCurves, o: &Outcome) -> Painted {
    area.draw(&Rectangle::new([(0, 0), (WIDTH as i32, HEADER as i32 - 8)], HEADER_FILL.filled()))?;
    let file = log.path.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
    let title = format!("powder check  {file}  against the golden of scene {:?}", golden.scene.name);
    area.draw_text(&title, &chart::text(16.0, INK), (10, 6))?;
    let (verdict, colour) = if o.pass() { ("PASS", PASS) } else { ("FAIL", OUTSIDE) };
    area.draw_text(verdict, &chart::text(18.0, colour), (WIDTH as i32 - 60, 5))?;
    let made_on = format!(
        "golden: {} {}   log: {} {}",
        golden.made_on.backend,
        golden.made_on.precision,
        log.run_value("backend"),
        log.run_value("precision")
    );
    area.draw_text(&made_on, &chart::text(LABEL_SIZE, GREY), (10, 28))?;
    legend(area, (560, 28))
}

/// The legend: a swatch of each thing a panel shows, then its name, left to right.
fn legend(area: &Area, (mut x, y): (i32, i32)) -> Painted {
    let style = chart::text(LABEL_SIZE, INK);
    let mid = y + 7;
    let name = |x: &mut i32, s: &str| -> Painted {
        area.draw_text(s, &style, (*x + 26, y))?;
        *x += 26 + area.estimate_text_size(s, &style)?.0 as i32 + 18;
        Ok(())
    };
    area.draw(&Rectangle::new([(x, y + 1), (x + 20, y + 12)], BAND.filled()))?;
    name(&mut x, "band")?;
    area.draw(&PathElement::new(vec![(x, mid), (x + 20, mid)], GOLDEN.stroke_width(2)))?;
    name(&mut x, "golden")?;
    area.draw(&PathElement::new(vec![(x, mid), (x + 20, mid)], INK))?;
    area.draw(&Circle::new((x + 10, mid), 2, INK.filled()))?;
    name(&mut x, "log")?;
    area.draw(&Circle::new((x + 10, mid), 4, OUTSIDE.filled()))?;
    name(&mut x, "outside the band")
}

fn row(area: &Area, c: &CurveResult) -> Painted {
    let (strip, panels) = area.split_vertically(ROW_TITLE);
    let (left, right) = panels.split_horizontally(SPLIT);
    let n = c.samples.len();
    let unit = match c.unit.as_str() {
        "" | "1" => String::new(),
        u => format!(" [{u}]"),
    };
    let title = format!("{}{unit}", c.name);
    let style = chart::text(15.0, INK);
    strip.draw_text(&title, &style, (10, 5))?;
    let verdict = if c.pass() {
        format!("pass ({n} samples)")
    } else {
        let first = c.first_outside().map(|s| sig(s.t, 6)).unwrap_or_default();
        format!("FAIL: {} of {n} outside, first at t = {first} s", c.outside_count())
    };
    let after = 10 + strip.estimate_text_size(&title, &style)?.0 as i32 + 20;
    strip.draw_text(&verdict, &chart::text(15.0, if c.pass() { PASS } else { OUTSIDE }), (after, 5))?;
    let caption = "deviation / band half-width";
    let caption_style = chart::text(LABEL_SIZE, INK);
    let caption_w = strip.estimate_text_size(caption, &caption_style)?.0 as i32;
    // Centred over the deviation panel's plot.
    let right_mid = ((SPLIT + MARGIN_LEFT + DEVIATION_LABELS) as i32 + WIDTH as i32 - MARGIN_RIGHT as i32) / 2;
    strip.draw_text(caption, &caption_style, (right_mid - caption_w / 2, 7))?;
    if n == 0 {
        return Ok(());
    }
    let t0 = c.samples[0].t;
    let t1 = if c.samples[n - 1].t > t0 { c.samples[n - 1].t } else { t0 + 1.0 };
    values(&left, c, (t0, t1))?;
    deviation(&right, c, (t0, t1))
}

type Panel<'a, 'b> = ChartContext<'a, BitMapBackend<'b>, Cartesian2d<LinearAxis, LinearAxis>>;

/// A panel over time `t` and values `v`, its ticks, labels and grid drawn; `y_label_area`
/// pixels left of it for the value labels.
fn panel<'a, 'b>(
    area: &'a Area<'b>,
    t: &LinearAxis,
    v: &LinearAxis,
    y_label_area: u32,
) -> std::result::Result<Panel<'a, 'b>, Box<dyn std::error::Error>> {
    let mut chart = ChartBuilder::on(area)
        .margin_left(MARGIN_LEFT)
        .margin_right(MARGIN_RIGHT)
        .margin_top(6)
        .margin_bottom(4)
        .x_label_area_size(38)
        .y_label_area_size(y_label_area)
        .build_cartesian_2d(t.clone(), v.clone())?;
    chart
        .configure_mesh()
        .x_label_formatter(&|x| t.label(x))
        .y_label_formatter(&|y| v.label(y))
        .x_desc("t [s]")
        .label_style(chart::text(LABEL_SIZE, INK))
        .axis_desc_style(chart::text(LABEL_SIZE, GREY))
        .bold_line_style(GRID)
        .light_line_style(FINE_GRID)
        .axis_style(GREY)
        .draw()?;
    Ok(chart)
}

/// The log's values (joined, a marker each) over the golden curve and its band.
fn values(area: &Area, c: &CurveResult, (t0, t1): (f64, f64)) -> Painted {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in c.samples.iter().flat_map(|s| [s.lower, s.upper, s.expected, s.value]) {
        if v.is_finite() {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    let pad = if hi > lo { 0.06 * (hi - lo) } else { (hi.abs() * 1e-6).max(1e-300) };
    let (v0, v1) = (lo - pad, hi + pad);
    let mut chart = panel(area, &LinearAxis::new(t0, t1, 6), &LinearAxis::new(v0, v1, 6), VALUE_LABELS)?;
    // The band as one polygon: along the upper edge, back along the lower one.
    let clamp = |v: f64| v.clamp(v0, v1);
    let edge: Vec<(f64, f64)> = c
        .samples
        .iter()
        .map(|s| (s.t, clamp(s.upper)))
        .chain(c.samples.iter().rev().map(|s| (s.t, clamp(s.lower))))
        .collect();
    chart.draw_series(std::iter::once(Polygon::new(edge, BAND.filled())))?;
    chart.draw_series(LineSeries::new(c.samples.iter().map(|s| (s.t, s.expected)), GOLDEN.stroke_width(2)))?;
    points(&mut chart, c, |s| s.value)
}

/// The deviation in band units over the band [-1, 1]; values beyond the axis sit at its
/// edge, a missing value at its top.
fn deviation(area: &Area, c: &CurveResult, (t0, t1): (f64, f64)) -> Painted {
    let largest = c.samples.iter().map(|s| s.band_units().abs()).filter(|u| u.is_finite()).fold(0.0f64, f64::max);
    let lim = (largest * 1.1).clamp(1.5, 20.0);
    let mut chart = panel(area, &LinearAxis::new(t0, t1, 6), &LinearAxis::new(-lim, lim, 6), DEVIATION_LABELS)?;
    chart.draw_series(std::iter::once(Rectangle::new([(t0, -1.0), (t1, 1.0)], BAND.filled())))?;
    points(&mut chart, c, |s| {
        let u = s.band_units();
        if u.is_nan() { lim } else { u.clamp(-lim, lim) }
    })
}

/// The log's samples at `y(sample)`: joined by a thin line where both ends are finite, a
/// small black dot inside the band, a large red one outside.
fn points(chart: &mut Panel, c: &CurveResult, y: impl Fn(&Sample) -> f64) -> Painted {
    let at = |s: &Sample| (s.t, y(s));
    let finite = |p: &(f64, f64)| p.1.is_finite();
    chart.draw_series(
        c.samples
            .windows(2)
            .map(|w| [at(&w[0]), at(&w[1])])
            .filter(|[a, b]| finite(a) && finite(b))
            .map(|[a, b]| PathElement::new(vec![a, b], INK)),
    )?;
    chart.draw_series(c.samples.iter().filter(|s| finite(&at(s))).map(|s| {
        if s.inside() { Circle::new(at(s), 2, INK.filled()) } else { Circle::new(at(s), 4, OUTSIDE.filled()) }
    }))?;
    Ok(())
}
