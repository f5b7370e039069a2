//! Recording runs as MCAP logs, and reading them back (DESIGN.md section 4).
//!
//! A log is one zstd-chunked MCAP file with a summary section, chunk and message indexes.
//! Everything inside messages is a function of simulation state only (time stamps are
//! simulation time in nanoseconds), so identical runs give byte-identical files; wall-clock
//! facts live in the `powder.run` metadata record, which the caller fills.
//!
//! Channels:
//! - `/diagnostics`: JSON [`Diagnostics`], schema `schemas/diagnostics.schema.json`.
//! - `/particles`: binary [`ParticleFrame`]s, layout `schemas/particle_frame.json`.
//! - `/boundary`: one [`ParticleFrame`] with the static wall particles.
//! - `/foxglove/particles` (only with `simulate --foxglove`): the frames again as protobuf
//!   `foxglove.PointCloud` ([`foxglove`]), for tools that know nothing of powder.
//!
//! Each particle frame sits in its own chunk, so reading the diagnostic curve touches only
//! the small diagnostics chunks (see [`LogReader::diagnostics`]).

pub mod diagnostics;
pub mod field;
pub mod foxglove;
pub mod frame;
pub mod reader;
pub mod writer;

pub use diagnostics::Diagnostics;
pub use field::Field;
pub use frame::{ParticleFrame, decode, encode};
pub use reader::{ChannelInfo, Integrity, LogMessage, LogReader, ReadCost, Topics};
pub use writer::{LogWriter, WriterOptions};

/// Topic of the per-sample scalar diagnostics.
pub const TOPIC_DIAGNOSTICS: &str = "/diagnostics";
/// Topic of the fluid particle frames.
pub const TOPIC_PARTICLES: &str = "/particles";
/// Topic of the static boundary particles (written once).
pub const TOPIC_BOUNDARY: &str = "/boundary";

/// Schema name of the frame channels.
pub const PARTICLE_SCHEMA_NAME: &str = "powder.ParticleFrame";
/// Schema encoding of the frame channels: the schema data is the layout document
/// `schemas/particle_frame.json`, not a JSON Schema, hence a custom name.
pub const PARTICLE_SCHEMA_ENCODING: &str = "powder.layout.v2+json";
/// Message encoding of the frame channels (layout version 2; version 1 is still read).
pub const PARTICLE_MESSAGE_ENCODING: &str = "powder.particles.v2";
/// The layout document, also stored as the frame channels' schema record data.
pub const PARTICLE_LAYOUT_JSON: &str = include_str!("../../schemas/particle_frame.json");

/// Schema name of the diagnostics channel.
pub const DIAGNOSTICS_SCHEMA_NAME: &str = "powder.Diagnostics";
/// Well-known MCAP schema encoding for JSON Schema.
pub const DIAGNOSTICS_SCHEMA_ENCODING: &str = "jsonschema";
/// Well-known MCAP message encoding for JSON.
pub const DIAGNOSTICS_MESSAGE_ENCODING: &str = "json";
/// JSON Schema (draft 2020-12) of one diagnostics message.
pub const DIAGNOSTICS_SCHEMA_JSON: &str = include_str!("../../schemas/diagnostics.schema.json");

/// Name of the metadata record describing the run (version, scene hash, backend, ...).
pub const METADATA_RUN: &str = "powder.run";
/// Name of the metadata record written at the end: status, reason, final step and time.
pub const METADATA_OUTCOME: &str = "powder.outcome";
/// Attachment name of the fully resolved scene.
pub const ATTACHMENT_RESOLVED_SCENE: &str = "resolved_scene.json";

/// Simulation time in seconds to MCAP log time (integer nanoseconds, rounded).
/// Negative or non-finite times map to 0 rather than wrapping around.
pub fn time_to_ns(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        let ns = (t * 1e9).round();
        if ns >= u64::MAX as f64 {
            u64::MAX
        } else {
            ns as u64
        }
    } else {
        0
    }
}

/// MCAP log time (nanoseconds) to seconds. Division (correctly rounded) rather than
/// multiplication by 1e-9, so 30_000_000 ns reads back as exactly 0.03.
pub fn ns_to_time(ns: u64) -> f64 {
    ns as f64 / 1e9
}
