//! The perceptual colormap particles and maps are coloured with (`powder render`, `peaks`,
//! `replay` and the live `simulate` views).
//!
//! Viridis (Stefan van der Walt, Nathaniel Smith and Eric Firing, 2015), the matplotlib
//! default: perceptually uniform, readable in grey scale and by the common forms of colour
//! blindness. The table below holds 11 of the 256 entries of its published data table (the
//! `_viridis_data` list of the `mpl-colormaps` project, released under CC0), those matplotlib
//! returns for `viridis(k / 10)`, k = 0..10 (entries 0, 25, 51, 76, 102, 128, 153, 179, 204,
//! 230 and 255); values in between are interpolated linearly in sRGB, which keeps within
//! about one 8-bit step of the full table.

/// A colour in 8-bit sRGB.
pub type Rgb = [u8; 3];

/// Viridis at t = 0, 0.1, ..., 1 (sRGB, 0..1).
const VIRIDIS: [[f32; 3]; 11] = [
    [0.267004, 0.004874, 0.329415],
    [0.282623, 0.140926, 0.457517],
    [0.253935, 0.265254, 0.529983],
    [0.206756, 0.371758, 0.553117],
    [0.163625, 0.471133, 0.558148],
    [0.127568, 0.566949, 0.550556],
    [0.134692, 0.658636, 0.517649],
    [0.266941, 0.748751, 0.440573],
    [0.477504, 0.821444, 0.318195],
    [0.741388, 0.873449, 0.149561],
    [0.993248, 0.906157, 0.143936],
];

/// The colour of `t` in [0, 1] (clamped; NaN maps to 0).
pub fn viridis(t: f64) -> Rgb {
    let t = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) };
    let x = t * (VIRIDIS.len() - 1) as f64;
    let i = (x.floor() as usize).min(VIRIDIS.len() - 2);
    let f = (x - i as f64) as f32;
    let (a, b) = (VIRIDIS[i], VIRIDIS[i + 1]);
    let c = |k: usize| ((a[k] + (b[k] - a[k]) * f) * 255.0).round().clamp(0.0, 255.0) as u8;
    [c(0), c(1), c(2)]
}

/// A value range mapped onto the colormap. A range of zero width (a uniform field) is
/// widened upwards, so every particle takes the colormap's low end and the bar still has two
/// different labels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    pub lo: f64,
    pub hi: f64,
}

impl Range {
    /// A `--range LO:HI` option (render, replay): finite bounds with LO < HI.
    pub fn parse(s: &str) -> crate::Result<Range> {
        let bad = || crate::Error::input(format!("--range {s}: give LO:HI with LO < HI, e.g. 0:2.5"));
        let (lo, hi) = s.split_once(':').ok_or_else(bad)?;
        let (lo, hi): (f64, f64) = (lo.trim().parse().map_err(|_| bad())?, hi.trim().parse().map_err(|_| bad())?);
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return Err(bad());
        }
        Ok(Range { lo, hi })
    }

    /// The range of `values` (NaN and infinities ignored); `None` when none is finite.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Range> {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for v in values.into_iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        (lo <= hi).then(|| Range { lo, hi }.widened())
    }

    /// The same range, with a zero width widened to a small positive one.
    pub fn widened(self) -> Range {
        if self.hi > self.lo {
            return self;
        }
        let w = (self.lo.abs() * 0.01).max(1e-6);
        Range { lo: self.lo, hi: self.lo + w }
    }

    /// Where `v` falls in the range, 0 at `lo` and 1 at `hi`.
    pub fn unit(&self, v: f64) -> f64 {
        (v - self.lo) / (self.hi - self.lo)
    }

    /// The colour of `v`.
    pub fn color(&self, v: f64) -> Rgb {
        viridis(self.unit(v))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_parse() {
        assert_eq!(Range::parse("-1:2.5").unwrap(), Range { lo: -1.0, hi: 2.5 });
        assert!(Range::parse("2:1").is_err());
        assert!(Range::parse("0:inf").is_err());
        assert!(Range::parse("1").is_err());
    }

    #[test]
    fn ends_and_clamping() {
        assert_eq!(viridis(0.0), [68, 1, 84]);
        assert_eq!(viridis(1.0), [253, 231, 37]);
        assert_eq!(viridis(-3.0), viridis(0.0));
        assert_eq!(viridis(7.0), viridis(1.0));
        assert_eq!(viridis(f64::NAN), viridis(0.0));
        assert_eq!(viridis(0.5), [33, 145, 140]);
    }

    #[test]
    fn lightness_increases() {
        // Viridis is monotonic in lightness; the sum of channels is a fair proxy here.
        let sums: Vec<u32> = (0..=100).map(|k| viridis(k as f64 / 100.0).iter().map(|&c| c as u32).sum()).collect();
        assert!(sums.windows(2).all(|w| w[1] + 2 >= w[0]), "{sums:?}");
        assert!(sums[100] > sums[0] + 300);
    }

    #[test]
    fn uniform_range_is_widened() {
        let r = Range::of([2.0, 2.0]).unwrap();
        assert_eq!(r.lo, 2.0);
        assert!(r.hi > 2.0);
        assert_eq!(r.color(2.0), viridis(0.0));
        assert!(Range::of([f64::NAN]).is_none());
        let r = Range::of([1.0, f64::NAN, 3.0]).unwrap();
        assert_eq!((r.lo, r.hi), (1.0, 3.0));
    }
}
