//! `powder replay LOG.mcap`: a recorded run into the Rerun viewer (a running one over gRPC,
//! a spawned one, or an .rrd file), and the live stream of `powder simulate --rerun`.
//!
//! The log is streamed ([`LogReader::stream`]): one chunk and one frame in memory at a
//! time, whatever the log's size. Rerun has no decoder for powder's own frame layout, so the
//! frames are translated here with the SDK (see [`viewer`] for the entities).

pub mod viewer;

use std::ops::ControlFlow;
use std::path::PathBuf;
use std::time::Instant;

use crate::draw::colormap::Range;
use crate::record::{LogMessage, LogReader, METADATA_RUN, Topics};
use crate::record::Field;
use crate::{Error, Result};
use viewer::{Coloring, DEFAULT_URL, Sink, Space, Viewer};

#[derive(clap::Args, Debug)]
#[command(after_help = "Sinks: --connect [URL] streams to a running viewer (start one with `rerun`; \
default URL rerun+http://127.0.0.1:9876/proxy), --spawn starts a viewer (`rerun` from PATH: \
pip install rerun-sdk==0.36.3), --save OUT.rrd writes a file the viewer opens later. Without \
any, --spawn. Timelines sim_time and step; entities particles, boundary, diagnostics/<name>, \
scene, legend; a default layout shows the 3D view beside the main diagnostic plots (for a 2-D log, \
a 2-D view of the x-y plane with y up, particles as Points2D).")]
pub struct ReplayArgs {
    /// Log file (MCAP) written by `powder simulate`.
    pub log: PathBuf,
    /// Stream to a running Rerun viewer over gRPC.
    #[arg(long, value_name = "URL", num_args = 0..=1, default_missing_value = DEFAULT_URL, conflicts_with_all = ["spawn", "save"])]
    pub connect: Option<String>,
    /// Start a Rerun viewer and stream to it (the default).
    #[arg(long, conflicts_with = "save")]
    pub spawn: bool,
    /// Write the recording to an .rrd file instead.
    #[arg(long, value_name = "OUT.rrd")]
    pub save: Option<PathBuf>,
    /// Overwrite the --save file if it exists (without this an existing file is refused).
    #[arg(long)]
    pub force: bool,
    /// Real-time factor: X simulated seconds per wall-clock second, or `max` for as fast as
    /// possible. Default: max with --save, 1 for a viewer.
    #[arg(long, value_name = "X", allow_hyphen_values = true)]
    pub speed: Option<String>,
    /// Replay from this simulation time [s].
    #[arg(long, value_name = "T0", allow_hyphen_values = true)]
    pub from: Option<f64>,
    /// Replay up to this simulation time [s].
    #[arg(long, value_name = "T1", allow_hyphen_values = true)]
    pub to: Option<f64>,
    /// Send every Nth particle frame (diagnostics are all sent).
    #[arg(long, value_name = "N", default_value_t = 1)]
    pub every: u64,
    /// Field that colours the particles (default phi for a mixture, else speed).
    #[arg(long, value_enum)]
    pub color: Option<Field>,
    /// Colour range LO:HI instead of the range over the replayed frames.
    #[arg(long, value_name = "LO:HI", allow_hyphen_values = true)]
    pub range: Option<String>,
}

/// Parses `--speed`: a positive real-time factor, or `max` (`None`: no pacing).
fn parse_speed(s: &str) -> Result<Option<f64>> {
    if s.eq_ignore_ascii_case("max") {
        return Ok(None);
    }
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(Some(x)),
        _ => Err(Error::input(format!(
            "--speed {s}: give a positive real-time factor (1 = real time, 0.1 = ten times slower) or `max`"
        ))),
    }
}

/// What a log says about its run that the viewer needs: spacing, up, mixture or not, and
/// its dimensions (3, or 2 for a scene in the x-y plane).
pub struct RunFacts {
    pub spacing: f64,
    pub up: Option<[f64; 3]>,
    pub mixture: bool,
    pub dimensions: u32,
}

impl RunFacts {
    pub fn of(log: &LogReader) -> RunFacts {
        let resolved = log.resolved_scene();
        let params = resolved.as_ref().map(|r| &r["params"]);
        let dx = params.and_then(|p| p["dx"].as_f64()).or_else(|| {
            log.metadata(METADATA_RUN)?.get("particle_spacing")?.parse::<f64>().ok()
        });
        let up = params.and_then(|p| {
            let a = p["up"].as_array()?;
            Some([a.first()?.as_f64()?, a.get(1)?.as_f64()?, a.get(2)?.as_f64()?])
        });
        let mixture = params.is_some_and(|p| p.get("mixture").is_some_and(|m| !m.is_null()));
        RunFacts { spacing: dx.filter(|d| d.is_finite() && *d > 0.0).unwrap_or(1e-2), up, mixture, dimensions: log.dimensions() }
    }
}

/// `powder replay`.
pub fn run(a: &ReplayArgs) -> Result<()> {
    let sink = match (&a.connect, a.spawn, &a.save) {
        (Some(url), _, _) => Sink::Connect(url.clone()),
        (None, _, Some(p)) => Sink::Save(p.clone()),
        _ => Sink::Spawn,
    };
    let speed = match a.speed.as_deref() {
        Some(s) => parse_speed(s)?,
        None if matches!(sink, Sink::Save(_)) => None,
        None => Some(1.0),
    };
    if a.every == 0 {
        return Err(Error::input("--every 0: give N >= 1 (1 sends every frame)"));
    }
    for (flag, v) in [("--from", a.from), ("--to", a.to)] {
        if let Some(t) = v
            && !t.is_finite()
        {
            return Err(Error::input(format!("{flag} {t}: give a finite time in seconds")));
        }
    }
    let window = match (a.from, a.to) {
        (None, None) => None,
        (f, t) => {
            let (t0, t1) = (f.unwrap_or(0.0), t.unwrap_or(f64::MAX));
            if t1 < t0 {
                return Err(Error::input(format!("--from {t0} --to {t1}: the window must not end before it starts")));
            }
            Some((t0, t1))
        }
    };
    let fixed_range = a.range.as_deref().map(crate::draw::colormap::Range::parse).transpose()?;
    if let Some(p) = &a.save
        && p.extension().and_then(|e| e.to_str()) != Some("rrd")
    {
        return Err(Error::input(format!("--save {}: name the recording OUT.rrd (the viewer opens .rrd files)", p.display())));
    }
    if let Some(p) = &a.save {
        crate::output::claim(p, a.force, "--save", &[&a.log])?;
    }

    let mut log = LogReader::open(&a.log)?;
    log.skip_damaged(true);
    // A viewer that is not there is found out before the colour pre-pass reads the frames.
    if let Sink::Connect(url) = &sink {
        viewer::check_url(url, "--connect")?;
    }
    let run = log.metadata(METADATA_RUN).unwrap_or_default();
    let facts = RunFacts::of(&log);
    let field = a.color.unwrap_or(if facts.mixture { Field::Phi } else { Field::Speed });
    let range = match (fixed_range, field) {
        (Some(r), _) => r,
        (None, Field::Phi) if facts.mixture => Range { lo: 0.0, hi: 1.0 },
        (None, _) => frames_range(&log, field, window, a.every)?.unwrap_or(Range { lo: 0.0, hi: 1.0 }),
    };
    let name = run.get("scene_name").cloned().unwrap_or_else(|| a.log.display().to_string());
    let started = Instant::now();
    let mut v = Viewer::open(
        sink.clone(),
        &viewer::recording_id(&run, &a.log),
        &name,
        facts.spacing,
        Space::of(facts.dimensions, facts.up),
        Coloring { field, range: Some(range) },
        facts.mixture,
    )?;
    let scene_name = run.get("scene_file").cloned();
    let scene_text = scene_name.as_deref().and_then(|n| log.attachment(n)).map(|b| String::from_utf8_lossy(&b).into_owned());
    v.log_scene(&run, scene_name.as_deref().zip(scene_text.as_deref()))?;
    if let Some(dem) = log.terrain()? {
        v.log_terrain(&dem)?;
    }
    if let Some(profile) = log.profile()? {
        v.log_profile(&profile)?;
    }

    let (mut frames, mut samples, mut seen_frames) = (0usize, 0usize, 0u64);
    let mut span: Option<(f64, f64)> = None;
    let mut clock: Option<(f64, Instant)> = None;
    let mut pace = |t: f64| {
        if let Some(x) = speed {
            let (t0, w0) = *clock.get_or_insert((t, Instant::now()));
            let due = std::time::Duration::from_secs_f64(((t - t0) / x).max(0.0));
            if let Some(wait) = due.checked_sub(w0.elapsed()) {
                std::thread::sleep(wait);
            }
        }
    };
    log.stream(Topics::ALL, window, |m| {
        match m {
            LogMessage::Boundary(b) => v.log_boundary(&b)?,
            LogMessage::Diagnostics(d) => {
                pace(d.t);
                v.log_diagnostics(&d)?;
                samples += 1;
                span = Some(span.map_or((d.t, d.t), |(a, _)| (a, d.t)));
            }
            LogMessage::Frame(f) => {
                seen_frames += 1;
                if (seen_frames - 1).is_multiple_of(a.every) {
                    pace(f.t);
                    v.log_frame(&f)?;
                    frames += 1;
                    span = Some(span.map_or((f.t, f.t), |(a, b)| (a, b.max(f.t))));
                }
            }
        }
        Ok(ControlFlow::Continue(()))
    })?;
    v.finish()?;
    let integrity = log.integrity();
    let partial = if integrity.summary {
        String::new()
    } else {
        format!(" (no summary: recovered {} complete chunks, {} of {} bytes)", integrity.complete_chunks, integrity.readable_bytes, integrity.file_bytes)
    };
    for d in log.damaged_chunks() {
        eprintln!("powder: warning: {}: skipped {d}; its frames or samples are missing", a.log.display());
    }
    let (t0, t1) = span.unwrap_or((0.0, 0.0));
    println!(
        "replayed {frames} frames and {samples} diagnostics samples (t = {t0} to {t1} s) of {} to {}, coloured by {} {}..{}, in {:.2} s{partial}",
        a.log.display(),
        sink.describe(),
        field.label(),
        range.lo,
        range.hi,
        started.elapsed().as_secs_f64()
    );
    Ok(())
}

/// The range of `field` over the frames that will be replayed (a first streaming pass).
fn frames_range(log: &LogReader, field: Field, window: Option<(f64, f64)>, every: u64) -> Result<Option<Range>> {
    let mut range: Option<Range> = None;
    let mut k = 0u64;
    log.stream(Topics::FRAMES, window, |m| {
        if let LogMessage::Frame(f) = m {
            k += 1;
            if (k - 1).is_multiple_of(every)
                && let Some(r) = field.range(&f)
            {
                range = Some(range.map_or(r, |q| Range { lo: q.lo.min(r.lo), hi: q.hi.max(r.hi) }));
            }
        }
        Ok(ControlFlow::Continue(()))
    })?;
    Ok(range)
}
