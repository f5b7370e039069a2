//! A study directory: the sweep file's copy, one scene file per member (its log, outputs
//! and console text beside it), the files the scenes refer to under `inputs/`, the
//! manifest, and the job list. Everything a member runs is an ordinary `powder` command
//! in that directory, so any scheduler can run the job list.
//!
//! ```text
//! DIR/sweep.toml            the sweep as given
//! DIR/manifest.json         members (index, name, values), outputs, options
//! DIR/jobs.txt              one shell line per member, run in DIR
//! DIR/inputs/...            the terrain grids and release polygons the scenes name
//! DIR/NAME.toml             a member's resolved scene file
//! DIR/NAME.mcap             its log
//! DIR/NAME.out              its commands' console text (the reason of a failure)
//! DIR/NAME.done             written after its outputs (peaks, render) are complete
//! ```

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use super::expand::{self, Point};
use super::spec::{self, Maps, PeaksOptions, Resources};
use crate::{Error, Result};

pub const MANIFEST: &str = "manifest.json";
pub const JOBS: &str = "jobs.txt";
const INPUTS: &str = "inputs";
/// Scene keys that name files, resolved against the scene's (or the sweep's) directory.
const REFERENCE_KEYS: [&str; 1] = ["terrain.file"];

/// What every command about a study reads back from its directory.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Manifest {
    /// The sweep file's name as given.
    pub sweep: String,
    pub backend: String,
    pub outputs: Vec<String>,
    pub peaks: PeaksOptions,
    pub maps: Maps,
    /// What a Slurm array task asks for.
    pub resources: Resources,
    /// The varied keys, in member-name order.
    pub keys: Vec<String>,
    pub members: Vec<Member>,
}

#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Member {
    pub index: usize,
    pub name: String,
    /// The varied keys' values (TOML values written as JSON).
    pub values: BTreeMap<String, serde_json::Value>,
    /// The scene's end time [s] (where `render` draws the last frame).
    pub end_time: f64,
    /// Whether the scene stands on a terrain grid (3-D: peak rasters and maps).
    pub terrain_grid: bool,
}

impl Member {
    pub fn scene(&self) -> String {
        format!("{}.toml", self.name)
    }
    pub fn log(&self) -> String {
        format!("{}.mcap", self.name)
    }
    pub fn out(&self) -> String {
        format!("{}.out", self.name)
    }
    pub fn done(&self) -> String {
        format!("{}.done", self.name)
    }
}

/// An opened study: its directory and manifest.
#[derive(Clone, Debug)]
pub struct Study {
    pub dir: PathBuf,
    pub manifest: Manifest,
}

impl Study {
    /// Expands `sweep_path` into `dir` (created if missing): every member's scene is built
    /// and checked by the scene parser before a file is written, so a bad key or value is
    /// refused with one line and nothing written. A directory that already holds this
    /// sweep is taken as it is (to resume it); one holding another sweep, or member scenes
    /// that now come out different (an edited base scene), is refused.
    pub fn prepare(sweep_path: &Path, dir: &Path) -> Result<Study> {
        let (sweep, text) = spec::load(sweep_path)?;
        let shown = sweep_path.display().to_string();
        // The base is named by the user's own sweep file, like a command-line argument:
        // relative to that file, `..` and absolute paths allowed (unlike a scene's references).
        let base_path = sweep_path.parent().unwrap_or(Path::new(".")).join(&sweep.base);
        let base_text = std::fs::read_to_string(&base_path)
            .map_err(|e| Error::input(format!("{shown}: base = \"{}\": cannot read it: {e}", sweep.base)))?;
        let base: toml::Table = toml::from_str(&base_text)
            .map_err(|e| Error::input(format!("{}: {}", base_path.display(), e.message().replace('\n', " "))))?;
        crate::scene::parse(&base_text, &base_path.display().to_string())?;

        let points = expand::points(&sweep);
        let mut scenes = Vec::new();
        let mut inputs: BTreeMap<String, PathBuf> = BTreeMap::new();
        for p in &points {
            let (scene_text, member) = member_scene(&shown, &sweep.outputs, sweep_path, &base_path, &base, p, &mut inputs)?;
            scenes.push((member, scene_text));
        }
        let manifest = Manifest {
            sweep: sweep_path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(),
            backend: sweep.backend.clone(),
            outputs: sweep.outputs.clone(),
            peaks: sweep.peaks.clone(),
            maps: sweep.maps.clone(),
            resources: sweep.resources.clone(),
            keys: sweep.vary.keys().cloned().collect(),
            members: scenes.iter().map(|(m, _)| m.clone()).collect(),
        };

        // Nothing is written before every member is known to be a valid scene, and what
        // was written is taken back if a member's inputs then fail to load.
        let mut written = Written::default();
        let result = write_study(dir, &manifest, &scenes, &inputs, &text, &mut written).and_then(|()| {
            // The member scenes with their copied inputs, read and sized as `powder
            // simulate` will (a periodic axis too short for the kernel, a scene too large).
            for (m, _) in &scenes {
                let in_member = |e: Error| match e {
                    Error::Input(msg) => Error::Input(format!("{shown}: member {}: {msg}", m.name)),
                    other => other,
                };
                let file = crate::scene::load(&dir.join(m.scene())).map_err(in_member)?;
                crate::scene::resolve::plan(&file.scene, &Default::default()).map_err(in_member)?;
            }
            Ok(())
        });
        if let Err(e) = result {
            written.take_back();
            return Err(e);
        }
        let study = Study { dir: dir.to_path_buf(), manifest };
        study.write_jobs(&std::env::current_exe().map_err(|e| Error::Io(format!("cannot find powder's own executable: {e}")))?)?;
        Ok(study)
    }

    /// Opens a study directory written by `powder sweep`.
    pub fn open(dir: &Path) -> Result<Study> {
        let path = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            Error::input(format!("{}: cannot read the study's manifest ({e}); is {} a `powder sweep -o` directory?", path.display(), dir.display()))
        })?;
        let manifest = serde_json::from_str(&text).map_err(|e| Error::input(format!("{}: not a sweep manifest: {e}", path.display())))?;
        Ok(Study { dir: dir.to_path_buf(), manifest })
    }

    /// The commands of one member, each an argument list run in the study directory:
    /// `powder simulate`, then its outputs (`powder peaks`, `powder render`).
    pub fn commands(&self, m: &Member, powder: &Path) -> (Vec<String>, Vec<Vec<String>>) {
        let exe = powder.display().to_string();
        let simulate = vec![
            exe.clone(),
            "simulate".into(),
            m.scene(),
            "-o".into(),
            m.log(),
            "--force".into(),
            "--quiet".into(),
            "--backend".into(),
            self.manifest.backend.clone(),
        ];
        let mut post = Vec::new();
        if self.manifest.outputs.iter().any(|o| o == "peaks") {
            let mut c = vec![exe.clone(), "peaks".into(), m.log(), "-o".into(), ".".into(), "--force".into()];
            let p = &self.manifest.peaks;
            if let Some(path) = &p.path {
                c.extend(["--path".into(), path.clone()]);
            }
            if let Some(t) = p.threshold {
                c.extend(["--threshold".into(), format!("{t}")]);
            }
            if let Some(w) = p.width {
                c.extend(["--width".into(), format!("{w}")]);
            }
            post.push(c);
        }
        if self.manifest.outputs.iter().any(|o| o == "render") {
            post.push(vec![exe, "render".into(), m.log(), "-o".into(), format!("{}.png", m.name), "--force".into(), "--at".into(), format!("{}", m.end_time)]);
        }
        (simulate, post)
    }

    /// The job list: line i runs member i in the study directory, its console text into
    /// NAME.out, and marks it done after its outputs (a plain file any engine can run:
    /// `sed -n "$((I + 1))p" jobs.txt | bash`).
    pub fn write_jobs(&self, powder: &Path) -> Result<()> {
        let dir = self.dir.canonicalize().map_err(|e| Error::Io(format!("{}: {e}", self.dir.display())))?;
        let mut text = String::new();
        for m in &self.manifest.members {
            let (sim, post) = self.commands(m, powder);
            let mut line = format!("cd {} && {} > {} 2>&1", quote(&dir.display().to_string()), join(&sim), quote(&m.out()));
            for c in &post {
                line.push_str(&format!(" && {} >> {} 2>&1", join(c), quote(&m.out())));
            }
            if !post.is_empty() {
                line.push_str(&format!(" && : > {}", quote(&m.done())));
            }
            text.push_str(&line);
            text.push('\n');
        }
        let path = self.dir.join(JOBS);
        std::fs::write(&path, text).map_err(|e| Error::Io(format!("{}: {e}", path.display())))
    }
}

/// Files and directories a [`Study::prepare`] created, so a refused sweep leaves nothing.
#[derive(Default)]
struct Written {
    files: Vec<PathBuf>,
    dirs: Vec<PathBuf>,
}

impl Written {
    fn take_back(self) {
        for f in self.files.iter().rev() {
            let _ = std::fs::remove_file(f);
        }
        for d in self.dirs.iter().rev() {
            let _ = std::fs::remove_dir(d);
        }
    }
}

fn create_dirs(dir: &Path, written: &mut Written) -> Result<()> {
    let mut missing = Vec::new();
    let mut d = Some(dir);
    while let Some(p) = d.filter(|p| !p.as_os_str().is_empty() && !p.exists()) {
        missing.push(p.to_path_buf());
        d = p.parent();
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::Io(format!("{}: {e}", dir.display())))?;
    written.dirs.extend(missing.into_iter().rev());
    Ok(())
}

/// Writes the study's files into `dir`: the inputs, the member scenes, the sweep's copy and
/// the manifest; a file already there must hold what the sweep now gives it.
fn write_study(
    dir: &Path,
    manifest: &Manifest,
    scenes: &[(Member, String)],
    inputs: &BTreeMap<String, PathBuf>,
    sweep_text: &str,
    written: &mut Written,
) -> Result<()> {
    let io = |p: &Path, e: std::io::Error| Error::Io(format!("{}: {e}", p.display()));
    let manifest_path = dir.join(MANIFEST);
    if let Ok(old) = std::fs::read_to_string(&manifest_path) {
        let old: Manifest = serde_json::from_str(&old)
            .map_err(|e| Error::input(format!("{}: not a sweep manifest ({e}); name a new directory", manifest_path.display())))?;
        if old.members != manifest.members || old.keys != manifest.keys {
            return Err(Error::input(format!(
                "-o {}: holds another sweep ({} members of {}); name a new directory for this one",
                dir.display(),
                old.members.len(),
                old.sweep
            )));
        }
    }
    create_dirs(dir, written)?;
    let put = |path: &Path, bytes: &[u8], what: &str, written: &mut Written| -> Result<()> {
        match std::fs::read(path) {
            Ok(old) if old == bytes => Ok(()),
            Ok(_) => Err(Error::input(format!("{}: differs from {what}; name a new directory", path.display()))),
            Err(_) => {
                std::fs::write(path, bytes).map_err(|e| io(path, e))?;
                written.files.push(path.to_path_buf());
                Ok(())
            }
        }
    };
    for (rel, src) in inputs {
        let dst = dir.join(INPUTS).join(rel);
        let bytes = std::fs::read(src).map_err(|e| io(src, e))?;
        if let Some(parent) = dst.parent() {
            create_dirs(parent, written)?;
        }
        put(&dst, &bytes, &format!("{} that the sweep now names", src.display()), written)?;
    }
    for (m, scene_text) in scenes {
        put(&dir.join(m.scene()), scene_text.as_bytes(), "the scene the sweep now gives this member (was the base scene edited?)", written)?;
    }
    // The sweep's copy and the manifest are rewritten on every run (same sweep, same text).
    let json = serde_json::to_string_pretty(manifest).map_err(|e| Error::Internal(e.to_string()))? + "\n";
    for (path, bytes) in [(dir.join("sweep.toml"), sweep_text.as_bytes()), (manifest_path, json.as_bytes())] {
        let existed = path.exists();
        std::fs::write(&path, bytes).map_err(|e| io(&path, e))?;
        if !existed {
            written.files.push(path);
        }
    }
    Ok(())
}

/// One member's scene text (a header naming the sweep and the member's values, then the
/// base scene with the varied keys set) and its manifest entry.
fn member_scene(
    shown: &str,
    outputs: &[String],
    sweep_path: &Path,
    base_path: &Path,
    base: &toml::Table,
    p: &Point,
    inputs: &mut BTreeMap<String, PathBuf>,
) -> Result<(String, Member)> {
    let mut table = base.clone();
    for (k, v) in &p.values {
        expand::set(&mut table, k, v.clone()).map_err(|m| Error::input(format!("{shown}: vary.{m}")))?;
    }
    // Referenced files are copied under inputs/ and named from there.
    let mut refs: Vec<String> = REFERENCE_KEYS.iter().map(|k| k.to_string()).collect();
    if let Some(n) = table.get("release").and_then(|r| r.as_array()).map(|a| a.len()) {
        refs.extend((0..n).map(|i| format!("release[{i}].file")));
    }
    for key in refs {
        let Some(toml::Value::String(value)) = expand::get(&table, &key).cloned() else { continue };
        let (root, what) = if p.values.contains_key(&key) { (sweep_path, shown.to_string()) } else { (base_path, base_path.display().to_string()) };
        let src = crate::scene::reference::resolve_reference(root, &key, &value)
            .map_err(|e| Error::input(format!("{what}: member {}: {e}", p.name)))?;
        inputs.insert(value.clone(), src);
        expand::set(&mut table, &key, toml::Value::String(format!("{INPUTS}/{value}"))).map_err(Error::input)?;
    }
    let body = toml::to_string(&table).map_err(|e| Error::Internal(format!("cannot write a member scene: {e}")))?;
    let mut text = format!("# powder sweep: member {} of {}\n", p.index, sweep_path.file_name().map(|n| n.to_string_lossy()).unwrap_or_default());
    for (k, v) in &p.values {
        text.push_str(&format!("#   {k} = {v}\n"));
    }
    text.push('\n');
    text.push_str(&body);
    let vary_line = p.values.iter().map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join(", ");
    let scene = crate::scene::parse(&text, &format!("{shown}: member {} ({vary_line})", p.name))?;
    if outputs.iter().any(|o| o == "peaks") && scene.terrain.is_none() {
        return Err(Error::input(format!(
            "{shown}: outputs = [\"peaks\"]: member {} has no [terrain]; peak maps and profiles are made on a terrain (remove \"peaks\" or give the base scene a terrain)",
            p.name
        )));
    }
    let member = Member {
        index: p.index,
        name: p.name.clone(),
        values: p.values.iter().map(|(k, v)| (k.clone(), toml_to_json(v))).collect(),
        end_time: scene.output.end_time,
        terrain_grid: scene.terrain.is_some() && !scene.domain.is_2d(),
    };
    Ok((text, member))
}

fn toml_to_json(v: &toml::Value) -> serde_json::Value {
    serde_json::to_value(v).unwrap_or(serde_json::Value::Null)
}

/// A word for the shell: as it is when it is made of safe characters, else in single quotes.
pub fn quote(s: &str) -> String {
    if !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c)) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', "'\\''"))
    }
}

fn join(args: &[String]) -> String {
    args.iter().map(|a| quote(a)).collect::<Vec<_>>().join(" ")
}
