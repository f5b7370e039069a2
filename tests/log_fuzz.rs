//! Log fuzzing (issue 7, docs/reliability.md): a small log truncated at many offsets and
//! bit-flipped at many places, then read by `inspect`, `replay --save`, `check` and
//! `golden`. None may panic; every failure is one line per problem; every complete chunk
//! is recovered:
//!
//! - a log cut at byte `c` gives back exactly the messages of the chunks that end by `c`
//!   (counted independently: the chunk records are found by walking the MCAP records here);
//! - a log with one flipped bit or one overwritten word loses at most the messages of the
//!   chunk it hit, also when the word is the header (opcode and length) of a record (a
//!   damaged chunk is skipped by the readers that view logs, and refused
//!   by `check` and `golden`, whose curves would have holes).
//!
//! Offsets come from a fixed-seed generator: the same cases every run.

use powder::record::{LogMessage, LogReader, Topics};
use std::ops::ControlFlow;
use std::path::Path;
use std::process::{Command, Output};

fn powder(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_powder")).args(args).current_dir(dir).output().expect("powder runs")
}

/// The tiny dam break (576 particles, 5 frames, with the Foxglove channel) and its golden.
fn make_log(dir: &Path) -> Vec<u8> {
    let scene = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/tiny_dam_break.toml");
    let o = powder(dir, &["simulate", scene.to_str().unwrap(), "-o", "base.mcap", "--backend", "cpu", "--foxglove", "-q"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = powder(dir, &["golden", "base.mcap", "-o", "base.golden.json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    std::fs::read(dir.join("base.mcap")).unwrap()
}

/// (opcode, start, end) of every top-level record of the data section, walking the records
/// from the magic: opcode (1 byte), length (8 bytes, little endian), body.
fn data_records(log: &[u8]) -> Vec<(u8, usize, usize)> {
    let mut pos = 8;
    let mut out = Vec::new();
    while pos + 9 <= log.len() {
        let op = log[pos];
        let len = u64::from_le_bytes(log[pos + 1..pos + 9].try_into().unwrap()) as usize;
        let end = pos + 9 + len;
        if op == 0x0F {
            break; // data end: the summary follows
        }
        out.push((op, pos, end));
        pos = end;
    }
    out
}

/// (start, end) of every chunk record of the data section.
fn chunk_spans(log: &[u8]) -> Vec<(usize, usize)> {
    data_records(log).into_iter().filter(|r| r.0 == 0x06).map(|(_, s, e)| (s, e)).collect()
}

/// Messages (diagnostics, frames, boundary) the library reads from `path`, skipping damaged
/// chunks as the viewing commands do; `None` when the log is refused.
fn messages(path: &Path) -> Option<u64> {
    let mut r = LogReader::open(path).ok()?;
    r.skip_damaged(true);
    let mut n = 0u64;
    r.stream(Topics::ALL, None, |_m: LogMessage| {
        n += 1;
        Ok(ControlFlow::Continue(()))
    })
    .ok()?;
    Some(n)
}

/// A deterministic generator (64-bit LCG, Knuth's constants) for offsets.
struct Lcg(u64);
impl Lcg {
    fn below(&mut self, n: usize) -> usize {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 33) as usize) % n.max(1)
    }
}

/// Runs the four readers on `case.mcap` in `dir`; checks no panic, exit 0/1/2 and that
/// stderr is only `powder:` lines. Returns inspect's JSON when it succeeded.
fn run_readers(dir: &Path, what: &str) -> Option<serde_json::Value> {
    let _ = std::fs::remove_file(dir.join("case.rrd"));
    let _ = std::fs::remove_file(dir.join("case.golden.json"));
    let runs = [
        powder(dir, &["inspect", "case.mcap", "--json"]),
        powder(dir, &["replay", "case.mcap", "--save", "case.rrd"]),
        powder(dir, &["check", "case.mcap", "-g", "base.golden.json"]),
        powder(dir, &["golden", "case.mcap", "-o", "case.golden.json"]),
    ];
    for (o, cmd) in runs.iter().zip(["inspect", "replay", "check", "golden"]) {
        let err = String::from_utf8_lossy(&o.stderr);
        let code = o.status.code();
        assert!(matches!(code, Some(0..=2)), "{cmd} on {what}: exit {code:?}: {err}");
        assert!(!err.contains("panicked"), "{cmd} on {what} panicked: {err}");
        assert!(err.lines().all(|l| l.starts_with("powder:")), "{cmd} on {what}: stray stderr: {err}");
        if code != Some(0) {
            assert!(!err.trim().is_empty(), "{cmd} on {what}: failed silently");
        }
    }
    let inspect = &runs[0];
    inspect.status.success().then(|| serde_json::from_slice(&inspect.stdout).unwrap())
}

#[test]
fn truncated_logs_give_back_every_complete_chunk() {
    let dir = tempfile::tempdir().unwrap();
    let log = make_log(dir.path());
    let spans = chunk_spans(&log);
    assert!(spans.len() >= 8, "the log has {} chunks", spans.len());
    // Messages in the log up to the end of each chunk (chunk k's count is the difference).
    let case = dir.path().join("case.mcap");
    let upto: Vec<u64> = spans
        .iter()
        .map(|&(_, end)| {
            std::fs::write(&case, &log[..end]).unwrap();
            messages(&case).unwrap()
        })
        .collect();
    assert_eq!(*upto.last().unwrap(), messages(&dir.path().join("base.mcap")).unwrap());

    let mut rng = Lcg(7);
    let mut cuts: Vec<usize> = (0..100).map(|_| rng.below(log.len())).collect();
    for &(s, e) in &spans {
        cuts.extend([s, s + 1, e - 1, e, e + 1]);
    }
    cuts.sort();
    cuts.dedup();
    let mut recovered_cases = 0;
    for &cut in &cuts {
        std::fs::write(&case, &log[..cut]).unwrap();
        let what = format!("the log cut at byte {cut} of {}", log.len());
        let inspect = run_readers(dir.path(), &what);
        let complete = spans.iter().filter(|&&(_, e)| e <= cut).count();
        let expected = if complete == 0 { 0 } else { upto[complete - 1] };
        match messages(&case) {
            Some(n) => assert_eq!(n, expected, "{what}: {complete} complete chunks"),
            None => assert_eq!(expected, 0, "{what}: refused, though it holds {complete} complete chunks"),
        }
        if let Some(j) = inspect {
            recovered_cases += 1;
            if cut < log.len() && j["summary"] == false {
                assert_eq!(j["recovered"]["complete_chunks"].as_u64(), Some(complete as u64), "{what}");
            }
        }
    }
    eprintln!("{} truncations x 4 commands: no panic; {recovered_cases} read by inspect", cuts.len());
}

#[test]
fn flipped_bits_lose_at_most_the_chunk_they_hit() {
    let dir = tempfile::tempdir().unwrap();
    let log = make_log(dir.path());
    let spans = chunk_spans(&log);
    let case = dir.path().join("case.mcap");
    let total = messages(&dir.path().join("base.mcap")).unwrap();
    let mut upto = Vec::new();
    for &(_, end) in &spans {
        std::fs::write(&case, &log[..end]).unwrap();
        upto.push(messages(&case).unwrap());
    }
    let in_chunk = |k: usize| upto[k] - if k == 0 { 0 } else { upto[k - 1] };

    // 160 random changes, then the header (opcode and length) of every top-level record of
    // the data section overwritten: the weak spot of a reader that walks the records, where
    // a lost length would cost every record after it.
    let headers: Vec<usize> = data_records(&log).iter().map(|r| r.1).filter(|&s| s >= spans[0].0).collect();
    let mut rng = Lcg(11);
    let (mut refused, mut lossless, mut cases) = (0, 0, 0);
    for i in 0..160 + headers.len() {
        let mut bad = log.clone();
        let at = if i < 160 { rng.below(log.len()) } else { headers[i - 160] };
        if i >= 160 {
            for b in bad.iter_mut().skip(at).take(9) {
                *b ^= 0x5A;
            }
        } else if i % 4 == 3 {
            // An overwritten 8-byte word (a wrong length, offset or time).
            for b in bad.iter_mut().skip(at).take(8) {
                *b = rng.below(256) as u8;
            }
        } else {
            bad[at] ^= 1 << rng.below(8);
        }
        std::fs::write(&case, &bad).unwrap();
        cases += 1;
        let what = format!("the log with byte {at} changed (case {i})");
        run_readers(dir.path(), &what);
        let hit = spans.iter().position(|&(s, e)| s <= at && at < e);
        match messages(&case) {
            Some(n) => {
                // A hit chunk may lose its messages; a change elsewhere (an index, the summary)
                // may cost at most the chunk the broken record points at.
                let lose = hit.map_or_else(|| (0..spans.len()).map(in_chunk).max().unwrap(), in_chunk);
                assert!(n + lose >= total, "{what}: read {n} of {total} messages");
                lossless += u32::from(n == total);
            }
            // Only the magic and the header record (before the first chunk) may make the log
            // unreadable as a whole.
            None => {
                assert!(at < spans[0].0, "{what}: refused as a whole");
                refused += 1;
            }
        }
    }
    eprintln!("{cases} damaged logs x 4 commands: no panic; {lossless} lost nothing, {refused} refused (magic or header hit)");
}
