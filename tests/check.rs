//! Golden curves in CI: `powder golden` and `powder check` through the real binary.
//!
//! - Every bundled example (tests/golden/scenes.txt) runs at CI size on the GPU path and
//!   must stay inside its committed golden, made on Mesa lavapipe (what CI runs).
//! - The CPU reference (f64) must pass the same goldens (made in f32): the bands are sized
//!   for that (see src/check/defaults.rs for the measured f32/f64 differences).
//! - A golden passes on the log it was made from with zero deviation; a perturbed scene
//!   fails with exit 1 and names the curves that moved; a golden of another scene, a log
//!   too short, a curve the log lacks, a damaged golden: exit 2 with one line.
//! - Reruns are byte-identical (GPU and CPU), and so are goldens made from them.
//!
//! The GPU runs take most of the time (about 30 s on 2 cores); the CPU reference runs
//! the perturbed and refused cases, which only need a log.
//!
//! When a golden test fails after a change that is meant to move a result, regenerate the
//! goldens with `bash scripts/update_goldens.sh` and review the diff.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::{Mutex, OnceLock};

use serde_json::Value;

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn powder(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder"))
        .args(args)
        .current_dir(dir)
        .env("SOURCE_DATE_EPOCH", "1700000000")
        .output()
        .expect("powder runs")
}

fn out(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn err(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// One line of tests/golden/scenes.txt.
#[derive(Clone, Debug)]
struct CiScene {
    name: String,
    scene: String,
    simulate: Vec<String>,
}

fn ci_scenes() -> Vec<CiScene> {
    let text = std::fs::read_to_string(repo().join("tests/golden/scenes.txt"))
        .expect("tests/golden/scenes.txt");
    let mut v = Vec::new();
    for line in text.lines() {
        let line = line.split('#').next().unwrap_or("");
        if line.trim().is_empty() {
            continue;
        }
        // Golden options after a `|` are for scripts/update_goldens.sh only.
        let sim = line.split('|').next().unwrap_or("");
        let mut words = sim.split_whitespace().map(String::from);
        let name = words.next().unwrap();
        let scene = words.next().expect("a scene after the name");
        v.push(CiScene {
            name,
            scene,
            simulate: words.collect(),
        });
    }
    let names: Vec<&str> = v.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        names,
        ["dam_break", "hydrostatic", "inclined_slide", "poiseuille", "lock_exchange"],
        "the single-phase examples and the lock exchange (the mixture) have goldens; the thesis \
         scenes and the powder cloud are run by tests/thesis_scenes.rs and tests/mixture.rs"
    );
    v
}

fn ci_scene(name: &str) -> CiScene {
    ci_scenes().into_iter().find(|s| s.name == name).unwrap()
}

fn golden_path(name: &str) -> PathBuf {
    repo().join("tests/golden").join(format!("{name}.json"))
}

/// Scratch space for the whole test binary, kept until the process ends.
fn scratch() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
    DIR.get_or_init(|| tempfile::tempdir().unwrap()).path()
}

/// Runs `scene` (a path relative to the repo, or absolute) with the CI options of `ci`,
/// where `extra` (option, value pairs) replaces or adds options, into `dir/file`.
fn simulate(
    ci: &CiScene,
    scene: &Path,
    backend: &str,
    extra: &[&str],
    dir: &Path,
    file: &str,
) -> (PathBuf, Output) {
    let scene = repo().join(scene);
    let mut args: Vec<&str> = vec![
        "simulate",
        scene.to_str().unwrap(),
        "-o",
        file,
        "--backend",
        backend,
        "--quiet",
    ];
    let mut opts = ci.simulate.iter().map(String::as_str);
    while let Some(o) = opts.next() {
        let value = opts.next().expect("CI options come as option value pairs");
        if !extra.chunks(2).any(|p| p[0] == o) {
            args.extend([o, value]);
        }
    }
    args.extend_from_slice(extra);
    let o = powder(dir, &args);
    (dir.join(file), o)
}

/// A CPU log of a CI scene, made once per test binary and shared between tests.
fn cpu_log(name: &str) -> PathBuf {
    static LOGS: OnceLock<Mutex<HashMap<String, PathBuf>>> = OnceLock::new();
    let mut logs = LOGS
        .get_or_init(Default::default)
        .lock()
        .unwrap_or_else(|e| e.into_inner());
    if let Some(p) = logs.get(name) {
        return p.clone();
    }
    let ci = ci_scene(name);
    let (p, o) = simulate(
        &ci,
        Path::new(&ci.scene),
        "cpu",
        &[],
        scratch(),
        &format!("{name}_cpu.mcap"),
    );
    assert_eq!(o.status.code(), Some(0), "{name} on the CPU: {}", err(&o));
    logs.insert(name.to_string(), p.clone());
    p
}

/// A CI scene with its scene text edited (replace pairs), run on the CPU.
fn perturbed_cpu_log(
    name: &str,
    edits: &[(&str, &str)],
    extra: &[&str],
    file: &str,
) -> (PathBuf, Output) {
    let ci = ci_scene(name);
    let mut text = std::fs::read_to_string(repo().join(&ci.scene)).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "{} has no `{from}` to edit", ci.scene);
        text = text.replacen(from, to, 1);
    }
    let scene = scratch().join(format!("{file}.toml"));
    std::fs::write(&scene, text).unwrap();
    simulate(&ci, &scene, "cpu", extra, scratch(), file)
}

fn check_json(log: &Path, golden: &Path, extra: &[&str]) -> (Output, Value) {
    let mut args = vec![
        "check",
        log.to_str().unwrap(),
        "--golden",
        golden.to_str().unwrap(),
        "--json",
    ];
    args.extend_from_slice(extra);
    let o = powder(scratch(), &args);
    let v: Value = serde_json::from_str(&out(&o)).unwrap_or(Value::Null);
    (o, v)
}

/// Worst band use per curve, for the test log.
fn worst_summary(r: &Value) -> String {
    r["curves"]
        .as_array()
        .map(|cs| {
            cs.iter()
                .map(|c| {
                    format!(
                        "{} {:.3}",
                        c["name"].as_str().unwrap_or(""),
                        c["worst"]["band_units"]
                            .as_f64()
                            .map_or(f64::INFINITY, f64::abs)
                    )
                })
                .collect::<Vec<_>>()
                .join(", ")
        })
        .unwrap_or_default()
}

fn failed_curves(r: &Value) -> Vec<String> {
    r["failed_curves"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect()
}

/// Exit 2 with exactly one line on stderr containing every `expect`.
fn assert_refused(o: &Output, expect: &[&str]) {
    let e = err(o);
    assert_eq!(o.status.code(), Some(2), "stdout: {}\nstderr: {e}", out(o));
    assert_eq!(e.trim_end().lines().count(), 1, "one line expected: {e}");
    assert!(!e.contains("panicked"), "{e}");
    for x in expect {
        assert!(e.contains(x), "`{x}` not in: {e}");
    }
}

/// The CI step: every bundled example on the GPU path against its committed golden. The
/// Poiseuille run is made twice to show that reruns give the same bytes.
#[test]
fn bundled_goldens_pass_on_the_gpu_path() {
    for ci in ci_scenes() {
        let dir = tempfile::tempdir().unwrap();
        let started = std::time::Instant::now();
        let (log, o) = simulate(
            &ci,
            Path::new(&ci.scene),
            "gpu",
            &[],
            dir.path(),
            "run.mcap",
        );
        assert_eq!(o.status.code(), Some(0), "{}: {}", ci.name, err(&o));
        let secs = started.elapsed().as_secs_f64();
        let (o, r) = check_json(&log, &golden_path(&ci.name), &[]);
        if o.status.code() != Some(0) {
            let text = powder(
                scratch(),
                &[
                    "check",
                    log.to_str().unwrap(),
                    "--golden",
                    golden_path(&ci.name).to_str().unwrap(),
                ],
            );
            panic!(
                "{} left its golden (exit {:?}): {}\n{}\nIf the change is meant to move this result, \
                 regenerate with `bash scripts/update_goldens.sh {}` and review the diff.",
                ci.name,
                o.status.code(),
                err(&o),
                out(&text),
                ci.name
            );
        }
        eprintln!(
            "{}: GPU run {secs:.1} s, worst band use: {}",
            ci.name,
            worst_summary(&r)
        );
        if ci.name == "poiseuille" {
            let again = tempfile::tempdir().unwrap();
            let (log2, o) = simulate(
                &ci,
                Path::new(&ci.scene),
                "gpu",
                &[],
                again.path(),
                "run.mcap",
            );
            assert_eq!(o.status.code(), Some(0), "{}", err(&o));
            assert!(
                std::fs::read(&log).unwrap() == std::fs::read(&log2).unwrap(),
                "two GPU runs of one scene differ"
            );
        }
    }
}

/// The CPU reference (f64) passes the goldens made on the GPU path (f32).
#[test]
fn cpu_reference_passes_the_gpu_goldens() {
    for ci in ci_scenes() {
        let log = cpu_log(&ci.name);
        let (o, r) = check_json(&log, &golden_path(&ci.name), &[]);
        assert_eq!(
            o.status.code(),
            Some(0),
            "{}: the CPU reference left the GPU golden: {}\n{}",
            ci.name,
            err(&o),
            out(&o)
        );
        assert_eq!(r["golden_made_on"]["precision"], "f32");
        assert_eq!(r["log_made_on"]["precision"], "f64");
        eprintln!(
            "{}: CPU vs GPU golden, worst band use: {}",
            ci.name,
            worst_summary(&r)
        );
    }
}

/// A golden passes on its own log with zero deviation, is deterministic, and follows the
/// schema.
#[test]
fn check_passes_on_the_log_it_was_made_from() {
    let log = cpu_log("dam_break");
    let dir = tempfile::tempdir().unwrap();
    let g1 = dir.path().join("g1.json");
    let g2 = dir.path().join("g2.json");
    for g in [&g1, &g2] {
        let o = powder(
            dir.path(),
            &["golden", log.to_str().unwrap(), "-o", g.to_str().unwrap()],
        );
        assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    }
    assert!(
        std::fs::read(&g1).unwrap() == std::fs::read(&g2).unwrap(),
        "golden is not deterministic"
    );
    let (o, r) = check_json(&log, &g1, &[]);
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    assert_eq!(r["result"], "pass");
    assert_eq!(r["scene"]["same_hash"], true);
    for c in r["curves"].as_array().unwrap() {
        assert_eq!(c["worst"]["deviation"], 0.0, "{}", c["name"]);
        assert_eq!(c["interpolated_samples"], 0);
    }
    let names: Vec<&str> = r["curves"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "total_mass",
            "density_error_max",
            "density_error_mean",
            "kinetic_energy",
            "potential_energy",
            "internal_energy",
            "total_energy",
            "max_speed",
            "front_position"
        ]
    );
    // The text report says pass too.
    let o = powder(
        dir.path(),
        &[
            "check",
            log.to_str().unwrap(),
            "--golden",
            g1.to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(0));
    assert!(
        out(&o).contains("result    pass: all 9 curves inside their band"),
        "{}",
        out(&o)
    );

    // Options: named curves, per-curve and global tolerances, time shift.
    let g3 = dir.path().join("g3.json");
    let o = powder(
        dir.path(),
        &[
            "golden",
            log.to_str().unwrap(),
            "-o",
            g3.to_str().unwrap(),
            "--curves",
            "kinetic_energy,dt",
            "--rtol",
            "0.1",
            "--rtol",
            "dt=0.5",
            "--atol",
            "kinetic_energy=1e-6",
            "--time-shift",
            "0.001",
        ],
    );
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let g: Value = serde_json::from_str(&std::fs::read_to_string(&g3).unwrap()).unwrap();
    let c = &g["curves"];
    assert_eq!(
        (c[0]["name"].as_str(), c[1]["name"].as_str()),
        (Some("kinetic_energy"), Some("dt"))
    );
    assert_eq!(c[0]["tolerance"]["rtol"], 0.1);
    assert_eq!(c[0]["tolerance"]["atol"], 1e-6);
    assert_eq!(c[1]["tolerance"]["rtol"], 0.5);
    assert_eq!(c[1]["tolerance"]["time_shift"], 0.001);
    assert_eq!(c[0]["unit"], "J");

    // Every committed golden and the fresh one follow the JSON Schema, checked by Python's
    // jsonschema (the Rust side checks the schema against the structs).
    let mut files: Vec<PathBuf> = ci_scenes().iter().map(|s| golden_path(&s.name)).collect();
    files.push(g1.clone());
    validate_with_python(&files);
}

/// Validates `files` against schemas/golden.schema.json with Python's jsonschema. CI
/// installs it (scripts/setup.sh: tests/python/requirements.txt), so a missing python3 or
/// jsonschema fails the test with one line saying what to install, rather than passing
/// with the schema unchecked.
fn validate_with_python(files: &[PathBuf]) {
    const INSTALL: &str = "python3 -m pip install -r tests/python/requirements.txt";
    let script = "import json,sys,jsonschema\n\
        s=json.load(open(sys.argv[1]))\n\
        jsonschema.Draft202012Validator.check_schema(s)\n\
        v=jsonschema.Draft202012Validator(s)\n\
        for f in sys.argv[2:]:\n    v.validate(json.load(open(f)))\n";
    let mut cmd = Command::new("python3");
    cmd.arg("-c")
        .arg(script)
        .arg(repo().join("schemas/golden.schema.json"));
    cmd.args(files);
    match cmd.output() {
        Ok(o) if o.status.success() => {}
        Ok(o) if err(&o).contains("No module named 'jsonschema'") => panic!(
            "python3 has no jsonschema module, needed to validate the goldens against \
             schemas/golden.schema.json: {INSTALL}"
        ),
        Ok(o) => panic!(
            "golden files do not follow schemas/golden.schema.json: {}",
            err(&o)
        ),
        Err(e) => panic!(
            "cannot run python3 ({e}), needed to validate the goldens against \
             schemas/golden.schema.json: install Python 3, then {INSTALL}"
        ),
    }
}

/// Viscosity x2 in Poiseuille flow (viscosity-driven) and artificial viscosity x5 in the dam
/// break (pressure-driven) move curves far outside the bands: exit 1, the curves named.
#[test]
fn perturbed_scenes_fail_and_name_the_curve() {
    let (log, o) = perturbed_cpu_log(
        "poiseuille",
        &[("viscosity = 1.0e-6", "viscosity = 2.0e-6")],
        &[],
        "pois_nu2.mcap",
    );
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let png = scratch().join("pois_nu2.png");
    let (o, r) = check_json(
        &log,
        &golden_path("poiseuille"),
        &["--plot", png.to_str().unwrap()],
    );
    assert_eq!(o.status.code(), Some(1), "{}\n{}", err(&o), out(&o));
    let e = err(&o);
    assert_eq!(e.trim_end().lines().count(), 1, "{e}");
    assert!(
        e.contains("check failed") && e.contains("kinetic_energy"),
        "{e}"
    );
    let failed = failed_curves(&r);
    assert!(
        failed.contains(&"kinetic_energy".to_string()) && failed.contains(&"max_speed".to_string()),
        "{failed:?}"
    );
    assert!(!failed.contains(&"total_mass".to_string()), "{failed:?}");
    let diffs = r["scene"]["parameter_differences"].as_array().unwrap();
    assert!(
        diffs
            .iter()
            .any(|d| d["path"] == "scene.material.viscosity"),
        "{diffs:?}"
    );
    let ke = r["curves"]
        .as_array()
        .unwrap()
        .iter()
        .find(|c| c["name"] == "kinetic_energy")
        .unwrap();
    assert!(ke["first_outside"]["t"].as_f64().unwrap() > 0.0);
    assert!(
        ke["worst"]["relative_deviation"].as_f64().unwrap() < -0.1,
        "{ke}"
    );
    // The picture: a PNG, 1120 pixels wide, one row per curve of the golden (its 9: mass,
    // the two density errors, the four energies, the largest speed, the front).
    let bytes = std::fs::read(&png).expect("--plot wrote the PNG");
    assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
    let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
    let height = u32::from_be_bytes(bytes[20..24].try_into().unwrap());
    let rows = std::fs::read_to_string(golden_path("poiseuille")).unwrap().matches("\"tolerance\"").count() as u32;
    assert_eq!(rows, 9, "the poiseuille golden's curves");
    assert_eq!((width, height), (1120, 56 + rows * 250));

    // The text report names the curve, the first time outside, value vs expected.
    let o = powder(
        scratch(),
        &[
            "check",
            log.to_str().unwrap(),
            "--golden",
            golden_path("poiseuille").to_str().unwrap(),
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    let text = out(&o);
    assert!(
        text.contains("FAIL kinetic_energy:") && text.contains("first outside at t = "),
        "{text}"
    );
    assert!(
        text.contains("vs expected")
            && text.contains("parameters differ from the golden's: scene.material.viscosity"),
        "{text}"
    );

    // Under --strict-scene a changed parameter is refused instead.
    let (o, _) = check_json(&log, &golden_path("poiseuille"), &["--strict-scene"]);
    assert_refused(&o, &["--strict-scene", "scene.material.viscosity"]);

    let (log, o) = perturbed_cpu_log(
        "dam_break",
        &[("dissipation = \"riemann\"", "artificial_viscosity = 0.1")],
        &[],
        "dam_av.mcap",
    );
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let (o, r) = check_json(&log, &golden_path("dam_break"), &[]);
    assert_eq!(o.status.code(), Some(1), "{}\n{}", err(&o), out(&o));
    // The peak compression moves most (35 %, 12 times the band); the energies move by
    // about 1 %, just outside theirs, so only the clear one is asserted.
    let failed = failed_curves(&r);
    assert!(
        failed.contains(&"density_error_max".to_string()),
        "{failed:?}"
    );
    assert!(!failed.contains(&"total_mass".to_string()), "{failed:?}");
    assert!(err(&o).contains("density_error_max"), "{}", err(&o));
}

/// Unusable input: exit 2 and one line that says what is wrong.
#[test]
fn unusable_input_is_refused_with_exit_2() {
    // A golden made for another scene.
    let hydro = cpu_log("hydrostatic");
    let (o, _) = check_json(&hydro, &golden_path("dam_break"), &[]);
    assert_refused(
        &o,
        &[
            "dam_break",
            "hydrostatic",
            "not the same scene",
            "scene.name",
        ],
    );

    // A log shorter than the golden.
    let (short, o) = perturbed_cpu_log("poiseuille", &[], &["--until", "0.02"], "pois_short.mcap");
    assert_eq!(o.status.code(), Some(0), "{}", err(&o));
    let (o, _) = check_json(&short, &golden_path("poiseuille"), &[]);
    assert_refused(&o, &["ends at t = 0.02 s", "--until 0.05"]);

    // A curve the log does not have.
    let pois = cpu_log("poiseuille");
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(golden_path("poiseuille")).unwrap();
    let renamed = dir.path().join("renamed.json");
    std::fs::write(
        &renamed,
        text.replacen("\"name\": \"max_speed\"", "\"name\": \"cloud_height\"", 1),
    )
    .unwrap();
    let (o, _) = check_json(&pois, &renamed, &[]);
    assert_refused(&o, &["no diagnostic \"cloud_height\""]);

    // Damaged or foreign goldens, a missing log.
    let cases: [(&str, &str, &str); 4] = [
        ("notjson.json", "{ \"format\": ", "is not JSON"),
        ("foreign.json", "{\"hello\": 1}", "not a powder golden file"),
        (
            "future.json",
            "{\"format\": \"powder.golden\", \"version\": 9}",
            "format version 9",
        ),
        (
            "short.json",
            &text.replacen("\"values\": [", "\"values\": [1.0,", 1),
            "values for",
        ),
    ];
    for (file, body, expect) in cases {
        let p = dir.path().join(file);
        std::fs::write(&p, body).unwrap();
        let (o, _) = check_json(&pois, &p, &[]);
        assert_refused(&o, &[expect, file]);
    }
    let (o, _) = check_json(
        &dir.path().join("missing.mcap"),
        &golden_path("poiseuille"),
        &[],
    );
    assert_refused(&o, &["cannot read log", "missing.mcap"]);

    // `powder golden` with a curve the log lacks, or a unit-less --atol.
    let g = dir.path().join("g.json");
    let o = powder(
        dir.path(),
        &[
            "golden",
            pois.to_str().unwrap(),
            "-o",
            g.to_str().unwrap(),
            "--curves",
            "kinetic_energy,nope",
        ],
    );
    assert_refused(&o, &["no diagnostic \"nope\"", "kinetic_energy"]);
    let o = powder(
        dir.path(),
        &[
            "golden",
            pois.to_str().unwrap(),
            "-o",
            g.to_str().unwrap(),
            "--atol",
            "0.1",
        ],
    );
    assert_refused(&o, &["--atol 0.1", "CURVE=VALUE"]);
    assert!(!g.exists());
}

/// A run that diverges before the golden's end fails the check (exit 1); it cannot be
/// made a golden (exit 2).
#[test]
fn a_diverged_run_fails_the_check() {
    // The Poiseuille flow passes 1e-6 m/s at about t = 0.01 s; call that divergence.
    let (log, o) = perturbed_cpu_log(
        "poiseuille",
        &[("[numerics]\n", "[numerics]\nmax_speed = 1.0e-6\n")],
        &[],
        "pois_div.mcap",
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "the run should diverge: {}",
        err(&o)
    );
    let (o, r) = check_json(&log, &golden_path("poiseuille"), &[]);
    assert_eq!(o.status.code(), Some(1), "{}\n{}", err(&o), out(&o));
    assert!(err(&o).contains("diverged"), "{}", err(&o));
    assert!(r["diverged_early"]["t"].as_f64().unwrap() < 0.05);
    let dir = tempfile::tempdir().unwrap();
    let o = powder(
        dir.path(),
        &["golden", log.to_str().unwrap(), "-o", "g.json"],
    );
    assert_refused(&o, &["diverged", "completed run"]);
}

/// The CPU reference gives the same bytes twice, and so the same golden.
#[test]
fn cpu_reruns_are_byte_identical() {
    let ci = ci_scene("poiseuille");
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (la, oa) = simulate(&ci, Path::new(&ci.scene), "cpu", &[], a.path(), "run.mcap");
    let (lb, ob) = simulate(&ci, Path::new(&ci.scene), "cpu", &[], b.path(), "run.mcap");
    assert_eq!((oa.status.code(), ob.status.code()), (Some(0), Some(0)));
    assert!(
        std::fs::read(&la).unwrap() == std::fs::read(&lb).unwrap(),
        "two CPU runs differ"
    );
}
