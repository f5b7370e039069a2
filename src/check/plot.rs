//! `powder check --plot OUT.png`: every curve against its band, so a person sees why a
//! check failed. One row per curve: on the left the log's values (black, red where outside)
//! over the golden curve (blue) and its band (shaded); on the right the deviation in units
//! of the band's half-width, where the band is always [-1, 1], so even a band too thin to
//! see on the left is plain.
//!
//! Drawn by hand into an RGB buffer (lines, spans, the public-domain 8x8 bitmap font of
//! the `font8x8` crate) and encoded with the `png` crate: no font lookup, no system
//! libraries.

use std::path::Path;

use super::Outcome;
use super::compare::{CurveResult, interpolate};
use super::curves::LogCurves;
use super::format::Golden;
use super::report::fmt_g;
use crate::{Error, Result};

type Rgb = [u8; 3];
const BLACK: Rgb = [20, 20, 20];
const GREY: Rgb = [150, 150, 150];
const LIGHT: Rgb = [232, 232, 232];
const BAND: Rgb = [196, 216, 246];
const BLUE: Rgb = [30, 80, 200];
const RED: Rgb = [210, 30, 30];
const GREEN: Rgb = [20, 140, 40];

const WIDTH: usize = 1120;
const HEADER: usize = 56;
const ROW: usize = 250;
const TITLE: usize = 22;
const PANEL_H: usize = 180;
const LEFT: (usize, usize) = (100, 650);
const RIGHT: (usize, usize) = (770, 1100);

/// An RGB image drawn on the CPU; also used by `powder render` for its colour bar and
/// labels.
pub(crate) struct Canvas {
    pub(crate) w: usize,
    pub(crate) h: usize,
    /// Row-major RGB, 3 bytes per pixel.
    pub(crate) px: Vec<u8>,
}

/// A rectangle of the canvas and the data range it shows (also `powder bench`'s plots,
/// which pass log10 of their data).
#[derive(Clone, Copy)]
pub(crate) struct Frame {
    pub(crate) x0: usize,
    pub(crate) x1: usize,
    pub(crate) y0: usize,
    pub(crate) y1: usize,
    pub(crate) t0: f64,
    pub(crate) t1: f64,
    pub(crate) v0: f64,
    pub(crate) v1: f64,
}

impl Frame {
    pub(crate) fn x(&self, t: f64) -> f64 {
        self.x0 as f64 + (t - self.t0) / (self.t1 - self.t0) * (self.x1 - self.x0) as f64
    }
    pub(crate) fn y(&self, v: f64) -> f64 {
        let v = v.clamp(self.v0, self.v1);
        self.y1 as f64 - (v - self.v0) / (self.v1 - self.v0) * (self.y1 - self.y0) as f64
    }
    fn t_at(&self, x: usize) -> f64 {
        self.t0 + (x - self.x0) as f64 / (self.x1 - self.x0) as f64 * (self.t1 - self.t0)
    }
}

impl Canvas {
    pub(crate) fn new(w: usize, h: usize) -> Canvas {
        Canvas {
            w,
            h,
            px: vec![255; w * h * 3],
        }
    }

    pub(crate) fn set(&mut self, x: i64, y: i64, c: Rgb) {
        if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
            let i = (y as usize * self.w + x as usize) * 3;
            self.px[i..i + 3].copy_from_slice(&c);
        }
    }

    pub(crate) fn rect(&mut self, x0: usize, y0: usize, x1: usize, y1: usize, c: Rgb) {
        for y in y0..y1.min(self.h) {
            for x in x0..x1.min(self.w) {
                self.set(x as i64, y as i64, c);
            }
        }
    }

    pub(crate) fn outline(&mut self, f: &Frame, c: Rgb) {
        for x in f.x0..=f.x1 {
            self.set(x as i64, f.y0 as i64, c);
            self.set(x as i64, f.y1 as i64, c);
        }
        for y in f.y0..=f.y1 {
            self.set(f.x0 as i64, y as i64, c);
            self.set(f.x1 as i64, y as i64, c);
        }
    }

    /// A line `thick` pixels wide (Bresenham), clipped to the frame.
    pub(crate) fn line(&mut self, f: &Frame, a: (f64, f64), b: (f64, f64), c: Rgb, thick: i64) {
        if ![a.0, a.1, b.0, b.1].iter().all(|v| v.is_finite()) {
            return;
        }
        let (mut x, mut y) = (a.0.round() as i64, a.1.round() as i64);
        let (x1, y1) = (b.0.round() as i64, b.1.round() as i64);
        let (dx, dy) = ((x1 - x).abs(), -(y1 - y).abs());
        let (sx, sy) = (if x < x1 { 1 } else { -1 }, if y < y1 { 1 } else { -1 });
        let mut err = dx + dy;
        loop {
            for ox in 0..thick {
                for oy in 0..thick {
                    let (px, py) = (x + ox, y + oy);
                    if px >= f.x0 as i64
                        && px <= f.x1 as i64
                        && py >= f.y0 as i64
                        && py <= f.y1 as i64
                    {
                        self.set(px, py, c);
                    }
                }
            }
            if x == x1 && y == y1 {
                break;
            }
            let e2 = 2 * err;
            if e2 >= dy {
                err += dy;
                x += sx;
            }
            if e2 <= dx {
                err += dx;
                y += sy;
            }
        }
    }

    pub(crate) fn marker(&mut self, p: (f64, f64), r: i64, c: Rgb) {
        if !(p.0.is_finite() && p.1.is_finite()) {
            return;
        }
        let (x, y) = (p.0.round() as i64, p.1.round() as i64);
        for dy in -r..=r {
            for dx in -r..=r {
                self.set(x + dx, y + dy, c);
            }
        }
    }

    /// ASCII text in the 8x8 font, top-left at (x, y).
    pub(crate) fn text(&mut self, x: usize, y: usize, s: &str, c: Rgb) {
        self.text_scaled(x, y, s, c, 1);
    }

    /// ASCII text in the 8x8 font magnified `scale` times (each glyph `8 scale` pixels
    /// square), top-left at (x, y).
    pub(crate) fn text_scaled(&mut self, x: usize, y: usize, s: &str, c: Rgb, scale: usize) {
        let scale = scale.max(1);
        for (k, ch) in s.chars().enumerate() {
            let code = if ch.is_ascii() {
                ch as usize
            } else {
                b'?' as usize
            };
            let glyph = font8x8::legacy::BASIC_LEGACY[code];
            for (row, bits) in glyph.iter().enumerate() {
                for col in 0..8 {
                    if bits & (1 << col) != 0 {
                        let (gx, gy) = (x + scale * (8 * k + col), y + scale * row);
                        self.rect(gx, gy, gx + scale, gy + scale, c);
                    }
                }
            }
        }
    }

    pub(crate) fn text_right(&mut self, x_end: usize, y: usize, s: &str, c: Rgb) {
        self.text(x_end.saturating_sub(8 * s.len()), y, s, c);
    }

    pub(crate) fn text_center(&mut self, x_mid: usize, y: usize, s: &str, c: Rgb) {
        self.text(x_mid.saturating_sub(4 * s.len()), y, s, c);
    }

    /// Writes the image as an 8-bit RGB PNG (no time or text chunks, so the same pixels give
    /// the same bytes).
    pub(crate) fn save(&self, path: &Path) -> Result<()> {
        let err = |e: String| Error::Io(format!("cannot write image {}: {e}", path.display()));
        let file = std::fs::File::create(path).map_err(|e| err(e.to_string()))?;
        let mut enc =
            png::Encoder::new(std::io::BufWriter::new(file), self.w as u32, self.h as u32);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let mut w = enc.write_header().map_err(|e| err(e.to_string()))?;
        w.write_image_data(&self.px)
            .map_err(|e| err(e.to_string()))?;
        w.finish().map_err(|e| err(e.to_string()))
    }
}

/// Axis ticks: 3 values across the frame, labelled.
fn axes(cv: &mut Canvas, f: &Frame, y_labels: &[(f64, String)]) {
    cv.outline(f, GREY);
    for (v, label) in y_labels {
        let y = f.y(*v).round() as usize;
        for x in f.x0 + 1..f.x1 {
            if x % 4 == 0 {
                cv.set(x as i64, y as i64, LIGHT);
            }
        }
        cv.text_right(f.x0 - 4, y.saturating_sub(4), label, BLACK);
    }
    for k in 0..3 {
        let t = f.t0 + (f.t1 - f.t0) * k as f64 / 2.0;
        let x = f.x(t).round() as usize;
        for y in f.y1..f.y1 + 4 {
            cv.set(x as i64, y as i64, GREY);
        }
        let label = fmt_g(t);
        match k {
            0 => cv.text(x, f.y1 + 6, &label, BLACK),
            2 => cv.text_right(x, f.y1 + 6, &label, BLACK),
            _ => cv.text_center(x, f.y1 + 6, &label, BLACK),
        }
    }
}

/// A tick label with enough significant digits (4 at least) to tell apart ticks `step`
/// apart.
fn tick(x: f64, step: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    let e = x.abs().log10().floor() as i32;
    let sig = if step > 0.0 && step.is_finite() {
        ((x.abs() / step).log10().ceil() as i32 + 2).clamp(4, 12)
    } else {
        4
    };
    let trim = |m: &str| {
        if m.contains('.') {
            m.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            m.to_string()
        }
    };
    if !(-3..5).contains(&e) {
        let s = format!("{x:.*e}", (sig - 1) as usize);
        match s.split_once('e') {
            Some((m, exp)) => format!("{}e{exp}", trim(m)),
            None => s,
        }
    } else {
        trim(&format!("{x:.*}", (sig - 1 - e).max(0) as usize))
    }
}

fn draw_row(cv: &mut Canvas, top: usize, c: &CurveResult) {
    let n = c.samples.len();
    let pass = c.pass();
    let unit = match c.unit.as_str() {
        "" | "1" => String::new(),
        u => format!(" [{u}]"),
    };
    let title = format!("{}{unit}", c.name);
    cv.text(10, top + 4, &title, BLACK);
    let verdict = if pass {
        format!("pass ({n} samples)")
    } else {
        let first = c.first_outside().map(|s| fmt_g(s.t)).unwrap_or_default();
        format!(
            "FAIL: {} of {n} outside, first at t = {first} s",
            c.outside_count()
        )
    };
    cv.text(
        10 + 8 * (title.len() + 3),
        top + 4,
        &verdict,
        if pass { GREEN } else { RED },
    );
    cv.text_center(
        (RIGHT.0 + RIGHT.1) / 2,
        top + 4,
        "deviation / band half-width",
        BLACK,
    );
    if n == 0 {
        return;
    }
    let (t0, mut t1) = (c.samples[0].t, c.samples[n - 1].t);
    if t1 <= t0 {
        t1 = t0 + 1.0;
    }
    let ts: Vec<f64> = c.samples.iter().map(|s| s.t).collect();
    let lower: Vec<f64> = c.samples.iter().map(|s| s.lower).collect();
    let upper: Vec<f64> = c.samples.iter().map(|s| s.upper).collect();

    // Left: values over the band.
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for s in &c.samples {
        for v in [s.lower, s.upper, s.expected, s.value] {
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    }
    let pad = if hi > lo {
        0.06 * (hi - lo)
    } else {
        (hi.abs() * 1e-6).max(1e-300)
    };
    let (y0, y1) = (top + TITLE + 8, top + TITLE + 8 + PANEL_H);
    let f = Frame {
        x0: LEFT.0,
        x1: LEFT.1,
        y0,
        y1,
        t0,
        t1,
        v0: lo - pad,
        v1: hi + pad,
    };
    for x in f.x0 + 1..f.x1 {
        let t = f.t_at(x);
        let (a, b) = (
            f.y(interpolate(&ts, &upper, t)),
            f.y(interpolate(&ts, &lower, t)),
        );
        let (a, b) = (
            a.round().max(f.y0 as f64) as usize,
            b.round().min(f.y1 as f64) as usize,
        );
        for y in a..=b {
            cv.set(x as i64, y as i64, BAND);
        }
    }
    let mid = (f.v0 + f.v1) / 2.0;
    let step = (f.v1 - f.v0) / 2.0;
    axes(
        cv,
        &f,
        &[
            (f.v1, tick(f.v1, step)),
            (mid, tick(mid, step)),
            (f.v0, tick(f.v0, step)),
        ],
    );
    for w in c.samples.windows(2) {
        let p = |s: &super::Sample, v: f64| (f.x(s.t), f.y(v));
        cv.line(
            &f,
            p(&w[0], w[0].expected),
            p(&w[1], w[1].expected),
            BLUE,
            2,
        );
        cv.line(&f, p(&w[0], w[0].value), p(&w[1], w[1].value), BLACK, 1);
    }
    for s in &c.samples {
        let (x, y) = (f.x(s.t), f.y(s.value));
        if s.inside() {
            cv.marker((x, y), 1, BLACK);
        } else {
            cv.marker((x, y), 3, RED);
        }
    }

    // Right: deviation in band units; the band is [-1, 1].
    let umax = c
        .samples
        .iter()
        .map(|s| s.band_units().abs())
        .filter(|u| u.is_finite())
        .fold(0.0f64, f64::max);
    let lim = (umax * 1.1).clamp(1.5, 20.0);
    let g = Frame {
        x0: RIGHT.0,
        x1: RIGHT.1,
        y0,
        y1,
        t0,
        t1,
        v0: -lim,
        v1: lim,
    };
    let (ya, yb) = (g.y(1.0).round() as usize, g.y(-1.0).round() as usize);
    cv.rect(g.x0 + 1, ya, g.x1, yb + 1, BAND);
    if lim > 6.0 {
        axes(
            cv,
            &g,
            &[
                (lim, tick(lim, 1.0)),
                (0.0, "0".into()),
                (-lim, tick(-lim, 1.0)),
            ],
        );
    } else {
        axes(
            cv,
            &g,
            &[
                (lim, tick(lim, 1.0)),
                (1.0, "1".into()),
                (0.0, "0".into()),
                (-1.0, "-1".into()),
                (-lim, tick(-lim, 1.0)),
            ],
        );
    }
    let units: Vec<f64> = c
        .samples
        .iter()
        .map(|s| {
            let u = s.band_units();
            if u.is_nan() { lim } else { u.clamp(-lim, lim) }
        })
        .collect();
    for k in 1..n {
        cv.line(
            &g,
            (g.x(ts[k - 1]), g.y(units[k - 1])),
            (g.x(ts[k]), g.y(units[k])),
            BLACK,
            1,
        );
    }
    for (k, s) in c.samples.iter().enumerate() {
        let p = (g.x(s.t), g.y(units[k]));
        if s.inside() {
            cv.marker(p, 1, BLACK);
        } else {
            cv.marker(p, 3, RED);
        }
    }
    cv.text_center((LEFT.0 + LEFT.1) / 2, y1 + 18, "t [s]", GREY);
    cv.text_center((RIGHT.0 + RIGHT.1) / 2, y1 + 18, "t [s]", GREY);
}

/// Draws the check into `path`.
pub fn draw(golden: &Golden, log: &LogCurves, o: &Outcome, path: &Path) -> Result<()> {
    let rows = o.curves.len().max(1);
    let mut cv = Canvas::new(WIDTH, HEADER + rows * ROW);
    cv.rect(0, 0, WIDTH, HEADER - 8, [246, 246, 246]);
    let name = |p: &Path| {
        p.file_name()
            .map(|f| f.to_string_lossy().into_owned())
            .unwrap_or_default()
    };
    let verdict = if o.pass() { "PASS" } else { "FAIL" };
    cv.text(
        10,
        8,
        &format!(
            "powder check  {}  against the golden of scene {:?}",
            name(&log.path),
            golden.scene.name
        ),
        BLACK,
    );
    cv.text(WIDTH - 60, 8, verdict, if o.pass() { GREEN } else { RED });
    cv.text(
        10,
        26,
        &format!(
            "golden: {} {}   log: {} {}",
            golden.made_on.backend,
            golden.made_on.precision,
            log.run_value("backend"),
            log.run_value("precision")
        ),
        GREY,
    );
    // Legend.
    let lx = 560;
    cv.rect(lx, 26, lx + 20, 34, BAND);
    cv.text(lx + 24, 26, "band", BLACK);
    cv.rect(lx + 80, 29, lx + 100, 31, BLUE);
    cv.text(lx + 104, 26, "golden", BLACK);
    cv.rect(lx + 170, 29, lx + 190, 30, BLACK);
    cv.text(lx + 194, 26, "log", BLACK);
    cv.marker((lx as f64 + 240.0, 30.0), 3, RED);
    cv.text(lx + 250, 26, "outside the band", BLACK);
    for (k, c) in o.curves.iter().enumerate() {
        draw_row(&mut cv, HEADER + k * ROW, c);
    }
    cv.save(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(tick(0.0, 1.0), "0");
        assert_eq!(tick(0.13252134, 0.01), "0.1325");
        assert_eq!(tick(0.13252134, 1e-7), "0.13252134");
        assert_eq!(tick(12.5, 1.0), "12.5");
        assert_eq!(tick(1.234567e-7, 1e-8), "1.235e-7");
        assert!(tick(-123456.0, 1000.0).len() <= 10);
    }
}
