//! The snow/air mixture model (seed section 3.2, Dutykh et al. 2011): Fick mixing against
//! the analytic erf solution, each Dutykh momentum term against an analytic field on both
//! backends, and stability over the extremes of the density ratio and phi.
use crate::common;

use common::*;
use powder::scene::resolve::Overrides;
use powder::solver::cpu::CpuSolver;

// The diffusion scene (`powder::bench::study::diffusion_text(n, ...)`): a fully periodic
// box of air and snow, at rest, without gravity: snow (phi = 1) fills x < 0.2 m, ambient
// air the rest; 2n x 6 x 6 particles at dx = 0.2/n m (n = 20: 40 x 6 x 6 at 1 cm).

/// phi(x, t) for phi = 1 on (0, L/2) of a period L, phi = 0 elsewhere: a sum of erf images.
fn erf_solution(x: f64, t: f64, kappa: f64, period: f64) -> f64 {
    powder::bench::reference::erf_step(x, t, kappa, period)
}

/// One diffusion run's deviation from the erf solution: (max, rms) against the true kappa,
/// and against the erf of a diffusivity 5 % high and 5 % low (the "wrong" references the
/// bound must reject), and the relative mass drift.
struct Diffusion {
    max: f64,
    rms: f64,
    wrong: [(f64, f64); 2],
    fit: f64,
    drift: f64,
}

fn diffusion_error(which: Which) -> Diffusion {
    diffusion_error_at(which, 20)
}

fn diffusion_error_at(which: Which, n: u32) -> Diffusion {
    // kappa t = 4e-4 m^2: the erf width sqrt(4 kappa t) = 4 dx, resolved by ~8 particles.
    let (kappa, end) = (4e-4, 1.0);
    let text = powder::bench::study::diffusion_text(n, kappa, end);
    let res = resolve(&text, &Overrides::default());
    assert_eq!(res.fluid_particles, (2 * n * 6 * 6) as usize);
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(which, &res, &text, dir.path(), "diffusion");
    let frames = log.frames().unwrap();
    let last = frames.last().unwrap();
    assert!((last.t - end).abs() < 1e-9);
    let error = |k: f64| {
        let (mut worst, mut sq) = (0.0f64, 0.0f64);
        for (x, &phi) in last.position.iter().zip(&last.phi) {
            let e = (phi as f64 - erf_solution(x[0] as f64, end, k, 0.4)).abs();
            worst = worst.max(e);
            sq += e * e;
        }
        (worst, (sq / last.phi.len() as f64).sqrt())
    };
    let (max, rms) = error(kappa);
    let wrong = [error(1.05 * kappa), error(0.95 * kappa)];
    // The diffusivity whose erf fits the run best (least rms), as a multiple of kappa.
    let fit = (0..=400)
        .map(|i| 0.8 + 0.001 * i as f64)
        .map(|f| (f, error(f * kappa).1))
        .fold((0.0, f64::MAX), |a, b| if b.1 < a.1 { b } else { a });
    let d = log.diagnostics().unwrap();
    let (m0, m1) = (d[0].total_mass, d.last().unwrap().total_mass);
    eprintln!(
        "{which:?}: phi error max {max:.4}, rms {rms:.4}; against 1.05 kappa: max {:.4}, rms {:.4}; against 0.95 kappa: max {:.4}, rms {:.4}; best fit {:.3} kappa (rms {:.4}); mass drift {:.2e}",
        wrong[0].0,
        wrong[0].1,
        wrong[1].0,
        wrong[1].1,
        fit.0,
        fit.1,
        (m1 - m0) / m0
    );
    Diffusion { max, rms, wrong, fit: fit.0, drift: ((m1 - m0) / m0).abs() }
}

/// Diffusion alone relaxes a phi step like erf, and total mass stays constant.
///
/// The first-derivative Laplacian is exact for quadratic fields on the rest lattice (its
/// lattice factor), so its error is the O(h^2) truncation on the erf profile of width
/// 4 dx, plus the start: the initial step sits between two lattice layers, the analytic
/// one at a point. Measured on both backends: max 0.0049, rms 0.0025 of the jump; the
/// best-fitting erf has 0.969 kappa: the truncation makes the run diffuse 3 % slow
/// (`fick_resolution_study`: 0.993 kappa, max 0.0012 at twice the resolution, so it is
/// the O(h^2) error, not a wrong coefficient).
///
/// Bounds, set to reject a diffusivity 5 % off (the old max bound, 0.02 of the jump, let
/// one about 15 % off pass):
/// - max 0.008 and rms 0.004 of the jump (1.6x the measured): the same run against
///   erf(1.05 kappa) measures max 0.0107, rms 0.0058, so a run 5 % slow fails both (25 %
///   and 31 % beyond the bounds; asserted from the same run). Against erf(0.95 kappa) it
///   measures 0.0032, 0.0019, better than against kappa (the run is 3 % slow), so these
///   bounds cannot see a run 5 % fast;
/// - the fitted diffusivity in [0.95, 0.99] kappa (0.02 either side of the measured
///   0.969): a run 5 % fast fits 1.017, one 5 % slow 0.921, and forgetting the lattice
///   factor (f_L = 0.96) fits 0.929 (tests/disordered.rs's `measure_bugs`).
///
/// Bound on mass: pairwise antisymmetric exchange conserves it to rounding: 1e-12 in f64;
/// in f32 each particle's sum rounds on its own: measured 1.3e-14 (CPU), 1.1e-7 (GPU).
#[test]
fn fick_mixing_relaxes_a_step_like_erf() {
    for (which, mass_tol) in [(Which::Cpu, 1e-12), (Which::Gpu, 1e-6)] {
        let d = diffusion_error(which);
        assert!(d.max < FICK_MAX, "{which:?}: phi differs from erf by {:.4}", d.max);
        assert!(d.rms < FICK_RMS, "{which:?}: rms {:.4}", d.rms);
        assert!(FICK_FIT.contains(&d.fit), "{which:?}: the run diffuses like {:.3} kappa, outside {FICK_FIT:?}", d.fit);
        // The profile bounds reject the erf of a diffusivity 5 % high: a run 5 % slow fails.
        let (max, rms) = d.wrong[0];
        assert!(
            max >= FICK_MAX && rms >= FICK_RMS,
            "{which:?}: the bounds would pass erf(1.05 kappa): max {max:.4}, rms {rms:.4}"
        );
        // A run 5 % fast fits 1.05 times the measured diffusivity: outside the window.
        assert!(!FICK_FIT.contains(&(1.05 * d.fit)) && !FICK_FIT.contains(&(d.fit / 1.05)));
        assert!(d.drift <= mass_tol, "{which:?}: mass drifted by {:.2e}", d.drift);
    }
}

/// Measurement: the fitted diffusivity at 20 and 40 particles across the snow (CPU).
#[test]
#[ignore]
fn fick_resolution_study() {
    for n in [20, 40] {
        eprint!("n = {n}: ");
        diffusion_error_at(Which::Cpu, n);
    }
}

const FICK_MAX: f64 = 0.008;
const FICK_RMS: f64 = 0.004;
const FICK_FIT: std::ops::RangeInclusive<f64> = 0.95..=0.99;

/// A periodic box with a smooth stratification phi(y) = 0.5 + 0.25 sin(k y) and a shear flow
/// u(y) = U sin(k y) (x-velocity), no gravity.
fn field_scene(terms: &str) -> powder::scene::Resolved {
    let text = format!(
        r#"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.06, 0.4, 0.06]
periodic = [true, true, true]
[gravity]
vector = [0.0, 0.0, 0.0]
[mixture]
snow_density = 100.0
snow_viscosity = 1e-3
air_density = 10.0
air_viscosity = 1e-5
mixing = false
{terms}
ambient_air = true
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.06, 0.01, 0.06]
[resolution]
spacing = 0.01
[numerics]
sound_speed = 10.0
[output]
end_time = 0.01
frame_every = 0.01
"#
    );
    let mut res = resolve(&text, &Overrides::default());
    let k = 2.0 * std::f64::consts::PI / 0.4;
    for i in 0..res.fluid_pos.len() {
        let y = res.fluid_pos[i][1];
        res.fluid_phi[i] = 0.5 + 0.25 * (k * y).sin();
        res.fluid_vel[i] = [0.1 * (k * y).sin(), 0.0, 0.0];
    }
    res
}

/// Accelerations on both backends, as (cpu, gpu), in id order.
fn accelerations(res: &powder::scene::Resolved) -> (Vec<[f64; 4]>, Vec<[f64; 4]>) {
    let cpu = CpuSolver::new(res).accelerations();
    let gpu = gpu(res).accelerations().unwrap();
    (cpu, gpu)
}

/// The Dutykh coefficients of `field_scene`, written out from the model's published form
/// (Dutykh, Acary-Robert & Bresch 2011; the seed's section 3.2; README, "The snow/air
/// mixture"), not taken from powder: rho+ = 100, nu+ = 1e-3, rho- = 10, nu- = 1e-5, no
/// diffusivity given, so kappa = 2 nu_bar. Returns (kappa, 2 kappa mu0): the coupling
/// coefficient and that of the log-Laplacian term.
fn dutykh_coefficients() -> (f64, f64) {
    let (rp, np, rm, nm) = (100.0f64, 1e-3f64, 10.0f64, 1e-5f64);
    // mu(phi) = phi rho+ nu+ + (1 - phi) rho- nu- = mu0 + nu_bar rho(phi), rho affine in phi.
    let nu_bar = (np * rp - nm * rm) / (rp - rm);
    let mu0 = rp * rm * (nm - np) / (rp - rm);
    // The affine form reproduces the direct viscosity at both pure phases (a check on the
    // two formulas above, not on powder).
    for (phi, mu) in [(0.0, rm * nm), (1.0, rp * np)] {
        let rho = phi * rp + (1.0 - phi) * rm;
        assert!((mu0 + nu_bar * rho - mu).abs() < 1e-12 * mu, "mu0 + nu_bar rho != mu at phi = {phi}");
    }
    let kappa = 2.0 * nu_bar;
    // Dutykh's momentum equation: 2 nu_bar (...) = kappa (...), and the pressure
    // correction 4 nu_bar mu0 lap(log rho) = 2 kappa mu0 lap(log rho).
    (kappa, 2.0 * kappa * mu0)
}

/// The Dutykh terms' accelerations, isolated by differencing runs with and without them,
/// agree with the analytic field and between GPU and CPU.
///
/// rho(y) = rho- + phi(y) (rho+ - rho-), u = U sin(k y) e_x, so
/// coupling: a = -(kappa/rho) grad(rho) x curl(v) = (kappa/rho) rho' u' e_x;
/// log-Laplacian: a = -(c/rho) (log rho)''' e_y, c = 2 kappa mu0.
/// kappa and c come from [`dutykh_coefficients`], written out in the test, so a wrong
/// factor in powder's coefficients (kappa mu0 for 2 kappa mu0, nu_bar for 2 nu_bar) fails.
/// The wavelength is 40 dx, so k h = 0.2: the difference-form gradient's relative error is
/// O((k h)^2) ~ 4 %, the third derivative's about twice that. Bounds: 5 % and 10 % of the
/// peak. A coefficient off by a factor 2 is 50-100 % of the peak off: the test asserts
/// that the same accelerations miss the analytic field times 2 and times 1/2 by more than
/// the bound (measured against 2x and 1/2x: coupling 1.01 and 0.49 of the peak,
/// log-Laplacian 1.04 and 0.46, against bounds of 0.05 and 0.10). GPU vs CPU:
/// f32 rounding of sums of O(100) terms whose differences are taken, measured ~1e-4 of the
/// peak; bound 1e-3 (2e-3 for the third derivative). Measured on lavapipe: coupling 1.1 %
/// vs analytic, 2e-6 GPU vs CPU; log-Laplacian 4.7 % and 9e-5.
#[test]
fn dutykh_terms_match_analytic_fields_on_both_backends() {
    let base = field_scene("coupling = false\nlog_laplacian = false");
    let (c0, g0) = accelerations(&base);
    let k = 2.0 * std::f64::consts::PI / 0.4;
    let (kappa, c_log) = dutykh_coefficients();
    let (rp, rm) = (100.0f64, 10.0f64);
    for (terms, axis, bound, gpu_bound) in [
        ("coupling = true\nlog_laplacian = false", 0usize, 0.05, 1e-3),
        ("coupling = false\nlog_laplacian = true", 1usize, 0.10, 2e-3),
    ] {
        let res = field_scene(terms);
        let (c1, g1) = accelerations(&res);
        let exact = |y: f64| {
            let (s, c) = ((k * y).sin(), (k * y).cos());
            let b = 0.25 * (rp - rm);
            let rho = rm + (0.5 + 0.25 * s) * (rp - rm);
            let (r1, r2, r3) = (b * k * c, -b * k * k * s, -b * k * k * k * c);
            if axis == 0 {
                kappa * r1 * (0.1 * k * c) / rho
            } else {
                let f3 = r3 / rho - 3.0 * r1 * r2 / (rho * rho) + 2.0 * (r1 / rho).powi(3);
                -c_log * f3 / rho
            }
        };
        let peak = (0..400).map(|i| exact(i as f64 * 1e-3).abs()).fold(0.0, f64::max);
        let (mut e_cpu, mut e_gpu, mut other) = (0.0f64, 0.0f64, 0.0f64);
        // The error against the analytic field with its coefficient doubled and halved.
        let mut e_wrong = [0.0f64; 2];
        for i in 0..res.fluid_pos.len() {
            let y = res.fluid_pos[i][1];
            let a_cpu = c1[i][axis] - c0[i][axis];
            let a_gpu = g1[i][axis] - g0[i][axis];
            e_cpu = e_cpu.max((a_cpu - exact(y)).abs());
            for (e, f) in e_wrong.iter_mut().zip([2.0, 0.5]) {
                *e = e.max((a_cpu - f * exact(y)).abs());
            }
            e_gpu = e_gpu.max((a_gpu - a_cpu).abs());
            for ax in (0..3).filter(|&ax| ax != axis) {
                other = other.max((c1[i][ax] - c0[i][ax]).abs());
            }
        }
        eprintln!(
            "{}: peak {peak:.3e}, CPU vs analytic {:.2e}, vs 2x analytic {:.2e}, vs 0.5x {:.2e}, GPU vs CPU {:.2e}, other components {:.2e} (relative to peak)",
            terms.lines().find(|l| l.ends_with("true")).unwrap(),
            e_cpu / peak,
            e_wrong[0] / peak,
            e_wrong[1] / peak,
            e_gpu / peak,
            other / peak
        );
        assert!(peak > 0.0);
        assert!(e_cpu < bound * peak, "CPU term differs from the analytic field by {:.3} of its peak", e_cpu / peak);
        for (e, f) in e_wrong.iter().zip(["2", "1/2"]) {
            assert!(*e > bound * peak, "the bound would pass the coefficient times {f}: {:.3} of the peak", e / peak);
        }
        assert!(e_gpu < gpu_bound * peak, "GPU term differs from the CPU by {:.2e} of its peak", e_gpu / peak);
        assert!(other < bound * peak, "the term leaks into other components: {:.3} of its peak", other / peak);
    }
}

/// A powder_cloud-like release in still air: a 5 x 5 cm block of phi = `phi` collapsing in a
/// 20 x 10 cm box (periodic slab 6 layers thick), densities rho+ = ratio, rho- = 1 kg/m^3.
fn extreme_scene(ratio: f64, phi: f64, diffusivity: Option<f64>) -> String {
    let kappa = diffusivity.map_or(String::new(), |k| format!("diffusivity = {k}"));
    format!(
        r#"
name = "extreme: rho+/rho- = {ratio}, phi = {phi}"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.1, 0.06]
periodic = [false, false, true]
[mixture]
snow_density = {ratio}
snow_viscosity = 1e-3
air_density = 1.0
air_viscosity = 1.5e-5
{kappa}
ambient_air = true
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.05, 0.05, 0.06]
phi = {phi}
[resolution]
spacing = 0.01
[output]
end_time = 0.01
frame_every = 0.01
"#
    )
}

/// Every density ratio and release phi runs cleanly (no divergence, phi inside [0, 1],
/// total and snow mass conserved), except rho+ = rho- with nu+ != nu- and no diffusivity,
/// which must be refused up front with a one-line message naming `mixture.diffusivity`
/// (and then runs cleanly once it is given). Nothing blows up silently.
///
/// Bounds: phi may leave [0, 1] only by rounding (1e-12): explicit Fick mixing at the
/// step limit 0.125 h^2/kappa keeps every update a convex combination of neighbours
/// (measured: never outside). Masses are conserved to f64 rounding (1e-12 relative;
/// measured at most 3e-14). The CFL step falls as sqrt(rho+/rho-): 2e-4 s at a ratio of 1
/// to 1e-5 s at 1000 with phi = 1 (the common stiffness gives the air c0 sqrt(1000)).
#[test]
fn extremes_of_density_ratio_and_phi_run_or_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for ratio in [1.0, 2.0, 10.0, 100.0, 1000.0] {
        for phi in [0.0, 0.01, 0.5, 1.0] {
            let text = extreme_scene(ratio, phi, None);
            let scene = powder::scene::parse(&text, "extreme").unwrap();
            match powder::scene::resolve(&scene, &Overrides::default()) {
                // Equal densities with different viscosities (1e-3 and 1.5e-5 m^2/s here)
                // leave nu_bar, and so the default diffusivity 2 nu_bar, undefined: the
                // scene must be refused, with one line naming the key to set.
                Err(e) if ratio == 1.0 => {
                    let msg = e.to_string();
                    eprintln!("ratio {ratio}, phi {phi}: refused: {msg}");
                    assert!(msg.contains("mixture.diffusivity") && !msg.contains('\n'), "{msg}");
                    // With the diffusivity given it must run like the others.
                    let text = extreme_scene(ratio, phi, Some(2e-3));
                    check_clean_run(&text, dir.path(), ratio, phi);
                }
                Ok(_) if ratio == 1.0 => {
                    panic!("rho+ = rho- with nu+ != nu- and no mixture.diffusivity was accepted (phi = {phi})")
                }
                Err(e) => panic!("ratio {ratio}, phi {phi}: refused: {e}"),
                Ok(_) => check_clean_run(&text, dir.path(), ratio, phi),
            }
        }
    }
}

fn check_clean_run(text: &str, dir: &std::path::Path, ratio: f64, phi: f64) {
    let res = resolve(text, &Overrides::default());
    let log = run_to_log(Which::Cpu, &res, text, dir, "extreme");
    let d = log.diagnostics().unwrap();
    let (first, last) = (&d[0], d.last().unwrap());
    assert!((last.t - 0.01).abs() < 1e-12, "ratio {ratio}, phi {phi}: stopped at t = {}", last.t);
    let lo = d.iter().map(|s| s.phi_min.unwrap()).fold(f64::MAX, f64::min);
    let hi = d.iter().map(|s| s.phi_max.unwrap()).fold(f64::MIN, f64::max);
    let dm = (last.total_mass - first.total_mass).abs() / first.total_mass;
    let snow0 = first.snow_mass.unwrap();
    let ds = if snow0 > 0.0 { (last.snow_mass.unwrap() - snow0).abs() / snow0 } else { last.snow_mass.unwrap() };
    let steps = last.step;
    let vmax = d.iter().map(|s| s.max_speed).fold(0.0, f64::max);
    eprintln!(
        "ratio {ratio:>6}, phi {phi:>4}: {steps:>5} steps, dt {:.2e}, phi in [{lo:.2e}, {hi:.6}], mass drift {dm:.1e}, snow drift {ds:.1e}, max speed {vmax:.3} m/s",
        last.dt
    );
    assert!(lo >= -1e-12 && hi <= 1.0 + 1e-12, "ratio {ratio}, phi {phi}: phi left [0, 1]: [{lo}, {hi}]");
    assert!(dm <= 1e-12 && ds <= 1e-12, "ratio {ratio}, phi {phi}: mass drift {dm:.2e}, snow {ds:.2e}");
}

/// The bundled powder cloud (slope, runout, still air; per-phase stiffness, Riemann
/// dissipation) starts cleanly: its first 0.05 s (the gravity ramp, about 330 steps) on the
/// CPU keep phi in [0, 1] and both phases' mass (Fick mixing moves phi: 1e-12, rounding),
/// and no particle outruns what the release's energy allows. The snow can at most turn
/// its whole drop, from the release's top at 0.85 m to the floor, into speed,
/// sqrt(2 g 0.85 m) = 4.1 m/s; air pushed aside by it may reach twice the body's speed
/// (potential flow past a circular cylinder), 8.2 m/s. Measured at 0.05 s: snow 0.27 m/s,
/// air 0.82 m/s in the frames, 0.86 m/s in the diagnostics (the whole 3 s run: 3.6 and
/// 7.6 m/s; README, "The snow/air mixture"). The same scene with the conservative pressure
/// force, whose walls carry their own number density, threw particles at 35 m/s within
/// 1 ms off the inclined plane, and under the common stiffness with artificial viscosity the
/// issue that asked for this saw 3.0 m/s at 0.1 s.
#[test]
fn powder_cloud_example_starts_cleanly() {
    let text = std::fs::read_to_string(repo().join("examples/powder_cloud.toml")).unwrap();
    let ov = Overrides { until: Some(0.05), frame_every: Some(0.01), ..Default::default() };
    let res = resolve(&text, &ov);
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(Which::Cpu, &res, &text, dir.path(), "cloud");
    let d = log.diagnostics().unwrap();
    let (first, last) = (&d[0], d.last().unwrap());
    assert!((last.t - 0.05).abs() < 1e-12);
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    assert!(rel(last.snow_mass.unwrap(), first.snow_mass.unwrap()) < 1e-12);
    assert!(rel(last.air_mass.unwrap(), first.air_mass.unwrap()) < 1e-12);
    assert!(d.iter().all(|s| s.phi_min.unwrap() >= -1e-12 && s.phi_max.unwrap() <= 1.0 + 1e-12));
    let snow_bound = (2.0 * 9.81 * 0.85f64).sqrt();
    let (mut snow, mut air) = (0.0f64, 0.0f64);
    for f in log.frames().unwrap() {
        for (v, &phi) in f.velocity.iter().zip(&f.phi) {
            let s = ((v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) as f64).sqrt();
            if phi >= 0.5 { snow = snow.max(s) } else { air = air.max(s) }
        }
    }
    let fastest = d.iter().map(|s| s.max_speed).fold(0.0, f64::max);
    eprintln!(
        "powder_cloud: {} fluid particles, {} steps to 0.05 s, dt {:.2e} s; fastest snow {snow:.2} m/s, air {air:.2} m/s in the frames, {fastest:.2} m/s between",
        res.fluid_particles, last.step, last.dt
    );
    assert!(snow < snow_bound, "snow at {snow:.2} m/s, above sqrt(2 g 0.85 m) = {snow_bound:.2}");
    assert!(
        air < 2.0 * snow_bound && fastest < 2.0 * snow_bound,
        "air at {air:.2} m/s (fastest sample {fastest:.2}), above {:.2}",
        2.0 * snow_bound
    );
}
