//! The Taylor-Green vortex (issue 18): initial velocity fields given as expressions of the
//! position, and the delta-plus particle shifting (`numerics.shifting`) that the vortex
//! needs.
//!
//! The scene: a periodic unit square of water, no gravity, u = U sin(2 pi x) cos(2 pi y),
//! v = -U cos(2 pi x) sin(2 pi y), U = 1 m/s, nu = 0.01 m^2/s (Re = U L / nu = 100), 50
//! particles per L, c0 = 10 U, no clamp (the vortex centres are at negative pressure). The
//! exact solution decays as exp(-8 pi^2 nu t / L^2) in speed, the square of it in kinetic
//! energy. Without shifting, the particles, advected along the vortex's strain, leave the
//! lattice and their kernel sums lose their accuracy; from t ~ 0.05 s the pressure error
//! grows exponentially and the vortex is gone by t = 2 L/U. All on the CPU reference except
//! the GPU comparison.
use crate::common;

use common::*;
use powder::record::Diagnostics;
use powder::scene::resolve::Overrides;

fn scene(shifting: &str, end: f64) -> String {
    format!(
        r#"
name = "taylor_green"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [1.0, 1.0]
periodic = [true, true]
[gravity]
vector = [0.0, 0.0]
[material]
density = 1000.0
viscosity = 0.01
[[fluid]]
min = [0.0, 0.0]
max = [1.0, 1.0]
velocity = ["sin(2*PI*x) * cos(2*PI*y)", "-cos(2*PI*x) * sin(2*PI*y)"]
[resolution]
spacing = 0.02
[numerics]
sound_speed = 10.0
artificial_viscosity = 0.0
clamp_negative_pressure = false
shifting = "{shifting}"
[output]
end_time = {end}
frame_every = {end}
diagnostics_every = 0.02
"#
    )
}

fn decay(t: f64) -> f64 {
    (-8.0 * std::f64::consts::PI.powi(2) * 0.01 * t).exp()
}

fn curve(which: Which, text: &str) -> Vec<Diagnostics> {
    let res = resolve(text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    run_to_log(which, &res, text, dir.path(), "tgv").diagnostics().unwrap()
}

/// The expression field reaches every particle at its lattice position: the resolved
/// velocities are the formula's, to rounding.
#[test]
fn the_initial_velocity_is_the_expression_at_each_particle() {
    let res = resolve(&scene("none", 0.1), &Overrides::default());
    assert_eq!(res.fluid_pos.len(), 2500);
    let tau = 2.0 * std::f64::consts::PI;
    for (x, v) in res.fluid_pos.iter().zip(&res.fluid_vel) {
        let u = (tau * x[0]).sin() * (tau * x[1]).cos();
        let w = -(tau * x[0]).cos() * (tau * x[1]).sin();
        assert!((v[0] - u).abs() < 1e-12 && (v[1] - w).abs() < 1e-12 && v[2] == 0.0, "at {x:?}: {v:?}");
    }
}

/// With shifting, the kinetic energy follows the exact decay within 10 % up to t = 2 L/U
/// and within 5 % from t = 0.3 s on (measured: +8.9 % at t = 0.1 s, where the start's
/// pressure transient and the first shifts meet, then within 3.7 %, -3.0 % at the end,
/// when the flow holds 4 % of its initial energy). Without it, the same scene ends with
/// less than half of the exact energy (measured: 4 % of it), so the test fails if
/// shifting stops doing its work. The largest speed is not asserted: single particles
/// carry velocity noise of 10-25 % of the local speed (README, "Particle shifting"), the
/// open part of issue 18.
#[test]
fn shifting_keeps_the_taylor_green_vortex_decaying_at_the_viscous_rate() {
    let d = curve(Which::Cpu, &scene("delta-plus", 2.0));
    let ke0 = d[0].kinetic_energy;
    let mut worst: f64 = 0.0;
    for s in &d {
        let ratio = s.kinetic_energy / (ke0 * decay(s.t).powi(2));
        let tol = if s.t >= 0.3 { 0.05 } else { 0.1 };
        worst = worst.max((ratio - 1.0).abs());
        assert!((ratio - 1.0).abs() < tol, "shifting, t = {}: kinetic energy {:.4} of the exact", s.t, ratio);
    }
    let end = d.last().unwrap();
    assert!((end.t - 2.0).abs() < 1e-9, "ran to the end: {}", end.t);
    eprintln!("shifting: kinetic energy within {:.2} % of the exact decay up to t = 2", 100.0 * worst);

    let d = curve(Which::Cpu, &scene("none", 2.0));
    let end = d.last().unwrap();
    let ratio = end.kinetic_energy / (ke0 * decay(end.t).powi(2));
    eprintln!("no shifting: kinetic energy at t = 2 is {:.3} of the exact", ratio);
    assert!(ratio < 0.5, "without shifting the vortex decays too fast: {ratio}");
}

/// The GPU's shifting (shared/shifting.wgsl, in forces.wgsl and kick_drift.wgsl) against
/// the CPU reference over the first 0.04 s (70 steps, the shift active in each): kinetic
/// energy and largest speed within 1e-4 relative (measured: 5e-7 and 1.4e-5; f32 against
/// f64). Later the two part: from t ~ 0.05 s the vortex's particle noise grows and
/// amplifies the rounding differences.
#[test]
fn gpu_shifting_matches_the_cpu_reference() {
    let text = scene("delta-plus", 0.04);
    let (gpu, cpu) = (curve(Which::Gpu, &text), curve(Which::Cpu, &text));
    assert_eq!(gpu.len(), cpu.len());
    let mut worst = (0.0f64, 0.0f64);
    for (a, b) in gpu.iter().zip(&cpu) {
        let ke = (a.kinetic_energy - b.kinetic_energy).abs() / b.kinetic_energy;
        let vmax = (a.max_speed - b.max_speed).abs() / b.max_speed;
        worst = (worst.0.max(ke), worst.1.max(vmax));
        assert!(ke < 1e-4 && vmax < 1e-4, "t = {}: kinetic energy {} vs {}, max speed {} vs {}", a.t, a.kinetic_energy, b.kinetic_energy, a.max_speed, b.max_speed);
    }
    eprintln!("GPU vs CPU with shifting: kinetic energy within {:.1e}, largest speed within {:.1e}", worst.0, worst.1);
    // The shift moved the particles: the same run without it differs by far more than the
    // tolerance above.
    let plain = curve(Which::Cpu, &scene("none", 0.04));
    let (a, b) = (plain.last().unwrap(), cpu.last().unwrap());
    eprintln!("with and without shifting at 0.04 s: {:.1e} apart", (a.kinetic_energy - b.kinetic_energy).abs() / b.kinetic_energy);
    assert!((a.kinetic_energy - b.kinetic_energy).abs() / b.kinetic_energy > 1e-3, "shifting changed nothing: {} vs {}", a.kinetic_energy, b.kinetic_energy);
}

/// A fluid at rest is not stirred: the shift scales with the step's largest speed and is
/// tangential at the free surface, so the hydrostatic tank (H/10, 0.3 s, the gravity ramp's
/// sound included) keeps its kinetic energy below 1e-4 M g H with shifting as without
/// (measured: 9.6e-6 and 1.2e-5; with a surface threshold that missed the top row, 4.7e-4).
#[test]
fn shifting_leaves_a_fluid_at_rest_alone() {
    let tank = |shifting: &str| {
        scene_text(
            "hydrostatic_2d.toml",
            &[
                ("spacing = 0.0025      # 40 particles over the depth H = 0.1 m", "spacing = 0.01"),
                ("density = \"continuity\"", &format!("artificial_viscosity = 0.1\nshifting = \"{shifting}\"")),
            ],
        )
    };
    let (on, off) = (curve(Which::Cpu, &tank("delta-plus")), curve(Which::Cpu, &tank("none")));
    let mgh = on[0].total_mass * 9.81 * 0.1;
    let (a, b) = (on.last().unwrap(), off.last().unwrap());
    eprintln!("tank: kinetic energy {:.2e} (shifting) and {:.2e} (none) of M g H", a.kinetic_energy / mgh, b.kinetic_energy / mgh);
    assert!(a.kinetic_energy < 1e-4 * mgh, "the tank moves: {} J of M g H = {mgh} J", a.kinetic_energy);
    assert!((a.kinetic_energy - b.kinetic_energy).abs() < 1e-4 * mgh, "shifting stirred the tank: {} vs {} J", a.kinetic_energy, b.kinetic_energy);
}

/// Shifting at a free surface: the 2-D dam break (a/20, with the artificial viscosity
/// alpha = 0.02 the bundled scene had before its Riemann dissipation) with and without shifting. The front's travel stays within 8 % of the
/// unshifted run's (measured: 5.8 % at most, mid-collapse; 0.5 % at T = 3.7) and the mass is
/// exact, so the surface rules keep particles from being shifted into the void (before
/// they were tuned to the kernel's completeness at a real surface, the top row was shifted
/// upwards and a still tank was stirred 40x harder). The energy is the open part: with
/// shifting the total energy ends 8.7 % above its start (without, 1.2 % below, what the
/// artificial viscosity takes) and the front runs a little ahead, so the bound here is 15 %,
/// a guard against it growing, not a claim that it is right (README, "Particle shifting").
#[test]
fn shifting_keeps_a_dam_break_front_and_its_mass() {
    let text = |shifting: &str| {
        scene_text(
            "dam_break_2d.toml",
            &[
                ("spacing = 0.00142875  # a / 40", "spacing = 0.0028575"),
                ("dissipation = \"riemann\"", &format!("artificial_viscosity = 0.02\nshifting = \"{shifting}\"")),
            ],
        )
    };
    let (on, off) = (curve(Which::Cpu, &text("delta-plus")), curve(Which::Cpu, &text("none")));
    assert_eq!(on.len(), off.len());
    let mut worst: f64 = 0.0;
    for (a, b) in on.iter().zip(&off) {
        assert_eq!(a.total_mass, b.total_mass, "t = {}: mass", a.t);
        let travel = b.front_position - off[0].front_position;
        if travel > 0.01 {
            worst = worst.max((a.front_position - b.front_position).abs() / travel);
        }
    }
    let gain = on.last().unwrap().total_energy / on[0].total_energy - 1.0;
    eprintln!("dam break: shifted front within {:.1} % of the run without; total energy {:+.1} %", 100.0 * worst, 100.0 * gain);
    assert!(worst < 0.08, "the shifted front is off by {:.1} % of its travel", 100.0 * worst);
    assert!(gain < 0.15, "shifting added {:.1} % to the dam break's energy", 100.0 * gain);
}

/// The bundled vortex (examples/taylor_green.toml: shifting, the carried density, the cubic
/// spline at h/dx = 1.6, 50 per L) to t = 2 L/U; the same with the summed density; and with
/// the default kernel and smoothing ratio (Wendland C2 at 1.3): what the example's choices
/// buy. The largest speed is a single particle's, so it carries the noise of the pressure
/// on a disordered distribution. Measured (CPU reference, deterministic): worst deviation
/// of the largest speed from U exp(-8 pi^2 nu t / L^2) 1.59 % (at t = 0.28, the start's
/// acoustic transient; 1.3 % from t = 0.5), kinetic energy within 1.0 % of the exact decay;
/// 4.3 % with the summed density; 26 % with the defaults. Bounds: the issue's 2 % on the
/// largest speed, 3 % on the energy; the summed density more than twice as noisy and the
/// defaults more than five times, so the example's comment and the bench's trade fail here
/// if they stop holding.
#[test]
fn the_example_vortex_keeps_its_largest_speed_within_two_percent() {
    let worst = |text: &str| {
        let d = curve(Which::Cpu, text);
        assert!((d.last().unwrap().t - 2.0).abs() < 1e-9, "ran to the end");
        let ke0 = d[0].kinetic_energy;
        let speed = d.iter().map(|s| (s.max_speed / decay(s.t) - 1.0).abs()).fold(0.0, f64::max);
        let energy = d.iter().map(|s| (s.kinetic_energy / (ke0 * decay(s.t).powi(2)) - 1.0).abs()).fold(0.0, f64::max);
        (speed, energy)
    };
    let example = scene_text("taylor_green.toml", &[]);
    let (speed, energy) = worst(&example);
    let (summed, _) = worst(&scene_text("taylor_green.toml", &[("density = \"continuity\"", "")]));
    let narrow = scene_text("taylor_green.toml", &[("kernel = \"cubic-spline\"\nsmoothing_ratio = 1.6", "")]);
    let (speed_narrow, _) = worst(&narrow);
    eprintln!(
        "taylor_green.toml: largest speed within {:.2} %, kinetic energy within {:.2} %; summed density {:.2} %; default kernel {:.1} %",
        100.0 * speed,
        100.0 * energy,
        100.0 * summed,
        100.0 * speed_narrow
    );
    assert!(speed < 0.02, "largest speed off the exact decay by {:.2} %", 100.0 * speed);
    assert!(energy < 0.03, "kinetic energy off the exact decay by {:.2} %", 100.0 * energy);
    assert!(summed > 2.0 * speed, "summed density: {:.2} % against {:.2} %", 100.0 * summed, 100.0 * speed);
    assert!(speed_narrow > 5.0 * speed, "defaults: {:.1} % against {:.2} %", 100.0 * speed_narrow, 100.0 * speed);
}
