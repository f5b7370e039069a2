//! The check report: one JSON value (`--json`), and the text form printed from it, so both
//! always say the same.

use std::io::Write;
use std::path::Path;

use serde_json::{Value, json};

use super::compare::{CurveResult, Sample};
use super::curves::LogCurves;
use super::format::Golden;
use super::{Outcome, scene};
use crate::draw::number::sig;
use crate::{Error, Result};

/// x rounded to `digits` significant digits.
fn float_sig(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let e = x.abs().log10().floor() as i32;
    let scale = 10f64.powi(digits - 1 - e);
    (x * scale).round() / scale
}

/// A finite number as JSON, else `null` (JSON has no infinity).
fn num(x: f64) -> Value {
    if x.is_finite() { json!(x) } else { Value::Null }
}

fn sample_json(s: &Sample) -> Value {
    json!({
        "t": s.t,
        "value": num(s.value),
        "expected": s.expected,
        "deviation": num(s.deviation()),
        "relative_deviation": s.relative().map_or(Value::Null, num),
        "lower": s.lower,
        "upper": s.upper,
        "band_units": num(s.band_units()),
        "interpolated": s.interpolated,
    })
}

fn curve_json(c: &CurveResult) -> Value {
    json!({
        "name": c.name,
        "unit": c.unit,
        "result": if c.pass() { "pass" } else { "fail" },
        "samples": c.samples.len(),
        "interpolated_samples": c.interpolated_count(),
        "outside_samples": c.outside_count(),
        "tolerance": {
            "rtol": c.tolerance.rtol,
            "atol": c.tolerance.atol,
            "time_shift": c.tolerance.time_shift,
        },
        "first_outside": c.first_outside().map_or(Value::Null, sample_json),
        "worst": c.worst().map_or(Value::Null, sample_json),
    })
}

fn diffs_json(d: &[scene::Difference]) -> Value {
    d.iter()
        .map(|x| json!({ "path": x.path, "golden": x.golden, "log": x.log }))
        .collect()
}

/// The report as one JSON value.
pub fn json(golden: &Golden, golden_path: &Path, log: &LogCurves, o: &Outcome) -> Value {
    let m = &golden.made_on;
    json!({
        "result": if o.pass() { "pass" } else { "fail" },
        "log": log.path.display().to_string(),
        "golden": golden_path.display().to_string(),
        "failed_curves": o.failed(),
        "diverged_early": o.diverged_early.as_ref().map_or(Value::Null, |(t, r)| json!({ "t": t, "reason": r })),
        "scene": {
            "name": golden.scene.name,
            "fluid_particles": golden.scene.fluid_particles,
            "boundary_particles": golden.scene.boundary_particles,
            "golden_hash": golden.scene.hash,
            "log_hash": log.run_value("scene_hash"),
            "same_hash": o.scene.same_hash,
            "parameter_differences": diffs_json(&o.scene.parameters),
            "resolved_scene_compared": !o.scene.resolved_missing,
        },
        "golden_made_on": {
            "backend": m.backend, "adapter": m.adapter, "precision": m.precision,
            "powder_version": m.powder_version, "git_commit": m.git_commit, "simulate": m.simulate,
        },
        "log_made_on": {
            "backend": log.run_value("backend"), "adapter": log.run_value("adapter"),
            "precision": log.run_value("precision"), "powder_version": log.run_value("powder_version"),
            "git_commit": log.run_value("git_commit"), "status": log.status(),
        },
        "t_first": golden.t[0],
        "t_last": golden.t[golden.t.len() - 1],
        "golden_samples": golden.t.len(),
        "curves": o.curves.iter().map(curve_json).collect::<Vec<_>>(),
    })
}

fn s<'a>(v: &'a Value, k: &str) -> &'a str {
    v[k].as_str().unwrap_or("")
}

fn f(v: &Value) -> String {
    match v.as_f64() {
        Some(x) => sig(x, 6),
        None => match v {
            Value::Null => "-".into(),
            other => other.to_string(),
        },
    }
}

/// value - expected, as a percentage of |expected| when that is not 0.
fn dev(sample: &Value) -> String {
    match sample["relative_deviation"].as_f64() {
        Some(r) => {
            let p = 100.0 * r;
            let body = sig(float_sig(p.abs(), 3), 6);
            format!("{}{body} %", if p < 0.0 { "-" } else { "+" })
        }
        None => match sample["deviation"].as_f64() {
            Some(d) => format!("{}{}", if d >= 0.0 { "+" } else { "" }, sig(d, 6)),
            None => "-".into(),
        },
    }
}

fn band_units(sample: &Value) -> String {
    match sample["band_units"].as_f64() {
        Some(u) => format!("{:.3}", u.abs()),
        None => "inf".into(),
    }
}

/// The text report.
pub fn text(r: &Value) -> String {
    let mut o = String::new();
    let sc = &r["scene"];
    let gm = &r["golden_made_on"];
    let lm = &r["log_made_on"];
    o.push_str(&format!(
        "check     {} against {}\n",
        s(r, "log"),
        s(r, "golden")
    ));
    let hash = s(sc, "golden_hash").chars().take(12).collect::<String>();
    o.push_str(&format!(
        "scene     {}, {} fluid + {} wall particles, {}\n",
        s(sc, "name"),
        sc["fluid_particles"],
        sc["boundary_particles"],
        if sc["same_hash"].as_bool() == Some(true) {
            format!("same scene hash {hash}")
        } else {
            format!(
                "scene hash {} (golden {hash})",
                s(sc, "log_hash").chars().take(12).collect::<String>()
            )
        }
    ));
    if let Some(d) = sc["parameter_differences"]
        .as_array()
        .filter(|d| !d.is_empty())
    {
        let list: Vec<String> = d
            .iter()
            .map(|x| {
                scene::Difference {
                    path: s(x, "path").into(),
                    golden: x["golden"].clone(),
                    log: x["log"].clone(),
                }
                .describe()
            })
            .collect();
        o.push_str(&format!(
            "          parameters differ from the golden's: {}\n",
            list.join(", ")
        ));
    } else if sc["same_hash"].as_bool() != Some(true) {
        o.push_str("          same parameters; only the output cadence or run length differs\n");
    }
    o.push_str(&format!(
        "golden    {} on {}, {}, powder {} ({})\n",
        s(gm, "backend"),
        s(gm, "adapter"),
        s(gm, "precision"),
        s(gm, "powder_version"),
        s(gm, "git_commit")
    ));
    o.push_str(&format!(
        "log       {} on {}, {}, powder {} ({}), {}\n",
        s(lm, "backend"),
        s(lm, "adapter"),
        s(lm, "precision"),
        s(lm, "powder_version"),
        s(lm, "git_commit"),
        s(lm, "status")
    ));
    o.push_str(&format!(
        "samples   {} golden times, t = {} .. {} s\n",
        r["golden_samples"],
        f(&r["t_first"]),
        f(&r["t_last"])
    ));
    o.push_str(&format!(
        "\n{:<20} {:<6} {:>7}  {:>10}  {:>13}  {:>13}  {:>11}\n",
        "curve", "result", "worst", "at t [s]", "value", "expected", "deviation"
    ));
    let empty = Vec::new();
    let curves = r["curves"].as_array().unwrap_or(&empty);
    for c in curves {
        let w = &c["worst"];
        o.push_str(&format!(
            "{:<20} {:<6} {:>7}  {:>10}  {:>13}  {:>13}  {:>11}\n",
            s(c, "name"),
            if s(c, "result") == "pass" {
                "pass"
            } else {
                "FAIL"
            },
            band_units(w),
            f(&w["t"]),
            f(&w["value"]),
            f(&w["expected"]),
            dev(w)
        ));
    }
    o.push_str(
        "(worst: the largest deviation in units of the band's half-width; above 1 is outside)\n",
    );
    for c in curves.iter().filter(|c| s(c, "result") != "pass") {
        let first = &c["first_outside"];
        let w = &c["worst"];
        let unit = match s(c, "unit") {
            "" | "1" => String::new(),
            u => format!(" {u}"),
        };
        o.push_str(&format!(
            "\nFAIL {}: {} of {} samples outside the band (rtol {}, atol {}{unit}, time shift {} s)\n\
             \x20    first outside at t = {} s: {} vs expected {} (band {} .. {})\n\
             \x20    worst at t = {} s: {} vs expected {} ({}, {}x the band)\n",
            s(c, "name"),
            c["outside_samples"],
            c["samples"],
            f(&c["tolerance"]["rtol"]),
            f(&c["tolerance"]["atol"]),
            f(&c["tolerance"]["time_shift"]),
            f(&first["t"]),
            f(&first["value"]),
            f(&first["expected"]),
            f(&first["lower"]),
            f(&first["upper"]),
            f(&w["t"]),
            f(&w["value"]),
            f(&w["expected"]),
            dev(w),
            band_units(w)
        ));
    }
    if let Some(d) = r["diverged_early"].as_object() {
        o.push_str(&format!(
            "\nFAIL the run diverged at t = {} s, before the golden's last sample: {}\n",
            f(&d["t"]),
            d["reason"].as_str().unwrap_or("")
        ));
    }
    let failed: Vec<&str> = r["failed_curves"]
        .as_array()
        .map(|a| a.iter().filter_map(Value::as_str).collect())
        .unwrap_or_default();
    if s(r, "result") == "pass" {
        o.push_str(&format!(
            "\nresult    pass: all {} curves inside their band\n",
            curves.len()
        ));
    } else if failed.is_empty() {
        o.push_str("\nresult    FAIL: the run diverged before the golden's end\n");
    } else {
        o.push_str(&format!(
            "\nresult    FAIL: {} of {} curves left their band ({})\n",
            failed.len(),
            curves.len(),
            failed.join(", ")
        ));
    }
    o
}

/// The one line on stderr when a check fails.
pub fn failure_line(o: &Outcome) -> String {
    let failed = o.failed();
    let mut line = String::from("check failed: ");
    if !failed.is_empty() {
        line.push_str(&format!(
            "{} left {} band",
            failed.join(", "),
            if failed.len() == 1 { "its" } else { "their" }
        ));
        if let Some((c, s)) = o
            .curves
            .iter()
            .find_map(|c| c.first_outside().map(|s| (c, s)))
        {
            line.push_str(&format!(
                " ({} first at t = {} s: {} vs expected {})",
                c.name,
                sig(s.t, 6),
                sig(s.value, 6),
                sig(s.expected, 6)
            ));
        }
    }
    if let Some((t, reason)) = &o.diverged_early {
        if !failed.is_empty() {
            line.push_str("; ");
        }
        line.push_str(&format!(
            "the run diverged at t = {} s before the golden's end ({reason})",
            sig(*t, 6)
        ));
    }
    line
}

/// Writes to stdout; a closed pipe (`powder check ... | head`) is not an error.
pub fn write_stdout(body: &str) -> Result<()> {
    let mut out = std::io::stdout().lock();
    match out.write_all(body.as_bytes()).and_then(|_| out.flush()) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        Err(e) => Err(Error::Io(format!("cannot write to stdout: {e}"))),
    }
}
