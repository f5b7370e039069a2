//! The physical and numerical model shared by both solvers: smoothing kernels, the
//! equation of state and the resolved parameters. The WGSL shaders implement the same
//! formulas; `shaders/shared/kernel_*.wgsl` mirror [`kernel`] and `shaders/shared/common.wgsl` mirrors
//! [`eos`].

pub mod eos;
pub mod kernel;
pub mod mixture;
pub mod mueller;
pub mod params;

pub use mixture::MixtureParams;
pub use params::{Grid, Params};
