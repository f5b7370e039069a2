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
    let n = res.fluid_particles;
    // The last 40 % of the run, which filters the residual acoustic oscillation (period
    // 4H/c0, a few ms here).
    let (floor_err, worst) = hydrostatic_errors(&res, &frames, 0.6 * res.end_time, 1);
    // Floor pressure: particles in the lowest layer, compared with rho g (H - y) at their
    // height. 2 %: the bound the 2-D issue sets (the slab's was 3 %); WCSPH with
    // c0 = 10 v_max compresses ~0.5 %, and a missing gradient lattice factor costs 3 %.
    eprintln!("floor pressure error {:.3} % of rho g H", floor_err * 100.0);
    assert!(floor_err.abs() < 0.02, "floor pressure off by {:.2} % of rho g H", floor_err * 100.0);
    // Linear profile: layer means (one lattice layer each) against rho g (H - y).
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
