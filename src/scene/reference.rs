//! Files a scene names (a terrain grid, a release polygon): the one way a scene key turns
//! into a path, so a scene from someone else cannot make powder read outside what the
//! user pointed it at (docs/reliability.md).
//!
//! A reference is a relative path resolved against the scene file's directory; after
//! symbolic links are followed it must still lie inside that directory, and it must be a
//! regular file (not a directory, a device or a pipe, which could block or never end).
//! Absolute paths and paths that climb out (`../`) are refused with the key named. Scenes
//! never name outputs: every file powder writes is named on the command line.

use crate::{Error, Result};
use std::path::{Component, Path, PathBuf};

/// The file that `key = "value"` in the scene at `scene_file` refers to, checked as above.
pub fn resolve_reference(scene_file: &Path, key: &str, value: &str) -> Result<PathBuf> {
    let refuse = |why: &str| Error::input(format!("{}: {key} = \"{value}\": {why}", scene_file.display()));
    if value.trim().is_empty() {
        return Err(refuse("name a file, relative to the scene file's directory"));
    }
    let rel = Path::new(value);
    if rel.is_absolute() || rel.components().any(|c| matches!(c, Component::Prefix(_) | Component::RootDir)) {
        return Err(refuse("an absolute path; name the file relative to the scene file's directory (copy it there if needed)"));
    }
    if rel.components().any(|c| c == Component::ParentDir) {
        return Err(refuse("climbs out of the scene file's directory with `..`; keep referenced files beside the scene or below it"));
    }
    let dir = scene_file.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let root = dir.canonicalize().map_err(|e| refuse(&format!("cannot open the scene's directory: {e}")))?;
    let target = root.join(rel);
    let real = target.canonicalize().map_err(|e| refuse(&format!("cannot open {}: {e}", target.display())))?;
    if !real.starts_with(&root) {
        return Err(refuse(&format!(
            "a link that leads out of the scene file's directory (to {}); copy the file beside the scene",
            real.display()
        )));
    }
    let meta = std::fs::metadata(&real).map_err(|e| refuse(&e.to_string()))?;
    if !meta.is_file() {
        return Err(refuse("not a regular file"));
    }
    Ok(real)
}

/// The bytes of the file that `key = "value"` refers to: [`resolve_reference`], then read.
pub fn read_reference(scene_file: &Path, key: &str, value: &str) -> Result<Vec<u8>> {
    let file = resolve_reference(scene_file, key, value)?;
    std::fs::read(&file).map_err(|e| Error::input(format!("{}: {key} = \"{value}\": cannot read it: {e}", scene_file.display())))
}

#[cfg(test)]
mod tests {
    use super::resolve_reference;

    #[test]
    fn references_stay_inside_the_scene_directory() {
        let top = tempfile::tempdir().unwrap();
        let dir = top.path().join("scenes");
        std::fs::create_dir_all(dir.join("dem")).unwrap();
        std::fs::write(dir.join("dem/slope.asc"), "ncols 1\n").unwrap();
        std::fs::write(top.path().join("secret.asc"), "x").unwrap();
        let scene = dir.join("run.toml");
        let ok = resolve_reference(&scene, "terrain.file", "dem/slope.asc").unwrap();
        assert!(ok.ends_with("dem/slope.asc"));
        // A link inside the directory is fine; one that leads out is not.
        std::os::unix::fs::symlink(dir.join("dem/slope.asc"), dir.join("inside.asc")).unwrap();
        assert!(resolve_reference(&scene, "terrain.file", "inside.asc").is_ok());
        std::os::unix::fs::symlink(top.path().join("secret.asc"), dir.join("leak.asc")).unwrap();
        std::os::unix::fs::symlink("/dev/zero", dir.join("zero.asc")).unwrap();
        for (value, why) in [
            ("leak.asc", "leads out"),
            ("zero.asc", "leads out"),
            ("../secret.asc", "climbs out"),
            ("dem/../../secret.asc", "climbs out"),
            ("/etc/passwd", "absolute"),
            ("dem", "not a regular file"),
            ("missing.asc", "cannot open"),
            ("", "name a file"),
        ] {
            let e = resolve_reference(&scene, "terrain.file", value).unwrap_err().to_string();
            assert!(e.contains(why) && e.contains("terrain.file") && !e.contains('\n'), "{value}: {e}");
        }
    }
}
