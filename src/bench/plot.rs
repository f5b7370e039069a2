//! The bench plots, log-log, drawn on the check plot's canvas (no system fonts):
//! error against wall time with the Pareto front joined, and error against particle
//! spacing for the base resolution series with the fitted convergence order per backend.

use std::path::Path;

use super::{RunResult, convergence_order, pareto_front};
use crate::Result;
use crate::check::plot::{Canvas, Frame};

type Rgb = [u8; 3];
const BLACK: Rgb = [20, 20, 20];
const GREY: Rgb = [160, 160, 160];
const LIGHT: Rgb = [230, 230, 230];
/// Backend colours (gpu, cpu) and the front's.
const GPU: Rgb = [30, 80, 200];
const CPU: Rgb = [210, 100, 20];
const FRONT: Rgb = [20, 140, 40];

const W: usize = 900;
const H: usize = 560;

fn color(backend: &str) -> Rgb {
    if backend == "gpu" { GPU } else { CPU }
}

/// The log10 range of the finite positive values, padded by a tenth of its span (at least
/// half a decade wide, so a cluster of close values still spreads over the frame).
fn log_range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let logs: Vec<f64> = vals.filter(|v| v.is_finite() && *v > 0.0).map(f64::log10).collect();
    let lo = logs.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let mid = 0.5 * (lo + hi);
    let half = (0.5 * (hi - lo) * 1.2).max(0.25);
    (mid - half, mid + half)
}

/// Tick values 1, 2 and 5 times powers of ten inside [lo, hi] (log10), as (log10, label).
fn ticks(lo: f64, hi: f64) -> Vec<(f64, String)> {
    let mut out = Vec::new();
    for k in (lo.floor() as i64)..=(hi.ceil() as i64) {
        for m in [1.0, 2.0, 5.0] {
            let v = m * 10f64.powi(k as i32);
            let l = v.log10();
            if l >= lo && l <= hi {
                let label = if (-2..=3).contains(&k) { format!("{}", v) } else { format!("{m}e{k}") };
                out.push((l, label));
            }
        }
    }
    // Too many on a long axis: keep the decades only.
    if out.len() > 8 {
        out.retain(|(l, _)| (l - l.round()).abs() < 1e-9);
    }
    out
}

fn axes(cv: &mut Canvas, f: &Frame, title: &str, xlabel: &str, ylabel: &str) {
    cv.outline(f, GREY);
    for (l, label) in ticks(f.t0, f.t1) {
        let x = f.x(l).round() as usize;
        for y in f.y0 + 1..f.y1 {
            if y % 4 == 0 {
                cv.set(x as i64, y as i64, LIGHT);
            }
        }
        cv.text_center(x, f.y1 + 8, &label, BLACK);
    }
    for (l, label) in ticks(f.v0, f.v1) {
        let y = f.y(l).round() as usize;
        for x in f.x0 + 1..f.x1 {
            if x % 4 == 0 {
                cv.set(x as i64, y as i64, LIGHT);
            }
        }
        cv.text_right(f.x0 - 6, y.saturating_sub(4), &label, BLACK);
    }
    cv.text_scaled(f.x0, 14, title, BLACK, 2);
    cv.text_center((f.x0 + f.x1) / 2, f.y1 + 26, xlabel, BLACK);
    cv.text(8, f.y0 - 16, ylabel, BLACK);
}

fn frame_for(xs: &[f64], ys: &[f64]) -> Frame {
    let (t0, t1) = log_range(xs.iter().copied());
    let (v0, v1) = log_range(ys.iter().copied());
    Frame { x0: 90, x1: W - 300, y0: 70, y1: H - 60, t0, t1, v0, v1 }
}

fn at(f: &Frame, x: f64, y: f64) -> (f64, f64) {
    (f.x(x.log10()), f.y(y.log10()))
}

/// Error against wall time, every run a marker (backend colour), the Pareto front joined.
pub fn pareto(rows: &[&RunResult], path: &Path) -> Result<()> {
    let xs: Vec<f64> = rows.iter().map(|r| r.wall_seconds).collect();
    let ys: Vec<f64> = rows.iter().map(|r| r.error).collect();
    let f = frame_for(&xs, &ys);
    let mut cv = Canvas::new(W, H);
    let study = rows.first().map_or("", |r| r.study.as_str());
    axes(&mut cv, &f, &format!("{study}: error vs wall time"), "wall time [s]", rows.first().map_or("error", |r| r.error_measure.as_str()));
    let front = pareto_front(rows);
    for w in front.windows(2) {
        let (a, b) = (rows[w[0]], rows[w[1]]);
        cv.line(&f, at(&f, a.wall_seconds, a.error), at(&f, b.wall_seconds, b.error), FRONT, 2);
    }
    for (i, r) in rows.iter().enumerate() {
        if r.error.is_finite() && r.error > 0.0 {
            let p = at(&f, r.wall_seconds, r.error);
            cv.marker(p, if front.contains(&i) { 4 } else { 3 }, color(&r.backend));
        }
    }
    // The front's runs are numbered beside their markers and named in the legend (the
    // table names every run; names beside close markers would pile up).
    let lx = W - 280;
    for (k, &i) in front.iter().enumerate() {
        let r = rows[i];
        let p = at(&f, r.wall_seconds, r.error);
        cv.text(p.0 as usize + 6, p.1 as usize + 5, &format!("{}", k + 1), BLACK);
        cv.text(lx - 4, 150 + 14 * k, &format!("{} {} {} n{}", k + 1, r.variant, r.backend, r.across), BLACK);
    }
    cv.marker((lx as f64, 90.0), 4, GPU);
    cv.text(lx + 10, 86, "gpu", BLACK);
    cv.marker((lx as f64, 110.0), 4, CPU);
    cv.text(lx + 10, 106, "cpu", BLACK);
    cv.rect(lx - 4, 129, lx + 6, 131, FRONT);
    cv.text(lx + 10, 126, "Pareto front", BLACK);
    cv.save(path)
}

/// Error against spacing for the base series, one line per backend, with its fitted order.
pub fn convergence(rows: &[&RunResult], path: &Path) -> Result<()> {
    let series: Vec<&&RunResult> = rows.iter().filter(|r| r.series).collect();
    let xs: Vec<f64> = series.iter().map(|r| r.spacing).collect();
    let ys: Vec<f64> = series.iter().map(|r| r.error).collect();
    let f = frame_for(&xs, &ys);
    let mut cv = Canvas::new(W, H);
    let study = rows.first().map_or("", |r| r.study.as_str());
    axes(&mut cv, &f, &format!("{study}: error vs particle spacing"), "particle spacing dx [m]", rows.first().map_or("error", |r| r.error_measure.as_str()));
    let mut ly = 90;
    let lx = W - 280;
    for b in ["gpu", "cpu"] {
        let mut pts: Vec<(f64, f64)> = series.iter().filter(|r| r.backend == b).map(|r| (r.spacing, r.error)).collect();
        if pts.is_empty() {
            continue;
        }
        pts.sort_by(|a, b| a.0.total_cmp(&b.0));
        // The GPU's line and markers are drawn wider, so where both backends agree (they
        // should, to f32 rounding) both stay visible.
        let (thick, r) = if b == "gpu" { (5, 6) } else { (2, 3) };
        for w in pts.windows(2) {
            cv.line(&f, at(&f, w[0].0, w[0].1), at(&f, w[1].0, w[1].1), color(b), thick);
        }
        for &(x, y) in &pts {
            cv.marker(at(&f, x, y), r, color(b));
        }
        let order = convergence_order(&pts).map_or("n/a".to_string(), |p| format!("{p:.2}"));
        cv.marker((lx as f64, ly as f64), 4, color(b));
        cv.text(lx + 10, ly - 4, &format!("{b}: order {order}"), BLACK);
        ly += 20;
    }
    cv.save(path)
}
