//! Plane Poiseuille flow on the GPU path: laminar viscosity (Morris form) and no-slip
//! walls (Adami ghost velocities) against the analytic start-up solution (Morris, Fox & Zhu
//! 1997, eq. 22), in 2-D as Morris et al. ran it: examples/poiseuille_2d.toml, 40 particles
//! across the channel in 320 particles (the 3-D slab of examples/poiseuille.toml had 20
//! across in 1280; it still runs in `powder check`'s goldens).
use crate::common;

use common::*;
use powder::scene::resolve::Overrides;
use std::f64::consts::PI;

fn analytic(y: f64, t: f64, g: f64, nu: f64, height: f64) -> f64 {
    let mut u = g / (2.0 * nu) * y * (height - y);
    for n in 0..200 {
        let k = (2 * n + 1) as f64;
        u -= 4.0 * g * height * height / (nu * PI.powi(3) * k.powi(3))
            * (k * PI * y / height).sin()
            * (-k * k * PI * PI * nu * t / (height * height)).exp();
    }
    u
}

#[test]
fn velocity_profile_matches_the_series_solution() {
    let text = scene_text("poiseuille_2d.toml", &[]);
    let res = resolve(&text, &Overrides { until: Some(0.6), frame_every: Some(0.15), ..Default::default() });
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(Which::Gpu, &res, &text, dir.path(), "poiseuille");
    let (g, nu, height) = (1.0e-4, 1.0e-6, 0.001);
    let u_peak = g * height * height / (8.0 * nu);
    let p = &res.params;
    let layers = (height / p.dx).round() as usize;
    for f in log.frames().unwrap().iter().filter(|f| f.t > 0.0) {
        let mut sum = vec![0.0; layers];
        let mut count = vec![0usize; layers];
        for (x, v) in f.position.iter().zip(&f.velocity) {
            // Inside the channel (a NaN is not): a cast would put a particle below the
            // plate, or a NaN, into layer 0 without a word.
            let y = x[1] as f64;
            assert!((0.0..=height).contains(&y), "a particle at y = {y} m, outside the channel, at t = {}", f.t);
            let l = ((y / p.dx).floor() as usize).min(layers - 1);
            sum[l] += v[0] as f64;
            count[l] += 1;
        }
        let mut worst: f64 = 0.0;
        for l in 0..layers {
            let y = (l as f64 + 0.5) * p.dx;
            // Every layer starts with its 8 particles (320 over 40 layers) on its centre line,
            // and a laminar flow along x moves none half a spacing across (measured: 8 in every
            // layer of every frame): an empty layer is a failure, not a layer to skip (its
            // mean would be 0/0, a NaN that `f64::max` drops).
            assert!(count[l] > 0, "layer {l} (y = {:.1} um) has no particles at t = {}", y * 1e6, f.t);
            let u = sum[l] / count[l] as f64;
            let ua = analytic(y, f.t, g, nu, height);
            let e = (u - ua).abs() / u_peak;
            assert!(e.is_finite(), "layer {l} (y = {:.1} um): mean velocity {u} m/s at t = {}", y * 1e6, f.t);
            worst = worst.max(e);
        }
        let fewest = count.iter().min().unwrap();
        eprintln!(
            "t = {:.2} s: worst layer error {:.2} % of the steady peak, fewest particles in a layer {fewest}",
            f.t,
            worst * 100.0
        );
        // 1 % (the slab measured 0.43 % at 20 particles across): without the rest-lattice
        // normalisation of the Laplacian the flow runs 4 % fast at h/dx = 1.3; a free-slip
        // wall or a missing factor 2 in the viscous term gives tens of percent.
        assert!(worst < 0.01, "velocity profile off by {:.2} % of the peak at t = {}", worst * 100.0, f.t);
    }
}
