//! Golden diagnostic curves: `powder golden` writes reference curves with tolerance bands
//! from a log, `powder check` tells whether another log stays inside them. This is what a
//! CI job runs to notice that a code or parameter change moved a result.
//!
//! - [`format`]: the golden file (JSON, `schemas/golden.schema.json`).
//! - [`defaults`]: the default band of each diagnostic, and why.
//! - [`curves`]: a log's diagnostics as named curves (public reader API only).
//! - [`scene`]: whether a log's scene is the golden's scene, or a perturbed one.
//! - [`compare`]: the band and the sample-by-sample comparison.
//! - [`report`]: the text and JSON reports; [`plot`]: the `--plot` picture.
//!
//! Exit status (DESIGN.md section 3): 0 every curve inside its band; 1 a curve outside, or
//! the run diverged before the golden's end; 2 unusable input (unreadable log or golden,
//! another scene, a curve the log lacks, a log shorter than the golden).

pub mod compare;
pub mod curves;
pub mod defaults;
pub mod format;
pub mod plot;
pub mod report;
pub mod scene;

use std::path::PathBuf;

use serde_json::Value;

pub use compare::{CurveResult, Sample};
pub use curves::LogCurves;
pub use format::{Curve, Golden, MadeOn, SceneId, Tolerance};

use crate::draw::number::sig;
use crate::{Error, Result};

/// Arguments of `powder golden`.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "Each curve gets a default band sized to hold between the GPU (f32) and \
the CPU reference (f64) and fail on a change of physics; the golden file states each band \
and why (src/check/defaults.rs). A value v at time t passes when |v - g(s)| <= atol + rtol |g(s)| \
for some golden time s within time_shift of t."
)]
pub struct GoldenArgs {
    /// Log (MCAP) of a completed run, e.g. from `powder simulate SCENE -o LOG.mcap`.
    pub log: PathBuf,
    /// Golden file to write (JSON, schemas/golden.schema.json).
    #[arg(short, long, value_name = "GOLDEN.json")]
    pub output: PathBuf,
    /// Overwrite the golden file if it exists (without this an existing file is refused).
    #[arg(long)]
    pub force: bool,
    /// Curves to keep: diagnostic names, comma-separated, or `all`
    /// [default: every diagnostic except step and dt].
    #[arg(long, value_delimiter = ',', value_name = "NAMES")]
    pub curves: Vec<String>,
    /// Relative tolerance of every curve (X) or of one (CURVE=X); repeatable.
    #[arg(long, value_delimiter = ',', value_name = "[CURVE=]X")]
    pub rtol: Vec<String>,
    /// Absolute tolerance of one curve, in its unit (CURVE=X); repeatable.
    #[arg(long, value_delimiter = ',', value_name = "CURVE=X")]
    pub atol: Vec<String>,
    /// Time-shift allowance [s] of every curve (S) or of one (CURVE=S); repeatable.
    #[arg(long, value_delimiter = ',', value_name = "[CURVE=]S")]
    pub time_shift: Vec<String>,
}

/// Arguments of `powder check`.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "Exit status: 0 every curve inside its band; 1 a curve outside (the report \
names it, the first time outside, the worst deviation, value vs expected) or the run diverged \
before the golden's end; 2 unusable input: unreadable log or golden, a golden of another scene \
(name, geometry or particle count differ), a curve the log lacks, a log shorter than the golden. \
Changed parameters (material, numerics) are reported and the curves decide, unless --strict-scene."
)]
pub struct CheckArgs {
    /// Log (MCAP) to check.
    pub log: PathBuf,
    /// Golden file (JSON) written by `powder golden`.
    #[arg(long, short = 'g', value_name = "GOLDEN.json")]
    pub golden: PathBuf,
    /// Print the report as one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also draw every curve against its band into a PNG.
    #[arg(long, value_name = "OUT.png")]
    pub plot: Option<PathBuf>,
    /// Overwrite the --plot image if it exists (without this an existing file is refused).
    #[arg(long)]
    pub force: bool,
    /// Refuse (exit 2) a log whose scene parameters differ from the golden's, instead of
    /// comparing its curves.
    #[arg(long)]
    pub strict_scene: bool,
}

/// One `--rtol`/`--atol`/`--time-shift` item: `X` (every curve) or `CURVE=X`.
fn parse_override(flag: &str, item: &str, per_curve_only: bool) -> Result<(Option<String>, f64)> {
    let (name, num) = match item.split_once('=') {
        Some((n, x)) => (Some(n.trim().to_string()), x.trim()),
        None => (None, item.trim()),
    };
    if per_curve_only && name.is_none() {
        return Err(Error::input(format!(
            "{flag} {item}: give CURVE=VALUE (curves have different units, e.g. {flag} kinetic_energy=1e-6)"
        )));
    }
    let x: f64 = num
        .parse()
        .map_err(|_| Error::input(format!("{flag} {item}: {num:?} is not a number")))?;
    if !(x.is_finite() && x >= 0.0) {
        return Err(Error::input(format!(
            "{flag} {item}: give a finite number >= 0"
        )));
    }
    Ok((name, x))
}

/// Builds a golden from a log's curves (the work of `powder golden`, without file I/O).
pub fn make_golden(log: &LogCurves, args: &GoldenArgs) -> Result<Golden> {
    let shown = log.path.display();
    let status = log.status();
    if status != "completed" {
        let why = match log.reason() {
            "" => String::new(),
            r => format!(": {r}"),
        };
        return Err(Error::Input(format!(
            "{shown}: the run {status}{why}; a golden must come from a completed run"
        )));
    }
    let available = log.names();
    let names: Vec<String> = if args.curves.is_empty() {
        available
            .iter()
            .filter(|n| !defaults::NOT_BY_DEFAULT.contains(n))
            .map(|n| n.to_string())
            .collect()
    } else if args.curves.iter().any(|c| c == "all") {
        available.iter().map(|n| n.to_string()).collect()
    } else {
        let mut v: Vec<String> = Vec::new();
        for c in &args.curves {
            let c = c.trim();
            if !available.contains(&c) {
                return Err(Error::Input(format!(
                    "--curves: {shown} has no diagnostic {c:?}; it has {}",
                    available.join(", ")
                )));
            }
            if !v.iter().any(|x| x == c) {
                v.push(c.to_string());
            }
        }
        v
    };
    let dx: f64 = log
        .run_value("particle_spacing")
        .parse()
        .ok()
        .or_else(|| log.resolved.as_ref()?.pointer("/params/dx")?.as_f64())
        .unwrap_or(0.0);
    let scales = defaults::Scales::of(log, dx);
    // A 2-D run's masses and energies are per metre of depth (older logs: 3-D).
    let dimensions: u32 = log.run_value("dimensions").trim().parse().unwrap_or(3);
    let mut curves: Vec<Curve> = names
        .iter()
        .map(|n| {
            let values = log.get(n).unwrap_or(&[]).to_vec();
            Curve {
                name: n.clone(),
                unit: crate::record::diagnostics::unit(n, dimensions).to_string(),
                tolerance: defaults::tolerance(n, &values, &scales),
                values,
            }
        })
        .collect();

    // Overrides: every-curve values first, then per-curve ones, whatever the order given.
    let mut items: Vec<(&str, Option<String>, f64)> = Vec::new();
    for (flag, list, per_curve_only) in [
        ("--rtol", &args.rtol, false),
        ("--atol", &args.atol, true),
        ("--time-shift", &args.time_shift, false),
    ] {
        for item in list {
            let (name, x) = parse_override(flag, item, per_curve_only)?;
            if let Some(n) = &name
                && !names.contains(n)
            {
                return Err(Error::Input(format!(
                    "{flag} {item}: the golden has no curve {n:?}; it has {}",
                    names.join(", ")
                )));
            }
            items.push((flag, name, x));
        }
    }
    items.sort_by_key(|(_, name, _)| name.is_some());
    for (flag, name, x) in items {
        for c in curves
            .iter_mut()
            .filter(|c| name.as_ref().is_none_or(|n| *n == c.name))
        {
            let tol = &mut c.tolerance;
            match flag {
                "--rtol" => tol.rtol = x,
                "--atol" => tol.atol = x,
                _ => tol.time_shift = x,
            }
            tol.why.push_str(&format!(
                "; {} = {x} from {flag}",
                &flag[2..].replace('-', "_")
            ));
        }
    }

    let resolved = log.resolved.clone().unwrap_or(Value::Null);
    let formulation = resolved
        .pointer("/scene/numerics")
        .cloned()
        .unwrap_or_else(|| Value::Object(Default::default()));
    let file = log.run_value("scene_file");
    let file = std::path::Path::new(file)
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_default();
    let golden = Golden {
        format: format::FORMAT.into(),
        version: format::VERSION,
        scene: SceneId {
            name: log.run_value("scene_name").to_string(),
            file,
            hash: log.run_value("scene_hash").to_string(),
            fluid_particles: log.run_count("fluid_particles"),
            boundary_particles: log.run_count("boundary_particles"),
            particle_spacing: dx,
            formulation,
            resolved,
        },
        made_on: MadeOn {
            backend: log.run_value("backend").into(),
            adapter: log.run_value("adapter").into(),
            driver: log.run_value("driver").into(),
            precision: log.run_value("precision").into(),
            powder_version: log.run_value("powder_version").into(),
            git_commit: log.run_value("git_commit").into(),
            simulate: log.simulate_command(),
        },
        t: log.t.clone(),
        curves,
    };
    golden
        .validate()
        .map_err(|m| Error::Input(format!("{shown}: cannot make a golden: {m}")))?;
    Ok(golden)
}

/// Entry point of `powder golden LOG -o GOLDEN.json`.
pub fn run_golden(args: &GoldenArgs) -> Result<()> {
    crate::output::claim(&args.output, args.force, "-o", &[&args.log])?;
    let log = LogCurves::read(&args.log)?;
    let golden = make_golden(&log, args)?;
    golden.save(&args.output)?;
    let names: Vec<&str> = golden.curves.iter().map(|c| c.name.as_str()).collect();
    report::write_stdout(&format!(
        "powder: golden {} for scene {} ({} fluid particles): {} curves x {} samples, t = {} .. {} s, made on {} ({}): {}\n",
        args.output.display(),
        golden.scene.name,
        golden.scene.fluid_particles,
        golden.curves.len(),
        golden.t.len(),
        sig(golden.t[0], 6),
        sig(golden.t[golden.t.len() - 1], 6),
        golden.made_on.backend,
        golden.made_on.precision,
        names.join(", ")
    ))
}

/// The outcome of a check, before it is printed.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub scene: scene::SceneComparison,
    pub curves: Vec<CurveResult>,
    /// Set when the run diverged before the golden's last sample time: (t, reason).
    pub diverged_early: Option<(f64, String)>,
}

impl Outcome {
    /// True when every curve stayed inside its band and the run covered the golden.
    pub fn pass(&self) -> bool {
        self.diverged_early.is_none() && self.curves.iter().all(CurveResult::pass)
    }

    /// Names of the curves that left their band.
    pub fn failed(&self) -> Vec<&str> {
        self.curves
            .iter()
            .filter(|c| !c.pass())
            .map(|c| c.name.as_str())
            .collect()
    }
}

/// Checks a log's curves against a golden (the work of `powder check`, without output).
/// Unusable input is an [`Error::Input`]; a curve outside its band is not an error here.
pub fn check(
    golden: &Golden,
    golden_path: &std::path::Path,
    log: &LogCurves,
    strict_scene: bool,
) -> Result<Outcome> {
    let lshown = log.path.display();
    let gshown = golden_path.display();
    let sc = scene::compare(&golden.scene, log);
    if !sc.identity.is_empty() {
        let short = |h: &str| h.chars().take(12).collect::<String>();
        return Err(Error::Input(format!(
            "golden {gshown} was made for scene {:?} ({} fluid particles, hash {}), but {lshown} \
             is scene {:?} ({} fluid particles, hash {}): not the same scene ({}); check a log of \
             that scene (made with: {}), or make a golden for this one with `powder golden`",
            golden.scene.name,
            golden.scene.fluid_particles,
            short(&golden.scene.hash),
            log.run_value("scene_name"),
            log.run_count("fluid_particles"),
            short(log.run_value("scene_hash")),
            scene::summarize(&sc.identity, 4),
            if golden.made_on.simulate.is_empty() {
                "unknown"
            } else {
                &golden.made_on.simulate
            },
        )));
    }
    if strict_scene && !sc.parameters.is_empty() {
        return Err(Error::Input(format!(
            "--strict-scene: the scene of {lshown} differs from the golden's ({}); drop \
             --strict-scene to compare the curves anyway",
            scene::summarize(&sc.parameters, 4)
        )));
    }
    let mut columns = Vec::with_capacity(golden.curves.len());
    for c in &golden.curves {
        match log.get(&c.name) {
            Some(v) => columns.push(v),
            None => {
                return Err(Error::Input(format!(
                    "{lshown} has no diagnostic {:?}, which golden {gshown} checks; the log has {} \
                     (a log from another powder version? remake the golden or drop that curve)",
                    c.name,
                    log.names().join(", ")
                )));
            }
        }
    }
    // Coverage: the log must span the golden's times, unless it diverged on the way.
    let (g0, g1) = (golden.t[0], golden.t[golden.t.len() - 1]);
    let (l0, l1) = (log.t[0], log.t[log.t.len() - 1]);
    let covers = |t: f64| compare::log_value(&log.t, &log.t, t).is_some();
    let mut diverged_early = None;
    if !covers(g0) {
        return Err(Error::Input(format!(
            "{lshown} starts at t = {} s, after the golden's first sample at t = {} s",
            sig(l0, 6),
            sig(g0, 6)
        )));
    }
    if !covers(g1) {
        match log.status() {
            "diverged" => diverged_early = Some((l1, log.reason().to_string())),
            status => {
                let how = match status {
                    "completed" => "ends".to_string(),
                    "unfinished" => "was not finished (the run was killed) and ends".to_string(),
                    other => format!("ends ({other})"),
                };
                return Err(Error::Input(format!(
                    "{lshown} {how} at t = {} s, but golden {gshown} goes to t = {} s: run the \
                     scene at least that long (--until {})",
                    sig(l1, 6),
                    sig(g1, 6),
                    sig(g1, 6)
                )));
            }
        }
    }
    let curves = golden
        .curves
        .iter()
        .zip(columns)
        .map(|(c, lv)| {
            compare::compare(
                &c.name,
                &c.unit,
                &c.tolerance,
                &golden.t,
                &c.values,
                &log.t,
                lv,
            )
        })
        .collect();
    Ok(Outcome {
        scene: sc,
        curves,
        diverged_early,
    })
}

/// Entry point of `powder check LOG --golden GOLDEN.json`.
pub fn run_check(args: &CheckArgs) -> Result<()> {
    if let Some(png) = &args.plot {
        crate::output::claim(png, args.force, "--plot", &[&args.log, &args.golden])?;
    }
    let golden = Golden::load(&args.golden)?;
    let log = LogCurves::read(&args.log)?;
    let outcome = check(&golden, &args.golden, &log, args.strict_scene)?;
    let rep = report::json(&golden, &args.golden, &log, &outcome);
    let body = if args.json {
        let mut s = serde_json::to_string_pretty(&rep)
            .map_err(|e| Error::Internal(format!("cannot serialise report: {e}")))?;
        s.push('\n');
        s
    } else {
        report::text(&rep)
    };
    report::write_stdout(&body)?;
    if let Some(png) = &args.plot {
        plot::draw(&golden, &log, &outcome, png)?;
    }
    if outcome.pass() {
        Ok(())
    } else {
        Err(Error::CheckFailed(report::failure_line(&outcome)))
    }
}
