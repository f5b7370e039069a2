//! The golden file: reference diagnostic curves of one run, each with its tolerance band.
//! JSON, schema `schemas/golden.schema.json` (a unit test keeps the two in step).
//!
//! A golden is meant to be read and reviewed like code: curves are in a fixed order, every
//! value is written with enough digits to read back bit for bit, and each tolerance says
//! why it is what it is.

use std::path::Path;

use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::{Error, Result};

/// Value of the `format` field.
pub const FORMAT: &str = "powder.golden";
/// The format version this powder writes and reads.
pub const VERSION: u32 = 1;
/// JSON Schema (draft 2020-12) of a golden file.
pub const GOLDEN_SCHEMA_JSON: &str = include_str!("../../schemas/golden.schema.json");

/// One golden file.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Golden {
    /// Always [`FORMAT`].
    pub format: String,
    /// Always [`VERSION`] for files this powder writes.
    pub version: u32,
    /// Which scene the curves belong to; `check` refuses a log of another scene.
    pub scene: SceneId,
    /// The run the golden was made from (backend, adapter, binary), for the report.
    pub made_on: MadeOn,
    /// Sample times [s], strictly increasing; every curve has one value per time.
    pub t: Vec<f64>,
    /// The curves, in diagnostics order.
    pub curves: Vec<Curve>,
}

/// Identity of the scene a golden was made for.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SceneId {
    /// The scene's `name`.
    pub name: String,
    /// The scene file as given to `simulate` (file name only).
    pub file: String,
    /// SHA-256 of the resolved scene JSON (`powder.run` metadata `scene_hash`). It covers
    /// `output.end_time` too, so a longer run of the same scene has another hash.
    pub hash: String,
    /// Fluid particle count.
    pub fluid_particles: u64,
    /// Wall (boundary) particle count.
    pub boundary_particles: u64,
    /// Particle spacing dx [m].
    pub particle_spacing: f64,
    /// The numerical formulation: the resolved scene's `numerics` table (kernel, equation
    /// of state, viscosity model, ...), `{}` when the log has no resolved scene.
    pub formulation: Value,
    /// The whole resolved scene (`resolved_scene.json` attachment), `null` when the log has
    /// none. `check` diffs it against the log's to say what changed.
    pub resolved: Value,
}

/// Where the golden's run came from.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MadeOn {
    /// `gpu` or `cpu`.
    pub backend: String,
    /// Adapter name, e.g. `llvmpipe (LLVM 15.0.6, 256 bits) [Vulkan, Cpu]`.
    pub adapter: String,
    /// Driver name and version.
    pub driver: String,
    /// `f32` (GPU) or `f64` (CPU reference).
    pub precision: String,
    /// powder version of the binary that wrote the log.
    pub powder_version: String,
    /// Git commit of that binary.
    pub git_commit: String,
    /// The simulate command that made the log, without its output path, so the same run
    /// can be made again: `powder simulate SCENE [options]`.
    pub simulate: String,
}

/// One reference curve.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Curve {
    /// Diagnostic name, a field of the `/diagnostics` messages, e.g. `kinetic_energy`.
    pub name: String,
    /// SI unit (`1` for dimensionless, empty when unknown).
    pub unit: String,
    /// The band a checked curve must stay in.
    pub tolerance: Tolerance,
    /// One value per entry of [`Golden::t`].
    pub values: Vec<f64>,
}

/// The tolerance band of one curve. A checked value v at time t passes when some golden
/// time s with |s - t| <= `time_shift` has |v - g(s)| <= `atol` + `rtol` |g(s)|, g being the
/// golden curve (linear between samples). With `time_shift` 0 that is numpy's `isclose`.
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Tolerance {
    /// Relative tolerance, a fraction of |expected|.
    pub rtol: f64,
    /// Absolute tolerance, in the curve's unit.
    pub atol: f64,
    /// Time-shift allowance [s]: how far in time the curve may lead or lag the golden.
    pub time_shift: f64,
    /// Why these numbers (free text; `powder golden` writes the basis of its defaults).
    #[serde(default)]
    pub why: String,
}

impl Tolerance {
    /// Half-width of the band around an expected value `g` (before any time shift).
    pub fn width(&self, g: f64) -> f64 {
        self.atol + self.rtol * g.abs()
    }
}

impl Golden {
    /// Reads and validates a golden file. Anything unusable is an [`Error::Input`] that
    /// names the file and the problem.
    pub fn load(path: &Path) -> Result<Golden> {
        let shown = path.display();
        let text = std::fs::read_to_string(path)
            .map_err(|e| Error::Input(format!("cannot read golden {shown}: {e}")))?;
        let value: Value = serde_json::from_str(&text)
            .map_err(|e| Error::Input(format!("golden {shown} is not JSON: {e}")))?;
        match (
            value.get("format").and_then(Value::as_str),
            value.get("version").and_then(Value::as_u64),
        ) {
            (Some(FORMAT), Some(v)) if v == u64::from(VERSION) => {}
            (Some(FORMAT), Some(v)) => {
                return Err(Error::Input(format!(
                    "golden {shown} is format version {v}; this powder reads version {VERSION} \
                     (remake it with `powder golden`)"
                )));
            }
            _ => {
                return Err(Error::Input(format!(
                    "{shown} is not a powder golden file (no \"format\": \"{FORMAT}\"); make one \
                     with `powder golden LOG -o GOLDEN.json`"
                )));
            }
        }
        let golden: Golden = serde_json::from_value(value).map_err(|e| {
            Error::Input(format!(
                "golden {shown} does not match schemas/golden.schema.json: {e}"
            ))
        })?;
        golden
            .validate()
            .map_err(|m| Error::Input(format!("golden {shown}: {m}")))?;
        Ok(golden)
    }

    /// The checks JSON Schema cannot express (equal lengths, increasing times).
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.t.is_empty() {
            return Err("it has no sample times".into());
        }
        if let Some(i) = self.t.iter().position(|t| !t.is_finite()) {
            return Err(format!("t[{i}] is not a finite number"));
        }
        if let Some(i) = self.t.windows(2).position(|w| w[1] <= w[0]) {
            return Err(format!(
                "sample times must increase: t[{}] = {} follows t[{i}] = {}",
                i + 1,
                self.t[i + 1],
                self.t[i]
            ));
        }
        if self.curves.is_empty() {
            return Err("it has no curves".into());
        }
        for (k, c) in self.curves.iter().enumerate() {
            if self.curves[..k].iter().any(|d| d.name == c.name) {
                return Err(format!("curve {} appears twice", c.name));
            }
            if c.values.len() != self.t.len() {
                return Err(format!(
                    "curve {} has {} values for {} sample times",
                    c.name,
                    c.values.len(),
                    self.t.len()
                ));
            }
            if let Some(i) = c.values.iter().position(|v| !v.is_finite()) {
                return Err(format!("curve {} value {i} is not a finite number", c.name));
            }
            let tol = &c.tolerance;
            for (what, x) in [
                ("rtol", tol.rtol),
                ("atol", tol.atol),
                ("time_shift", tol.time_shift),
            ] {
                if !(x.is_finite() && x >= 0.0) {
                    return Err(format!(
                        "curve {} has {what} = {x}; tolerances are finite and >= 0",
                        c.name
                    ));
                }
            }
        }
        Ok(())
    }

    /// Writes the golden as pretty JSON (one value per line, so a regenerated golden
    /// shows in a diff exactly which samples moved). Written to a temporary file first and
    /// renamed, so an interrupted write never leaves half a golden.
    pub fn save(&self, path: &Path) -> Result<()> {
        let mut text = serde_json::to_string_pretty(self)
            .map_err(|e| Error::Internal(format!("cannot serialise golden: {e}")))?;
        text.push('\n');
        let shown = path.display();
        let fail = |e: std::io::Error| Error::Io(format!("cannot write golden {shown}: {e}"));
        if std::fs::metadata(path).is_ok_and(|m| !m.is_file()) {
            // A device or pipe: nothing to replace atomically.
            return std::fs::write(path, text.as_bytes()).map_err(fail);
        }
        let tmp = path.with_extension("json.partial");
        std::fs::write(&tmp, text.as_bytes()).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            fail(e)
        })?;
        std::fs::rename(&tmp, path).map_err(|e| {
            let _ = std::fs::remove_file(&tmp);
            Error::Io(format!("cannot write golden {shown}: {e}"))
        })
    }

    /// The curve called `name`.
    pub fn curve(&self, name: &str) -> Option<&Curve> {
        self.curves.iter().find(|c| c.name == name)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Golden {
        Golden {
            format: FORMAT.into(),
            version: VERSION,
            scene: SceneId {
                name: "s".into(),
                file: "s.toml".into(),
                hash: "ab".into(),
                fluid_particles: 10,
                boundary_particles: 20,
                particle_spacing: 0.01,
                formulation: serde_json::json!({}),
                resolved: Value::Null,
            },
            made_on: MadeOn {
                backend: "cpu".into(),
                adapter: "a".into(),
                driver: "d".into(),
                precision: "f64".into(),
                powder_version: "0".into(),
                git_commit: "c".into(),
                simulate: "powder simulate s.toml".into(),
            },
            t: vec![0.0, 0.1],
            curves: vec![Curve {
                name: "kinetic_energy".into(),
                unit: "J".into(),
                tolerance: Tolerance {
                    rtol: 0.01,
                    atol: 0.0,
                    time_shift: 0.0,
                    why: String::new(),
                },
                values: vec![0.0, 0.1 + 0.2],
            }],
        }
    }

    /// The schema lists exactly the fields the structs serialise, all of them required
    /// (except `why`), at every level.
    #[test]
    fn schema_matches_structs() {
        let schema: Value = serde_json::from_str(GOLDEN_SCHEMA_JSON).expect("schema is JSON");
        let doc = serde_json::to_value(sample()).unwrap();
        let defs = &schema["$defs"];
        let levels: [(&Value, &Value); 5] = [
            (&schema, &doc),
            (&defs["scene"], &doc["scene"]),
            (&defs["made_on"], &doc["made_on"]),
            (&defs["curve"], &doc["curves"][0]),
            (&defs["tolerance"], &doc["curves"][0]["tolerance"]),
        ];
        for (s, d) in levels {
            let mut props: Vec<&str> = s["properties"]
                .as_object()
                .unwrap()
                .keys()
                .map(String::as_str)
                .collect();
            let mut keys: Vec<&str> = d.as_object().unwrap().keys().map(String::as_str).collect();
            props.sort();
            keys.sort();
            assert_eq!(props, keys, "schema properties vs struct fields");
            let mut req: Vec<&str> = s["required"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_str().unwrap())
                .collect();
            req.sort();
            keys.retain(|k| *k != "why");
            assert_eq!(req, keys, "required fields");
            assert_eq!(s["additionalProperties"], Value::Bool(false));
        }
        assert_eq!(schema["properties"]["format"]["const"], FORMAT);
        assert_eq!(schema["properties"]["version"]["const"], VERSION);
    }

    #[test]
    fn roundtrip_is_exact() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("g.json");
        let g = sample();
        g.save(&p).unwrap();
        assert_eq!(Golden::load(&p).unwrap(), g);
        assert!(!dir.path().join("g.json.partial").exists());
    }

    #[test]
    fn invalid_goldens_say_why() {
        let mut g = sample();
        g.t = vec![0.0, 0.0];
        assert!(g.validate().unwrap_err().contains("increase"));
        let mut g = sample();
        g.curves[0].values.pop();
        assert!(g.validate().unwrap_err().contains("1 values for 2"));
        let mut g = sample();
        g.curves[0].tolerance.rtol = -1.0;
        assert!(g.validate().unwrap_err().contains("rtol"));
        let mut g = sample();
        g.curves.push(g.curves[0].clone());
        assert!(g.validate().unwrap_err().contains("twice"));
    }
}
