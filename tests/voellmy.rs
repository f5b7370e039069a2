//! Voellmy friction of the bed (`walls.voellmy_xi`, src/solver/cpu/basal_friction.rs): the
//! basal shear stress mu sigma_n + rho g u^2 / xi of RAMMS and AvaFrame's com1DFA, against
//! the exact motion of a layer on a uniform incline, on both backends.
//!
//! A layer h deep sliding as a plug down a slope theta obeys
//! du/dt = g (sin(theta) - mu cos(theta)) - g u^2 / (xi h), so it approaches the terminal
//! speed u_T = sqrt(xi h (sin(theta) - mu cos(theta))) as u_T tanh(t / tau), tau = u_T /
//! (g (sin(theta) - mu cos(theta))). The plug needs a layer stiff in shear: with nu = 0.5
//! m^2/s the layer's own shear under its weight, g sin(theta) h^2 / (2 nu), is 2.5 % of u_T
//! from top to bottom, and the bed layer (centres below dx, where the friction acts) is
//! within a quarter of a per cent of the slip at the bed.
use crate::common;

use common::*;
use powder::record::ParticleFrame;
use powder::scene::resolve::Overrides;

const G: f64 = 9.81;
const THETA_DEG: f64 = 30.0;
const MU: f64 = 0.3;
const XI: f64 = 10.0;
const DEPTH: f64 = 0.04;

/// The 2-D layer (25 x 10 particles, dx = 4 mm) on a floor tilted 30 degrees (gravity
/// tilted instead, x periodic), at rest at t = 0, gravity ramped over 0.02 s.
fn layer(xi: f64, end: f64) -> String {
    format!(
        r#"name = "voellmy_incline"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [0.1, 0.08]
periodic = [true, false]
[gravity]
magnitude = {G}
tilt_deg = {THETA_DEG}
ramp_time = 0.02
[material]
density = 1000.0
viscosity = 0.5
[walls]
slip = "free-slip"
friction = {MU}
voellmy_xi = {xi}
[[fluid]]
min = [0.0, 0.0]
max = [0.1, {DEPTH}]
[resolution]
spacing = 0.004
[output]
end_time = {end}
frame_every = 0.05
diagnostics_every = 0.01
"#
    )
}

fn driving() -> f64 {
    let theta = THETA_DEG.to_radians();
    G * (theta.sin() - MU * theta.cos())
}

fn terminal_speed() -> f64 {
    (XI * DEPTH * driving() / G).sqrt()
}

/// Mean velocity along the slope of the bed layer (centres below one spacing).
fn bed_speed(f: &ParticleFrame, dx: f64) -> f64 {
    let v: Vec<f64> = f.position.iter().zip(&f.velocity).filter(|(x, _)| (x[1] as f64) < dx).map(|(_, v)| v[0] as f64).collect();
    v.iter().sum::<f64>() / v.len() as f64
}

/// The layer reaches Voellmy's terminal speed within 2 % (the issue's bound), CPU reference,
/// and gets there along u_T tanh((t - T/2) / tau) (T the gravity ramp) within 2 % of u_T
/// from t = 0.3 s. Measured: the bed layer at 0.9966-0.9967 u_T at t = 0.6-0.7 s
/// (-0.3 %: its offset from the bed's slip and the bed area's sum on the lattice); 0.972
/// against tanh's 0.976 at 0.3 s. With a bed area per particle off by a factor 2 the
/// terminal speed would be off by 29 %; without the turbulent part the layer would reach
/// 1.6 m/s (5 u_T) by 0.7 s.
#[test]
fn a_layer_reaches_the_voellmy_terminal_speed() {
    let text = layer(XI, 0.7);
    let res = resolve(&text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(Which::Cpu, &res, &text, dir.path(), "voellmy");
    let frames = log.frames().unwrap();
    let (u_t, tau) = (terminal_speed(), terminal_speed() / driving());
    for f in &frames {
        let u = bed_speed(f, res.params.dx);
        let exact = u_t * ((f.t - 0.01).max(0.0) / tau).tanh();
        eprintln!("t = {:.2}: bed layer {:.4} u_T, plug solution {:.4} u_T", f.t, u / u_t, exact / u_t);
        if f.t >= 0.3 - 1e-9 {
            assert!((u - exact).abs() < 0.02 * u_t, "t = {}: bed layer {u} m/s against {exact} m/s", f.t);
        }
    }
    let last = frames.last().unwrap();
    assert!((last.t - 0.7).abs() < 1e-9);
    let u = bed_speed(last, res.params.dx);
    assert!((u / u_t - 1.0).abs() < 0.02, "terminal speed {u} m/s against Voellmy's {u_t} m/s");
}

/// The GPU's Voellmy term (basal_friction.wgsl) against the CPU reference over the
/// acceleration, to 0.1 s (the turbulent part then a third of the driving force): the bed
/// layer's speed at every frame within 2e-3 of u_T (f32 against f64; measured 2.7e-5 over
/// 0.15 s). A GPU without the term would be 17 % of u_T faster by 0.1 s.
#[test]
fn gpu_follows_the_cpu_reference_with_voellmy_friction() {
    let text = layer(XI, 0.1);
    let res = resolve(&text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    let gpu = run_to_log(Which::Gpu, &res, &text, dir.path(), "gpu").frames().unwrap();
    let cpu = run_to_log(Which::Cpu, &res, &text, dir.path(), "cpu").frames().unwrap();
    assert_eq!(gpu.len(), cpu.len());
    let u_t = terminal_speed();
    let mut worst: f64 = 0.0;
    for (a, b) in gpu.iter().zip(&cpu) {
        let (ua, ub) = (bed_speed(a, res.params.dx), bed_speed(b, res.params.dx));
        worst = worst.max((ua - ub).abs() / u_t);
        assert!((ua - ub).abs() < 2e-3 * u_t, "t = {}: GPU {ua} m/s, CPU {ub} m/s", a.t);
    }
    eprintln!("GPU vs CPU with Voellmy friction: bed layer within {worst:.1e} of u_T");
}

/// The key is refused with one line where it would mean nothing: on a no-slip wall (which
/// holds the fluid whatever the friction), negative, and with the thesis formulation.
#[test]
fn voellmy_xi_is_refused_where_it_cannot_act() {
    let refuse = |text: &str, want: &str| {
        let err = powder::scene::parse(text, "voellmy.toml").and_then(|s| powder::scene::resolve(&s, &Overrides::default()).map(|_| ())).unwrap_err().to_string();
        assert!(err.contains(want) && !err.contains('\n'), "{err}");
    };
    let text = layer(XI, 0.1);
    refuse(&text.replace("slip = \"free-slip\"", "slip = \"no-slip\"").replace(&format!("friction = {MU}\n"), ""), "walls.voellmy_xi");
    refuse(&layer(-1.0, 0.1), "walls.voellmy_xi");
    refuse(&text.replace("[output]", "[numerics]\nformulation = \"thesis\"\n[output]").replace(&format!("friction = {MU}\n"), ""), "walls.voellmy_xi");
}
