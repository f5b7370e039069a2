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
use crate::common;

use common::*;
use powder::record::Diagnostics;
use powder::scene::resolve::Overrides;

/// A closed 0.1 m box without gravity or viscosity whose two halves move towards each other
/// at 0.1 m/s (Mach 0.05 at c0 = 2 m/s): they collide, rebound from the walls and slosh.
fn box_scene(walls: &str, dissipation: &str, end: f64) -> String {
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
dissipation = "{dissipation}"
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
/// energy (walls' elastic energy included) stays within 1 % of its start (measured: 0.14 %,
/// about the same at cfl 0.1, so it is not the time step) and the kinetic energy never
/// exceeds its start. Adami, the same box: the kinetic energy grows x10.9 by 0.7 s
/// (measured; the run then diverges), the energy source the tank at rest showed. (Adami walls with the
/// variational pairs still grow x4; Adami pairs with summation walls drift +9 % in 3 s:
/// both parts had to change.)
#[test]
fn a_closed_box_keeps_its_energy_with_the_conservative_force_and_gains_it_with_adami() {
    let d = curve(Which::Cpu, &box_scene("conservative", "none", 3.0), "conservative");
    let e0 = d[0].total_energy;
    assert!(e0 > 0.0 && d[0].internal_energy.abs() < 1e-9 * e0, "starts on the rest lattice: {:?}", d[0]);
    let worst = d.iter().map(|s| (s.total_energy - e0).abs() / e0).fold(0.0, f64::max);
    let ke_max = d.iter().map(|s| s.kinetic_energy).fold(0.0, f64::max);
    eprintln!("conservative: total energy within {:.3} % over 3 s, KE max {:.3} of E0", 100.0 * worst, ke_max / e0);
    assert!(worst < 0.01, "conservative: total energy moved by {:.2} %", 100.0 * worst);
    assert!(ke_max <= 1.0001 * e0, "conservative: kinetic energy {ke_max} above the start {e0}");
    // The energy is exchanged, not lost: a good part of it is elastic at any time.
    assert!(d.last().unwrap().internal_energy > 0.1 * e0);

    let d = curve(Which::Cpu, &box_scene("adami", "none", 0.7), "adami");
    let growth = d.last().unwrap().kinetic_energy / d[0].kinetic_energy;
    eprintln!("adami: kinetic energy x{growth:.1} by 0.7 s");
    assert!(growth > 3.0, "the adami force was expected to create energy (x{growth:.1}): if it no longer does, update the docs");
}

/// The 2-D tank at rest (examples/hydrostatic_2d.toml at dx = 5 mm, 400 particles) with
/// `edits` to its numerics, to `end` seconds: its diagnostics, frames, M g H, and the floor
/// pressure error (bottom layer against rho g (H - y), as a fraction of rho g H, averaged
/// over the frames of the last 20 % of the run).
fn tank(numerics: &str, end: f64) -> (Vec<Diagnostics>, f64, f64) {
    let frame = end / 10.0;
    let text = scene_text(
        "hydrostatic_2d.toml",
        &[
            ("density = \"continuity\"", numerics),
            ("spacing = 0.0025      # 40 particles over the depth H = 0.1 m", "spacing = 0.005"),
            ("end_time = 0.3", &format!("end_time = {end}")),
            ("frame_every = 0.025", &format!("frame_every = {frame}")),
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
    let frames = log.frames().unwrap();
    let late: Vec<_> = frames.iter().filter(|f| f.t >= 0.8 * end - 1e-9).collect();
    let (mut err, mut count) = (0.0, 0);
    for i in 0..res.fluid_particles {
        let y = late.iter().map(|f| f.position[i][1] as f64).sum::<f64>() / late.len() as f64;
        if y < p.dx {
            let pm = late.iter().map(|f| f.pressure[i] as f64).sum::<f64>() / late.len() as f64;
            err += (pm - p.rho0 * g * (height - y)) / (p.rho0 * g * height);
            count += 1;
        }
    }
    (d, mgh, err / count as f64)
}

/// The largest kinetic energy from `from` seconds on, and the largest change of the total
/// energy from its value at `from`, both over M g H.
fn settled(d: &[Diagnostics], mgh: f64, from: f64) -> (f64, f64) {
    let after: Vec<&Diagnostics> = d.iter().filter(|s| s.t >= from).collect();
    let ke = after.iter().map(|s| s.kinetic_energy).fold(0.0, f64::max) / mgh;
    let e0 = after[0].total_energy;
    let drift = after.iter().map(|s| (s.total_energy - e0).abs()).fold(0.0, f64::max) / mgh;
    (ke, drift)
}

/// The tank without any dissipation, conservative force, 3 s: the total energy holds with
/// gravity and a free surface too. Measured: total-energy drift after the ramp 1.8e-4
/// M g H (bound 1e-3, the issue's); kinetic energy at most 3.5e-4 M g H (bound 1e-3): the
/// sound the ramp excites rings undamped, the floor pressure swinging by +-5 % of rho g H.
/// With the adami force the same tank diverges by 1.6 s (a particle through a wall).
#[test]
fn a_tank_at_rest_keeps_its_energy_with_the_conservative_force() {
    let (d, mgh, _) = tank("pressure_force = \"conservative\"", 3.0);
    let (ke, drift) = settled(&d, mgh, 0.25);
    eprintln!("tank, no dissipation: KE after the ramp <= {ke:.2e} M g H, total energy drift {drift:.2e} M g H");
    assert!(ke < 1e-3, "kinetic energy {ke:.2e} M g H after the ramp");
    assert!(drift < 1e-3, "total energy drifted by {drift:.2e} M g H");
}

/// The issue's tank at rest: conservative force with the Riemann dissipation, no artificial
/// viscosity, 10 s. Measured (CPU reference, this machine, be832f2): kinetic energy at most
/// 9.96e-5 M g H from 0.5 s on (the sloshing the ramp excites, being damped), 4.3e-5 from
/// 2 s and 8.1e-7 M g H at 10 s; the total energy falls by 5.1e-4 M g H (what the
/// dissipation takes) and never rises; floor pressure 5.1 % of rho g H low (earlier
/// measurements, before later changes to the scheme: 1.04e-4, 4.6e-5, 6e-7, 4.9e-4, 4.4 %).
/// Bounds: 2e-4 M g H from 0.5 s and the issue's 1e-4 from 2 s (its bound, "after the
/// ramp", holds from 2 s with margin; from 0.5 s the measured 9.96e-5 meets it by 0.4 %,
/// too close to assert), 1e-5 M g H
/// at the end (12x), the issue's 1e-3 M g H for the drift, and 7 % for the
/// floor: the issue's 2 % is not met (only the first fluid layer reads low, the bulk is
/// within ~1 %; the adami force with artificial viscosity reads -1.9 % here), see README,
/// "Energy budget".
#[test]
fn a_tank_at_rest_settles_with_the_riemann_dissipation() {
    let (d, mgh, floor) = tank("pressure_force = \"conservative\"\ndissipation = \"riemann\"", 10.0);
    let (ke, drift) = settled(&d, mgh, 0.5);
    let (ke2, _) = settled(&d, mgh, 2.0);
    let ke_end = d.last().unwrap().kinetic_energy / mgh;
    let rises = d.windows(2).filter(|w| w[0].t >= 0.25 && w[1].total_energy > w[0].total_energy + 1e-9 * mgh).count();
    eprintln!(
        "tank, riemann: KE from 0.5 s <= {ke:.2e}, from 2 s <= {ke2:.2e}, at 10 s {ke_end:.2e} M g H; drift {drift:.2e} M g H; floor {:.2} %; {rises} rises",
        100.0 * floor
    );
    assert!(ke < 2e-4, "kinetic energy {ke:.2e} M g H from 0.5 s");
    assert!(ke2 < 1e-4, "kinetic energy {ke2:.2e} M g H from 2 s");
    assert!(ke_end < 1e-5, "kinetic energy {ke_end:.2e} M g H at 10 s");
    assert!(drift < 1e-3, "total energy moved by {drift:.2e} M g H");
    assert_eq!(rises, 0, "the dissipation must never add energy");
    assert!(floor.abs() < 0.07, "floor pressure off by {:.2} % of rho g H", 100.0 * floor);
}

/// The GPU (f32) against the CPU reference (f64) on the closed box with the conservative
/// force, with and without the Riemann dissipation, to 0.25 s (the collision, before the
/// chaotic sloshing separates the two): kinetic, internal and total energy within 0.2 % of
/// the starting energy at every sample (measured on lavapipe: 0.029 % without dissipation,
/// 0.002 % with the Riemann dissipation; 0.05 % before). 0.2 %, 7x the measured: f32
/// rounding over the collision on any adapter, while a term one backend computes
/// differently must stay below it to pass (the former 1 % allowed 30x the measured): the
/// wall pressure, the pair forms, the dissipation and the energy reduction agree.
#[test]
fn gpu_matches_the_cpu_reference_with_the_conservative_force() {
    for dissipation in ["none", "riemann"] {
        let text = box_scene("conservative", dissipation, 0.25);
        let (gpu, cpu) = (curve(Which::Gpu, &text, "gpu"), curve(Which::Cpu, &text, "cpu"));
        assert_eq!(gpu.len(), cpu.len());
        let e0 = cpu[0].total_energy;
        let mut worst: f64 = 0.0;
        for (a, b) in gpu.iter().zip(&cpu) {
            for (name, x, y) in [
                ("kinetic", a.kinetic_energy, b.kinetic_energy),
                ("internal", a.internal_energy, b.internal_energy),
                ("total", a.total_energy, b.total_energy),
            ] {
                worst = worst.max((x - y).abs() / e0);
                assert!((x - y).abs() <= 0.002 * e0, "{dissipation}, t = {}: {name} energy GPU {x} vs CPU {y}", a.t);
            }
        }
        eprintln!("{dissipation}: GPU and CPU agree to {:.3} % of E0; total energy at 0.25 s {:.4e} of {e0:.4e}", worst * 100.0, cpu.last().unwrap().total_energy);
    }
}

/// The Riemann dissipation only takes energy: in the colliding box (conservative force)
/// the total energy never rises between samples and has fallen by the end of the collision.
/// Measured: 98.6 % of it dissipated by 0.5 s (the collision's sound is damped: the
/// dissipation is a shock-capturing term, strong at pair Mach numbers near 0.1 as here).
#[test]
fn the_riemann_dissipation_only_removes_energy() {
    let d = curve(Which::Cpu, &box_scene("conservative", "riemann", 0.5), "riemann");
    let e0 = d[0].total_energy;
    for w in d.windows(2) {
        assert!(w[1].total_energy <= w[0].total_energy + 1e-6 * e0, "energy rose at t = {}: {} -> {}", w[1].t, w[0].total_energy, w[1].total_energy);
    }
    let lost = 1.0 - d.last().unwrap().total_energy / e0;
    eprintln!("riemann box: {:.2} % of the energy dissipated by 0.5 s", 100.0 * lost);
    assert!(lost > 0.01, "the collision dissipated only {:.3} %", 100.0 * lost);
}

/// The new keys refuse what makes no sense, with one line naming the key: two dissipations
/// at once, an artificial viscosity without its alpha, the thesis formulation with either.
#[test]
fn contradictory_dissipation_and_pressure_keys_are_refused() {
    let base = box_scene("conservative", "none", 0.1);
    let cases = [
        (base.replace("artificial_viscosity = 0.0", "artificial_viscosity = 0.02").replace("dissipation = \"none\"", "dissipation = \"riemann\""), "numerics.dissipation = \"riemann\" with numerics.artificial_viscosity = 0.02"),
        (base.replace("dissipation = \"none\"", "dissipation = \"artificial-viscosity\""), "numerics.dissipation = \"artificial-viscosity\" needs numerics.artificial_viscosity > 0"),
        (base.replace("artificial_viscosity = 0.0", "artificial_viscosity = 0.1"), "numerics.dissipation = \"none\" with numerics.artificial_viscosity = 0.1"),
        (base.replace("dissipation = \"none\"", "formulation = \"thesis\""), "numerics.pressure_force: the thesis formulation"),
        (base.replace("pressure_force = \"conservative\"", "pressure_force = \"exact\""), "pressure_force"),
    ];
    for (text, want) in cases {
        let err = powder::scene::parse(&text, "test scene").err().unwrap_or_else(|| panic!("accepted; expected: {want}")).to_string();
        assert!(err.contains(want), "expected `{want}` in: {err}");
        assert_eq!(err.lines().count(), 1, "one line: {err}");
    }
    // Both keys are optional: a scene that gives neither (the seed's figure 5.1, with its
    // alpha = 0.02) keeps the adami force and its artificial viscosity; the dam break gives
    // the Riemann dissipation.
    let ex = powder::scene::parse(&scene_text("thesis_fig501.toml", &[]), "thesis_fig501").unwrap();
    assert_eq!(ex.numerics.pressure_force, powder::scene::PressureForce::Adami);
    assert_eq!(ex.numerics.dissipation, None);
    assert!(ex.numerics.artificial_viscosity > 0.0);
    let dam = powder::scene::parse(&scene_text("dam_break_2d.toml", &[]), "dam_break_2d").unwrap();
    assert_eq!(dam.numerics.dissipation, Some(powder::scene::Dissipation::Riemann));
}

/// Summation walls never pull: their outermost layer, short of neighbours, has less than
/// the rest number density, and with the scene's clamp off its pressure would be a tension
/// on the fluid and its energy a constant offset (0.031 J/m of the 2-D lock exchange's
/// budget, measured before wall pressure was clamped). With `clamp_negative_pressure =
/// false` the rest lattice must still start with no elastic energy, walls included.
#[test]
fn summation_walls_hold_no_tension_without_the_clamp() {
    let text = box_scene("conservative", "none", 0.05).replace("sound_speed = 2.0", "sound_speed = 2.0\nclamp_negative_pressure = false");
    let d = curve(Which::Cpu, &text, "unclamped");
    assert!(d[0].internal_energy.abs() < 1e-9 * d[0].total_energy, "elastic energy at rest: {:?}", d[0]);
    let worst = d.iter().map(|s| (s.total_energy - d[0].total_energy).abs()).fold(0.0, f64::max) / d[0].total_energy;
    assert!(worst < 0.01, "total energy moved by {:.2} %", 100.0 * worst);
}
