//! The sweep file: a base scene, the scene keys to vary and how, what each member writes
//! besides its log, and what a cluster gives each member. Read with unknown keys refused,
//! like a scene, and every error one line naming the file and the key.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

use crate::{Error, Result};

/// A sweep as written (README, "Ensembles").
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// The scene every member starts from, relative to the sweep file.
    pub base: String,
    /// The `--backend` of every member's `powder simulate` (default `auto`).
    #[serde(default = "default_backend")]
    pub backend: String,
    /// Scene keys (dotted, `fluid[0].max` for an array of tables) and their values.
    pub vary: BTreeMap<String, Values>,
    /// Random sampling of `members` points instead of the full grid of every list.
    #[serde(default)]
    pub sampling: Option<Sampling>,
    /// What each member writes besides its log: `"peaks"` (`powder peaks`: the peak rasters
    /// of a terrain run, or the profile of a 2-D one) and `"render"` (a PNG of the last frame).
    #[serde(default)]
    pub outputs: Vec<String>,
    /// Options of each member's `powder peaks` (and the runout of `powder sweep collect`).
    #[serde(default)]
    pub peaks: PeaksOptions,
    /// Exceedance thresholds of the probability maps `powder sweep collect` draws.
    #[serde(default)]
    pub maps: Maps,
    /// What a Slurm array task asks for.
    #[serde(default)]
    pub resources: Resources,
}

fn default_backend() -> String {
    "auto".into()
}

/// The values of one key: a list as written, or a numeric range.
#[derive(Clone, Debug, Deserialize)]
#[serde(untagged)]
pub enum Values {
    List(Vec<toml::Value>),
    Range(Range),
}

/// `{ from = A, to = B, count = N, spacing = "linear" | "log" }`; `count` only on a grid
/// (sampling draws from the continuous range).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Range {
    pub from: toml::Value,
    pub to: toml::Value,
    #[serde(default)]
    pub count: Option<u32>,
    #[serde(default)]
    pub spacing: Spacing,
}

#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub enum Spacing {
    #[default]
    Linear,
    Log,
}

/// `[sampling]`: `members` points drawn with `seed`.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sampling {
    pub method: Method,
    pub members: u32,
    #[serde(default)]
    pub seed: u64,
}

#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    /// Each key's range cut into `members` equal strata, each stratum used once, the
    /// strata of different keys paired at random (McKay, Beckman & Conover 1979).
    LatinHypercube,
    /// Independent uniform draws.
    Random,
}

#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PeaksOptions {
    /// The AIMEC path "x0,z0;x1,z1;..." along which the runout is measured (terrain runs).
    #[serde(default)]
    pub path: Option<String>,
    /// Pressure that defines the runout [Pa] (`powder peaks --threshold`).
    #[serde(default)]
    pub threshold: Option<f64>,
    /// Lateral extent of the path [m] (`powder peaks --width`).
    #[serde(default)]
    pub width: Option<f64>,
}

#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Maps {
    /// Peak pressure thresholds [Pa].
    #[serde(default)]
    pub pressure: Vec<f64>,
    /// Peak flow thickness thresholds [m].
    #[serde(default)]
    pub thickness: Vec<f64>,
}

/// `[resources]`: one array task's request (sbatch options of the same names).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Resources {
    /// `--cpus-per-task`.
    #[serde(default)]
    pub cpus: Option<u32>,
    /// `--mem`, e.g. "4G".
    #[serde(default)]
    pub memory: Option<String>,
    /// `--time`, e.g. "02:00:00".
    #[serde(default)]
    pub time: Option<String>,
    /// `--partition`.
    #[serde(default)]
    pub partition: Option<String>,
    /// `--gres`, e.g. "gpu:1" for a GPU member.
    #[serde(default)]
    pub gres: Option<String>,
    /// At most this many array tasks at once (`--array=...%N`).
    #[serde(default)]
    pub throttle: Option<u32>,
    /// Further `#SBATCH` lines as written (`"--account=snow"`).
    #[serde(default)]
    pub sbatch: Vec<String>,
}

pub const OUTPUTS: [&str; 2] = ["peaks", "render"];
pub const BACKENDS: [&str; 3] = ["auto", "gpu", "cpu"];

/// Reads and checks a sweep file (not yet its members: see `expand`).
pub fn load(path: &Path) -> Result<(Sweep, String)> {
    let shown = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| Error::input(format!("{shown}: cannot read the sweep file: {e}")))?;
    let sweep: Sweep = toml::from_str(&text).map_err(|e| Error::input(format!("{shown}: {}", e.message().replace('\n', " "))))?;
    check(&sweep).map_err(|m| Error::input(format!("{shown}: {m}")))?;
    Ok((sweep, text))
}

fn check(s: &Sweep) -> std::result::Result<(), String> {
    if !BACKENDS.contains(&s.backend.as_str()) {
        return Err(format!("backend = \"{}\": use one of {}", s.backend, BACKENDS.join(", ")));
    }
    if let Some(o) = s.outputs.iter().find(|o| !OUTPUTS.contains(&o.as_str())) {
        return Err(format!("outputs: \"{o}\" is not an output; use {} (the log is always written)", OUTPUTS.join(" or ")));
    }
    if s.vary.is_empty() {
        return Err("[vary] is empty: name at least one scene key and its values".into());
    }
    for (key, v) in &s.vary {
        let bad = |m: String| format!("vary.\"{key}\": {m}");
        match v {
            Values::List(l) if l.is_empty() => return Err(bad("an empty list; give at least one value".into())),
            Values::List(_) => {}
            Values::Range(r) => {
                let (a, b) = (number(&r.from), number(&r.to));
                let (Some(a), Some(b)) = (a, b) else {
                    return Err(bad("a range's `from` and `to` must be numbers".into()));
                };
                if !(a.is_finite() && b.is_finite()) {
                    return Err(bad("a range's ends must be finite".into()));
                }
                if r.spacing == Spacing::Log && !(a > 0.0 && b > 0.0) {
                    return Err(bad(format!("a log range needs positive ends (from = {a}, to = {b})")));
                }
                match (&s.sampling, r.count) {
                    (None, None) => return Err(bad("a range on a grid needs `count` (or draw from it with [sampling])".into())),
                    (None, Some(0)) => return Err(bad("count = 0: give at least 1".into())),
                    (Some(_), Some(_)) => {
                        return Err(bad("`count` has no meaning with [sampling] (members = N sets how many are drawn); remove it".into()));
                    }
                    _ => {}
                }
            }
        }
    }
    if let Some(sm) = &s.sampling {
        if sm.members == 0 {
            return Err("sampling.members = 0: give at least 1".into());
        }
    }
    for (name, list, unit) in [("pressure", &s.maps.pressure, "Pa"), ("thickness", &s.maps.thickness, "m")] {
        if let Some(t) = list.iter().find(|t| !(t.is_finite() && **t >= 0.0)) {
            return Err(format!("maps.{name}: {t} is not a threshold; give non-negative values in {unit}"));
        }
    }
    if let Some(t) = s.peaks.threshold.filter(|t| !(t.is_finite() && *t > 0.0)) {
        return Err(format!("peaks.threshold = {t}: give a positive pressure in Pa"));
    }
    if let Some(w) = s.peaks.width.filter(|w| !(w.is_finite() && *w > 0.0)) {
        return Err(format!("peaks.width = {w}: give a positive width in metres"));
    }
    if s.resources.throttle == Some(0) || s.resources.cpus == Some(0) {
        return Err("resources: `throttle` and `cpus` must be at least 1".into());
    }
    for (k, v) in [("memory", &s.resources.memory), ("time", &s.resources.time), ("partition", &s.resources.partition), ("gres", &s.resources.gres)] {
        if let Some(v) = v
            && (v.is_empty() || v.chars().any(|c| c.is_whitespace() || c == '#'))
        {
            return Err(format!("resources.{k} = \"{v}\": one word without spaces, as sbatch takes it"));
        }
    }
    if let Some(l) = s.resources.sbatch.iter().find(|l| !l.starts_with("--") || l.contains('\n')) {
        return Err(format!("resources.sbatch: \"{l}\" is not an sbatch option; write it as on the command line (\"--account=snow\")"));
    }
    Ok(())
}

/// A TOML number as f64.
pub fn number(v: &toml::Value) -> Option<f64> {
    match v {
        toml::Value::Integer(i) => Some(*i as f64),
        toml::Value::Float(f) => Some(*f),
        _ => None,
    }
}
