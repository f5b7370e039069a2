//! The references a bench run is scored against: an experiment (Martin & Moyce's dam
//! break) or an analytic solution (hydrostatic pressure, erf diffusion of a phi step).
//! The same measures the validation tests use, so a bench error means what a test bound
//! means.

use crate::record::ParticleFrame;
use crate::scene::Resolved;
use crate::record::Diagnostics;

/// Martin & Moyce (1952), Table 2 (n^2 = 2): T = t sqrt(2g/a) against Z = front / a.
const MARTIN_MOYCE: &str = include_str!("../../tests/data/martin_moyce_1952_front.csv");
/// The experiment's gate took time to lift: its clock runs ahead by this dT (see the data
/// file and tests/dam_break.rs).
pub const GATE_SHIFT: f64 = 0.175;

/// The experiment's (T, Z) points.
pub fn martin_moyce() -> Vec<(f64, f64)> {
    MARTIN_MOYCE
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('T'))
        .filter_map(|l| {
            let mut it = l.split(',').map(|v| v.trim().parse::<f64>());
            Some((it.next()?.ok()?, it.next()?.ok()?))
        })
        .collect()
}

/// Linear interpolation of (t, value) samples sorted by t (extrapolated past the ends).
pub fn interp(samples: &[(f64, f64)], t: f64) -> f64 {
    if samples.len() < 2 {
        return samples.first().map_or(f64::NAN, |s| s.1);
    }
    let k = samples.partition_point(|s| s.0 < t).clamp(1, samples.len() - 1);
    let (a, b) = (samples[k - 1], samples[k]);
    a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0)
}

/// Largest relative error of the dam-break front against Martin & Moyce over the
/// experiment's points that the run covers (T up to 3). `a` is the column width [m].
pub fn dam_break_front_error(diags: &[Diagnostics], a: f64, g: f64) -> f64 {
    let scale = (2.0 * g / a).sqrt();
    let front: Vec<(f64, f64)> = diags.iter().map(|d| (d.t * scale, d.front_position / a)).collect();
    let t_end = front.last().map_or(0.0, |f| f.0);
    martin_moyce()
        .into_iter()
        .filter(|&(t, _)| t > GATE_SHIFT && t <= 3.0 && t - GATE_SHIFT <= t_end + 1e-9)
        .map(|(t, z)| ((interp(&front, t - GATE_SHIFT) - z) / z).abs())
        .fold(f64::NAN, f64::max)
}

/// Worst deviation of the layer-mean pressure from rho0 g (H - y), relative to rho0 g H,
/// with each particle's pressure averaged over the frames of the last 40 % of the run (the
/// start-up sound waves average out), the top three layers left out (the summation
/// density is deficient at a free surface by construction).
pub fn hydrostatic_error(res: &Resolved, frames: &[ParticleFrame]) -> f64 {
    let p = &res.params;
    let g = p.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
    let height = res.fluid_pos.iter().map(|x| x[1]).fold(0.0, f64::max) + 0.5 * p.dx;
    let scale = p.rho0 * g * height;
    let late: Vec<&ParticleFrame> = frames.iter().filter(|f| f.t >= 0.6 * res.end_time).collect();
    let n = res.fluid_particles;
    if late.is_empty() || n == 0 {
        return f64::NAN;
    }
    let mut y = vec![0.0; n];
    let mut pr = vec![0.0; n];
    for f in &late {
        for i in 0..n.min(f.len()) {
            y[i] += f.position[i][1] as f64 / late.len() as f64;
            pr[i] += f.pressure[i] as f64 / late.len() as f64;
        }
    }
    let layers = (height / p.dx).round() as usize;
    let mut worst: f64 = 0.0;
    for l in 0..layers.saturating_sub(3) {
        let members: Vec<usize> = (0..n).filter(|&i| (y[i] / p.dx).floor() as usize == l).collect();
        if members.is_empty() {
            continue;
        }
        let ym = members.iter().map(|&i| y[i]).sum::<f64>() / members.len() as f64;
        let pm = members.iter().map(|&i| pr[i]).sum::<f64>() / members.len() as f64;
        worst = worst.max(((pm - p.rho0 * g * (height - ym)) / scale).abs());
    }
    worst
}

/// erf to ~1e-7 (Abramowitz & Stegun 7.1.26).
pub fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.3275911 * x.abs());
    let y = 1.0
        - (((((1.061405429 * t - 1.453152027) * t) + 1.421413741) * t - 0.284496736) * t + 0.254829592) * t * (-x * x).exp();
    if x >= 0.0 { y } else { -y }
}

/// phi(x, t) for phi = 1 on (0, L/2) of a period L and 0 elsewhere at t = 0, diffusing
/// with `kappa`: a sum of erf images.
pub fn erf_step(x: f64, t: f64, kappa: f64, period: f64) -> f64 {
    let s = (4.0 * kappa * t).sqrt();
    (-3..=3)
        .map(|n| {
            let shift = n as f64 * period;
            0.5 * (erf((x - shift) / s) - erf((x - 0.5 * period - shift) / s))
        })
        .sum()
}

/// RMS deviation of phi from the erf solution at the frame's time.
pub fn diffusion_error(f: &ParticleFrame, kappa: f64, period: f64) -> f64 {
    if f.is_empty() {
        return f64::NAN;
    }
    let sq: f64 = f
        .position
        .iter()
        .zip(&f.phi)
        .map(|(x, &phi)| (phi as f64 - erf_step(x[0] as f64, f.t, kappa, period)).powi(2))
        .sum();
    (sq / f.len() as f64).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_matches_known_values() {
        assert!((erf(0.5) - 0.520_499_877_8).abs() < 1e-6);
        assert!((erf(-1.0) + 0.842_700_792_9).abs() < 1e-6);
        // The step at t -> 0 is the step; mass is conserved for any t.
        assert!((erf_step(0.1, 1e-9, 1e-3, 0.4) - 1.0).abs() < 1e-9);
        let mass: f64 = (0..4000).map(|k| erf_step((k as f64 + 0.5) * 1e-4, 2.0, 1e-3, 0.4) * 1e-4).sum();
        assert!((mass - 0.2).abs() < 1e-6, "{mass}");
    }

    /// A vortex decaying exactly scores 0; one whose largest particle is 5 % too fast at one
    /// sample scores 0.05.
    #[test]
    fn taylor_green_decay_is_scored() {
        let (u, nu, l) = (2.0, 0.01, 0.5);
        let mut diags: Vec<Diagnostics> = (0..50)
            .map(|k| {
                let t = 0.02 * k as f64;
                Diagnostics { t, max_speed: u * (-8.0 * std::f64::consts::PI.powi(2) * nu * t / (l * l)).exp(), ..Default::default() }
            })
            .collect();
        assert!(taylor_green_speed_error(&diags, u, nu, l) < 1e-12);
        diags[20].max_speed *= 1.05;
        assert!((taylor_green_speed_error(&diags, u, nu, l) - 0.05).abs() < 1e-12);
    }

    #[test]
    fn experiment_is_read() {
        let e = martin_moyce();
        assert!(e.len() >= 10 && e[0].1 >= 1.0);
        // A front that is exactly the experiment (shifted by the gate) scores 0.
        let (a, g) = (0.05715, 9.81);
        let scale = (2.0f64 * g / a).sqrt();
        let diags: Vec<Diagnostics> = (0..400)
            .map(|k| {
                let t = k as f64 * 0.001;
                let z = interp(&e, t * scale + GATE_SHIFT);
                Diagnostics { t, front_position: z * a, ..Default::default() }
            })
            .collect();
        assert!(dam_break_front_error(&diags, a, g) < 5e-3);
    }
}

/// The lock exchange's front Froude number U / sqrt(g' H): the slope of a least-squares
/// line through the dense front (`core_front`) over T = t sqrt(g'/H) in [1, 2.5], or in
/// [T_end/3, T_end] for a run that ends before T = 2.5 (tests/gravity_current.rs fits the
/// same). NaN without a dense front or with fewer than three samples.
pub fn lock_exchange_froude(diags: &[Diagnostics], depth: f64, reduced_gravity: f64) -> f64 {
    let unit = (depth / reduced_gravity).sqrt();
    let t_end = diags.last().map_or(0.0, |d| d.t / unit);
    let (t0, t1) = if t_end >= 2.5 { (1.0, 2.5) } else { (t_end / 3.0, t_end) };
    let pts: Vec<(f64, f64)> = diags
        .iter()
        .filter(|d| (t0..=t1).contains(&(d.t / unit)))
        .filter_map(|d| Some((d.t / unit, d.core_front? / depth)))
        .collect();
    if pts.len() < 3 {
        return f64::NAN;
    }
    super::least_squares_slope(&pts).unwrap_or(f64::NAN)
}

/// The Taylor-Green vortex's exact largest speed U exp(-8 pi^2 nu t / L^2) (periodic square
/// of side L, u = U sin(2 pi x/L) cos(2 pi y/L), v = -U cos(2 pi x/L) sin(2 pi y/L)).
pub fn taylor_green_speed(speed: f64, viscosity: f64, length: f64, t: f64) -> f64 {
    speed * (-8.0 * std::f64::consts::PI.powi(2) * viscosity * t / (length * length)).exp()
}

/// The largest relative deviation of the sampled `max_speed` from [`taylor_green_speed`]
/// over the run (the measure: single particles' noise counts, not only the mean
/// decay). NaN without samples.
pub fn taylor_green_speed_error(diags: &[Diagnostics], speed: f64, viscosity: f64, length: f64) -> f64 {
    if diags.is_empty() {
        return f64::NAN;
    }
    diags.iter().map(|d| (d.max_speed / taylor_green_speed(speed, viscosity, length, d.t) - 1.0).abs()).fold(0.0, f64::max)
}
