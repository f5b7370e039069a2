//! The GPU shaders (f32) against the CPU reference (f64) on a small dam break, as a 3-D
//! slab and in 2-D: the same discretisation must give the same state after tens of steps,
//! up to f32 rounding.
use crate::common;

use common::*;
use powder::scene::resolve::Overrides;

#[test]
fn gpu_matches_cpu_reference() {
    // a/12 spacing, slab 6 layers thick: 1728 fluid particles.
    let text = scene_text(
        "dam_break.toml",
        &[
            ("spacing = 0.0028575", "spacing = 0.0047625"),
            ("max = [0.28575, 0.142875, 0.02]", "max = [0.28575, 0.142875, 0.028575]"),
            ("max = [0.05715, 0.1143, 0.02]", "max = [0.05715, 0.1143, 0.028575]"),
        ],
    );
    compare(&text, 15);
}

/// The 2-D scene: 9-cell walk, 2-D kernel normalisation and lattice factors, walls as
/// lines, on both backends. At the slab's a/12 spacing (288 fluid particles), so the steps,
/// the column's motion and hence the bounds are the slab's: nothing in their rounding
/// argument depends on the dimension. (At a/24 the same 60 steps cover half the time and
/// the top speed, the velocity scale, is a quarter.) Positions and velocities must also
/// stay in the plane: z and vz exactly 0 on both.
#[test]
fn gpu_matches_cpu_reference_in_2d() {
    let text = scene_text("dam_break_2d.toml", &[("spacing = 0.00142875", "spacing = 0.0047625")]);
    compare(&text, 15);
}

/// Runs both backends `4 x batch` steps and compares their states after each batch.
fn compare(text: &str, batch_steps: u32) {
    let res = resolve(text, &Overrides::default());
    let mut gpu = backend(Which::Gpu, &res);
    let mut cpu = backend(Which::Cpu, &res);
    let p = &res.params;
    let scale_p = p.rho0 * 9.81 * 0.1143;

    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for batch in 0..4 {
        // 4 batches: the column is accelerating, forces are largest.
        let t = batch_steps as f64 * batch as f64 * 1e-3; // any: the scene has no gravity ramp
        let a = gpu.advance(t, 1.0, batch_steps).unwrap();
        let b = cpu.advance(t, 1.0, batch_steps).unwrap();
        assert_eq!((a.steps, b.steps), (batch_steps, batch_steps));
        assert!(a.failure.is_none() && b.failure.is_none());
        // dt is computed in f32 on the GPU: same to f32 rounding.
        assert!((a.last_dt - b.last_dt).abs() / b.last_dt < 1e-5, "dt {} vs {}", a.last_dt, b.last_dt);
        let fg = gpu.frame(0.0, 0).unwrap();
        let fc = cpu.frame(0.0, 0).unwrap();
        if p.dimensions == 2 {
            for f in [&fg, &fc] {
                assert!(f.position.iter().zip(&f.velocity).all(|(x, v)| x[2] == 0.0 && v[2] == 0.0), "a particle left the plane z = 0");
            }
        }
        let vmax = fc.velocity.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).fold(0.0f32, f32::max) as f64;
        let (mut dx, mut dv, mut dp) = (0.0f64, 0.0f64, 0.0f64);
        for i in 0..fg.id.len() {
            for k in 0..3 {
                dx = dx.max((fg.position[i][k] - fc.position[i][k]).abs() as f64);
                dv = dv.max((fg.velocity[i][k] - fc.velocity[i][k]).abs() as f64);
            }
            dp = dp.max((fg.pressure[i] - fc.pressure[i]).abs() as f64);
        }
        let rel = (dx / p.dx, dv / vmax, dp / scale_p);
        eprintln!("after {} steps: |dx|/dx {:.2e}, |dv|/vmax {:.2e}, |dp|/(rho g H) {:.2e}", batch_steps * (batch + 1), rel.0, rel.1, rel.2);
        worst = (worst.0.max(rel.0), worst.1.max(rel.1), worst.2.max(rel.2));
    }
    // Tolerances. f32 carries ~7 digits: positions agree to ~1e-8 m (1e-5 dx here). A
    // 100-term f32 density sum is rounded by ~1e-6 relative, and the Tait law amplifies that
    // by gamma B / (rho g H) = rho0 c0^2 / (rho g H) ~ 200, so pressures agree to ~2e-4 of
    // rho g H at first and drift apart slowly as the trajectories separate (measured on
    // lavapipe: 3e-4 after 15 steps, 1.3e-3 after 60); velocities inherit that through the
    // pressure force. The bounds sit a few times above those and far below what a wrong
    // term or a missed neighbour gives (1e-2 and more).
    assert!(worst.0 < 1e-4, "positions differ by {:.2e} dx", worst.0);
    assert!(worst.1 < 5e-3, "velocities differ by {:.2e} of the top speed", worst.1);
    assert!(worst.2 < 5e-3, "pressures differ by {:.2e} of rho g H", worst.2);

    // Reductions agree too.
    let rg = gpu.reduce().unwrap();
    let rc = cpu.reduce().unwrap();
    assert!((rg.mass - rc.mass).abs() / rc.mass < 1e-6);
    assert!((rg.kinetic - rc.kinetic).abs() / rc.kinetic < 1e-3, "kinetic {} vs {}", rg.kinetic, rc.kinetic);
    assert!((rg.front_max - rc.front_max).abs() < 1e-4 * p.dx);
}
