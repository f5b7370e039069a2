//! `powder bench [STUDY]`: speed against accuracy, measured. Runs a named study (see
//! [`study`]), scores every run against its experiment or analytic solution
//! ([`reference`]), and writes a markdown table, CSV and JSON of the results and PNG plots
//! ([`plot`]): error against wall time with the Pareto front, and error against resolution
//! with the fitted convergence order. Each run also gets the cost of each solver pass (GPU
//! timestamps, or the CPU's clock) and the share of the run spent reading state back and
//! writing the log.
//!
//! Timings are wall clock on whatever machine runs it, reported, never asserted.

pub mod plot;
pub mod reference;
pub mod study;

use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use serde::Serialize;

use crate::draw::number::sig;
use crate::record::{LogReader, LogWriter};
use crate::scene::{self, resolve::Overrides};
use crate::simulate::driver;
use crate::device::GpuContext;
use crate::solver::BackendKind;
use crate::{Error, Result};
use study::{Case, Metric, STUDIES, Size};

/// Steps timed pass by pass after each run (the per-pass table).
const PROFILE_STEPS: u32 = 8;

#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backends {
    Gpu,
    Cpu,
    Both,
}

#[derive(clap::Args, Debug)]
#[command(after_help = "Studies: validation (all), dam-break, dimensions, hydrostatic, diffusion, gravity-current, taylor-green (--list says what \
each varies). Writes OUT/bench.md, OUT/bench.csv, OUT/bench.json and OUT/<study>-pareto.png, \
OUT/<study>-convergence.png. Timings are this machine's wall clock; compare ratios within one run.")]
pub struct BenchArgs {
    /// Study to run.
    #[arg(default_value = "validation")]
    pub study: String,
    /// How big: smoke (seconds, CI), small (minutes), full.
    #[arg(long, value_enum, default_value = "small")]
    pub size: Size,
    /// Backends to compare.
    #[arg(long, value_enum, default_value = "both")]
    pub backend: Backends,
    /// Output directory.
    #[arg(short, long, default_value = "bench")]
    pub output: PathBuf,
    /// Overwrite an earlier report in the output directory if it exists (without this an existing file is refused).
    #[arg(long)]
    pub force: bool,
    /// Keep each run's MCAP log under OUT/logs/.
    #[arg(long)]
    pub keep_logs: bool,
    /// List the studies and exit.
    #[arg(long)]
    pub list: bool,
    /// Instead of running: write the report and plots of an earlier run's bench.json.
    #[arg(long, value_name = "BENCH.json")]
    pub report: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// One measured run: a row of the results.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct RunResult {
    pub study: String,
    pub variant: String,
    pub backend: String,
    pub adapter: String,
    pub kernel: String,
    pub smoothing_ratio: f64,
    pub cfl: f64,
    pub artificial_viscosity: f64,
    pub formulation: String,
    /// Particles across the study's reference length.
    pub across: u32,
    pub series: bool,
    pub spacing: f64,
    pub fluid_particles: usize,
    pub wall_particles: usize,
    pub sim_time: f64,
    pub steps: u64,
    pub wall_seconds: f64,
    pub particle_steps_per_second: f64,
    /// Solver state bytes per particle (fluid and wall).
    pub bytes_per_particle: f64,
    /// Shares of the run's wall time spent on readback and on writing the log.
    pub readback_share: f64,
    pub write_share: f64,
    pub error: f64,
    pub error_measure: String,
    /// The run's sound speed c0 [m/s] (from the scene, or `sound_speed_factor` times the
    /// speed scale), and the largest relative compression any sample saw: what the c0
    /// bought.
    #[serde(default)]
    pub sound_speed: f64,
    #[serde(default)]
    pub density_error_max: f64,
    /// Mean seconds per step of each pass, from a few extra steps after the run.
    pub passes: Vec<(String, f64)>,
    pub pass_clock: String,
}

/// Runs one case into `log_path` and scores it.
fn run_case(case: &Case, log_path: &Path) -> Result<RunResult> {
    let ov = Overrides { until: Some(case.until), ..Default::default() };
    let plan = scene::resolve::plan(&case.scene, &ov)?;
    let selection = crate::solver::select(case.backend, &plan, case.scene.numerics.formulation)?;
    let res = scene::resolve(&case.scene, &ov)?;
    let mut backend = selection.open(&res)?;
    let info = backend.info();
    let text = format!("# powder bench case {}\n", case.label());
    let log = LogWriter::create(log_path, &BTreeMap::new(), "bench.toml", text.as_bytes(), &res.to_json())?;
    let started = Instant::now();
    let summary = driver::run(backend.as_mut(), &res, log, &driver::NoProgress, &AtomicBool::new(false))?;
    let wall = started.elapsed().as_secs_f64();
    let memory = backend.memory_bytes();
    let profile = backend.profile(summary.t, PROFILE_STEPS)?;
    let reader = LogReader::open(log_path)?;
    let diags = reader.diagnostics()?;
    let error = match case.metric {
        Metric::DamBreakFront { a } => {
            let g = res.params.gravity.iter().map(|x| x * x).sum::<f64>().sqrt();
            reference::dam_break_front_error(&diags, a, g)
        }
        Metric::Hydrostatic => reference::hydrostatic_error(&res, &reader.frames()?),
        Metric::Diffusion { kappa, period } => match reader.frames()?.last() {
            Some(f) => reference::diffusion_error(f, kappa, period),
            None => f64::NAN,
        },
        Metric::GravityCurrentFroude { depth, reduced_gravity } => {
            let fr = reference::lock_exchange_froude(&diags, depth, reduced_gravity);
            (fr / 0.5 - 1.0).abs()
        }
        Metric::TaylorGreenSpeed { speed, viscosity, length } => {
            reference::taylor_green_speed_error(&diags, speed, viscosity, length)
        }
    };
    let density_error_max = diags.iter().map(|d| d.density_error_max).fold(0.0, f64::max);
    let p = &res.params;
    let particles = res.fluid_particles + res.wall_particles;
    Ok(RunResult {
        study: case.study.into(),
        variant: case.variant.clone(),
        backend: case.backend.name().into(),
        adapter: info.adapter,
        kernel: format!("{:?}", p.kernel),
        smoothing_ratio: p.h / p.dx,
        cfl: p.cfl,
        artificial_viscosity: p.alpha,
        formulation: format!("{:?}", p.formulation).to_lowercase(),
        across: case.across,
        series: case.series,
        spacing: p.dx,
        fluid_particles: res.fluid_particles,
        wall_particles: res.wall_particles,
        sim_time: summary.t,
        steps: summary.steps,
        wall_seconds: wall,
        particle_steps_per_second: summary.steps as f64 * res.fluid_particles as f64 / wall.max(1e-9),
        bytes_per_particle: memory as f64 / particles.max(1) as f64,
        readback_share: summary.readback_seconds / wall.max(1e-9),
        write_share: summary.write_seconds / wall.max(1e-9),
        error,
        error_measure: case.metric.name().into(),
        sound_speed: p.c0,
        density_error_max,
        passes: profile.as_ref().map(|c| c.passes.clone()).unwrap_or_default(),
        pass_clock: profile.map(|c| c.clock).unwrap_or_else(|| "none".into()),
    })
}

/// `powder bench`.
pub fn run(a: &BenchArgs) -> Result<()> {
    if a.list {
        for (name, what) in STUDIES {
            println!("{name:<12} {what}");
        }
        return Ok(());
    }
    // The report's files are written together: an existing bench.json stands for them all.
    let existing = a.output.join("bench.json");
    if !a.force && existing.is_file() && a.report.as_deref().is_none_or(|r| r != existing) {
        return Err(Error::input(format!(
            "-o {}: holds an earlier report ({}); pass --force to replace it, or name another directory",
            a.output.display(),
            existing.display()
        )));
    }
    if let Some(path) = &a.report {
        let text = std::fs::read_to_string(path).map_err(|e| Error::input(format!("--report {}: {e}", path.display())))?;
        let results: Vec<RunResult> = serde_json::from_str(&text).map_err(|e| {
            Error::input(format!("--report {}: not a bench.json written by powder bench ({e})", path.display()))
        })?;
        std::fs::create_dir_all(&a.output).map_err(|e| Error::Io(format!("cannot create {}: {e}", a.output.display())))?;
        return write_report(&results, &a.output);
    }
    let backends: Vec<BackendKind> = match a.backend {
        Backends::Gpu => vec![BackendKind::Gpu],
        Backends::Cpu => vec![BackendKind::Cpu],
        Backends::Both => vec![BackendKind::Gpu, BackendKind::Cpu],
    };
    let cases = study::study(&a.study, a.size, &backends).ok_or_else(|| {
        let names: Vec<&str> = STUDIES.iter().map(|s| s.0).collect();
        Error::input(format!("bench {}: no such study; pick one of {}", a.study, names.join(", ")))
    })?;
    if backends.contains(&BackendKind::Gpu) {
        // No adapter: say so before any run rather than after the CPU ones.
        drop(GpuContext::new()?);
    }
    let logs = a.output.join("logs");
    std::fs::create_dir_all(&logs).map_err(|e| Error::Io(format!("cannot create {}: {e}", logs.display())))?;

    let bar = ProgressBar::new(cases.len() as u64);
    if a.quiet || !std::io::stderr().is_terminal() {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} runs {msg} (elapsed {elapsed}, ETA {eta})")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    let mut results = Vec::with_capacity(cases.len());
    for case in &cases {
        bar.set_message(case.label());
        let log_path = logs.join(format!("{}.mcap", case.label()));
        let r = run_case(case, &log_path).map_err(|e| match e {
            Error::Diverged(m) => Error::Diverged(format!("bench run {}: {m}", case.label())),
            other => other,
        })?;
        if !a.keep_logs {
            let _ = std::fs::remove_file(&log_path);
        }
        results.push(r);
        bar.inc(1);
    }
    bar.finish_and_clear();
    if !a.keep_logs {
        let _ = std::fs::remove_dir(&logs);
    }

    write_report(&results, &a.output)
}

/// bench.md, bench.csv, bench.json and the plots of `results` into `dir`; the markdown also
/// to stdout.
fn write_report(results: &[RunResult], dir: &Path) -> Result<()> {
    let md = markdown(results);
    write(&dir.join("bench.md"), md.as_bytes())?;
    write(&dir.join("bench.csv"), csv(results).as_bytes())?;
    let json = serde_json::to_string_pretty(results).map_err(|e| Error::Internal(e.to_string()))?;
    write(&dir.join("bench.json"), json.as_bytes())?;
    let mut studies: Vec<&str> = results.iter().map(|r| r.study.as_str()).collect();
    studies.dedup();
    for s in studies {
        let rows: Vec<&RunResult> = results.iter().filter(|r| r.study == s).collect();
        plot::pareto(&rows, &dir.join(format!("{s}-pareto.png")))?;
        plot::convergence(&rows, &dir.join(format!("{s}-convergence.png")))?;
    }
    print!("{md}");
    println!("\nwrote {} (bench.md, bench.csv, bench.json, plots)", dir.display());
    Ok(())
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| Error::Io(format!("cannot write {}: {e}", path.display())))
}

/// Least-squares slope of log(error) against log(spacing): the observed convergence order.
pub fn convergence_order(points: &[(f64, f64)]) -> Option<f64> {
    let pts: Vec<(f64, f64)> =
        points.iter().filter(|(h, e)| *h > 0.0 && *e > 0.0 && e.is_finite()).map(|(h, e)| (h.ln(), e.ln())).collect();
    least_squares_slope(&pts)
}

/// Slope of the least-squares line through (x, y) points; `None` for fewer than two
/// points or no spread in x.
pub fn least_squares_slope(pts: &[(f64, f64)]) -> Option<f64> {
    if pts.len() < 2 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    (sxx > 0.0).then(|| sxy / sxx)
}

/// The runs that no other run beats on both wall time and error (lower is better in both).
pub fn pareto_front(rows: &[&RunResult]) -> Vec<usize> {
    let ok = |r: &RunResult| r.error.is_finite() && r.wall_seconds.is_finite();
    let mut front: Vec<usize> = (0..rows.len())
        .filter(|&i| ok(rows[i]))
        .filter(|&i| {
            !(0..rows.len()).any(|j| {
                j != i
                    && ok(rows[j])
                    && rows[j].wall_seconds <= rows[i].wall_seconds
                    && rows[j].error <= rows[i].error
                    && (rows[j].wall_seconds < rows[i].wall_seconds || rows[j].error < rows[i].error)
            })
        })
        .collect();
    front.sort_by(|&i, &j| rows[i].wall_seconds.total_cmp(&rows[j].wall_seconds));
    front
}

/// The markdown report: the runs per study (with their convergence order and Pareto
/// front), then the per-pass shares.
pub fn markdown(results: &[RunResult]) -> String {
    let mut o = String::new();
    let adapters: Vec<String> = {
        let mut v: Vec<String> = results.iter().map(|r| format!("{}: {}", r.backend, r.adapter)).collect();
        v.sort();
        v.dedup();
        v
    };
    o.push_str(&format!(
        "machine: {} logical CPUs; {}\n\n",
        std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1),
        adapters.join("; ")
    ));
    let mut studies: Vec<&str> = results.iter().map(|r| r.study.as_str()).collect();
    studies.dedup();
    for s in studies {
        let rows: Vec<&RunResult> = results.iter().filter(|r| r.study == s).collect();
        let front = pareto_front(&rows);
        o.push_str(&format!("### {s}: {}\n\n", rows[0].error_measure));
        o.push_str("| variant | backend | n | dx [m] | fluid | c0 [m/s] | steps | wall s | particle-steps/s | B/particle | readback | log | max density error | error | Pareto |\n");
        o.push_str("|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        for (i, r) in rows.iter().enumerate() {
            o.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {:.2} | {} | {:.0} | {:.1} % | {:.1} % | {:.2} % | {} | {} |\n",
                r.variant,
                r.backend,
                r.across,
                sig(r.spacing, 4),
                r.fluid_particles,
                sig(r.sound_speed, 4),
                r.steps,
                r.wall_seconds,
                sig(r.particle_steps_per_second, 4),
                r.bytes_per_particle,
                100.0 * r.readback_share,
                100.0 * r.write_share,
                100.0 * r.density_error_max,
                sig(r.error, 4),
                if front.contains(&i) { "yes" } else { "" }
            ));
        }
        let mut backends: Vec<&str> = Vec::new();
        for r in &rows {
            if !backends.contains(&r.backend.as_str()) {
                backends.push(r.backend.as_str());
            }
        }
        let orders: Vec<String> = backends
            .iter()
            .map(|b| {
                let pts: Vec<(f64, f64)> = rows.iter().filter(|r| r.series && r.backend == *b).map(|r| (r.spacing, r.error)).collect();
                match convergence_order(&pts) {
                    Some(p) => format!("{b} {p:.2}"),
                    None => format!("{b} n/a"),
                }
            })
            .collect();
        o.push_str(&format!("\nobserved convergence order (slope of log error vs log dx, base series): {}\n\n", orders.join(", ")));
        if s == "dimensions" {
            o.push_str(&dimension_ratios(&rows));
        }
        // Per-pass shares of the finest base run on each backend.
        for b in &backends {
            let Some(r) = rows.iter().filter(|r| r.series && r.backend == *b).max_by_key(|r| r.across) else { continue };
            if r.passes.is_empty() {
                continue;
            }
            let total: f64 = r.passes.iter().map(|p| p.1).sum();
            o.push_str(&format!("per-pass cost, {} n = {} ({}, mean of {PROFILE_STEPS} steps): ", b, r.across, r.pass_clock));
            let parts: Vec<String> =
                r.passes.iter().map(|(name, s)| format!("{name} {:.1} %", 100.0 * s / total.max(1e-300))).collect();
            o.push_str(&parts.join(", "));
            o.push_str(&format!("; {:.3} ms/step\n\n", total * 1e3));
        }
    }
    o
}

/// The `dimensions` study's comparison: for each backend and resolution, what the slab
/// costs over the 2-D run (particles, wall time, particle-steps/s) and both errors.
fn dimension_ratios(rows: &[&RunResult]) -> String {
    let mut o = String::from("2-D against the periodic slab, same particles across the column (ratios within this run):\n\n");
    o.push_str("| backend | n | particles slab / 2-D | wall s 2-D | wall s slab | speed-up | particle-steps/s 2-D | slab | error 2-D | error slab |\n");
    o.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    for flat in rows.iter().filter(|r| r.variant == "2d") {
        let Some(slab) = rows.iter().find(|r| r.variant == "slab" && r.backend == flat.backend && r.across == flat.across) else { continue };
        o.push_str(&format!(
            "| {} | {} | {:.1} | {:.2} | {:.2} | {:.1}x | {} | {} | {} | {} |\n",
            flat.backend,
            flat.across,
            slab.fluid_particles as f64 / flat.fluid_particles.max(1) as f64,
            flat.wall_seconds,
            slab.wall_seconds,
            slab.wall_seconds / flat.wall_seconds.max(1e-9),
            sig(flat.particle_steps_per_second, 4),
            sig(slab.particle_steps_per_second, 4),
            sig(flat.error, 4),
            sig(slab.error, 4)
        ));
    }
    o.push('\n');
    o
}

/// The runs as CSV, one row each (passes as `name=seconds` joined by `;`).
pub fn csv(results: &[RunResult]) -> String {
    let mut o = String::from(
        "study,variant,backend,adapter,kernel,smoothing_ratio,cfl,artificial_viscosity,formulation,across,series,spacing,fluid_particles,wall_particles,sim_time,steps,wall_seconds,particle_steps_per_second,bytes_per_particle,readback_share,write_share,error,error_measure,sound_speed,density_error_max,pass_clock,passes\n",
    );
    let q = |s: &str| format!("\"{}\"", s.replace('"', "\"\""));
    for r in results {
        let passes: Vec<String> = r.passes.iter().map(|(n, s)| format!("{n}={s:e}")).collect();
        o.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{:e},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            r.study,
            r.variant,
            r.backend,
            q(&r.adapter),
            r.kernel,
            r.smoothing_ratio,
            r.cfl,
            r.artificial_viscosity,
            r.formulation,
            r.across,
            r.series,
            r.spacing,
            r.fluid_particles,
            r.wall_particles,
            r.sim_time,
            r.steps,
            r.wall_seconds,
            r.particle_steps_per_second,
            r.bytes_per_particle,
            r.readback_share,
            r.write_share,
            r.error,
            q(&r.error_measure),
            r.sound_speed,
            r.density_error_max,
            q(&r.pass_clock),
            q(&passes.join(";"))
        ));
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn convergence_order_of_a_power_law() {
        let pts: Vec<(f64, f64)> = [0.1, 0.05, 0.025].iter().map(|&h: &f64| (h, 3.0 * h.powi(2))).collect();
        assert!((convergence_order(&pts).unwrap() - 2.0).abs() < 1e-12);
        assert!(convergence_order(&pts[..1]).is_none());
    }
}
