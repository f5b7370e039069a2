//! The divergence-free formulation (`numerics.formulation = "dfsph"`, issue 20): an
//! incompressible pressure solved every step, so the step follows the flow speed.
//!
//! What it must show: the tank at rest holds the hydrostatic pressure with its density at
//! rest; the dam break's front follows Martin & Moyce as closely as the weakly
//! compressible scheme's, in a fraction of its steps; a rerun gives the same bits, whatever
//! the number of threads; a run that diverges stops like any other; bad settings and the
//! combinations it does not have are refused with one line. The GPU (f32) mirrors the CPU
//! reference: it follows the reference's dam break, holds the tank's pressure and reruns
//! to the same bytes.
use crate::common;

use common::*;
use powder::bench::reference::{GATE_SHIFT, interp, martin_moyce};
use powder::scene::resolve::Overrides;
use powder::solver::{Backend, cpu::CpuSolver};
use std::path::Path;
use std::process::{Command, Output};

/// examples/hydrostatic_2d.toml (H = 0.1 m at H/40, gravity ramped over 0.1 s) with the
/// divergence-free solve, to 1 s, and `edits`.
fn tank(edits: &[(&str, &str)]) -> String {
    let mut all = vec![("density = \"continuity\"", "formulation = \"dfsph\""), ("end_time = 0.3", "end_time = 1.0")];
    all.extend_from_slice(edits);
    scene_text("hydrostatic_2d.toml", &all)
}

#[test]
fn tank_holds_the_hydrostatic_pressure_at_rest_density() {
    tank_at_rest(Which::Cpu);
}

/// The same tank and the same bounds on the GPU (f32). Measured on lavapipe: the floor
/// +0.25 % (the CPU -0.39 %; the odd-even mode near the floor is where f32 and f64 part
/// most), the worst layer pair 0.54 %, the worst layer 1.27 %, mean compression 2.3e-4,
/// kinetic energy at 1 s 1.7e-4 M g H, 23.5 density iterations per step over 385 steps
/// (before the solves stopped on the compression alone: -0.65 %, 1.5 %, 1.9 %, 1.8e-4,
/// 1.5e-4, 27.5).
#[test]
fn tank_holds_the_hydrostatic_pressure_on_the_gpu() {
    tank_at_rest(Which::Gpu);
}

/// The tank at rest on `which`: the bounds' reasons and the CPU's measured values are
/// below; the GPU's measured values are in its test's output.
fn tank_at_rest(which: Which) {
    let text = tank(&[]);
    let res = resolve(&text, &Overrides::default());
    let dir = tempfile::tempdir().unwrap();
    let (log, backend) = run_keeping_backend(which, &res, &text, dir.path(), "tank");
    // The last half second, with gravity fully on for 0.4 s before it.
    let frames = log.frames().unwrap();
    let (floor, worst) = hydrostatic_errors(&res, &frames, 0.5, 2);
    let (_, single) = hydrostatic_errors(&res, &frames, 0.5, 1);
    eprintln!("floor {:+.3} %, worst layer pair {:.3} %, worst layer {:.3} % of rho g H", floor * 100.0, worst * 100.0, single * 100.0);
    // The weakly compressible tank's bounds (tests/hydrostatic.rs): 2 % at the floor, 3 %
    // for the profile, here of pairs of layers: measured -0.39 % and 1.68 % (-1.16 % and
    // 1.56 % with the pairs' gradients cached in f64; +1.39 % and
    // 0.89 % when the solves also counted the free particles' expansion as error; +0.92 %
    // and 1.36 % before they read cached gradients: the tank's noise moves the floor's
    // mean by a point when the sums or the stopping point change). Near the floor the solved
    // pressure alternates from layer to layer (layers 1 and 3 3-3.6 % under, 0, 2 and 4
    // within 1.4 % over; an odd-even mode of the pressure equation, whose operator D G
    // reaches two layers), which a pair averages out; 5 % bounds a single layer so that the
    // mode cannot grow unseen.
    // A wall that only mirrored the particle's pressure (Akinci et al.'s, without dfsph::wall_rise) put the floor row 40 %
    // over at H/20; a density rate that counted the wall once while the push counts it twice
    // (dfsph::WALL_MIRROR; a system the conjugate gradients cannot solve) diverged at 0.47 s.
    assert!(floor.abs() < 0.02, "floor pressure off by {:.2} % of rho g H", floor * 100.0);
    assert!(worst < 0.03, "pressure profile off by {:.2} % of rho g H", worst * 100.0);
    assert!(single < 0.05, "a single layer's pressure off by {:.2} % of rho g H", single * 100.0);

    let diags = log.diagnostics().unwrap();
    let late: Vec<_> = diags.iter().filter(|d| d.t >= 0.5).collect();
    let compression = late.iter().map(|d| d.density_error_mean).sum::<f64>() / late.len() as f64;
    let still = diags.last().unwrap().kinetic_energy / (res.params.mass * res.fluid_particles as f64 * 9.81 * 0.1);
    eprintln!("mean compression {compression:.2e}; kinetic energy at 1 s {still:.2e} M g H");
    // The logged compression is the summed density after the drift; the solve's tolerance
    // (1e-4) is on the density it predicts to first order in dt. Measured 2.40e-4 at 1e-4
    // (1.9e-4 when the solves also counted expansion), 1.8e-4 at 1e-5 (a floor set by the
    // drift's second order, not by the solve) and 7.4e-4 at 1e-3 (both with expansion
    // counted); the weakly compressible scheme's aim is 1e-2 (c0 = 10 v_max). 3e-4 holds
    // the floor and fails a solve that stops short.
    assert!(compression < 3.0e-4, "mean compression {compression:.2e} over the last half second");
    // Still water: measured 1.58e-4 M g H of kinetic energy at 1 s, a noise that starts at
    // the free surface. 5e-4 leaves room for another platform's rounding, not for a tank
    // that sloshes (a 1 % bias in the wall pressure gives 1e-2).
    assert!(still < 5.0e-4, "kinetic energy {still:.2e} M g H at 1 s");

    // The solves' cost and convergence: measured 22.6 density iterations per step (27
    // when expansion counted), the divergence solve's warm start alone meeting its 1e-3,
    // the most a density solve left 3.9e-4.
    let solves = backend.pressure_solves().expect("dfsph reports its solves");
    eprintln!("{}", solves.summary());
    assert_eq!(solves.steps, diags.last().unwrap().step);
    assert!(solves.density.iterations > 0, "the density solve never iterated");
    assert!(solves.density.unconverged * 100 <= solves.steps, "{solves:?}");
}

/// The tank of [`tank_at_rest`] twice as fine (H/80, 6 400 particles), to 0.5 s: still
/// water, so its fastest particle should stay near the H/40 tank's (0.096 m/s, a jitter
/// that starts at the free surface). The bound is twice that, 0.2 sqrt(g H) = 0.2 m/s; the
/// weakly compressible scheme (the example's own numerics) holds the same tank at H/80
/// with 0.0998 m/s at most.
///
/// Ignored because it fails today, so that the defect is one command away:
/// `cargo test --release --test integration -- dfsph::tank_at_rest_holds_at_h_over_80
/// --ignored --nocapture`. Measured (CPU reference, defaults): H/60 1.52 m/s at 0.115 s;
/// H/80 diverges at 0.34 s. None of these cures it (README, "An incompressible solve"):
/// tighter tolerances, 1 000 iterations, 50 active-set passes, every particle inside the
/// fluid free at a solve's start, no clamping, half or no warm start, two iterations at
/// least per solve. The step decides it both ways (docs/performance.md, "The `dfsph` tank
/// at rest against its time step"): a body-force factor of 0.1 in place of 0.25 held this
/// tank (0.112 m/s), and H/120 and H/160 too (not H/200), but a step whose surface wave
/// sqrt(g H) crosses more than about 1.8 dx fails, and shorter steps hold less well as they
/// multiply (a wave CFL of 0.4 failed at H/120), so no fixed rule was kept. Those fail
/// because the solves stop short: the wave CFL of 0.4 with a density error of 1e-6 and
/// 1 000 iterations held H/40 to H/160, at 6-7 times the wall time.
#[test]
#[ignore = "fails today: the divergence-free solve does not hold a tank at rest finer than H/40 (README, \"An incompressible solve\")"]
fn tank_at_rest_holds_at_h_over_80() {
    let text = tank(&[("spacing = 0.0025 ", "spacing = 0.00125 "), ("end_time = 1.0", "end_time = 0.5")]);
    let res = resolve(&text, &Overrides::default());
    assert_eq!(res.fluid_particles, 6400, "the edits missed the scene");
    let dir = tempfile::tempdir().unwrap();
    let diags = run_to_log(Which::Cpu, &res, &text, dir.path(), "tank80").diagnostics().unwrap();
    let fastest = diags.iter().map(|d| d.max_speed).fold(0.0, f64::max);
    eprintln!("H/80: fastest particle {fastest:.4} m/s");
    let bound = 0.2 * (9.81f64 * 0.1).sqrt();
    assert!(fastest < bound, "a tank at rest reached {fastest:.3} m/s (bound {bound:.3})");
}

/// The largest front error (x/a against Martin & Moyce, gate shift applied) over their
/// points up to T = 3, and the run's steps.
fn dam_break_error(across: u32) -> (f64, u64) {
    let a: f64 = 0.05715;
    let tu = (a / (2.0 * 9.81)).sqrt();
    let dx = format!("spacing = {}", a / across as f64);
    let text = scene_text("dam_break_2d_dfsph.toml", &[("spacing = 0.00142875", &dx)]);
    let res = resolve(&text, &Overrides { until: Some(3.05 * tu), ..Default::default() });
    let dir = tempfile::tempdir().unwrap();
    let d = run_to_log(Which::Cpu, &res, &text, dir.path(), "dam_break").diagnostics().unwrap();
    let run: Vec<(f64, f64)> = d.iter().map(|s| (s.t / tu, s.front_position / a)).collect();
    let worst = martin_moyce()
        .into_iter()
        .filter(|&(t, _)| t > GATE_SHIFT && t <= 3.0)
        .map(|(t, z)| ((interp(&run, t - GATE_SHIFT) - z) / z).abs())
        .fold(0.0, f64::max);
    (worst, d.last().unwrap().step)
}

#[test]
fn dam_break_front_follows_martin_moyce_in_few_steps() {
    let (worst, steps) = dam_break_error(40);
    eprintln!("a/40: worst front error {:.2} % in {steps} steps", worst * 100.0);
    // The weakly compressible test's bound (tests/dam_break.rs), 10 %: measured 6.98 % (the
    // weakly compressible scheme: 7.4 %), the gap to the experiment both schemes share.
    assert!(worst < 0.10, "front deviates from Martin & Moyce by {:.1} %", worst * 100.0);
    // The point of the formulation. Measured 374 steps to T = 3.05 (0.164 s), where the
    // weakly compressible example takes about 5 700: a step tied to the sound speed again
    // (a tenth of this one) fails.
    assert!(steps < 600, "{steps} steps");
}

/// Digests of the state after each of `steps` steps on a pool of `threads` threads.
fn digests(text: &str, threads: usize, steps: usize) -> Vec<u64> {
    let res = resolve(text, &Overrides::default());
    rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(|| {
        let mut s = CpuSolver::new(&res);
        let mut t = 0.0;
        (0..steps)
            .map(|_| {
                let adv = s.advance(t, 1.0, 1).expect("step");
                assert!(adv.failure.is_none(), "diverged: {adv:?}");
                t += adv.elapsed;
                s.state_digest()
            })
            .collect()
    })
}

#[test]
fn reruns_give_the_same_bits_for_any_thread_count() {
    // a/20, moving from the first step: every solve iterates.
    let text = scene_text("dam_break_2d_dfsph.toml", &[("spacing = 0.00142875", "spacing = 0.0028575")]);
    let one = digests(&text, 1, 40);
    assert_eq!(digests(&text, 1, 40), one, "a rerun differs");
    assert_eq!(digests(&text, 2, 40), one, "two threads differ from one");
    // And the log: the same scene run twice (in two folders: the log names its own file)
    // gives the same bytes.
    let logs: Vec<Vec<u8>> = (0..2)
        .map(|_| {
            let dir = tempfile::tempdir().unwrap();
            std::fs::write(dir.path().join("s.toml"), &text).unwrap();
            let o = powder(dir.path(), &["simulate", "s.toml", "-o", "run.mcap", "--backend", "cpu", "--until", "0.02", "-q"]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            std::fs::read(dir.path().join("run.mcap")).unwrap()
        })
        .collect();
    assert!(logs[0] == logs[1], "logs differ");
}

fn powder(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder")).args(args).current_dir(dir).env("SOURCE_DATE_EPOCH", "0").output().expect("powder runs")
}

#[test]
fn bad_settings_and_missing_combinations_are_refused_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases: &[(&str, &str, &[&str])] = &[
        ("cfl = 0.4", "cfl = 0.0", &["numerics.dfsph.cfl", "0.4 is usual"]),
        ("cfl = 0.4", "cfl = 1.5", &["numerics.dfsph.cfl"]),
        ("density_error = 1.0e-4", "density_error = -1.0e-4", &["numerics.dfsph.density_error"]),
        ("divergence_error = 1.0e-3", "divergence_error = 0.0", &["numerics.dfsph.divergence_error"]),
        ("max_iterations = 100", "max_iterations = 0", &["numerics.dfsph.max_iterations", "[1, 10000]"]),
        ("max_iterations = 100", "max_iterations = 100\ntolerance = 1", &["tolerance"]),
        ("formulation = \"dfsph\"", "formulation = \"dfsph\"\ndissipation = \"riemann\"", &["numerics.dissipation", "sound speed"]),
        ("formulation = \"dfsph\"", "formulation = \"dfsph\"\nshifting = \"delta-plus\"", &["numerics.shifting", "remove numerics.shifting"]),
        ("formulation = \"dfsph\"", "formulation = \"dfsph\"\ndensity = \"continuity\"", &["numerics.density"]),
        ("formulation = \"dfsph\"", "formulation = \"powder\"", &["numerics.dfsph", "set numerics.formulation = \"dfsph\""]),
        // The closed box at h/dx = 1.0 (SPlisHSPlasH's support, 2 dx) runs 2.2 times as fast,
        // but the resting tank's floor is 20 % (2-D) to 80 % (3-D) under.
        ("smoothing_ratio = 1.3", "smoothing_ratio = 1.0", &["numerics.smoothing_ratio = 1", "at least 1.2"]),
    ];
    let example = scene_text("dam_break_2d_dfsph.toml", &[]);
    for (k, (from, to, expect)) in cases.iter().enumerate() {
        assert_eq!(example.matches(from).count(), 1, "the example has no single `{from}`");
        let name = format!("bad{k}.toml");
        std::fs::write(dir.path().join(&name), example.replace(from, to)).unwrap();
        let o = powder(dir.path(), &["simulate", &name, "-o", "x.mcap", "--backend", "cpu", "-q"]);
        assert_fails(&o, 2, expect);
        assert!(!dir.path().join("x.mcap").exists(), "case {k}: a refused scene wrote a log");
    }
    // The GPU path runs it (it refused it with one line before it had the solves).
    std::fs::write(dir.path().join("ok.toml"), &example).unwrap();
    let o = powder(dir.path(), &["simulate", "ok.toml", "-o", "x.mcap", "--backend", "gpu", "--until", "0.005", "-q"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(dir.path().join("x.mcap").exists());
}

#[test]
fn a_run_that_diverges_stops_with_its_own_advice_and_a_readable_log() {
    // Half a metre per second is exceeded at about T = 0.5 of the collapse: the guard
    // every formulation has (numerics.max_speed) trips, on either backend.
    for backend in ["cpu", "gpu"] {
        let dir = tempfile::tempdir().unwrap();
        let text = scene_text("dam_break_2d_dfsph.toml", &[("spacing = 0.00142875", "spacing = 0.0028575"), ("formulation = \"dfsph\"", "formulation = \"dfsph\"\nmax_speed = 0.5")]);
        std::fs::write(dir.path().join("s.toml"), text).unwrap();
        let o = powder(dir.path(), &["simulate", "s.toml", "-o", "s.mcap", "--backend", backend, "-q"]);
        assert_fails(&o, 1, &["diverged at step", "numerics.max_speed", "numerics.dfsph.cfl (now 0.4)", "numerics.formulation = \"powder\""]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("sound_speed_factor") && !err.contains("artificial_viscosity"), "{backend}: advice for another formulation: {err}");
        let log = powder::record::LogReader::open(&dir.path().join("s.mcap")).unwrap();
        assert_eq!(log.metadata("powder.outcome").unwrap()["status"], "diverged");
        assert!(!log.diagnostics().unwrap().is_empty());
    }
}

#[test]
fn a_solve_stopped_short_is_reported() {
    // Three iterations cannot bring the collapse's density solves to 1e-4 (measured: 170
    // of 211 stop short at a/20); the run goes on and says so in one warning line, on
    // either backend (the GPU counts its solves too).
    for backend in ["cpu", "gpu"] {
        let dir = tempfile::tempdir().unwrap();
        let text = scene_text("dam_break_2d_dfsph.toml", &[("spacing = 0.00142875", "spacing = 0.0028575"), ("max_iterations = 100", "max_iterations = 3")]);
        std::fs::write(dir.path().join("s.toml"), text).unwrap();
        let o = powder(dir.path(), &["simulate", "s.toml", "-o", "s.mcap", "--backend", backend, "--until", "0.05", "-q"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{backend}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{backend}: {err}");
        assert!(err.contains("powder: warning:") && err.contains("stopped at numerics.dfsph.max_iterations = 3"), "{backend}: {err}");
    }
}

/// A viscous film on a gentle slope, released at rest (2-D, periodic along the slope):
/// nu = 1e-3 m^2/s (glycerol), 1 cm deep at H/40, g sin(theta) = 0.0981 m/s^2 along x
/// (0.57 degrees). Its step is the viscous limit 0.125 h^2 / nu = 1.3e-5 s, a hundredth of
/// the flow's (the body-force limit 0.25 sqrt(h / g) = 1.4e-3 s), for 1516 steps to 0.02 s.
const FILM: &str = r#"
name = "film"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [0.01, 0.02]
periodic = [true, false]
[gravity]
vector = [0.0981, -9.81]
[material]
density = 1000.0
viscosity = 1.0e-3
[[fluid]]
min = [0.0, 0.0]
max = [0.01, 0.01]
[walls]
slip = "no-slip"
[resolution]
spacing = 0.00025
[numerics]
kernel = "wendland-c2"
smoothing_ratio = 1.3
formulation = "dfsph"
[output]
end_time = 0.02
frame_every = 0.02
"#;

#[test]
fn a_step_cut_short_by_viscosity_does_not_kick_the_particles() {
    // No particle can be faster than free acceleration along the slope, g sin(theta) t
    // (viscosity and the wall only slow it): 2.0 mm/s at 0.02 s. The bound is five times
    // that. Measured: 6.9e-3 m/s on the CPU reference, 4.6e-3 on lavapipe (a jitter is
    // left: a fixed density_error = 1e-6 gave 2.0e-3 in the log every 0.01 s). With the
    // density solve's tolerance the same at every step (1e-4, counted per step), a
    // compression it let build up over many short steps came out in one and the top speed
    // reached 1.27 m/s (dfsph::density_tolerance).
    let res = resolve(FILM, &Overrides::default());
    let (g_along, end) = (0.0981, 0.02);
    for which in [Which::Cpu, Which::Gpu] {
        let mut b = backend(which, &res);
        let samples = curves(b.as_mut(), 8, end / 8.0);
        let top = samples.iter().map(|s| s.2).fold(0.0, f64::max);
        eprintln!("{which:?}: top speed {top:.3e} m/s over {} steps", samples.iter().map(|s| s.3).sum::<u32>());
        assert!(top < 5.0 * g_along * end, "{which:?}: a particle at {top} m/s where the film can reach {} m/s", g_along * end);
    }
}

/// Front, kinetic energy and top speed of `backend` after each of `samples` intervals of
/// `every` s, and the steps each interval took.
fn curves(backend: &mut dyn Backend, samples: usize, every: f64) -> Vec<(f64, f64, f64, u32)> {
    let mut t = 0.0;
    let mut out = Vec::new();
    for _ in 0..samples {
        let adv = backend.advance(t, every, 100_000).expect("advance");
        assert!(adv.failure.is_none(), "diverged: {adv:?}");
        assert!(adv.reached, "{adv:?}");
        t += adv.elapsed;
        let r = backend.reduce().expect("reduce");
        out.push((r.front_max, r.kinetic, r.speed_max, adv.steps));
    }
    out
}

#[test]
fn gpu_follows_the_cpu_reference_on_the_dam_break() {
    // a/20 (800 fluid particles), to 0.05 s (T = 0.93: the column has slumped and the front
    // runs at ~0.6 m/s), sampled every 2.5 ms.
    let text = scene_text("dam_break_2d_dfsph.toml", &[("spacing = 0.00142875", "spacing = 0.0028575")]);
    gpu_against_cpu(&text, 20);
}

/// The same comparison in 3-D: the slab of dam_break.toml at a/12 (1728 fluid particles,
/// 6 layers in a periodic z: the 27-cell walk, the minimum image and the drift's wrap),
/// to 0.025 s. The bounds are the 2-D test's, whose reasons do not depend on the dimension.
/// Measured on lavapipe: the front within 9.6e-4 dx, the kinetic energy within 2.1e-3, the
/// top speed within 1.08e-2, the same 10 steps (9.0e-4, 2.0e-3, 7.9e-3 with the CPU's
/// gradients cached in f64; 5.5e-4, 1.5e-3, 6.1e-3 before the solves
/// stopped on the compression).
#[test]
fn gpu_follows_the_cpu_reference_in_3d() {
    let text = scene_text(
        "dam_break.toml",
        &[
            ("spacing = 0.0028575", "spacing = 0.0047625"),
            ("max = [0.28575, 0.142875, 0.02]", "max = [0.28575, 0.142875, 0.028575]"),
            ("max = [0.05715, 0.1143, 0.02]", "max = [0.05715, 0.1143, 0.028575]"),
            ("dissipation = \"riemann\"", "formulation = \"dfsph\""),
        ],
    );
    gpu_against_cpu(&text, 10);
}

/// Runs `text` on both backends for `samples` intervals of 2.5 ms and checks that their
/// front, kinetic energy and top speed curves, steps and solves agree.
fn gpu_against_cpu(text: &str, samples: usize) {
    let res = resolve(text, &Overrides::default());
    let mut gpu = backend(Which::Gpu, &res);
    let mut cpu = backend(Which::Cpu, &res);
    // The GPU's memory estimate counts the solves' arrays (the bounds of
    // tests/reliability.rs).
    let plan = powder::scene::resolve::plan(&res.scene, &Overrides::default()).unwrap();
    let (est, real) = (powder::solver::gpu::GpuSolver::estimate_bytes(&plan) as f64, gpu.memory_bytes() as f64);
    eprintln!("GPU estimate {est} vs {real} bytes ({:.2}x)", est / real);
    assert!(est >= 0.8 * real && est <= 2.5 * real, "GPU estimate {est} vs {real} bytes");
    let g = curves(gpu.as_mut(), samples, 0.0025);
    let c = curves(cpu.as_mut(), samples, 0.0025);
    let dx = res.params.dx;
    let (mut front, mut kinetic, mut speed) = (0.0f64, 0.0f64, 0.0f64);
    for (k, (a, b)) in g.iter().zip(&c).enumerate() {
        eprintln!("sample {k}: front {:.6} / {:.6}, kinetic {:.6e} / {:.6e}, speed {:.5} / {:.5}, steps {} / {}", a.0, b.0, a.1, b.1, a.2, b.2, a.3, b.3);
        front = front.max((a.0 - b.0).abs() / dx);
        kinetic = kinetic.max((a.1 - b.1).abs() / b.1.max(1e-12));
        speed = speed.max((a.2 - b.2).abs() / b.2.max(1e-12));
    }
    let (sg, sc) = (gpu.pressure_solves().expect("the GPU reports its solves"), cpu.pressure_solves().unwrap());
    eprintln!("worst: front {front:.2e} dx, kinetic {kinetic:.2e}, speed {speed:.2e}\ngpu {}\ncpu {}", sg.summary(), sc.summary());
    // Tolerances. The two do not differ by f32 rounding alone: each solve stops once its
    // mean error is under 1e-4, and the f32 error crosses that line at another iteration
    // than the f64 one (measured on lavapipe: 15.3 density iterations per step against
    // 17.1), so the pressures differ by up to the tolerance, a velocity change of order
    // 1e-4 dx / dt per step. Measured: the front within 3.7e-2 dx, the kinetic energy
    // within 3.0e-3 (2.99e-3 after the first step, where it is smallest), the top speed
    // (one particle's, the most sensitive) within 1.1e-2, the same 31 steps (since the
    // solves stop on the compression: 2.7e-3 dx, 1.4e-3, 1.24e-2). The bounds
    // sit three times above; a wrong term or a missed wall gives more than a dx and
    // 10 % (the Akinci wall's tank moved with 2 times the energy, module doc of dfsph.rs).
    assert!(front < 0.15, "fronts differ by {front:.2e} dx");
    assert!(kinetic < 1.0e-2, "kinetic energies differ by {kinetic:.2e}");
    assert!(speed < 3.5e-2, "top speeds differ by {speed:.2e}");
    let steps = |v: &[(f64, f64, f64, u32)]| v.iter().map(|s| s.3).sum::<u32>();
    assert!(steps(&g).abs_diff(steps(&c)) <= 1, "steps {} vs {}", steps(&g), steps(&c));
    // The same algorithm: about the same iterations, and the tallies count every step.
    // Measured: the GPU takes 1.16 times the CPU's density iterations in 2-D (11.7 against
    // 10.1 per step), 0.95 times in 3-D (6.0 against 6.3), each solve then leaving the
    // same error (largest 1.7e-4 against 1.8e-4, 9.8e-5 against 8.9e-5); before the
    // solves stopped on the compression, 0.89 (15.3 against 17.1) and 0.79 (8.1 against
    // 10.2). Why the f32 solve
    // stops a little earlier is not pinned down (the iteration where the mean error
    // crosses 1e-4, and which pressures come out negative and cost the active set another
    // pass, both move with the rounding); a solve that skipped or repeated work would be
    // off by 2x.
    let ratio = sg.density.iterations as f64 / sc.density.iterations as f64;
    assert!((0.6..1.5).contains(&ratio), "GPU density iterations {} vs CPU {}", sg.density.iterations, sc.density.iterations);
    assert_eq!(sg.steps, steps(&g) as u64);
    assert!(sg.density.unconverged <= sc.density.unconverged + 2, "{sg:?} vs {sc:?}");
}

#[test]
fn gpu_reruns_give_the_same_bytes() {
    // a/20, moving from the first step: every solve iterates, the active set changes.
    let text = scene_text("dam_break_2d_dfsph.toml", &[("spacing = 0.00142875", "spacing = 0.0028575")]);
    let res = resolve(&text, &Overrides::default());
    let run = || {
        let mut b: Box<dyn Backend> = backend(Which::Gpu, &res);
        let mut t = 0.0;
        for _ in 0..40 {
            let adv = b.advance(t, 1.0, 1).expect("step");
            assert!(adv.failure.is_none() && adv.steps == 1, "{adv:?}");
            t += adv.elapsed;
        }
        let f = b.frame(t, 40).unwrap();
        let w = b.boundary().unwrap();
        let bytes: Vec<u32> = [&f, &w]
            .iter()
            .flat_map(|f| {
                let v: Vec<u32> = f.position.iter().chain(&f.velocity).flatten().chain(&f.density).chain(&f.pressure).map(|x| x.to_bits()).collect();
                v
            })
            .collect();
        (bytes, b.pressure_solves().unwrap())
    };
    let (one, solves) = run();
    eprintln!("{}", solves.summary());
    assert!(solves.density.iterations > 0 && solves.steps == 40, "{solves:?}");
    let (two, again) = run();
    assert!(one == two, "a GPU rerun differs");
    assert_eq!(solves, again, "a GPU rerun's solves differ");
    // And the log, through the command line: the same bytes.
    let logs: Vec<Vec<u8>> = (0..2)
        .map(|_| {
            let dir = tempfile::tempdir().unwrap();
            std::fs::write(dir.path().join("s.toml"), &text).unwrap();
            let o = powder(dir.path(), &["simulate", "s.toml", "-o", "run.mcap", "--backend", "gpu", "--until", "0.02", "-q"]);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
            std::fs::read(dir.path().join("run.mcap")).unwrap()
        })
        .collect();
    assert!(logs[0] == logs[1], "GPU logs differ");
}
