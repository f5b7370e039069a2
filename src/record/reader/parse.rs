//! Bounds-checked parsing of MCAP records straight from the mapped file, shared by the
//! index, the recovery scan and the message reads.
//!
//! This is where the reader's promise is kept that no length read from the file is
//! believed before it is checked against the file: a record's range against the file size,
//! an attachment's fields against its body, a chunk's declared uncompressed size against a
//! bound, its CRC before any record inside is read. A damaged file is then a `None` or an
//! `Err(reason)` here, never a panic or a runaway allocation.

use mcap::records::{Record, op};

use super::index::ChunkEntry;
use crate::record::writer::crc32;

/// The bytes an MCAP file starts and ends with.
pub(super) const MAGIC: &[u8] = mcap::MAGIC;
/// Upper bound on a chunk's declared uncompressed size relative to its compressed size.
/// Real chunks compress a few-fold; a header claiming far more is damage, and believing it
/// would mean allocating that much before decompression can fail.
const MAX_CHUNK_RATIO: u64 = 1024;
/// Floor and ceiling of that bound: a tiny chunk may still hold a large frame, and no chunk
/// powder writes comes near 4 GiB.
const MIN_CHUNK_LIMIT: u64 = 64 << 20;
const MAX_CHUNK_BYTES: u64 = 4 << 30;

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
pub(super) fn parse_attachment(body: &[u8]) -> Option<(String, &[u8])> {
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

/// An mcap error as one line, for the reasons the reader reports.
pub(super) fn mcap_reason(e: &mcap::McapError) -> String {
    match e {
        mcap::McapError::Io(io) => io.to_string(),
        other => other.to_string(),
    }
    .replace('\n', "; ")
}

/// The record at `offset` spanning `length` bytes (opcode, length field, body): its opcode
/// and body, or `None` when the range or the length field disagree with the file.
pub(super) fn record_at(map: &[u8], offset: u64, length: u64) -> Option<(u8, &[u8])> {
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

/// Decompresses one chunk and hands each record inside to `f`.
///
/// Uses mcap's sans-io reader with `prevalidate_chunk_crcs` and a record length limit
/// rather than `mcap::read::ChunkReader`: the latter trusts the record lengths it finds in
/// the decompressed bytes and will try to allocate whatever a damaged chunk claims. Here the
/// whole chunk is decompressed (within the limit) and its CRC checked before any record is
/// read from it, so a damaged chunk is an error and never reaches `f`.
pub(super) fn for_each_record(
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
