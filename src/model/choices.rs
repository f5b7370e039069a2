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

/// How the pressure force is discretised (`numerics.pressure_force`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum PressureForce {
    /// Hu & Adams's interface-averaged pair pressure, -(V_i^2 + V_j^2) p~_ij grad W with the
    /// density-weighted p~_ij, and Adami, Hu & Adams's (2012) walls, whose pressure is the
    /// Shepard average of the neighbouring fluid's plus the hydrostatic rise, with the rest
    /// volume. Accurate near a loaded wall, but neither part is the derivative of an energy:
    /// an inviscid closed box without gravity gains kinetic energy (x6 in 0.7 s in
    /// `tests/energy.rs`), which is why the examples carry artificial viscosity.
    #[default]
    Adami,
    /// The variational pair form -(p_i V_i^2 + p_j V_j^2) grad W, and walls that carry a
    /// number density (summed over fluid and wall neighbours as the fluid's is) and the
    /// fluid's Tait pressure (never below 0: walls do not hold the fluid) and volume at it.
    /// The force is then minus the gradient of the elastic energy of fluid and walls together, so an inviscid run keeps its total energy
    /// (to 1e-3 over 3 s in `tests/energy.rs`).
    Conservative,
}

impl PressureForce {
    pub fn is_default(&self) -> bool {
        *self == PressureForce::Adami
    }
}

/// The numerical dissipation a scene asks for (`numerics.dissipation`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum Dissipation {
    /// None beyond the physical viscosity.
    None,
    /// Monaghan's (1992) artificial viscosity, `numerics.artificial_viscosity` = alpha: a
    /// viscosity alpha c0 h / 8 (2-D) on approaching pairs, set by the artificial sound
    /// speed, so it also damps slow flows (a gravity current at a Reynolds number of ~40).
    ArtificialViscosity,
    /// The low-dissipation Riemann solver's dissipative pressure (Zhang, Hu & Adams 2017):
    /// on approaching pairs, Z_i Z_j/(Z_i + Z_j) beta du with du the approach speed along the
    /// pair, Z = rho c the acoustic impedances, and beta = min(3 du / c, 1) the pair's Mach
    /// number limiter: a shock-capturing term that fades as du^2 in slow flows.
    Riemann,
}

/// Particle regularisation (`numerics.shifting`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Shifting {
    /// Particles move with the flow velocity only.
    #[default]
    None,
    /// The delta-plus particle shifting of Sun et al. (2017): each drift also moves the
    /// particle by dr = -D sum_j V_j (1 + R (W_ij/W(dx))^4) grad W_ij, D = cfl Ma (2h)^2,
    /// R = 0.2, from crowded towards sparse regions, tangentially only near a free surface
    /// and not at all for an isolated particle (`src/solver/cpu/shifting.rs`).
    DeltaPlus,
}

impl Shifting {
    pub fn is_default(&self) -> bool {
        *self == Shifting::None
    }
}

/// How a particle's density is known (`numerics.density`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Density {
    /// Summed from the neighbours' positions every step, rho_i = m_i sum_j W_ij (Hu & Adams
    /// 2006): exact mass, but any disorder of the particles is a density error, and with the
    /// stiffness a pressure error (the noise of a vortex's particles).
    #[default]
    Summation,
    /// Carried by each particle and integrated from the continuity equation,
    /// d rho_i/dt = sum_j m_j (v_i - v_j) . grad W_ij, plus Molteni & Colagrossi's (2009)
    /// density diffusion delta h c0 (`numerics.density_diffusion`), the dynamic part of the
    /// density difference only (the hydrostatic one taken out, after Fourtakas et al. 2019):
    /// disorder no longer reads as compression (`src/solver/cpu/continuity.rs`).
    Continuity,
}

impl Density {
    pub fn is_default(&self) -> bool {
        *self == Density::Summation
    }
}

/// The Tait stiffness of each phase (`numerics.stiffness`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Stiffness {
    /// One B = rho0 c0^2 / gamma for every particle, rho0 the heaviest phase: pressure is a
    /// function of compression alone, so it is continuous across an interface at rest, but
    /// a light phase's sound speed is c0 sqrt(rho0 / rho) and sets the time step (31.6 c0
    /// for water in air).
    #[default]
    Common,
    /// Each particle's own B = rho(phi) c0^2 / gamma (Rezavand, Zhang & Hu 2020): every phase
    /// has the sound speed c0, so the step no longer shrinks with the density ratio. Pairs of
    /// unlike particles meet at the impedance-weighted pressure (`src/solver/cpu/forces.rs`,
    /// `pressure_pair`), so a heavy particle's pressure noise does not blow the light one off.
    PerPhase,
}

impl Stiffness {
    pub fn is_default(&self) -> bool {
        *self == Stiffness::Common
    }
}

/// What pressure the pressure force measures from (`numerics.reference_pressure`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq, Default)]
#[serde(rename_all = "kebab-case")]
pub enum ReferencePressure {
    /// The pressure itself: the force balances the full hydrostatic load.
    #[default]
    None,
    /// The pressure less the hydrostatic pressure of still ambient air,
    /// p_a(x) = rho- g . (x - x_top) (x_top the domain's highest corner), with each particle
    /// given its buoyant weight (m - rho- V) g. The same equations for a domain that the
    /// mixture fills (`mixture.ambient_air`), written so that the pressure force carries
    /// only the load that drives the flow: summed over a disordered lattice, a pressure p
    /// pins particle rows to each other and to the walls with a force of order p times the
    /// kernel-sum error, and the ambient's hydrostatic pressure rho- g H is ten to a hundred
    /// times the load (rho+ - rho-) g H of a dilute gravity current.
    Ambient,
}

impl ReferencePressure {
    pub fn is_default(&self) -> bool {
        *self == ReferencePressure::None
    }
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
    /// Divergence-free SPH (Bender & Koschier 2015, 2017): the same kernels, walls and
    /// viscosity as `powder`, but incompressible. Each step solves for the pressure that
    /// keeps the density at rest (to `[numerics.dfsph] density_error`) and, after the
    /// drift, for the one that makes the velocity field divergence-free (to
    /// `divergence_error`), by conjugate gradients; the step follows the flow speed, not a
    /// sound speed (`src/solver/cpu/dfsph.rs`, mirrored on the GPU by
    /// `src/solver/gpu/dfsph.rs`). One phase.
    Dfsph,
}

/// The settings of `numerics.formulation = "dfsph"` (`[numerics.dfsph]`). The defaults
/// are SPlisHSPlasH's: a mean compression of 0.01 % after the density solve, a mean density
/// change of 0.1 % per step after the divergence solve, at most 100 iterations each.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct DfsphSettings {
    /// Velocity CFL factor: dt <= cfl dx / max |v| (dx the particle spacing).
    #[serde(default = "default_dfsph_cfl")]
    pub cfl: f64,
    /// Mean relative compression at which the density solve stops: over the n fluid
    /// particles, sum max(rho*_i / rho0 - 1, 0) / n of the density rho* predicted after the
    /// pressure's kick, inside the fluid (on the free surface nothing; expansion is no
    /// error, as in SPlisHSPlasH's clamped density error).
    #[serde(default = "default_density_error")]
    pub density_error: f64,
    /// The same mean of the relative density increase per step, max(dt D rho_i/Dt / rho0,
    /// 0), at which the divergence solve stops.
    #[serde(default = "default_divergence_error")]
    pub divergence_error: f64,
    /// Iterations after which each solve stops even if its error is larger (the step
    /// goes on: the next step starts from what it reached).
    #[serde(default = "default_max_iterations")]
    pub max_iterations: u32,
}

fn default_dfsph_cfl() -> f64 {
    0.4
}
fn default_density_error() -> f64 {
    1.0e-4
}
fn default_divergence_error() -> f64 {
    1.0e-3
}
fn default_max_iterations() -> u32 {
    100
}

impl Default for DfsphSettings {
    fn default() -> Self {
        DfsphSettings {
            cfl: default_dfsph_cfl(),
            density_error: default_density_error(),
            divergence_error: default_divergence_error(),
            max_iterations: default_max_iterations(),
        }
    }
}
