//! `powder inspect LOG.mcap [--json] [--csv FILE]`: what a log holds and how the run went.
//!
//! Reads only the summary, the metadata and attachments index, and the chunks holding
//! `/diagnostics` (never the particle frames), so it is fast on logs of any size. On a log
//! without summary (a killed run) it reports what the linear scan recovered, with a note.

pub mod export;

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde_json::{Value, json};

use crate::record::{ATTACHMENT_RESOLVED_SCENE, LogReader, METADATA_OUTCOME, METADATA_RUN};
use crate::record::Diagnostics;
use crate::record::diagnostics::{columns as diagnostics_columns, unit};
use crate::{Error, Result};

/// `powder inspect` on the command line.
#[derive(clap::Args, Debug)]
pub struct InspectArgs {
    /// Log file (MCAP) written by `powder simulate`.
    pub log: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
    /// Also write every diagnostics sample as CSV to FILE.
    #[arg(long, value_name = "FILE")]
    pub csv: Option<PathBuf>,
    /// Export the particle frame nearest to this time [s] (with --out).
    #[arg(long, value_name = "T", requires = "out", allow_hyphen_values = true)]
    pub frame: Option<f64>,
    /// File for --frame: .csv, .ply, .vtp (ParaView PolyData) or .vtu (UnstructuredGrid).
    #[arg(long, value_name = "FILE", requires = "frame")]
    pub out: Option<PathBuf>,
    /// Overwrite the --csv and --out files if it exists (without this an existing file is refused).
    #[arg(long)]
    pub force: bool,
}

/// Where the largest value of one diagnostic occurred.
fn extreme(diags: &[Diagnostics], f: impl Fn(&Diagnostics) -> f64, largest: bool) -> Value {
    let mut best: Option<&Diagnostics> = None;
    for d in diags {
        let better = match best {
            None => true,
            Some(b) => {
                if largest {
                    f(d) > f(b)
                } else {
                    f(d) < f(b)
                }
            }
        };
        if better {
            best = Some(d);
        }
    }
    match best {
        Some(d) => json!({ "value": f(d), "t": d.t, "step": d.step }),
        None => Value::Null,
    }
}

fn relative(first: f64, last: f64) -> Value {
    if first != 0.0 && first.is_finite() && last.is_finite() {
        json!((last - first) / first.abs())
    } else {
        Value::Null
    }
}

/// Mass and energy drift between the first and last diagnostics sample.
fn drift(diags: &[Diagnostics]) -> Value {
    let (Some(a), Some(b)) = (diags.first(), diags.last()) else {
        return Value::Null;
    };
    // The total energy: kinetic, potential and the fluid's elastic energy.
    let (e0, e1) = (a.total_energy, b.total_energy);
    json!({
        "from_t": a.t,
        "to_t": b.t,
        "mass_first": a.total_mass,
        "mass_last": b.total_mass,
        "mass_relative_change": relative(a.total_mass, b.total_mass),
        "energy_first": e0,
        "energy_last": e1,
        "energy_change": e1 - e0,
        "energy_relative_change": relative(e0, e1),
    })
}

/// A `powder.run` value as a JSON number when it parses as one (particle counts).
fn count(run: &BTreeMap<String, String>, key: &str) -> Value {
    match run.get(key) {
        Some(s) => s
            .parse::<u64>()
            .map(Value::from)
            .unwrap_or_else(|_| Value::from(s.clone())),
        None => Value::Null,
    }
}

/// Builds the report as one JSON value; the text form is printed from it too, so both
/// always say the same. A 2-D log's report has `"dimensions": 2` (a 3-D log's has no such
/// key, so its report is what it was before 2-D scenes existed): its masses, energies and
/// volumes are per metre of depth.
pub fn report(reader: &LogReader, diags: &[Diagnostics]) -> Value {
    let integrity = reader.integrity();
    let run = reader.metadata(METADATA_RUN).unwrap_or_default();
    let outcome = reader.metadata(METADATA_OUTCOME);
    let channels: Vec<Value> = reader
        .channels()
        .iter()
        .map(|c| {
            json!({
                "topic": c.topic,
                "messages": c.message_count,
                "schema": c.schema_name,
                "schema_encoding": c.schema_encoding,
                "message_encoding": c.message_encoding,
            })
        })
        .collect();
    let time_range = reader.time_range();
    let scene_file = run.get("scene_file").cloned().or_else(|| {
        reader
            .attachment_names()
            .into_iter()
            .find(|n| n != ATTACHMENT_RESOLVED_SCENE)
    });
    let note = if integrity.summary {
        Value::Null
    } else {
        let mut s = format!(
            "no usable summary ({}); read by linear scan: {} complete chunks, {} messages, \
             {} of {} bytes",
            integrity
                .no_summary_reason
                .as_deref()
                .unwrap_or("unknown reason"),
            integrity.complete_chunks,
            integrity.messages,
            integrity.readable_bytes,
            integrity.file_bytes
        );
        if let Some(why) = &integrity.stopped {
            s.push_str(&format!("; scan stopped: {why}"));
        }
        Value::from(s)
    };
    let diag_cost = reader.last_read_cost();
    // The largest compression: among the extremes, and what the sound speed bought.
    let density_max = extreme(diags, |d| d.density_error_max, true);
    let mut r = json!({
        "file": reader.path().display().to_string(),
        "bytes": integrity.file_bytes,
        "summary": integrity.summary,
        "note": note,
        "damaged_chunks": reader.damaged_chunks(),
        "recovered": {
            "complete_chunks": integrity.complete_chunks,
            "messages": integrity.messages,
            "readable_bytes": integrity.readable_bytes,
            "stopped": integrity.stopped,
        },
        "channels": channels,
        "time_range": time_range.map(|(a, b)| json!([a, b])),
        "duration": time_range.map(|(a, b)| b - a),
        "scene": {
            "file": scene_file,
            "hash": run.get("scene_hash"),
        },
        "powder_version": run.get("powder_version"),
        "git_commit": run.get("git_commit"),
        "backend": run.get("backend"),
        "backend_choice": run.get("backend_choice"),
        "adapter": run.get("adapter"),
        "driver": run.get("driver"),
        "precision": run.get("precision"),
        "fluid_particles": count(&run, "fluid_particles"),
        "boundary_particles": count(&run, "boundary_particles"),
        "run": run,
        "outcome": outcome,
        "attachments": reader.attachment_names(),
        "diagnostics": {
            "count": diags.len(),
            "first": diags.first(),
            "final": diags.last(),
            "chunks_read": diag_cost.chunks,
            "bytes_read": diag_cost.bytes,
        },
        "extremes": {
            "density_error_max": density_max,
            "density_error_mean": extreme(diags, |d| d.density_error_mean, true),
            "max_speed": extreme(diags, |d| d.max_speed, true),
            "kinetic_energy": extreme(diags, |d| d.kinetic_energy, true),
            "front_position": extreme(diags, |d| d.front_position, true),
            "dt_min": extreme(&diags[diags.len().min(1)..], |d| d.dt, false),
            "dt_max": extreme(diags, |d| d.dt, true),
        },
        "drift": drift(diags),
        "sound_speed": sound_speed(reader, &density_max),
    });
    if reader.dimensions() == 2
        && let Value::Object(m) = &mut r
    {
        m.insert("dimensions".into(), json!(2));
    }
    r
}

/// The run's sound speed and what it bought: c0, the rule that set it (the scene's own
/// value, or `sound_speed_factor` times the expected speed U, which aims at a density
/// variation of about (U/c0)^2), and the largest relative compression the run reached.
fn sound_speed(reader: &LogReader, reached: &Value) -> Value {
    let Some(resolved) = reader.resolved_scene() else { return Value::Null };
    let Some(c0) = resolved["params"]["c0"].as_f64() else { return Value::Null };
    let numerics = &resolved["scene"]["numerics"];
    match numerics["sound_speed_factor"].as_f64().filter(|_| numerics["sound_speed"].is_null()) {
        Some(f) if f > 0.0 => json!({
            "c0": c0,
            "from": "factor",
            "factor": f,
            "speed_scale": c0 / f,
            "aimed_density_error": 1.0 / (f * f),
            "density_error_max": reached,
        }),
        _ => json!({ "c0": c0, "from": "scene", "density_error_max": reached }),
    }
}

/// Formats a number with about six significant digits, %g style.
fn g(v: &Value) -> String {
    match v {
        Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_f64() => {
                if x == 0.0 {
                    "0".into()
                } else {
                    // Trailing zeros of the mantissa carry no information; drop them.
                    let trim = |m: String| {
                        if m.contains('.') {
                            m.trim_end_matches('0').trim_end_matches('.').to_string()
                        } else {
                            m
                        }
                    };
                    let e = x.abs().log10().floor() as i32;
                    if !(-4..6).contains(&e) {
                        let s = format!("{x:.5e}");
                        match s.split_once('e') {
                            Some((m, exp)) => format!("{}e{exp}", trim(m.to_string())),
                            None => s,
                        }
                    } else {
                        trim(format!("{x:.*}", (5 - e).max(0) as usize))
                    }
                }
            }
            _ => n.to_string(),
        },
        Value::Null => "-".into(),
        Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

fn text(r: &Value) -> String {
    let mut o = String::new();
    let s = |v: &Value| g(v);
    o.push_str(&format!(
        "log       {} ({} bytes)\n",
        s(&r["file"]),
        s(&r["bytes"])
    ));
    if !r["note"].is_null() {
        o.push_str(&format!("note      {}\n", s(&r["note"])));
    }
    for d in r["damaged_chunks"].as_array().into_iter().flatten() {
        o.push_str(&format!("damaged   skipped {} (its samples are missing)\n", s(d)));
    }
    o.push_str(&format!(
        "scene     {} (hash {})\n",
        s(&r["scene"]["file"]),
        s(&r["scene"]["hash"])
    ));
    o.push_str(&format!(
        "powder    {} (commit {})\n",
        s(&r["powder_version"]),
        s(&r["git_commit"])
    ));
    o.push_str(&format!(
        "backend   {} on {} (driver {}), precision {}\n",
        s(&r["backend"]),
        s(&r["adapter"]),
        s(&r["driver"]),
        s(&r["precision"])
    ));
    if let Some(choice) = r["backend_choice"].as_str() {
        o.push_str(&format!("          chosen by --backend {choice}\n"));
    }
    o.push_str(&format!(
        "particles {} fluid, {} boundary\n",
        s(&r["fluid_particles"]),
        s(&r["boundary_particles"])
    ));
    let dims = r["dimensions"].as_u64().map_or(3, |d| d as u32);
    if dims == 2 {
        o.push_str("dimensions 2 (x-y plane; masses and energies per metre of depth)\n");
    }
    match &r["time_range"] {
        Value::Array(a) if a.len() == 2 => o.push_str(&format!(
            "time      {} .. {} s (duration {} s)\n",
            g(&a[0]),
            g(&a[1]),
            s(&r["duration"])
        )),
        _ => o.push_str("time      (no messages)\n"),
    }
    let c = &r["sound_speed"];
    if let Some(c0) = c["c0"].as_f64() {
        let reached = c["density_error_max"]["value"].as_f64().map(|e| format!("{} %", crate::draw::number::sig(100.0 * e, 3))).unwrap_or_else(|| "-".into());
        match c["factor"].as_f64() {
            Some(f) => o.push_str(&format!(
                "sound     c0 = {} m/s = {} x the expected speed {} m/s: aims at a density error (U/c0)^2 = {} %; the largest reached {reached}\n",
                crate::draw::number::sig(c0, 4),
                crate::draw::number::sig(f, 4),
                crate::draw::number::sig(c0 / f, 4),
                crate::draw::number::sig(100.0 / (f * f), 3),
            )),
            None => o.push_str(&format!("sound     c0 = {} m/s (the scene's numerics.sound_speed); the largest density error reached {reached}\n", crate::draw::number::sig(c0, 4))),
        }
    }
    match &r["outcome"] {
        Value::Object(m) => {
            let get = |k: &str| m.get(k).map(g).unwrap_or_else(|| "-".into());
            o.push_str(&format!(
                "outcome   {} at step {}, t = {} s{}\n",
                get("status"),
                get("final_step"),
                get("final_time"),
                m.get("reason")
                    .map(g)
                    .filter(|r| !r.is_empty())
                    .map(|r| format!(" ({r})"))
                    .unwrap_or_default()
            ));
            for (k, v) in m {
                if !["status", "final_step", "final_time", "reason"].contains(&k.as_str()) {
                    o.push_str(&format!("          {k} = {}\n", g(v)));
                }
            }
        }
        _ => o.push_str("outcome   (none recorded: the run did not finish)\n"),
    }
    o.push_str("channels\n");
    if let Value::Array(chs) = &r["channels"] {
        let width = chs.iter().map(|c| g(&c["topic"]).chars().count()).max().unwrap_or(0).max(14);
        for c in chs {
            o.push_str(&format!(
                "  {:<width$} {:>8} messages  {} ({}, {})\n",
                g(&c["topic"]),
                g(&c["messages"]),
                g(&c["schema"]),
                g(&c["schema_encoding"]),
                g(&c["message_encoding"])
            ));
        }
    }
    if let Value::Array(atts) = &r["attachments"] {
        let names: Vec<String> = atts.iter().map(g).collect();
        o.push_str(&format!("attach    {}\n", names.join(", ")));
    }
    let d = &r["diagnostics"];
    o.push_str(&format!(
        "diagnostics {} samples (read {} chunks, {} bytes)\n",
        g(&d["count"]),
        g(&d["chunks_read"]),
        g(&d["bytes_read"])
    ));
    if let Value::Object(fin) = &d["final"] {
        o.push_str("final\n");
        for k in diagnostics_columns() {
            if let Some(v) = fin.get(&k) {
                o.push_str(&format!("  {k:<20} {}\n", g(v)));
            }
        }
    }
    if let Value::Object(ex) = &r["extremes"] {
        o.push_str("extremes\n");
        for (k, v) in ex {
            if v.is_null() {
                continue;
            }
            o.push_str(&format!(
                "  {k:<20} {} at t = {} s (step {})\n",
                g(&v["value"]),
                g(&v["t"]),
                g(&v["step"])
            ));
        }
    }
    let dr = &r["drift"];
    if dr.is_object() {
        o.push_str(&format!(
            "drift     mass {} -> {} {}, relative {}\n",
            g(&dr["mass_first"]),
            g(&dr["mass_last"]),
            unit("total_mass", dims),
            g(&dr["mass_relative_change"])
        ));
        o.push_str(&format!(
            "          energy (kinetic + potential) {} -> {} {e}, change {} {e}, relative {}\n",
            g(&dr["energy_first"]),
            g(&dr["energy_last"]),
            g(&dr["energy_change"]),
            g(&dr["energy_relative_change"]),
            e = unit("kinetic_energy", dims)
        ));
    }
    o
}

/// Writes every diagnostics sample as CSV, one row each, header = field names.
pub fn write_csv(path: &Path, diags: &[Diagnostics]) -> Result<()> {
    let err = |e: std::io::Error| Error::Io(format!("cannot write {}: {e}", path.display()));
    // Only the columns the log has (no empty mixture columns for a single-phase run).
    let first = diags.first().and_then(|d| serde_json::to_value(d).ok());
    let cols: Vec<String> = diagnostics_columns()
        .into_iter()
        .filter(|c| first.as_ref().is_none_or(|f| f.get(c).is_some()))
        .collect();
    let mut out = String::new();
    out.push_str(&cols.join(","));
    out.push('\n');
    for d in diags {
        let v = serde_json::to_value(d)
            .map_err(|e| Error::Internal(format!("cannot serialise diagnostics: {e}")))?;
        let row: Vec<String> = cols
            .iter()
            .map(|c| v.get(c).map(|x| x.to_string()).unwrap_or_default())
            .collect();
        out.push_str(&row.join(","));
        out.push('\n');
    }
    let mut f = std::fs::File::create(path).map_err(err)?;
    f.write_all(out.as_bytes()).map_err(err)?;
    f.flush().map_err(err)
}

/// Entry point of `powder inspect`.
/// Exports the particle frame nearest to `t` to `out` (format from its extension) and
/// returns the line that says what was written.
pub fn export_frame(reader: &LogReader, t: f64, out: &Path) -> Result<String> {
    let format = export::Format::of(out)?;
    if !t.is_finite() {
        return Err(Error::input(format!("--frame {t}: give a finite time in seconds")));
    }
    let times = reader.frame_times()?;
    let Some(i) = (0..times.len()).min_by(|&a, &b| (times[a] - t).abs().total_cmp(&(times[b] - t).abs())) else {
        return Err(Error::Input(format!(
            "{}: the log holds no particle frames to export",
            reader.path().display()
        )));
    };
    let frame = reader.frames_between(times[i], times[i])?.into_iter().next().ok_or_else(|| {
        Error::Input(format!("{}: the particle frame at t = {} s could not be read", reader.path().display(), times[i]))
    })?;
    let source = reader.path().display().to_string();
    let dims = reader.dimensions();
    export::write(&frame, out, &source, dims)?;
    let planar = if dims == 2 { "; a 2-D run: z = 0 and vz = 0 for every particle" } else { "" };
    Ok(format!(
        "wrote {} ({format:?}): {} particles of the frame at t = {} s (step {}, nearest to {t} s of {} frames from {} to {} s){planar}",
        out.display(),
        frame.len(),
        frame.t,
        frame.step,
        times.len(),
        times[0],
        times[times.len() - 1]
    ))
}

pub fn run(log: &Path, json: bool, csv: Option<&Path>, frame: Option<(f64, &Path)>, force: bool) -> Result<()> {
    if let Some(p) = csv {
        crate::output::claim(p, force, "--csv", &[log])?;
    }
    if let Some((_, p)) = frame {
        crate::output::claim(p, force, "--out", &[log])?;
    }
    let mut reader = LogReader::open(log)?;
    reader.skip_damaged(true);
    let diags = reader.diagnostics()?;
    let r = report(&reader, &diags);
    let body = if json {
        let mut s = serde_json::to_string_pretty(&r)
            .map_err(|e| Error::Internal(format!("cannot serialise report: {e}")))?;
        s.push('\n');
        s
    } else {
        text(&r)
    };
    // Not println!: a closed pipe (`powder inspect LOG | head`) must not panic.
    let mut stdout = std::io::stdout().lock();
    match stdout
        .write_all(body.as_bytes())
        .and_then(|_| stdout.flush())
    {
        Ok(()) => {}
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => {}
        Err(e) => return Err(Error::Io(format!("cannot write to stdout: {e}"))),
    }
    if let Some(path) = csv {
        write_csv(path, &diags)?;
    }
    if let Some((t, out)) = frame {
        eprintln!("powder: {}", export_frame(&reader, t, out)?);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_match_struct_fields_in_order() {
        let d = Diagnostics {
            step: 1,
            t: 0.5,
            dt: 1e-4,
            total_mass: 2.0,
            density_error_max: 0.01,
            density_error_mean: 0.001,
            kinetic_energy: 3.0,
            potential_energy: -4.0,
            internal_energy: 0.5,
            total_energy: -0.5,
            max_speed: 1.5,
            front_position: 0.25,
            snow_mass: Some(1.0),
            air_mass: Some(0.5),
            mixing_volume: Some(0.1),
            core_front: Some(0.2),
            cloud_front: Some(0.3),
            cloud_height: Some(0.05),
            phi_min: Some(0.0),
            phi_max: Some(1.0),
        };
        // serde_json writes struct fields in declaration order.
        let text = serde_json::to_string(&d).unwrap();
        let mut keys = Vec::new();
        let mut rest = text.as_str();
        while let Some(i) = rest.find("\":") {
            let before = &rest[..i];
            let k = &before[before.rfind('"').unwrap() + 1..];
            keys.push(k.to_string());
            rest = &rest[i + 2..];
        }
        assert_eq!(keys, diagnostics_columns());
    }

    #[test]
    fn g_formats() {
        assert_eq!(g(&json!(0.0)), "0");
        assert_eq!(g(&json!(3.25159265)), "3.25159");
        assert_eq!(g(&json!(1.0e-7)), "1e-7");
        assert_eq!(g(&json!(-2.5e8)), "-2.5e8");
        assert_eq!(g(&json!(0.04)), "0.04");
        assert_eq!(g(&json!(120.0)), "120");
        assert_eq!(g(&json!(12)), "12");
    }
}
