//! Helpers shared by the integration tests: run a bundled scene on a backend into a log
//! in a temporary directory, the way `powder simulate` does.
#![allow(dead_code)]

use powder::record::{LogReader, LogWriter};
use powder::scene::{self, Resolved, resolve::Overrides};
use powder::simulate::driver;
use powder::device::GpuContext;
use powder::solver::{Backend, BackendKind, gpu::GpuSolver};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

pub fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A bundled example scene with its text edited by `edit` (replace pairs).
pub fn scene_text(name: &str, edits: &[(&str, &str)]) -> String {
    let mut text = std::fs::read_to_string(repo().join("examples").join(name)).expect("example scene");
    for (from, to) in edits {
        assert!(text.contains(from), "{name} has no `{from}` to edit");
        text = text.replace(from, to);
    }
    text
}

pub fn resolve(text: &str, ov: &Overrides) -> Resolved {
    let s = scene::parse(text, "test scene").expect("scene parses");
    scene::resolve(&s, ov).expect("scene resolves")
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Which {
    Gpu,
    Cpu,
}

/// The GPU backend. CI has Mesa lavapipe, so a missing adapter is a failure, not a skip.
pub fn gpu(res: &Resolved) -> GpuSolver {
    let ctx = GpuContext::new().expect("a GPU adapter (CI installs Mesa lavapipe; set WGPU_BACKEND=vulkan)");
    GpuSolver::new(ctx, res).expect("GPU solver builds")
}

pub fn backend(which: Which, res: &Resolved) -> Box<dyn Backend> {
    open(
        match which {
            Which::Gpu => BackendKind::Gpu,
            Which::Cpu => BackendKind::Cpu,
        },
        res,
    )
}

/// The backend `kind` for a resolved scene, through the factory `powder simulate` uses
/// (size checks and refusals included). CI has Mesa lavapipe, so a missing adapter fails.
pub fn open(kind: BackendKind, res: &Resolved) -> Box<dyn Backend> {
    let plan = scene::resolve::plan(&res.scene, &Overrides::default()).expect("the resolved scene plans again");
    powder::solver::open(kind, &plan, res)
        .unwrap_or_else(|e| panic!("{} backend opens (CI installs Mesa lavapipe; set WGPU_BACKEND=vulkan): {e}", kind.name()))
}

/// Runs the resolved scene into `dir/name.mcap` and opens the log.
pub fn run_to_log(which: Which, res: &Resolved, text: &str, dir: &Path, name: &str) -> LogReader {
    run_keeping_backend(which, res, text, dir, name).0
}

/// [`run_to_log`], and the backend after the run (what its solves did, its state).
pub fn run_keeping_backend(which: Which, res: &Resolved, text: &str, dir: &Path, name: &str) -> (LogReader, Box<dyn Backend>) {
    let path = dir.join(format!("{name}.mcap"));
    let mut b = backend(which, res);
    let mut meta = BTreeMap::new();
    meta.insert("backend".to_string(), b.info().name);
    let log = LogWriter::create(&path, &meta, "scene.toml", text.as_bytes(), &res.to_json()).expect("log opens");
    driver::run(b.as_mut(), res, log, &driver::NoProgress, &AtomicBool::new(false)).expect("run completes");
    (LogReader::open(&path).expect("log reads back"), b)
}

/// How far a 2-D tank's pressure is from rho0 g (H - y), as shares of rho0 g H, with each
/// particle's height and pressure averaged over the frames from `from` s on (which filters
/// what is left of the start-up oscillation): the floor layer's mean error (signed) and
/// the largest error of the mean over `band` lattice layers, below the three surface
/// layers, where the summed density is deficient by construction.
pub fn hydrostatic_errors(res: &Resolved, frames: &[powder::record::ParticleFrame], from: f64, band: usize) -> (f64, f64) {
    let p = &res.params;
    let g = -p.gravity[1];
    // Fluid height: the lattice fills [0, H) with H a whole number of layers.
    let height = res.fluid_pos.iter().map(|x| x[1]).fold(0.0, f64::max) + 0.5 * p.dx;
    let scale = p.rho0 * g * height;
    let late: Vec<_> = frames.iter().filter(|f| f.t >= from).collect();
    assert!(late.len() >= 3, "need several late frames, got {}", late.len());
    let n = res.fluid_particles;
    let mut y_mean = vec![0.0; n];
    let mut p_mean = vec![0.0; n];
    for f in &late {
        for i in 0..n {
            y_mean[i] += f.position[i][1] as f64 / late.len() as f64;
            p_mean[i] += f.pressure[i] as f64 / late.len() as f64;
        }
    }
    let layer_error = |members: &[usize]| {
        let y = members.iter().map(|&i| y_mean[i]).sum::<f64>() / members.len() as f64;
        let pl = members.iter().map(|&i| p_mean[i]).sum::<f64>() / members.len() as f64;
        (pl - p.rho0 * g * (height - y)) / scale
    };
    let bottom: Vec<usize> = (0..n).filter(|&i| y_mean[i] < p.dx).collect();
    assert!(!bottom.is_empty());
    let floor = layer_error(&bottom);
    let layers = (height / p.dx).round() as usize;
    let mut worst: f64 = 0.0;
    let below_surface = layers.saturating_sub(3);
    let layer = |i: usize| (y_mean[i] / p.dx).floor() as usize;
    for l in (0..below_surface).step_by(band) {
        let members: Vec<usize> = (0..n).filter(|&i| (l..(l + band).min(below_surface)).contains(&layer(i))).collect();
        if !members.is_empty() {
            worst = worst.max(layer_error(&members).abs());
        }
    }
    (floor, worst)
}

/// Exit `code`, one line on stderr containing every `expect`, no panic.
pub fn assert_fails(o: &std::process::Output, code: i32, expect: &[&str]) {
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(code), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected, got: {err}");
    assert!(!err.contains("panicked"), "{err}");
    for e in expect {
        assert!(err.contains(e), "`{e}` not in: {err}");
    }
}
