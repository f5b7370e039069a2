//! Scene files: TOML describing domain, walls, fluid, material, numerics and output.
//!
//! `load` parses with unknown keys rejected, `validate` checks every value against its
//! physical range, and `resolve` (in [`resolve`]) turns the scene into particles and
//! model parameters. Every error is one line naming the file, the key, the value and what
//! is allowed, because users edit these files by hand.

mod format;
pub mod reference;
pub mod release;
pub mod resolve;
pub mod terrain;
mod validate;
pub mod velocity;

pub use format::*;
pub use resolve::{Resolved, resolve};

use crate::{Error, Result};
use std::path::Path;

/// A scene as read from disk, with the bytes it came from (attached to every log).
#[derive(Clone, Debug)]
pub struct SceneFile {
    pub name: String,
    pub bytes: Vec<u8>,
    pub scene: Scene,
    /// Files the scene refers to (the terrain grid, release polygons), as (name in the scene, bytes): attached
    /// to the log beside the scene, so a log carries everything its run read.
    pub referenced: Vec<(String, Vec<u8>)>,
}

/// Reads, parses and validates a scene file.
pub fn load(path: &Path) -> Result<SceneFile> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path)
        .map_err(|e| Error::input(format!("{shown}: cannot read scene file: {e}")))?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|_| Error::input(format!("{shown}: scene file is not UTF-8 text")))?;
    let mut scene = parse(text, &shown)?;
    let mut referenced = Vec::new();
    let flat = scene.domain.is_2d();
    if let Some(t) = scene.terrain.as_mut() {
        let grid_bytes = reference::read_reference(path, "terrain.file", &t.file)?;
        let bad = |e: String| Error::input(format!("{shown}: terrain.file = \"{}\": {e}", t.file));
        if flat {
            // validate() has refused a 2-D scene on a grid without a path.
            let profile = t.read_profile(&grid_bytes).map_err(bad)?;
            t.sha256 = Some(profile.sha256.clone());
            t.profile = Some(std::sync::Arc::new(profile));
        } else {
            let dem = t.read_grid(&grid_bytes).map_err(bad)?;
            t.sha256 = Some(dem.sha256.clone());
            t.grid = Some(std::sync::Arc::new(dem));
        }
        referenced.push((t.file.clone(), grid_bytes));
        validate::terrain(&scene).map_err(|m| Error::input(format!("{shown}: {m}")))?;
    }
    let dem = scene.terrain.as_ref().and_then(|t| t.grid.clone());
    for (i, r) in scene.release.iter_mut().enumerate() {
        let Some(f) = r.file.clone() else { continue };
        let key = format!("release[{i}].file");
        let bytes = reference::read_reference(path, &key, &f)?;
        // validate() has refused a release without a terrain.
        let Some(dem) = &dem else { continue };
        let rings = release::parse_geojson(&bytes, dem).map_err(|e| Error::input(format!("{shown}: {key} = \"{f}\": {e}")))?;
        r.sha256 = Some(terrain::sha256_hex(&bytes));
        r.rings = Some(std::sync::Arc::new(rings));
        if !referenced.iter().any(|(n, _)| *n == f) {
            referenced.push((f, bytes));
        }
    }
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(SceneFile { name, bytes, scene, referenced })
}

/// Parses and validates scene text; `origin` names the source in error messages.
pub fn parse(text: &str, origin: &str) -> Result<Scene> {
    let scene: Scene = toml::from_str(text).map_err(|e| {
        let msg = e.message().replace('\n', " ");
        match e.span() {
            Some(span) => {
                let (line, col) = line_col(text, span.start);
                match key_at(text, span.start) {
                    // Name the key unless the message already does (`unknown field `x``).
                    Some(key) if !msg.contains(&format!("`{}`", key.rsplit('.').next().unwrap_or(&key))) => {
                        Error::input(format!("{origin}:{line}:{col}: {key}: {msg}"))
                    }
                    _ => Error::input(format!("{origin}:{line}:{col}: {msg}")),
                }
            }
            None => Error::input(format!("{origin}: {msg}")),
        }
    })?;
    validate::validate(&scene).map_err(|m| Error::input(format!("{origin}: {m}")))?;
    Ok(scene)
}

/// The dotted key whose value holds byte `offset` (`fluid[1].velocity`), found from the
/// table headers above it and the `key =` on its line or the nearest line above (a value
/// spanning lines). `None` in text that is not laid out as `key = value` lines.
fn key_at(text: &str, offset: usize) -> Option<String> {
    let before = &text[..offset.min(text.len())];
    let upto = before.matches('\n').count();
    let lines: Vec<&str> = text.lines().collect();
    let mut table = String::new();
    let mut counts: std::collections::BTreeMap<String, usize> = Default::default();
    let mut key: Option<String> = None;
    for (i, raw) in lines.iter().enumerate().take(upto + 1) {
        let l = raw.trim();
        if l.starts_with('[') {
            let array = l.starts_with("[[");
            let name = l.trim_start_matches('[').split(']').next().unwrap_or("").trim().to_string();
            if array {
                let n = counts.entry(name.clone()).or_insert(0);
                table = format!("{name}[{n}]");
                *n += 1;
            } else {
                table = name;
            }
            key = (i == upto).then(|| table.clone());
        } else if let Some((k, _)) = l.split_once('=').filter(|_| !l.starts_with('#')) {
            let k = k.trim().trim_matches('"').to_string();
            key = Some(if table.is_empty() { k } else { format!("{table}.{k}") });
        }
    }
    key.filter(|k| !k.is_empty())
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

#[cfg(test)]
mod tests {
    use super::key_at;

    #[test]
    fn errors_name_the_key_of_their_line() {
        let t = "name = \"x\"\n[domain]\nmin = [0, 0,\n  \"a\"]\n[[fluid]]\nmin = 1\n[[fluid]]\nvelocity = \"fast\"\n";
        let at = |needle: &str| key_at(t, t.find(needle).unwrap());
        assert_eq!(at("\"x\"").as_deref(), Some("name"));
        assert_eq!(at("\"a\"").as_deref(), Some("domain.min"), "a value continued on the next line");
        assert_eq!(at("1\n").as_deref(), Some("fluid[0].min"));
        assert_eq!(at("\"fast\"").as_deref(), Some("fluid[1].velocity"));
        let e = super::parse(t, "s.toml").unwrap_err().to_string();
        assert!(e.starts_with("s.toml:4:3: domain.min: "), "{e}");
    }
}
