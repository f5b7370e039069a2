//! Writing a run as an MCAP log (DESIGN.md section 4).
//!
//! Choices and why:
//! - zstd chunks, summary, chunk and message indexes on, so readers can seek.
//! - Every particle frame gets its own chunk (`flush()` before and after it). The mcap writer
//!   otherwise keeps one open chunk for all channels, so the tiny diagnostics messages would
//!   share chunks with megabyte frames and reading the diagnostic curve would decompress every
//!   frame (DESIGN.md section 7: 7.8 MB -> 5 kB read).
//! - No size-triggered chunk splits (`chunk_size(None)`): chunks end only where this writer
//!   says, and every chunk end is followed by a flush of the `BufWriter`, so a killed writer
//!   leaves a file whose complete chunks are all on disk. Diagnostics close their chunk every
//!   [`DIAGNOSTICS_PER_CHUNK`] messages, which bounds what a kill can lose between frames.
//! - Single-threaded zstd and no wall-clock values anywhere in the data, and the summary's
//!   schema and channel records are put in id order at the end (the mcap crate emits them in
//!   `HashMap` order, which differs from process to process), so identical runs produce
//!   identical bytes.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, Compression, McapError, WriteOptions};

use super::foxglove;
use super::frame::{ParticleFrame, encode};
use super::{
    ATTACHMENT_RESOLVED_SCENE, DIAGNOSTICS_MESSAGE_ENCODING, DIAGNOSTICS_SCHEMA_ENCODING,
    DIAGNOSTICS_SCHEMA_JSON, DIAGNOSTICS_SCHEMA_NAME, METADATA_OUTCOME, METADATA_RUN,
    PARTICLE_LAYOUT_JSON, PARTICLE_MESSAGE_ENCODING, PARTICLE_SCHEMA_ENCODING,
    PARTICLE_SCHEMA_NAME, TOPIC_BOUNDARY, TOPIC_DIAGNOSTICS, TOPIC_PARTICLES, time_to_ns,
};
use super::Diagnostics;
use crate::{Error, Result};

/// Diagnostics messages per chunk when no frame closes the chunk earlier. About 300 bytes
/// each, so a chunk stays well under 100 kB raw; a killed run loses at most this many samples.
pub const DIAGNOSTICS_PER_CHUNK: usize = 256;

/// A log being written. Dropping it without [`LogWriter::finish`] still finishes the file
/// (summary and footer) on a best-effort basis, so early returns leave a valid log.
pub struct LogWriter {
    mcap: Option<mcap::Writer<BufWriter<File>>>,
    path: PathBuf,
    ch_diagnostics: u16,
    ch_particles: u16,
    ch_boundary: u16,
    /// The `/foxglove/particles` channel, when asked for.
    ch_foxglove: Option<u16>,
    seq_diagnostics: u32,
    seq_particles: u32,
    seq_boundary: u32,
    diagnostics_in_chunk: usize,
}

/// Optional parts of a log.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct WriterOptions {
    /// Also write every particle frame as a protobuf `foxglove.PointCloud` on
    /// `/foxglove/particles` (see [`super::foxglove`]).
    pub foxglove: bool,
    /// Refuse an existing regular file at the path unless this is set (`--force`); see
    /// [`crate::output`]. [`LogWriter::create`] sets it: library callers name their paths.
    pub overwrite: bool,
}

/// The reason inside an mcap error, on one line (`McapError::Io` hides the OS message).
fn reason(e: &McapError) -> String {
    let s = match e {
        McapError::Io(io) => io.to_string(),
        other => other.to_string(),
    };
    s.replace('\n', "; ")
}

impl LogWriter {
    fn io_error(&self, why: impl std::fmt::Display) -> Error {
        write_error(&self.path, why)
    }

    fn w(&mut self) -> Result<&mut mcap::Writer<BufWriter<File>>> {
        self.mcap
            .as_mut()
            .ok_or_else(|| Error::Io(format!("cannot write {}: an earlier write failed", self.path.display())))
    }

    /// Runs one mcap call, mapping its error to the one-line [`Error::Io`].
    fn call<T>(
        &mut self,
        f: impl FnOnce(&mut mcap::Writer<BufWriter<File>>) -> mcap::McapResult<T>,
    ) -> Result<T> {
        let w = self.w()?;
        match f(w) {
            Ok(v) => Ok(v),
            Err(e) => {
                // After a failed write (disk full, file too large) mcap's writer cannot be
                // finished: its own `finish`, and so its `Drop`, would panic on the state the
                // error left. It is abandoned instead; the file keeps every chunk completed
                // before, which a reader recovers (no summary, complete chunks).
                if let Some(broken) = self.mcap.take() {
                    std::mem::forget(broken);
                }
                Err(self.io_error(reason(&e)))
            }
        }
    }

    /// Creates (truncates) the log at `path` and writes what is known before the first step:
    /// the schemas and channels, the `powder.run` metadata record, and two attachments, the
    /// scene file as given (`scene_file_name`, application/toml) and `resolved_scene.json`
    /// (application/json), both at log time 0 with create time 0 (no wall clock in the data;
    /// the caller puts wall-clock facts into `run_metadata`).
    pub fn create(
        path: &Path,
        run_metadata: &BTreeMap<String, String>,
        scene_file_name: &str,
        scene_bytes: &[u8],
        resolved_scene_json: &str,
    ) -> Result<LogWriter> {
        Self::create_with(path, run_metadata, scene_file_name, scene_bytes, resolved_scene_json, WriterOptions { foxglove: false, overwrite: true })
    }

    /// [`LogWriter::create`] with optional extra channels.
    pub fn create_with(
        path: &Path,
        run_metadata: &BTreeMap<String, String>,
        scene_file_name: &str,
        scene_bytes: &[u8],
        resolved_scene_json: &str,
        options: WriterOptions,
    ) -> Result<LogWriter> {
        // Read access too: finish() reorders the summary in place. Locked while it is
        // written, so a sweep tells a running member from a killed one.
        let file = crate::output::create_locked(path, options.overwrite, "-o", &[], true)?;
        let write_options = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .chunk_size(None)
            .compression_threads(0)
            .library(format!("powder {}", env!("CARGO_PKG_VERSION")));
        let mcap = write_options
            .create(BufWriter::with_capacity(1 << 20, file))
            .map_err(|e| write_error(path, reason(&e)))?;
        let mut lw = LogWriter {
            mcap: Some(mcap),
            path: path.to_path_buf(),
            ch_diagnostics: 0,
            ch_particles: 0,
            ch_boundary: 0,
            ch_foxglove: None,
            seq_diagnostics: 0,
            seq_particles: 0,
            seq_boundary: 0,
            diagnostics_in_chunk: 0,
        };

        // All channels up front, in the first chunk: a reader of a file without summary finds
        // every channel by decompressing this one small chunk.
        let no_meta = BTreeMap::new();
        let (d, p, b) = lw.call(|w| {
            let frame_schema = w.add_schema(
                PARTICLE_SCHEMA_NAME,
                PARTICLE_SCHEMA_ENCODING,
                PARTICLE_LAYOUT_JSON.as_bytes(),
            )?;
            let diag_schema = w.add_schema(
                DIAGNOSTICS_SCHEMA_NAME,
                DIAGNOSTICS_SCHEMA_ENCODING,
                DIAGNOSTICS_SCHEMA_JSON.as_bytes(),
            )?;
            let d = w.add_channel(
                diag_schema,
                TOPIC_DIAGNOSTICS,
                DIAGNOSTICS_MESSAGE_ENCODING,
                &no_meta,
            )?;
            let p = w.add_channel(
                frame_schema,
                TOPIC_PARTICLES,
                PARTICLE_MESSAGE_ENCODING,
                &no_meta,
            )?;
            let b = w.add_channel(
                frame_schema,
                TOPIC_BOUNDARY,
                PARTICLE_MESSAGE_ENCODING,
                &no_meta,
            )?;
            Ok((d, p, b))
        })?;
        if options.foxglove {
            let f = lw.call(|w| {
                let schema = w.add_schema(foxglove::SCHEMA_NAME, foxglove::ENCODING, &foxglove::schema_data())?;
                w.add_channel(schema, foxglove::TOPIC_FOXGLOVE_PARTICLES, foxglove::ENCODING, &no_meta)
            })?;
            lw.ch_foxglove = Some(f);
        }
        lw.ch_diagnostics = d;
        lw.ch_particles = p;
        lw.ch_boundary = b;

        let run = Metadata {
            name: METADATA_RUN.into(),
            metadata: run_metadata.clone(),
        };
        lw.call(|w| w.write_metadata(&run))?;
        let scene = Attachment {
            log_time: 0,
            create_time: 0,
            name: scene_file_name.into(),
            media_type: "application/toml".into(),
            data: scene_bytes.into(),
        };
        lw.call(|w| w.attach(&scene))?;
        let resolved = Attachment {
            log_time: 0,
            create_time: 0,
            name: ATTACHMENT_RESOLVED_SCENE.into(),
            media_type: "application/json".into(),
            data: resolved_scene_json.as_bytes().into(),
        };
        lw.call(|w| w.attach(&resolved))?;
        lw.call(|w| w.flush())?;
        Ok(lw)
    }

    /// Attaches a file the scene refers to (a terrain grid) under the name the scene gives
    /// it, at log time 0, so the log alone reproduces and displays the run.
    pub fn attach_referenced(&mut self, name: &str, data: &[u8]) -> Result<()> {
        let a = Attachment {
            log_time: 0,
            create_time: 0,
            name: name.into(),
            media_type: "application/octet-stream".into(),
            data: data.into(),
        };
        self.call(|w| w.attach(&a))?;
        self.call(|w| w.flush())
    }

    /// Path of the log being written.
    pub fn path(&self) -> &Path {
        &self.path
    }

    fn write_message(&mut self, channel_id: u16, sequence: u32, t: f64, data: &[u8]) -> Result<()> {
        let ns = time_to_ns(t);
        let header = MessageHeader {
            channel_id,
            sequence,
            log_time: ns,
            publish_time: ns,
        };
        self.call(|w| w.write_to_known_channel(&header, data))
    }

    /// Writes a frame in a chunk of its own (see the module notes for why).
    fn write_frame_on(&mut self, channel: u16, sequence: u32, frame: &ParticleFrame) -> Result<()> {
        frame.check()?;
        check_frame_finite(frame)?;
        let data = encode(frame);
        self.call(|w| w.flush())?;
        self.write_message(channel, sequence, frame.t, &data)?;
        self.call(|w| w.flush())?;
        self.diagnostics_in_chunk = 0;
        Ok(())
    }

    /// Writes the static boundary particles on `/boundary`. Once per log: a second call is a
    /// bug in the caller and returns [`Error::Internal`].
    pub fn write_boundary(&mut self, frame: &ParticleFrame) -> Result<()> {
        if self.seq_boundary > 0 {
            return Err(Error::Internal(
                "boundary frame written twice to the log".into(),
            ));
        }
        self.write_frame_on(self.ch_boundary, 0, frame)?;
        self.seq_boundary = 1;
        Ok(())
    }

    /// Writes one particle frame on `/particles` (log time = `frame.t`, sequence = frame
    /// index from 0). Refuses (with [`Error::Diverged`]) a frame holding NaN or infinity:
    /// a log must never contain them, and the solver should have stopped first.
    pub fn write_frame(&mut self, frame: &ParticleFrame) -> Result<()> {
        self.write_frame_on(self.ch_particles, self.seq_particles, frame)?;
        if let Some(ch) = self.ch_foxglove {
            // In a chunk of its own too, so a reader of powder frames never decompresses it.
            let data = foxglove::encode_point_cloud(frame);
            self.write_message(ch, self.seq_particles, frame.t, &data)?;
            self.call(|w| w.flush())?;
        }
        self.seq_particles += 1;
        Ok(())
    }

    /// Writes one diagnostics sample on `/diagnostics` as JSON (log time = `d.t`). A
    /// non-finite value (which JSON cannot hold; serde would write `null`) is refused with
    /// [`Error::Diverged`] naming the field.
    pub fn write_diagnostics(&mut self, d: &Diagnostics) -> Result<()> {
        let value = serde_json::to_value(d)
            .map_err(|e| Error::Internal(format!("cannot serialise diagnostics: {e}")))?;
        if let serde_json::Value::Object(map) = &value
            && let Some((k, _)) = map.iter().find(|(_, v)| v.is_null())
        {
            return Err(Error::Diverged(format!(
                "diagnostic {k} is not finite at step {} (t = {} s); not written to the log",
                d.step, d.t
            )));
        }
        // Serialise the struct itself (not the Value) to keep its field order.
        let data = serde_json::to_vec(d)
            .map_err(|e| Error::Internal(format!("cannot serialise diagnostics: {e}")))?;
        self.write_message(self.ch_diagnostics, self.seq_diagnostics, d.t, &data)?;
        self.seq_diagnostics += 1;
        self.diagnostics_in_chunk += 1;
        if self.diagnostics_in_chunk >= DIAGNOSTICS_PER_CHUNK {
            self.call(|w| w.flush())?;
            self.diagnostics_in_chunk = 0;
        }
        Ok(())
    }

    /// Writes the `powder.outcome` metadata record. Expected keys: `status`
    /// (`completed`, `diverged` or `interrupted`), `reason`, `final_step`, `final_time`.
    pub fn write_outcome(&mut self, fields: &BTreeMap<String, String>) -> Result<()> {
        let m = Metadata {
            name: METADATA_OUTCOME.into(),
            metadata: fields.clone(),
        };
        self.call(|w| w.write_metadata(&m))?;
        self.call(|w| w.flush())
    }

    /// Writes the summary and footer, puts the summary in canonical order and syncs the file.
    pub fn finish(mut self) -> Result<()> {
        self.finish_inner()
    }

    fn finish_inner(&mut self) -> Result<()> {
        let Some(mut w) = self.mcap.take() else {
            return Ok(());
        };
        if let Err(e) = w.finish() {
            return Err(self.io_error(reason(&e)));
        }
        let buffered = w.into_inner();
        let mut file = buffered
            .into_inner()
            .map_err(|e| self.io_error(e.error()))?;
        // A device (`-o /dev/null`, to time a run without keeping it) cannot be read back:
        // there is no summary to put in order.
        if !file.metadata().is_ok_and(|m| m.is_file()) {
            return Ok(());
        }
        canonicalize_summary(&mut file).map_err(|e| match e {
            Error::Io(m) => self.io_error(m),
            other => other,
        })?;
        file.sync_all().map_err(|e| self.io_error(e))?;
        Ok(())
    }
}

impl Drop for LogWriter {
    fn drop(&mut self) {
        let _ = self.finish_inner();
    }
}

fn write_error(path: &Path, why: impl std::fmt::Display) -> Error {
    let why = why.to_string().replace('\n', "; ");
    Error::Io(format!("cannot write {}: {why}", path.display()))
}

fn check_frame_finite(frame: &ParticleFrame) -> Result<()> {
    let bad = |what: &str, i: usize| {
        Err(Error::Diverged(format!(
            "particle {} has a non-finite {what} at step {} (t = {} s); frame not written to the log",
            frame.id.get(i).copied().unwrap_or(0),
            frame.step,
            frame.t
        )))
    };
    for i in 0..frame.len() {
        if !frame.position[i].iter().all(|v| v.is_finite()) {
            return bad("position", i);
        }
        if !frame.velocity[i].iter().all(|v| v.is_finite()) {
            return bad("velocity", i);
        }
        if !frame.density[i].is_finite() {
            return bad("density", i);
        }
        if !frame.pressure[i].is_finite() {
            return bad("pressure", i);
        }
    }
    Ok(())
}

/// CRC-32 (IEEE 802.3, reflected, as MCAP uses), table-driven. Needed to re-seal the summary
/// after reordering; the mcap crate does not export its CRC helper.
pub(crate) fn crc32(data: &[u8]) -> u32 {
    const TABLE: [u32; 256] = {
        let mut t = [0u32; 256];
        let mut i = 0;
        while i < 256 {
            let mut c = i as u32;
            let mut k = 0;
            while k < 8 {
                c = if c & 1 != 0 {
                    0xEDB8_8320 ^ (c >> 1)
                } else {
                    c >> 1
                };
                k += 1;
            }
            t[i] = c;
            i += 1;
        }
        t
    };
    let mut c = !0u32;
    for &b in data {
        c = TABLE[((c ^ b as u32) & 0xFF) as usize] ^ (c >> 8);
    }
    !c
}

const OP_SCHEMA: u8 = 0x03;
const OP_CHANNEL: u8 = 0x04;
const OP_FOOTER: u8 = 0x02;
/// Footer record (opcode, length, summary_start, summary_offset_start, crc) + end magic.
const FOOTER_AND_MAGIC: u64 = 1 + 8 + 8 + 8 + 4 + 8;

/// Sorts each run of schema records and each run of channel records in the summary section
/// by id, then rewrites the summary CRC in the footer. The record set and every record's
/// bytes stay the same, so all offsets (summary offset records, footer) stay valid. This
/// removes the only nondeterminism in mcap 0.25's output: it iterates `HashMap`s with a
/// random seed when it writes those records.
fn canonicalize_summary(file: &mut File) -> Result<()> {
    let io = |e: std::io::Error| Error::Io(e.to_string());
    let len = file.seek(SeekFrom::End(0)).map_err(io)?;
    if len < 8 + FOOTER_AND_MAGIC {
        return Err(Error::Internal(
            "finished log is too short to hold a footer".into(),
        ));
    }
    let footer_start = len - FOOTER_AND_MAGIC;
    let mut footer = [0u8; FOOTER_AND_MAGIC as usize];
    file.seek(SeekFrom::Start(footer_start)).map_err(io)?;
    file.read_exact(&mut footer).map_err(io)?;
    if footer[0] != OP_FOOTER {
        return Err(Error::Internal(
            "finished log has no footer record where expected".into(),
        ));
    }
    let u64_at = |b: &[u8], o: usize| {
        let mut a = [0u8; 8];
        a.copy_from_slice(&b[o..o + 8]);
        u64::from_le_bytes(a)
    };
    let summary_start = u64_at(&footer, 9);
    let stored_crc = u32::from_le_bytes([footer[25], footer[26], footer[27], footer[28]]);
    if summary_start == 0 || summary_start >= footer_start {
        return Ok(()); // no summary section: nothing to order
    }
    // CRC input: the summary section plus the footer up to and including summary_offset_start.
    let crc_end = footer_start + 25;
    let mut buf = vec![0u8; (crc_end - summary_start) as usize];
    file.seek(SeekFrom::Start(summary_start)).map_err(io)?;
    file.read_exact(&mut buf).map_err(io)?;
    if stored_crc != 0 && crc32(&buf) != stored_crc {
        return Err(Error::Internal(
            "summary CRC of the finished log does not verify".into(),
        ));
    }

    let section_len = (footer_start - summary_start) as usize;
    let section = &buf[..section_len];
    // Split the section into records.
    let mut records: Vec<(u8, usize, usize)> = Vec::new();
    let mut pos = 0usize;
    while pos < section_len {
        if section_len - pos < 9 {
            return Err(Error::Internal(
                "summary section ends inside a record header".into(),
            ));
        }
        let op = section[pos];
        let body = u64_at(section, pos + 1) as usize;
        let end = pos
            .checked_add(9)
            .and_then(|p| p.checked_add(body))
            .filter(|&e| e <= section_len)
            .ok_or_else(|| Error::Internal("summary record overruns the section".into()))?;
        records.push((op, pos, end));
        pos = end;
    }
    let id_of = |r: &(u8, usize, usize)| {
        if r.2 - r.1 >= 11 {
            u16::from_le_bytes([section[r.1 + 9], section[r.1 + 10]])
        } else {
            0
        }
    };
    let mut out = Vec::with_capacity(section_len);
    let mut i = 0;
    while i < records.len() {
        let op = records[i].0;
        let mut j = i + 1;
        if op == OP_SCHEMA || op == OP_CHANNEL {
            while j < records.len() && records[j].0 == op {
                j += 1;
            }
        }
        let mut run = records[i..j].to_vec();
        run.sort_by_key(|r| id_of(r));
        for r in run {
            out.extend_from_slice(&section[r.1..r.2]);
        }
        i = j;
    }
    debug_assert_eq!(out.len(), section_len);
    if out == section {
        return Ok(());
    }
    buf[..section_len].copy_from_slice(&out);
    let crc = if stored_crc != 0 { crc32(&buf) } else { 0 };
    file.seek(SeekFrom::Start(summary_start)).map_err(io)?;
    file.write_all(&out).map_err(io)?;
    file.seek(SeekFrom::Start(crc_end)).map_err(io)?;
    file.write_all(&crc.to_le_bytes()).map_err(io)?;
    file.flush().map_err(io)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn crc32_known_value() {
        assert_eq!(super::crc32(b"123456789"), 0xCBF4_3926);
    }
}
