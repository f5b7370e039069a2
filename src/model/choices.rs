//! The modelling choices a scene names: the smoothing kernel, the discretisation and the
//! tangential wall condition. They live here, at the model's floor, because the kernels, the
//! parameters and both solvers branch on them; `scene` re-exports them so a scene file
//! spells them (serde, kebab-case), and the CLI takes [`Formulation`] as a flag.

use serde::{Deserialize, Serialize};

/// Tangential wall condition (Adami, Hu & Adams 2012).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Slip {
    /// Zero velocity at the wall: viscous stresses act against the wall.
    #[default]
    NoSlip,
    /// No tangential stress: the wall only pushes (pressure).
    FreeSlip,
}

/// SPH smoothing kernel.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum KernelKind {
    /// Wendland C2 (Wendland 1995): no pairing instability, smooth gradients.
    #[default]
    WendlandC2,
    /// Cubic B-spline M4 (Monaghan & Lattanzio 1985).
    CubicSpline,
}

/// Which discretisation runs the scene.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum Formulation {
    /// This project's: number-density volumes, Tait with a common stiffness, Wendland C2 (or
    /// `kernel`), first-derivative Laplacians, Adami walls, adaptive kick-drift-kick.
    #[default]
    Powder,
    /// The seed thesis's own algorithm (its chapter 4), for comparison: Mueller et al. (2003)
    /// poly6/spiky/viscosity kernels, mass-summation density with its reference-density
    /// correction, kernel-Laplacian diffusion, a fixed step, semi-implicit Euler and a box
    /// whose walls stop particles (no-slip on the floor). CPU backend only; it does not use
    /// `artificial_viscosity` or `walls.slip`, which the seed's algorithm does not have.
    Thesis,
}
