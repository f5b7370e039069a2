//! Recovery: the file index of a log whose summary is missing or damaged (a killed
//! writer, a cut-off copy, flipped bytes), built by scanning the records from the start.
//!
//! The scan keeps every complete record up to the first incomplete or damaged one, so a
//! run killed mid-way still shows its curve up to the last finished chunk. The message
//! indexes the writer puts after each chunk say which channels it holds; only the chunks
//! without them (the first, with the schemas and channels, and one whose indexes were cut
//! off) are decompressed here, more only while a channel is missing its channel record, and
//! a chunk that fails to decode ends the usable part.

use std::collections::{BTreeMap, BTreeSet};

use mcap::records::{Record, op};

use super::index::{ChunkEntry, FileIndex, NamedRecord};
use super::parse::{MAGIC, for_each_record, parse_attachment};
use super::{ChannelInfo, Integrity};

/// The index built by walking the top-level records from the start, and what could be used
/// of the file in `integrity`; stops at the first record that is incomplete or does not
/// parse. `why` says why the summary was not used.
pub(super) fn scan(map: &[u8], why: String, integrity: &mut Integrity) -> FileIndex {
    let Walk { mut chunks, metadata, attachments, mut schemas, mut channels, end, mut stopped, mut clean_end } =
        walk(map);
    // End of the last complete record, or the start of the first unusable one.
    let mut readable = end as u64;
    let (opened, damaged) = open_unindexed(map, &mut chunks, &mut schemas, &mut channels);
    if let Some((offset, e)) = damaged {
        stopped = Some(format!("damaged chunk at byte {offset}: {e}"));
        readable = offset;
        clean_end = false;
    }
    find_missing_channels(map, &chunks, &opened, &mut schemas, &mut channels);
    let (total, time) = tally(&chunks, &mut channels);
    if !clean_end && stopped.is_none() {
        stopped = Some("the data section has no proper end".into());
    }
    integrity.summary = false;
    integrity.no_summary_reason = Some(why);
    integrity.complete_chunks = chunks.len();
    integrity.messages = total;
    integrity.readable_bytes = readable;
    integrity.stopped = stopped;
    FileIndex { channels, chunks, metadata, attachments, time_ns: time }
}

/// What [`walk`] found in the top-level records.
struct Walk {
    chunks: Vec<ChunkEntry>,
    metadata: Vec<NamedRecord>,
    attachments: Vec<NamedRecord>,
    /// Schema id -> (name, encoding).
    schemas: BTreeMap<u16, (String, String)>,
    channels: BTreeMap<u16, ChannelInfo>,
    /// End of the last complete record, or the start of the first unusable one.
    end: usize,
    /// Why the walk stopped before a footer or data end record; `None` when it did not.
    stopped: Option<String>,
    /// True when the walk reached a footer or data end record.
    clean_end: bool,
}

/// Walks the top-level records from after the magic to the first one that is incomplete
/// or does not parse, noting chunks (with the channels and message counts their message
/// indexes give), metadata, attachments, schemas and channels. A chunk whose message
/// indexes may be cut off is left with its contents unknown.
fn walk(map: &[u8]) -> Walk {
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
    Walk { chunks, metadata, attachments, schemas, channels, end: pos, stopped, clean_end }
}

/// Opens the chunks whose contents the message indexes did not give (the first chunk,
/// which holds only schemas and channels, and any chunk whose indexes were cut off),
/// counting their messages and learning channels from them. Stops at the first chunk that
/// fails to decode and drops it and every chunk after it; returns which chunks were opened,
/// and the offset of the damaged one with why it failed.
fn open_unindexed(
    map: &[u8],
    chunks: &mut Vec<ChunkEntry>,
    schemas: &mut BTreeMap<u16, (String, String)>,
    channels: &mut BTreeMap<u16, ChannelInfo>,
) -> (Vec<bool>, Option<(u64, String)>) {
    let mut opened = vec![false; chunks.len()];
    let mut keep = chunks.len();
    let mut damaged = None;
    for (i, c) in chunks.iter_mut().enumerate() {
        if c.counts.is_some() {
            continue;
        }
        let mut counts = BTreeMap::new();
        let result = for_each_record(map, c, |r| {
            harvest(schemas, channels, &mut counts, r);
        });
        opened[i] = true;
        match result {
            Ok(()) => c.counts = Some(counts),
            Err(e) => {
                damaged = Some((c.offset, e));
                keep = i;
                break;
            }
        }
    }
    chunks.truncate(keep);
    (opened, damaged)
}

/// Channel records normally sit in the first chunk; if a chunk refers to a channel not
/// seen yet, opens the chunks not opened so far, in order, until it turns up.
fn find_missing_channels(
    map: &[u8],
    chunks: &[ChunkEntry],
    opened: &[bool],
    schemas: &mut BTreeMap<u16, (String, String)>,
    channels: &mut BTreeMap<u16, ChannelInfo>,
) {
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
                harvest(schemas, channels, &mut ignored, r);
            });
            if referenced.iter().all(|id| channels.contains_key(id)) {
                break;
            }
        }
    }
}

/// Adds each chunk's message counts to its channels' counts; returns the total message
/// count and the time range of the chunks that hold messages.
fn tally(chunks: &[ChunkEntry], channels: &mut BTreeMap<u16, ChannelInfo>) -> (u64, Option<(u64, u64)>) {
    let mut total = 0;
    let mut time: Option<(u64, u64)> = None;
    for c in chunks {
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
    (total, time)
}

/// Adds a channel record to `channels` with its schema's name and encoding (empty when the
/// schema was not seen); the first record of an id wins.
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
