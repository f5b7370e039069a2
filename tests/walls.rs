//! Wall geometry beyond the box: an inclined floor (its own wall lattice) and tilted
//! gravity (the thesis's tilted box).
use crate::common;

use common::*;
use powder::scene::{Gravity, resolve::Overrides};

/// A block released on a frictionless slope: with free-slip walls the only force along
/// the slope is gravity, so the centre of mass moves s = g sin(theta) t^2 / 2 along it,
/// whatever the block does inside (pressure and viscosity are pairwise and cancel).
///
/// The slide is a 2-D case, so it runs in 2-D: examples/inclined_slide.toml's scene in the
/// x-y plane, where the slope is a line of wall particles, at twice the slab's resolution
/// (dx = 2.5 mm, ~800 particles where the slab had ~900 at 5 mm; the slab's slope stays
/// covered by tests/terrain.rs and the kernel-sum test below).
#[test]
fn block_slides_down_a_frictionless_slope_in_2d() {
    let text = r#"
name = "inclined_slide_2d"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [0.6, 0.4]
[gravity]
vector = [0.0, -9.81]
[walls]
slip = "free-slip"
[[walls.plane]]
point = [0.0, 0.3]
normal = [0.5, 0.8660254037844386]
[[fluid]]
min = [0.1, 0.15]
max = [0.18, 0.3]
[resolution]
spacing = 0.0025
[numerics]
artificial_viscosity = 0.02
[output]
end_time = 0.1
frame_every = 0.01
"#;
    let res = resolve(text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(Which::Gpu, &res, text, dir.path(), "slide_2d");
    let frames = log.frames().unwrap();
    let theta = 30f64.to_radians();
    let down = [theta.cos(), -theta.sin()];
    let com = |f: &powder::record::ParticleFrame| -> f64 {
        let n = f.position.len() as f64;
        f.position.iter().map(|x| x[0] as f64 * down[0] + x[1] as f64 * down[1]).sum::<f64>() / n
    };
    let s0 = com(&frames[0]);
    for f in frames.iter().filter(|f| f.t >= 0.04) {
        assert!(f.position.iter().all(|x| x[2] == 0.0), "a particle left the plane z = 0");
        let s = com(f) - s0;
        let expect = 0.5 * 9.81 * theta.sin() * f.t * f.t;
        eprintln!("2-D t = {:.3}: slid {:.5} m, frictionless {:.5} m ({:+.2} %)", f.t, s, expect, (s / expect - 1.0) * 100.0);
        // 1 % (measured 0.19 %; the slab measured 0.3 %): the wall lattice is aligned with
        // the slope but the fluid lattice is not, so each particle feels a small tangential
        // wall force that only averages out; a wrongly oriented or no-slip wall costs tens
        // of percent.
        assert!((s / expect - 1.0).abs() < 0.01, "slid {s} m at t = {}, frictionless {expect} m", f.t);
    }
}

/// The slope's wall lattice is as complete as the box's own floor: at every height above
/// it, the wall particles' kernel sum equals that of a lattice-aligned floor at the same
/// height, so fluid on the slope is held up as it is on a flat floor.
#[test]
fn slope_wall_is_as_complete_as_a_flat_floor() {
    let text = scene_text("inclined_slide.toml", &[]);
    let res = resolve(&text, &Overrides::default());
    let p = &res.params;
    let k = p.kernel();
    let (dx, support) = (p.dx, 2.0 * p.h);
    let layers = p.wall_layers as i64;
    let n = (support / dx).ceil() as i64 + 1;
    // A flat floor: lattice points (i, -(l + 1/2), k) dx, probe at height d above it.
    let floor_sum = |d: f64| -> f64 {
        let mut s = 0.0;
        for l in 0..layers {
            for i in -n..=n {
                for kk in -n..=n {
                    let (x, y, z) = (i as f64 * dx, -(l as f64 + 0.5) * dx - d, kk as f64 * dx);
                    s += k.w((x * x + y * y + z * z).sqrt());
                }
            }
        }
        s
    };
    let (theta, x0, y0) = (30f64.to_radians(), 0.3, 0.3 - 0.3 * 30f64.to_radians().tan());
    let normal = [theta.sin(), theta.cos()];
    let along = [theta.cos(), -theta.sin()];
    let len = p.domain_len();
    let mut worst: f64 = 0.0;
    for step in 0..7 {
        // Heights where the wall matters (at 2 dx the sum is within a hair of the support's
        // edge and carries no weight).
        for h in [0.5, 1.0, 1.5] {
            // Probes spread along the slope, mid-domain, each at height h dx.
            let s = (step as f64 - 3.0) * 0.37 * dx;
            let probe = [x0 + s * along[0] + h * dx * normal[0], y0 + s * along[1] + h * dx * normal[1], 0.013];
            let wall: f64 = res
                .wall_pos
                .iter()
                .map(|w| {
                    let mut d = [probe[0] - w[0], probe[1] - w[1], probe[2] - w[2]];
                    d[2] -= len[2] * (d[2] / len[2]).round();
                    k.w((d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
                })
                .sum();
            let flat = floor_sum(h * dx);
            worst = worst.max((wall / flat - 1.0).abs());
        }
    }
    eprintln!("slope wall kernel sum vs flat floor: worst {:.2} %", worst * 100.0);
    // 5 % (measured 2.3 %): the probe's offset within the slope's lattice cell varies along the slope (the
    // flat reference sits over a lattice point), which moves the sum a few percent at
    // h/dx = 1.3; a missing wall layer or a wrong depth costs 20 % and more.
    assert!(worst < 0.05, "slope wall kernel sum differs from a flat floor's by {:.1} %", worst * 100.0);
}

#[test]
fn tilted_gravity_points_down_the_tilt() {
    let g = Gravity { vector: None, magnitude: Some(9.81), tilt_deg: Some(30.0), ramp_time: 0.0 }.acceleration();
    assert!((g[0] - 4.905).abs() < 1e-9 && (g[1] + 9.81 * 30f64.to_radians().cos()).abs() < 1e-9 && g[2] == 0.0);
}

/// The box's walls are as deep as the kernel needs and no deeper
/// (`wall_layers_for` in src/scene/resolve/lattice.rs): for every kernel and smoothing
/// ratio, in 2-D and 3-D, a probe from a quarter spacing to two spacings above the floor
/// sees the same kernel sum from the placed walls as from a half-space of lattice layers
/// twice the support deep, and at a quarter spacing the deepest placed layer still carries
/// weight (one layer fewer would leave the sum short); under the conservative force the
/// walls are deep enough for the first layer's own summation density, and shifting keeps
/// that depth.
#[test]
fn box_walls_are_as_deep_as_the_support_needs() {
    for dims in [2usize, 3] {
        for kernel in ["wendland-c2", "cubic-spline"] {
            for ratio in [0.8, 1.0, 1.3, 1.6, 2.0, 2.5] {
                let dx = 0.01;
                let text = if dims == 2 {
                    format!(
                        "name = \"w\"\n[domain]\ndimensions = 2\nmin = [0.0, 0.0]\nmax = [0.3, 0.2]\n[gravity]\nvector = [0.0, -9.81]\n\
                         [[fluid]]\nmin = [0.0, 0.0]\nmax = [0.3, 0.1]\n[resolution]\nspacing = {dx}\n\
                         [numerics]\nkernel = \"{kernel}\"\nsmoothing_ratio = {ratio}\n[output]\nend_time = 0.01\nframe_every = 0.01\n"
                    )
                } else {
                    format!(
                        "name = \"w\"\n[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [0.3, 0.2, 0.3]\n[gravity]\nvector = [0.0, -9.81, 0.0]\n\
                         [[fluid]]\nmin = [0.0, 0.0, 0.0]\nmax = [0.3, 0.1, 0.3]\n[resolution]\nspacing = {dx}\n\
                         [numerics]\nkernel = \"{kernel}\"\nsmoothing_ratio = {ratio}\n[output]\nend_time = 0.01\nframe_every = 0.01\n"
                    )
                };
                let res = resolve(&text, &Overrides::default());
                let p = &res.params;
                let k = p.kernel();
                let support = 2.0 * p.h;
                let layers = p.wall_layers as i64;
                let n = (support / dx).ceil() as i64 + 1;
                let deep = 2 * n;
                // The middle of the floor, on a lattice column (x and z at a particle's).
                let (cx, cz) = (0.155, if dims == 3 { 0.155 } else { 0.0 });
                let zs = if dims == 3 { -n..=n } else { 0..=0 };
                // A half-space `deep` layers deep under the floor, probe at height d.
                let half_space = |d: f64, only_layer: Option<i64>| -> f64 {
                    let mut s = 0.0;
                    for l in 0..deep {
                        if only_layer.is_some_and(|o| o != l) {
                            continue;
                        }
                        for i in -n..=n {
                            for kk in zs.clone() {
                                let (x, y, z) = (i as f64 * dx, -(l as f64 + 0.5) * dx - d, kk as f64 * dx);
                                s += k.w((x * x + y * y + z * z).sqrt());
                            }
                        }
                    }
                    s
                };
                for d in [0.25, 0.5, 1.0, 1.5, 2.0] {
                    let probe = [cx, d * dx, cz];
                    let placed: f64 = res
                        .wall_pos
                        .iter()
                        .map(|w| {
                            let r = [probe[0] - w[0], probe[1] - w[1], probe[2] - w[2]];
                            k.w((r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt())
                        })
                        .sum();
                    let full = half_space(d * dx, None);
                    // 1e-12: the two sums hold the same terms in different orders (f64);
                    // both are 0 where the probe is beyond the support of every layer.
                    assert!(
                        (placed - full).abs() <= 1e-12 * full,
                        "{dims}-D {kernel} h/dx {ratio}: {layers} wall layers give a kernel sum {placed} at {d} dx above the floor, a full half-space {full}"
                    );
                }
                let deepest = half_space(0.25 * dx, Some(layers - 1));
                assert!(deepest > 0.0, "{dims}-D {kernel} h/dx {ratio}: the deepest of {layers} wall layers is outside the support of a particle dx/4 off the wall");

                // Under the conservative force a wall particle has its own summation
                // density: the first layer's, over the walls and the fluid above it, must
                // be the full lattice's sum, as a fluid particle's inside is.
                let cons = resolve(&text.replace("[numerics]\n", "[numerics]\npressure_force = \"conservative\"\n"), &Overrides::default());
                let first = [cx, -0.5 * dx, cz];
                let sum_at = |x: [f64; 3], pts: &[[f64; 3]]| -> f64 {
                    pts.iter().map(|w| k.w(((x[0] - w[0]).powi(2) + (x[1] - w[1]).powi(2) + (x[2] - w[2]).powi(2)).sqrt())).sum()
                };
                let own = sum_at(first, &cons.wall_pos) + sum_at(first, &cons.fluid_pos);
                let inside = sum_at([cx, 0.05 - 0.5 * dx, cz], &cons.fluid_pos);
                assert!(
                    (own / inside - 1.0).abs() < 1e-12,
                    "{dims}-D {kernel} h/dx {ratio}, conservative: {} wall layers give the first layer a sum {own}, the fluid inside {inside}",
                    cons.params.wall_layers
                );
                // Shifting keeps the deeper wall too (it carries particles closer to a
                // wall than the pressure lets them come); it needs h/dx >= 1.
                if ratio >= 1.0 {
                    let shifted = resolve(&text.replace("[numerics]\n", "[numerics]\nshifting = \"delta-plus\"\n"), &Overrides::default());
                    assert_eq!(shifted.params.wall_layers, cons.params.wall_layers, "{dims}-D {kernel} h/dx {ratio}: wall layers with shifting");
                }
                eprintln!("{dims}-D {kernel} h/dx {ratio}: {layers} wall layers, {} under the conservative force or shifting", cons.params.wall_layers);
            }
        }
    }
}
