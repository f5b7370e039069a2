//! `powder sweep` (issue 21): a sweep file expands into member scenes that differ from the
//! base only in the varied keys, a seeded sample repeats itself, bad keys and values are
//! refused before anything is written, the local executor runs again exactly the members
//! that were killed, a diverged member is reported with the reason from its log, and the
//! probability maps of a terrain sweep are the fractions of the members' own peak rasters.
//! The Slurm executor on a real cluster is in tests/sweep_slurm.rs.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

/// tests/data/tiny_dam_break_2d.toml: a small 2-D dam break (about 150 particles) whose
/// 0.5 s take a second or two on one core, long enough to be killed midway.
fn base() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/tiny_dam_break_2d.toml")).unwrap()
}

fn powder(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder")).args(args).current_dir(dir).output().expect("powder runs")
}

fn text(o: &Output) -> String {
    format!("{}{}", String::from_utf8_lossy(&o.stdout), String::from_utf8_lossy(&o.stderr))
}

fn write(dir: &Path, name: &str, body: &str) {
    std::fs::write(dir.join(name), body).unwrap();
}

fn member_scenes(study: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(study)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml") && p.file_name().unwrap() != "sweep.toml")
        .collect();
    v.sort();
    v
}

/// Every leaf of a JSON value as (path, value), paths like `walls.friction`, `fluid[0].max[1]`.
fn leaves(v: &Value, at: String, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Object(m) => m.iter().for_each(|(k, x)| leaves(x, if at.is_empty() { k.clone() } else { format!("{at}.{k}") }, out)),
        Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| leaves(x, format!("{at}[{i}]"), out)),
        other => out.push((at, other.clone())),
    }
}

fn scene_json(path: &Path) -> Value {
    serde_json::to_value(&powder::scene::load(path).unwrap().scene).unwrap()
}

#[test]
fn a_grid_of_two_by_three_values_gives_six_scenes_that_differ_only_in_those_keys() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "base.toml", &base());
    write(
        d.path(),
        "grid.toml",
        "base = \"base.toml\"\nbackend = \"cpu\"\n[vary]\n\"walls.friction\" = [0.1, 0.3]\n\"numerics.cfl\" = { from = 0.1, to = 0.2, count = 3 }\n[resources]\ncpus = 1\ntime = \"00:10:00\"\nthrottle = 2\n",
    );
    // --slurm --dry-run expands and writes the job array without running anything.
    let o = powder(d.path(), &["sweep", "grid.toml", "-o", "study", "--slurm", "--dry-run"]);
    assert!(o.status.success(), "{}", text(&o));
    let study = d.path().join("study");
    let scenes = member_scenes(&study);
    assert_eq!(scenes.len(), 6, "{scenes:?}");
    let names: Vec<String> = scenes.iter().map(|p| p.file_stem().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(names[0], "000_cfl0.1_friction0.1");
    assert_eq!(names[5], "005_cfl0.2_friction0.3");
    let mut base = Vec::new();
    leaves(&scene_json(&d.path().join("base.toml")), String::new(), &mut base);
    let mut seen = std::collections::BTreeSet::new();
    for s in &scenes {
        let mut member = Vec::new();
        leaves(&scene_json(s), String::new(), &mut member);
        let member: std::collections::BTreeMap<String, Value> = member.into_iter().collect();
        for (path, v) in &base {
            if path != "walls.friction" && path != "numerics.cfl" {
                assert_eq!(member.get(path), Some(v), "{}: {path} differs from the base", s.display());
            }
        }
        let extra: Vec<&String> = member.keys().filter(|k| !base.iter().any(|(b, _)| b == *k)).collect();
        assert!(extra.iter().all(|k| *k == "walls.friction"), "{}: keys beyond the varied ones: {extra:?}", s.display());
        seen.insert((member["walls.friction"].to_string(), member["numerics.cfl"].to_string()));
    }
    assert_eq!(seen.len(), 6, "every point of the grid once: {seen:?}");
    // The job list and the array script: one task per member, the resources as asked.
    let jobs = std::fs::read_to_string(study.join("jobs.txt")).unwrap();
    assert_eq!(jobs.lines().count(), 6);
    assert!(jobs.lines().all(|l| l.contains(" simulate ") && l.contains("--backend cpu")), "{jobs}");
    let script = std::fs::read_to_string(study.join("sweep.sbatch")).unwrap();
    for line in ["#SBATCH --array=0-5%2", "#SBATCH --cpus-per-task=1", "#SBATCH --time=00:10:00"] {
        assert!(script.contains(line), "{line} missing from\n{script}");
    }
    // Nothing ran.
    assert!(!std::fs::read_dir(&study).unwrap().any(|e| e.unwrap().path().extension().is_some_and(|x| x == "mcap")));
}

#[test]
fn a_seeded_latin_hypercube_gives_the_same_members_twice_and_another_seed_others() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "base.toml", &base());
    let sweep = "base = \"base.toml\"\n[vary]\n\"walls.friction\" = { from = 0.1, to = 0.5 }\n\"material.viscosity\" = { from = 1e-6, to = 1e-4, spacing = \"log\" }\n[sampling]\nmethod = \"latin-hypercube\"\nmembers = 8\nseed = 42\n";
    write(d.path(), "a.toml", sweep);
    write(d.path(), "b.toml", &sweep.replace("seed = 42", "seed = 43"));
    for (file, dir) in [("a.toml", "one"), ("a.toml", "two"), ("b.toml", "three")] {
        let o = powder(d.path(), &["sweep", file, "-o", dir, "--slurm", "--dry-run"]);
        assert!(o.status.success(), "{}", text(&o));
    }
    let read = |dir: &str| -> Vec<(String, String)> {
        member_scenes(&d.path().join(dir))
            .iter()
            .map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read_to_string(p).unwrap()))
            .collect()
    };
    let (one, two, three) = (read("one"), read("two"), read("three"));
    assert_eq!(one.len(), 8);
    assert_eq!(one, two, "the same seed gives the same members, byte for byte");
    assert_ne!(one, three, "another seed gives other members");
    // Latin hypercube: each eighth of each range holds exactly one member.
    let mut strata = (Vec::new(), Vec::new());
    for (name, _) in &one {
        let s = scene_json(&d.path().join("one").join(name));
        let mu = s["walls"]["friction"].as_f64().unwrap();
        let nu = s["material"]["viscosity"].as_f64().unwrap();
        strata.0.push(((mu - 0.1) / 0.05).floor() as usize);
        strata.1.push(((nu / 1e-6).log10() / 0.25).floor() as usize);
    }
    strata.0.sort();
    strata.1.sort();
    assert_eq!(strata.0, (0..8).collect::<Vec<_>>());
    assert_eq!(strata.1, (0..8).collect::<Vec<_>>());
}

#[test]
fn an_unknown_key_or_a_value_out_of_range_is_refused_with_one_line_before_anything_is_written() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "base.toml", &base());
    for (vary, expect) in [
        ("\"walls.frictoin\" = [0.1, 0.2]", "unknown field `frictoin`"),
        ("\"numerics.cfl\" = [0.2, -1.0]", "numerics.cfl = -1 is out of range"),
        ("\"fluid[3].max\" = [[0.1, 0.1]]", "has 1 (indices 0 to 0)"),
        ("\"numerics.cfl\" = { from = 0.1, to = 0.3 }", "needs `count`"),
        // Valid to the parser, but a periodic axis shorter than two kernel supports.
        ("\"domain.periodic\" = [[true, false]]\n\"resolution.spacing\" = [0.025]", "periodic axis"),
    ] {
        write(d.path(), "bad.toml", &format!("base = \"base.toml\"\n[vary]\n{vary}\n"));
        let o = powder(d.path(), &["sweep", "bad.toml", "-o", "study", "--local", "1"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{vary}: {}", text(&o));
        assert_eq!(err.lines().count(), 1, "{vary}: one line: {err}");
        assert!(err.contains(expect) && err.contains("bad.toml"), "{vary}: {err}");
        assert!(!d.path().join("study").exists(), "{vary}: a refused sweep leaves nothing behind");
    }
}

/// The state `powder sweep status --json` reports for every member, by name.
fn states(dir: &Path, study: &str) -> Vec<(String, String, String)> {
    let o = powder(dir, &["sweep", "status", study, "--json"]);
    assert!(o.status.success(), "{}", text(&o));
    let v: Value = serde_json::from_slice(&o.stdout).unwrap();
    v["members"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| (m["name"].as_str().unwrap().to_string(), m["state"].as_str().unwrap().to_string(), m["reason"].as_str().unwrap_or("").to_string()))
        .collect()
}

/// The pid of the `powder simulate` writing `log` (by its command line in /proc).
fn simulate_pid(log: &str) -> Option<i32> {
    for e in std::fs::read_dir("/proc").ok()? {
        let e = e.ok()?;
        let Ok(pid) = e.file_name().to_string_lossy().parse::<i32>() else { continue };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else { continue };
        let args: Vec<String> = cmd.split(|b| *b == 0).map(|a| String::from_utf8_lossy(a).into_owned()).collect();
        if args.iter().any(|a| a == "simulate") && args.iter().any(|a| a == log) {
            return Some(pid);
        }
    }
    None
}

#[test]
fn killed_members_are_found_out_and_only_they_run_again() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "base.toml", &base());
    write(d.path(), "four.toml", "base = \"base.toml\"\nbackend = \"cpu\"\noutputs = [\"render\"]\n[vary]\n\"fluid[0].max\" = [[0.04, 0.06], [0.045, 0.06], [0.05, 0.06], [0.055, 0.06]]\n");
    let sweep = Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(["sweep", "four.toml", "-o", "study", "--local", "4", "--quiet"])
        .current_dir(d.path())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let study = d.path().join("study");
    // Wait until members 1 and 2 are running (their logs locked by their writers), then
    // kill member 1 as a lost node would (SIGKILL: no outcome in its log) and stop member 2
    // as a scheduler's time limit does (SIGTERM: its log finished as interrupted).
    let (one, two) = ("001_max0.045x0.06.mcap", "002_max0.05x0.06.mcap");
    let started = std::time::Instant::now();
    loop {
        assert!(started.elapsed().as_secs() < 60, "members 1 and 2 never ran together");
        if study.join("manifest.json").exists() {
            let s = states(d.path(), "study");
            if s[1].1 == "running" && s[2].1 == "running" {
                break;
            }
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    let (p1, p2) = (simulate_pid(one).expect("member 1's simulate"), simulate_pid(two).expect("member 2's simulate"));
    unsafe {
        libc::kill(p1, libc::SIGKILL);
        libc::kill(p2, libc::SIGTERM);
    }
    let out = sweep.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(1), "members failed: {}", text(&out));
    let s = states(d.path(), "study");
    let words: Vec<&str> = s.iter().map(|(_, w, _)| w.as_str()).collect();
    assert_eq!(words, ["done", "cut off", "interrupted", "done"], "{s:?}");
    assert!(s[1].2.contains("without an outcome"), "{s:?}");
    assert!(s[2].2.contains("SIGTERM"), "{s:?}");

    let stamp = |name: &str| std::fs::metadata(study.join(name)).unwrap().modified().unwrap();
    let untouched = [stamp("000_max0.04x0.06.mcap"), stamp("003_max0.055x0.06.mcap")];
    let o = powder(d.path(), &["sweep", "four.toml", "-o", "study", "--local", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("ran 2 of 4 members here: 4 done"), "{}", text(&o));
    assert_eq!(untouched, [stamp("000_max0.04x0.06.mcap"), stamp("003_max0.055x0.06.mcap")], "the completed members were not run again");
    // Each member drew its last frame after its log.
    for m in ["000_max0.04x0.06", "001_max0.045x0.06", "002_max0.05x0.06", "003_max0.055x0.06"] {
        assert!(study.join(format!("{m}.png")).exists() && study.join(format!("{m}.done")).exists(), "{m}: render output");
    }
    // Nothing left to do.
    let o = powder(d.path(), &["sweep", "four.toml", "-o", "study"]);
    assert!(o.status.success() && text(&o).contains("none needs work: 4 done"), "{}", text(&o));
}

#[test]
fn a_diverged_member_is_failed_with_its_reason_and_runs_again_only_when_asked() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "base.toml", &base().replace("end_time = 0.5", "end_time = 0.05"));
    // A speed limit of 1 cm/s is passed within the first hundredths of a second of the
    // collapse: that member diverges by the scene's own guard.
    write(d.path(), "two.toml", "base = \"base.toml\"\nbackend = \"cpu\"\n[vary]\n\"numerics.max_speed\" = [100.0, 0.01]\n");
    let o = powder(d.path(), &["sweep", "two.toml", "-o", "study"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let s = states(d.path(), "study");
    assert_eq!(s[0].1, "done", "{s:?}");
    assert_eq!(s[1].1, "failed", "{s:?}");
    assert!(s[1].2.starts_with("diverged:") && s[1].2.contains("max_speed"), "the reason comes from the log: {s:?}");
    let o = powder(d.path(), &["sweep", "two.toml", "-o", "study"]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("none needs work: 1 done, 1 failed"), "{}", text(&o));
    let o = powder(d.path(), &["sweep", "two.toml", "-o", "study", "--retry-failed"]);
    assert!(text(&o).contains("ran 1 of 2 members here"), "{}", text(&o));
}

/// A 30-degree slope as a grid of 1 cm cells, 60 x 6 (x in [0, 0.6], z in [0, 0.06]).
fn slope_asc() -> String {
    let mut s = "ncols 60\nnrows 6\nxllcorner 2600000\nyllcorner 1200000\ncellsize 0.01\nNODATA_value -9999\n".to_string();
    for _ in 0..6 {
        let row: Vec<String> = (0..60).map(|c| format!("{:.9}", 0.3 - 30f64.to_radians().tan() * (c as f64 + 0.5) * 0.01)).collect();
        s += &(row.join(" ") + "\n");
    }
    s
}

/// A block of water (about 700 particles) collapsing onto the slope, 0.15 s.
const SLIDE: &str = r#"name = "sweep_slide"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.6, 0.4, 0.06]
periodic = [false, false, true]
[gravity]
vector = [0.0, -9.81, 0.0]
[material]
density = 1000.0
viscosity = 1.0e-6
[walls]
slip = "free-slip"
[terrain]
file = "slope.asc"
[[fluid]]
min = [0.1, 0.15, 0.0]
max = [0.18, 0.3, 0.06]
[resolution]
spacing = 0.01
[numerics]
artificial_viscosity = 0.02
[output]
end_time = 0.15
frame_every = 0.01
"#;

fn read_asc(path: &Path) -> (Vec<String>, Vec<f64>) {
    let t = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let header: Vec<String> = t.lines().take(6).map(String::from).collect();
    let values = t.lines().skip(6).flat_map(|l| l.split_whitespace().map(|v| v.parse::<f64>().unwrap()).collect::<Vec<_>>()).collect();
    (header, values)
}

#[test]
fn probability_maps_are_the_fractions_of_the_members_own_peak_rasters() {
    let d = tempfile::tempdir().unwrap();
    write(d.path(), "slide.toml", SLIDE);
    write(d.path(), "slope.asc", &slope_asc());
    write(
        d.path(),
        "friction.toml",
        "base = \"slide.toml\"\nbackend = \"cpu\"\noutputs = [\"peaks\"]\n[vary]\n\"walls.friction\" = [0.0, 0.25, 0.5]\n[peaks]\npath = \"0.1,0.03;0.55,0.03\"\nthreshold = 100.0\n[maps]\npressure = [50.0, 500.0]\nthickness = [0.01]\n",
    );
    let o = powder(d.path(), &["sweep", "friction.toml", "-o", "study", "--local", "2"]);
    assert!(o.status.success(), "{}", text(&o));
    let o = powder(d.path(), &["sweep", "collect", "study"]);
    assert!(o.status.success(), "{}", text(&o));
    assert!(text(&o).contains("3 of 3 members complete") && text(&o).contains("3 probability maps"), "{}", text(&o));
    let study = d.path().join("study");
    let names = ["000_friction0", "001_friction0.25", "002_friction0.5"];
    let mut strictly_between = 0;
    for (key, thresholds) in [("ppr", vec![50.0, 500.0]), ("pft", vec![0.01])] {
        let members: Vec<(Vec<String>, Vec<f64>)> = names.iter().map(|n| read_asc(&study.join(format!("{n}_core_{key}.asc")))).collect();
        for t in thresholds {
            let label = if t == 0.01 { "0.01".to_string() } else { format!("{t}") };
            let (header, p) = read_asc(&study.join("collect").join(format!("probability_core_{key}_{label}.asc")));
            assert_eq!(header, members[0].0, "the map has the DEM's georeference");
            assert_eq!(p.len(), 360);
            for (c, &pc) in p.iter().enumerate() {
                // Independently: the members' rasters as `powder peaks` wrote them (6
                // significant digits; no value lies that close to a threshold here).
                let k = members.iter().filter(|m| m.1[c] > t).count();
                assert!((pc - k as f64 / 3.0).abs() < 1e-6, "{key} > {t}, cell {c}: map {pc}, members {k} of 3");
                if k == 1 || k == 2 {
                    strictly_between += 1;
                }
            }
        }
    }
    assert!(strictly_between > 0, "the friction changes where the flow reaches (else the maps test nothing)");
    let csv = std::fs::read_to_string(study.join("collect/members.csv")).unwrap();
    let head: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(&head[..7], ["index", "name", "walls.friction", "state", "reason", "steps", "t_final"]);
    assert_eq!(head[7], "runout");
    assert_eq!(csv.lines().count(), 4);
    assert!(study.join("collect/runout_vs_walls-friction.png").exists());
}

#[test]
fn the_bundled_example_sweep_expands_to_its_six_members_with_their_terrain() {
    let d = tempfile::tempdir().unwrap();
    let sweep = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/sweeps/parabolic.toml");
    let o = powder(d.path(), &["sweep", sweep.to_str().unwrap(), "-o", "study", "--slurm", "--dry-run"]);
    assert!(o.status.success(), "{}", text(&o));
    let study = d.path().join("study");
    let scenes = member_scenes(&study);
    assert_eq!(scenes.len(), 6);
    assert!(study.join("inputs/terrain/parabolic_slope.asc").is_file(), "the DEM is copied beside the members");
    for s in &scenes {
        let scene = powder::scene::load(s).unwrap().scene;
        assert!(scene.walls.friction > 0.0 && scene.walls.voellmy_xi > 0.0, "{}", s.display());
    }
}
