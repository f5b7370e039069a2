//! The physical and numerical model shared by both solvers: smoothing kernels, the
//! equation of state and the resolved parameters. The WGSL shaders implement the same
//! formulas; `shaders/shared/kernel_*.wgsl` mirror [`kernel`] and `shaders/shared/common.wgsl` mirrors
//! [`eos`].

pub mod choices;
pub mod eos;
pub mod kernel;
pub mod mixture;
pub mod mueller;
pub mod params;

pub use mixture::MixtureParams;
pub use choices::{Density, DfsphSettings, Dissipation, Formulation, KernelKind, PressureForce, ReferencePressure, Shifting, Slip, Stiffness};
pub use params::{Grid, Params};

/// For `skip_serializing_if`: a zero that is the default is left out of the resolved
/// scene, so scenes without the key keep their JSON (and hash).
pub(crate) fn is_zero(v: &f64) -> bool {
    *v == 0.0
}
