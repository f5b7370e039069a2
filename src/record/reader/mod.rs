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
//!
//! The reader is cut along those lines: `index.rs` is the index and how an intact summary
//! gives it, `recovery.rs` builds it by scanning a log without one, `parse.rs` holds the
//! bounds-checked record parsing both rely on, and `messages.rs` reads the messages out of
//! the chunks. This file is the reader itself, its public types and what it answers from
//! the index alone (channels, metadata, attachments, the resolved scene and terrain).

mod index;
mod messages;
mod parse;
mod recovery;

use std::cell::Cell;
use std::collections::BTreeMap;
use std::fs::File;
use std::path::{Path, PathBuf};

use mcap::records::Record;
use memmap2::Mmap;

use super::frame::ParticleFrame;
use super::ns_to_time;
use crate::record::Diagnostics;
use crate::{Error, Result};
use index::{ChunkEntry, FileIndex, NamedRecord};
use parse::{MAGIC, parse_attachment, record_at};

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
        let mut integrity = Integrity { file_bytes: len, ..Integrity::default() };
        let index = match index::from_summary(&map, &mut integrity) {
            Ok(index) => index,
            Err(summary_problem) => recovery::scan(&map, summary_problem, &mut integrity),
        };
        let FileIndex { channels, chunks, metadata, attachments, time_ns } = index;
        Ok(LogReader {
            path: path.to_path_buf(),
            map,
            channels,
            chunks,
            metadata,
            attachments,
            time_ns,
            integrity,
            last_cost: Cell::new(ReadCost::default()),
            skip_damaged: false,
            damaged: Default::default(),
        })
    }

    /// The resolved scene the run used (the `resolved_scene.json` attachment), parsed;
    /// `None` when the log has none or it is not JSON (a damaged or foreign log).
    pub fn resolved_scene(&self) -> Option<serde_json::Value> {
        self.attachment(super::ATTACHMENT_RESOLVED_SCENE).and_then(|b| serde_json::from_slice(&b).ok())
    }

    /// The run's spatial dimensions: 2 for a scene in the x-y plane (every particle at z = 0
    /// with vz = 0; masses, volumes and energies per metre of depth), else 3. From the
    /// `powder.run` metadata key `dimensions`, else the resolved scene's `params.dimensions`;
    /// a log with neither (written before 2-D scenes existed) is 3-D.
    pub fn dimensions(&self) -> u32 {
        let from_run = || self.metadata(super::METADATA_RUN)?.get("dimensions")?.trim().parse::<u32>().ok();
        let from_scene = || Some(self.resolved_scene()?["params"]["dimensions"].as_u64()? as u32);
        match from_run().or_else(from_scene) {
            Some(2) => 2,
            _ => 3,
        }
    }

    /// The terrain grid of a run on a DEM, from the attachment of the file its resolved
    /// scene names (`None` for a scene without terrain, and for a 2-D scene, whose terrain
    /// is a [`Self::profile`]).
    pub fn terrain(&self) -> Result<Option<crate::scene::terrain::Dem>> {
        let Some((terrain, bytes)) = self.terrain_file(false)? else { return Ok(None) };
        terrain
            .read_grid(&bytes)
            .map(Some)
            .map_err(|e| Error::input(format!("{}: the attached terrain grid {}: {e}", self.path.display(), terrain.file)))
    }

    /// The terrain profile of a 2-D run, from the attachment of the file its resolved scene
    /// names (`None` for a scene without terrain, and for a 3-D scene).
    pub fn profile(&self) -> Result<Option<crate::scene::terrain::Profile>> {
        let Some((terrain, bytes)) = self.terrain_file(true)? else { return Ok(None) };
        terrain
            .read_profile(&bytes)
            .map(Some)
            .map_err(|e| Error::input(format!("{}: the attached terrain profile {}: {e}", self.path.display(), terrain.file)))
    }

    /// The resolved scene's terrain section and its attached file, when the run has a
    /// terrain and is 2-D (`flat`) or 3-D as asked.
    fn terrain_file(&self, flat: bool) -> Result<Option<(crate::scene::Terrain, Vec<u8>)>> {
        let resolved = self.resolved_scene();
        let Some(mut section) = resolved.as_ref().map(|r| r["scene"]["terrain"].clone()).filter(|t| !t.is_null()) else {
            return Ok(None);
        };
        if (self.dimensions() == 2) != flat {
            return Ok(None);
        }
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
            .ok_or_else(|| Error::input(format!("{shown}: the run's terrain {} {file} is not attached to the log", if flat { "profile" } else { "grid" })))?;
        Ok(Some((terrain, bytes)))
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
}
