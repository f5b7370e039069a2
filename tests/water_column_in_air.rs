//! One sound speed for every phase (issue 18, item 4): `numerics.stiffness = "per-phase"`.
//!
//! The case is the two-phase dam break of Colagrossi & Landrini (2003): the Martin & Moyce
//! water column (a = 2.25 in wide, 2a high; tests/dam_break.rs) collapsing in a closed box
//! full of air at rest, rho+/rho- = 1000, in 2-D. Under the common stiffness the air has the
//! sound speed c0 sqrt(1000) = 31.6 c0 and the step follows it; per phase both have c0,
//! unlike pairs meet at the impedance-weighted pressure and the water counts the air by its
//! mass in its number density, so it sees the air as a free surface. Air this light barely
//! slows the water over the distances run here, so the water's front must be the
//! single-phase run's: the comparison is against the same code without air, and the
//! single-phase run itself is checked against the experiment in tests/dam_break.rs.
//!
//! Both runs: a/20, free-slip walls, the conservative pressure force with the Riemann
//! dissipation and no artificial viscosity, CPU reference unless named.
use crate::common;

use common::*;
use powder::record::Diagnostics;
use powder::scene::resolve::Overrides;

/// Column width a [m].
const A: f64 = 0.05715;

/// The column scene at spacing a/`n`: water alone (`air` false) or in air with the given
/// stiffness.
fn scene(n: u32, air: bool, stiffness: &str, end: f64) -> String {
    let medium = if air {
        "[mixture]\nsnow_density = 1000.0\nsnow_viscosity = 1.0e-6\nair_density = 1.0\nair_viscosity = 1.5e-5\n\
         mixing = false\ncoupling = false\nlog_laplacian = false\nambient_air = true"
    } else {
        "[material]\ndensity = 1000.0\nviscosity = 1.0e-6"
    };
    let phi = if air { "phi = 1.0" } else { "" };
    format!(
        r#"
name = "water column in air"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [{xmax}, {ymax}]
[gravity]
vector = [0.0, -9.81]
{medium}
[[fluid]]
min = [0.0, 0.0]
max = [{A}, {h}]
{phi}
[walls]
slip = "free-slip"
[resolution]
spacing = {dx}
[numerics]
pressure_force = "conservative"
dissipation = "riemann"
stiffness = "{stiffness}"
[output]
end_time = {end}
frame_every = 0.02
diagnostics_every = 0.0025
front_direction = [1.0, 0.0]
"#,
        xmax = 5.0 * A,
        ymax = 2.5 * A,
        h = 2.0 * A,
        dx = A / n as f64,
    )
}

fn run(which: Which, text: &str) -> (Vec<Diagnostics>, Vec<powder::record::ParticleFrame>) {
    let res = resolve(text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(which, &res, text, dir.path(), "column");
    (log.diagnostics().unwrap(), log.frames().unwrap())
}

/// The water's front: the whole fluid's alone, the snow (phi = 1) particles' in air.
fn water_front(s: &Diagnostics) -> f64 {
    s.core_front.unwrap_or(s.front_position)
}

/// Dimensionless time T = t sqrt(2 g / a) (Martin & Moyce).
fn big_t(t: f64) -> f64 {
    t * (2.0 * 9.81 / A).sqrt()
}

/// In air, per phase, the water's front stays within 3 % (the issue's bound) of the
/// single-phase run's, in Z = x/a over T in [0.5, 3] (measured -0.9 %, at T = 2.1; +2.0 %
/// before the Riemann dissipation at walls took the normal approach only), with about as
/// many steps per simulated second (the issue asks for 2x; measured 1.03x: 3 072 against
/// 2 988, where the common stiffness takes about 31.6x). A wrong interface
/// (the water's pressure following the air's compression, without the density weights)
/// ejected water particles ahead of the column in a trial run: the front then ran 35-50 %
/// ahead of travel, which this catches.
///
/// No particle moves faster than twice the free-fall speed from the column's top,
/// 2 sqrt(2 g 2a) = 3.0 m/s: potential flow around a moving body reaches twice its speed
/// on a circular cylinder, and the fastest water runs at about the free-fall speed
/// (measured: water 1.69 m/s, air 1.61 m/s). The total energy does not rise beyond the time
/// integration's error between samples and falls over the run: unlike pairs take no energy
/// from nowhere.
#[test]
fn the_water_column_collapses_in_air_as_it_does_alone() {
    let end = 0.17;
    let (alone, _) = run(Which::Cpu, &scene(20, false, "common", end));
    let (in_air, frames) = run(Which::Cpu, &scene(20, true, "per-phase", end));
    assert_eq!(alone.len(), in_air.len());
    let mut worst = (0.0, 0.0f64);
    for (s, w) in alone.iter().zip(&in_air) {
        assert!((s.t - w.t).abs() < 1e-12);
        let tt = big_t(s.t);
        if (0.5..=3.0).contains(&tt) {
            let (z1, z2) = (water_front(s) / A, water_front(w) / A);
            let dev = (z2 - z1) / z1;
            if dev.abs() > worst.1.abs() {
                worst = (tt, dev);
            }
        }
    }
    let (last_alone, last_air) = (alone.last().unwrap(), in_air.last().unwrap());
    let steps = last_air.step as f64 / last_alone.step as f64;
    eprintln!(
        "water in air, per phase, a/20: worst front deviation from the single-phase run {:+.2} % at T = {:.2}; steps {} against {} ({steps:.2}x)",
        worst.1 * 100.0,
        worst.0,
        last_air.step,
        last_alone.step
    );
    assert!(worst.1.abs() <= 0.03, "the water front in air departs from the single-phase run by {:+.2} % at T = {:.2}", worst.1 * 100.0, worst.0);
    assert!(steps <= 2.0, "{steps:.2}x the single-phase run's steps");
    assert!(big_t(last_air.t) > 3.0);

    let bound = 2.0 * (2.0 * 9.81 * 2.0 * A).sqrt();
    let (mut air_max, mut water_max) = (0.0f32, 0.0f32);
    for f in &frames {
        for (v, &phi) in f.velocity.iter().zip(&f.phi) {
            let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            if phi > 0.5 { water_max = water_max.max(s) } else { air_max = air_max.max(s) }
        }
    }
    eprintln!("fastest in the frames: water {water_max:.2} m/s, air {air_max:.2} m/s (bound {bound:.2})");
    assert!((air_max as f64) < bound && (water_max as f64) < bound, "water {water_max} m/s, air {air_max} m/s against {bound:.2}");
    let vmax = in_air.iter().map(|s| s.max_speed).fold(0.0, f64::max);
    assert!(vmax < bound, "fastest particle between frames {vmax:.2} m/s");
    // Between samples the total energy may rise by the leapfrog's own energy error (the
    // Riemann dissipation at the walls acts on the normal approach only and no longer hides
    // it: measured 2.0e-6 of the energy at t = 0.015, while the flow is still slow); over
    // the run it falls.
    let rise = in_air.windows(2).map(|p| (p[1].total_energy - p[0].total_energy) / p[0].total_energy.abs()).fold(f64::MIN, f64::max);
    let (first, last) = (in_air[0].total_energy, in_air.last().unwrap().total_energy);
    eprintln!("total energy: largest rise between samples {rise:.2e} of it, {first} -> {last} over the run");
    assert!(rise < 1e-5, "total energy rises by {rise:.2e} of it between samples");
    assert!(last < first, "total energy {first} -> {last}");
}

/// The GPU runs the same per-phase interface as the CPU reference: at t = 0.04 s (690
/// steps, the column a third collapsed) kinetic energy within 1e-3 and the water front
/// within a/100 (f32 against f64; measured 4.1e-5 and 9.2e-5 a).
#[test]
fn gpu_follows_the_cpu_reference_for_water_in_air() {
    let text = scene(20, true, "per-phase", 0.04);
    let (cpu, _) = run(Which::Cpu, &text);
    let (gpu, _) = run(Which::Gpu, &text);
    let (c, g) = (cpu.last().unwrap(), gpu.last().unwrap());
    assert!((c.t - 0.04).abs() < 1e-9 && (g.t - 0.04).abs() < 1e-6);
    let dke = (g.kinetic_energy - c.kinetic_energy).abs() / c.kinetic_energy;
    let dfront = (water_front(g) - water_front(c)).abs() / A;
    eprintln!("GPU against CPU at 0.04 s: kinetic energy {dke:.2e}, front {dfront:.2e} a, steps {} and {}", g.step, c.step);
    assert!(dke < 1e-3, "kinetic energy differs by {dke:.2e}");
    assert!(dfront < 0.01, "front differs by {dfront:.2e} a");
}

/// The step's sound speed: the common stiffness gives the air c0 sqrt(rho+/rho-), per phase
/// every particle has c0, and the speed limit no longer scales with the phase.
#[test]
fn per_phase_stiffness_gives_the_air_the_water_sound_speed() {
    let common = resolve(&scene(10, true, "common", 0.1), &Overrides::default()).params;
    let per = resolve(&scene(10, true, "per-phase", 0.1), &Overrides::default()).params;
    assert_eq!(common.c0, per.c0);
    assert!((common.c_max / common.c0 - 1000f64.sqrt()).abs() < 1e-9);
    assert_eq!(per.c_max, per.c0);
    assert!(common.max_speed_scales && !per.max_speed_scales);
    assert_eq!(per.sound_speed(0.0), per.c0);
    let b = |p: &powder::model::Params, phi: f64| p.tait().stiffness(p.rest_density(phi));
    assert!((b(&per, 0.0) / b(&per, 1.0) - 1e-3).abs() < 1e-15);
    assert_eq!(b(&common, 0.0), b(&common, 1.0));
}

/// A single-phase scene has no unlike pairs: per phase it runs bit for bit as under the
/// common stiffness (0.05 s of the column alone at a/10).
#[test]
fn per_phase_stiffness_changes_nothing_for_one_phase() {
    let (a, _) = run(Which::Cpu, &scene(10, false, "common", 0.05));
    let (b, _) = run(Which::Cpu, &scene(10, false, "per-phase", 0.05));
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(&b) {
        assert_eq!((x.step, x.kinetic_energy.to_bits(), x.front_position.to_bits()), (y.step, y.kinetic_energy.to_bits(), y.front_position.to_bits()), "at t = {}", x.t);
    }
    assert!(a.last().unwrap().kinetic_energy > 0.0);
}

/// Water at rest under air in a closed tank (0.4 m wide, 0.1 m of water under 0.1 m of air,
/// H/10, gravity ramped over 0.1 s, 3 s): the water stays at rest, kinetic energy below
/// 1e-4 M g H from 2.5 s on (measured 6.2e-5 at most from 2.5 s; before, 4.9e-5 at 3 s,
/// 1.0e-4 at 2 s, 3.3e-4 at 0.6 s: the ramp's sound, ringing down), and the total energy
/// never rises by more than 1e-4 of itself between samples once gravity is on. The air next
/// to the water does move: its fastest particle runs at 0.2-0.5 m/s, because the
/// impedance-weighted pressure hands it a thousandth of the water's hydrostatic pressure
/// over the kernel's reach, as much as its own weight (README, "Open"; measured up to
/// 0.70 m/s, 0.68 before); the bound here, sqrt(g H) = 1 m/s, only catches a blow-up.
#[test]
fn water_at_rest_under_air_stays_at_rest() {
    let text = r#"
name = "water at rest under air"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [0.4, 0.2]
[gravity]
vector = [0.0, -9.81]
ramp_time = 0.1
[mixture]
snow_density = 1000.0
snow_viscosity = 1.0e-6
air_density = 1.0
air_viscosity = 1.5e-5
mixing = false
coupling = false
log_laplacian = false
ambient_air = true
[[fluid]]
min = [0.0, 0.0]
max = [0.4, 0.1]
phi = 1.0
[walls]
slip = "free-slip"
[resolution]
spacing = 0.01
[numerics]
pressure_force = "conservative"
dissipation = "riemann"
stiffness = "per-phase"
[output]
end_time = 3.0
frame_every = 1.0
diagnostics_every = 0.05
"#;
    let (d, _) = run(Which::Cpu, text);
    let mgh = 1000.0 * 0.4 * 0.1 * 9.81 * 0.1;
    let late = d.iter().filter(|s| s.t >= 2.5 - 1e-9).map(|s| s.kinetic_energy).fold(0.0, f64::max);
    let vmax = d.iter().map(|s| s.max_speed).fold(0.0, f64::max);
    eprintln!("water under air: kinetic energy from 2.5 s at most {:.2e} M g H; fastest particle {vmax:.2} m/s", late / mgh);
    assert!((d.last().unwrap().t - 3.0).abs() < 1e-9);
    assert!(late < 1e-4 * mgh, "kinetic energy {:.2e} M g H", late / mgh);
    assert!(vmax < (9.81f64 * 0.1).sqrt(), "fastest particle {vmax:.2} m/s");
    for pair in d.windows(2).filter(|p| p[0].t >= 0.1) {
        let (e0, e1) = (pair[0].total_energy, pair[1].total_energy);
        assert!(e1 <= e0 + 1e-4 * e0.abs(), "total energy rises at t = {}: {e0} -> {e1}", pair[1].t);
    }
}

/// The thesis formulation keeps its own equation of state: per-phase stiffness with it is
/// refused in one line naming the key.
#[test]
fn per_phase_stiffness_is_refused_with_the_thesis_formulation() {
    let text = scene(10, false, "per-phase", 0.1).replace("[numerics]\n", "[numerics]\nformulation = \"thesis\"\n");
    let text = text.replace("pressure_force = \"conservative\"\n", "").replace("dissipation = \"riemann\"\n", "");
    let err = match powder::scene::parse(&text, "t") {
        Err(e) => e.to_string(),
        Ok(s) => powder::scene::resolve(&s, &Overrides::default()).err().expect("refused").to_string(),
    };
    assert!(err.contains("numerics.stiffness") && !err.contains('\n'), "{err}");
}
