//! The file index: what [`LogReader`](super::LogReader) knows of a log without
//! decompressing anything (channels, where each chunk sits and which channels it holds,
//! where the metadata and attachment records are), and how a finished log's summary
//! section gives it.
//!
//! The index is built once at open, from the summary when it is intact and otherwise by
//! [`super::recovery::scan`]; both give a [`FileIndex`], so the query side never asks where
//! its index came from. The summary is believed once its CRC checks out and the records it
//! points to are found where it says; one that is not (its header hit after the summary was
//! written) stays listed and reads as damaged, so it costs only itself.

use std::collections::BTreeMap;

use mcap::records::op;

use super::parse::{MAGIC, mcap_reason, record_at};
use super::{ChannelInfo, Integrity};
use crate::record::writer::crc32;

/// Everything [`LogReader`](super::LogReader) needs to find records in the file.
pub(super) struct FileIndex {
    pub channels: BTreeMap<u16, ChannelInfo>,
    pub chunks: Vec<ChunkEntry>,
    pub metadata: Vec<NamedRecord>,
    pub attachments: Vec<NamedRecord>,
    /// First and last message log time [ns], `None` without messages.
    pub time_ns: Option<(u64, u64)>,
}

/// One chunk record of the file.
#[derive(Clone, Debug)]
pub(super) struct ChunkEntry {
    /// Offset of the chunk record (its opcode byte) and length of the whole record.
    pub offset: u64,
    pub length: u64,
    pub start_ns: u64,
    pub end_ns: u64,
    /// Channel id -> message count in this chunk, when known without decompressing it
    /// (counts are 0 = "unknown" when taken from a summary chunk index). `None`: unknown,
    /// the chunk must be decompressed to find out.
    pub counts: Option<BTreeMap<u16, u64>>,
    /// Channel id -> offset of the message index record the writer put after this chunk
    /// (uncompressed: message times without decompressing the chunk). Empty when unknown.
    pub message_indexes: BTreeMap<u16, u64>,
}

/// A metadata or attachment record: its name and where it sits.
#[derive(Clone, Debug)]
pub(super) struct NamedRecord {
    pub name: String,
    pub offset: u64,
    pub length: u64,
}

/// The index from the summary section, and what it says of the file in `integrity`.
/// `Err(why)` when there is none or it is unusable (then `integrity` is untouched and the
/// caller falls back to [`super::recovery::scan`]).
pub(super) fn from_summary(map: &[u8], integrity: &mut Integrity) -> std::result::Result<FileIndex, String> {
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
    // A record the summary lists that is not where it says was damaged after the summary
    // was written (its opcode or length field hit): it is kept in the index and reported as
    // damaged when read, so one damaged record costs only itself. Only a summary none of
    // whose records is found describes some other data and is not believed.
    let listed = summary.chunk_indexes.len() + summary.metadata_indexes.len() + summary.attachment_indexes.len();
    let found = summary
        .chunk_indexes
        .iter()
        .filter(|c| matches!(record_at(map, c.chunk_start_offset, c.chunk_length), Some((op::CHUNK, _))))
        .count()
        + summary.metadata_indexes.iter().filter(|m| is_record(map, m.offset, m.length, op::METADATA)).count()
        + summary.attachment_indexes.iter().filter(|a| is_record(map, a.offset, a.length, op::ATTACHMENT)).count();
    if listed > 0 && found == 0 {
        return Err("none of the records its summary lists is where the summary says".into());
    }
    let mut chunks = Vec::with_capacity(summary.chunk_indexes.len());
    for ci in &summary.chunk_indexes {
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
    let metadata = summary
        .metadata_indexes
        .iter()
        .map(|m| NamedRecord { name: m.name.clone(), offset: m.offset, length: m.length })
        .collect();
    let attachments = summary
        .attachment_indexes
        .iter()
        .map(|a| NamedRecord { name: a.name.clone(), offset: a.offset, length: a.length })
        .collect();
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
    let time_ns = (stats.message_count > 0).then_some((stats.message_start_time, stats.message_end_time));
    integrity.summary = true;
    integrity.complete_chunks = chunks.len();
    integrity.messages = stats.message_count;
    integrity.readable_bytes = len;
    Ok(FileIndex { channels, chunks, metadata, attachments, time_ns })
}

/// Whether a record of kind `opcode` spans `length` bytes at `offset`.
fn is_record(map: &[u8], offset: u64, length: u64, opcode: u8) -> bool {
    matches!(record_at(map, offset, length), Some((o, _)) if o == opcode)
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
