//! The energy budget (issue 18): `internal_energy` and `total_energy` in the diagnostics,
//! and what they found. An inviscid run with no dissipation must keep
//! kinetic + potential + internal energy; the scheme created energy. The main source was
//! the wall: Adami's extrapolated wall pressure is a weighted average of other particles'
//! pressures, not the derivative of an energy. The interface-averaged pair pressure leaks
//! too, less, where the number density varies. `numerics.pressure_force = "conservative"`
//! (the variational pair form, and walls with their own summation density and Tait
//! pressure) makes the pressure force minus the gradient of one elastic energy of fluid and
//! walls, and the same runs keep their energy.
//!
//! All cases are 2-D and small (hundreds of particles), on the CPU reference except the
//! GPU comparison at the end.
mod common;

use common::*;
use powder::record::Diagnostics;
use powder::scene::resolve::Overrides;

/// A closed 0.1 m box without gravity or viscosity whose two halves move towards each other
/// at 0.1 m/s (Mach 0.05 at c0 = 2 m/s): they collide, rebound from the walls and slosh.
fn box_scene(walls: &str, end: f64) -> String {
    format!(
        r#"
name = "closed_box"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [0.1, 0.1]
[gravity]
vector = [0.0, 0.0]
[material]
density = 1000.0
viscosity = 0.0
[[fluid]]
min = [0.0, 0.0]
max = [0.05, 0.1]
velocity = [0.1, 0.0]
[[fluid]]
min = [0.05, 0.0]
max = [0.1, 0.1]
velocity = [-0.1, 0.0]
[walls]
slip = "free-slip"
[resolution]
spacing = 0.004
[numerics]
sound_speed = 2.0
artificial_viscosity = 0.0
pressure_force = "{walls}"
[output]
end_time = {end}
frame_every = {end}
diagnostics_every = 0.05
"#
    )
}

fn curve(which: Which, text: &str, name: &str) -> Vec<Diagnostics> {
    let res = resolve(text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    run_to_log(which, &res, text, dir.path(), name).diagnostics().unwrap()
}

/// Conservative: over 3 s (about 60 wall-to-wall sound crossings, 6 000 steps) the total
/// energy (walls' elastic energy included) stays within 1 % of its start (measured: 0.1 %,
/// the same at cfl 0.1, so it is not the time step) and the kinetic energy never exceeds
/// its start. Adami, the same box: the kinetic energy grows x6 by 0.7 s (measured; the run
/// then diverges), the energy source the tank at rest showed. (Adami walls with the
/// variational pairs still grow x4; Adami pairs with summation walls drift +9 % in 3 s:
/// both parts had to change.)
#[test]
fn a_closed_box_keeps_its_energy_with_the_conservative_force_and_gains_it_with_adami() {
    let d = curve(Which::Cpu, &box_scene("conservative", 3.0), "conservative");
    let e0 = d[0].total_energy;
    assert!(e0 > 0.0 && d[0].internal_energy.abs() < 1e-9 * e0, "starts on the rest lattice: {:?}", d[0]);
    let worst = d.iter().map(|s| (s.total_energy - e0).abs() / e0).fold(0.0, f64::max);
    let ke_max = d.iter().map(|s| s.kinetic_energy).fold(0.0, f64::max);
    eprintln!("conservative: total energy within {:.3} % over 3 s, KE max {:.3} of E0", 100.0 * worst, ke_max / e0);
    assert!(worst < 0.01, "conservative: total energy moved by {:.2} %", 100.0 * worst);
    assert!(ke_max <= 1.0001 * e0, "conservative: kinetic energy {ke_max} above the start {e0}");
    // The energy is exchanged, not lost: a good part of it is elastic at any time.
    assert!(d.last().unwrap().internal_energy > 0.1 * e0);

    let d = curve(Which::Cpu, &box_scene("adami", 0.7), "adami");
    let growth = d.last().unwrap().kinetic_energy / d[0].kinetic_energy;
    eprintln!("adami: kinetic energy x{growth:.1} by 0.7 s");
    assert!(growth > 3.0, "the adami force was expected to create energy (x{growth:.1}): if it no longer does, update the docs");
}

/// The 2-D tank at rest (examples/hydrostatic_2d.toml at dx = 5 mm, 400 particles) without
/// artificial viscosity, with the conservative pressure force, to 3 s. Measured: kinetic energy after the
/// ramp at most 3.2e-4 M g H (the sound the ramp excites, which nothing damps), total
/// energy drift 1.7e-4 M g H, floor pressure 3.2 % of rho g H low (0.6 of a layer's
/// pressure rho g dx: the summation walls hold the bottom layer with less pressure than
/// the extrapolated ones, an open point before this force can be the default). Bounds:
/// 1e-3 M g H (3x), 1e-3 M g H (the issue's bound), 5 % (measured 3.2 %; the adami force
/// gives 1.8 % with summation walls). With the adami force the same tank diverges by
/// 1.6 s (a particle through a wall).
#[test]
fn a_tank_at_rest_stays_at_rest_with_the_conservative_force() {
    let text = scene_text(
        "hydrostatic_2d.toml",
        &[
            ("artificial_viscosity = 0.1   # damps what sound the ramp still excites", "artificial_viscosity = 0.0\npressure_force = \"conservative\""),
            ("spacing = 0.0025      # 40 particles over the depth H = 0.1 m", "spacing = 0.005"),
            ("end_time = 0.3", "end_time = 3.0"),
            ("frame_every = 0.025", "frame_every = 0.25"),
            ("diagnostics_every = 0.005", "diagnostics_every = 0.05"),
        ],
    );
    let res = resolve(&text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(Which::Cpu, &res, &text, dir.path(), "tank");
    let d = log.diagnostics().unwrap();
    let p = &res.params;
    let g = -p.gravity[1];
    let height = res.fluid_pos.iter().map(|x| x[1]).fold(0.0, f64::max) + 0.5 * p.dx;
    let mgh = d[0].total_mass * g * height;
    let after: Vec<&Diagnostics> = d.iter().filter(|s| s.t >= 0.25).collect();
    let ke = after.iter().map(|s| s.kinetic_energy).fold(0.0, f64::max) / mgh;
    let e0 = after[0].total_energy;
    let drift = after.iter().map(|s| (s.total_energy - e0).abs()).fold(0.0, f64::max) / mgh;
    eprintln!("tank: KE after the ramp <= {ke:.2e} M g H, total energy drift {drift:.2e} M g H");
    assert!(ke < 1e-3, "kinetic energy {ke:.2e} M g H after the ramp");
    assert!(drift < 1e-3, "total energy drifted by {drift:.2e} M g H");

    // Floor pressure, averaged over the frames of the last second.
    let frames = log.frames().unwrap();
    let late: Vec<_> = frames.iter().filter(|f| f.t >= 2.0).collect();
    let n = res.fluid_particles;
    let (mut err, mut count) = (0.0, 0);
    for i in 0..n {
        let y = late.iter().map(|f| f.position[i][1] as f64).sum::<f64>() / late.len() as f64;
        if y < p.dx {
            let pm = late.iter().map(|f| f.pressure[i] as f64).sum::<f64>() / late.len() as f64;
            err += (pm - p.rho0 * g * (height - y)) / (p.rho0 * g * height);
            count += 1;
        }
    }
    let err = err / count as f64;
    eprintln!("tank: floor pressure error {:.2} % of rho g H", 100.0 * err);
    assert!(err.abs() < 0.05, "floor pressure off by {:.2} % of rho g H", 100.0 * err);
}

/// The GPU (f32) against the CPU reference (f64) on the closed box, conservative force,
/// to 0.25 s (the collision, before the chaotic sloshing separates the two): kinetic and
/// internal energy within 1 % (measured 0.05 %), and the wall pressure pass and energy
/// reduction agree.
#[test]
fn gpu_matches_the_cpu_reference_with_the_conservative_force() {
    let text = box_scene("conservative", 0.25);
    let (gpu, cpu) = (curve(Which::Gpu, &text, "gpu"), curve(Which::Cpu, &text, "cpu"));
    assert_eq!(gpu.len(), cpu.len());
    let e0 = cpu[0].total_energy;
    for (a, b) in gpu.iter().zip(&cpu) {
        for (name, x, y) in [
            ("kinetic", a.kinetic_energy, b.kinetic_energy),
            ("internal", a.internal_energy, b.internal_energy),
            ("total", a.total_energy, b.total_energy),
        ] {
            assert!((x - y).abs() <= 0.01 * e0, "t = {}: {name} energy GPU {x} vs CPU {y}", a.t);
        }
    }
}
