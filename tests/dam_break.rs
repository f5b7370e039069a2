//! Dam break against the experiment of Martin & Moyce (1952), "An experimental study of the
//! collapse of liquid columns on a rigid horizontal plane", Phil. Trans. R. Soc. Lond. A
//! 244(882) 312-324, Table 2 (n^2 = 2, a = 2.25 in), as transcribed in
//! tests/data/martin_moyce_1952_front.csv, in 2-D (examples/dam_break_2d.toml).
//!
//! Dimensionless front Z = x_front / a against T = t sqrt(2 g / a). The experiment's gate
//! took time to lift, so its clock starts early: as is common practice (see the data file),
//! the simulated time is shifted by dT = +0.175 before comparing, i.e. Z_sim(T - 0.175) is
//! compared with Z_exp(T). Without the shift the simulated front leads by up to ~17 %.
//!
//! What 2-D shows (measured on the CPU reference, T <= 3, the example's Riemann
//! dissipation): the front converges with resolution (successive differences 3.9 % from
//! a/10 to a/20 and 2.4 % to a/40, order 0.71; with the artificial viscosity alpha = 0.02
//! the example had before, 4.3 %, 2.2 % and 1.1 % to a/80, first order), to a curve that
//! trails the experiment by 7-8 % at its first point (T = 0.41) and leads it by up to 7 %
//! near T = 1.2 (a/10 leads there by only 1.5 %, its one-particle front being thick and
//! slow). The 3-D slab's flat 7-8 % was that same gap,
//! not a resolution error: what is left is the model against the experiment (the gate, the
//! shift, an inviscid front), which more particles cannot close.
use crate::common;

use common::*;
use powder::bench::reference::{GATE_SHIFT, interp, martin_moyce};
use powder::record::Diagnostics;
use powder::scene::resolve::Overrides;

const A: f64 = 0.05715;
const G: f64 = 9.81;

fn t_scale() -> f64 {
    (2.0 * G / A).sqrt()
}

/// The front Z(T) of the 2-D dam break at `across` particles across the column, on `which`.
fn front(which: Which, across: u32) -> Vec<(f64, f64)> {
    let dx = format!("spacing = {}", A / across as f64);
    let text = scene_text("dam_break_2d.toml", &[("spacing = 0.00142875", &dx)]);
    let res = resolve(&text, &Overrides { until: Some(3.05 / t_scale()), ..Default::default() });
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(which, &res, &text, dir.path(), "dam_break");
    let diags: Vec<Diagnostics> = log.diagnostics().unwrap();
    diags.iter().map(|d| (d.t * t_scale(), d.front_position / A)).collect()
}

/// Largest relative deviation from Martin & Moyce over their points up to T = 3.
fn experiment_error(front: &[(f64, f64)], label: &str) -> f64 {
    let mut worst: f64 = 0.0;
    for (t_exp, z_exp) in martin_moyce().into_iter().filter(|&(t, _)| t > GATE_SHIFT && t <= 3.0) {
        let z = interp(front, t_exp - GATE_SHIFT);
        let err = (z - z_exp) / z_exp;
        eprintln!("{label}: T = {t_exp:.2}: Z sim {z:.3}, experiment {z_exp:.2}, error {:+.1} %", err * 100.0);
        worst = worst.max(err.abs());
    }
    worst
}

/// Largest relative difference between two front curves over 0.2 <= T <= 3.
fn curve_difference(a: &[(f64, f64)], b: &[(f64, f64)]) -> f64 {
    (0..=56).map(|k| 0.2 + 0.05 * k as f64).map(|t| ((interp(a, t) - interp(b, t)) / interp(b, t)).abs()).fold(0.0, f64::max)
}

/// The GPU path at 40 particles across the column (3200 particles) against the experiment.
#[test]
fn front_follows_martin_moyce_in_2d() {
    let worst = experiment_error(&front(Which::Gpu, 40), "GPU a/40");
    // 10 %: measured 7.2 % (at T = 1.19, the sim leading); the experiment's own scatter is
    // ~5 % and its gate shift is a convention, so the bound leaves room for both and is
    // far below what a wrong pressure or wall term gives (tens of percent).
    assert!(worst < 0.10, "front deviates from Martin & Moyce by {:.1} %", worst * 100.0);
    // And the measured value itself, 7.2 % (lavapipe; the CPU reference gives 7.4 %: the
    // worst point is one particle's coordinate, and 0.2 points of Z/a is 0.08 dx): the GPU
    // path is deterministic, so +-0.5 points is room for another adapter's f32 rounding,
    // not for noise. The README's three schemes (artificial viscosity; conservative force
    // with the Riemann dissipation; adami with it) differ by 0.6 points at a/40 and 1.1 at
    // a/20 (T in [0.5, 3]): a change of that size to the pressure, wall or viscous terms is
    // caught here, not by the 10 % above.
    assert!((worst - 0.072).abs() < 0.005, "worst error {:.2} %, measured 7.2 %: the front changed", worst * 100.0);
}

/// A resolution series on the CPU reference (a/10, a/20, a/40): the front converges, the
/// difference between successive resolutions falling with dx (order 0.71).
#[test]
fn front_converges_with_resolution_in_2d() {
    let fronts: Vec<_> = [10, 20, 40].into_iter().map(|n| (n, front(Which::Cpu, n))).collect();
    // The worst error against the experiment at each resolution, measured on the CPU
    // reference (deterministic): 8.0 % (T = 0.41, trailing), 7.4 % (T = 0.41, trailing),
    // 7.4 % (T = 1.19, leading). +-0.5 points: room for another machine's rounding, not for
    // noise; about half what separates the README's three schemes at a/20 and a/40.
    let measured = [0.080, 0.074, 0.074];
    for ((n, f), m) in fronts.iter().zip(measured) {
        let e = experiment_error(f, &format!("CPU a/{n}"));
        eprintln!("a/{n}: worst error against the experiment {:.1} %", e * 100.0);
        assert!((e - m).abs() < 0.005, "a/{n}: worst error {:.2} %, measured {:.1} %", e * 100.0, m * 100.0);
    }
    let d1 = curve_difference(&fronts[0].1, &fronts[1].1);
    let d2 = curve_difference(&fronts[1].1, &fronts[2].1);
    let order = (d1 / d2).log2();
    eprintln!("a/10 -> a/20: {:.2} %, a/20 -> a/40: {:.2} %, observed order {order:.2}", d1 * 100.0, d2 * 100.0);
    // Measured 3.93 % and 2.40 % (order 0.71; 0.96 with the artificial viscosity). A scheme
    // whose front stops converging (the slab's 7-8 % at every resolution read that way)
    // gives an order near 0; 0.5 leaves room for the noise of a front that is one
    // particle's coordinate (dx/a = 2.5 %).
    assert!(order > 0.5, "the front does not converge: differences {:.2} % then {:.2} % (order {order:.2})", d1 * 100.0, d2 * 100.0);
    assert!(d2 < 0.03, "a/20 and a/40 differ by {:.2} %", d2 * 100.0);
    // The measured values themselves (deterministic, as above): 3.93 % and 2.40 %, order
    // 0.71. +-0.4 and +-0.25 points (about a tenth of each), order +-0.15: room for the
    // rounding of a front that is one particle's coordinate, where the bounds above let the
    // differences double.
    assert!((d1 - 0.0393).abs() < 0.004, "a/10 -> a/20: {:.2} %, measured 3.93 %", d1 * 100.0);
    assert!((d2 - 0.0240).abs() < 0.0025, "a/20 -> a/40: {:.2} %, measured 2.40 %", d2 * 100.0);
    assert!((order - 0.71).abs() < 0.15, "order {order:.2}, measured 0.71");
}
