//! Reading a powder MCAP log back, including logs of runs that were killed mid-way.
//!
//! The reader memory-maps the file and builds a small index at [`LogReader::open`]:
//! channels, chunk positions (with the channels each chunk holds), metadata and attachment
//! positions. With an intact summary the index comes from it; otherwise (killed writer,
//! damaged tail) a linear scan of the top-level records builds the same index and stops at
//! the first incomplete or damaged record, so every complete chunk before it stays readable.
//! The message indexes the writer puts after each chunk tell the scan which channels a chunk
//! holds without decompressing it, so even then the diagnostics curve is read without
//! touching particle chunks.
//!
//! Nothing here trusts a length from the file before checking it against the file size, so
//! a damaged file gives an [`Error::Input`], never a panic or a runaway allocation.
//! (The file must not be truncated by another process while it is mapped.)

use std::cell::Cell;
use std::collections::{BTreeMap, BTreeSet};
use std::fs::File;
use std::path::{Path, PathBuf};

use mcap::records::{Record, op};
use memmap2::Mmap;

use super::frame::{ParticleFrame, decode};
use super::writer::crc32;
use super::{
    DIAGNOSTICS_MESSAGE_ENCODING, PARTICLE_MESSAGE_ENCODING, TOPIC_BOUNDARY, TOPIC_DIAGNOSTICS,
    TOPIC_PARTICLES, ns_to_time, time_to_ns,
};
use super::Diagnostics;
use crate::{Error, Result};

const MAGIC: &[u8] = mcap::MAGIC;
/// Upper bound on a chunk's declared uncompressed size relative to its compressed size.
/// Real chunks compress a few-fold; a header claiming far more is damage, and believing it
/// would mean allocating that much before decompression can fail.
const MAX_CHUNK_RATIO: u64 = 1024;
const MIN_CHUNK_LIMIT: u64 = 64 << 20;
const MAX_CHUNK_BYTES: u64 = 4 << 30;

/// One channel of the log.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ChannelInfo {
    /// MCAP channel id.
    pub id: u16,
    /// Topic, e.g. `/particles`.
    pub topic: String,
    /// Number of messages on this channel (in the readable part of the file).
    pub message_count: u64,
    /// Schema name (empty when the channel has no schema).
    pub schema_name: String,
    /// Schema encoding, e.g. `jsonschema`.
    pub schema_encoding: String,
    /// Message encoding, e.g. `json`.
    pub message_encoding: String,
}

/// How much of the file could be used, for reporting on damaged or unfinished logs.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Integrity {
    /// Size of the file in bytes.
    pub file_bytes: u64,
    /// True when an intact summary section was found and used as the index.
    pub summary: bool,
    /// Number of complete chunks found.
    pub complete_chunks: usize,
    /// Number of messages in those chunks.
    pub messages: u64,
    /// Bytes from the start of the file up to the end of the last complete record used.
    pub readable_bytes: u64,
    /// Why the summary was not used (none written, damaged); `None` when it was.
    pub no_summary_reason: Option<String>,
    /// Why the linear scan stopped before a proper end of the data section (truncation,
    /// damaged record); `None` when the data section is complete.
    pub stopped: Option<String>,
}

/// What the most recent message read (diagnostics, frames, boundary) cost.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ReadCost {
    /// Chunks decompressed.
    pub chunks: usize,
    /// Bytes of those chunk records in the file.
    pub bytes: u64,
}

#[derive(Clone, Debug)]
struct ChunkEntry {
    /// Offset of the chunk record (its opcode byte) and length of the whole record.
    offset: u64,
    length: u64,
    start_ns: u64,
    end_ns: u64,
    /// Channel id -> message count in this chunk, when known without decompressing it
    /// (counts are 0 = "unknown" when taken from a summary chunk index). `None`: unknown,
    /// the chunk must be decompressed to find out.
    counts: Option<BTreeMap<u16, u64>>,
    /// Channel id -> offset of the message index record the writer put after this chunk
    /// (uncompressed: message times without decompressing the chunk). Empty when unknown.
    message_indexes: BTreeMap<u16, u64>,
}

#[derive(Clone, Debug)]
struct NamedRecord {
    name: String,
    offset: u64,
    length: u64,
}

/// A powder log opened for reading.
pub struct LogReader {
    path: PathBuf,
    map: Mmap,
    channels: BTreeMap<u16, ChannelInfo>,
    chunks: Vec<ChunkEntry>,
    metadata: Vec<NamedRecord>,
    attachments: Vec<NamedRecord>,
    time_ns: Option<(u64, u64)>,
    integrity: Integrity,
    last_cost: Cell<ReadCost>,
    /// Skip a chunk that fails to decode instead of failing the read ([`LogReader::skip_damaged`]).
    skip_damaged: bool,
    /// The damaged chunks skipped so far: (byte offset, reason), in file order, once each.
    damaged: std::cell::RefCell<Vec<(u64, String)>>,
}

/// Which topics [`LogReader::stream`] delivers.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Topics {
    pub diagnostics: bool,
    pub frames: bool,
    pub boundary: bool,
}

impl Topics {
    /// Every topic powder writes.
    pub const ALL: Topics = Topics { diagnostics: true, frames: true, boundary: true };
    /// Only the particle frames.
    pub const FRAMES: Topics = Topics { diagnostics: false, frames: true, boundary: false };
}

/// One decoded message of a log, as [`LogReader::stream`] delivers it.
#[derive(Clone, Debug)]
pub enum LogMessage {
    Diagnostics(Diagnostics),
    Frame(ParticleFrame),
    Boundary(ParticleFrame),
}

/// A raw message pulled out of a chunk.
struct RawMessage {
    log_time: u64,
    sequence: u32,
    data: Vec<u8>,
}

/// Bounds-checked little-endian cursor over a record body.
struct Cur<'a> {
    b: &'a [u8],
    p: usize,
}

impl<'a> Cur<'a> {
    fn take(&mut self, n: usize) -> Option<&'a [u8]> {
        let end = self.p.checked_add(n)?;
        let s = self.b.get(self.p..end)?;
        self.p = end;
        Some(s)
    }
    fn u32(&mut self) -> Option<u32> {
        self.take(4)
            .map(|s| u32::from_le_bytes(s.try_into().unwrap_or([0; 4])))
    }
    fn u64(&mut self) -> Option<u64> {
        self.take(8)
            .map(|s| u64::from_le_bytes(s.try_into().unwrap_or([0; 8])))
    }
    fn string(&mut self) -> Option<String> {
        let n = self.u32()? as usize;
        self.take(n)
            .map(|s| String::from_utf8_lossy(s).into_owned())
    }
}

/// Attachment record body -> (name, data), verifying its CRC when one is stored.
/// Parsed here rather than by `mcap::parse_record`, which slices without checking that the
/// body is long enough.
fn parse_attachment(body: &[u8]) -> Option<(String, &[u8])> {
    let mut c = Cur { b: body, p: 0 };
    c.u64()?; // log_time
    c.u64()?; // create_time
    let name = c.string()?;
    c.string()?; // media type
    let n = usize::try_from(c.u64()?).ok()?;
    let data = c.take(n)?;
    let covered = c.p;
    let crc = c.u32()?;
    if crc != 0 && crc32(&body[..covered]) != crc {
        return None;
    }
    Some((name, data))
}

fn mcap_reason(e: &mcap::McapError) -> String {
    match e {
        mcap::McapError::Io(io) => io.to_string(),
        other => other.to_string(),
    }
    .replace('\n', "; ")
}

/// The record at `offset` spanning `length` bytes (opcode, length field, body): its opcode
/// and body, or `None` when the range or the length field disagree with the file.
fn record_at(map: &[u8], offset: u64, length: u64) -> Option<(u8, &[u8])> {
    let start = usize::try_from(offset).ok()?;
    let end = usize::try_from(offset.checked_add(length)?).ok()?;
    let rec = map.get(start..end)?;
    if rec.len() < 9 {
        return None;
    }
    let body_len = u64::from_le_bytes(rec[1..9].try_into().ok()?);
    if body_len != rec.len() as u64 - 9 {
        return None;
    }
    Some((rec[0], &rec[9..]))
}

impl LogReader {
    /// Opens and indexes a log. A missing, empty or non-MCAP file is an [`Error::Input`]
    /// naming the file; an unfinished or damaged one opens with what could be recovered
    /// (see [`LogReader::integrity`]).
    pub fn open(path: &Path) -> Result<LogReader> {
        let shown = path.display();
        let file =
            File::open(path).map_err(|e| Error::Input(format!("cannot read log {shown}: {e}")))?;
        let len = file
            .metadata()
            .map_err(|e| Error::Input(format!("cannot read log {shown}: {e}")))?
            .len();
        if len == 0 {
            return Err(Error::Input(format!(
                "{shown} is empty, not an MCAP log; was the run killed before it started writing?"
            )));
        }
        if len < MAGIC.len() as u64 {
            return Err(Error::Input(format!(
                "{shown} is not an MCAP log (too short)"
            )));
        }
        // SAFETY: the map is read-only and we never hand out references that outlive it.
        // Another process truncating the file while it is mapped would fault; logs are not
        // rewritten in place once finished.
        let map = unsafe { Mmap::map(&file) }
            .map_err(|e| Error::Input(format!("cannot read log {shown}: {e}")))?;
        if !map.starts_with(MAGIC) {
            return Err(Error::Input(format!(
                "{shown} is not an MCAP log (it does not start with the MCAP magic bytes)"
            )));
        }
        let mut reader = LogReader {
            path: path.to_path_buf(),
            map,
            channels: BTreeMap::new(),
            chunks: Vec::new(),
            metadata: Vec::new(),
            attachments: Vec::new(),
            time_ns: None,
            integrity: Integrity {
                file_bytes: len,
                ..Integrity::default()
            },
            last_cost: Cell::new(ReadCost::default()),
            skip_damaged: false,
            damaged: Default::default(),
        };
        let summary_problem = match reader.index_from_summary() {
            Ok(()) => return Ok(reader),
            Err(why) => why,
        };
        reader.index_by_scan(summary_problem);
        Ok(reader)
    }

    /// Index from the summary section. `Err(why)` when there is none or it is unusable.
    fn index_from_summary(&mut self) -> std::result::Result<(), String> {
        let map: &[u8] = &self.map;
        let len = map.len() as u64;
        if !map.ends_with(MAGIC) || map.len() < 2 * MAGIC.len() + 29 {
            return Err("the file has no footer (the writer did not finish)".into());
        }
        check_summary_crc(map)?;
        let summary = match mcap::Summary::read(map) {
            Ok(Some(s)) => s,
            Ok(None) => return Err("the file has no summary section".into()),
            Err(e) => return Err(format!("its summary is unreadable ({})", mcap_reason(&e))),
        };
        let Some(stats) = summary.stats.as_ref() else {
            return Err("its summary has no statistics record".into());
        };
        if summary.chunk_indexes.len() != stats.chunk_count as usize
            || summary.metadata_indexes.len() != stats.metadata_count as usize
            || summary.attachment_indexes.len() != stats.attachment_count as usize
        {
            return Err("its summary lacks some chunk, metadata or attachment indexes".into());
        }
        let any_index = summary
            .chunk_indexes
            .iter()
            .any(|c| !c.message_index_offsets.is_empty());
        let mut chunks = Vec::with_capacity(summary.chunk_indexes.len());
        for ci in &summary.chunk_indexes {
            match record_at(map, ci.chunk_start_offset, ci.chunk_length) {
                Some((op::CHUNK, _)) => {}
                _ => {
                    return Err(format!(
                        "its summary points to a chunk at byte {} that is not there",
                        ci.chunk_start_offset
                    ));
                }
            }
            let counts = if any_index || stats.message_count == 0 {
                Some(ci.message_index_offsets.keys().map(|&k| (k, 0)).collect())
            } else {
                None // no message indexes at all: every chunk must be opened
            };
            chunks.push(ChunkEntry {
                offset: ci.chunk_start_offset,
                length: ci.chunk_length,
                start_ns: ci.message_start_time,
                end_ns: ci.message_end_time,
                counts,
                message_indexes: ci.message_index_offsets.clone(),
            });
        }
        let mut metadata = Vec::new();
        for mi in &summary.metadata_indexes {
            if !matches!(
                record_at(map, mi.offset, mi.length),
                Some((op::METADATA, _))
            ) {
                return Err(format!("its metadata index for {} is wrong", mi.name));
            }
            metadata.push(NamedRecord {
                name: mi.name.clone(),
                offset: mi.offset,
                length: mi.length,
            });
        }
        let mut attachments = Vec::new();
        for ai in &summary.attachment_indexes {
            if !matches!(
                record_at(map, ai.offset, ai.length),
                Some((op::ATTACHMENT, _))
            ) {
                return Err(format!("its attachment index for {} is wrong", ai.name));
            }
            attachments.push(NamedRecord {
                name: ai.name.clone(),
                offset: ai.offset,
                length: ai.length,
            });
        }
        let mut channels = BTreeMap::new();
        for (&id, ch) in &summary.channels {
            let (schema_name, schema_encoding) = match &ch.schema {
                Some(s) => (s.name.clone(), s.encoding.clone()),
                None => (String::new(), String::new()),
            };
            channels.insert(
                id,
                ChannelInfo {
                    id,
                    topic: ch.topic.clone(),
                    message_count: stats.channel_message_counts.get(&id).copied().unwrap_or(0),
                    schema_name,
                    schema_encoding,
                    message_encoding: ch.message_encoding.clone(),
                },
            );
        }
        self.time_ns =
            (stats.message_count > 0).then_some((stats.message_start_time, stats.message_end_time));
        self.integrity.summary = true;
        self.integrity.complete_chunks = chunks.len();
        self.integrity.messages = stats.message_count;
        self.integrity.readable_bytes = len;
        self.chunks = chunks;
        self.metadata = metadata;
        self.attachments = attachments;
        self.channels = channels;
        Ok(())
    }

    /// Index by walking the top-level records from the start; stops at the first record
    /// that is incomplete or does not parse. `why` says why the summary was not used.
    fn index_by_scan(&mut self, why: String) {
        let map: &[u8] = &self.map;
        let len = map.len();
        let mut pos = MAGIC.len();
        let mut chunks: Vec<ChunkEntry> = Vec::new();
        let mut metadata = Vec::new();
        let mut attachments = Vec::new();
        let mut schemas: BTreeMap<u16, (String, String)> = BTreeMap::new();
        let mut channels: BTreeMap<u16, ChannelInfo> = BTreeMap::new();
        // Whether the message indexes after the last chunk are known to be complete
        // (a later record was seen).
        let mut last_chunk_closed = true;
        let mut stopped: Option<String> = None;
        let mut clean_end = false;
        loop {
            if pos >= len {
                stopped = Some(format!("the file ends after {len} bytes without a footer"));
                break;
            }
            if len - pos < 9 {
                stopped = Some(format!(
                    "the file ends inside a record header at byte {pos}"
                ));
                break;
            }
            let opcode = map[pos];
            let body_len = u64::from_le_bytes(map[pos + 1..pos + 9].try_into().unwrap_or([0; 8]));
            let end = match usize::try_from(body_len)
                .ok()
                .and_then(|b| (pos + 9).checked_add(b))
                .filter(|&e| e <= len)
            {
                Some(e) => e,
                None if body_len == u64::MAX => {
                    // mcap writes a chunk's length when the chunk is done: this one never was.
                    stopped = Some(format!(
                        "the record at byte {pos} (opcode {opcode:#04x}) was never finished (the writer stopped inside it)"
                    ));
                    break;
                }
                None => {
                    stopped = Some(format!(
                        "the record at byte {pos} (opcode {opcode:#04x}) is cut off: it needs \
                         {body_len} bytes, the file has {} more",
                        len - pos - 9
                    ));
                    break;
                }
            };
            let body = &map[pos + 9..end];
            if opcode != op::MESSAGE_INDEX {
                last_chunk_closed = true;
            }
            let damaged = |what: &str| format!("damaged {what} record at byte {pos}");
            match opcode {
                op::HEADER => {}
                op::FOOTER | op::DATA_END => {
                    clean_end = true;
                    pos = end;
                    break;
                }
                op::SCHEMA => match mcap::parse_record(opcode, body) {
                    Ok(Record::Schema { header, .. }) => {
                        schemas.insert(header.id, (header.name, header.encoding));
                    }
                    _ => {
                        stopped = Some(damaged("schema"));
                        break;
                    }
                },
                op::CHANNEL => match mcap::parse_record(opcode, body) {
                    Ok(Record::Channel(c)) => add_channel(&mut channels, &schemas, c),
                    _ => {
                        stopped = Some(damaged("channel"));
                        break;
                    }
                },
                op::CHUNK => match mcap::parse_record(opcode, body) {
                    Ok(Record::Chunk { header, .. }) => {
                        chunks.push(ChunkEntry {
                            offset: pos as u64,
                            length: (end - pos) as u64,
                            start_ns: header.message_start_time,
                            end_ns: header.message_end_time,
                            counts: None,
                            message_indexes: BTreeMap::new(),
                        });
                        last_chunk_closed = false;
                    }
                    _ => {
                        stopped = Some(damaged("chunk"));
                        break;
                    }
                },
                op::MESSAGE_INDEX => match (mcap::parse_record(opcode, body), chunks.last_mut()) {
                    (Ok(Record::MessageIndex(mi)), Some(last)) => {
                        last.message_indexes.insert(mi.channel_id, pos as u64);
                        *last
                            .counts
                            .get_or_insert_with(BTreeMap::new)
                            .entry(mi.channel_id)
                            .or_insert(0) += mi.records.len() as u64;
                    }
                    (Ok(Record::MessageIndex(_)), None) => {}
                    _ => {
                        stopped = Some(damaged("message index"));
                        break;
                    }
                },
                op::METADATA => match mcap::parse_record(opcode, body) {
                    Ok(Record::Metadata(m)) => metadata.push(NamedRecord {
                        name: m.name,
                        offset: pos as u64,
                        length: (end - pos) as u64,
                    }),
                    _ => {
                        stopped = Some(damaged("metadata"));
                        break;
                    }
                },
                op::ATTACHMENT => match parse_attachment(body) {
                    Some((name, _)) => attachments.push(NamedRecord {
                        name,
                        offset: pos as u64,
                        length: (end - pos) as u64,
                    }),
                    None => {
                        stopped = Some(damaged("attachment"));
                        break;
                    }
                },
                // Messages outside chunks are not written by powder; other records carry
                // nothing the index needs.
                _ => {}
            }
            pos = end;
        }
        if !last_chunk_closed {
            // The scan stopped among the message indexes after the last chunk: what they
            // list may be partial, so that chunk's contents are unknown.
            if let Some(last) = chunks.last_mut() {
                last.counts = None;
                last.message_indexes.clear();
            }
        }
        // End of the last complete record, or the start of the first unusable one.
        let mut readable = pos as u64;

        // Open the chunks whose contents the message indexes did not give (the first chunk,
        // which holds only schemas and channels, and any chunk whose indexes were cut off).
        // Also learn channels from them. Stop at the first chunk that fails to decode.
        let mut opened = vec![false; chunks.len()];
        let mut keep = chunks.len();
        for (i, c) in chunks.iter_mut().enumerate() {
            if c.counts.is_some() {
                continue;
            }
            let mut counts = BTreeMap::new();
            let result = for_each_record(map, c, |r| {
                harvest(&mut schemas, &mut channels, &mut counts, r);
            });
            opened[i] = true;
            match result {
                Ok(()) => c.counts = Some(counts),
                Err(e) => {
                    stopped = Some(format!("damaged chunk at byte {}: {e}", c.offset));
                    readable = c.offset;
                    clean_end = false;
                    keep = i;
                    break;
                }
            }
        }
        chunks.truncate(keep);
        // Channel records normally sit in the first chunk; if a chunk refers to a channel not
        // seen yet, open the other chunks in order until it turns up.
        let referenced: BTreeSet<u16> = chunks
            .iter()
            .flat_map(|c| c.counts.iter().flat_map(|m| m.keys().copied()))
            .collect();
        if referenced.iter().any(|id| !channels.contains_key(id)) {
            for (i, c) in chunks.iter().enumerate() {
                if opened[i] {
                    continue;
                }
                let mut ignored = BTreeMap::new();
                let _ = for_each_record(map, c, |r| {
                    harvest(&mut schemas, &mut channels, &mut ignored, r);
                });
                if referenced.iter().all(|id| channels.contains_key(id)) {
                    break;
                }
            }
        }
        let mut total = 0;
        let mut time: Option<(u64, u64)> = None;
        for c in &chunks {
            let counts = c.counts.as_ref().map(|m| m.iter()).into_iter().flatten();
            let mut in_chunk = 0;
            for (id, n) in counts {
                if let Some(ch) = channels.get_mut(id) {
                    ch.message_count += n;
                }
                in_chunk += n;
            }
            total += in_chunk;
            if in_chunk > 0 {
                time = Some(match time {
                    None => (c.start_ns, c.end_ns),
                    Some((a, b)) => (a.min(c.start_ns), b.max(c.end_ns)),
                });
            }
        }
        if !clean_end && stopped.is_none() {
            stopped = Some("the data section has no proper end".into());
        }
        self.integrity.summary = false;
        self.integrity.no_summary_reason = Some(why);
        self.integrity.complete_chunks = chunks.len();
        self.integrity.messages = total;
        self.integrity.readable_bytes = readable;
        self.integrity.stopped = stopped;
        self.chunks = chunks;
        self.metadata = metadata;
        self.attachments = attachments;
        self.channels = channels;
        self.time_ns = time;
    }

    /// The resolved scene the run used (the `resolved_scene.json` attachment), parsed;
    /// `None` when the log has none or it is not JSON (a damaged or foreign log).
    pub fn resolved_scene(&self) -> Option<serde_json::Value> {
        self.attachment(super::ATTACHMENT_RESOLVED_SCENE).and_then(|b| serde_json::from_slice(&b).ok())
    }

    /// The terrain grid of a run on a DEM, from the attachment of the file its resolved
    /// scene names (`None` for a scene without terrain).
    pub fn terrain(&self) -> Result<Option<crate::scene::terrain::Dem>> {
        let resolved = self.resolved_scene();
        let Some(mut section) = resolved.as_ref().map(|r| r["scene"]["terrain"].clone()).filter(|t| !t.is_null()) else {
            return Ok(None);
        };
        // The content hash is recorded for the scene's identity, not read from scenes.
        if let Some(t) = section.as_object_mut() {
            t.remove("sha256");
        }
        let shown = self.path.display();
        let terrain: crate::scene::Terrain = serde_json::from_value(section)
            .map_err(|e| Error::input(format!("{shown}: the resolved scene's terrain section: {e}")))?;
        let file = &terrain.file;
        let bytes = self
            .attachment(file)
            .ok_or_else(|| Error::input(format!("{shown}: the run's terrain grid {file} is not attached to the log")))?;
        terrain
            .read_grid(&bytes)
            .map(Some)
            .map_err(|e| Error::input(format!("{shown}: the attached terrain grid {file}: {e}")))
    }

    /// Reads past damaged chunks (a failed CRC, a broken compression stream) instead of
    /// refusing the log: for viewing and exporting what survives. Checks and goldens keep the
    /// default, which refuses a log with a damaged chunk (its curves would have holes).
    pub fn skip_damaged(&mut self, skip: bool) {
        self.skip_damaged = skip;
    }

    /// The damaged chunks skipped so far, as "the chunk at byte N (reason)" lines.
    pub fn damaged_chunks(&self) -> Vec<String> {
        self.damaged.borrow().iter().map(|(o, why)| format!("the chunk at byte {o} ({why})")).collect()
    }

    /// The file this reader reads.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// True when the file has an intact summary section (it was finished properly) and the
    /// index came from it.
    pub fn has_summary(&self) -> bool {
        self.integrity.summary
    }

    /// How much of the file was usable; see [`Integrity`].
    pub fn integrity(&self) -> &Integrity {
        &self.integrity
    }

    /// What the most recent `diagnostics`/`frames`/`boundary` call read.
    pub fn last_read_cost(&self) -> ReadCost {
        self.last_cost.get()
    }

    /// The channels, in id order.
    pub fn channels(&self) -> Vec<ChannelInfo> {
        self.channels.values().cloned().collect()
    }

    /// First and last message log time, in seconds of simulation time.
    pub fn time_range(&self) -> Option<(f64, f64)> {
        self.time_ns.map(|(a, b)| (ns_to_time(a), ns_to_time(b)))
    }

    /// Names of the metadata records, in file order.
    pub fn metadata_names(&self) -> Vec<String> {
        self.metadata.iter().map(|m| m.name.clone()).collect()
    }

    /// The first metadata record called `name`.
    pub fn metadata(&self, name: &str) -> Option<BTreeMap<String, String>> {
        let rec = self.metadata.iter().find(|m| m.name == name)?;
        let (opcode, body) = record_at(&self.map, rec.offset, rec.length)?;
        match mcap::parse_record(opcode, body) {
            Ok(Record::Metadata(m)) => Some(m.metadata),
            _ => None,
        }
    }

    /// Names of the attachments, in file order.
    pub fn attachment_names(&self) -> Vec<String> {
        self.attachments.iter().map(|a| a.name.clone()).collect()
    }

    /// The content of the first attachment called `name` (`None` also when its CRC fails).
    pub fn attachment(&self, name: &str) -> Option<Vec<u8>> {
        let rec = self.attachments.iter().find(|a| a.name == name)?;
        let (_, body) = record_at(&self.map, rec.offset, rec.length)?;
        parse_attachment(body).map(|(_, data)| data.to_vec())
    }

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

/// Verifies the footer and the summary section's CRC before `mcap::Summary::read` parses
/// it: that parser trusts record lengths inside the summary, so only a summary known to be
/// byte-for-byte what the writer wrote is handed to it.
fn check_summary_crc(map: &[u8]) -> std::result::Result<(), String> {
    const FOOTER_AND_MAGIC: usize = 1 + 8 + 8 + 8 + 4 + 8;
    if map.len() < MAGIC.len() + FOOTER_AND_MAGIC {
        return Err("the file is too short to hold a footer".into());
    }
    let footer_start = map.len() - FOOTER_AND_MAGIC;
    let f = &map[footer_start..];
    let body_len = u64::from_le_bytes(f[1..9].try_into().unwrap_or([0; 8]));
    if f[0] != op::FOOTER || body_len != 20 {
        return Err("the file has no footer record (the writer did not finish)".into());
    }
    let summary_start = u64::from_le_bytes(f[9..17].try_into().unwrap_or([0; 8]));
    let crc = u32::from_le_bytes(f[25..29].try_into().unwrap_or([0; 4]));
    if summary_start == 0 {
        return Err("the file has no summary section".into());
    }
    let start = usize::try_from(summary_start)
        .ok()
        .filter(|&s| s >= MAGIC.len() && s <= footer_start)
        .ok_or_else(|| "its footer points outside the file".to_string())?;
    if crc != 0 && crc32(&map[start..footer_start + 25]) != crc {
        return Err("its summary section is damaged (CRC mismatch)".into());
    }
    Ok(())
}

fn add_channel(
    channels: &mut BTreeMap<u16, ChannelInfo>,
    schemas: &BTreeMap<u16, (String, String)>,
    c: mcap::records::Channel,
) {
    let (schema_name, schema_encoding) = schemas.get(&c.schema_id).cloned().unwrap_or_default();
    channels.entry(c.id).or_insert(ChannelInfo {
        id: c.id,
        topic: c.topic,
        message_count: 0,
        schema_name,
        schema_encoding,
        message_encoding: c.message_encoding,
    });
}

/// Collects schemas, channels and per-channel message counts from records inside a chunk.
fn harvest(
    schemas: &mut BTreeMap<u16, (String, String)>,
    channels: &mut BTreeMap<u16, ChannelInfo>,
    counts: &mut BTreeMap<u16, u64>,
    r: Record<'_>,
) {
    match r {
        Record::Schema { header, .. } => {
            schemas
                .entry(header.id)
                .or_insert((header.name, header.encoding));
        }
        Record::Channel(c) => add_channel(channels, schemas, c),
        Record::Message { header, .. } => *counts.entry(header.channel_id).or_insert(0) += 1,
        _ => {}
    }
}

/// Decompresses one chunk and hands each record inside to `f`.
///
/// Uses mcap's sans-io reader with `prevalidate_chunk_crcs` and a record length limit
/// rather than `mcap::read::ChunkReader`: the latter trusts the record lengths it finds in
/// the decompressed bytes and will try to allocate whatever a damaged chunk claims. Here the
/// whole chunk is decompressed (within the limit) and its CRC checked before any record is
/// read from it, so a damaged chunk is an error and never reaches `f`.
fn for_each_record(
    map: &[u8],
    c: &ChunkEntry,
    mut f: impl FnMut(Record<'_>),
) -> std::result::Result<(), String> {
    use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
    let (opcode, body) = record_at(map, c.offset, c.length)
        .ok_or_else(|| "the chunk record does not fit the file".to_string())?;
    if opcode != op::CHUNK {
        return Err("no chunk record at the indexed offset".into());
    }
    let header = match mcap::parse_record(opcode, body) {
        Ok(Record::Chunk { header, .. }) => header,
        Ok(_) => return Err("not a chunk".into()),
        Err(e) => return Err(mcap_reason(&e)),
    };
    let limit = (header.compressed_size.saturating_mul(MAX_CHUNK_RATIO)).clamp(MIN_CHUNK_LIMIT, MAX_CHUNK_BYTES);
    if header.uncompressed_size > limit {
        return Err(format!(
            "implausible uncompressed size {} for {} compressed bytes",
            header.uncompressed_size, header.compressed_size
        ));
    }
    let mut reader = LinearReader::new_with_options(
        LinearReaderOptions::default()
            .with_skip_start_magic(true)
            .with_skip_end_magic(true)
            .with_prevalidate_chunk_crcs(true)
            .with_record_length_limit(usize::try_from(limit).unwrap_or(usize::MAX)),
    );
    // The chunk record alone, as if it were a file without magic.
    let mut input = &map[c.offset as usize..(c.offset + c.length) as usize];
    while let Some(event) = reader.next_event() {
        match event {
            Ok(LinearReadEvent::ReadRequest(need)) => {
                let k = need.min(input.len());
                reader.insert(k).copy_from_slice(&input[..k]);
                reader.notify_read(k);
                input = &input[k..];
            }
            Ok(LinearReadEvent::Record { opcode, data }) => {
                match mcap::parse_record(opcode, data) {
                    Ok(r) => f(r),
                    Err(e) => return Err(mcap_reason(&e)),
                }
            }
            Err(e) => return Err(mcap_reason(&e)),
        }
    }
    Ok(())
}
