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
//!   by `check` and `golden`, whose curves would have holes);
//! - every message the library's recovering reader (`LogReader` with `skip_damaged`, what
//!   inspect, replay and export read through) gives back from a cut or damaged log is, byte
//!   for byte, a message of the undamaged log: the same topic, log time and payload, in the
//!   same order, none twice. The reference is the undamaged log read by the `mcap` crate's
//!   own reader (CRCs checked), not by powder; a recovered message is turned back into bytes
//!   with powder's encoders, which on the undamaged log reproduce every payload exactly
//!   (checked first, so the comparison is of what the file holds). A count alone would pass
//!   a reader that returns a message of a damaged chunk whose CRC failed (a flipped payload
//!   bit), a message with a damaged log time, or the messages of a neighbouring chunk in
//!   place of the lost one; this comparison fails each of them.
//!
//! Offsets come from a fixed-seed generator: the same cases every run.

use powder::record::{
    Diagnostics, LogMessage, LogReader, ParticleFrame, TOPIC_BOUNDARY, TOPIC_DIAGNOSTICS, TOPIC_PARTICLES, Topics, encode, time_to_ns,
};
use std::collections::HashMap;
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

/// One message as the file holds it: topic, log time [ns], payload bytes.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Msg {
    topic: String,
    log_time: u64,
    data: Vec<u8>,
}

impl std::fmt::Display for Msg {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        write!(f, "{} at {} ns ({} bytes)", self.topic, self.log_time, self.data.len())
    }
}

/// The messages of the undamaged log on the topics `Topics::ALL` streams, in file order,
/// each with the index of its chunk, read by the `mcap` crate (which checks chunk CRCs)
/// walking the records and opening every chunk: nothing of powder's reader is used.
fn reference(log: &[u8]) -> Vec<(usize, Msg)> {
    let mut topics: HashMap<u16, String> = HashMap::new();
    let mut out = Vec::new();
    let mut chunk = 0;
    for r in mcap::read::LinearReader::new(log).expect("the undamaged log opens") {
        match r.expect("the undamaged log reads") {
            mcap::records::Record::Channel(c) => {
                topics.insert(c.id, c.topic);
            }
            mcap::records::Record::Chunk { header, data } => {
                for r in mcap::read::ChunkReader::new(header, &data).unwrap() {
                    match r.expect("an undamaged chunk reads") {
                        mcap::records::Record::Channel(c) => {
                            topics.insert(c.id, c.topic);
                        }
                        mcap::records::Record::Message { header, data } => {
                            let topic = topics[&header.channel_id].clone();
                            if [TOPIC_DIAGNOSTICS, TOPIC_PARTICLES, TOPIC_BOUNDARY].contains(&topic.as_str()) {
                                out.push((chunk, Msg { topic, log_time: header.log_time, data: data.into_owned() }));
                            }
                        }
                        _ => {}
                    }
                }
                chunk += 1;
            }
            _ => {}
        }
    }
    out
}

fn diag_msg(d: &Diagnostics) -> Msg {
    Msg { topic: TOPIC_DIAGNOSTICS.into(), log_time: time_to_ns(d.t), data: serde_json::to_vec(d).unwrap() }
}

fn frame_msg(topic: &str, f: &ParticleFrame) -> Msg {
    Msg { topic: topic.into(), log_time: time_to_ns(f.t), data: encode(f) }
}

/// Messages (diagnostics, frames, boundary) the library reads from `path`, skipping damaged
/// chunks as the viewing commands do, in the order `stream` delivers them (what replay
/// reads), turned back into the bytes the writer stores (frames by `encode`, diagnostics by
/// serde_json, log time from their `t` as the writer stamps it); `None` when the log is
/// refused.
fn recovered(path: &Path) -> Option<Vec<Msg>> {
    let mut r = LogReader::open(path).ok()?;
    r.skip_damaged(true);
    let mut out = Vec::new();
    r.stream(Topics::ALL, None, |m: LogMessage| {
        out.push(match m {
            LogMessage::Diagnostics(d) => diag_msg(&d),
            LogMessage::Frame(f) => frame_msg(TOPIC_PARTICLES, &f),
            LogMessage::Boundary(f) => frame_msg(TOPIC_BOUNDARY, &f),
        });
        Ok(ControlFlow::Continue(()))
    })
    .ok()?;
    Some(out)
}

/// The other ways the commands read a log: (name, topic, may stop at damage, messages or
/// `None` where that read is refused): inspect's curve (`diagnostics` skipping damaged
/// chunks), inspect --frame's and render's frames (`frame_times`, then `frames_between(t, t)`
/// for each), and check's and golden's curve (`diagnostics` without skipping, which stops at
/// or refuses a damaged chunk).
fn other_paths(path: &Path) -> Vec<(&'static str, &'static str, bool, Option<Vec<Msg>>)> {
    let mut r = LogReader::open(path).expect("the log the stream read opens again");
    let strict = r.diagnostics().ok().map(|d| d.iter().map(diag_msg).collect());
    r.skip_damaged(true);
    let curve = r.diagnostics().ok().map(|d| d.iter().map(diag_msg).collect());
    // Every frame the listed times give back, none dropped here: a time that gives two
    // frames, or the wrong one, fails the comparison; one that gives none (its chunk
    // skipped as damaged, or a listed time no frame has) fails the count against the stream.
    let frames = r.frame_times().ok().map(|times| {
        times.iter().flat_map(|&t| r.frames_between(t, t).unwrap_or_default()).map(|f| frame_msg(TOPIC_PARTICLES, &f)).collect()
    });
    vec![
        ("diagnostics (inspect)", TOPIC_DIAGNOSTICS, false, curve),
        ("frame_times + frames_between (inspect --frame, render)", TOPIC_PARTICLES, false, frames),
        ("diagnostics without skipping (check, golden)", TOPIC_DIAGNOSTICS, true, strict),
    ]
}

/// Checks every path of [`other_paths`] on a log the stream read: byte-equal messages of the
/// undamaged log, in order. Those that skip damaged chunks must read the log too and give
/// exactly the stream's messages of their topic (the readers agree on what survived: a
/// path that drops or adds one fails); the strict curve may be refused, or stop at a
/// damaged chunk, so it is a byte-equal prefix of the stream's curve. Returns how many
/// messages were compared.
fn check_other_paths(what: &str, path: &Path, stream: &[Msg], want: &[(usize, Msg)], index: &HashMap<(String, u64), usize>) -> usize {
    let mut compared = 0;
    for (name, topic, may_stop, got) in other_paths(path) {
        let what = format!("{what}, read by {name}");
        let got = match got {
            Some(got) => got,
            None if may_stop => continue,
            None => panic!("{what}: refused, though the stream read the log"),
        };
        assert_subsequence(&what, &got, want, index);
        let same: Vec<&Msg> = stream.iter().filter(|m| m.topic == topic).collect();
        assert!(got.iter().all(|m| m.topic == topic), "{what}: a message of another topic");
        if may_stop {
            assert!(got.len() <= same.len() && got.iter().zip(&same).all(|(a, b)| a == *b), "{what}: not a prefix of the stream's curve");
        } else {
            assert_eq!(got.len(), same.len(), "{what}: {} messages, the stream gives {}", got.len(), same.len());
        }
        compared += got.len();
    }
    compared
}

/// How many messages the library reads from `path` (see [`recovered`]).
fn messages(path: &Path) -> Option<u64> {
    recovered(path).map(|m| m.len() as u64)
}

/// The reference messages and, checked once on the undamaged log: the library reads back
/// exactly them (so re-encoding a recovered message reproduces the stored bytes, and the
/// library's order is file order), and (topic, log time) names one message, so a recovered
/// message can be looked up by it.
fn reference_checked(dir: &Path, log: &[u8]) -> (Vec<(usize, Msg)>, HashMap<(String, u64), usize>) {
    let want = reference(log);
    let got = recovered(&dir.join("base.mcap")).expect("the undamaged log reads");
    assert_eq!(got.len(), want.len(), "the library reads {} messages of the undamaged log, the mcap crate {}", got.len(), want.len());
    for (i, (g, (_, w))) in got.iter().zip(&want).enumerate() {
        assert!(g == w, "message {i} of the undamaged log: the library gives {g}, the file holds {w} (or the bytes differ)");
    }
    let index: HashMap<(String, u64), usize> = want.iter().enumerate().map(|(i, (_, m))| ((m.topic.clone(), m.log_time), i)).collect();
    assert_eq!(index.len(), want.len(), "two messages share a topic and log time");
    (want, index)
}

/// Checks that every message in `got` is, byte for byte, the message of the undamaged log
/// with its topic and log time, and that they come in the reference's order with none twice
/// (a strictly increasing subsequence). Returns the reference indexes of the messages that
/// were not recovered. Fails on a message that was never written (a damaged log time or
/// topic), on a payload that differs in any byte (a message taken from a chunk whose CRC
/// failed), and on a shifted, repeated or reordered message.
fn assert_subsequence(what: &str, got: &[Msg], want: &[(usize, Msg)], index: &HashMap<(String, u64), usize>) -> Vec<usize> {
    let mut next = 0;
    let mut missing = Vec::new();
    for (k, g) in got.iter().enumerate() {
        let Some(&i) = index.get(&(g.topic.clone(), g.log_time)) else {
            panic!("{what}: recovered message {k}, {g}, is not in the undamaged log");
        };
        assert!(i >= next, "{what}: recovered message {k}, {g}, is out of order or repeated (reference message {i}, expected {next} or later)");
        assert!(g.data == want[i].1.data, "{what}: recovered message {k}, {g}, differs in its bytes from the undamaged log's");
        missing.extend(next..i);
        next = i + 1;
    }
    missing.extend(next..want.len());
    missing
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
    let (want, index) = reference_checked(dir.path(), &log);
    // The library's count up to each chunk end is the mcap crate's count of the messages of
    // the chunks up to it: chunk k of the walk above is chunk k of the reference.
    for (k, &n) in upto.iter().enumerate() {
        assert_eq!(n as usize, want.iter().filter(|(c, _)| *c <= k).count(), "messages up to the end of chunk {k}");
    }

    let mut rng = Lcg(7);
    let mut cuts: Vec<usize> = (0..100).map(|_| rng.below(log.len())).collect();
    for &(s, e) in &spans {
        cuts.extend([s, s + 1, e - 1, e, e + 1]);
    }
    cuts.sort();
    cuts.dedup();
    let (mut recovered_cases, mut compared) = (0, 0);
    for &cut in &cuts {
        std::fs::write(&case, &log[..cut]).unwrap();
        let what = format!("the log cut at byte {cut} of {}", log.len());
        let inspect = run_readers(dir.path(), &what);
        let complete = spans.iter().filter(|&&(_, e)| e <= cut).count();
        let expected = if complete == 0 { 0 } else { upto[complete - 1] };
        match recovered(&case) {
            Some(got) => {
                assert_eq!(got.len() as u64, expected, "{what}: {complete} complete chunks");
                // Not only as many: the very messages of the complete chunks, byte for byte,
                // in order (a reader returning the torn last chunk's messages, or repeating
                // or shifting one, has the right count at some cuts and fails here).
                let missing = assert_subsequence(&what, &got, &want, &index);
                assert_eq!(missing, (expected as usize..want.len()).collect::<Vec<_>>(), "{what}: not the first {expected} messages");
                compared += got.len() + check_other_paths(&what, &case, &got, &want, &index);
            }
            None => assert_eq!(expected, 0, "{what}: refused, though it holds {complete} complete chunks"),
        }
        if let Some(j) = inspect {
            recovered_cases += 1;
            if cut < log.len() && j["summary"] == false {
                assert_eq!(j["recovered"]["complete_chunks"].as_u64(), Some(complete as u64), "{what}");
            }
        }
    }
    eprintln!(
        "{} truncations x 4 commands: no panic; {recovered_cases} read by inspect; {compared} recovered messages \
         byte-equal to the undamaged log's {} ({} chunks)",
        cuts.len(),
        want.len(),
        spans.len()
    );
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
    let (want, index) = reference_checked(dir.path(), &log);

    // 160 random changes, then the header (opcode and length) of every top-level record of
    // the data section overwritten: the weak spot of a reader that walks the records, where
    // a lost length would cost every record after it.
    let headers: Vec<usize> = data_records(&log).iter().map(|r| r.1).filter(|&s| s >= spans[0].0).collect();
    let mut rng = Lcg(11);
    let (mut refused, mut lossless, mut cases, mut compared) = (0, 0, 0, 0);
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
        match recovered(&case) {
            Some(got) => {
                let n = got.len() as u64;
                // A hit chunk may lose its messages; a change elsewhere (an index, the summary)
                // may cost at most the chunk the broken record points at.
                let lose = hit.map_or_else(|| (0..spans.len()).map(in_chunk).max().unwrap(), in_chunk);
                assert!(n + lose >= total, "{what}: read {n} of {total} messages");
                // What was read is the undamaged log's messages, byte for byte and in order:
                // a flipped bit inside a chunk whose CRC check was skipped or ignored would
                // come back as a payload (or log time) that differs, and fail here though
                // the count is whole. And what is lost is one chunk's messages only, the hit
                // one when the change is inside a chunk: a reader that drops the hit chunk
                // but returns its neighbour's messages twice (or loses a neighbour instead)
                // can have the right count and fails here too.
                let missing = assert_subsequence(&what, &got, &want, &index);
                compared += got.len() + check_other_paths(&what, &case, &got, &want, &index);
                let lost: std::collections::BTreeSet<usize> = missing.iter().map(|&i| want[i].0).collect();
                assert!(lost.len() <= 1, "{what}: messages of chunks {lost:?} lost");
                if let (Some(k), Some(&c)) = (hit, lost.first()) {
                    assert_eq!(c, k, "{what}: chunk {k} was hit but chunk {c} lost messages");
                }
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
    eprintln!(
        "{cases} damaged logs x 4 commands: no panic; {lossless} lost nothing, {refused} refused (magic or header hit); \
         {compared} recovered messages byte-equal to the undamaged log's"
    );
}
