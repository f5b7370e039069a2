//! Default tolerance bands, per diagnostic, and the curves a golden holds by default.
//!
//! The bands must hold across backends (the GPU in f32 on lavapipe or a real GPU, the CPU
//! reference in f64) and across harmless code changes (another summation order, a fused
//! multiply-add), and be as tight as that allows, so that a change of physics or numerics
//! fails. Measured on the bundled examples at CI size (tests/golden/scenes.txt, a few
//! hundred steps each), lavapipe f32 against the CPU reference f64, largest difference over
//! all samples:
//!
//! | curve | f32 vs f64 | perturbation (viscosity x2 in Poiseuille; artificial viscosity x5 in the dam break) |
//! |---|---|---|
//! | total_mass | 4e-8 relative | 0 |
//! | density_error_max | 1.2e-3 of its maximum; 1.4e-6 absolute where f64 reads 0 | 0.35 of its maximum (dam break) |
//! | density_error_mean | 1.2e-3 of its maximum | 0.14 (dam break) |
//! | kinetic_energy | 8e-4 relative (at small values), 2e-5 at the maximum; 1.2e-2 in the tank near rest | 0.36 (Poiseuille), 9e-3 (dam break) |
//! | potential_energy | 4e-7 relative | 7e-5 .. 8e-4 relative |
//! | max_speed | 6e-4 relative; 8e-3 in the tank near rest | 0.17 (Poiseuille), 0.02 (dam break) |
//! | front_position | 3e-4 particle spacings | 0.01 .. 0.02 spacings |
//!
//! The defaults below sit 5-20 times above the f32/f64 difference and below the effect of
//! the perturbations on at least one curve each. They are sized for short CI runs: in a long
//! run of a splashing flow, rounding differences grow (the flow is chaotic), and a golden
//! for it needs wider bands (`--rtol`) or a time-shift allowance (`--time-shift`).

use super::format::Tolerance;

/// Diagnostics that are bookkeeping rather than results: not in a golden unless named.
pub const NOT_BY_DEFAULT: &[&str] = &["step", "dt"];

/// Largest |value| of a curve.
fn scale(values: &[f64]) -> f64 {
    values.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// max - min of a curve.
fn range(values: &[f64]) -> f64 {
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if hi >= lo { hi - lo } else { 0.0 }
}

/// Scales of the run that absolute tolerances are measured against.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scales {
    /// Particle spacing [m].
    pub dx: f64,
    /// Energy the flow exchanges [J]: the larger of the kinetic energy's maximum and the
    /// potential energy's range. A fluid near rest (the hydrostatic tank) has a kinetic
    /// energy of about 1 % of that, the residual of pressure and gravity forces that nearly
    /// cancel, where f32 and f64 differ by about 1 %: judged on its own scale it would fail
    /// between backends, judged on the energy in play it does not.
    pub energy: f64,
    /// The matching speed [m/s]: the larger of the largest speed and sqrt(2 energy / mass).
    pub speed: f64,
}

impl Scales {
    /// From a log's curves (any of them may be missing).
    pub fn of(log: &super::curves::LogCurves, dx: f64) -> Scales {
        let ke = log.get("kinetic_energy").map_or(0.0, scale);
        let pe = log.get("potential_energy").map_or(0.0, range);
        let energy = ke.max(pe);
        let mass = log
            .get("total_mass")
            .and_then(|m| m.first().copied())
            .unwrap_or(0.0);
        let mut speed = log.get("max_speed").map_or(0.0, scale);
        if mass > 0.0 {
            speed = speed.max((2.0 * energy / mass).sqrt());
        }
        Scales { dx, energy, speed }
    }
}

/// The default band of curve `name` with golden values `values`, `sc` the run's scales.
/// Absolute parts are computed here and stored as plain numbers, so the golden file says
/// exactly what is checked.
pub fn tolerance(name: &str, values: &[f64], sc: &Scales) -> Tolerance {
    let s = scale(values);
    let dx = sc.dx;
    let (rtol, atol, why) = match name {
        "total_mass" => (
            1e-5,
            0.0,
            "mass is conserved exactly (constant particle masses); the f32 tree sum is good to \
             log2(N) 2^-24 (1.2e-6 at 1e6 particles), f32 vs f64 measured 4e-8"
                .to_string(),
        ),
        "density_error_max" | "density_error_mean" => (
            0.02,
            1e-5 + 0.005 * s,
            format!(
                "a maximum/mean over particles follows single particles: 2 % relative; absolute \
                 1e-5 (f32 resolves rho/rho0 - 1 to ~1e-6: a tank at rest reads 1.4e-6 in f32, 0 \
                 in f64) plus 0.5 % of the curve's largest value ({s:.3e}); f32 vs f64 measured \
                 1.2e-3 of it"
            ),
        ),
        "kinetic_energy" => (
            0.005,
            0.002 * sc.energy.max(s),
            format!(
                "0.5 % relative (f32 vs f64 measured 8e-4 at small values, 2e-5 at the \
                 maximum of a flow); absolute 0.2 % of the energy the flow exchanges ({:.3e} J, \
                 the larger of max kinetic and the potential energy's range), so a start from \
                 rest, or a tank at rest whose kinetic energy is 1 % of that and differs by 1 % \
                 between f32 and f64, does not fail on rounding",
                sc.energy.max(s)
            ),
        ),
        "potential_energy" => {
            let r = range(values);
            (
                1e-5,
                0.002 * r,
                format!(
                    "measured from the origin, so it carries a large constant: 1e-5 relative \
                     (f32 vs f64 measured 4e-7) plus 0.2 % of the curve's range ({r:.3e} J)"
                ),
            )
        }
        "internal_energy" => (
            0.02,
            0.002 * sc.energy.max(s),
            format!(
                "the elastic energy is second order in the compression (about 1e-3 to 1e-2), so f32 \
                 resolves it to a few 1e-4 of itself: 2 % relative, plus 0.2 % of the energy the \
                 flow exchanges ({:.3e} J) as for the kinetic energy",
                sc.energy.max(s)
            ),
        ),
        "total_energy" => {
            let r = range(values);
            (
                1e-5,
                0.002 * sc.energy.max(r),
                format!(
                    "carries the potential energy's constant (measured from the origin): 1e-5 \
                     relative, as potential_energy, plus 0.2 % of the energy the flow exchanges \
                     ({:.3e} J)",
                    sc.energy.max(r)
                ),
            )
        }
        "max_speed" => (
            0.01,
            0.002 * sc.speed.max(s),
            format!(
                "the fastest particle is noisier than the energy: 1 % relative (f32 vs f64 \
                 measured 6e-4 in flows, 8e-3 in a tank near rest); absolute 0.2 % of the run's \
                 speed scale ({:.3e} m/s, the larger of the top speed and sqrt(2 E / M))",
                sc.speed.max(s)
            ),
        ),
        "front_position" => (
            0.0,
            0.1 * dx,
            format!(
                "the front is one particle's coordinate: a tenth of the particle spacing \
                 (dx = {dx:.4e} m), far above rounding (f32 vs f64 measured 3e-4 dx) and below \
                 any physical change of the front"
            ),
        ),
        "snow_mass" | "air_mass" => (
            1e-5,
            0.0,
            "Fick mixing exchanges mass between particles in antisymmetric pairs, so each \
             phase's mass is conserved to rounding; the f32 sums are good to log2(N) 2^-24, \
             f32 vs f64 measured 1e-7"
                .to_string(),
        ),
        "core_front" | "cloud_front" | "cloud_height" => (
            0.0,
            0.1 * dx,
            format!(
                "a front or top is one particle's coordinate, like front_position: a tenth of \
                 the particle spacing (dx = {dx:.4e} m)"
            ),
        ),
        "phi_min" | "phi_max" => (
            0.0,
            1e-4,
            "phi is in [0, 1] and its extremes follow single particles; 1e-4, far above f32 \
             rounding of the mixing (1e-7) and below any visible over/undershoot"
                .to_string(),
        ),
        "dt" => (
            1e-3,
            0.0,
            "the step follows from the state through the CFL and force limits: 0.1 % \
             (f32 vs f64 measured 2e-5)"
                .to_string(),
        ),
        "step" => (
            0.0,
            1.0,
            "the sample times are fixed, so step counts agree up to one step where dt sits on a \
             rounding edge"
                .to_string(),
        ),
        _ => (
            0.01,
            0.001 * s,
            format!(
                "no curve-specific default for this diagnostic: 1 % relative plus 0.1 % of its \
                 largest value ({s:.3e}); tune with --rtol/--atol"
            ),
        ),
    };
    let mut why = why;
    if rtol * s == 0.0 && atol == 0.0 {
        why.push_str("; the curve is 0 throughout, so any nonzero value fails (set --atol)");
    }
    Tolerance {
        rtol,
        atol,
        time_shift: 0.0,
        why,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bands_are_finite_and_non_negative() {
        for name in [
            "total_mass",
            "density_error_max",
            "density_error_mean",
            "kinetic_energy",
            "potential_energy",
            "internal_energy",
            "total_energy",
            "max_speed",
            "front_position",
            "dt",
            "step",
            "something_new",
        ] {
            let sc = Scales {
                dx: 0.01,
                energy: 0.0,
                speed: 0.0,
            };
            let t = tolerance(name, &[0.0, 1.0, -3.0], &sc);
            assert!(t.rtol.is_finite() && t.rtol >= 0.0, "{name}");
            assert!(t.atol.is_finite() && t.atol >= 0.0, "{name}");
            assert_eq!(t.time_shift, 0.0);
            assert!(!t.why.is_empty());
        }
        let sc = Scales {
            dx: 0.01,
            energy: 0.0,
            speed: 0.0,
        };
        assert_eq!(tolerance("front_position", &[1.0], &sc).atol, 0.1 * 0.01);
        assert!((tolerance("potential_energy", &[5.0, 7.0], &sc).atol - 0.004).abs() < 1e-15);
        assert!(
            tolerance("kinetic_energy", &[0.0, 0.0], &sc)
                .why
                .contains("0 throughout")
        );
        // Near rest, kinetic energy is judged on the energy in play.
        let rest = Scales {
            dx: 0.01,
            energy: 1.0,
            speed: 2.0,
        };
        assert_eq!(tolerance("kinetic_energy", &[0.0, 0.01], &rest).atol, 0.002);
        assert_eq!(tolerance("max_speed", &[0.0, 0.1], &rest).atol, 0.004);
    }
}
