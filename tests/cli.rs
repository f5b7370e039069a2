//! The command line as users meet it: exit codes, one-line errors, reproducible logs, the
//! divergence guard. Runs the real binary.
use crate::common;

use common::*;
use powder::record::LogReader;
use std::path::Path;
use std::process::{Command, Output};

fn powder(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(args)
        .current_dir(dir)
        .env("SOURCE_DATE_EPOCH", "1700000000")
        .output()
        .expect("powder runs")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Bad input: exit 2, exactly one line on stderr that names the problem, no panic.
fn assert_rejected(text: &str, expect: &str) {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.toml"), text).unwrap();
    let o = powder(dir.path(), &["simulate", "bad.toml", "-o", "out.mcap", "--backend", "cpu"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected, got: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains(expect), "`{expect}` not in: {err}");
    assert!(err.contains("bad.toml"), "the file is named: {err}");
}

#[test]
fn malformed_scenes_are_rejected_with_one_line() {
    let good = scene_text("hydrostatic.toml", &[]);
    assert_rejected("[domain\nmin = [0,0,0]", "bad.toml:1:");
    assert_rejected(&good.replace("[material]", "[material]\ncolour = \"blue\""), "unknown field `colour`");
    assert_rejected(&good.replace("density = 1000.0", "density = -1000.0"), "material.density = -1000");
    assert_rejected(&good.replace("spacing = 0.005", "particles = 0"), "resolution.particles = 0");
    assert_rejected(&good.replace("cfl = 0.25", "cfl = 7.0"), "numerics.cfl = 7");
    assert_rejected(&good.replace("kernel = \"wendland-c2\"", "kernel = \"gaussian\""), "unknown variant `gaussian`");
    assert_rejected(&good.replace("max = [0.1, 0.1, 0.03]", "max = [0.3, 0.1, 0.03]"), "outside the domain");

    // The mixture: its keys, their ranges and the model's own coefficients.
    let mix = scene_text("powder_cloud.toml", &[]);
    assert_rejected(&good.replace("[[fluid]]", "[[fluid]]\nphi = 0.5"), "fluid[0].phi: a volume fraction needs a [mixture]");
    assert_rejected(&mix.replace("phi = 1.0", "phi = 1.5"), "fluid[0].phi = 1.5 is out of range [0, 1]");
    assert_rejected(&mix.replace("air_density = 1.2", "air_density = 200.0"), "exceeds mixture.snow_density");
    assert_rejected(&mix.replace("snow_viscosity = 1e-3", "snow_viscosity = 1e-8"), "nu_bar");
    assert_rejected(&mix.replace("[mixture]", "[material]\ndensity = 500.0\n[mixture]"), "remove [material]");
    assert_rejected(&mix.replace("ambient_air = true", "ambient_air = true\ncloud = true"), "unknown field `cloud`");
    assert_rejected(
        &scene_text("thesis_fig501.toml", &[("artificial_viscosity = 0.02", "artificial_viscosity = 0.02\ntime_step = 1e-4")]),
        "numerics.time_step: a fixed step is only for formulation = \"thesis\"",
    );
}

/// The thesis formulation is CPU only: on the GPU it is refused up front with one line.
#[test]
fn thesis_formulation_needs_the_cpu_backend() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo().join("examples/thesis_fig501.toml");
    let o = powder(dir.path(), &["simulate", scene.to_str().unwrap(), "-o", "t.mcap", "--formulation", "thesis", "--particles", "300", "--backend", "gpu"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(err.contains("--backend cpu"), "{err}");
    assert!(!dir.path().join("t.mcap").exists(), "no log is started for a refused run");
}

#[test]
fn missing_scene_and_bad_log_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let o = powder(dir.path(), &["simulate", "nope.toml", "-o", "x.mcap"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nope.toml"));
    std::fs::write(dir.path().join("junk.mcap"), b"not an mcap file at all").unwrap();
    let o = powder(dir.path(), &["inspect", "junk.mcap"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(stderr(&o).trim_end().lines().count(), 1);
}

/// Same scene, same adapter, same binary: the same bytes (SOURCE_DATE_EPOCH set).
#[test]
fn two_gpu_runs_give_identical_logs() {
    let scene = repo().join("examples/hydrostatic.toml");
    let scene = scene.to_str().unwrap();
    let mut bytes = Vec::new();
    for _ in 0..2 {
        let dir = tempfile::tempdir().unwrap();
        let o = powder(
            dir.path(),
            &["simulate", scene, "-o", "run.mcap", "--until", "0.004", "--frame-every", "0.002", "--quiet", "--backend", "gpu"],
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        bytes.push(std::fs::read(dir.path().join("run.mcap")).unwrap());
    }
    assert!(bytes[0].len() > 1000);
    assert!(bytes[0] == bytes[1], "two runs differ ({} vs {} bytes)", bytes[0].len(), bytes[1].len());
}

/// `--backend auto` (the default) runs the CPU reference where the adapter is a software
/// rasteriser (wgpu reports lavapipe as a CPU device: CI) and the GPU path on a GPU, says
/// which in one line, and records it in `powder.run`; `--backend gpu` still runs the GPU
/// path on any adapter and leaves `backend_choice` out.
#[test]
fn backend_auto_picks_by_adapter_and_says_so() {
    let ctx = powder::device::GpuContext::new().expect("a GPU adapter (CI installs Mesa lavapipe)");
    let software = ctx.adapter_info.device_type == wgpu::DeviceType::Cpu;
    drop(ctx);
    let scene = repo().join("examples/hydrostatic.toml");
    let scene = scene.to_str().unwrap();
    let dir = tempfile::tempdir().unwrap();
    // As on a server or in a container: no XDG_RUNTIME_DIR, where Mesa's device-select layer
    // used to print an "error:" line per adapter enumeration.
    let o = Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(["simulate", scene, "-o", "auto.mcap", "--until", "0.002", "--particles", "2000"])
        .current_dir(dir.path())
        .env_remove("XDG_RUNTIME_DIR")
        .env_remove("NODEVICE_SELECT")
        .output()
        .unwrap();
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{err}");
    let notes: Vec<&str> = err.lines().filter(|l| l.starts_with("powder: --backend auto: ")).collect();
    assert_eq!(notes.len(), 1, "one line says which backend auto chose:\n{err}");
    assert!(!err.contains("error:"), "no stray error lines on a normal run:\n{err}");
    let run = LogReader::open(&dir.path().join("auto.mcap")).unwrap().metadata("powder.run").unwrap();
    let (want, why) = if software { ("cpu", "software rasteriser") } else { ("gpu", "GPU adapter") };
    assert_eq!(run["backend"], want, "{err}");
    assert!(notes[0].contains(why), "{}", notes[0]);
    let choice = run.get("backend_choice").expect("powder.run names auto's choice");
    assert!(choice.starts_with("auto: ") && choice.contains(why), "{choice}");

    let o = powder(dir.path(), &["simulate", scene, "-o", "gpu.mcap", "--until", "0.002", "--particles", "2000", "--backend", "gpu"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(!stderr(&o).contains("--backend auto"), "{}", stderr(&o));
    let run = LogReader::open(&dir.path().join("gpu.mcap")).unwrap().metadata("powder.run").unwrap();
    assert_eq!(run["backend"], "gpu");
    assert!(run.get("backend_choice").is_none(), "an explicit --backend is not recorded as a choice");
}

/// A run that trips the guard stops with exit 1 and a message naming step, particle and
/// limit; the log is finished, readable, and holds no NaN.
#[test]
fn divergence_stops_cleanly() {
    let dir = tempfile::tempdir().unwrap();
    let text = scene_text("dam_break.toml", &[("dissipation = \"riemann\"", "dissipation = \"riemann\"\nmax_speed = 0.2")]);
    std::fs::write(dir.path().join("fast.toml"), text).unwrap();
    let o = powder(dir.path(), &["simulate", "fast.toml", "-o", "fast.mcap", "--particles", "3000", "--quiet"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("diverged at step") && err.contains("particle") && err.contains("max_speed"), "{err}");
    let log = LogReader::open(&dir.path().join("fast.mcap")).unwrap();
    assert!(log.has_summary(), "the log was finished");
    let outcome = log.metadata("powder.outcome").unwrap();
    assert_eq!(outcome["status"], "diverged");
    let diags = log.diagnostics().unwrap();
    assert!(!diags.is_empty());
    for d in &diags {
        let v = serde_json::to_value(d).unwrap();
        for (k, x) in v.as_object().unwrap() {
            assert!(x.as_f64().is_some_and(f64::is_finite), "{k} not finite at t={}", d.t);
        }
        assert!(d.max_speed <= 0.2 + 1e-6, "a sample past the limit was written");
    }
    for f in log.frames().unwrap() {
        assert!(f.position.iter().flatten().all(|c| c.is_finite()));
    }
}

#[test]
fn inspect_json_reports_the_run() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo().join("examples/hydrostatic.toml");
    let o = powder(dir.path(), &["simulate", scene.to_str().unwrap(), "-o", "h.mcap", "--until", "0.002", "--backend", "cpu", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let o = powder(dir.path(), &["inspect", "h.mcap", "--json", "--csv", "h.csv"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("inspect --json prints JSON");
    let text = v.to_string();
    assert!(text.contains("\"cpu\"") && text.contains("hydrostatic.toml"), "{text}");
    let csv = std::fs::read_to_string(dir.path().join("h.csv")).unwrap();
    assert!(csv.lines().next().unwrap().starts_with("step,t,dt,total_mass"));
    assert!(csv.lines().count() >= 2);
}

/// A simulation started by a test, killed and reaped when dropped: a test that fails (or
/// panics while waiting) does not leave a run going.
struct Running(Option<std::process::Child>);

impl Running {
    fn spawn(cmd: &mut Command) -> Running {
        Running(Some(cmd.spawn().expect("powder starts")))
    }

    fn id(&self) -> u32 {
        self.0.as_ref().unwrap().id()
    }

    /// The exit status, waiting at most `limit`; past it the run is taken to hang (and is
    /// killed by the drop).
    fn wait(&mut self, limit: std::time::Duration) -> std::process::ExitStatus {
        let start = std::time::Instant::now();
        loop {
            if let Some(status) = self.0.as_mut().unwrap().try_wait().unwrap() {
                self.0 = None;
                return status;
            }
            assert!(start.elapsed() < limit, "the run did not end within {limit:?} of the signal");
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if let Some(mut c) = self.0.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Generous: only a hang reaches it. Measured on a 2-core machine: the dam break below (5600
/// fluid particles, --frame-every 0.002, CPU) writes a frame every 0.6 s, and the three frames
/// waited for (t = 0 included) were on disk after 1.4 to 1.6 s alone, 2.8 to 3.5 s beside the
/// rest of this file's tests, 4.2 to 4.9 s with three busy loops competing for the two cores;
/// 300 s is 60 times the slowest.
const HANG: std::time::Duration = std::time::Duration::from_secs(300);

/// Waits for a known point of the run writing `path`: polls the unfinished log with the
/// library's reader (which recovers the complete chunks of a log without a summary) until it
/// holds at least `frames` particle frames and as many diagnostics samples. Every frame ends
/// its chunk and is flushed (src/record/writer.rs), so what is read here is on disk.
/// Returns the frame times and the number of diagnostics seen. Fails if the run exits
/// first, or after [`HANG`].
fn wait_for_frames(run: &mut Running, path: &Path, frames: usize) -> (Vec<f64>, usize) {
    let start = std::time::Instant::now();
    let mut last = String::from("no log yet");
    loop {
        if let Some(status) = run.0.as_mut().unwrap().try_wait().unwrap() {
            panic!("the run exited ({status}) before its log held {frames} frames ({last})");
        }
        // The reader may meet the file before its header is written: not yet, not an error.
        match LogReader::open(path).and_then(|l| Ok((l.frame_times()?, l.diagnostics()?.len()))) {
            Ok((times, diags)) if times.len() >= frames && diags >= frames => {
                eprintln!("{}: {} frames, {diags} diagnostics after {:.2} s", path.display(), times.len(), start.elapsed().as_secs_f64());
                return (times, diags);
            }
            Ok((times, diags)) => last = format!("{} frames, {diags} diagnostics", times.len()),
            Err(e) => last = e.to_string(),
        }
        assert!(start.elapsed() < HANG, "the log did not reach {frames} frames within {HANG:?}: {last}");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

/// The dam break on the CPU, frames every 2 ms, with `--until 100` so that no machine is
/// fast enough to finish it before the signal (measured: 0.068 s of simulated time in 20 s
/// here; 100 s would take hours): the signal always meets a running simulation.
fn long_dam_break(dir: &Path, log: &str, extra: &[&str]) -> Command {
    let scene = repo().join("examples/dam_break.toml");
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_powder"));
    cmd.args(["simulate", scene.to_str().unwrap(), "-o", log, "--backend", "cpu", "--quiet", "--frame-every", "0.002", "--until", "100"])
        .args(extra)
        .current_dir(dir)
        .stdout(std::process::Stdio::null());
    cmd
}

/// SIGINT and SIGTERM (what Slurm sends at a job's time limit) finish the log properly
/// (summary, outcome `interrupted` naming the signal) and exit 128 + the signal (130, 143).
/// The signal is sent once the log holds three complete frames: by then the handlers are
/// installed (they are set before the first step, src/simulate/signals.rs), whatever the
/// machine's speed. The finished log keeps every frame and sample that was on disk at the
/// signal (a handler that truncated or rewrote the log would lose them).
fn a_signal_finishes_the_log(signal: &str, code: i32) {
    let dir = tempfile::tempdir().unwrap();
    let err_path = dir.path().join("int.err");
    let mut run = Running::spawn(long_dam_break(dir.path(), "int.mcap", &[]).stderr(std::fs::File::create(&err_path).unwrap()));
    let log_path = dir.path().join("int.mcap");
    let (seen, seen_diags) = wait_for_frames(&mut run, &log_path, 3);
    let killed = Command::new("kill").args([&format!("-{signal}"), &run.id().to_string()]).status().unwrap();
    assert!(killed.success());
    // Measured: the run ends within one step of the signal (well under a second); 120 s
    // fires only if the signal is ignored.
    let status = run.wait(std::time::Duration::from_secs(120));
    let err = std::fs::read_to_string(&err_path).unwrap();
    assert_eq!(status.code(), Some(code), "{err}");
    assert!(err.contains(&format!("interrupted by SIG{signal}")), "{err}");
    let log = LogReader::open(&log_path).unwrap();
    assert!(log.has_summary(), "{err}");
    let outcome = log.metadata("powder.outcome").unwrap();
    assert_eq!(outcome["status"], "interrupted");
    assert_eq!(outcome["reason"], format!("SIG{signal}"));
    let times = log.frame_times().unwrap();
    assert!(times.len() >= seen.len() && times[..seen.len()] == seen[..], "frames {seen:?} on disk before the signal, {times:?} after");
    assert!(log.diagnostics().unwrap().len() >= seen_diags, "{seen_diags} diagnostics on disk before the signal");
}

#[test]
fn sigint_finishes_the_log() {
    a_signal_finishes_the_log("INT", 130);
}

#[test]
fn sigterm_finishes_the_log() {
    a_signal_finishes_the_log("TERM", 143);
}

/// One line on stderr, exit 2, no panic, naming `expect`.
fn assert_one_line(o: &Output, expect: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(2), "stderr: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "one line expected, got: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains(expect), "`{expect}` not in: {err}");
}

#[test]
fn replay_and_export_reject_bad_options_with_one_line() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo().join("examples/hydrostatic.toml");
    let o = powder(dir.path(), &["simulate", scene.to_str().unwrap(), "-o", "h.mcap", "--until", "0.002", "--backend", "cpu", "--quiet"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let r = |args: &[&str]| powder(dir.path(), &[&["replay", "h.mcap"], args].concat());
    assert_one_line(&r(&["--save", "x.rrd", "--speed", "-1"]), "--speed -1: give a positive real-time factor");
    assert_one_line(&r(&["--save", "x.rrd", "--speed", "fast"]), "or `max`");
    assert_one_line(&r(&["--save", "x.rrd", "--every", "0"]), "--every 0");
    assert_one_line(&r(&["--save", "x.rrd", "--from", "1", "--to", "0.5"]), "must not end before it starts");
    assert_one_line(&r(&["--save", "x.txt"]), "name the recording OUT.rrd");
    assert_one_line(&r(&["--save", "x.rrd", "--range", "2:1"]), "--range 2:1");
    assert_one_line(&r(&["--connect", "http://127.0.0.1:1/proxy"]), "not a Rerun gRPC URL");
    assert_one_line(&powder(dir.path(), &["replay", "missing.mcap", "--save", "x.rrd"]), "cannot read log missing.mcap");
    assert!(!dir.path().join("x.rrd").exists(), "nothing written on bad input");

    let i = |args: &[&str]| powder(dir.path(), &[&["inspect", "h.mcap"], args].concat());
    assert_one_line(&i(&["--frame", "0.001", "--out", "f.xyz"]), "name the file .csv, .ply, .vtp");
    assert_eq!(i(&["--frame", "0.001"]).status.code(), Some(2), "--frame needs --out");
    let o = i(&["--frame", "99", "--out", "f.csv"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("t = 0.002 s"), "nearest frame is the last: {}", stderr(&o));
    // A simulate --rerun without a viewer fails before the log is created.
    let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
    let url = format!("rerun+http://127.0.0.1:{port}/proxy");
    let o = powder(dir.path(), &["simulate", scene.to_str().unwrap(), "-o", "live.mcap", "--until", "0.002", "--backend", "cpu", "--rerun", &url]);
    assert_one_line(&o, "no Rerun viewer is listening");
    assert!(!dir.path().join("live.mcap").exists());
}

/// `kill -9` mid-run leaves a log that inspect, replay and export recover: every complete
/// chunk, with a note of how much. The kill comes once the log holds three complete frames
/// (a known point, not a size or a time), and the recovered log must hold at least those.
#[test]
fn killed_run_is_recovered_by_inspect_replay_and_export() {
    let dir = tempfile::tempdir().unwrap();
    let mut run = Running::spawn(&mut long_dam_break(dir.path(), "k.mcap", &["--foxglove"]));
    let log_path = dir.path().join("k.mcap");
    let (seen, seen_diags) = wait_for_frames(&mut run, &log_path, 3);
    run.0.as_mut().unwrap().kill().unwrap();
    run.wait(std::time::Duration::from_secs(60));
    let log = LogReader::open(&log_path).unwrap();
    assert!(!log.has_summary());
    let frames = log.frame_times().unwrap();
    // Frames written between the poll and the kill are recovered too, hence at least.
    assert!(frames.len() >= seen.len() && frames[..seen.len()] == seen[..], "{seen:?} on disk before the kill, {frames:?} recovered");
    assert!(log.diagnostics().unwrap().len() >= seen_diags, "{seen_diags} diagnostics on disk before the kill");
    let o = powder(dir.path(), &["inspect", "k.mcap", "--frame", "0", "--out", "k0.ply"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(text.contains("no usable summary") && text.contains("complete chunks"), "{text}");
    assert!(dir.path().join("k0.ply").exists());
    let o = powder(dir.path(), &["replay", "k.mcap", "--save", "k.rrd"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let said = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(said.contains(&format!("replayed {} frames", frames.len())) && said.contains("recovered"), "{said}");
    assert!(std::fs::metadata(dir.path().join("k.rrd")).unwrap().len() > 1000);
    // The foxglove channel is in the first chunk with the others, so it survives too.
    assert!(log.channels().iter().any(|c| c.topic == "/foxglove/particles" && c.message_count as usize >= frames.len() - 1));
}

/// `--profile N`: the solver state's size and a per-pass table whose passes include the
/// SPH ones, on both backends (GPU timestamps on lavapipe, the wall clock on the CPU).
#[test]
fn profile_reports_memory_and_every_pass() {
    let dir = tempfile::tempdir().unwrap();
    let scene = repo().join("tests/data/tiny_dam_break.toml");
    for backend in ["gpu", "cpu"] {
        let o = powder(dir.path(), &["simulate", scene.to_str().unwrap(), "-o", "p.mcap", "--until", "0.002", "--backend", backend, "--quiet", "--profile", "3", "--force"]);
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        let per: f64 = out
            .lines()
            .find_map(|l| l.strip_prefix("solver state: ")?.split(", ").nth(1)?.split(' ').next()?.parse().ok())
            .unwrap_or_else(|| panic!("{backend}: no solver state line in {out}"));
        assert!(per > 20.0 && per < 10_000.0, "{backend}: {per} bytes per particle");
        for pass in ["density", "forces", "total"] {
            assert!(out.lines().any(|l| l.trim_start().starts_with(pass)), "{backend}: no {pass} in {out}");
        }
    }
}
