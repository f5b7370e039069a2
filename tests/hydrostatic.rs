//! Hydrostatic tank on the GPU path (lavapipe in CI): after the start-up sound waves decay,
//! the pressure must follow p = rho0 g (H - y), and mass must be exact.
//!
//! The tank is a 2-D case, so it runs in 2-D (examples/hydrostatic_2d.toml): 40 particles
//! over the depth in 1600 particles, where the 3-D slab of examples/hydrostatic.toml had 20
//! in 2400 (the slab still runs in `powder check`'s goldens and in tests/dimensions.rs).
//! Both carry the density (`numerics.density = "continuity"`) and have no artificial
//! viscosity (measured: floor -0.21 %, layers within 1.2 %; with the summed density and
//! alpha = 0.1, which they had before, -0.56 % and 1.1 %).
use crate::common;

use common::*;
use powder::scene::resolve::Overrides;

#[test]
fn pressure_profile_is_hydrostatic_in_2d() {
    let text = scene_text("hydrostatic_2d.toml", &[]);
    let res = resolve(&text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(Which::Gpu, &res, &text, dir.path(), "hydrostatic");
    let frames = log.frames().unwrap();
    let p = &res.params;
    let g = -p.gravity[1];
    // Fluid height: the lattice fills [0, H) with H a whole number of layers.
    let height = res.fluid_pos.iter().map(|x| x[1]).fold(0.0, f64::max) + 0.5 * p.dx;
    let scale = p.rho0 * g * height;

    // Average each particle's pressure over the frames of the last 40 % of the run, which
    // filters the residual acoustic oscillation (period 4H/c0, a few ms here).
    let late: Vec<_> = frames.iter().filter(|f| f.t >= 0.6 * res.end_time).collect();
    assert!(late.len() >= 3, "need several late frames, got {}", late.len());
    let n = res.fluid_particles;
    let mut y_mean = vec![0.0; n];
    let mut p_mean = vec![0.0; n];
    for f in &late {
        for i in 0..n {
            y_mean[i] += f.position[i][1] as f64 / late.len() as f64;
            p_mean[i] += f.pressure[i] as f64 / late.len() as f64;
        }
    }
    // Floor pressure: particles in the lowest layer, compared with rho g (H - y) at their
    // height. 2 %: the bound the 2-D issue sets (the slab's was 3 %); WCSPH with
    // c0 = 10 v_max compresses ~0.5 %, and a missing gradient lattice factor costs 3 %.
    let bottom: Vec<usize> = (0..n).filter(|&i| y_mean[i] < p.dx).collect();
    assert!(!bottom.is_empty());
    let floor_err = bottom
        .iter()
        .map(|&i| (p_mean[i] - p.rho0 * g * (height - y_mean[i])) / scale)
        .sum::<f64>()
        / bottom.len() as f64;
    eprintln!("floor pressure error {:.3} % of rho g H", floor_err * 100.0);
    assert!(floor_err.abs() < 0.02, "floor pressure off by {:.2} % of rho g H", floor_err * 100.0);

    // Linear profile: layer means (one lattice layer each) against rho g (H - y), below the
    // surface layers where the clamped summation density is deficient by construction.
    let layers = (height / p.dx).round() as usize;
    let mut worst: f64 = 0.0;
    for l in 0..layers.saturating_sub(3) {
        let members: Vec<usize> = (0..n).filter(|&i| ((y_mean[i] / p.dx).floor() as usize) == l).collect();
        if members.is_empty() {
            continue;
        }
        let y = members.iter().map(|&i| y_mean[i]).sum::<f64>() / members.len() as f64;
        let pl = members.iter().map(|&i| p_mean[i]).sum::<f64>() / members.len() as f64;
        let err = (pl - p.rho0 * g * (height - y)) / scale;
        worst = worst.max(err.abs());
    }
    eprintln!("worst layer deviation {:.3} % of rho g H", worst * 100.0);
    assert!(worst < 0.03, "pressure profile deviates by {:.2} % of rho g H", worst * 100.0);

    // Mass: every particle keeps its mass, so the recorded total never changes (measured:
    // bit for bit, the same masses summed in the same order every sample; a particle lost
    // or a mass that is updated changes it), and it is n m to the f32 sum's rounding.
    let diags = log.diagnostics().unwrap();
    let m0 = diags[0].total_mass;
    let expect = p.mass * n as f64;
    let drift = diags.iter().map(|d| ((d.total_mass - m0) / m0).abs()).fold(0.0, f64::max);
    eprintln!("mass: largest change {drift:.1e} over {} samples; total vs n m {:+.1e}", diags.len(), (m0 - expect) / expect);
    assert!(diags.iter().all(|d| d.total_mass == m0), "mass changed by up to {drift:.1e}");
    assert!(((m0 - expect) / expect).abs() < 1e-5, "total mass {m0} vs {expect}");
}
