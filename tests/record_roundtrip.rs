//! The log contract (DESIGN.md section 4) end to end: write a log with `LogWriter`, read it
//! back with `LogReader`, and check determinism, crash recovery, inspect output and the
//! diagnostics schema.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use powder::Error;
use powder::record::{
    self, DIAGNOSTICS_SCHEMA_JSON, LogMessage, LogReader, LogWriter, PARTICLE_LAYOUT_JSON, ParticleFrame, Topics, time_to_ns,
};
use powder::record::Diagnostics;
use serde_json::Value;

const SCENE_TOML: &str = "# test scene\n[domain]\nsize = [1.0, 1.0, 1.0]\n";
const RESOLVED: &str = r#"{"domain":{"size":[1.0,1.0,1.0]},"phases":[{"name":"snow"}]}"#;

fn run_metadata(fluid: usize) -> BTreeMap<String, String> {
    let (fluid, boundary) = (fluid.to_string(), (fluid / 2).to_string());
    [
        ("powder_version", "0.1.0"),
        ("git_commit", "abc1234"),
        ("command_line", "powder simulate test.toml -o out.mcap"),
        ("scene_file", "test.toml"),
        ("scene_hash", "sha256:0123456789abcdef"),
        ("backend", "cpu"),
        ("adapter", "reference"),
        ("driver", "none"),
        ("precision", "f64"),
        ("fluid_particles", fluid.as_str()),
        ("boundary_particles", boundary.as_str()),
        ("created", "1970-01-01T00:00:00Z"),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v.to_string()))
    .collect()
}

fn frame(n: usize, step: u64, t: f64) -> ParticleFrame {
    let s = t as f32;
    ParticleFrame {
        t,
        step,
        id: (0..n as u32).collect(),
        position: (0..n)
            .map(|i| {
                let i = i as f32;
                [
                    0.01 * (i % 8.0) + 0.1 * s,
                    0.01 * (i / 8.0).floor(),
                    0.02 - 0.5 * s * s,
                ]
            })
            .collect(),
        velocity: (0..n).map(|i| [0.1, 0.0, -(s + i as f32 * 1e-4)]).collect(),
        density: (0..n).map(|i| 1000.0 + 0.01 * i as f32 + s).collect(),
        pressure: (0..n).map(|i| 98.1 * (i % 8) as f32).collect(),
        phi: (0..n).map(|i| (i % 3) as f32 * 0.5).collect(),
        phase: (0..n).map(|i| (i % 2) as u8).collect(),
    }
}

fn diag(step: u64, t: f64) -> Diagnostics {
    Diagnostics {
        step,
        t,
        dt: if step == 0 { 0.0 } else { 1e-3 },
        total_mass: 64.0 * (1.0 + 1e-9 * step as f64),
        density_error_max: 0.001 + 1e-5 * (step % 7) as f64,
        density_error_mean: 1e-4,
        kinetic_energy: 0.5 * 64.0 * (9.81 * t) * (9.81 * t),
        potential_energy: -64.0 * 9.81 * 0.5 * 9.81 * t * t + 10.0,
        internal_energy: 1e-3 * t,
        total_energy: 10.0 + 1e-3 * t,
        max_speed: 9.81 * t,
        front_position: 0.1 + 0.1 * t,
        ..Default::default()
    }
}

/// What a sample run wrote, plus the file size after each frame (every frame write ends
/// with a flush, so everything written up to then is on disk at that size).
struct Written {
    diags: Vec<Diagnostics>,
    frames: Vec<ParticleFrame>,
    boundary: ParticleFrame,
    /// (file size after frame k, number of diagnostics written before frame k)
    checkpoints: Vec<(u64, usize)>,
    outcome: BTreeMap<String, String>,
}

fn write_sample(path: &Path, steps: u64, frame_every: u64, n: usize) -> Written {
    let mut w = LogWriter::create(
        path,
        &run_metadata(n),
        "test.toml",
        SCENE_TOML.as_bytes(),
        RESOLVED,
    )
    .unwrap();
    let mut boundary = frame(n / 2, 0, 0.0);
    boundary.velocity.iter_mut().for_each(|v| *v = [0.0; 3]);
    boundary.phase.iter_mut().for_each(|p| *p = 0);
    w.write_boundary(&boundary).unwrap();
    let mut out = Written {
        diags: vec![],
        frames: vec![],
        boundary,
        checkpoints: vec![],
        outcome: BTreeMap::new(),
    };
    for step in 0..=steps {
        let t = step as f64 * 1e-3;
        let d = diag(step, t);
        w.write_diagnostics(&d).unwrap();
        out.diags.push(d);
        if step % frame_every == 0 {
            let f = frame(n, step, t);
            w.write_frame(&f).unwrap();
            out.frames.push(f);
            out.checkpoints
                .push((std::fs::metadata(path).unwrap().len(), out.diags.len()));
        }
    }
    out.outcome = [
        ("status", "completed".to_string()),
        ("reason", "reached --until".to_string()),
        ("final_step", steps.to_string()),
        ("final_time", format!("{}", steps as f64 * 1e-3)),
    ]
    .into_iter()
    .map(|(k, v)| (k.to_string(), v))
    .collect();
    w.write_outcome(&out.outcome).unwrap();
    w.finish().unwrap();
    out
}

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

#[test]
fn roundtrip_reads_back_what_was_written() {
    let dir = tmp();
    let path = dir.path().join("run.mcap");
    let w = write_sample(&path, 100, 10, 64);
    let r = LogReader::open(&path).unwrap();
    assert!(r.has_summary());
    assert!(r.integrity().stopped.is_none());

    let ch: BTreeMap<String, u64> = r
        .channels()
        .into_iter()
        .map(|c| (c.topic, c.message_count))
        .collect();
    assert_eq!(ch["/diagnostics"], 101);
    assert_eq!(ch["/particles"], 11);
    assert_eq!(ch["/boundary"], 1);
    for c in r.channels() {
        match c.topic.as_str() {
            "/diagnostics" => {
                assert_eq!(c.schema_name, "powder.Diagnostics");
                assert_eq!(c.schema_encoding, "jsonschema");
                assert_eq!(c.message_encoding, "json");
            }
            _ => {
                assert_eq!(c.schema_name, "powder.ParticleFrame");
                assert_eq!(c.schema_encoding, record::PARTICLE_SCHEMA_ENCODING);
                assert_eq!(c.message_encoding, record::PARTICLE_MESSAGE_ENCODING);
            }
        }
    }
    let (t0, t1) = r.time_range().unwrap();
    assert_eq!(t0, 0.0);
    assert!((t1 - 0.1).abs() < 1e-12);

    assert_eq!(r.metadata("powder.run").unwrap(), run_metadata(64));
    assert_eq!(r.metadata("powder.outcome").unwrap(), w.outcome);
    assert!(r.metadata("nope").is_none());
    assert_eq!(
        r.attachment_names(),
        vec!["test.toml", "resolved_scene.json"]
    );
    assert_eq!(r.attachment("test.toml").unwrap(), SCENE_TOML.as_bytes());
    assert_eq!(
        r.attachment("resolved_scene.json").unwrap(),
        RESOLVED.as_bytes()
    );

    assert_eq!(r.diagnostics().unwrap(), w.diags);
    let diag_cost = r.last_read_cost();
    assert_eq!(r.frames().unwrap(), w.frames);
    let frame_cost = r.last_read_cost();
    assert_eq!(r.boundary().unwrap().unwrap(), w.boundary);

    // Diagnostics live in their own chunks: reading them never opens a frame chunk.
    assert_eq!(frame_cost.chunks, 11);
    assert!(diag_cost.chunks <= 12, "{diag_cost:?}");
    let file_len = std::fs::metadata(&path).unwrap().len();
    assert!(
        diag_cost.bytes * 4 < file_len,
        "diagnostics read {} of {file_len} bytes",
        diag_cost.bytes
    );
}

#[test]
fn identical_runs_give_identical_bytes() {
    let dir = tmp();
    let a = dir.path().join("a.mcap");
    let b = dir.path().join("b.mcap");
    write_sample(&a, 30, 5, 40);
    write_sample(&b, 30, 5, 40);
    let (a, b) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert_eq!(a.len(), b.len());
    assert!(a == b, "two identical runs wrote different bytes");
    validate_whole_file(&a);
}

/// Reads every record with mcap's own linear reader, checking the chunk, data-section and
/// summary-section CRCs (the writer rewrites the summary's record order and its CRC).
fn validate_whole_file(bytes: &[u8]) {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_validate_chunk_crcs(true)
            .with_validate_data_section_crc(true)
            .with_validate_summary_section_crc(true)
            .with_check_finishes_after_end_magic(true),
    );
    let mut rest = bytes;
    let mut records = 0;
    while let Some(event) = reader.next_event() {
        match event.expect("mcap reader rejected the file") {
            LinearReadEvent::ReadRequest(n) => {
                let k = n.min(rest.len());
                reader.insert(k).copy_from_slice(&rest[..k]);
                reader.notify_read(k);
                rest = &rest[k..];
            }
            LinearReadEvent::Record { .. } => records += 1,
        }
    }
    assert!(records > 10);
}

#[test]
fn schema_records_in_the_file_are_the_schema_files() {
    let dir = tmp();
    let path = dir.path().join("run.mcap");
    write_sample(&path, 3, 1, 4);
    let bytes = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut found = BTreeMap::new();
    for s in summary.schemas.values() {
        found.insert(s.name.clone(), (s.encoding.clone(), s.data.to_vec()));
    }
    assert_eq!(
        found["powder.Diagnostics"].1,
        DIAGNOSTICS_SCHEMA_JSON.as_bytes()
    );
    assert_eq!(
        found["powder.ParticleFrame"].1,
        PARTICLE_LAYOUT_JSON.as_bytes()
    );
    assert_eq!(summary.stats.unwrap().message_count, 4 + 4 + 1);
}

/// Checks one JSON value against the subset of JSON Schema our diagnostics schema uses
/// (type, minimum, required, additionalProperties: false).
fn validate(schema: &Value, v: &Value) -> Result<(), String> {
    let obj = v.as_object().ok_or("not an object")?;
    let props = schema["properties"]
        .as_object()
        .ok_or("schema without properties")?;
    for r in schema["required"].as_array().unwrap() {
        let k = r.as_str().unwrap();
        if !obj.contains_key(k) {
            return Err(format!("missing required {k}"));
        }
    }
    for (k, x) in obj {
        let p = props.get(k).ok_or(format!("additional property {k}"))?;
        match p["type"].as_str().unwrap() {
            "integer" => {
                if !(x.is_u64() || x.is_i64()) {
                    return Err(format!("{k} is not an integer: {x}"));
                }
            }
            "number" => {
                if !x.is_number() {
                    return Err(format!("{k} is not a number: {x}"));
                }
            }
            other => return Err(format!("unexpected type {other}")),
        }
        if let Some(min) = p.get("minimum").and_then(Value::as_f64)
            && x.as_f64().unwrap() < min
        {
            return Err(format!("{k} = {x} below minimum {min}"));
        }
    }
    Ok(())
}

#[test]
fn diagnostics_messages_match_the_schema() {
    let schema: Value = serde_json::from_str(DIAGNOSTICS_SCHEMA_JSON).unwrap();
    assert_eq!(
        schema["$schema"],
        "https://json-schema.org/draft/2020-12/schema"
    );
    assert_eq!(schema["additionalProperties"], false);
    // The schema lists exactly the struct's fields: the single-phase ones required, the
    // mixture ones all present together (dependentRequired) or all absent.
    let props: Vec<&String> = schema["properties"].as_object().unwrap().keys().collect();
    let required: Vec<&str> = schema["required"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let sample = serde_json::to_value(diag(1, 1e-3)).unwrap();
    let fields: Vec<&String> = sample.as_object().unwrap().keys().collect();
    let mut sorted_required = required.clone();
    sorted_required.sort();
    assert_eq!(
        sorted_required,
        fields.iter().map(|s| s.as_str()).collect::<Vec<_>>()
    );
    let mut mixture = diag(1, 1e-3);
    let mix_cols = powder::record::diagnostics::MIXTURE_COLUMNS;
    mixture.snow_mass = Some(1.0);
    mixture.air_mass = Some(0.5);
    mixture.mixing_volume = Some(0.1);
    mixture.core_front = Some(0.2);
    mixture.cloud_front = Some(0.3);
    mixture.cloud_height = Some(0.05);
    mixture.phi_min = Some(0.0);
    mixture.phi_max = Some(1.0);
    let full = serde_json::to_value(&mixture).unwrap();
    let all: Vec<&String> = full.as_object().unwrap().keys().collect();
    assert_eq!(props, all, "schema properties vs struct fields");
    let dependent: Vec<&str> = std::iter::once("snow_mass")
        .chain(schema["dependentRequired"]["snow_mass"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()))
        .collect();
    assert_eq!(dependent, mix_cols, "dependentRequired lists the mixture fields in column order");
    validate(&schema, &full).unwrap();

    let dir = tmp();
    let path = dir.path().join("run.mcap");
    write_sample(&path, 20, 10, 8);
    let bytes = std::fs::read(&path).unwrap();
    let mut n = 0;
    for m in mcap::MessageStream::new(&bytes).unwrap() {
        let m = m.unwrap();
        if m.channel.topic != "/diagnostics" {
            continue;
        }
        let v: Value = serde_json::from_slice(&m.data).unwrap();
        validate(&schema, &v).unwrap_or_else(|e| panic!("message {}: {e}", m.sequence));
        assert_eq!(m.sequence, n);
        assert_eq!(m.log_time, (v["t"].as_f64().unwrap() * 1e9).round() as u64);
        assert_eq!(m.publish_time, m.log_time);
        n += 1;
    }
    assert_eq!(n, 21);
    // A message with an extra or a missing key fails the same check.
    let mut extra = sample.clone();
    extra["wall_clock"] = Value::from(1.0);
    assert!(validate(&schema, &extra).is_err());
    let mut missing = sample;
    missing.as_object_mut().unwrap().remove("dt");
    assert!(validate(&schema, &missing).is_err());
}

fn truncated_copy(full: &[u8], cut: usize, dir: &Path) -> PathBuf {
    let p = dir.join(format!("cut{cut}.mcap"));
    std::fs::write(&p, &full[..cut]).unwrap();
    p
}

#[test]
fn truncated_logs_yield_every_complete_message_before_the_cut() {
    let dir = tmp();
    let path = dir.path().join("full.mcap");
    let w = write_sample(&path, 60, 6, 48);
    let full = std::fs::read(&path).unwrap();

    let mut cuts: Vec<usize> = (0..full.len()).step_by(97).collect();
    for &(size, _) in &w.checkpoints {
        let s = size as usize;
        cuts.extend([s.saturating_sub(1), s, s + 1, s + 9]);
    }
    cuts.extend([full.len(), full.len() - 1, full.len() - 8, full.len() - 40]);
    cuts.retain(|&c| c <= full.len());
    for cut in cuts {
        let p = truncated_copy(&full, cut, dir.path());
        let r = match LogReader::open(&p) {
            Ok(r) => r,
            Err(e) => {
                assert!(cut < 8, "cut at {cut}: {e}");
                assert!(matches!(e, Error::Input(_)));
                continue;
            }
        };
        let diags = r.diagnostics().unwrap();
        let frames = r.frames().unwrap();
        assert!(diags.len() <= w.diags.len());
        assert_eq!(diags[..], w.diags[..diags.len()], "cut at {cut}");
        assert_eq!(frames[..], w.frames[..frames.len()], "cut at {cut}");
        // Everything flushed before the cut is recovered.
        let (want_frames, want_diags) = w
            .checkpoints
            .iter()
            .enumerate()
            .filter(|(_, (size, _))| *size as usize <= cut)
            .map(|(k, (_, nd))| (k + 1, *nd))
            .next_back()
            .unwrap_or((0, 0));
        assert!(
            frames.len() >= want_frames,
            "cut at {cut}: {} frames",
            frames.len()
        );
        assert!(
            diags.len() >= want_diags,
            "cut at {cut}: {} diagnostics",
            diags.len()
        );
        if cut < full.len() {
            assert!(!r.has_summary());
            assert_eq!(r.integrity().file_bytes, cut as u64);
            assert!(r.integrity().readable_bytes <= cut as u64);
        }
        if cut >= w.checkpoints[0].0 as usize {
            assert!(r.boundary().unwrap().is_some());
            assert_eq!(r.metadata("powder.run").unwrap(), run_metadata(48));
            assert_eq!(r.attachment("test.toml").unwrap(), SCENE_TOML.as_bytes());
        }
        // The streaming reader (replay, export) yields the same, and the frame times from
        // the message indexes agree with the frames.
        let (mut s_diags, mut s_frames) = (Vec::new(), Vec::new());
        r.stream(Topics::ALL, None, |m| {
            match m {
                LogMessage::Diagnostics(d) => s_diags.push(d),
                LogMessage::Frame(f) => s_frames.push(f),
                LogMessage::Boundary(_) => {}
            }
            Ok(std::ops::ControlFlow::Continue(()))
        })
        .unwrap();
        assert_eq!(s_diags, diags, "cut at {cut}");
        assert_eq!(s_frames, frames, "cut at {cut}");
        let times: Vec<u64> = r.frame_times().unwrap().iter().map(|&t| time_to_ns(t)).collect();
        assert_eq!(times, frames.iter().map(|f| time_to_ns(f.t)).collect::<Vec<_>>(), "cut at {cut}");
        if let Some(last) = frames.last() {
            let out = dir.path().join(format!("cut{cut}.csv"));
            powder::inspect::export_frame(&r, last.t + 1.0, &out).unwrap();
            let rows = std::fs::read_to_string(&out).unwrap().lines().count();
            assert_eq!(rows, last.len() + 1, "cut at {cut}");
        }
        // inspect works on every cut too.
        let rep = powder::inspect::report(&r, &diags);
        assert_eq!(rep["summary"], cut == full.len());
    }
}

#[test]
fn killed_run_without_summary_still_reads_only_diagnostics_chunks() {
    let dir = tmp();
    let path = dir.path().join("full.mcap");
    let w = write_sample(&path, 200, 20, 2000);
    let full = std::fs::read(&path).unwrap();
    // Cut right after the last frame: the data section is complete, no summary, no outcome.
    let cut = w.checkpoints.last().unwrap().0 as usize;
    let p = truncated_copy(&full, cut, dir.path());
    let r = LogReader::open(&p).unwrap();
    assert!(!r.has_summary());
    assert!(r.integrity().no_summary_reason.is_some());
    assert_eq!(r.diagnostics().unwrap(), w.diags);
    let cost = r.last_read_cost();
    assert_eq!(r.frames().unwrap(), w.frames);
    let frame_cost = r.last_read_cost();
    // One diagnostics chunk before the first frame and one between each pair of frames;
    // no frame chunk is opened for them.
    assert_eq!(cost.chunks, w.frames.len(), "{cost:?}");
    assert_eq!(frame_cost.chunks, w.frames.len());
    assert!(
        cost.bytes * 4 < frame_cost.bytes,
        "{cost:?} vs frames {frame_cost:?}"
    );
    assert!(r.metadata("powder.outcome").is_none());
    let ch: BTreeMap<String, u64> = r
        .channels()
        .into_iter()
        .map(|c| (c.topic, c.message_count))
        .collect();
    assert_eq!(ch["/particles"], 11);
    assert_eq!(ch["/diagnostics"], 201);
    let rep = powder::inspect::report(&r, &r.diagnostics().unwrap());
    assert!(rep["note"].as_str().unwrap().contains("no usable summary"));
}

#[test]
fn damaged_bytes_never_panic() {
    let dir = tmp();
    let path = dir.path().join("full.mcap");
    write_sample(&path, 20, 5, 16);
    let full = std::fs::read(&path).unwrap();
    let p = dir.path().join("bad.mcap");
    for (k, pos) in (8..full.len()).step_by(13).enumerate() {
        let mut bad = full.clone();
        bad[pos] ^= [0xFF, 0x01, 0x80, 0x10][k % 4];
        std::fs::write(&p, &bad).unwrap();
        if let Ok(r) = LogReader::open(&p) {
            let _ = r.diagnostics();
            let _ = r.frames();
            let _ = r.boundary();
            let _ = r.metadata("powder.run");
            let _ = r.attachment("test.toml");
            let _ = r.channels();
        }
    }
}

#[test]
fn unreadable_files_are_input_errors_naming_the_file() {
    let dir = tmp();
    let missing = dir.path().join("missing.mcap");
    let empty = dir.path().join("empty.mcap");
    let text = dir.path().join("text.mcap");
    std::fs::write(&empty, b"").unwrap();
    std::fs::write(&text, b"this is not an mcap file at all\n").unwrap();
    for p in [&missing, &empty, &text] {
        match LogReader::open(p) {
            Err(Error::Input(m)) => {
                assert!(m.contains(&p.display().to_string()), "{m}");
                assert!(!m.contains('\n'));
            }
            Err(e) => panic!("{}: wrong error kind {e:?}", p.display()),
            Ok(_) => panic!("{} opened", p.display()),
        }
    }
    let err = powder::inspect::run(&text, true, None, None, false).unwrap_err();
    assert_eq!(err.exit_code(), 2);
}

#[test]
fn writer_refuses_non_finite_values_and_still_finishes_the_log() {
    let dir = tmp();
    let path = dir.path().join("nan.mcap");
    {
        let mut w = LogWriter::create(
            &path,
            &run_metadata(4),
            "test.toml",
            SCENE_TOML.as_bytes(),
            RESOLVED,
        )
        .unwrap();
        w.write_diagnostics(&diag(0, 0.0)).unwrap();
        let mut d = diag(1, 1e-3);
        d.max_speed = f64::NAN;
        let e = w.write_diagnostics(&d).unwrap_err();
        assert!(
            matches!(e, Error::Diverged(ref m) if m.contains("max_speed")),
            "{e:?}"
        );
        let mut f = frame(4, 1, 1e-3);
        f.position[2][1] = f32::INFINITY;
        assert!(matches!(w.write_frame(&f), Err(Error::Diverged(_))));
        let mut short = frame(4, 1, 1e-3);
        short.phase.pop();
        assert!(matches!(w.write_frame(&short), Err(Error::Internal(_))));
        w.write_boundary(&frame(2, 0, 0.0)).unwrap();
        assert!(w.write_boundary(&frame(2, 0, 0.0)).is_err());
        // Dropped without finish(): the file must still be complete.
    }
    let r = LogReader::open(&path).unwrap();
    assert!(r.has_summary());
    assert_eq!(r.diagnostics().unwrap(), vec![diag(0, 0.0)]);
    assert!(r.frames().unwrap().is_empty());
}

#[test]
fn writer_reports_unwritable_paths_as_io_errors() {
    let dir = tmp();
    let path = dir.path().join("no/such/dir/out.mcap");
    match LogWriter::create(&path, &run_metadata(1), "s.toml", b"", "{}") {
        Err(Error::Io(m)) => {
            assert!(m.contains(&path.display().to_string()) && m.contains("does not exist"), "{m}");
            assert!(!m.contains('\n'));
        }
        Err(e) => panic!("wrong error {e:?}"),
        Ok(_) => panic!("created a log in a missing directory"),
    }
}

#[test]
fn inspect_json_parses_and_has_the_drift() {
    let dir = tmp();
    let path = dir.path().join("run.mcap");
    let w = write_sample(&path, 50, 10, 16);
    let r = LogReader::open(&path).unwrap();
    let diags = r.diagnostics().unwrap();
    let text = serde_json::to_string_pretty(&powder::inspect::report(&r, &diags)).unwrap();
    let v: Value = serde_json::from_str(&text).unwrap();

    let (first, last) = (&w.diags[0], w.diags.last().unwrap());
    let mass_rel = (last.total_mass - first.total_mass) / first.total_mass;
    let (e0, e1) = (first.total_energy, last.total_energy);
    let close = |a: &Value, b: f64| (a.as_f64().unwrap() - b).abs() <= 1e-12 * b.abs().max(1e-300);
    assert!(
        close(&v["drift"]["mass_relative_change"], mass_rel),
        "{}",
        v["drift"]
    );
    assert!(
        close(&v["drift"]["energy_change"], e1 - e0),
        "{}",
        v["drift"]
    );
    assert!(close(
        &v["drift"]["energy_relative_change"],
        (e1 - e0) / e0.abs()
    ));
    assert_eq!(v["scene"]["hash"], "sha256:0123456789abcdef");
    assert_eq!(v["scene"]["file"], "test.toml");
    assert_eq!(v["backend"], "cpu");
    assert_eq!(v["fluid_particles"], 16);
    assert_eq!(v["boundary_particles"], 8);
    assert_eq!(v["outcome"]["status"], "completed");
    assert_eq!(v["diagnostics"]["count"], 51);
    assert_eq!(v["diagnostics"]["final"]["step"], 50);
    let max_speed = w.diags.iter().map(|d| d.max_speed).fold(0.0, f64::max);
    assert!(close(&v["extremes"]["max_speed"]["value"], max_speed));
    assert!(close(&v["duration"], 0.05));
    let topics: Vec<&str> = v["channels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["topic"].as_str().unwrap())
        .collect();
    assert_eq!(topics, ["/diagnostics", "/particles", "/boundary"]);

    // run() itself, with the CSV.
    let csv = dir.path().join("d.csv");
    powder::inspect::run(&path, true, Some(&csv), None, false).unwrap();
    powder::inspect::run(&path, false, None, None, false).unwrap();
    let csv = std::fs::read_to_string(csv).unwrap();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "step,t,dt,total_mass,density_error_max,density_error_mean,kinetic_energy,\
         potential_energy,internal_energy,total_energy,max_speed,front_position"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 51);
    let last_row: Vec<f64> = rows[50].split(',').map(|s| s.parse().unwrap()).collect();
    assert_eq!(last_row[0], 50.0);
    assert_eq!(last_row[3], last.total_mass);
}

/// Once the CLI wires `inspect`, check the real binary's --json output as well.
#[test]
fn inspect_binary_json_when_available() {
    let bin = env!("CARGO_BIN_EXE_powder");
    let help = std::process::Command::new(bin)
        .arg("--help")
        .output()
        .unwrap();
    if !String::from_utf8_lossy(&help.stdout).contains("inspect") {
        eprintln!("powder binary has no inspect subcommand yet; skipped");
        return;
    }
    let dir = tmp();
    let path = dir.path().join("run.mcap");
    write_sample(&path, 10, 5, 8);
    let out = std::process::Command::new(bin)
        .args(["inspect", path.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(v["drift"]["mass_relative_change"].is_number());
    assert!(v["drift"]["energy_change"].is_number());
    let bad = dir.path().join("bad.mcap");
    std::fs::write(&bad, b"nope").unwrap();
    let out = std::process::Command::new(bin)
        .args(["inspect", bad.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// Writes a sample log for the Python reader test when POWDER_WRITE_SAMPLE_LOG names a
/// path: `POWDER_WRITE_SAMPLE_LOG=/tmp/s.mcap cargo test --release
/// record_roundtrip::write_sample_log`. Without the variable it does nothing.
#[test]
fn write_sample_log() {
    if let Some(p) = std::env::var_os("POWDER_WRITE_SAMPLE_LOG") {
        write_sample(Path::new(&p), 40, 10, 500);
    }
}

#[test]
fn every_cut_of_a_small_log_opens_cleanly() {
    let dir = tmp();
    let path = dir.path().join("small.mcap");
    let w = write_sample(&path, 6, 2, 4);
    let full = std::fs::read(&path).unwrap();
    let p = dir.path().join("cut.mcap");
    // Every third offset, and every offset in the tail where summary and footer live.
    let tail = full.len().saturating_sub(600);
    for cut in (0..=full.len()).filter(|&c| c % 3 == 0 || c >= tail) {
        std::fs::write(&p, &full[..cut]).unwrap();
        match LogReader::open(&p) {
            Ok(r) => {
                let d = r.diagnostics().unwrap();
                let f = r.frames().unwrap();
                assert_eq!(d[..], w.diags[..d.len()]);
                assert_eq!(f[..], w.frames[..f.len()]);
            }
            Err(e) => assert!(cut < 8 && matches!(e, Error::Input(_)), "cut {cut}: {e}"),
        }
    }
}

/// `mem::forget` skips every destructor: no summary, and whatever sat in the `BufWriter`
/// is lost, which is what SIGKILL leaves behind.
#[test]
fn forgotten_writer_is_like_a_killed_run() {
    let dir = tmp();
    let path = dir.path().join("killed.mcap");
    let mut w = LogWriter::create(
        &path,
        &run_metadata(8),
        "test.toml",
        SCENE_TOML.as_bytes(),
        RESOLVED,
    )
    .unwrap();
    w.write_boundary(&frame(4, 0, 0.0)).unwrap();
    let mut diags = vec![];
    for step in 0..=30u64 {
        let t = step as f64 * 1e-3;
        diags.push(diag(step, t));
        w.write_diagnostics(diags.last().unwrap()).unwrap();
        if step % 10 == 0 {
            w.write_frame(&frame(8, step, t)).unwrap();
        }
    }
    // Five more samples after the last frame stay in the open chunk and are lost.
    for step in 31..36u64 {
        w.write_diagnostics(&diag(step, step as f64 * 1e-3))
            .unwrap();
    }
    std::mem::forget(w);
    let r = LogReader::open(&path).unwrap();
    assert!(!r.has_summary());
    assert_eq!(r.diagnostics().unwrap(), diags);
    assert_eq!(r.frames().unwrap().len(), 4);
    assert_eq!(r.boundary().unwrap().unwrap(), frame(4, 0, 0.0));
    assert_eq!(r.metadata("powder.run").unwrap(), run_metadata(8));
    let i = r.integrity();
    assert_eq!(i.complete_chunks, 1 + 1 + 4 + 4); // channels, boundary, 4 frames, 4 diag runs
    assert_eq!(i.messages, 1 + 4 + 31);
    assert!(i.stopped.is_some());
    let (t0, t1) = r.time_range().unwrap();
    assert_eq!((t0, t1), (0.0, 0.03));
}
