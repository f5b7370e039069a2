//! Wall geometry beyond the box: an inclined floor (its own wall lattice) and tilted
//! gravity (the thesis's tilted box).
mod common;

use common::*;
use powder::scene::{Gravity, resolve::Overrides};

/// A block released on a frictionless slope: with free-slip walls the only force along
/// the slope is gravity, so the centre of mass moves s = g sin(theta) t^2 / 2 along it,
/// whatever the block does inside (pressure and viscosity are pairwise and cancel).
#[test]
fn block_slides_down_a_frictionless_slope() {
    let text = scene_text("inclined_slide.toml", &[]);
    let res = resolve(&text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(Which::Gpu, &res, &text, dir.path(), "slide");
    let frames = log.frames().unwrap();
    let theta = 30f64.to_radians();
    let down = [theta.cos(), -theta.sin()];
    let com = |f: &powder::record::ParticleFrame| -> f64 {
        let n = f.position.len() as f64;
        f.position.iter().map(|x| x[0] as f64 * down[0] + x[1] as f64 * down[1]).sum::<f64>() / n
    };
    let s0 = com(&frames[0]);
    let g = 9.81;
    for f in frames.iter().filter(|f| f.t >= 0.04) {
        let s = com(f) - s0;
        let expect = 0.5 * g * theta.sin() * f.t * f.t;
        eprintln!("t = {:.3}: slid {:.5} m, frictionless {:.5} m ({:+.2} %)", f.t, s, expect, (s / expect - 1.0) * 100.0);
        // 1 % (measured 0.3 %): the wall lattice is aligned with the slope but the fluid
        // lattice is not, so each particle feels a small tangential wall force that only
        // averages out; a wrongly oriented or no-slip wall costs tens of percent.
        assert!((s / expect - 1.0).abs() < 0.01, "slid {s} m at t = {}, frictionless {expect} m", f.t);
    }
}

/// Fluid resting on the slope sees a complete kernel: its summation density is the rest
/// density, as on the box's lattice-aligned walls.
#[test]
fn kernel_support_is_complete_on_the_slope() {
    let text = scene_text("inclined_slide.toml", &[]);
    let res = resolve(&text, &Overrides::default());
    let mut cpu = backend(Which::Cpu, &res);
    let f = cpu.frame(0.0, 0).unwrap();
    let p = &res.params;
    let n = [0.5, 0.8660254037844386];
    let mut near = Vec::new();
    for (i, x) in f.position.iter().enumerate() {
        let dist = (x[0] as f64) * n[0] + (x[1] as f64 - 0.3) * n[1];
        // Near the slope, away from the block's free surfaces (its sides and top).
        let inside = x[0] as f64 > 0.1 + 4.0 * p.h && (x[0] as f64) < 0.18 - 4.0 * p.h && (x[1] as f64) < 0.3 - 4.0 * p.h;
        if dist < 2.0 * p.h && inside {
            near.push(f.density[i] as f64 / p.rho0);
        }
    }
    assert!(near.len() >= 10, "only {} particles checked", near.len());
    let mean = near.iter().sum::<f64>() / near.len() as f64;
    let spread = near.iter().map(|r| (r - 1.0).abs()).fold(0.0, f64::max);
    eprintln!("{} particles near the slope: mean density {mean:.4} rho0, worst {spread:.4}", near.len());
    // The fluid lattice meets the slope's lattice at an angle, so each particle's distance
    // to the first wall layer differs: individual densities scatter, their mean must not.
    // 2 % on the mean: the lattice sum's own discreteness is ~1 % at h/dx = 1.3. A missing
    // or misplaced wall layer costs 10-25 % (measured here: mean 0.992, worst particle 0.10).
    assert!((mean - 1.0).abs() < 0.02, "mean density near the slope {mean} rho0");
    assert!(spread < 0.25, "a particle near the slope has density off by {spread}");
}

#[test]
fn tilted_gravity_points_down_the_tilt() {
    let g = Gravity { vector: None, magnitude: Some(9.81), tilt_deg: Some(30.0), ramp_time: 0.0 }.acceleration();
    assert!((g[0] - 4.905).abs() < 1e-9 && (g[1] + 9.81 * 30f64.to_radians().cos()).abs() < 1e-9 && g[2] == 0.0);
}
