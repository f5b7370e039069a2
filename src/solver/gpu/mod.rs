//! The GPU solver: wgpu compute pipelines, one WGSL file per pass under `shaders/`.

pub mod dfsph;
pub mod params;
pub mod shaders;
pub mod solver;
pub mod sort;

pub use solver::GpuSolver;
