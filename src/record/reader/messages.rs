//! Reading messages out of the chunks: the diagnostics curve, the particle frames and
//! their times, the boundary, and the bounded-memory stream replay and export use.
//!
//! Every read goes through [`LogReader::visit_chunks`], which opens only the chunks the
//! index says may hold the wanted channels in the wanted time window, one at a time, and
//! deals with a chunk that fails to decode (an error with a summary, the end of the usable
//! part without one, skipped under [`LogReader::skip_damaged`]). Frame times come from the
//! message index records where they are complete, so listing them decompresses nothing.

use std::collections::{BTreeMap, BTreeSet};

use mcap::records::{Record, op};

use super::index::ChunkEntry;
use super::parse::{for_each_record, record_at};
use super::{LogMessage, LogReader, ReadCost, Topics};
use crate::record::frame::{ParticleFrame, decode};
use crate::record::{
    DIAGNOSTICS_MESSAGE_ENCODING, PARTICLE_MESSAGE_ENCODING, TOPIC_BOUNDARY, TOPIC_DIAGNOSTICS,
    TOPIC_PARTICLES, ns_to_time, time_to_ns,
};
use crate::record::Diagnostics;
use crate::{Error, Result};

/// A raw message pulled out of a chunk.
struct RawMessage {
    log_time: u64,
    sequence: u32,
    data: Vec<u8>,
}

impl LogReader {
    fn channel_ids(&self, topic: &str) -> BTreeSet<u16> {
        self.channels
            .values()
            .filter(|c| c.topic == topic)
            .map(|c| c.id)
            .collect()
    }

    fn check_encoding(&self, topic: &str, expected: &str) -> Result<()> {
        for c in self.channels.values().filter(|c| c.topic == topic) {
            // Frames carry their own layout version; v1 logs (no phi) are still read.
            let older = expected == PARTICLE_MESSAGE_ENCODING && c.message_encoding == "powder.particles.v1";
            if c.message_encoding != expected && !older {
                return Err(Error::Input(format!(
                    "{}: {topic} has message encoding {:?}; this powder reads {expected:?} \
                     (a log from another powder version?)",
                    self.path.display(),
                    c.message_encoding
                )));
            }
        }
        Ok(())
    }

    /// All messages on `topic` in (log time, sequence) order, opening only the chunks that
    /// hold that topic. Without a summary, a chunk that fails to decode ends the read (the
    /// messages before it are returned); with one, it is an error.
    fn read_topic(&self, topic: &str) -> Result<Vec<RawMessage>> {
        self.read_topic_in(topic, None, true)
    }

    /// [`LogReader::read_topic`] limited to messages with log time in `window` (inclusive,
    /// ns), skipping chunks whose time range misses it; without `keep_data` the messages come
    /// back with empty data (their times only).
    fn read_topic_in(&self, topic: &str, window: Option<(u64, u64)>, keep_data: bool) -> Result<Vec<RawMessage>> {
        let ids = self.channel_ids(topic);
        let mut out = Vec::new();
        self.visit_chunks(&ids, &BTreeSet::new(), window, keep_data, |mine| {
            out.extend(mine.into_iter().map(|(_, m)| m));
            Ok(std::ops::ControlFlow::Continue(()))
        })?;
        out.sort_by_key(|m| (m.log_time, m.sequence));
        Ok(out)
    }

    /// Visits, in file order, every chunk that may hold messages of the channels `ids` with
    /// log time in `window` (ns, inclusive; channels in `any_time` are taken whatever their
    /// time), and hands `f` that chunk's matching messages sorted by (log time, sequence),
    /// with their channel ids. One chunk is decompressed at a time. Without a summary, a
    /// chunk that fails to decode ends the visit (what came before stands); with one, it is
    /// an error. Records what was read in [`LogReader::last_read_cost`].
    fn visit_chunks(
        &self,
        ids: &BTreeSet<u16>,
        any_time: &BTreeSet<u16>,
        window: Option<(u64, u64)>,
        keep_data: bool,
        mut f: impl FnMut(Vec<(u16, RawMessage)>) -> Result<std::ops::ControlFlow<()>>,
    ) -> Result<()> {
        if ids.is_empty() {
            self.last_cost.set(ReadCost::default());
            return Ok(());
        }
        let inside = |t: u64| window.is_none_or(|(a, b)| a <= t && t <= b);
        let mut cost = ReadCost::default();
        let result = (|| {
            for c in &self.chunks {
                if let Some(counts) = &c.counts
                    && !counts.keys().any(|k| ids.contains(k))
                {
                    continue;
                }
                let timeless =
                    !any_time.is_empty() && c.counts.as_ref().is_none_or(|m| m.keys().any(|k| any_time.contains(k)));
                if !timeless && window.is_some_and(|(a, b)| c.end_ns < a || c.start_ns > b) {
                    continue;
                }
                cost.chunks += 1;
                cost.bytes += c.length;
                let mut mine = Vec::new();
                let decoded = for_each_record(&self.map, c, |r| {
                    if let Record::Message { header, data } = r
                        && ids.contains(&header.channel_id)
                        && (any_time.contains(&header.channel_id) || inside(header.log_time))
                    {
                        let data = if keep_data { data.into_owned() } else { Vec::new() };
                        mine.push((header.channel_id, RawMessage { log_time: header.log_time, sequence: header.sequence, data }));
                    }
                });
                match decoded {
                    Ok(()) => {}
                    Err(e) if self.skip_damaged => {
                        // Its messages are lost; every other chunk is read as usual.
                        let mut d = self.damaged.borrow_mut();
                        if !d.iter().any(|(o, _)| *o == c.offset) {
                            d.push((c.offset, e.to_string()));
                        }
                        continue;
                    }
                    Err(e) if self.integrity.summary => {
                        return Err(Error::Input(format!(
                            "{}: the chunk at byte {} is damaged ({e}); the log cannot be read",
                            self.path.display(),
                            c.offset
                        )));
                    }
                    Err(_) => break,
                }
                mine.sort_by_key(|(_, m)| (m.log_time, m.sequence));
                if f(mine)?.is_break() {
                    break;
                }
            }
            Ok(())
        })();
        self.last_cost.set(cost);
        result
    }

    /// The whole diagnostics curve, in time order. Reads only chunks that hold
    /// `/diagnostics` messages (see [`LogReader::last_read_cost`]).
    pub fn diagnostics(&self) -> Result<Vec<Diagnostics>> {
        self.check_encoding(TOPIC_DIAGNOSTICS, DIAGNOSTICS_MESSAGE_ENCODING)?;
        self.read_topic(TOPIC_DIAGNOSTICS)?
            .into_iter()
            .map(|m| self.decode_diagnostics(&m))
            .collect()
    }

    fn decode_diagnostics(&self, m: &RawMessage) -> Result<Diagnostics> {
        let parsed = match exact_flat_json(&m.data) {
            Some(v) => serde_json::from_value(v),
            None => serde_json::from_slice(&m.data),
        };
        parsed.map_err(|e| {
            Error::Input(format!(
                "{}: /diagnostics message {} (t = {} s) does not match \
                 schemas/diagnostics.schema.json: {e}",
                self.path.display(),
                m.sequence,
                ns_to_time(m.log_time)
            ))
        })
    }

    fn decode_frame(&self, topic: &str, m: &RawMessage) -> Result<ParticleFrame> {
        decode(&m.data)
            .map_err(|e| Error::Input(format!("{}: {topic} message {}: {e}", self.path.display(), m.sequence)))
    }

    /// Streams the messages of the topics in `what`, decoded, in log order, to `f`: one
    /// chunk is decompressed at a time and one message decoded at a time, so memory stays
    /// bounded by a chunk plus a frame whatever the size of the log (replay and frame
    /// export use this). Log order is time order: the writer appends in time. `window`
    /// (seconds, inclusive) skips chunks and messages outside it; the boundary, written
    /// once at t = 0, is delivered whatever the window. `f` returns
    /// [`std::ops::ControlFlow::Break`] to stop early. Damaged chunks end the stream as in
    /// [`LogReader::diagnostics`].
    pub fn stream(
        &self,
        what: Topics,
        window: Option<(f64, f64)>,
        mut f: impl FnMut(LogMessage) -> Result<std::ops::ControlFlow<()>>,
    ) -> Result<()> {
        let mut wanted: BTreeMap<u16, &'static str> = BTreeMap::new();
        let mut add = |on: bool, topic: &'static str, encoding: &str| -> Result<()> {
            if on {
                self.check_encoding(topic, encoding)?;
                for id in self.channel_ids(topic) {
                    wanted.insert(id, topic);
                }
            }
            Ok(())
        };
        add(what.diagnostics, TOPIC_DIAGNOSTICS, DIAGNOSTICS_MESSAGE_ENCODING)?;
        add(what.frames, TOPIC_PARTICLES, PARTICLE_MESSAGE_ENCODING)?;
        add(what.boundary, TOPIC_BOUNDARY, PARTICLE_MESSAGE_ENCODING)?;
        let window_ns = window.map(|(a, b)| (time_to_ns(a.max(0.0)), time_to_ns(b.max(0.0))));
        let ids: BTreeSet<u16> = wanted.keys().copied().collect();
        let any_time: BTreeSet<u16> = wanted.iter().filter(|(_, t)| **t == TOPIC_BOUNDARY).map(|(k, _)| *k).collect();
        self.visit_chunks(&ids, &any_time, window_ns, true, |mine| {
            for (channel, m) in mine {
                let topic = wanted[&channel];
                let msg = match topic {
                    TOPIC_DIAGNOSTICS => LogMessage::Diagnostics(self.decode_diagnostics(&m)?),
                    TOPIC_PARTICLES => LogMessage::Frame(self.decode_frame(topic, &m)?),
                    _ => LogMessage::Boundary(self.decode_frame(topic, &m)?),
                };
                if f(msg)?.is_break() {
                    return Ok(std::ops::ControlFlow::Break(()));
                }
            }
            Ok(std::ops::ControlFlow::Continue(()))
        })
    }

    fn decode_all(&self, topic: &str) -> Result<Vec<ParticleFrame>> {
        self.check_encoding(topic, PARTICLE_MESSAGE_ENCODING)?;
        self.read_topic(topic)?.iter().map(|m| self.decode_frame(topic, m)).collect()
    }

    /// The log times of `channel`'s messages in chunk `c` from the message index record
    /// after it, or `None` when there is none or it does not check out (then the chunk must
    /// be opened).
    fn indexed_times(&self, c: &ChunkEntry, channel: u16) -> Option<Vec<u64>> {
        let &offset = c.message_indexes.get(&channel)?;
        let start = usize::try_from(offset).ok()?;
        let head = self.map.get(start..start.checked_add(9)?)?;
        let body_len = u64::from_le_bytes(head[1..9].try_into().ok()?);
        let (opcode, body) = record_at(&self.map, offset, body_len.checked_add(9)?)?;
        if opcode != op::MESSAGE_INDEX {
            return None;
        }
        match mcap::parse_record(opcode, body) {
            Ok(Record::MessageIndex(mi)) if mi.channel_id == channel => {
                let times: Vec<u64> = mi.records.iter().map(|r| r.log_time).collect();
                times.iter().all(|&t| c.start_ns <= t && t <= c.end_ns).then_some(times)
            }
            _ => None,
        }
    }

    /// All particle frames, in time order.
    pub fn frames(&self) -> Result<Vec<ParticleFrame>> {
        self.decode_all(TOPIC_PARTICLES)
    }

    /// The simulation times [s] of the particle frames, in order, without decoding them.
    /// Taken from the message index records (no decompression) where every chunk holding
    /// frames has one; otherwise each frame's chunk is decompressed once to find them.
    pub fn frame_times(&self) -> Result<Vec<f64>> {
        self.check_encoding(TOPIC_PARTICLES, PARTICLE_MESSAGE_ENCODING)?;
        let ids = self.channel_ids(TOPIC_PARTICLES);
        let mut indexed: Vec<u64> = Vec::new();
        let mut complete = true;
        'chunks: for c in &self.chunks {
            match &c.counts {
                Some(counts) => {
                    for id in counts.keys().filter(|k| ids.contains(k)) {
                        match self.indexed_times(c, *id) {
                            Some(t) => indexed.extend(t),
                            None => {
                                complete = false;
                                break 'chunks;
                            }
                        }
                    }
                }
                None => {
                    complete = false;
                    break;
                }
            }
        }
        if complete {
            self.last_cost.set(ReadCost::default());
            indexed.sort_unstable();
            return Ok(indexed.into_iter().map(ns_to_time).collect());
        }
        Ok(self.read_topic_in(TOPIC_PARTICLES, None, false)?.iter().map(|m| ns_to_time(m.log_time)).collect())
    }

    /// The particle frames with log times in [t0, t1] (seconds, inclusive, on the log's
    /// nanosecond clock), reading only the chunks that overlap that window.
    pub fn frames_between(&self, t0: f64, t1: f64) -> Result<Vec<ParticleFrame>> {
        self.check_encoding(TOPIC_PARTICLES, PARTICLE_MESSAGE_ENCODING)?;
        let window = (time_to_ns(t0.max(0.0)), time_to_ns(t1.max(0.0)));
        self.read_topic_in(TOPIC_PARTICLES, Some(window), true)?
            .iter()
            .map(|m| self.decode_frame(TOPIC_PARTICLES, m))
            .collect()
    }

    /// The boundary particles, if the log has them.
    pub fn boundary(&self) -> Result<Option<ParticleFrame>> {
        Ok(self.decode_all(TOPIC_BOUNDARY)?.into_iter().next())
    }
}

/// Parses a flat JSON object of numbers (what a diagnostics message is) with exactly
/// rounded floats. serde_json without its `float_roundtrip` feature may read a float one
/// ulp off, so a curve read back would not equal the one written; `f64::from_str` is
/// correctly rounded. Anything else (nesting, strings, escapes) returns `None` and the
/// caller falls back to serde_json.
fn exact_flat_json(data: &[u8]) -> Option<serde_json::Value> {
    let s = std::str::from_utf8(data).ok()?.trim();
    let inner = s.strip_prefix('{')?.strip_suffix('}')?;
    let mut map = serde_json::Map::new();
    if inner.trim().is_empty() {
        return Some(serde_json::Value::Object(map));
    }
    for part in inner.split(',') {
        let (k, v) = part.split_once(':')?;
        let k = k.trim().strip_prefix('"')?.strip_suffix('"')?;
        if k.contains(['"', '\\']) {
            return None;
        }
        let v = v.trim();
        let json_number = v.starts_with(|c: char| c == '-' || c.is_ascii_digit())
            && v.chars().all(|c| c.is_ascii_digit() || "+-.eE".contains(c));
        if !json_number {
            return None;
        }
        let value = if let Ok(u) = v.parse::<u64>() {
            serde_json::Value::from(u)
        } else if let Ok(i) = v.parse::<i64>() {
            serde_json::Value::from(i)
        } else {
            let f = v.parse::<f64>().ok().filter(|f| f.is_finite())?;
            serde_json::Value::from(f)
        };
        if map.insert(k.to_string(), value).is_some() {
            return None;
        }
    }
    Some(serde_json::Value::Object(map))
}
