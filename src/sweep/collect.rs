//! `powder sweep collect DIR`: one table of every member (its values, state, final and
//! largest diagnostics, runout), and for terrain sweeps the probability maps: per cell of
//! the DEM the fraction of completed members whose peak pressure (or peak flow thickness)
//! exceeds each threshold, as the DEM's own ESRI grid and a PNG; and the runout against
//! each varied numeric key.

use std::path::{Path, PathBuf};

use plotters::prelude::*;
use serde_json::{Map, Value, json};

use super::state::{self, State};
use super::study::Study;
use crate::draw::chart::{self, LinearAxis};
use crate::draw::number::sig;
use crate::record::LogReader;
use crate::{Error, Result};

pub const DIR: &str = "collect";

/// What collect wrote.
pub struct Collected {
    pub table_csv: PathBuf,
    pub table_json: PathBuf,
    pub maps: Vec<PathBuf>,
    pub plots: Vec<PathBuf>,
    pub done: usize,
    pub members: usize,
}

/// One member's row.
struct Row {
    state: State,
    record: Map<String, Value>,
}

pub fn collect(study: &Study) -> Result<Collected> {
    let out = study.dir.join(DIR);
    std::fs::create_dir_all(&out).map_err(|e| Error::Io(format!("{}: {e}", out.display())))?;
    let m = &study.manifest;
    let mut rows = Vec::new();
    let mut peaks: Vec<(crate::peaks::Peaks, Option<crate::peaks::Peaks>)> = Vec::new();
    for member in &m.members {
        let state = state::of(study, member);
        let mut record = Map::new();
        record.insert("index".into(), json!(member.index));
        record.insert("name".into(), json!(member.name));
        for k in &m.keys {
            record.insert(k.clone(), member.values.get(k).cloned().unwrap_or(Value::Null));
        }
        record.insert("state".into(), json!(state.word()));
        record.insert("reason".into(), json!(state.reason().unwrap_or("")));
        let log_path = study.dir.join(member.log());
        if log_path.exists() && state != State::Running {
            if let Ok(mut reader) = LogReader::open(&log_path) {
                reader.skip_damaged(true);
                facts(&reader, &mut record)?;
                if matches!(state, State::Done | State::Outputs) && member.terrain_grid {
                    let p = crate::peaks::compute(&reader)?;
                    if let Some(path) = m.peaks.path.as_deref() {
                        let path = crate::peaks::runout::Path::parse(path).map_err(|e| Error::input(format!("peaks.path: {e}")))?;
                        let width = m.peaks.width.unwrap_or(10.0 * p.0.pressure.cellsize);
                        let threshold = m.peaks.threshold.unwrap_or(1000.0);
                        let r = crate::peaks::runout::runout(&p.0.pressure, &path, width, threshold);
                        record.insert("runout".into(), json!(r.map(|r| r.s)));
                    }
                    peaks.push(p);
                }
            }
        }
        rows.push(Row { state, record });
    }
    let done = rows.iter().filter(|r| matches!(r.state, State::Done | State::Outputs)).count();

    // The table: every row has every column (blank where a member has no value): the
    // member, its values and state first, then the facts of its log in name order.
    let mut columns: Vec<String> = ["index", "name"].iter().map(|c| c.to_string()).chain(m.keys.iter().cloned()).collect();
    columns.extend(["state", "reason", "steps", "t_final", "runout"].iter().map(|c| c.to_string()));
    let mut rest: Vec<String> = rows.iter().flat_map(|r| r.record.keys().cloned()).filter(|k| !columns.contains(k)).collect();
    rest.sort();
    rest.dedup();
    if !rows.iter().any(|r| r.record.contains_key("runout")) {
        columns.retain(|c| c != "runout");
    }
    columns.extend(rest);
    let mut csv = columns.join(",") + "\n";
    for r in &rows {
        let cells: Vec<String> = columns.iter().map(|c| cell(r.record.get(c))).collect();
        csv.push_str(&cells.join(","));
        csv.push('\n');
    }
    let table_csv = out.join("members.csv");
    write(&table_csv, csv.as_bytes())?;
    let json_rows: Vec<Value> = rows.iter().map(|r| Value::Object(r.record.clone())).collect();
    let table_json = out.join("members.json");
    let text = serde_json::to_string_pretty(&json!({ "sweep": m.sweep, "keys": m.keys, "members": json_rows }))
        .map_err(|e| Error::Internal(e.to_string()))?;
    write(&table_json, (text + "\n").as_bytes())?;

    let mut maps = Vec::new();
    if !peaks.is_empty() {
        let n = peaks.len() as f64;
        let layers: Vec<(&str, Vec<&crate::peaks::Peaks>)> = {
            let mut l = vec![("core", peaks.iter().map(|p| &p.0).collect::<Vec<_>>())];
            if peaks.iter().all(|p| p.1.is_some()) {
                l.push(("cloud", peaks.iter().filter_map(|p| p.1.as_ref()).collect()));
            }
            l
        };
        for (layer, fields) in &layers {
            for (key, what, unit, thresholds) in [("ppr", "peak pressure", "Pa", &m.maps.pressure), ("pft", "peak flow thickness", "m", &m.maps.thickness)] {
                for &t in thresholds {
                    fn pick<'a>(p: &'a crate::peaks::Peaks, key: &str) -> &'a crate::peaks::raster::Raster {
                        if key == "ppr" { &p.pressure } else { &p.thickness }
                    }
                    let mut prob = pick(fields[0], key).clone();
                    for (c, v) in prob.values.iter_mut().enumerate() {
                        *v = fields.iter().filter(|p| pick(p, key).values[c] > t).count() as f64 / n;
                    }
                    let stem = format!("probability_{layer}_{key}_{}", sig(t, 6));
                    let asc = out.join(format!("{stem}.asc"));
                    write(&asc, prob.to_asc().as_bytes())?;
                    let png = asc.with_extension("png");
                    prob.draw_png_over(&format!("P({layer} {what} > {} {unit}), {} members", sig(t, 6), peaks.len()), "", 1.0, &png)?;
                    maps.push(asc);
                    maps.push(png);
                }
            }
        }
    }

    // The runout (AIMEC where a path is given, else the front's farthest position) against
    // each varied numeric key.
    let mut plots = Vec::new();
    let runout_key = if rows.iter().any(|r| r.record.get("runout").is_some_and(|v| v.is_number())) { "runout" } else { "max_front_position" };
    for k in &m.keys {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|r| Some((r.record.get(k)?.as_f64()?, r.record.get(runout_key)?.as_f64()?)))
            .collect();
        if pts.is_empty() {
            continue;
        }
        let path = out.join(format!("runout_vs_{}.png", k.replace(['[', ']'], "").replace('.', "-")));
        scatter(&pts, k, if runout_key == "runout" { "runout along the path [m]" } else { "farthest front position [m]" }, &path)?;
        plots.push(path);
    }
    Ok(Collected { table_csv, table_json, maps, plots, done, members: rows.len() })
}

/// The log's facts: steps, final time, and for every diagnostic its final and largest value.
fn facts(reader: &LogReader, record: &mut Map<String, Value>) -> Result<()> {
    let diags = reader.diagnostics()?;
    let Some(last) = diags.last() else { return Ok(()) };
    record.insert("steps".into(), json!(last.step));
    record.insert("t_final".into(), json!(last.t));
    let rows: Vec<Map<String, Value>> =
        diags.iter().filter_map(|d| serde_json::to_value(d).ok()).filter_map(|v| v.as_object().cloned()).collect();
    let Some(final_row) = rows.last() else { return Ok(()) };
    for (k, v) in final_row {
        if matches!(k.as_str(), "step" | "t") || !v.is_number() {
            continue;
        }
        record.insert(format!("final_{k}"), v.clone());
        let max = rows.iter().filter_map(|r| r.get(k)?.as_f64()).fold(f64::NEG_INFINITY, f64::max);
        record.insert(format!("max_{k}"), json!(max));
    }
    Ok(())
}

fn cell(v: Option<&Value>) -> String {
    match v {
        None | Some(Value::Null) => String::new(),
        Some(Value::String(s)) if s.contains([',', '"', '\n']) => format!("\"{}\"", s.replace('"', "\"\"")),
        Some(Value::String(s)) => s.clone(),
        Some(Value::Number(n)) => n.as_f64().map_or_else(|| n.to_string(), |f| if n.is_f64() { format!("{f:e}") } else { n.to_string() }),
        Some(other) => format!("\"{}\"", other.to_string().replace('"', "\"\"")),
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    std::fs::write(path, bytes).map_err(|e| Error::Io(format!("cannot write {}: {e}", path.display())))
}

/// A scatter plot of (key value, runout), one marker per completed member.
fn scatter(pts: &[(f64, f64)], x_name: &str, y_name: &str, path: &Path) -> Result<()> {
    let span = |vals: Vec<f64>| {
        let (lo, hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        let pad = if hi > lo { 0.08 * (hi - lo) } else { 0.1 * lo.abs().max(1e-9) };
        LinearAxis::new(lo - pad, hi + pad, 6)
    };
    let (x, y) = (span(pts.iter().map(|p| p.0).collect()), span(pts.iter().map(|p| p.1).collect()));
    let ink = RGBColor(20, 20, 20);
    let canvas = chart::paint(720, 480, "the runout plot", |root| {
        let mut c = ChartBuilder::on(root)
            .caption(format!("runout against {x_name}"), chart::text(20.0, ink))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(72)
            .build_cartesian_2d(x.clone(), y.clone())?;
        c.configure_mesh()
            .x_label_formatter(&|v| x.label(v))
            .y_label_formatter(&|v| y.label(v))
            .x_desc(x_name)
            .y_desc(y_name)
            .label_style(chart::text(13.0, ink))
            .axis_desc_style(chart::text(13.0, RGBColor(110, 110, 110)))
            .draw()?;
        c.draw_series(pts.iter().map(|&p| Circle::new(p, 5, RGBColor(30, 80, 200).filled())))?;
        Ok(())
    })?;
    canvas.save(path)
}
