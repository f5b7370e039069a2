//! A carried density (`numerics.density = "continuity"`, issue 18): each particle's density
//! integrated from the continuity equation with Molteni & Colagrossi's density diffusion
//! (dynamic part only), instead of summed from its neighbours' positions every step.
//!
//! What it must show: the tank at rest settles without artificial viscosity or any other
//! dissipation, with its floor pressure right (a summed density reads the free surface and
//! the wall rows short); the GPU path follows the CPU reference; the combinations it cannot
//! serve are refused with one line. The Taylor-Green vortex, whose largest speed it takes
//! within the 2 %, is examples/taylor_green.toml, run whole in tests/taylor_green.rs.
use crate::common;

use common::*;
use powder::record::Diagnostics;
use powder::scene::resolve::Overrides;

/// The 2-D tank of examples/hydrostatic_2d.toml (H = 0.1 m, gravity ramped over 0.1 s) at
/// H/20, with the carried density and no artificial viscosity, to `end`.
fn tank(end: f64) -> String {
    scene_text(
        "hydrostatic_2d.toml",
        &[
            ("spacing = 0.0025", "spacing = 0.005"),
            ("end_time = 0.3", &format!("end_time = {end}")),
        ],
    )
}

fn curve(which: Which, text: &str) -> (Vec<Diagnostics>, Option<powder::record::ParticleFrame>) {
    let res = resolve(text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(which, &res, text, dir.path(), "run");
    (log.diagnostics().unwrap(), log.frames().unwrap().pop())
}

/// Measured (CPU reference, deterministic; H/20, 4 s): kinetic energy at most 8.3e-5
/// M g H in [1, 2] s and 4.6e-5 from 3 s, falling (the ramp's sound, damped by the density
/// diffusion alone: nothing else dissipates here; 1.8e-6 from 8 s in a 10 s run); total
/// energy drift 4.1e-4 M g H from 0.1 s (7.9e-4 over 10 s); floor layer 1.0 % under rho g
/// (H - y) at 4 s, while the sound still rings (0.44 % at 10 s). Bounds: the 1e-4 M g H once the ramp's sound has faded (3 s) and
/// falling, 1e-3 M g H of drift, 2 % on the floor pressure (tests/hydrostatic.rs's), no
/// particle below the floor.
#[test]
fn the_tank_at_rest_settles_without_artificial_viscosity() {
    let (d, frame) = curve(Which::Cpu, &tank(4.0));
    assert!((d.last().unwrap().t - 4.0).abs() < 1e-9);
    let mgh = d[0].total_mass * 9.81 * 0.1;
    let ke_in = |t0: f64, t1: f64| d.iter().filter(|s| s.t >= t0 && s.t <= t1).map(|s| s.kinetic_energy).fold(0.0, f64::max) / mgh;
    let e: Vec<f64> = d.iter().filter(|s| s.t >= 0.1).map(|s| s.total_energy).collect();
    let drift = (e.iter().copied().fold(f64::MIN, f64::max) - e.iter().copied().fold(f64::MAX, f64::min)) / mgh;
    let f = frame.unwrap();
    let mut rows: Vec<(f64, f64)> = (0..f.len()).map(|i| (f.position[i][1] as f64, f.pressure[i] as f64)).collect();
    rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let floor: Vec<&(f64, f64)> = rows.iter().take(20).collect();
    let rho_g_h = 1000.0 * 9.81 * 0.1;
    let floor_err = floor.iter().map(|(y, p)| (p - 1000.0 * 9.81 * (0.1 - y)) / rho_g_h).sum::<f64>() / floor.len() as f64;
    let (early, late) = (ke_in(1.0, 2.0), ke_in(3.0, 4.0));
    eprintln!("tank, carried density: kinetic energy {early:.2e} M g H in [1, 2] s, {late:.2e} from 3 s; drift {drift:.2e} M g H; floor {:+.2} %", 100.0 * floor_err);
    assert!(late < 1e-4, "kinetic energy {late:.2e} M g H after 3 s");
    assert!(late < 0.8 * early, "the tank's sound is not damped: {early:.2e} then {late:.2e} M g H");
    assert!(drift < 1e-3, "total energy drift {drift:.2e} M g H");
    assert!(floor_err.abs() < 0.02, "floor pressure {:+.2} % of rho g H off", 100.0 * floor_err);
    assert!(rows[0].0 > 0.0, "a particle went through the floor: y = {}", rows[0].0);
}

/// GPU (f32) against the CPU reference (f64) over 0.05 s of the tank (gravity, walls) and
/// of examples/taylor_green.toml: measured at the last sample total energy within 1.6e-6
/// (tank) and 1.4e-5 (vortex), kinetic energy of the vortex within 1.6e-5 (relative); the
/// run's largest compression rho/rho0 - 1 (one particle's) within 0.02 % (tank) and 1.5 %
/// (vortex) of itself. Bounds 1e-4, 1e-4 and 5 %: f32 rounding of a carried, integrated
/// density, to which a single particle's extreme is the most sensitive; a missing or wrong
/// term differs by far more (the summed density's vortex at 0.05 s: tens of percent).
#[test]
fn gpu_follows_the_cpu_reference_with_a_carried_density() {
    // examples/taylor_green.toml carries its density (tests/taylor_green.rs runs it whole).
    let vortex = scene_text("taylor_green.toml", &[("end_time = 2.0", "end_time = 0.05")]);
    assert!(vortex.contains("density = \"continuity\""));
    for (name, text) in [("tank", tank(0.05)), ("vortex", vortex)] {
        let ((gpu, _), (cpu, _)) = (curve(Which::Gpu, &text), curve(Which::Cpu, &text));
        assert_eq!(gpu.len(), cpu.len());
        let rel = |a: f64, b: f64| (a - b).abs() / b.abs().max(1e-300);
        let largest = |d: &[Diagnostics]| d.iter().map(|s| s.density_error_max).fold(0.0, f64::max);
        let (a, b) = (gpu.last().unwrap(), cpu.last().unwrap());
        let (e, rho, ke) = (rel(a.total_energy, b.total_energy), rel(largest(&gpu), largest(&cpu)), rel(a.kinetic_energy, b.kinetic_energy));
        eprintln!("{name}: GPU vs CPU at 0.05 s: total energy {e:.1e}, largest density error {rho:.1e}, kinetic energy {ke:.1e}");
        assert!(e < 1e-4 && rho < 0.05, "{name}: total energy {} vs {}, density error {} vs {}", a.total_energy, b.total_energy, largest(&gpu), largest(&cpu));
        if name == "vortex" {
            assert!(ke < 1e-4, "vortex kinetic energy {} vs {}", a.kinetic_energy, b.kinetic_energy);
        }
        // The carried density moved: the fluid was compressed (the tank under its weight,
        // the vortex by its pressure field), unlike the start.
        assert!(largest(&cpu) > 1e-4, "{name}: the density stayed at rest: {}", largest(&cpu));
    }
}

#[test]
fn combinations_without_a_carried_density_are_refused_with_one_line() {
    for (edit, expect) in [
        (("density = \"continuity\"", "density = \"continuity\"\nformulation = \"thesis\""), "thesis"),
        (("density = \"continuity\"", "density = \"continuity\"\npressure_force = \"conservative\""), "conservative"),
        (("density = \"continuity\"", "density_diffusion = 0.2"), "without numerics.density = \"continuity\""),
        (("density = \"continuity\"", "density = \"continuity\"\ndensity_diffusion = 2.0"), "density_diffusion = 2 is out of range"),
    ] {
        let text = scene_text("hydrostatic_2d.toml", &[edit]);
        let e = powder::scene::parse(&text, "tank.toml").unwrap_err().to_string();
        assert!(e.contains(expect) && !e.contains('\n'), "{e}");
    }
    let mixture = scene_text("lock_exchange.toml", &[("[numerics]", "[numerics]\ndensity = \"continuity\"")]);
    let e = powder::scene::parse(&mixture, "lock.toml").unwrap_err().to_string();
    assert!(e.contains("mixture") && e.contains("continuity"), "{e}");
}
