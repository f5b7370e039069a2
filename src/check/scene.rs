//! Is the log's scene the golden's scene?
//!
//! The scene hash alone cannot decide: it covers everything in the resolved scene, so a
//! perturbed parameter (the very change a golden exists to catch) and even a longer
//! `--until` change it. The resolved scenes are therefore compared key by key:
//!
//! - identity: scene name, domain, fluid blocks, wall planes, terrain (file and SHA-256),
//!   particle counts and spacing.
//!   Any difference means another scene, whose curves cannot be compared: exit 2.
//! - output cadence (end time, frame and diagnostics intervals, how the resolution was
//!   asked for): ignored; the sample times are matched separately.
//! - everything else (material, gravity, numerics, derived parameters): a perturbed scene.
//!   The differences are reported and the curves decide (or exit 2 under `--strict-scene`).

use std::collections::BTreeMap;

use serde_json::Value;

use super::curves::LogCurves;
use super::format::SceneId;

/// Resolved-scene keys (prefixes of flattened paths) that make a scene what it is.
const IDENTITY: &[&str] = &[
    "scene.name",
    "scene.domain",
    "scene.fluid",
    "scene.release",
    "scene.walls.plane",
    "scene.terrain",
    "fluid_particles",
    "wall_particles",
    "params.dx",
];

/// Keys that only say how long and how often the run was recorded.
const IGNORED: &[&str] = &[
    "scene.output",
    "scene.resolution",
    "end_time",
    "frame_every",
    "diagnostics_every",
];

/// One differing key of the resolved scenes.
#[derive(Clone, Debug, PartialEq)]
pub struct Difference {
    /// Dotted path, e.g. `scene.material.viscosity`; array elements as `fluid[0]`.
    pub path: String,
    /// Value in the golden (`null` when absent).
    pub golden: Value,
    /// Value in the log (`null` when absent).
    pub log: Value,
}

impl Difference {
    /// `path golden -> log`, compactly.
    pub fn describe(&self) -> String {
        format!(
            "{} {} -> {}",
            self.path,
            compact(&self.golden),
            compact(&self.log)
        )
    }
}

fn compact(v: &Value) -> String {
    match v {
        Value::Null => "(none)".into(),
        other => other.to_string(),
    }
}

/// How the log's scene relates to the golden's.
#[derive(Clone, Debug, Default)]
pub struct SceneComparison {
    /// Same scene hash.
    pub same_hash: bool,
    /// Differences in what makes the scene (non-empty: another scene).
    pub identity: Vec<Difference>,
    /// Other differences (non-empty: a perturbed scene).
    pub parameters: Vec<Difference>,
    /// True when one side has no resolved scene, so only name and counts were compared.
    pub resolved_missing: bool,
}

fn starts(path: &str, prefixes: &[&str]) -> bool {
    prefixes.iter().any(|p| {
        path == *p
            || path
                .strip_prefix(p)
                .is_some_and(|rest| rest.starts_with('.') || rest.starts_with('['))
    })
}

/// Flattens objects to dotted paths; arrays of scalars stay whole (a vector is one value),
/// other arrays are indexed.
fn flatten(v: &Value, path: &str, out: &mut BTreeMap<String, Value>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                flatten(x, &p, out);
            }
        }
        Value::Array(a) if a.iter().any(|x| x.is_object() || x.is_array()) => {
            for (i, x) in a.iter().enumerate() {
                flatten(x, &format!("{path}[{i}]"), out);
            }
            if a.is_empty() {
                out.insert(path.to_string(), v.clone());
            }
        }
        _ => {
            out.insert(path.to_string(), v.clone());
        }
    }
}

/// Compares the golden's scene with the log's.
pub fn compare(golden: &SceneId, log: &LogCurves) -> SceneComparison {
    let mut c = SceneComparison {
        same_hash: !golden.hash.is_empty() && golden.hash == log.run_value("scene_hash"),
        ..SceneComparison::default()
    };
    // Facts from the run metadata, which every log has even without the attachment.
    let facts = [
        (
            "scene.name",
            Value::from(golden.name.clone()),
            Value::from(log.run_value("scene_name")),
        ),
        (
            "fluid_particles",
            Value::from(golden.fluid_particles),
            Value::from(log.run_count("fluid_particles")),
        ),
        (
            "wall_particles",
            Value::from(golden.boundary_particles),
            Value::from(log.run_count("boundary_particles")),
        ),
    ];
    for (path, g, l) in facts {
        if g != l {
            c.identity.push(Difference {
                path: path.into(),
                golden: g,
                log: l,
            });
        }
    }
    let (Some(lr), false) = (log.resolved.as_ref(), golden.resolved.is_null()) else {
        c.resolved_missing = true;
        return c;
    };
    if c.same_hash {
        return c;
    }
    let (mut a, mut b) = (BTreeMap::new(), BTreeMap::new());
    flatten(&golden.resolved, "", &mut a);
    flatten(lr, "", &mut b);
    let keys: std::collections::BTreeSet<&String> = a.keys().chain(b.keys()).collect();
    for k in keys {
        let (g, l) = (
            a.get(k).cloned().unwrap_or(Value::Null),
            b.get(k).cloned().unwrap_or(Value::Null),
        );
        if g == l || starts(k, IGNORED) {
            continue;
        }
        let d = Difference {
            path: k.clone(),
            golden: g,
            log: l,
        };
        if starts(k, IDENTITY) {
            if !c.identity.iter().any(|x| x.path == d.path) {
                c.identity.push(d);
            }
        } else {
            c.parameters.push(d);
        }
    }
    // A changed input (`scene.*`) also changes what is derived from it (`params.*`); name
    // the inputs, and the derived values only when no input changed (a code change).
    if c.parameters.iter().any(|d| d.path.starts_with("scene.")) {
        c.parameters.retain(|d| d.path.starts_with("scene."));
    }
    c
}

/// A list of differences for one line of text, at most `n` named.
pub fn summarize(diffs: &[Difference], n: usize) -> String {
    let mut parts: Vec<String> = diffs.iter().take(n).map(Difference::describe).collect();
    if diffs.len() > n {
        parts.push(format!("and {} more", diffs.len() - n));
    }
    parts.join(", ")
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn scene(resolved: Value, hash: &str) -> SceneId {
        SceneId {
            name: "dam".into(),
            file: "dam.toml".into(),
            hash: hash.into(),
            fluid_particles: 10,
            boundary_particles: 20,
            particle_spacing: 0.01,
            formulation: json!({}),
            resolved,
        }
    }

    fn log(resolved: Value, hash: &str, name: &str, fluid: u64) -> LogCurves {
        let mut run = BTreeMap::new();
        run.insert("scene_hash".into(), hash.into());
        run.insert("scene_name".into(), name.into());
        run.insert("fluid_particles".into(), fluid.to_string());
        run.insert("boundary_particles".into(), "20".into());
        LogCurves {
            path: Default::default(),
            run,
            outcome: None,
            resolved: Some(resolved),
            t: vec![],
            columns: vec![],
        }
    }

    fn resolved(nu: f64, end: f64, xmax: f64) -> Value {
        json!({
            "scene": {"name": "dam", "domain": {"max": [xmax, 1.0, 1.0]},
                      "material": {"viscosity": nu}, "output": {"end_time": end},
                      "fluid": [{"min": [0.0, 0.0, 0.0]}]},
            "params": {"nu": nu, "dx": 0.01},
            "fluid_particles": 10, "wall_particles": 20, "end_time": end
        })
    }

    #[test]
    fn same_scene_longer_run_is_the_same_scene() {
        let c = compare(
            &scene(resolved(1e-6, 0.1, 1.0), "a"),
            &log(resolved(1e-6, 0.2, 1.0), "b", "dam", 10),
        );
        assert!(!c.same_hash);
        assert!(c.identity.is_empty() && c.parameters.is_empty(), "{c:?}");
    }

    #[test]
    fn perturbed_parameter_is_named_and_derived_values_are_not() {
        let c = compare(
            &scene(resolved(1e-6, 0.1, 1.0), "a"),
            &log(resolved(2e-6, 0.1, 1.0), "b", "dam", 10),
        );
        assert!(c.identity.is_empty());
        assert_eq!(c.parameters.len(), 1, "{c:?}");
        assert_eq!(
            c.parameters[0].describe(),
            "scene.material.viscosity 1e-6 -> 2e-6"
        );
    }

    #[test]
    fn other_geometry_or_name_is_another_scene() {
        let c = compare(
            &scene(resolved(1e-6, 0.1, 1.0), "a"),
            &log(resolved(1e-6, 0.1, 2.0), "b", "dam", 10),
        );
        assert_eq!(c.identity.len(), 1);
        assert_eq!(c.identity[0].path, "scene.domain.max");
        let c = compare(
            &scene(resolved(1e-6, 0.1, 1.0), "a"),
            &log(resolved(1e-6, 0.1, 1.0), "b", "tank", 12),
        );
        let paths: Vec<&str> = c.identity.iter().map(|d| d.path.as_str()).collect();
        assert_eq!(paths, ["scene.name", "fluid_particles"]);
    }

    #[test]
    fn prefixes_match_whole_keys() {
        assert!(starts("scene.fluid[0].min", IDENTITY));
        assert!(starts("scene.fluid", IDENTITY));
        assert!(!starts("scene.fluid_model", IDENTITY));
        assert!(starts("scene.output.end_time", IGNORED));
    }
}
