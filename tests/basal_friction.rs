//! Coulomb friction of the bed (`walls.friction`, src/solver/cpu/basal_friction.rs):
//! against the exact motion of a layer on a rough incline, on both backends.
use crate::common;

use common::*;
use powder::record::ParticleFrame;
use powder::scene::resolve::Overrides;

/// A layer 4 cm deep on a floor tilted 30 degrees (gravity tilted instead, so the layer is
/// uniform and unbounded: x and z periodic), at rest at t = 0.
fn layer(friction: f64, slip: &str, viscosity: f64, ramp: f64) -> String {
    format!(
        r#"name = "rough_incline"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.08, 0.024]
periodic = [true, false, true]
[gravity]
magnitude = 9.81
tilt_deg = 30.0
ramp_time = {ramp}
[material]
density = 1000.0
viscosity = {viscosity:e}
[walls]
slip = "{slip}"
friction = {friction}
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.1, 0.04, 0.024]
[resolution]
spacing = 0.004
[output]
end_time = 0.1
frame_every = 0.02
"#
    )
}

/// Mean velocity along the slope (x) of the particles whose centres lie below `below` [m].
fn mean_vx(f: &ParticleFrame, below: f64) -> f64 {
    let v: Vec<f64> = f.position.iter().zip(&f.velocity).filter(|(x, _)| (x[1] as f64) < below).map(|(_, v)| v[0] as f64).collect();
    v.iter().sum::<f64>() / v.len() as f64
}

const G: f64 = 9.81;

/// mu < tan(theta): every particle on the bed slides and feels mu times its load, and the
/// load of a uniform layer is its whole weight's normal part, so the layer's mean velocity
/// grows at g (sin(theta) - mu cos(theta)) whatever the shear inside it, as long as the bed
/// layer slides. It does once the fluid above drags it along: friction acts on the
/// particles at the bed, and the rest feels it through the viscosity, within the viscous
/// time H^2/nu (0.03 s here; a nearly inviscid fluid slides over its own stuck bed layer).
/// Gravity is ramped over 0.02 s (a few acoustic periods) so the load follows the weight
/// without ringing: then v = g (sin(theta) - mu cos(theta)) (t - T/2) after the ramp T.
#[test]
fn a_layer_slides_down_a_rough_incline_at_g_sin_minus_mu_cos() {
    let theta = 30f64.to_radians();
    let (mu, ramp) = (0.3, 0.02);
    let text = layer(mu, "free-slip", 0.05, ramp).replace("end_time = 0.1", "end_time = 0.16").replace("frame_every = 0.02", "frame_every = 0.01");
    let res = resolve(&text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    let coulomb = G * (theta.sin() - mu * theta.cos());
    for which in [Which::Cpu, Which::Gpu] {
        let log = run_to_log(which, &res, &text, dir.path(), &format!("{which:?}"));
        let frames = log.frames().unwrap();
        let (mut layer_v, mut bed_v) = (Vec::new(), Vec::new());
        for f in &frames {
            let (v, bed) = (mean_vx(f, 1.0), mean_vx(f, res.params.dx));
            eprintln!("{which:?} t = {:.3}: mean velocity {v:.5} m/s, bed layer {bed:.5} m/s", f.t);
            if f.t >= 0.04 {
                layer_v.push((f.t, v));
                bed_v.push((f.t, bed));
            }
        }
        // Over t >= 0.04 s the bed layer slides, behind the layer by the steady shear that
        // drags it (mu g cos(theta) H^2 / (2 nu) ~ 0.04 m/s): both accelerate alike.
        let (a, a_bed) = (slope(&layer_v), slope(&bed_v));
        eprintln!("{which:?}: acceleration {a:.4} m/s^2 (bed layer {a_bed:.4}), Coulomb {coulomb:.4} m/s^2 ({:+.2} %)", (a / coulomb - 1.0) * 100.0);
        // 1.5 %: the load is the walls' Adami pressure force, which carries the layer's
        // weight to within the summation-density error (~0.1 %) and a residual acoustic
        // oscillation of the load (+-3 % from frame to frame, after the ramp), which the
        // fit over 0.12 s averages; f32 on the GPU. A frictionless bed gives 4.905.
        assert!((a / coulomb - 1.0).abs() < 0.015, "{which:?}: accelerates at {a} m/s^2, Coulomb {coulomb}");
        assert!((a_bed / coulomb - 1.0).abs() < 0.05, "{which:?}: the bed layer accelerates at {a_bed} m/s^2, not with the layer");
    }
}

/// Least-squares slope of (t, v) samples.
fn slope(s: &[(f64, f64)]) -> f64 {
    let n = s.len() as f64;
    let (tm, vm) = (s.iter().map(|p| p.0).sum::<f64>() / n, s.iter().map(|p| p.1).sum::<f64>() / n);
    s.iter().map(|p| (p.0 - tm) * (p.1 - vm)).sum::<f64>() / s.iter().map(|p| (p.0 - tm).powi(2)).sum::<f64>()
}

/// mu > tan(theta): friction can hold the whole column's weight, so the layer next to the
/// bed sticks (static friction), and the fluid above shears over it as over a no-slip wall.
#[test]
fn a_bed_rougher_than_the_slope_holds_the_layer_at_the_bed() {
    let theta = 30f64.to_radians();
    let text = layer(0.8, "free-slip", 1.0e-3, 0.0);
    let res = resolve(&text, &Overrides::default());
    let no_slip_text = layer(0.0, "no-slip", 1.0e-3, 0.0);
    let no_slip = resolve(&no_slip_text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    let dx = res.params.dx;
    let stuck = run_to_log(Which::Cpu, &res, &text, dir.path(), "stuck").frames().unwrap();
    let held = run_to_log(Which::Cpu, &no_slip, &no_slip_text, dir.path(), "held").frames().unwrap();
    let gpu = run_to_log(Which::Gpu, &res, &text, dir.path(), "stuck_gpu").frames().unwrap();
    for k in 1..stuck.len() {
        let t = stuck[k].t;
        let free = G * theta.sin() * t;
        let (bed, mean, mean_no_slip, bed_gpu) = (mean_vx(&stuck[k], dx), mean_vx(&stuck[k], 1.0), mean_vx(&held[k], 1.0), mean_vx(&gpu[k], dx));
        eprintln!("t = {t:.3}: bed layer {bed:.2e} m/s (GPU {bed_gpu:.2e}), layer {mean:.4} m/s, on a no-slip wall {mean_no_slip:.4} m/s, frictionless {free:.4} m/s");
        assert!(bed.abs() < 1e-3 * free && bed_gpu.abs() < 1e-3 * free, "the bed layer slips: {bed} m/s (GPU {bed_gpu}) at t = {t}");
        assert!((mean / mean_no_slip - 1.0).abs() < 0.2, "layer {mean} m/s vs no-slip {mean_no_slip} m/s at t = {t}");
    }
}

