//! Scene files: TOML describing domain, walls, fluid, material, numerics and output.
//!
//! `load` parses with unknown keys rejected, `validate` checks every value against its
//! physical range, and `resolve` (in [`resolve`]) turns the scene into particles and
//! model parameters. Every error is one line naming the file, the key, the value and what
//! is allowed, because users edit these files by hand.

mod format;
pub mod resolve;
mod validate;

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
}

/// Reads, parses and validates a scene file.
pub fn load(path: &Path) -> Result<SceneFile> {
    let shown = path.display().to_string();
    let bytes = std::fs::read(path)
        .map_err(|e| Error::input(format!("{shown}: cannot read scene file: {e}")))?;
    let text = std::str::from_utf8(&bytes)
        .map_err(|_| Error::input(format!("{shown}: scene file is not UTF-8 text")))?;
    let scene = parse(text, &shown)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    Ok(SceneFile { name, bytes, scene })
}

/// Parses and validates scene text; `origin` names the source in error messages.
pub fn parse(text: &str, origin: &str) -> Result<Scene> {
    let scene: Scene = toml::from_str(text).map_err(|e| {
        let msg = e.message().replace('\n', " ");
        match e.span() {
            Some(span) => {
                let (line, col) = line_col(text, span.start);
                Error::input(format!("{origin}:{line}:{col}: {msg}"))
            }
            None => Error::input(format!("{origin}: {msg}")),
        }
    })?;
    validate::validate(&scene).map_err(|m| Error::input(format!("{origin}: {m}")))?;
    Ok(scene)
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}
