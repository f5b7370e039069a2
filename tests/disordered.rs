//! The operators on disordered particles. Every other operator test starts on the rest
//! lattice, where the lattice normalisation factors (`Kernel::laplacian_lattice_factor`)
//! make the Laplacians exact for quadratic fields by construction. Here the same two
//! analytic problems start from a lattice jittered by a fixed-seed LCG, by up to
//! +-0.1 dx and +-0.25 dx on every axis of the scene, and must stay close to their
//! analytic solutions: plane Poiseuille start-up (Morris, Fox & Zhu 1997, the viscous
//! Laplacian and no-slip walls) and Fick diffusion of a phi step (the erf solution, the
//! mixture's first-derivative Laplacian). The walls are the resolved ones, unperturbed.
use crate::common;

use common::*;
use powder::model::kernel::Kernel;
use powder::record::ParticleFrame;
use powder::scene::{Resolved, resolve::Overrides};
use std::f64::consts::PI;

/// A fixed-seed linear congruential generator (Knuth's MMIX constants): uniform in [-1, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
    }
}

/// Moves every fluid particle by up to +-`amp` dx on each axis of the scene (x, y; z too in
/// 3-D), uniformly; a periodic axis wraps, a walled one must stay inside (the lattice sits
/// dx/2 from the walls, so +-0.25 dx does).
fn jitter(res: &mut Resolved, amp: f64, seed: u64) {
    let p = &res.params;
    let (dx, dims) = (p.dx, p.dimensions as usize);
    let (lo, hi, periodic) = (p.domain_min, p.domain_max, p.periodic);
    let mut rng = Lcg(seed);
    for x in res.fluid_pos.iter_mut() {
        for a in 0..dims {
            x[a] += amp * dx * rng.next();
            if periodic[a] {
                x[a] = lo[a] + (x[a] - lo[a]).rem_euclid(hi[a] - lo[a]);
            }
            assert!(x[a] > lo[a] && x[a] < hi[a], "a jittered particle left the domain: {x:?}");
        }
    }
}

/// The run starts from the positions handed to it: frame 0 holds `res.fluid_pos` (to f32),
/// not a re-resolved lattice.
fn starts_from(res: &Resolved, f0: &ParticleFrame) {
    assert_eq!(f0.t, 0.0);
    for (k, &id) in f0.id.iter().enumerate() {
        let want = res.fluid_pos[id as usize];
        for a in 0..3 {
            let d = (f0.position[k][a] as f64 - want[a]).abs();
            assert!(
                d <= 1e-6 * res.params.dx.max(want[a].abs()),
                "particle {id} starts at {:?}, not {want:?}",
                f0.position[k]
            );
        }
    }
}

/// Plausible bugs a lattice start cannot tell from the real operators, emulated through the
/// resolved parameters (the solvers take h, the rest volume and the lattice factors from
/// them): `NoLatticeFactor` forgets the Laplacian's rest-lattice factor (f_L = 0.96 at
/// h/dx = 1.3); `ShortH` evaluates the kernel with h 10 % short of what the lattice factors
/// and the rest volume were computed for; `ShortHRenormalised` also recomputes those for the
/// short h, so the rest lattice is balanced and normalised exactly, as a lattice-only
/// correction derived from the same wrong kernel would be.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Bug {
    None,
    NoLatticeFactor,
    ShortH,
    ShortHRenormalised,
}

fn inject(res: &mut Resolved, bug: Bug) {
    let p = &mut res.params;
    match bug {
        Bug::None => {}
        Bug::NoLatticeFactor => p.laplacian_factor = 1.0,
        Bug::ShortH => p.h *= 0.9,
        Bug::ShortHRenormalised => {
            p.h *= 0.9;
            let k = Kernel::new(p.kernel, p.h, p.dimensions);
            let volume0 = 1.0 / k.lattice_sum(p.dx);
            p.mass *= volume0 / p.volume0;
            p.volume0 = volume0;
            p.laplacian_factor = k.laplacian_lattice_factor(p.dx);
            p.gradient_factor = k.gradient_lattice_factor(p.dx);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Poiseuille start-up flow.

/// examples/poiseuille_2d.toml (copied, so an edit of the example does not move these
/// bounds): 2-D, H = 1 mm between no-slip plates, 40 particles across, 8 along the periodic
/// x, driven from rest by g = 1e-4 m/s^2, nu = 1e-6 m^2/s.
const POISEUILLE: &str = r#"
name = "poiseuille_2d"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [0.0002, 0.001]
periodic = [true, false]
[gravity]
vector = [1.0e-4, 0.0]
[material]
density = 1000.0
viscosity = 1.0e-6
[[fluid]]
min = [0.0, 0.0]
max = [0.0002, 0.001]
[walls]
slip = "no-slip"
[resolution]
spacing = 0.000025
[numerics]
sound_speed = 1.25e-4
[output]
end_time = 0.6
frame_every = 0.15
"#;

const G: f64 = 1.0e-4;
const NU: f64 = 1.0e-6;
const HEIGHT: f64 = 0.001;

/// Morris, Fox & Zhu (1997), eq. 22: the start-up of plane Poiseuille flow.
fn poiseuille(y: f64, t: f64) -> f64 {
    let mut u = G / (2.0 * NU) * y * (HEIGHT - y);
    for n in 0..200 {
        let k = (2 * n + 1) as f64;
        u -= 4.0 * G * HEIGHT * HEIGHT / (NU * PI.powi(3) * k.powi(3))
            * (k * PI * y / HEIGHT).sin()
            * (-k * k * PI * PI * NU * t / (HEIGHT * HEIGHT)).exp();
    }
    u
}

/// Runs Poiseuille on the CPU reference from a start jittered by `amp` dx, with `bug`;
/// returns, over the frames at 0.15, 0.3, 0.45 and 0.6 s, the worst layer-mean error
/// (mean over a layer dx thick of u_i - u(y_i), each particle against the analytic value
/// at its own height) and the worst per-particle rms, both in units of the steady peak
/// g H^2/(8 nu).
fn poiseuille_error(amp: f64, bug: Bug) -> (f64, f64) {
    poiseuille_error_of(POISEUILLE, amp, bug)
}

fn poiseuille_error_of(text: &str, amp: f64, bug: Bug) -> (f64, f64) {
    let mut res = resolve(text, &Overrides::default());
    assert_eq!(res.fluid_particles, 320);
    if amp > 0.0 {
        jitter(&mut res, amp, 0x5eed_0001);
    }
    inject(&mut res, bug);
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(Which::Cpu, &res, text, dir.path(), "poiseuille");
    let frames = log.frames().unwrap();
    starts_from(&res, &frames[0]);
    let u_peak = G * HEIGHT * HEIGHT / (8.0 * NU);
    let dx = res.params.dx;
    let layers = (HEIGHT / dx).round() as usize;
    let (mut worst, mut worst_rms) = (0.0f64, 0.0f64);
    let mut times = 0;
    for f in frames.iter().filter(|f| f.t > 0.0) {
        times += 1;
        let (mut sum, mut count, mut sq) = (vec![0.0; layers], vec![0usize; layers], 0.0);
        for (x, v) in f.position.iter().zip(&f.velocity) {
            let y = x[1] as f64;
            assert!((0.0..=HEIGHT).contains(&y), "a particle at y = {y} m, outside the channel, at t = {}", f.t);
            let e = v[0] as f64 - poiseuille(y, f.t);
            let l = ((y / dx).floor() as usize).min(layers - 1);
            sum[l] += e;
            count[l] += 1;
            sq += e * e;
        }
        for l in 0..layers {
            // Jittered by at most dx/4 about its centre line, no layer empties; a NaN mean
            // (0/0) would drop out of f64::max without a word.
            assert!(count[l] > 0, "layer {l} has no particles at t = {}", f.t);
            let e = (sum[l] / count[l] as f64).abs() / u_peak;
            assert!(e.is_finite(), "layer {l}: error {e} at t = {}", f.t);
            worst = worst.max(e);
        }
        if std::env::var_os("DISORDERED_VERBOSE").is_some() {
            let mean: Vec<String> =
                (0..layers).step_by(4).map(|l| format!("{:+.2}", 100.0 * sum[l] / count[l] as f64 / u_peak)).collect();
            eprintln!("  t = {:.2}: layer errors (every 4th, % of peak) {}", f.t, mean.join(" "));
        }
        worst_rms = worst_rms.max((sq / f.velocity.len() as f64).sqrt() / u_peak);
    }
    assert_eq!(times, 4);
    eprintln!(
        "poiseuille, jitter {amp:.2} dx, {bug:?}: worst layer error {:.3} %, worst rms {:.3} % of the steady peak",
        worst * 100.0,
        worst_rms * 100.0
    );
    (worst, worst_rms)
}

// ---------------------------------------------------------------------------------------
// Fick diffusion of a phi step.

/// The bench's diffusion scene at 20 particles across the snow (tests/mixture.rs's Fick
/// test), copied: a fully periodic 0.4 x 0.06 x 0.06 m box at dx = 1 cm, phi = 1 on
/// x < 0.2 m, ambient air elsewhere, kappa = 4e-4 m^2/s, no gravity, no Dutykh terms.
const FICK: &str = r#"
name = "Fick diffusion of a phi step"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.4, 0.06, 0.06]
periodic = [true, true, true]
[gravity]
vector = [0.0, 0.0, 0.0]
[mixture]
snow_density = 2.0
snow_viscosity = 1e-4
air_density = 1.0
air_viscosity = 1e-4
diffusivity = 0.0004
coupling = false
log_laplacian = false
ambient_air = true
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.2, 0.06, 0.06]
phi = 1.0
[resolution]
spacing = 0.01
[numerics]
sound_speed = 1.0
[output]
end_time = 1.0
frame_every = 1.0
"#;

const KAPPA: f64 = 4e-4;
const PERIOD: f64 = 0.4;

/// erf, Abramowitz & Stegun 7.1.26 (absolute error below 1.5e-7).
fn erf(x: f64) -> f64 {
    let t = 1.0 / (1.0 + 0.3275911 * x.abs());
    let poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))));
    (1.0 - poly * (-x * x).exp()).copysign(x)
}

/// phi(x, t) for phi = 1 on (0, L/2) of the period L at t = 0: a sum of erf images.
fn erf_step(x: f64, t: f64, kappa: f64) -> f64 {
    let s = (4.0 * kappa * t).sqrt();
    (-3..=3)
        .map(|n| {
            let shift = n as f64 * PERIOD;
            0.5 * (erf((x - shift) / s) - erf((x - 0.5 * PERIOD - shift) / s))
        })
        .sum()
}

/// The Fick scene jittered by `amp` dx, with phi set from each particle's jittered position
/// (phi = 1 on x < L/2), so the initial step is the analytic one sampled at the particles.
fn fick_start(amp: f64, end: f64) -> Resolved {
    let ov = Overrides { until: Some(end), frame_every: Some(end), ..Default::default() };
    let mut res = resolve(FICK, &ov);
    assert_eq!(res.fluid_particles, 40 * 6 * 6);
    if amp > 0.0 {
        jitter(&mut res, amp, 0x5eed_0002);
    }
    for (x, phi) in res.fluid_pos.iter().zip(res.fluid_phi.iter_mut()) {
        let want = if x[0] < 0.5 * PERIOD { 1.0 } else { 0.0 };
        // On the lattice this is what the resolver placed.
        assert!(amp > 0.0 || *phi == want, "the lattice start has phi = {phi} at x = {}", x[0]);
        *phi = want;
    }
    res
}

/// Runs the Fick scene on the CPU to 1 s from a start jittered by `amp` dx, with `bug`;
/// returns the max and rms of phi - erf at the particles' final positions, the best-fitting
/// diffusivity as a multiple of kappa, and the relative drift of the total mass.
fn fick_error(amp: f64, bug: Bug) -> (f64, f64, f64, f64) {
    let mut res = fick_start(amp, 1.0);
    inject(&mut res, bug);
    let dir = tempfile::tempdir().unwrap();
    let log = run_to_log(Which::Cpu, &res, FICK, dir.path(), "fick");
    let frames = log.frames().unwrap();
    starts_from(&res, &frames[0]);
    let last = frames.last().unwrap();
    assert!((last.t - 1.0).abs() < 1e-9);
    let (mut worst, mut sq) = (0.0f64, 0.0f64);
    for (x, &phi) in last.position.iter().zip(&last.phi) {
        let e = (phi as f64 - erf_step(x[0] as f64, last.t, KAPPA)).abs();
        assert!(e.is_finite(), "phi = {phi} at {x:?}");
        worst = worst.max(e);
        sq += e * e;
    }
    let rms = (sq / last.phi.len() as f64).sqrt();
    let rms_at = |k: f64| {
        let sq: f64 = last
            .position
            .iter()
            .zip(&last.phi)
            .map(|(x, &phi)| (phi as f64 - erf_step(x[0] as f64, last.t, k)).powi(2))
            .sum();
        (sq / last.phi.len() as f64).sqrt()
    };
    // The diffusivity whose erf fits the run best (least rms), as a multiple of kappa.
    let fit = (0..=400)
        .map(|i| 0.8 + 0.001 * i as f64)
        .map(|f| (f, rms_at(f * KAPPA)))
        .fold((0.0, f64::MAX), |a, b| if b.1 < a.1 { b } else { a });
    let d = log.diagnostics().unwrap();
    let (m0, m1) = (d[0].total_mass, d.last().unwrap().total_mass);
    let drift = ((m1 - m0) / m0).abs();
    eprintln!(
        "fick, jitter {amp:.2} dx, {bug:?}: phi error max {worst:.4}, rms {rms:.4}; best fit {:.3} kappa (rms {:.4}); mass drift {drift:.1e}",
        fit.0, fit.1
    );
    (worst, rms, fit.0, drift)
}

/// Measurement of every start and emulated bug (prints only; the asserting tests below
/// carry the numbers). `cargo test --release disordered:: -- --ignored --nocapture`.
#[test]
#[ignore]
fn measure_bugs() {
    let only = std::env::var("DISORDERED_BUGS").unwrap_or_default();
    let skip_p = std::env::var_os("DISORDERED_NO_POISEUILLE").is_some();
    for bug in [Bug::None, Bug::NoLatticeFactor, Bug::ShortH, Bug::ShortHRenormalised] {
        if !only.is_empty() && !only.contains(&format!("{bug:?}")) {
            continue;
        }
        for amp in [0.0, 0.1, 0.25] {
            if !skip_p {
                poiseuille_error(amp, bug);
            }
            fick_error(amp, bug);
        }
    }
    if skip_p {
        return;
    }
    let wide = POISEUILLE.replace("sound_speed = 1.25e-4", "sound_speed = 1.25e-4\nsmoothing_ratio = 2.0");
    for amp in [0.0, 0.1, 0.25] {
        eprint!("h/dx = 2: ");
        poiseuille_error_of(&wide, amp, Bug::None);
    }
}

/// Poiseuille start-up from the rest lattice and from starts jittered by +-0.1 dx and
/// +-0.25 dx (CPU reference): the worst layer-mean velocity error over t = 0.15-0.6 s, in
/// % of the steady peak g H^2/(8 nu), each particle against the series at its own height.
///
/// Measured (this seed): 0.16 % on the lattice, 1.25 % at 0.1 dx, 6.67 % at 0.25 dx. The
/// jittered flows run fast everywhere (+6.7 % mid-channel at 0.25 dx, growing with t to the
/// steady state): on disordered particles the Morris viscous Laplacian, divided by the
/// rest-lattice factor f_L = 0.96, is some 6 % weak at h/dx = 1.3. It is the operator's
/// discretisation error, not a wrong term: at h/dx = 2 the same starts give 0.42, 0.57 and
/// 1.75 % (`measure_bugs`). Bounds: 1 % (lattice, tests/poiseuille.rs's), 1.5 % (0.1 dx,
/// 1.2x the measured) and 8.5 % (0.25 dx, 1.27x the measured).
///
/// What they catch (emulated through the resolved parameters, see [`Bug`]; worst layer
/// error at lattice / 0.1 dx / 0.25 dx): forgetting the Laplacian's lattice factor,
/// 5.0 / 6.2 / 11.8 %, fails all three; h 10 % short of what the factors were computed for,
/// 2.8 / 4.4 / 12.6 %, fails all three; h 10 % short with the lattice factors and rest
/// volume recomputed for it, a lattice-only normalisation hiding the wrong h, is exact on
/// the lattice (0.10 %, passes there by construction) but fails the jittered starts,
/// 1.64 % at 0.1 dx and 9.66 % at 0.25 dx. The test reruns the last two bugs at 0.25 dx and
/// asserts that they fail the bound.
#[test]
fn poiseuille_start_up_holds_on_jittered_particles() {
    for (amp, bound) in [(0.0, 0.01), (0.1, 0.015), (0.25, 0.085)] {
        let (worst, _) = poiseuille_error(amp, Bug::None);
        assert!(
            worst < bound,
            "jitter {amp} dx: velocity profile off by {:.2} % of the peak (bound {:.1} %)",
            worst * 100.0,
            bound * 100.0
        );
    }
    for bug in [Bug::NoLatticeFactor, Bug::ShortHRenormalised] {
        let (worst, _) = poiseuille_error(0.25, bug);
        assert!(worst >= 0.085, "{bug:?} passes the 0.25 dx bound: {:.2} % of the peak", worst * 100.0);
    }
}

/// Fick diffusion of a phi step from the rest lattice and from jittered starts (CPU
/// reference, 1 s, erf width 4 dx), phi set from each particle's own position so the start
/// is the step sampled at the particles.
///
/// Measured (max |phi - erf|, rms, diffusivity of the best-fitting erf): lattice 0.0049,
/// 0.0025, 0.969 kappa; 0.1 dx 0.0099, 0.0027, 0.969 kappa; 0.25 dx 0.0151, 0.0035,
/// 0.973 kappa. The fitted diffusivity falls 3 % short on every start alike: that is the
/// lattice operator's O(h^2) truncation on a profile 4 dx wide (tests/mixture.rs's
/// `fick_resolution_study`: 0.993 kappa at twice the resolution), and the first-derivative
/// Laplacian keeps it on disordered particles; disorder adds noise to the profile (max).
///
/// Bounds: fitted diffusivity in [0.95, 0.99] kappa on every start (0.02 either side of
/// the measured); max 0.008 on the lattice (1.6x), 0.0125 at 0.1 dx (1.26x), 0.018 at
/// 0.25 dx (1.19x); rms 0.004 at 0.25 dx (1.14x). What they catch: a diffusivity 5 % off
/// either way moves the fit to 0.92 or 1.02; forgetting the lattice factor gives a fit of
/// 0.929-0.933 on every start (and max 0.0099 / 0.0152 / 0.0201); h 10 % short gives max
/// 0.0219, rms 0.0045 at 0.25 dx; h 10 % short with lattice factors and rest volume
/// recomputed for it (exact on the lattice: 0.0042) gives max 0.0224, rms 0.0043 at
/// 0.25 dx, failing both. The fit does not see either short h (0.962-0.973): a consistent
/// operator with a smaller kernel still diffuses at the right rate, only noisier. The test
/// reruns the lattice-factor and renormalised-h bugs at 0.25 dx and asserts that they fail.
/// Mass is conserved to rounding on every start (measured at most 1.3e-14; bound 1e-12).
#[test]
fn fick_step_relaxes_like_erf_on_jittered_particles() {
    let fits = 0.95..=0.99;
    for (amp, max_bound) in [(0.0, 0.008), (0.1, 0.0125), (0.25, 0.018)] {
        let (worst, rms, fit, drift) = fick_error(amp, Bug::None);
        assert!(worst < max_bound, "jitter {amp} dx: phi differs from erf by {worst:.4} (bound {max_bound})");
        assert!(fits.contains(&fit), "jitter {amp} dx: the run diffuses like {fit:.3} kappa, outside {fits:?}");
        assert!(drift <= 1e-12, "jitter {amp} dx: mass drifted by {drift:.2e}");
        if amp == 0.25 {
            assert!(rms < 0.004, "jitter {amp} dx: rms {rms:.4}");
        }
    }
    for bug in [Bug::NoLatticeFactor, Bug::ShortHRenormalised] {
        let (worst, rms, fit, _) = fick_error(0.25, bug);
        assert!(
            worst >= 0.018 || rms >= 0.004 || !fits.contains(&fit),
            "{bug:?} passes at 0.25 dx: max {worst:.4}, rms {rms:.4}, fit {fit:.3}"
        );
    }
}

/// The GPU shaders follow the CPU reference from a disordered start: the Fick scene
/// jittered by +-0.25 dx, 0.2 s (about 60 steps; the particles move under the pressure the
/// disorder gives them), phi, position and velocity compared particle by particle.
/// The difference is f32 rounding, grown over 100 steps: measured (lavapipe) phi 1.0e-4,
/// position 2.6e-4 dx, velocity 6.4e-4 of the fastest particle (0.10 m/s). Bounds 5e-4,
/// 1e-3 dx and 3e-3 (4-5x): anything beyond rounding in the shaders once the particles are
/// off the lattice fails (tests/gpu_vs_cpu.rs compares the backends from lattice starts).
#[test]
fn gpu_follows_cpu_on_a_jittered_start() {
    let res = fick_start(0.25, 0.2);
    let dir = tempfile::tempdir().unwrap();
    let logs = [Which::Cpu, Which::Gpu].map(|w| run_to_log(w, &res, FICK, dir.path(), &format!("{w:?}")));
    let [cpu, gpu] = logs.map(|l| l.frames().unwrap().pop().unwrap());
    assert!((cpu.t - 0.2).abs() < 1e-9 && (gpu.t - 0.2).abs() < 1e-9);
    assert_eq!(cpu.step, gpu.step);
    let by_id = |f: &ParticleFrame| {
        let mut k: Vec<usize> = (0..f.id.len()).collect();
        k.sort_by_key(|&k| f.id[k]);
        k
    };
    let (kc, kg) = (by_id(&cpu), by_id(&gpu));
    let dx = res.params.dx;
    let vmax =
        cpu.velocity.iter().map(|v| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()).fold(0.0f32, f32::max) as f64;
    let (mut dphi, mut dpos, mut dvel) = (0.0f64, 0.0f64, 0.0f64);
    for (&a, &b) in kc.iter().zip(&kg) {
        assert_eq!(cpu.id[a], gpu.id[b]);
        dphi = dphi.max((cpu.phi[a] - gpu.phi[b]).abs() as f64);
        for ax in 0..3 {
            let mut d = (cpu.position[a][ax] - gpu.position[b][ax]).abs() as f64;
            let l = res.params.domain_max[ax] - res.params.domain_min[ax];
            d = d.min(l - d); // across the periodic end
            dpos = dpos.max(d / dx);
            dvel = dvel.max((cpu.velocity[a][ax] - gpu.velocity[b][ax]).abs() as f64 / vmax);
        }
    }
    eprintln!(
        "GPU vs CPU after {} steps: phi {dphi:.2e}, position {dpos:.2e} dx, velocity {dvel:.2e} of the fastest ({vmax:.3e} m/s)",
        cpu.step
    );
    assert!(
        dphi < 5e-4 && dpos < 1e-3 && dvel < 3e-3,
        "GPU departs from the CPU: phi {dphi:.2e}, position {dpos:.2e} dx, velocity {dvel:.2e}"
    );
}
