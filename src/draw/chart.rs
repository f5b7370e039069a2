//! What the plots of `powder check --plot` and `powder bench` share when `plotters` draws
//! them: the bundled font, painting into a [`Canvas`] (so they are written like every other
//! picture), log axes with a tick label at every 1, 2 and 5 times a power of ten, and tick
//! labels in powder's one number format.

use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::coord::combinators::WithKeyPoints;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::Canvas;
use super::number::sig;
use crate::{Error, Result};

/// DejaVu Sans cut down to ASCII and a few signs (font/LICENSE-DejaVu.txt). Bundled, so a
/// plot is the same pixels on every machine and needs no system font.
const FONT: &[u8] = include_bytes!("font/DejaVuSans-ascii.ttf");

/// The family plotters' own labels ask for; the bundled font is registered under it.
const SANS: &str = "sans-serif";

/// The drawing area a plot paints on.
pub type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

/// What painting a plot returns: plotters' errors, boxed (they are bugs, not bad input).
pub type Painted = std::result::Result<(), Box<dyn std::error::Error>>;

/// The bundled font, `size` pixels high, in `color`.
pub fn text(size: f64, color: RGBColor) -> TextStyle<'static> {
    (SANS, size).into_font().color(&color)
}

/// A white `width` x `height` canvas with `plot` drawn on it by plotters; `what` names the
/// plot in the error message.
pub fn paint(width: usize, height: usize, what: &str, plot: impl FnOnce(&Area) -> Painted) -> Result<Canvas> {
    register_font()?;
    let failed = |e: Box<dyn std::error::Error>| Error::Internal(format!("cannot draw {what}: {e}"));
    let mut px = vec![255u8; 3 * width * height];
    {
        let root = BitMapBackend::with_buffer(&mut px, (width as u32, height as u32)).into_drawing_area();
        plot(&root).map_err(failed)?;
        root.present().map_err(|e| failed(e.into()))?;
    }
    Ok(Canvas::from_rgb(width, height, px))
}

fn register_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| plotters::style::register_font(SANS, FontStyle::Normal, FONT).is_ok());
    if ok { Ok(()) } else { Err(Error::Internal("the bundled plot font cannot be read".into())) }
}

/// A linear axis over `lo..hi` with ticks at whole multiples of a round step (1, 2 or 5
/// times a power of ten), placed by powder rather than plotters: plotters' own ticks fail on
/// a range that is tiny or narrow beside its values (an energy of 1e-18 J, a mass that
/// barely moves), which leaves such an axis with one label. It is itself plotters'
/// coordinate for the axis.
#[derive(Clone)]
pub struct LinearAxis {
    pub lo: f64,
    pub hi: f64,
    pub ticks: Vec<f64>,
    /// Grid lines without labels, half way between the ticks.
    pub minor: Vec<f64>,
    /// Significant digits that tell neighbouring ticks apart (6 at least; trailing zeros are
    /// dropped anyway).
    digits: usize,
}

impl LinearAxis {
    /// About `count` (at most) ticks over `lo..hi`.
    pub fn new(lo: f64, hi: f64, count: usize) -> LinearAxis {
        let span = hi - lo;
        if !(span > 0.0 && span.is_finite()) {
            return LinearAxis { lo, hi, ticks: vec![lo], minor: Vec::new(), digits: 6 };
        }
        let raw = span / count.max(1) as f64;
        let decade = 10f64.powf(raw.log10().floor());
        let step = [1.0, 2.0, 5.0, 10.0].iter().map(|m| m * decade).find(|s| *s >= raw).unwrap_or(10.0 * decade);
        let multiples = |offset: f64| -> Vec<f64> {
            let first = (lo / step - offset).ceil() as i64;
            let last = (hi / step - offset).floor() as i64;
            (first..=last).map(|k| (k as f64 + offset) * step).collect()
        };
        let size = lo.abs().max(hi.abs());
        let digits = ((size / step).log10().ceil() as i64 + 2).clamp(6, 12) as usize;
        LinearAxis { lo, hi, ticks: multiples(0.0), minor: multiples(0.5), digits }
    }

    /// A tick's label.
    pub fn label(&self, v: &f64) -> String {
        sig(*v, self.digits)
    }
}

impl Ranged for LinearAxis {
    // Labels come from `label`; plotters' default (Debug) formatting only has to exist.
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        RangedCoordf64::from(self.lo..self.hi).map(v, limit)
    }

    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() { self.minor.clone() } else { self.ticks.clone() }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.lo..self.hi
    }
}

/// A log axis over the finite positive values it was made from.
pub struct LogAxis {
    /// The axis's ends (not their logarithms).
    pub lo: f64,
    pub hi: f64,
    /// Labelled ticks: 1, 2 and 5 times powers of ten, only the powers of ten where those
    /// would be more than 9.
    pub ticks: Vec<f64>,
    /// Grid lines without labels: every 1..9 times a power of ten on the axis.
    pub minor: Vec<f64>,
}

impl LogAxis {
    /// The range of the finite positive `values`, padded by a tenth of their span in decades
    /// and at least one decade wide, so that at least three ticks fall on it; 1..10 when
    /// there are none.
    pub fn of(values: impl IntoIterator<Item = f64>) -> LogAxis {
        let logs: Vec<f64> = values.into_iter().filter(|v| v.is_finite() && *v > 0.0).map(f64::log10).collect();
        let lo = logs.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = logs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let (l0, l1) = if lo.is_finite() {
            let (mid, half) = (0.5 * (lo + hi), (0.6 * (hi - lo)).max(0.5));
            (mid - half, mid + half)
        } else {
            (0.0, 1.0)
        };
        let on_axis = |v: f64| v.log10() >= l0 - 1e-12 && v.log10() <= l1 + 1e-12;
        let multiples = |ms: &[f64]| -> Vec<f64> {
            let mut out = Vec::new();
            for k in (l0.floor() as i32)..=(l1.ceil() as i32) {
                for &m in ms {
                    let v = m * 10f64.powi(k);
                    if on_axis(v) {
                        out.push(v);
                    }
                }
            }
            out
        };
        let mut ticks = multiples(&[1.0, 2.0, 5.0]);
        if ticks.len() > 9 {
            ticks = multiples(&[1.0]);
        }
        let minor = multiples(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]);
        LogAxis { lo: 10f64.powf(l0), hi: 10f64.powf(l1), ticks, minor }
    }

    /// The axis as plotters' coordinate, with its ticks and grid lines.
    pub fn coord(&self) -> WithKeyPoints<LogCoord<f64>> {
        (self.lo..self.hi).log_scale().with_key_points(self.ticks.clone()).with_light_points(self.minor.clone())
    }
}

/// A tick label on a log axis (the ticks are round, so 6 digits print them exactly).
pub fn log_label(v: &f64) -> String {
    sig(*v, 6)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_narrow_log_axis_still_has_three_labelled_ticks() {
        let a = LogAxis::of([0.031, 0.034]);
        assert!(a.ticks.len() >= 3, "{:?}", a.ticks);
        assert!(a.lo < 0.031 && a.hi > 0.034);
        let labels: Vec<String> = a.ticks.iter().map(log_label).collect();
        assert!(labels.iter().all(|l| l.len() <= 5), "{labels:?}");
    }

    #[test]
    fn a_long_log_axis_keeps_the_decades() {
        let a = LogAxis::of([1e-6, 1.0]);
        let labels: Vec<String> = a.ticks.iter().map(log_label).collect();
        assert!(labels.contains(&"1e-6".to_string()) && labels.contains(&"0.001".to_string()), "{labels:?}");
        assert!(a.ticks.len() <= 9 && a.minor.len() > a.ticks.len());
    }

    #[test]
    fn no_positive_value_gives_one_decade() {
        let a = LogAxis::of([0.0, f64::NAN, -1.0]);
        assert_eq!(a.ticks, vec![1.0, 2.0, 5.0, 10.0]);
    }

    #[test]
    fn linear_ticks_are_round_multiples() {
        let a = LinearAxis::new(-1.5, 1.5, 6);
        assert_eq!(a.ticks, vec![-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5]);
        let a = LinearAxis::new(-6.5e-20, 1.09e-18, 6);
        let labels: Vec<String> = a.ticks.iter().map(|v| a.label(v)).collect();
        assert_eq!(labels, ["0", "2e-19", "4e-19", "6e-19", "8e-19", "1e-18"]);
    }

    #[test]
    fn a_narrow_band_around_a_large_value_gets_distinct_labels() {
        let a = LinearAxis::new(-3.17147e-15, -3.16976e-15, 6);
        assert!(a.ticks.len() >= 3, "{:?}", a.ticks);
        let labels: Vec<String> = a.ticks.iter().map(|v| a.label(v)).collect();
        assert!(labels.windows(2).all(|w| w[0] != w[1]), "{labels:?}");
        assert!(labels.iter().all(|l| l.len() <= 12), "{labels:?}");
    }
}
