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
    let path = dir.join(format!("{name}.mcap"));
    let mut b = backend(which, res);
    let mut meta = BTreeMap::new();
    meta.insert("backend".to_string(), b.info().name);
    let log = LogWriter::create(&path, &meta, "scene.toml", text.as_bytes(), &res.to_json()).expect("log opens");
    driver::run(b.as_mut(), res, log, &driver::NoProgress, &AtomicBool::new(false)).expect("run completes");
    LogReader::open(&path).expect("log reads back")
}
