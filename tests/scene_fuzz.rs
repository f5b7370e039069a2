//! Scene fuzzing (issue 7, docs/reliability.md): random scene files through the parser,
//! the validator, the resolver and a few solver steps. Whatever the input, powder must not
//! panic, and every rejection must be one line that names the key it is about.
//!
//! Three generators, each with a fixed case budget (proptest, deterministic seed per run
//! from proptest's default; failures are shrunk to a minimal scene and printed):
//! - mutations of every bundled scene: one to three keys set to NaN, infinities, negative,
//!   zero, huge or tiny numbers, wrong types, empty arrays, or removed, or an unknown key
//!   added;
//! - random documents built from the scene vocabulary (right keys, random values);
//! - random text (parser robustness).
//!
//! Accepted scenes small enough (up to 6000 particles) are resolved and stepped three
//! times on the CPU reference, so extreme but valid values reach the solver too; it may
//! report divergence, it may not panic.

use powder::scene::{self, resolve::Overrides};
use powder::solver::{Backend, cpu::CpuSolver};
use proptest::prelude::*;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::path::Path;
use toml::{Table, Value};

/// Every bundled scene, with its resolution made small so a case stays quick.
fn bases() -> Vec<Table> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut files: Vec<_> = std::fs::read_dir(root.join("examples"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "toml"))
        .collect();
    files.push(root.join("tests/data/tiny_dam_break.toml"));
    files.sort();
    files
        .iter()
        .map(|f| {
            let t: Table = toml::from_str(&std::fs::read_to_string(f).unwrap()).unwrap();
            // The coarsest of these resolutions that the scene accepts (a thin periodic slab
            // needs enough layers) and that is small enough to step here.
            let with = |n: i64| {
                let mut t = t.clone();
                let mut r = Table::new();
                r.insert("particles".into(), Value::Integer(n));
                t.insert("resolution".into(), Value::Table(r));
                t
            };
            let fits = |t: &Table| {
                let s = scene::parse(&toml::to_string(t).unwrap(), "base").unwrap();
                scene::resolve::plan(&s, &Overrides::default()).is_ok_and(|p| p.fluid + p.wall <= STEP_LIMIT)
            };
            [300, 1000, 2000].into_iter().map(with).find(fits).unwrap_or_else(|| with(300))
        })
        .collect()
}

#[derive(Clone, Debug)]
enum Seg {
    Key(String),
    Index(usize),
}

/// Paths of every value in `v` (tables, arrays and their elements).
fn paths(v: &Value, prefix: &mut Vec<Seg>, out: &mut Vec<Vec<Seg>>) {
    match v {
        Value::Table(t) => {
            for (k, x) in t {
                prefix.push(Seg::Key(k.clone()));
                out.push(prefix.clone());
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                prefix.push(Seg::Index(i));
                out.push(prefix.clone());
                paths(x, prefix, out);
                prefix.pop();
            }
        }
        _ => {}
    }
}

fn get_mut<'a>(v: &'a mut Value, path: &[Seg]) -> Option<&'a mut Value> {
    let mut cur = v;
    for s in path {
        cur = match (s, cur) {
            (Seg::Key(k), Value::Table(t)) => t.get_mut(k)?,
            (Seg::Index(i), Value::Array(a)) => a.get_mut(*i)?,
            _ => return None,
        };
    }
    Some(cur)
}

/// The replacement values: every kind of bad number, wrong types, empty containers.
fn replacement(i: usize, old: &Value) -> Option<Value> {
    let f = Value::Float;
    let arr = |x: f64| Value::Array(vec![f(x), f(x), f(x)]);
    let scaled = |k: f64| match old {
        Value::Float(x) => f(x * k),
        Value::Integer(n) => Value::Integer(n.saturating_mul(k as i64)),
        other => other.clone(),
    };
    Some(match i % 24 {
        0 => f(f64::NAN),
        1 => f(f64::INFINITY),
        2 => f(f64::NEG_INFINITY),
        3 => f(-1.0),
        4 => f(0.0),
        5 => f(1e308),
        6 => f(-1e308),
        7 => f(1e-300),
        8 => Value::Integer(i64::MAX),
        9 => Value::Integer(-1),
        10 => Value::Integer(0),
        11 => Value::String(String::new()),
        12 => Value::String("bogus".into()),
        13 => Value::Boolean(true),
        14 => Value::Array(vec![]),
        15 => arr(f64::NAN),
        16 => arr(1e308),
        17 => Value::Array(vec![f(1.0), f(2.0)]),
        18 => Value::Table(Table::new()),
        19 => scaled(1e6),
        20 => scaled(1e-6),
        21 => scaled(-1.0),
        22 => f(1e9),
        _ => return None, // removed
    })
}

/// Applies mutation `(path index, kind)` to `doc`; kind 24 adds an unknown key instead.
fn mutate(doc: &mut Value, (which, kind): (usize, usize), touched: &mut Vec<String>) {
    let mut all = Vec::new();
    paths(doc, &mut Vec::new(), &mut all);
    if all.is_empty() {
        return;
    }
    let path = all[which % all.len()].clone();
    for s in &path {
        if let Seg::Key(k) = s {
            touched.push(k.clone());
        }
    }
    if kind % 25 == 24 {
        if let Some(Value::Table(t)) = get_mut(doc, &path[..path.len() - 1]) {
            t.insert("not_a_key".into(), Value::Integer(1));
            touched.push("not_a_key".into());
        }
        return;
    }
    let Some((last, parent)) = path.split_last() else { return };
    let old = get_mut(doc, &path).cloned().unwrap_or(Value::Integer(0));
    match (replacement(kind, &old), get_mut(doc, parent), last) {
        (Some(v), Some(p), _) => {
            if let Some(slot) = get_mut(p, std::slice::from_ref(last)) {
                *slot = v;
            }
        }
        (None, Some(Value::Table(t)), Seg::Key(k)) => {
            t.remove(k);
        }
        (None, Some(Value::Array(a)), Seg::Index(i)) => {
            a.remove(*i);
        }
        _ => {}
    }
}

/// Names a rejection may use for a key: the touched keys, every scene section, and the
/// keys of the bundled scenes (a consequence may be reported on the key it conflicts with).
fn vocabulary() -> Vec<String> {
    let mut v: Vec<String> = ["name", "domain", "gravity", "material", "mixture", "fluid", "walls", "resolution", "numerics", "output"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for b in bases() {
        let mut all = Vec::new();
        paths(&Value::Table(b), &mut Vec::new(), &mut all);
        for p in all {
            if let Some(Seg::Key(k)) = p.last() {
                v.push(k.clone());
            }
        }
    }
    v.sort();
    v.dedup();
    v
}

/// How far the mutated scenes got: [rejected by the parser or validator, by the plan, by
/// the resolver, accepted but too large to step here, stepped on the CPU].
static STAGES: [AtomicUsize; 5] = [const { AtomicUsize::new(0) }; 5];

/// Scenes up to this many particles are resolved and stepped.
const STEP_LIMIT: u64 = 6000;

/// A directory holding the bundled scenes' terrains and release outlines, where each case
/// is written as a scene file and loaded the way `powder simulate` loads it (so the
/// terrain, release and reference rules are fuzzed too).
fn scene_dir() -> &'static Path {
    static DIR: std::sync::OnceLock<tempfile::TempDir> = std::sync::OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tempfile::tempdir().unwrap();
        let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("examples/terrain");
        std::fs::create_dir(dir.path().join("terrain")).unwrap();
        for e in std::fs::read_dir(src).unwrap() {
            let e = e.unwrap();
            std::fs::copy(e.path(), dir.path().join("terrain").join(e.file_name())).unwrap();
        }
        dir
    })
    .path()
}

/// Parser, validator, terrain and release files, resolver and three solver steps. `Err`
/// is the rejection's message, with the case's file named `fuzz.toml`.
fn pipeline(text: &str, stages: Option<&[AtomicUsize; 5]>) -> Result<(), String> {
    static CASE: AtomicUsize = AtomicUsize::new(0);
    let stage = |i: usize| stages.map(|s| s[i].fetch_add(1, Relaxed));
    let dir = scene_dir();
    let path = dir.join(format!("case{}.toml", CASE.fetch_add(1, Relaxed)));
    std::fs::write(&path, text).unwrap();
    let loaded = scene::load(&path);
    std::fs::remove_file(&path).unwrap();
    let s = loaded.map_err(|e| {
        stage(0);
        e.to_string().replace(&path.display().to_string(), "fuzz.toml")
    })?.scene;
    let ov = Overrides::default();
    // As `powder simulate` reports them: the resolver's messages after the file name.
    let in_file = |e: powder::Error| format!("fuzz.toml: {e}");
    let plan = scene::resolve::plan(&s, &ov).map_err(|e| {
        stage(1);
        in_file(e)
    })?;
    if plan.fluid + plan.wall > STEP_LIMIT {
        stage(3);
        return Ok(());
    }
    let res = scene::resolve(&s, &ov).map_err(|e| {
        stage(2);
        in_file(e)
    })?;
    stage(4);
    let mut cpu = CpuSolver::new(&res);
    // Divergence is an allowed outcome here; a panic is not.
    let _ = cpu.advance(0.0, res.end_time, 3);
    let _ = cpu.reduce();
    Ok(())
}

/// Runs `text` through the pipeline and checks the contract; `touched` are the keys the
/// generator changed.
fn check(text: &str, touched: &[String], vocab: &[String], stages: Option<&[AtomicUsize; 5]>) -> Result<(), TestCaseError> {
    let out = catch_unwind(AssertUnwindSafe(|| pipeline(text, stages)));
    let Ok(result) = out else {
        return Err(TestCaseError::fail(format!("panic on this scene:\n{text}")));
    };
    if let Err(msg) = result {
        prop_assert!(!msg.contains('\n'), "rejection is not one line: {msg:?}\n{text}");
        prop_assert!(msg.starts_with("fuzz.toml") || msg.contains("--"), "rejection does not name the file: {msg}");
        let names = |k: &String| msg.contains(k.as_str());
        prop_assert!(
            touched.iter().any(names) || vocab.iter().any(|k| k.len() > 2 && msg.contains(k.as_str())),
            "rejection names no key: {msg}\n{text}"
        );
    }
    Ok(())
}

fn config(cases: u32) -> ProptestConfig {
    ProptestConfig { cases, failure_persistence: None, ..ProptestConfig::default() }
}

const MUTATION_CASES: u32 = 4000;
const SCALING_CASES: u32 = 1500;

#[test]
fn mutated_bundled_scenes() {
    mutated_bundled_scenes_cases();
    scaled_bundled_scenes_cases();
    let n: Vec<usize> = STAGES.iter().map(|s| s.load(Relaxed)).collect();
    eprintln!(
        "{} mutated scenes: {} rejected by the parser/validator, {} by the plan, {} by the resolver, {} too large to step here, {} stepped",
        n.iter().sum::<usize>(), n[0], n[1], n[2], n[3], n[4]
    );
    // The generator must reach every stage, or the fuzzing tests less than it claims.
    // (Most bad values are rightly refused by the validator; a hundred stepped scenes is
    // the floor that keeps the solver in the test.)
    assert!(n[0] > 0 && n[1] > 0 && n[4] >= 100, "stages {n:?}");
}

proptest! {
    #![proptest_config(config(MUTATION_CASES))]
    fn mutated_bundled_scenes_cases(base in 0usize..64, muts in prop::collection::vec((any::<usize>(), 0usize..25), 1..=3)) {
        let bases = bases();
        let mut doc = Value::Table(bases[base % bases.len()].clone());
        let mut touched = Vec::new();
        for m in muts {
            mutate(&mut doc, m, &mut touched);
        }
        let text = toml::to_string(&doc).unwrap_or_default();
        check(&text, &touched, &vocabulary(), Some(&STAGES))?;
    }
}

/// Multiplies the number at `path index` by 10^e (sign flipped when `negate`), keeping
/// integers integers: extreme but often valid scenes, for the resolver and the solver.
fn scale(doc: &mut Value, which: usize, e: f64, negate: bool, touched: &mut Vec<String>) {
    let mut all = Vec::new();
    paths(doc, &mut Vec::new(), &mut all);
    let numeric: Vec<_> = all.into_iter().filter(|p| matches!(get_mut(doc, p), Some(Value::Float(_) | Value::Integer(_)))).collect();
    if numeric.is_empty() {
        return;
    }
    let path = &numeric[which % numeric.len()];
    touched.extend(path.iter().filter_map(|s| if let Seg::Key(k) = s { Some(k.clone()) } else { None }));
    let k = 10f64.powf(e) * if negate { -1.0 } else { 1.0 };
    match get_mut(doc, path) {
        Some(Value::Float(x)) => *x *= k,
        Some(Value::Integer(n)) => *n = ((*n as f64) * k).clamp(i64::MIN as f64, i64::MAX as f64) as i64,
        _ => {}
    }
}

proptest! {
    #![proptest_config(config(SCALING_CASES))]
    fn scaled_bundled_scenes_cases(
        base in 0usize..64,
        muts in prop::collection::vec((any::<usize>(), -4.0f64..4.0, prop::bool::weighted(0.1)), 1..=3),
    ) {
        let bases = bases();
        let mut doc = Value::Table(bases[base % bases.len()].clone());
        let mut touched = Vec::new();
        for (which, e, negate) in muts {
            scale(&mut doc, which, e, negate, &mut touched);
        }
        let text = toml::to_string(&doc).unwrap_or_default();
        check(&text, &touched, &vocabulary(), Some(&STAGES))?;
    }
}

/// A random value for a scene key: numbers of every size and sign, strings, arrays.
fn any_value() -> impl Strategy<Value = Value> {
    let leaf = prop_oneof![
        any::<f64>().prop_map(Value::Float),
        prop_oneof![Just(0.0), Just(1.0), Just(-1.0), Just(0.05), Just(9.81), Just(1000.0)].prop_map(Value::Float),
        any::<i64>().prop_map(Value::Integer),
        (0i64..5000).prop_map(Value::Integer),
        "[a-z-]{0,12}".prop_map(Value::String),
        any::<bool>().prop_map(Value::Boolean),
    ];
    leaf.prop_recursive(2, 8, 4, |inner| prop::collection::vec(inner, 0..4).prop_map(Value::Array))
}

proptest! {
    #![proptest_config(config(600))]
    #[test]
    fn random_documents_from_the_scene_vocabulary(
        entries in prop::collection::vec((0usize..10, 0usize..200, any_value()), 0..24),
    ) {
        let sections = ["domain", "gravity", "material", "mixture", "fluid", "walls", "resolution", "numerics", "output", "name"];
        let vocab = vocabulary();
        let mut doc = Table::new();
        doc.insert("name".into(), Value::String("fuzz".into()));
        let mut touched = Vec::new();
        for (s, k, v) in entries {
            let (section, key) = (sections[s], vocab[k % vocab.len()].clone());
            touched.push(section.to_string());
            touched.push(key.clone());
            if section == "name" {
                doc.insert("name".into(), v);
                continue;
            }
            let entry = doc.entry(section).or_insert_with(|| {
                if section == "fluid" { Value::Array(vec![Value::Table(Table::new())]) } else { Value::Table(Table::new()) }
            });
            let table = match entry {
                Value::Array(a) => a.first_mut(),
                other => Some(other),
            };
            if let Some(Value::Table(t)) = table {
                t.insert(key, v);
            }
        }
        let text = toml::to_string(&Value::Table(doc)).unwrap_or_default();
        check(&text, &touched, &vocab, None)?;
    }
}

proptest! {
    #![proptest_config(config(600))]
    #[test]
    fn random_text(text in "(\\PC|\n|\\[|\\]|=|\"){0,200}") {
        let out = catch_unwind(|| scene::parse(&text, "fuzz.toml").map(|_| ()).map_err(|e| e.to_string()));
        let Ok(result) = out else {
            return Err(TestCaseError::fail(format!("panic on: {text:?}")));
        };
        if let Err(msg) = result {
            prop_assert!(!msg.contains('\n'), "rejection is not one line: {msg:?}");
            prop_assert!(msg.starts_with("fuzz.toml"), "{msg}");
        }
    }
}

