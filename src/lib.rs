//! powder: SPH simulation of snow avalanches on the GPU, recorded as reproducible MCAP logs.
//!
//! The data flows scene -> model -> solver -> record -> inspect/replay/check, and the
//! modules are stacked in floors so that every import points down (or stays inside its own
//! folder). From the ground up:
//!
//! 1. Tools with no physics: [`error`] (the one error type), [`output`] (the rules for
//!    files a command writes), [`memory`] (what the host can allocate), [`draw`] (a pixel
//!    canvas, colour maps, the one number formatter), [`device`] (the wgpu device every
//!    GPU user shares).
//! 2. [`model`]: kernels, the equation of state, the mixture, the resolved parameters and
//!    the modelling choices a scene names (kernel, formulation, wall slip).
//! 3. [`scene`]: the scene file, its validation, and its resolution into particles.
//! 4. [`record`]: the log's vocabulary (particle frames, fields, diagnostics) and the MCAP
//!    writer and reader.
//! 5. [`solver`]: the physics only: the GPU path, the CPU reference, the seed thesis's
//!    algorithm, the uniform grid they share, and the factory that picks one.
//! 6. Pictures and viewers of logs: [`render`], then [`replay`] (the Rerun viewer).
//! 7. The commands: [`simulate`] (the pipeline: solver -> log, with the run loop, the
//!    progress bar and the live viewer tap), [`inspect`], [`check`], [`peaks`], [`bench`],
//!    [`sweep`] (ensembles of `powder` runs and their probability maps).
//! 8. [`cli`]: parses the command line and dispatches.
//!
//! `tests/layering.rs` reads every `crate::` path in `src/` and fails on an import that
//! points up this list (the order within a floor is the order of [`LAYERS`]).

pub mod bench;
pub mod check;
pub mod cli;
pub mod device;
pub mod draw;
pub mod error;
pub mod inspect;
pub mod memory;
pub mod model;
pub mod output;
pub mod peaks;
pub mod record;
pub mod render;
pub mod replay;
pub mod scene;
pub mod simulate;
pub mod solver;
pub mod sweep;

pub use error::{Error, Result};

/// The modules from the ground floor up: a module may use the modules before it, never
/// one after it (checked by `tests/layering.rs`).
pub const LAYERS: [&str; 18] = [
    "error", "output", "memory", "draw", "device", "model", "scene", "record", "solver", "render", "replay", "simulate",
    "inspect", "check", "peaks", "bench", "sweep", "cli",
];
