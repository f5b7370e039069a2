//! Scene fuzzing (issue 7, docs/reliability.md): random scene files through the parser,
//! the validator, the resolver and a few solver steps. Whatever the input, powder must not
//! panic, and every rejection must be one line that names the key it is about: the key the
//! generator broke (the path it mutated, as messages write it: `fluid[0].min[1]`), a key
//! holding it, or the section it conflicts with (`names_key`, `names_broken`).
//!
//! Four generators, each with a fixed case budget and a fixed seed (`SEED`: the same cases
//! on every run, so the stage counts printed are comparable from run to run and a failure
//! comes back; failures are shrunk to a minimal scene and printed):
//! - mutations of every bundled scene: one to three keys set to NaN, infinities, negative,
//!   zero, huge or tiny numbers, wrong types, empty arrays, or removed, or an unknown key
//!   added;
//! - scalings of every bundled scene: one to three numbers multiplied by up to 10^±4
//!   (extreme but often valid scenes, for the resolver and the solver);
//! - random documents built from the scene vocabulary (right keys, random values);
//! - random text (parser robustness).
//!
//! Accepted scenes small enough (up to 10000 particles, walls included) are resolved and
//! stepped three times on the CPU reference, so extreme but valid values reach the solver
//! too; it may report divergence, it may not panic.

use powder::scene::{self, resolve::Overrides};
use powder::solver::{Backend, cpu::CpuSolver};
use proptest::prelude::*;
use proptest::test_runner::{RngAlgorithm, RngSeed};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicUsize, Ordering::Relaxed};
use std::path::Path;
use toml::{Table, Value};

/// Every bundled scene at the coarsest of a few resolutions that it accepts as it is,
/// loaded the way `pipeline` loads a case (a thin periodic slab needs enough layers across
/// for two kernel supports): one small enough is stepped, a larger one is still validated
/// and planned. A base refused at every resolution fails here, since its mutations would all
/// end at that one refusal (five of them did, at a 300-particle fallback, before this was
/// checked). Computed once.
fn bases() -> &'static [Table] {
    static BASES: OnceLock<Vec<Table>> = OnceLock::new();
    BASES.get_or_init(|| {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let mut files: Vec<_> = std::fs::read_dir(root.join("examples"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|e| e == "toml"))
            .collect();
        files.push(root.join("tests/data/tiny_dam_break.toml"));
        files.sort();
        let mut sizes = Vec::new();
        let bases = files
            .iter()
            .map(|f| {
                let t: Table = toml::from_str(&std::fs::read_to_string(f).unwrap()).unwrap();
                let with = |n: i64| {
                    let mut t = t.clone();
                    let mut r = Table::new();
                    r.insert("particles".into(), Value::Integer(n));
                    t.insert("resolution".into(), Value::Table(r));
                    t
                };
                let plan = |t: &Table| {
                    let path = scene_dir().join("base.toml");
                    std::fs::write(&path, toml::to_string(t).unwrap()).unwrap();
                    let s = scene::load(&path).map_err(|e| e.to_string())?.scene;
                    scene::resolve::plan(&s, &Overrides::default()).map(|p| p.fluid + p.wall).map_err(|e| e.to_string())
                };
                let mut refused = String::new();
                for n in [300, 1000, 2000, 4000, 8000, 16000, 32000] {
                    match plan(&with(n)) {
                        Ok(total) => {
                            sizes.push(format!("{} {total}", f.file_stem().unwrap().to_string_lossy()));
                            return with(n);
                        }
                        Err(e) => refused = e,
                    }
                }
                panic!("{}: refused unmutated at every resolution tried, up to 32000 particles: {refused}", f.display())
            })
            .collect();
        eprintln!("bases, particles with walls (stepped up to {STEP_LIMIT}): {}", sizes.join(", "));
        bases
    })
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
/// `touched` gets the path of the key it broke, as messages write it (`dotted`).
fn mutate(doc: &mut Value, (which, kind): (usize, usize), touched: &mut Vec<String>) {
    let mut all = Vec::new();
    paths(doc, &mut Vec::new(), &mut all);
    if all.is_empty() {
        return;
    }
    let path = all[which % all.len()].clone();
    if kind % 25 == 24 {
        let parent = &path[..path.len() - 1];
        if let Some(Value::Table(t)) = get_mut(doc, parent) {
            t.insert("not_a_key".into(), Value::Integer(1));
            let mut added = parent.to_vec();
            added.push(Seg::Key("not_a_key".into()));
            touched.push(dotted(&added));
        }
        return;
    }
    let Some((last, parent)) = path.split_last() else { return };
    let old = get_mut(doc, &path).cloned().unwrap_or(Value::Integer(0));
    let new = replacement(kind, &old);
    // An element removed from an array moves the ones after it: the array is what broke
    // (`fluid[0].max[2]` is reported when `fluid[0].max[0]` goes).
    let removed_element = new.is_none() && matches!(last, Seg::Index(_));
    touched.push(dotted(if removed_element { parent } else { &path }));
    match (new, get_mut(doc, parent), last) {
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

/// A path as powder's messages write a key: `fluid[0].min[1]`, `walls.plane[0].normal`.
fn dotted(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) if s.is_empty() => s.push_str(k),
            Seg::Key(k) => {
                s.push('.');
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// Whether `msg` names the key at `path` (dotted), as a whole word: the path itself (or a
/// part of it: `fluid[0].velocity[2]` for `fluid[0].velocity`), a key that holds it named as
/// itself (`fluid[0].min` for `fluid[0].min[1]`, `fluid[0]` for `fluid[0].min`, the section
/// for a consequence reported on the key it conflicts with: `fluid[0] spans ..., outside
/// the domain` for `domain.max[0]`), either as the TOML parser spells a key in an array of
/// tables (`fluid.max` for `fluid[0].max`), or its last key in backticks, the way the parser
/// names a field (`unknown field `not_a_key``, `missing field `density``). A sibling key
/// (`fluid[0].max` for `fluid[0].min`, `domain.min` for `domain.max`) does not count.
fn names_key(msg: &str, path: &str) -> bool {
    // `k` named in `msg` and followed by none of `more` (a longer key would go on with them).
    let named = |k: &str, more: &[char]| {
        !k.is_empty()
            && msg.match_indices(k).any(|(at, _)| {
                let before = msg[..at].chars().next_back();
                let after = msg[at + k.len()..].chars().next();
                !before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == '.')
                    && !after.is_some_and(|c| c.is_alphanumeric() || c == '_' || more.contains(&c))
            })
    };
    let no_index = |k: &str| {
        let mut out = String::new();
        let mut depth = 0;
        for c in k.chars() {
            match c {
                '[' => depth += 1,
                ']' => depth -= 1,
                c if depth == 0 => out.push(c),
                _ => {}
            }
        }
        out
    };
    let holders: Vec<&str> = path.char_indices().filter(|&(_, c)| c == '.' || c == '[').map(|(at, _)| &path[..at]).collect();
    let leaf = no_index(path);
    let leaf = leaf.rsplit('.').next().unwrap_or("");
    named(path, &[])
        || named(&no_index(path), &[])
        || holders.iter().any(|h| named(h, &['.', '[']) || named(&no_index(h), &['.', '[']))
        || msg.contains(&format!("`{leaf}`"))
}

/// The keys the particle spacing and the kernel support are derived from
/// (src/scene/resolve/lattice.rs). A conflict of the derived spacing is reported where it
/// shows, with the spacing: on `domain` (a periodic axis shorter than two supports, a
/// neighbour grid too large), `resolution` (too many particles) or `fluid` (blocks that hold
/// none). Such a message is about the broken key when that key is one of these.
const SPACING_FROM: [&str; 7] =
    ["domain", "resolution", "fluid", "release", "numerics.smoothing_ratio", "numerics.kernel", "mixture.ambient_air"];

/// Whether the rejection `msg` names one of the `touched` keys (`names_key`), or is a
/// conflict of the spacing derived from one of them (`SPACING_FROM`).
fn names_broken(msg: &str, touched: &[String]) -> bool {
    let within = |k: &str, from: &str| {
        k.strip_prefix(from).is_some_and(|rest| rest.is_empty() || rest.starts_with(['.', '[']))
    };
    touched.iter().any(|k| names_key(msg, k))
        || (msg.contains(" at spacing ") && touched.iter().any(|k| SPACING_FROM.iter().any(|f| within(k, f))))
}

/// Names of the keys in the scene vocabulary: every scene section and the keys of the
/// bundled scenes, for the random documents to draw keys from.
fn vocabulary() -> Vec<String> {
    let mut v: Vec<String> = ["name", "domain", "gravity", "material", "mixture", "fluid", "walls", "resolution", "numerics", "output"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    for b in bases() {
        let mut all = Vec::new();
        paths(&Value::Table(b.clone()), &mut Vec::new(), &mut all);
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

/// Scenes up to this many particles (fluid and wall) are resolved and stepped: 13 of the 17
/// bases at their coarsest accepted resolution, the 3-D dam break, the lock exchange (a
/// mixture) and the thesis scenes among them (at 6000 those three were only planned; the
/// test takes about 18 s instead of 6 s on 2 cores). The alpine gully, inclined slide,
/// parabolic slope and powder cloud are larger and are validated and planned only.
const STEP_LIMIT: u64 = 10000;

/// A directory holding the bundled scenes' terrains and release outlines, where each case
/// is written as a scene file and loaded the way `powder simulate` loads it (so the
/// terrain, release and reference rules are fuzzed too).
fn scene_dir() -> &'static Path {
    static DIR: OnceLock<tempfile::TempDir> = OnceLock::new();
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

/// Runs `text` through the pipeline and checks the contract; `touched` are the paths of
/// the keys the generator broke (`dotted`), one of which a rejection must name.
fn check(text: &str, touched: &[String], stages: Option<&[AtomicUsize; 5]>) -> Result<(), TestCaseError> {
    let out = catch_unwind(AssertUnwindSafe(|| pipeline(text, stages)));
    let Ok(result) = out else {
        return Err(TestCaseError::fail(format!("panic on this scene:\n{text}")));
    };
    if let Err(msg) = result {
        prop_assert!(!msg.contains('\n'), "rejection is not one line: {msg:?}\n{text}");
        prop_assert!(msg.starts_with("fuzz.toml") || msg.contains("--"), "rejection does not name the file: {msg}");
        prop_assert!(
            names_broken(&msg, touched),
            "rejection names none of the keys broken, {touched:?}: {msg}\n{text}"
        );
    }
    Ok(())
}

/// The seed of every generator (each adds its own offset). proptest's default seed is drawn
/// at random per run, so the cases, and with them the stage counts below, changed from run
/// to run and a failure seen once might not come back; with this one a run is the same
/// cases every time. To explore other cases, change it (PROPTEST_RNG_SEED does not apply:
/// the seed is set here).
const SEED: u64 = 0x706f_7764_6572; // "powder"

/// `cases` cases from seed `SEED + offset`, ChaCha (the algorithm named, so that
/// PROPTEST_RNG_ALGORITHM cannot change the cases), no failure files.
fn config(cases: u32, offset: u64) -> ProptestConfig {
    ProptestConfig {
        cases,
        failure_persistence: None,
        rng_algorithm: RngAlgorithm::ChaCha,
        rng_seed: RngSeed::Fixed(SEED + offset),
        ..ProptestConfig::default()
    }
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
    #![proptest_config(config(MUTATION_CASES, 0))]
    fn mutated_bundled_scenes_cases(base in 0usize..64, muts in prop::collection::vec((any::<usize>(), 0usize..25), 1..=3)) {
        let bases = bases();
        let mut doc = Value::Table(bases[base % bases.len()].clone());
        let mut touched = Vec::new();
        for m in muts {
            mutate(&mut doc, m, &mut touched);
        }
        let text = toml::to_string(&doc).unwrap_or_default();
        check(&text, &touched, Some(&STAGES))?;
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
    touched.push(dotted(path));
    let k = 10f64.powf(e) * if negate { -1.0 } else { 1.0 };
    match get_mut(doc, path) {
        Some(Value::Float(x)) => *x *= k,
        Some(Value::Integer(n)) => *n = ((*n as f64) * k).clamp(i64::MIN as f64, i64::MAX as f64) as i64,
        _ => {}
    }
}

proptest! {
    #![proptest_config(config(SCALING_CASES, 1))]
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
        check(&text, &touched, Some(&STAGES))?;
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
    #![proptest_config(config(600, 2))]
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
            if section == "name" {
                touched.push("name".into());
                doc.insert("name".into(), v);
                continue;
            }
            touched.push(if section == "fluid" { format!("fluid[0].{key}") } else { format!("{section}.{key}") });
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
        // A section the document lacks is the generator's doing as much as a value it wrote
        // (`missing field `domain``).
        touched.extend(sections.iter().filter(|s| !doc.contains_key(**s)).map(|s| s.to_string()));
        let text = toml::to_string(&Value::Table(doc)).unwrap_or_default();
        check(&text, &touched, None)?;
    }
}

proptest! {
    #![proptest_config(config(600, 3))]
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

