//! The run loop shared by both backends: advance to each sample time, record diagnostics
//! and frames, guard against divergence, honour SIGINT. Time is kept here in f64; backends
//! clip their last step so every sample lands exactly on its time.

use crate::solver::{Backend, Failure, FailureCause};
use crate::record::Diagnostics;
use crate::record::{LogWriter, ParticleFrame};
use crate::scene::Resolved;
use crate::{Error, Result};
use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};

/// Largest number of steps submitted between two looks at the clock: bounds how late a
/// divergence or SIGINT is noticed, while keeping a GPU busy.
pub const MAX_BATCH: u32 = 64;

/// Progress reports from the loop (the CLI draws a bar from them).
pub trait Progress {
    fn update(&self, t: f64, step: u64, dt: f64);
}

/// Nothing to show.
pub struct NoProgress;
impl Progress for NoProgress {
    fn update(&self, _: f64, _: u64, _: f64) {}
}

/// Something besides the log that sees every record as it is written: the live viewer of
/// `simulate --rerun`. It cannot fail the run (the log is the product); it keeps its own
/// errors and reports them when the run is over.
pub trait Tap {
    fn boundary(&mut self, frame: &ParticleFrame);
    fn diagnostics(&mut self, d: &Diagnostics);
    fn frame(&mut self, frame: &ParticleFrame);
}

/// No tap.
pub struct NoTap;
impl Tap for NoTap {
    fn boundary(&mut self, _: &ParticleFrame) {}
    fn diagnostics(&mut self, _: &Diagnostics) {}
    fn frame(&mut self, _: &ParticleFrame) {}
}

/// How a run ended.
#[derive(Clone, Debug)]
pub struct RunSummary {
    pub steps: u64,
    pub t: f64,
    pub samples: usize,
    pub frames: usize,
    /// Wall-clock seconds in reductions and frame readbacks (on a GPU this includes waiting
    /// for the steps queued before them to finish).
    pub readback_seconds: f64,
    /// Wall-clock seconds encoding, compressing and writing the log.
    pub write_seconds: f64,
}

/// Sample times: the union of the diagnostics and frame grids up to `end`, each exactly
/// representable as k * interval so two runs agree on them.
pub fn sample_times(end: f64, diag_every: f64, frame_every: f64) -> Vec<(f64, bool)> {
    let mut times: Vec<(f64, bool)> = Vec::new();
    let n_diag = (end / diag_every * (1.0 + 1e-12)).floor() as u64;
    let n_frame = (end / frame_every * (1.0 + 1e-12)).floor() as u64;
    for k in 1..=n_diag {
        times.push((k as f64 * diag_every, false));
    }
    for k in 1..=n_frame {
        times.push((k as f64 * frame_every, true));
    }
    times.push((end, true));
    times.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut merged: Vec<(f64, bool)> = Vec::new();
    for (t, frame) in times {
        match merged.last_mut() {
            Some(last) if (t - last.0).abs() <= 1e-9 * end => last.1 |= frame,
            _ => merged.push((t, frame)),
        }
    }
    merged
}

/// Runs `backend` through the resolved scene, writing into `log`. The log is finished in
/// every case (completed, diverged, interrupted).
pub fn run(
    backend: &mut dyn Backend,
    res: &Resolved,
    log: LogWriter,
    progress: &dyn Progress,
    interrupt: &AtomicBool,
) -> Result<RunSummary> {
    run_with_tap(backend, res, log, progress, interrupt, &mut NoTap)
}

/// [`run`], also handing every record to `tap` after it is in the log.
pub fn run_with_tap(
    backend: &mut dyn Backend,
    res: &Resolved,
    mut log: LogWriter,
    progress: &dyn Progress,
    interrupt: &AtomicBool,
    tap: &mut dyn Tap,
) -> Result<RunSummary> {
    let mut reached = (0u64, 0.0f64);
    let result = run_inner(backend, res, &mut log, progress, interrupt, &mut reached, tap);
    let mut outcome = BTreeMap::new();
    let (status, reason) = match &result {
        Ok(_) => ("completed", String::new()),
        Err(Error::Diverged(m)) => ("diverged", m.clone()),
        Err(Error::Interrupted(signal)) => ("interrupted", crate::error::signal_name(*signal).to_string()),
        Err(e) => ("failed", e.to_string()),
    };
    outcome.insert("status".to_string(), status.to_string());
    outcome.insert("reason".to_string(), reason);
    let (steps, t) = reached;
    outcome.insert("final_step".to_string(), steps.to_string());
    outcome.insert("final_time".to_string(), format!("{t}"));
    // A failure to finish the log outranks the run's own result only when it succeeded.
    let fin = log.write_outcome(&outcome).and_then(|_| log.finish());
    match (result, fin) {
        (Ok(s), Ok(())) => Ok(s),
        (Ok(_), Err(e)) => Err(e),
        // A write that failed mid-run (disk full, file size limit): say where the run stopped
        // and that what was written before is still there.
        (Err(Error::Io(m)), _) => Err(Error::Io(format!(
            "{m}; the run stopped at step {steps} (t = {t} s) and the log keeps every chunk completed before (powder inspect reads it)"
        ))),
        (Err(e), _) => Err(e),
    }
}

fn run_inner(
    backend: &mut dyn Backend,
    res: &Resolved,
    log: &mut LogWriter,
    progress: &dyn Progress,
    interrupt: &AtomicBool,
    reached: &mut (u64, f64),
    tap: &mut dyn Tap,
) -> Result<RunSummary> {
    let params = &res.params;
    let n = backend.fluid_count();
    let boundary = backend.boundary()?;
    log.write_boundary(&boundary)?;
    tap.boundary(&boundary);
    let mut t = 0.0;
    let mut step: u64 = 0;
    let mut last_dt = 0.0;
    let mut summary = RunSummary { steps: 0, t: 0.0, samples: 0, frames: 0, readback_seconds: 0.0, write_seconds: 0.0 };
    let record = |backend: &mut dyn Backend, log: &mut LogWriter, tap: &mut dyn Tap, t: f64, step: u64, dt: f64, frame: bool, summary: &mut RunSummary| -> Result<()> {
        let clock = std::time::Instant::now();
        let r = backend.reduce()?;
        let d = r.diagnostics(params, n, step, t, dt);
        if let Some((id, cause)) = r.bad {
            return Err(diverged(res, step, t, Failure { particle: id, cause, steps_before: 0 }, &r));
        }
        check_finite(&d, step)?;
        let read = clock.elapsed().as_secs_f64();
        log.write_diagnostics(&d)?;
        let mut write = clock.elapsed().as_secs_f64() - read;
        tap.diagnostics(&d);
        summary.samples += 1;
        summary.readback_seconds += read;
        if frame {
            let clock = std::time::Instant::now();
            let f = backend.frame(t, step)?;
            summary.readback_seconds += clock.elapsed().as_secs_f64();
            let clock = std::time::Instant::now();
            log.write_frame(&f)?;
            write += clock.elapsed().as_secs_f64();
            tap.frame(&f);
            summary.frames += 1;
        }
        summary.write_seconds += write;
        Ok(())
    };
    record(backend, log, tap, 0.0, 0, 0.0, true, &mut summary)?;
    for (target, frame) in sample_times(res.end_time, res.diagnostics_every, res.frame_every) {
        while t < target {
            if interrupt.load(Ordering::SeqCst) {
                return Err(Error::Interrupted(super::signals::received()));
            }
            let remaining = target - t;
            let guess = if last_dt > 0.0 { (remaining / last_dt).ceil() as u32 } else { 1 };
            let adv = backend.advance(t, remaining, guess.clamp(1, MAX_BATCH))?;
            step += adv.steps as u64;
            t += adv.elapsed;
            if adv.last_dt > 0.0 {
                last_dt = adv.last_dt;
            }
            if let Some(f) = adv.failure {
                let r = backend.reduce()?;
                return Err(diverged(res, step, t, f, &r));
            }
            // The step that reached the target was clipped to it: snap away rounding.
            if adv.reached || adv.steps == 0 {
                t = target;
            }
            *reached = (step, t);
            progress.update(t, step, last_dt);
        }
        record(backend, log, tap, t, step, last_dt, frame, &mut summary)?;
    }
    summary.steps = step;
    summary.t = t;
    Ok(summary)
}

fn check_finite(d: &Diagnostics, step: u64) -> Result<()> {
    let v = serde_json::to_value(d).map_err(|e| Error::Internal(e.to_string()))?;
    if let Some(map) = v.as_object() {
        for (k, x) in map {
            if x.is_null() || x.as_f64().is_some_and(|f| !f.is_finite()) {
                return Err(Error::Diverged(format!("diverged at step {step}: diagnostic {k} is not finite")));
            }
        }
    }
    Ok(())
}

fn diverged(res: &Resolved, step: u64, t: f64, f: Failure, r: &crate::solver::Reduction) -> Error {
    let p = &res.params;
    let what = match f.cause {
        FailureCause::NonFinite => "has a NaN or infinite position, velocity or acceleration".to_string(),
        FailureCause::TooFast => format!(
            "moves faster than the limit {:.3} m/s (numerics.max_speed, default the {}sound speed); fastest speed {:.3} m/s",
            p.max_speed,
            if p.max_speed_scales { "heaviest phase's, scaled by sqrt(rho0/rho) for lighter particles: the particle's own " } else { "" },
            r.speed_max
        ),
        FailureCause::LeftDomain => "passed through a wall and left the domain".to_string(),
    };
    // What to change is the formulation's own step and pressure settings.
    let advice = match &p.dfsph {
        Some(d) => format!(
            "Try a smaller numerics.dfsph.cfl (now {}), a smaller numerics.dfsph.density_error (now {:e}), more numerics.dfsph.max_iterations (now {}) or, at a resolution finer than about 40 particles over the fluid's depth, where the solve does not yet hold a tank at rest, the weakly compressible default (numerics.formulation = \"powder\")",
            d.cfl, d.density_error, d.max_iterations
        ),
        None => format!(
            "Try a smaller numerics.cfl (now {}), a larger numerics.sound_speed_factor, or some numerics.artificial_viscosity",
            p.cfl
        ),
    };
    Error::Diverged(format!(
        "diverged at step {step} (t = {t:.6} s): particle {} {what}; the log holds every sample before it. {advice}",
        f.particle
    ))
}
