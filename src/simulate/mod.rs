//! `powder simulate SCENE -o OUT.mcap`, the pipeline above the solver and the log:
//! scene -> model -> solver -> record, with the run loop ([`driver`]), the progress bar
//! ([`progress`]) and the live `--rerun` tap beside it. `cli` only dispatches here; the
//! solver knows nothing of logs, bars or viewers.

pub mod driver;
mod live;
mod progress;
pub mod signals;

use progress::Bar;
use crate::record::{LogWriter, WriterOptions};
use crate::replay::viewer;
use crate::scene::{self, resolve::Overrides};
use crate::solver::{BackendInfo, BackendKind};
use crate::{Error, Result};
use sha2::{Digest, Sha256};
use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

/// `powder simulate` on the command line.
#[derive(clap::Args, Debug)]
pub struct SimulateArgs {
    /// Scene file (TOML), e.g. examples/dam_break.toml.
    pub scene: PathBuf,
    /// Output log (MCAP).
    #[arg(short, long)]
    pub output: PathBuf,
    /// Simulated time to run [s] (overrides output.end_time).
    #[arg(long, value_name = "SECONDS")]
    pub until: Option<f64>,
    /// Rescale the resolution to about N fluid particles.
    #[arg(long, value_name = "N")]
    pub particles: Option<u64>,
    /// Solver backend: `auto` runs the GPU path on a hardware GPU and the CPU reference
    /// where the only adapter is a software rasteriser (lavapipe) or there is none.
    #[arg(long, value_enum, default_value = "auto")]
    pub backend: BackendKind,
    /// Interval between particle frames [s] (overrides output.frame_every).
    #[arg(long, value_name = "SECONDS")]
    pub frame_every: Option<f64>,
    /// Discretisation (overrides numerics.formulation): this project's weakly compressible
    /// one, the divergence-free solve `dfsph`, or the seed thesis's
    /// algorithm for comparison (CPU only).
    #[arg(long, value_enum)]
    pub formulation: Option<crate::scene::Formulation>,
    /// After the run, take N more steps timing every pass (GPU timestamp queries, or the
    /// wall clock on the CPU) and print each pass's cost per step. The log is not changed.
    #[arg(long, value_name = "N")]
    pub profile: Option<u32>,
    /// Also stream the run live to a Rerun viewer over gRPC while writing the log (default
    /// URL rerun+http://127.0.0.1:9876/proxy; start the viewer first with `rerun`).
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = crate::replay::viewer::DEFAULT_URL)]
    pub rerun: Option<String>,
    /// Also write every particle frame as a protobuf foxglove.PointCloud on
    /// /foxglove/particles, so Foxglove and Rerun's MCAP import open the log without powder.
    #[arg(long)]
    pub foxglove: bool,
    /// Overwrite the output log if it exists (without this an existing file is refused).
    #[arg(long)]
    pub force: bool,
    /// No progress bar, no summary line.
    #[arg(long, short)]
    pub quiet: bool,
}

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
    let formulation = ov.formulation.unwrap_or(file.scene.numerics.formulation);
    let selection = crate::solver::select(args.backend, &plan, formulation).map_err(in_scene)?;
    if let Some(note) = selection.note()
        && !args.quiet
    {
        eprintln!("powder: --backend auto: {note}");
    }
    let choice = selection.note().map(|n| format!("auto: {n}"));
    let res = scene::resolve(&file.scene, &ov).map_err(in_scene)?;
    let resolved_json = res.to_json();

    let mut backend = selection.open(&res)?;
    let info = backend.info();
    let meta = run_metadata(&file.name, &resolved_json, &info, choice.as_deref(), &res);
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
        Some(url) => Some(live::open(url, &meta, &args.output, &res, &file.name, &file.bytes)?),
        None => None,
    };

    let interrupt = Arc::new(AtomicBool::new(false));
    signals::install(&interrupt);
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
    if let Some(solves) = backend.pressure_solves() {
        if !args.quiet {
            eprintln!("powder: {}", solves.summary());
        }
        if let Some(w) = solves.warning(res.params.dfsph.map_or(0, |d| d.max_iterations)) {
            eprintln!("powder: warning: {w}");
        }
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

/// The `powder.run` metadata record. Only `created` is wall-clock, and it honours
/// SOURCE_DATE_EPOCH so reproducible runs give identical bytes. `backend_choice` is there
/// only when `--backend auto` chose (what it chose and why); an explicit `--backend` leaves
/// the record as it always was.
fn run_metadata(
    scene_name: &str,
    resolved_json: &str,
    info: &BackendInfo,
    choice: Option<&str>,
    res: &scene::Resolved,
) -> BTreeMap<String, String> {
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
    put("command_line", command_line());
    put("scene_file", scene_name.to_string());
    put("scene_name", res.scene.name.clone());
    put("scene_hash", hash);
    put("backend", info.name.clone());
    if let Some(c) = choice {
        put("backend_choice", c.to_string());
    }
    put("adapter", info.adapter.clone());
    put("driver", info.driver.clone());
    put("precision", info.precision.clone());
    put("fluid_particles", res.fluid_particles.to_string());
    put("boundary_particles", res.wall_particles.to_string());
    put("particle_spacing", format!("{}", res.params.dx));
    // 3, or 2 for a scene in the x-y plane (z = 0, masses and energies per metre of depth).
    put("dimensions", res.params.dimensions.to_string());
    put("created", iso8601(created));
    m
}

/// The command line as recorded in logs: arguments after the program name, so the same
/// command gives the same bytes wherever the binary lives.
fn command_line() -> String {
    std::env::args().skip(1).collect::<Vec<_>>().join(" ")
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
