//! A block released on AvaFrame's idealised parabolic slope (examples/parabolic_slope.toml,
//! issue 8): it must stop, within the distance its bed friction allows, keep its mass, and
//! never pass through the terrain.
use crate::common;

use common::*;
use powder::record::ParticleFrame;
use powder::scene::{self, resolve::Overrides};

#[test]
fn a_block_on_the_parabolic_slope_stops_on_its_energy_line() {
    let path = repo().join("examples/parabolic_slope.toml");
    let file = scene::load(&path).unwrap();
    // It has stopped by t = 1.8 s (measured: the front's last move).
    let ov = Overrides { until: Some(2.0), ..Default::default() };
    let res = scene::resolve(&file.scene, &ov).unwrap();
    let dem = file.scene.terrain.as_ref().unwrap().grid.clone().unwrap();
    let (mu, dx) = (res.params.friction, res.params.dx);
    let dir = tempfile::tempdir().unwrap();
    let text = String::from_utf8(file.bytes.clone()).unwrap();
    let log = run_to_log(Which::Cpu, &res, &text, dir.path(), "parabolic");
    let frames: Vec<ParticleFrame> = log.frames().unwrap();
    let diags = log.diagnostics().unwrap();

    // Mass: every particle is still there, and the recorded total mass never changed.
    let (first, last) = (&frames[0], frames.last().unwrap());
    assert_eq!(last.position.len(), res.fluid_particles);
    let m0 = diags[0].total_mass;
    assert!(diags.iter().all(|d| d.total_mass == m0), "total mass changed");

    // No particle through the terrain: none below its wall (terrain_wall_layers x dx deep), in any
    // frame; and none deeper than one dx inside it.
    let thickness = res.params.terrain_wall_layers as f64 * dx;
    let mut deepest = f64::MAX;
    for f in &frames {
        let through = f.position.iter().filter(|x| {
            let (x0, y, z) = (x[0] as f64, x[1] as f64, x[2] as f64);
            let s = (y - dem.height(x0, z)) * dem.normal_y(x0, z);
            deepest = deepest.min(s);
            s < -thickness
        }).count();
        assert_eq!(through, 0, "{through} particles through the terrain at t = {}", f.t);
    }
    // Measured: -0.44 dx, in the deposit at rest one or two particles thick, where the
    // summation density of a free surface is deficient (nothing above), so the particles
    // sink into the wall until its particles complete their kernel sum; a flowing layer
    // stays within 0.33 dx. A box floor holds a thin film alike.
    eprintln!("lowest centre {:+.3} dx from the surface over {} frames", deepest / dx, frames.len());
    assert!(deepest > -dx, "a centre {:.3} dx below the surface", -deepest / dx);

    // Stopped: the kinetic energy is a vanishing part of its peak, and so is the speed.
    let ke_max = diags.iter().map(|d| d.kinetic_energy).fold(0.0, f64::max);
    let v_max = diags.iter().map(|d| d.max_speed).fold(0.0, f64::max);
    let end = diags.last().unwrap();
    eprintln!("kinetic energy {:.3e} J at the end, peak {ke_max:.3e} J; speed {:.2e} m/s, peak {v_max:.3} m/s", end.kinetic_energy, end.max_speed);
    assert!(end.kinetic_energy < 1e-4 * ke_max, "still moving: {} J of a peak {ke_max} J", end.kinetic_energy);
    assert!(end.max_speed < 0.02 * v_max, "still moving: {} m/s", end.max_speed);

    // The energy line: each particle's drop equals mu times its horizontal path plus what
    // viscosity and the curvature's extra load dissipate, so the mass-averaged travel angle
    // tan(alpha) = sum(drop) / sum(path) is at least mu, and close to it when the bed
    // friction dominates (AvaFrame's energy-line test, for a point mass: alpha = atan mu).
    let n = first.position.len();
    let drop: f64 = (0..n).map(|i| (first.position[i][1] - last.position[i][1]) as f64).sum();
    let mut path = 0.0;
    for w in frames.windows(2) {
        for i in 0..n {
            let dxh = (w[1].position[i][0] - w[0].position[i][0]) as f64;
            let mut dzh = (w[1].position[i][2] - w[0].position[i][2]) as f64;
            let period = res.params.domain_len()[2];
            dzh -= period * (dzh / period).round();
            path += (dxh * dxh + dzh * dzh).sqrt();
        }
    }
    let tan_alpha = drop / path;
    // The point mass from the release's centre of mass: it stops where h0 - h(x) = mu (x - x0).
    let com = |f: &ParticleFrame, a: usize| f.position.iter().map(|x| x[a] as f64).sum::<f64>() / n as f64;
    let (x0, y0, x1) = (com(first, 0), com(first, 1), com(last, 0));
    let z_mid = 0.5 * res.params.domain_len()[2];
    let surface0 = dem.height(x0, z_mid);
    let mut x_stop = x0 + 1e-4;
    while x_stop < 2.4 && (surface0 - dem.height(x_stop, z_mid)) > mu * (x_stop - x0) {
        x_stop += 1e-4;
    }
    eprintln!(
        "travel angle {:.2} deg (tan {tan_alpha:.4}), bed friction angle {:.2} deg (mu {mu}); centre of mass from x = {x0:.3} (y {y0:.3}) to {x1:.3} m, point mass to {x_stop:.3} m; front {:.3} m",
        tan_alpha.atan().to_degrees(), mu.atan().to_degrees(), end.front_position
    );
    assert!(tan_alpha >= mu, "travel angle below the friction angle: tan {tan_alpha} < mu {mu} (friction did less work than Coulomb's)");
    // Measured: 15.9 degrees against 14.0 (tan alpha = 1.14 mu): viscosity and the extra
    // load where the slope curves upward dissipate the rest.
    assert!(tan_alpha < 1.25 * mu, "travel angle tan {tan_alpha} far steeper than mu {mu}: something other than the bed dissipates");
    // Measured: the centre of mass stops at 1.675 m, the point mass at 1.772 m: the flow
    // spreads (its front reaches 2.08 m), and its rear stops earlier on the steeper part.
    assert!(x1 < x_stop && x1 > x0 + 0.8 * (x_stop - x0), "centre of mass stopped at {x1} m, the point mass at {x_stop} m");
}
