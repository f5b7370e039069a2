//! Resources running out and outputs that cannot be written (issue 7, docs/reliability.md):
//! full disks, unwritable places, a file size limit hit mid-run, existing files, scenes
//! larger than the adapter or the machine, no adapter at all, and runs that diverge because
//! the time step is far too large or the fluid far too soft. Runs the real binary.
use crate::common;

use common::*;
use powder::record::LogReader;
use powder::scene::{self, resolve::Overrides};
use powder::device::GpuContext;
use powder::solver::{Backend, cpu::CpuSolver, gpu::GpuSolver};
use std::path::Path;
use std::process::{Command, Output};

fn powder_env(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_powder"));
    c.args(args).current_dir(dir);
    for (k, v) in env {
        c.env(k, v);
    }
    c.output().expect("powder runs")
}

fn powder(dir: &Path, args: &[&str]) -> Output {
    powder_env(dir, args, &[])
}

fn tiny() -> String {
    repo().join("tests/data/tiny_dam_break.toml").to_string_lossy().into_owned()
}


#[test]
fn a_full_disk_fails_before_the_first_step() {
    let dir = tempfile::tempdir().unwrap();
    let o = powder(dir.path(), &["simulate", &tiny(), "-o", "/dev/full", "--backend", "cpu"]);
    assert_fails(&o, 2, &["/dev/full", "No space left on device"]);
    // The same for the other writers: one line each, as for simulate (inspect prints its
    // summary on stdout before the CSV write fails; only stderr is the message).
    let o = powder(dir.path(), &["simulate", &tiny(), "-o", "run.mcap", "--backend", "cpu", "-q"]);
    assert!(o.status.success());
    for (args, what) in [
        (&["inspect", "run.mcap", "--csv", "/dev/full"][..], "cannot write /dev/full"),
        (&["golden", "run.mcap", "-o", "/dev/full"][..], "cannot write golden /dev/full"),
    ] {
        let o = powder(dir.path(), args);
        assert_fails(&o, 2, &[what, "No space left on device"]);
    }
}

#[test]
fn unwritable_places_are_refused_before_any_work() {
    let dir = tempfile::tempdir().unwrap();
    let o = powder(dir.path(), &["simulate", &tiny(), "-o", "no/such/dir/run.mcap", "--backend", "cpu"]);
    assert_fails(&o, 2, &["-o no/such/dir/run.mcap", "does not exist"]);
    // A read-only directory: as root permissions do not stop writes, so /proc (a file system
    // that takes no new files) stands in when the directory turns out writable.
    let ro = dir.path().join("ro");
    std::fs::create_dir(&ro).unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
    let probe = ro.join("probe");
    let target = if std::fs::write(&probe, b"").is_ok() {
        let _ = std::fs::remove_file(&probe);
        "/proc/powder-run.mcap".to_string()
    } else {
        ro.join("run.mcap").to_string_lossy().into_owned()
    };
    let o = powder(dir.path(), &["simulate", &tiny(), "-o", &target, "--backend", "cpu"]);
    assert_fails(&o, 2, &[&target, "cannot create the file"]);
    let o = powder(dir.path(), &["simulate", &tiny(), "-o", dir.path().to_str().unwrap(), "--backend", "cpu"]);
    assert_fails(&o, 2, &["is a directory"]);
    // A device is written as it is: `-o /dev/null` times a run without keeping it.
    let o = powder(dir.path(), &["simulate", &tiny(), "-o", "/dev/null", "--backend", "cpu", "-q"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn existing_files_are_kept_without_force() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = powder(d, &["simulate", &tiny(), "-o", "run.mcap", "--backend", "cpu", "-q"]);
    assert!(o.status.success());
    let o = powder(d, &["golden", "run.mcap", "-o", "run.golden.json"]);
    assert!(o.status.success());
    for name in ["keep.mcap", "keep.csv", "keep.ply", "keep.json", "keep.png", "keep.rrd", "keep.gif"] {
        std::fs::write(d.join(name), b"precious").unwrap();
    }
    let runs: [(&[&str], &str); 8] = [
        (&["simulate", &tiny(), "-o", "keep.mcap", "--backend", "cpu"], "-o keep.mcap"),
        (&["inspect", "run.mcap", "--csv", "keep.csv"], "--csv keep.csv"),
        (&["inspect", "run.mcap", "--frame", "0", "--out", "keep.ply"], "--out keep.ply"),
        (&["golden", "run.mcap", "-o", "keep.json"], "-o keep.json"),
        (&["check", "run.mcap", "-g", "run.golden.json", "--plot", "keep.png"], "--plot keep.png"),
        (&["render", "run.mcap", "--at", "0", "-o", "keep.png"], "-o keep.png"),
        (&["render", "run.mcap", "--from", "0", "--to", "0.01", "--fps", "100", "-o", "keep.gif"], "-o keep.gif"),
        (&["replay", "run.mcap", "--save", "keep.rrd"], "--save keep.rrd"),
    ];
    for (args, flag) in runs {
        let o = powder(d, args);
        assert_fails(&o, 2, &[flag, "exists", "--force"]);
    }
    for name in ["keep.mcap", "keep.csv", "keep.ply", "keep.json", "keep.png", "keep.rrd", "keep.gif"] {
        assert_eq!(std::fs::read(d.join(name)).unwrap(), b"precious", "{name} was touched");
    }
    // An input is never an output, --force or not.
    let o = powder(d, &["inspect", "run.mcap", "--csv", "run.mcap", "--force"]);
    assert_fails(&o, 2, &["is the input"]);
    // With --force the file is replaced.
    let o = powder(d, &["simulate", &tiny(), "-o", "keep.mcap", "--backend", "cpu", "-q", "--force"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(LogReader::open(&d.join("keep.mcap")).unwrap().has_summary());
    let o = powder(d, &["golden", "run.mcap", "-o", "keep.json", "--force"]);
    assert!(o.status.success());
    // bench: an earlier report in the output directory.
    std::fs::create_dir(d.join("b")).unwrap();
    std::fs::write(d.join("b/bench.json"), b"[]").unwrap();
    let o = powder(d, &["bench", "diffusion", "--size", "smoke", "--backend", "cpu", "-o", "b"]);
    assert_fails(&o, 2, &["earlier report", "--force"]);
}

/// A file size limit (`ulimit -f`) reached mid-run: the run stops at that write with a
/// message naming the step, and the log keeps what was completed before.
#[test]
fn a_write_failing_mid_run_stops_with_the_log_readable() {
    let dir = tempfile::tempdir().unwrap();
    let cmd = format!(
        "ulimit -f 64 && exec '{}' simulate '{}' -o lim.mcap --backend cpu --frame-every 0.001 -q",
        env!("CARGO_BIN_EXE_powder"),
        tiny()
    );
    let o = Command::new("bash").args(["-c", &cmd]).current_dir(dir.path()).output().unwrap();
    assert_fails(&o, 2, &["lim.mcap", "File too large", "the run stopped at step", "powder inspect"]);
    let log = LogReader::open(&dir.path().join("lim.mcap")).unwrap();
    assert!(!log.has_summary());
    let frames = log.frames().unwrap();
    assert!(frames.len() >= 3, "{} frames kept", frames.len());
    assert!(frames.iter().all(|f| f.position.iter().flatten().all(|c| c.is_finite())));
    assert!(std::fs::metadata(dir.path().join("lim.mcap")).unwrap().len() <= 64 * 1024);
}

#[test]
fn scenes_larger_than_the_adapter_or_the_machine_are_refused_up_front() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Twice the adapter's per-buffer limit in 16-byte particle vectors. A wide kernel
    // (h = 4 dx) keeps the neighbour grid small, so the buffer limit is what is hit.
    let ctx = GpuContext::new().expect("a GPU adapter (CI has lavapipe)");
    let limit = ctx.limits.max_storage_buffer_binding_size.min(ctx.limits.max_buffer_size);
    let wide = std::fs::read_to_string(tiny()).unwrap().replace("[numerics]", "[numerics]\nsmoothing_ratio = 4.0");
    std::fs::write(d.join("wide.toml"), wide).unwrap();
    let n = (limit / 16 * 2).to_string();
    let o = powder(d, &["simulate", "wide.toml", "-o", "big.mcap", "--particles", &n, "--backend", "gpu"]);
    assert_fails(&o, 2, &["GPU buffer of", "per buffer (max_", "--backend cpu"]);
    assert!(!d.join("big.mcap").exists(), "nothing written");
    // More memory than the budget: the CPU reference and the GPU path on a host-memory
    // adapter (POWDER_MEMORY_LIMIT stands in for a small machine).
    let limit = [("POWDER_MEMORY_LIMIT", "100000000")];
    let o = powder_env(d, &["simulate", &tiny(), "-o", "big.mcap", "--particles", "300000", "--backend", "cpu"], &limit);
    assert_fails(&o, 2, &["the CPU reference solver needs about", "more than the 100.0 MB POWDER_MEMORY_LIMIT"]);
    if matches!(ctx.adapter_info.device_type, wgpu::DeviceType::Cpu | wgpu::DeviceType::IntegratedGpu) {
        let o = powder_env(d, &["simulate", &tiny(), "-o", "big.mcap", "--particles", "2000000", "--backend", "gpu"], &limit);
        assert_fails(&o, 2, &["the GPU backend on", "host memory", "POWDER_MEMORY_LIMIT"]);
    }
    // Beyond 32-bit ids, or the neighbour grid: refused without placing a particle.
    let o = powder(d, &["simulate", &tiny(), "-o", "big.mcap", "--particles", "100000000000", "--backend", "cpu"]);
    assert_fails(&o, 2, &["neighbour cells", "exceed the limit"]);
    assert!(!d.join("big.mcap").exists(), "nothing written");
}

#[test]
fn no_adapter_says_how_to_get_one() {
    let dir = tempfile::tempdir().unwrap();
    let env = [("WGPU_BACKEND", "vulkan"), ("VK_ICD_FILENAMES", "/nonexistent.json"), ("VK_DRIVER_FILES", "/nonexistent.json")];
    let o = powder_env(dir.path(), &["simulate", &tiny(), "-o", "x.mcap", "--backend", "gpu"], &env);
    assert_fails(&o, 2, &["no GPU adapter", "lavapipe", "mesa-vulkan-drivers", "--backend cpu"]);
    assert!(!dir.path().join("x.mcap").exists());
    // The default, auto, runs the CPU reference instead and says why in one line.
    let o = powder_env(dir.path(), &["simulate", &tiny(), "-o", "x.mcap"], &env);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("powder: --backend auto: no GPU adapter found: running the CPU reference"), "{err}");
    let run = LogReader::open(&dir.path().join("x.mcap")).unwrap().metadata("powder.run").unwrap();
    assert_eq!(run["backend"], "cpu");
    std::fs::remove_file(dir.path().join("x.mcap")).unwrap();
    let o = powder_env(dir.path(), &["simulate", &tiny(), "-o", "x.mcap", "--backend", "cpu", "-q"], &env);
    assert!(o.status.success(), "the CPU reference needs no adapter");
}

/// The memory estimates behind the refusals are within 0.8x to 2.5x of what the solvers then
/// hold (an estimate far off would refuse scenes that fit, or let through ones that do not).
#[test]
fn memory_estimates_match_the_solvers() {
    for (name, particles) in [("dam_break.toml", 3000), ("inclined_slide.toml", 3000)] {
        let text = scene_text(name, &[]);
        let s = scene::parse(&text, name).unwrap();
        let ov = Overrides { particles: Some(particles), ..Overrides::default() };
        let plan = scene::resolve::plan(&s, &ov).unwrap();
        let res = scene::resolve(&s, &ov).unwrap();
        // Upper bounds: the plan counts whole blocks (an inclined plane that cuts a block
        // is not subtracted: the slide's block is half below its plane) and bounds a plane's
        // wall by the box's faces.
        let (fluid, wall) = (res.fluid_particles as u64, res.wall_particles as u64);
        assert!(plan.fluid >= fluid && plan.fluid <= fluid * 5 / 2, "{name}: {plan:?}, placed {fluid} fluid");
        assert!(plan.wall >= wall && plan.wall <= wall * 4, "{name}: {plan:?}, placed {wall} wall");
        let mut cpu = CpuSolver::new(&res);
        let _ = cpu.advance(0.0, 1.0, 1);
        let (est, real) = (CpuSolver::estimate_bytes(&plan) as f64, cpu.memory_bytes() as f64);
        eprintln!("{name}: CPU estimate {est} vs {real} bytes ({:.2}x)", est / real);
        // Measured (CPU, 2-core development machine; byte counts, deterministic): 0.87x on
        // the dam break (the plan's whole blocks overcount its fluid by 20 %, yet the
        // estimate is 13 % short of what the solver holds), 2.17x on the slide (its block is
        // half below the plane, which the plan does not subtract); the GPU path's (lavapipe)
        // 1.43x and 2.39x. The lower bound, 0.8, is the dangerous side: an estimate that
        // forgot a per-particle array (the neighbour lists, a force buffer) falls below it
        // and would let through scenes that do not fit; 2.5x above would refuse scenes that
        // fit by more than the slide's own margin.
        assert!(est >= 0.8 * real && est <= 2.5 * real, "{name}: CPU estimate {est} vs {real} bytes");
        let g = GpuSolver::new(GpuContext::new().unwrap(), &res).unwrap();
        let (est, real) = (GpuSolver::estimate_bytes(&plan) as f64, g.memory_bytes() as f64);
        eprintln!("{name}: GPU estimate {est} vs {real} bytes ({:.2}x)", est / real);
        assert!(est >= 0.8 * real && est <= 2.5 * real, "{name}: GPU estimate {est} vs {real} bytes");
        eprintln!("{name}: plan {plan:?}, placed {fluid} fluid + {wall} wall; GPU {real:.0} B");
    }
}

/// A fluid far too soft (sound speed = the largest expected speed instead of 10x) on the GPU
/// path, and a fixed time step far too large (the thesis formulation, CPU): both stop with
/// the step, the particle and the cause, exit 1, and a finished log without NaN.
#[test]
fn far_too_soft_or_far_too_coarse_in_time_stops_with_step_particle_and_cause() {
    let dir = tempfile::tempdir().unwrap();
    let soft = scene_text("dam_break.toml", &[("sound_speed_factor = 10.0", "sound_speed_factor = 1.0"), ("dissipation = \"riemann\"", "dissipation = \"none\"")]);
    std::fs::write(dir.path().join("soft.toml"), soft).unwrap();
    // The seed's algorithm with a fixed step of 10 ms, about a hundred times its CFL step.
    let coarse = scene_text("thesis_fig501.toml", &[("[numerics]", "[numerics]\nformulation = \"thesis\"\ntime_step = 0.01")]);
    std::fs::write(dir.path().join("coarse.toml"), coarse).unwrap();
    let runs: [(&[&str], &str); 2] = [
        (&["simulate", "soft.toml", "-o", "soft.mcap", "--particles", "3000", "--until", "0.3", "-q", "--backend", "gpu"], "soft.mcap"),
        (&["simulate", "coarse.toml", "-o", "coarse.mcap", "--backend", "cpu", "--particles", "2000", "-q"], "coarse.mcap"),
    ];
    for (args, log) in runs {
        let o = powder(dir.path(), args);
        assert_fails(&o, 1, &["diverged at step", "particle", "numerics."]);
        let log = LogReader::open(&dir.path().join(log)).unwrap();
        assert!(log.has_summary());
        assert_eq!(log.metadata("powder.outcome").unwrap()["status"], "diverged");
        for d in log.diagnostics().unwrap() {
            let v = serde_json::to_value(&d).unwrap();
            assert!(v.as_object().unwrap().values().all(|x| x.is_null() || x.as_f64().is_some_and(f64::is_finite)), "{v}");
        }
        for f in log.frames().unwrap() {
            assert!(f.position.iter().chain(&f.velocity).flatten().all(|c| c.is_finite()));
            assert!(f.density.iter().chain(&f.pressure).all(|c| c.is_finite()));
        }
    }
}
