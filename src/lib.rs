//! powder: SPH simulation of snow avalanches on the GPU, recorded as reproducible MCAP logs.
//!
//! The data flows through the modules in this order:
//! `scene` (TOML in, validated and resolved) -> `model` (kernels, equation of state,
//! physical parameters) -> `solver` (GPU via wgpu, CPU reference in f64) -> `record`
//! (MCAP write/read) -> `inspect`, `check` and `render` (pictures of a log).

pub mod bench;
pub mod check;
pub mod cli;
pub mod draw;
pub mod error;
pub mod inspect;
pub mod model;
pub mod output;
pub mod peaks;
pub mod record;
pub mod render;
pub mod replay;
pub mod scene;
pub mod solver;

pub use error::{Error, Result};
