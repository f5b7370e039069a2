//! Gravity currents: the lock exchange (examples/lock_exchange.toml) and what held it back.
//!
//! A full-depth lock exchange in a closed tank, heavy fluid (phi = 1) in the left half and
//! the ambient (phi = 0) in the right, both at rest: the heavy fluid runs along the floor
//! under the light one at U = Fr sqrt(g' H), g' = g (rho+ - rho-)/rho+, with Fr = 1/2 in
//! Benjamin's (1968) energy-conserving theory (Shin, Dalziel & Linden 2004 measured
//! 0.45-0.5). Measured with the dense front (`core_front`, phi >= 0.5) over
//! T = t sqrt(g'/H) in [1, 2.5], after the slump has set up and before the end walls.
//!
//! It ran at Fr = 0.26 whatever the resolution, the viscosity or the sound speed, and the
//! slower the smaller the density difference (0.05 at 2 %): summed over particles, a
//! pressure p pins particle rows to each other and to the wall's rows with a force of
//! order p times the kernel-sum error, and the full hydrostatic pressure rho g H is
//! rho+/(rho+ - rho-) times the load that drives the current. Two things answer it:
//!
//! - `numerics.reference_pressure = "ambient"` measures pressures from the still ambient's
//!   hydrostatic pressure and gives each particle its buoyant weight: the same equations for
//!   a filled domain, with the pinning scaled down to the current's own load;
//! - a smoother kernel sum, h/dx = 1.6 instead of 1.3 (`numerics.smoothing_ratio`), which
//!   the example uses.
//!
//! And the Riemann dissipation against a wall now sees only the approach along the wall's
//! normal: it took the wall to stand still along every pair and braked a stream sliding
//! past a free-slip floor.
//!
//! And the pressure force: the adami form (the example's), whose walls take the fluid's
//! pressure smoothly, pins the floor row less than the conservative form's summation
//! walls, whose own number density ripples as fluid rows pass over them.
//!
//! All runs: 2-D, free-slip, the conservative pressure force with the Riemann dissipation
//! and no artificial viscosity, the mixture's mixing terms off (an immiscible pair), h/dx
//! = 1.6, unless named; CPU reference unless named.
use crate::common;

use common::*;
use powder::record::Diagnostics;
use powder::scene::resolve::Overrides;

/// Tank depth H [m]; the tank is 5 H long, the lock at its middle.
const H: f64 = 0.1;

/// The lock exchange at spacing H/`n` with heavy density `rho_plus` over an ambient of
/// 1 kg/m^3, with the ambient reference pressure or not, run to T = `t_end` (in units of
/// sqrt(H/g')).
fn lock(n: u32, rho_plus: f64, reference: bool, t_end: f64) -> String {
    lock_at(n, rho_plus, reference, 1.6, t_end)
}

/// [`lock`] at smoothing ratio h/dx = `ratio`.
fn lock_at(n: u32, rho_plus: f64, reference: bool, ratio: f64, t_end: f64) -> String {
    let reference = if reference { "reference_pressure = \"ambient\"" } else { "" };
    format!(
        r#"
name = "lock exchange"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [{l}, {H}]
[gravity]
vector = [0.0, -9.81]
ramp_time = 0.05
[mixture]
snow_density = {rho_plus}
snow_viscosity = 1.0e-5
air_density = 1.0
air_viscosity = 1.0e-5
ambient_air = true
mixing = false
coupling = false
log_laplacian = false
[walls]
slip = "free-slip"
[[fluid]]
min = [0.0, 0.0]
max = [{x0}, {H}]
phi = 1.0
[resolution]
spacing = {dx}
[numerics]
smoothing_ratio = {ratio}
pressure_force = "conservative"
dissipation = "riemann"
{reference}
[output]
end_time = {end}
frame_every = {end}
diagnostics_every = 0.01
front_direction = [1.0, 0.0]
"#,
        l = 5.0 * H,
        x0 = 2.5 * H,
        dx = H / n as f64,
        end = t_end * time_unit(rho_plus),
    )
}

/// sqrt(H/g') [s].
fn time_unit(rho_plus: f64) -> f64 {
    (H / (9.81 * (rho_plus - 1.0) / rho_plus)).sqrt()
}

fn run(which: Which, text: &str) -> Vec<Diagnostics> {
    let res = resolve(text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    run_to_log(which, &res, text, dir.path(), "lock").diagnostics().unwrap()
}

/// The dense front's Froude number U/sqrt(g'H) over T in [1, 2.5], as `powder bench
/// gravity-current` measures it (a least-squares line through core_front).
fn froude(d: &[Diagnostics], rho_plus: f64) -> f64 {
    let fr = powder::bench::reference::lock_exchange_froude(d, H, 9.81 * (rho_plus - 1.0) / rho_plus);
    assert!(fr.is_finite() && d.last().unwrap().t / time_unit(rho_plus) >= 2.5, "no Froude number over T = [1, 2.5]");
    fr
}

/// The conservative pressure force with h/dx = 1.6 and the ambient reference runs the 10 %
/// lock exchange near Benjamin's speed, and with the defaults (h/dx = 1.3, no reference) at
/// about half of it (measured Fr 0.447 against 0.257, H/20). The lower bound, 10 % under
/// the measured, catches a return of the pinning; the upper one a current faster than the
/// energy-conserving theory allows, with a 4 % margin for the fit over a single-particle
/// front. No particle faster than twice U = sqrt(g'H)/2 (measured 0.22 m/s, 1.5 U).
#[test]
fn the_lock_exchange_runs_near_benjamins_speed() {
    let u = 0.5 * (9.81 * 0.1 / 1.1 * H).sqrt();
    let with = run(Which::Cpu, &lock(20, 1.1, true, 2.6));
    let fr = froude(&with, 1.1);
    let without = run(Which::Cpu, &lock_at(20, 1.1, false, 1.3, 2.6));
    let fr0 = froude(&without, 1.1);
    eprintln!("Fr: {fr:.3} with h/dx = 1.6 and the reference, {fr0:.3} with the defaults");
    assert!((0.39..=0.52).contains(&fr), "Fr = {fr:.3} (Benjamin: 0.5)");
    assert!(fr0 < fr - 0.05, "the numerics should matter: {fr0:.3} with the defaults, {fr:.3} with h/dx = 1.6 and the reference");
    eprintln!("fastest particle {:.2} U", with.iter().map(|s| s.max_speed).fold(0.0, f64::max) / u);
    for s in &with {
        assert!(s.max_speed < 2.0 * u, "t = {}: {} m/s against U = {u:.3}", s.t, s.max_speed);
    }
}

/// With the adami pressure force (the example's, whose walls take the fluid's pressure
/// smoothly instead of their own number density's, which ripples as fluid rows pass over
/// them) the same current runs at Benjamin's speed (measured 0.512 at H/20; the CLI run of
/// the example, with mixing on, 0.49). The bound is the issue's 5 % with a 2 % margin for
/// the single-particle front; no particle faster than twice U.
#[test]
fn with_adami_walls_the_lock_exchange_runs_at_benjamins_speed() {
    let u = 0.5 * (9.81 * 0.1 / 1.1 * H).sqrt();
    let text = lock(20, 1.1, true, 2.6).replace("pressure_force = \"conservative\"", "pressure_force = \"adami\"");
    let d = run(Which::Cpu, &text);
    let fr = froude(&d, 1.1);
    eprintln!("Fr with adami walls: {fr:.3}");
    assert!((0.465..=0.535).contains(&fr), "Fr = {fr:.3} (Benjamin: 0.5)");
    for s in &d {
        assert!(s.max_speed < 2.0 * u, "t = {}: {} m/s against U = {u:.3}", s.t, s.max_speed);
    }
}

/// The reference pressure takes the density difference out of the pinning: at 2 % and the
/// default h/dx = 1.3 the current runs with it and all but stops without it (measured Fr
/// 0.361 and 0.036, H/20; at h/dx = 1.6, 0.34 and 0.31). Bounds: 20 % under the measured,
/// and the run without at less than half.
#[test]
fn a_weak_current_needs_the_ambient_reference() {
    let with = froude(&run(Which::Cpu, &lock_at(20, 1.02, true, 1.3, 2.6)), 1.02);
    let without = froude(&run(Which::Cpu, &lock_at(20, 1.02, false, 1.3, 2.6)), 1.02);
    eprintln!("Fr at 2 %, h/dx = 1.3: {with:.3} with the reference, {without:.3} without");
    assert!((0.28..=0.55).contains(&with), "Fr = {with:.3} at a 2 % density difference");
    assert!(without < 0.5 * with, "without the reference {without:.3}, with {with:.3}");
}

/// The buoyancy form is the same mechanics: a closed inviscid box (no-slip walls with no
/// viscosity, so every wall force comes from a potential; no dissipation) keeps its total
/// energy, the reference's share included, once gravity is on. The plain form conserves it
/// exactly up to the time integration; the buoyancy form up to the work of the upthrust's
/// mismatch with the lattice factor, (1/f_G - 1) rho- V g, which is of the order of the
/// fluid's compression (measured: 2.5e-5 and 2.3e-3 of the potential energy released by
/// T = 1, at H/10). Bound: 1 % of it.
#[test]
fn the_buoyancy_form_keeps_the_energy_of_an_inviscid_box() {
    for reference in [false, true] {
        let text = lock(10, 1.1, reference, 1.0)
            .replace("slip = \"free-slip\"", "slip = \"no-slip\"")
            .replace("dissipation = \"riemann\"", "dissipation = \"none\"")
            .replace("viscosity = 1.0e-5", "viscosity = 0.0");
        let d = run(Which::Cpu, &text);
        let on: Vec<&Diagnostics> = d.iter().filter(|s| s.t >= 0.05).collect();
        let e0 = on[0].total_energy;
        let released = on[0].potential_energy - on.last().unwrap().potential_energy;
        assert!(released > 0.0, "the current released no potential energy");
        let drift = on.iter().map(|s| (s.total_energy - e0).abs()).fold(0.0, f64::max);
        eprintln!("reference {reference}: drift {drift:.3e} J/m, released {released:.3e} J/m");
        assert!(drift < 0.01 * released, "reference {reference}: drift {drift:.3e} of {released:.3e}");
    }
}

/// The GPU runs the same scheme: the buoyancy form, its share of the energy and the
/// Riemann dissipation along the walls' normal (measured at 0.1 s, lavapipe: kinetic energy
/// 7.2e-7, internal energy 4.9e-8 relative). Bounds: 1e-4 and 1e-6, about 140x and 20x the
/// measured, room for another f32 adapter's rounding over 900 steps of a noisy flow (the
/// two have not separated by 0.1 s: the difference is rounding, not chaos). A term that
/// differs between the backends (the buoyancy form, the reference pressure, the wall
/// dissipation) would have to move the energies by less than that over 900 steps to pass;
/// the former 1e-2 and 1e-5 let through differences 10 000x and 200x the measured.
#[test]
fn gpu_follows_the_cpu_reference_for_the_lock_exchange() {
    let text = lock(20, 1.1, true, 0.3);
    let (cpu, gpu) = (run(Which::Cpu, &text), run(Which::Gpu, &text));
    let (c, g) = (cpu.last().unwrap(), gpu.last().unwrap());
    let ke = (g.kinetic_energy - c.kinetic_energy).abs() / c.kinetic_energy;
    let ie = (g.internal_energy - c.internal_energy).abs() / c.internal_energy;
    eprintln!("GPU against CPU at {} s: kinetic energy {ke:.2e}, internal {ie:.2e}", c.t);
    assert!(ke < 1e-4 && ie < 1e-6, "t = {}: kinetic energy {ke:.2e}, internal {ie:.2e}", c.t);
}

/// A stream sliding along a free-slip floor keeps its speed (measured: within 0.6 % over
/// 1 s, +0.2 % at 1 s, the start's pressure transient; before the Riemann dissipation at
/// walls acted along their normal only it lost 15 % in 1.4 s).
#[test]
fn a_stream_keeps_its_speed_along_a_free_slip_floor() {
    let text = r#"
name = "stream"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [0.2, 0.1]
periodic = [true, false]
[gravity]
vector = [0.0, -9.81]
ramp_time = 0.05
[material]
density = 1000.0
viscosity = 1.0e-6
[walls]
slip = "free-slip"
[[fluid]]
min = [0.0, 0.0]
max = [0.2, 0.1]
velocity = [0.15, 0.0]
[resolution]
spacing = 0.005
[numerics]
pressure_force = "conservative"
dissipation = "riemann"
[output]
end_time = 1.0
frame_every = 1.0
diagnostics_every = 0.05
"#;
    let d = run(Which::Cpu, text);
    let m = d[0].total_mass;
    let worst = d.iter().map(|s| (2.0 * s.kinetic_energy / m).sqrt() / 0.15 - 1.0).fold(0.0, |w: f64, e| if e.abs() > w.abs() { e } else { w });
    eprintln!("stream: rms speed at most {:+.2} % from 0.15 m/s", worst * 100.0);
    for s in &d {
        let u = (2.0 * s.kinetic_energy / m).sqrt();
        assert!((u / 0.15 - 1.0).abs() < 0.01, "t = {}: rms speed {u:.4} m/s of 0.15", s.t);
    }
}

/// The buoyancy form needs a filled domain and gravity across walls: refused otherwise, in
/// one line naming the key.
#[test]
fn the_ambient_reference_is_refused_where_it_would_change_the_physics() {
    let refused = |text: &str| match powder::scene::parse(text, "t") {
        Err(e) => e.to_string(),
        Ok(s) => powder::scene::resolve(&s, &Overrides::default()).err().expect("refused").to_string(),
    };
    let open = lock(10, 1.1, true, 1.0).replace("ambient_air = true", "ambient_air = false");
    let periodic = lock(10, 1.1, true, 1.0)
        .replace("max = [0.5, 0.1]\n", "max = [0.5, 0.1]\nperiodic = [true, false]\n")
        .replace("vector = [0.0, -9.81]", "vector = [1.0, -9.81]");
    let thesis = lock(10, 1.1, true, 1.0)
        .replace("pressure_force = \"conservative\"\n", "formulation = \"thesis\"\n")
        .replace("dissipation = \"riemann\"\n", "")
        .replace("ambient_air = true", "ambient_air = false");
    for text in [open, periodic, thesis] {
        let err = refused(&text);
        assert!(err.contains("numerics.reference_pressure") && !err.contains('\n'), "{err}");
    }
}
