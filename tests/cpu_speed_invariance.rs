//! The CPU reference gives the same bits whatever the number of threads: its neighbour
//! lists are built in chunks of a fixed size and every sum runs in a fixed order.
//!
//! `cargo test --release cpu_speed_invariance:: -- --ignored --nocapture` also times
//! steps of the dam break (`step_rate`) and prints state digests (`digests_to_compare`),
//! which two builds of the solver must print alike if they give the same bits.

use crate::common;

use powder::scene::{Resolved, resolve::Overrides};
use powder::solver::{Backend, cpu::CpuSolver};
use std::time::{Duration, Instant};

fn resolved(scene: &str, edits: &[(&str, &str)], particles: u64) -> Resolved {
    let ov = Overrides { particles: Some(particles), ..Default::default() };
    common::resolve(&common::scene_text(scene, edits), &ov)
}

/// State digests after each of `steps` steps, on a pool of `threads` threads.
fn digests(res: &Resolved, threads: usize, steps: usize) -> Vec<u64> {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("thread pool");
    pool.install(|| {
        let mut s = CpuSolver::new(res);
        let mut out = vec![s.state_digest()];
        let mut t = 0.0;
        for _ in 0..steps {
            let adv = s.advance(t, 1.0, 1).expect("step");
            assert!(adv.failure.is_none(), "diverged: {adv:?}");
            t += adv.elapsed;
            out.push(s.state_digest());
        }
        out
    })
}

/// The dam break with a periodic x axis, the cubic spline, no-slip walls and a start velocity.
const PERIODIC_X: [(&str, &str); 4] = [
    ("periodic = [false, false, true]", "periodic = [true, false, true]"),
    ("kernel = \"wendland-c2\"", "kernel = \"cubic-spline\""),
    ("slip = \"free-slip\"", "slip = \"no-slip\""),
    ("max = [0.05715, 0.1143, 0.02]", "max = [0.05715, 0.1143, 0.02]\nvelocity = [0.5, 0.0, 0.1]"),
];

/// Scenes (with edits) that between them take every path of the CPU passes.
const CASES: [(&str, &[(&str, &str)]); 5] = [
    ("dam_break.toml", &[]),
    ("hydrostatic.toml", &[]),
    ("inclined_slide.toml", &[]),
    ("poiseuille.toml", &[]),
    ("dam_break.toml", &PERIODIC_X),
];

#[test]
fn same_bits_for_any_thread_count() {
    for (scene, edits) in CASES {
        let res = resolved(scene, edits, 3000);
        let one = digests(&res, 1, 12);
        for threads in [2, 3] {
            assert_eq!(digests(&res, threads, 12), one, "{scene} {edits:?}: {threads} threads differ from one");
        }
    }
}

/// State digests after each of 40 steps of every case (3000 particles) and 5 steps of the
/// dam break at 30000, on the global pool.
#[test]
#[ignore]
fn digests_to_compare() {
    let runs = CASES.iter().map(|&(scene, edits)| (scene, edits, 3000, 40)).chain([("dam_break.toml", &[][..], 30_000, 5)]);
    for (scene, edits, particles, steps) in runs {
        let res = resolved(scene, edits, particles);
        for (step, d) in digests(&res, rayon::current_num_threads(), steps).iter().enumerate() {
            println!("digest {scene} edits={} particles={} step {step}: {d:016x}", edits.len(), res.fluid_particles);
        }
    }
}

/// Time per step of the dam break at about 30000 particles on the global pool
/// (RAYON_NUM_THREADS).
#[test]
#[ignore]
fn step_rate() {
    let res = resolved("dam_break.toml", &[], 30_000);
    let mut s = CpuSolver::new(&res);
    let mut t = 0.0;
    let mut times: Vec<Duration> = (0..30)
        .map(|_| {
            let start = Instant::now();
            t += s.advance(t, 1.0, 1).expect("step").elapsed;
            start.elapsed()
        })
        .collect();
    times.sort();
    let n = res.fluid_particles as f64;
    let rate = |d: Duration| n / d.as_secs_f64();
    println!(
        "{} fluid particles, {} threads: step min {:.1} ms ({:.3e} particle-steps/s), median {:.1} ms ({:.3e} particle-steps/s)",
        res.fluid_particles,
        rayon::current_num_threads(),
        times[0].as_secs_f64() * 1e3,
        rate(times[0]),
        times[times.len() / 2].as_secs_f64() * 1e3,
        rate(times[times.len() / 2]),
    );
}
