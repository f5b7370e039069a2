//! Comparing a log's curve with a golden curve and its band.
//!
//! The comparison runs at the golden's sample times. The log's value there is its own
//! sample when it has one at that time (the normal case: both runs sample at the same
//! multiples of `output.diagnostics_every`), else linear interpolation between its two
//! neighbours. The band at time t is
//!
//! ```text
//!   [ min over s in W(t) of g(s) - tol(g(s)),  max over s in W(t) of g(s) + tol(g(s)) ]
//!   tol(g) = atol + rtol |g|,   W(t) = [t - time_shift, t + time_shift] within the golden
//! ```
//!
//! with g linear between golden samples, so with a time shift the band is the envelope of
//! the golden curve moved up to `time_shift` either way, widened by the tolerance.

use super::format::Tolerance;

/// Two sample times closer than this are the same time [s relative to max(1, |t|)]:
/// both come from the same f64 clock, sample intervals are many orders larger.
const SAME_TIME: f64 = 1e-9;

fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= SAME_TIME * a.abs().max(b.abs()).max(1.0)
}

/// One compared sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Golden sample time [s].
    pub t: f64,
    /// The log's value at `t`.
    pub value: f64,
    /// The golden's value at `t`.
    pub expected: f64,
    /// The band at `t`.
    pub lower: f64,
    pub upper: f64,
    /// True when the log had no sample at `t` and `value` is interpolated.
    pub interpolated: bool,
}

impl Sample {
    /// True when `value` lies in the band (a NaN never does).
    pub fn inside(&self) -> bool {
        self.value >= self.lower && self.value <= self.upper
    }

    /// Signed deviation in units of the band's half-width on that side: in [-1, 1] inside
    /// the band, beyond outside. Infinite outside a band of zero width.
    pub fn band_units(&self) -> f64 {
        let d = self.value - self.expected;
        if d == 0.0 {
            return 0.0;
        }
        let half = if d > 0.0 {
            self.upper - self.expected
        } else {
            self.expected - self.lower
        };
        if half > 0.0 {
            d / half
        } else {
            d.signum() * f64::INFINITY
        }
    }

    /// value - expected.
    pub fn deviation(&self) -> f64 {
        self.value - self.expected
    }

    /// (value - expected) / |expected|, `None` when expected is 0.
    pub fn relative(&self) -> Option<f64> {
        (self.expected != 0.0).then(|| (self.value - self.expected) / self.expected.abs())
    }
}

/// A curve compared sample by sample.
#[derive(Clone, Debug)]
pub struct CurveResult {
    pub name: String,
    pub unit: String,
    pub tolerance: Tolerance,
    /// Compared samples, at the golden times the log covers.
    pub samples: Vec<Sample>,
}

impl CurveResult {
    /// True when every sample is inside its band.
    pub fn pass(&self) -> bool {
        self.samples.iter().all(Sample::inside)
    }

    /// The first sample outside its band.
    pub fn first_outside(&self) -> Option<&Sample> {
        self.samples.iter().find(|s| !s.inside())
    }

    /// Number of samples outside their band.
    pub fn outside_count(&self) -> usize {
        self.samples.iter().filter(|s| !s.inside()).count()
    }

    /// The sample furthest out in band units (a NaN value counts as furthest).
    pub fn worst(&self) -> Option<&Sample> {
        let key = |s: &Sample| {
            let u = s.band_units().abs();
            if u.is_nan() { f64::INFINITY } else { u }
        };
        let mut best: Option<&Sample> = None;
        for s in &self.samples {
            if best.is_none_or(|b| key(s) > key(b)) {
                best = Some(s);
            }
        }
        best
    }

    /// Number of samples whose log value was interpolated.
    pub fn interpolated_count(&self) -> usize {
        self.samples.iter().filter(|s| s.interpolated).count()
    }
}

/// Value of the piecewise-linear curve (ts, vs) at t, clamped to its ends.
pub fn interpolate(ts: &[f64], vs: &[f64], t: f64) -> f64 {
    let n = ts.len();
    if n == 0 {
        return f64::NAN;
    }
    if t <= ts[0] {
        return vs[0];
    }
    if t >= ts[n - 1] {
        return vs[n - 1];
    }
    let j = ts.partition_point(|&x| x <= t); // ts[j-1] <= t < ts[j]
    let (t0, t1, v0, v1) = (ts[j - 1], ts[j], vs[j - 1], vs[j]);
    if t1 == t0 {
        return v0;
    }
    v0 + (v1 - v0) * ((t - t0) / (t1 - t0))
}

/// The log's value at t: its own sample if it has one there, else interpolated; `None`
/// when t lies outside the log's time range.
pub fn log_value(ts: &[f64], vs: &[f64], t: f64) -> Option<(f64, bool)> {
    let (&first, &last) = (ts.first()?, ts.last()?);
    let j = ts.partition_point(|&x| x < t);
    for k in [j.wrapping_sub(1), j] {
        if let Some(&tk) = ts.get(k)
            && same_time(tk, t)
        {
            return Some((vs[k], false));
        }
    }
    if t < first || t > last {
        return None;
    }
    Some((interpolate(ts, vs, t), true))
}

/// The band at golden sample i.
pub fn band(ts: &[f64], gs: &[f64], tol: &Tolerance, i: usize) -> (f64, f64) {
    let g = gs[i];
    let w = tol.width(g);
    let (mut lo, mut hi) = (g - w, g + w);
    if tol.time_shift > 0.0 {
        let (a, b) = (ts[i] - tol.time_shift, ts[i] + tol.time_shift);
        let mut visit = |x: f64| {
            let w = tol.width(x);
            lo = lo.min(x - w);
            hi = hi.max(x + w);
        };
        visit(interpolate(ts, gs, a));
        visit(interpolate(ts, gs, b));
        let from = ts.partition_point(|&x| x < a);
        for j in from..ts.len() {
            if ts[j] > b {
                break;
            }
            visit(gs[j]);
        }
    }
    (lo, hi)
}

/// Compares the log curve (lt, lv) with the golden curve (gt, gv) at every golden time the
/// log covers.
pub fn compare(
    name: &str,
    unit: &str,
    tol: &Tolerance,
    gt: &[f64],
    gv: &[f64],
    lt: &[f64],
    lv: &[f64],
) -> CurveResult {
    let mut samples = Vec::with_capacity(gt.len());
    for i in 0..gt.len() {
        let Some((value, interpolated)) = log_value(lt, lv, gt[i]) else {
            continue;
        };
        let (lower, upper) = band(gt, gv, tol, i);
        samples.push(Sample {
            t: gt[i],
            value,
            expected: gv[i],
            lower,
            upper,
            interpolated,
        });
    }
    CurveResult {
        name: name.into(),
        unit: unit.into(),
        tolerance: tol.clone(),
        samples,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tol(rtol: f64, atol: f64, time_shift: f64) -> Tolerance {
        Tolerance {
            rtol,
            atol,
            time_shift,
            why: String::new(),
        }
    }

    #[test]
    fn identical_curves_pass_with_zero_deviation() {
        let t = [0.0, 0.1, 0.2];
        let v = [1.0, 2.0, 3.0];
        let r = compare("x", "", &tol(0.0, 0.0, 0.0), &t, &v, &t, &v);
        assert!(r.pass());
        assert_eq!(r.worst().unwrap().band_units(), 0.0);
        assert_eq!(r.interpolated_count(), 0);
    }

    #[test]
    fn band_is_atol_plus_rtol_times_expected() {
        let t = [0.0, 1.0];
        let g = [100.0, -100.0];
        let tl = tol(0.01, 0.5, 0.0);
        assert_eq!(band(&t, &g, &tl, 0), (98.5, 101.5));
        assert_eq!(band(&t, &g, &tl, 1), (-101.5, -98.5));
        let inside = compare("x", "", &tl, &t, &g, &t, &[101.5, -98.5]);
        assert!(inside.pass());
        let out = compare("x", "", &tl, &t, &g, &t, &[100.0, -98.4]);
        assert!(!out.pass());
        let s = out.first_outside().unwrap();
        assert_eq!(s.t, 1.0);
        assert!((s.band_units() - 1.6 / 1.5).abs() < 1e-12);
        assert_eq!(out.outside_count(), 1);
    }

    #[test]
    fn time_shift_accepts_a_lagging_curve() {
        // A ramp, and the same ramp 0.1 s late.
        let t: Vec<f64> = (0..=10).map(|i| i as f64 * 0.1).collect();
        let g: Vec<f64> = t.to_vec();
        let late: Vec<f64> = t.iter().map(|&x| (x - 0.1f64).max(0.0)).collect();
        assert!(!compare("x", "", &tol(0.0, 0.01, 0.0), &t, &g, &t, &late).pass());
        assert!(compare("x", "", &tol(0.0, 0.01, 0.1), &t, &g, &t, &late).pass());
        // Half the shift is not enough.
        assert!(!compare("x", "", &tol(0.0, 0.01, 0.05), &t, &g, &t, &late).pass());
        // The shifted band at 0.5 spans g(0.4) .. g(0.6) plus the tolerance.
        let (lo, hi) = band(&t, &g, &tol(0.0, 0.01, 0.1), 5);
        assert!(
            (lo - 0.39).abs() < 1e-12 && (hi - 0.61).abs() < 1e-12,
            "{lo} {hi}"
        );
        // An interior peak: the shifted band reaches the peak from both sides.
        let peak = [0.0, 1.0, 0.0];
        let tp = [0.0, 1.0, 2.0];
        let (lo, hi) = band(&tp, &peak, &tol(0.0, 0.0, 0.5), 0);
        assert_eq!((lo, hi), (0.0, 0.5));
    }

    #[test]
    fn log_values_at_other_times_are_interpolated() {
        let gt = [0.0, 0.5, 1.0];
        let gv = [0.0, 0.5, 1.0];
        let lt = [0.0, 0.25, 0.75, 1.0];
        let lv = [0.0, 0.25, 0.75, 1.0];
        let r = compare("x", "", &tol(0.0, 1e-12, 0.0), &gt, &gv, &lt, &lv);
        assert!(r.pass());
        assert_eq!(r.interpolated_count(), 1);
        // Times that differ by rounding are the same time.
        assert_eq!(
            log_value(&[0.0, 0.1 + 0.2], &[1.0, 2.0], 0.3),
            Some((2.0, false))
        );
        // Outside the log's range: no value.
        assert_eq!(log_value(&[0.0, 0.5], &[1.0, 2.0], 0.75), None);
    }

    #[test]
    fn nan_is_outside_and_worst() {
        let t = [0.0, 1.0];
        let r = compare(
            "x",
            "",
            &tol(0.1, 1.0, 0.0),
            &t,
            &[1.0, 1.0],
            &t,
            &[1.5, f64::NAN],
        );
        assert!(!r.pass());
        assert_eq!(r.first_outside().unwrap().t, 1.0);
        assert_eq!(r.worst().unwrap().t, 1.0);
    }

    #[test]
    fn zero_width_band_only_accepts_the_exact_value() {
        let t = [0.0];
        let r = compare("x", "", &tol(0.0, 0.0, 0.0), &t, &[2.0], &t, &[2.0 + 1e-15]);
        assert!(!r.pass());
        assert!(r.worst().unwrap().band_units().is_infinite());
    }
}
