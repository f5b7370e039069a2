//! `powder simulate SCENE -o OUT.mcap`: scene -> model -> solver -> record.

use super::progress::Bar;
use super::{BackendKind, SimulateArgs};
use crate::draw::colormap::Range;
use crate::record::{LogWriter, WriterOptions};
use crate::render::Field;
use crate::replay::viewer::{self, Coloring, LiveTap, Sink, Viewer};
use crate::scene::{self, Formulation, resolve::Overrides};
use crate::solver::{Backend, BackendInfo, cpu::CpuSolver, driver, gpu::GpuContext, gpu::GpuSolver, thesis::ThesisSolver};
use crate::{Error, Result};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

pub fn run(args: &SimulateArgs) -> Result<()> {
    // Before anything is read or computed: a log that may not be written is refused at once.
    crate::output::claim(&args.output, args.force, "-o", &[&args.scene])?;
    let file = scene::load(&args.scene)?;
    let ov = Overrides {
        particles: args.particles,
        until: args.until,
        frame_every: args.frame_every,
        formulation: args.formulation,
    };
    let in_scene = |e| match e {
        Error::Input(m) => Error::Input(format!("{}: {m}", args.scene.display())),
        other => other,
    };
    // Sizes first: a scene too large for the backend or the machine is refused before a
    // particle is placed.
    let plan = scene::resolve::plan(&file.scene, &ov).map_err(in_scene)?;
    let thesis = ov.formulation.unwrap_or(file.scene.numerics.formulation) == Formulation::Thesis;
    if thesis && args.backend == BackendKind::Gpu {
        return Err(crate::Error::input(format!(
            "{}: formulation \"thesis\" (the seed's algorithm, kept for comparison) runs on the CPU only; add --backend cpu",
            args.scene.display()
        )));
    }
    let gpu = match args.backend {
        BackendKind::Gpu => {
            let ctx = GpuContext::new()?;
            GpuSolver::check_fits(&ctx, &plan)?;
            Some(ctx)
        }
        BackendKind::Cpu => {
            let need = CpuSolver::estimate_bytes(&plan) + plan.resolve_bytes();
            crate::solver::memory::check_host(need, "the CPU reference solver", ", or --backend gpu")?;
            None
        }
    };
    let res = scene::resolve(&file.scene, &ov).map_err(in_scene)?;
    let resolved_json = res.to_json();

    let mut backend: Box<dyn Backend> = match gpu {
        Some(ctx) => Box::new(GpuSolver::new(ctx, &res)?),
        None if thesis => Box::new(ThesisSolver::new(&res)),
        None => Box::new(CpuSolver::new(&res)),
    };
    let info = backend.info();
    let meta = run_metadata(&file.name, &resolved_json, &info, &res);
    // A viewer that is not there is found out before the log is created or a step taken.
    if let Some(url) = &args.rerun {
        viewer::check_url(url, "--rerun")?;
    }
    let mut log = LogWriter::create_with(
        &args.output,
        &meta,
        &file.name,
        &file.bytes,
        &resolved_json,
        WriterOptions { foxglove: args.foxglove, overwrite: args.force },
    )?;
    for (name, data) in &file.referenced {
        log.attach_referenced(name, data)?;
    }
    let mut live = match &args.rerun {
        Some(url) => Some(live_viewer(url, &meta, &args.output, &res, &file.name, &file.bytes)?),
        None => None,
    };

    let interrupt = Arc::new(AtomicBool::new(false));
    {
        let flag = interrupt.clone();
        // A second handler cannot be installed in one process; that only happens in tests
        // that call `run` twice, where SIGINT is not used.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
    }
    let bar = Bar::new(res.end_time, res.fluid_particles, args.quiet);
    let started = std::time::Instant::now();
    let result = match live.as_mut() {
        Some(tap) => driver::run_with_tap(backend.as_mut(), &res, log, &bar, &interrupt, tap),
        None => driver::run(backend.as_mut(), &res, log, &bar, &interrupt),
    };
    bar.finish();
    if let Some(tap) = live
        && let Err(e) = tap.finish()
    {
        // The log is the product: a viewer that went away is a warning, not a failed run.
        eprintln!("powder: warning: --rerun: {e}");
    }
    let summary = result?;
    if !args.quiet {
        let secs = started.elapsed().as_secs_f64();
        let rate = summary.steps as f64 * res.fluid_particles as f64 / secs.max(1e-9);
        eprintln!(
            "powder: {} fluid + {} wall particles, {} steps to t = {:.4} s in {secs:.1} s ({rate:.3e} particle-steps/s, {}), {} frames -> {}",
            res.fluid_particles,
            res.wall_particles,
            summary.steps,
            summary.t,
            info.adapter,
            summary.frames,
            args.output.display()
        );
    }
    if let Some(steps) = args.profile {
        let bytes = backend.memory_bytes();
        let particles = (res.fluid_particles + res.wall_particles).max(1);
        println!(
            "solver state: {:.1} MB, {:.0} bytes per particle ({} fluid + {} wall)",
            bytes as f64 / 1e6,
            bytes as f64 / particles as f64,
            res.fluid_particles,
            res.wall_particles
        );
        match backend.profile(summary.t, steps)? {
            Some(costs) => print!("{}", costs.table()),
            None => eprintln!("powder: --profile: this backend cannot time its passes (no GPU timestamp queries on {})", info.adapter),
        }
    }
    Ok(())
}

/// The live viewer of `--rerun`, with the scene document already sent. Colours: phi on
/// [0, 1] for a mixture, otherwise speed over the range seen so far.
fn live_viewer(
    url: &str,
    meta: &BTreeMap<String, String>,
    output: &std::path::Path,
    res: &scene::Resolved,
    scene_name: &str,
    scene_bytes: &[u8],
) -> Result<LiveTap> {
    let mixture = res.params.mixture.is_some();
    let coloring = if mixture {
        Coloring { field: Field::Phi, range: Some(Range { lo: 0.0, hi: 1.0 }) }
    } else {
        Coloring { field: Field::Speed, range: None }
    };
    let v = Viewer::open(
        Sink::Connect(url.to_string()),
        &viewer::recording_id(meta, output),
        &res.scene.name,
        res.params.dx,
        Some(res.params.up),
        coloring,
        mixture,
    )?;
    v.log_scene(meta, Some((scene_name, &String::from_utf8_lossy(scene_bytes))))?;
    if let Some(dem) = res.scene.terrain.as_ref().and_then(|t| t.grid.as_ref()) {
        v.log_terrain(dem)?;
    }
    Ok(LiveTap::new(v))
}

/// The `powder.run` metadata record. Only `created` is wall-clock, and it honours
/// SOURCE_DATE_EPOCH so reproducible runs give identical bytes.
fn run_metadata(scene_name: &str, resolved_json: &str, info: &BackendInfo, res: &scene::Resolved) -> BTreeMap<String, String> {
    let hash = Sha256::digest(resolved_json.as_bytes());
    let hash: String = hash.iter().map(|b| format!("{b:02x}")).collect();
    let created = std::env::var("SOURCE_DATE_EPOCH")
        .ok()
        .and_then(|s| s.trim().parse::<i64>().ok())
        .unwrap_or_else(|| {
            std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs() as i64).unwrap_or(0)
        });
    let mut m = BTreeMap::new();
    let mut put = |k: &str, v: String| {
        m.insert(k.to_string(), v);
    };
    put("powder_version", env!("CARGO_PKG_VERSION").to_string());
    put("git_commit", env!("POWDER_GIT_COMMIT").to_string());
    put("command_line", super::command_line());
    put("scene_file", scene_name.to_string());
    put("scene_name", res.scene.name.clone());
    put("scene_hash", hash);
    put("backend", info.name.clone());
    put("adapter", info.adapter.clone());
    put("driver", info.driver.clone());
    put("precision", info.precision.clone());
    put("fluid_particles", res.fluid_particles.to_string());
    put("boundary_particles", res.wall_particles.to_string());
    put("particle_spacing", format!("{}", res.params.dx));
    put("created", iso8601(created));
    m
}

/// Seconds since the Unix epoch as an ISO 8601 UTC timestamp (civil-from-days, H. Hinnant).
fn iso8601(secs: i64) -> String {
    let days = secs.div_euclid(86_400);
    let rem = secs.rem_euclid(86_400);
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!("{y:04}-{m:02}-{d:02}T{:02}:{:02}:{:02}Z", rem / 3600, rem / 60 % 60, rem % 60)
}

#[cfg(test)]
mod tests {
    #[test]
    fn iso8601_known_dates() {
        assert_eq!(super::iso8601(0), "1970-01-01T00:00:00Z");
        assert_eq!(super::iso8601(951_782_400), "2000-02-29T00:00:00Z");
        assert_eq!(super::iso8601(1_796_983_200), "2026-12-11T10:00:00Z");
    }
}
