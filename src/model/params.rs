//! Resolved model parameters: everything a solver needs, derived once from the scene.

use super::{eos::Tait, kernel::Kernel, mixture::MixtureParams};
use super::{Formulation, KernelKind, Slip};
use serde::Serialize;

/// A uniform grid for neighbour search: cells at least one kernel support wide, covering
/// the domain plus its wall layers. Periodic axes span exactly one period.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct Grid {
    pub origin: [f64; 3],
    pub cell: [f64; 3],
    pub dims: [u32; 3],
}

impl Grid {
    pub fn cell_count(&self) -> u64 {
        self.dims.iter().map(|&d| d as u64).product()
    }

    /// Cell coordinate of a position along one axis, clamped into the grid (a particle can
    /// only be outside on a walled axis, and is caught by the divergence guard).
    pub fn coord(&self, x: f64, axis: usize) -> u32 {
        let c = ((x - self.origin[axis]) / self.cell[axis]).floor();
        c.clamp(0.0, (self.dims[axis] - 1) as f64) as u32
    }

    /// Linear cell index (x fastest).
    pub fn key(&self, p: [f64; 3]) -> u32 {
        let (cx, cy, cz) = (self.coord(p[0], 0), self.coord(p[1], 1), self.coord(p[2], 2));
        (cz * self.dims[1] + cy) * self.dims[0] + cx
    }

    /// Bits needed for a cell key.
    pub fn key_bits(&self) -> u32 {
        let n = self.cell_count().max(2) - 1;
        64 - n.leading_zeros()
    }
}

fn is_three(d: &u32) -> bool {
    *d == 3
}

/// The smooth switch-on (1 - cos(pi s))/2, s = t/T clamped to [0, 1].
pub fn ramp_factor(t: f64, ramp: f64) -> f64 {
    if ramp <= 0.0 || t >= ramp {
        return 1.0;
    }
    let s = (t / ramp).max(0.0);
    0.5 * (1.0 - (std::f64::consts::PI * s).cos())
}

/// All resolved physical and numerical parameters of a run (SI units).
#[derive(Clone, Debug, Serialize)]
pub struct Params {
    /// 3, or 2 for a scene in the x-y plane (particles at z = 0, kernels normalised in 2-D,
    /// masses, volumes and energies per metre of depth). Serialised only when 2 (a 3-D
    /// scene's resolved JSON is what it was before 2-D existed).
    #[serde(skip_serializing_if = "is_three")]
    pub dimensions: u32,
    /// Particle spacing [m].
    pub dx: f64,
    pub kernel: KernelKind,
    /// Smoothing length [m].
    pub h: f64,
    pub formulation: Formulation,
    /// The thesis formulation's fixed step [s] (0 in the powder formulation).
    pub fixed_dt: f64,
    /// The settings of the divergence-free formulation (`formulation = "dfsph"` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dfsph: Option<super::DfsphSettings>,
    /// Rest density of a single-phase fluid; for a mixture the largest initial material
    /// density, which sets the common Tait stiffness B = rho0 c0^2 / gamma [kg/m^3].
    pub rho0: f64,
    /// Kinematic viscosity of a single-phase fluid [m^2/s].
    pub nu: f64,
    /// The two-phase model, when the scene has one.
    pub mixture: Option<MixtureParams>,
    /// Largest kinematic viscosity of any particle [m^2/s] (the viscous step limit).
    pub nu_max: f64,
    /// Largest sound speed of any particle [m/s]: under the common stiffness
    /// c0 sqrt(rho0 / lightest rest density), the light phase's, which sets the CFL step;
    /// c0 per phase.
    pub c_max: f64,
    /// Unit vector against gravity along a domain axis, and the domain floor's height
    /// along it [m] (cloud height).
    pub up: [f64; 3],
    pub floor: f64,
    /// Artificial viscosity alpha.
    pub alpha: f64,
    /// The Mach-limited Riemann dissipation (`numerics.dissipation = "riemann"`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub riemann: bool,
    /// Delta-plus particle shifting (`numerics.shifting = "delta-plus"`).
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub shifting: bool,
    /// Density carried and integrated from the continuity equation (`numerics.density =
    /// "continuity"`), with this density diffusion coefficient delta.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub continuity: bool,
    #[serde(default, skip_serializing_if = "crate::model::is_zero")]
    pub density_diffusion: f64,
    /// Each particle's own Tait stiffness rho(phi) c0^2 / gamma (`numerics.stiffness =
    /// "per-phase"`), so every phase has the sound speed c0.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub per_phase_stiffness: bool,
    /// Density of the still ambient whose hydrostatic pressure the pressure force leaves
    /// out (`numerics.reference_pressure = "ambient"`: rho-) [kg/m^3]; 0: none.
    #[serde(default, skip_serializing_if = "super::is_zero")]
    pub reference_density: f64,
    /// Artificial sound speed [m/s].
    pub c0: f64,
    pub gamma: f64,
    pub clamp_negative_pressure: bool,
    #[serde(default, skip_serializing_if = "super::choices::PressureForce::is_default")]
    pub pressure_force: super::choices::PressureForce,
    pub gravity: [f64; 3],
    /// Time over which gravity is switched on [s] (0: at once).
    pub gravity_ramp: f64,
    pub cfl: f64,
    /// Divergence limit on speed [m/s].
    pub max_speed: f64,
    /// The limit scales with each particle's own sound speed, max_speed sqrt(rho0 / rest
    /// density) (the default for a mixture, where max_speed is not given: a light particle
    /// is weakly compressible up to its own, larger, sound speed).
    pub max_speed_scales: bool,
    pub domain_min: [f64; 3],
    pub domain_max: [f64; 3],
    pub periodic: [bool; 3],
    pub slip: Slip,
    /// Coulomb friction coefficient of the bed (0: frictionless; see
    /// `solver::cpu::basal_friction`).
    #[serde(skip_serializing_if = "super::is_zero")]
    pub friction: f64,
    /// Voellmy's turbulent part of the bed friction, g / xi [1/m] (g the scene's full
    /// gravity, xi `walls.voellmy_xi`): the basal shear stress over rho u^2. 0: none.
    #[serde(default, skip_serializing_if = "super::is_zero")]
    pub turbulent_drag: f64,
    /// Rest volume of every particle [m^3] (1 / lattice kernel sum).
    pub volume0: f64,
    /// Mass of every fluid particle [kg].
    pub mass: f64,
    /// The viscous Laplacian's rest-lattice factor (see `Kernel::laplacian_lattice_factor`);
    /// laminar viscosity is divided by it.
    pub laplacian_factor: f64,
    /// The pressure gradient's rest-lattice factor (see `Kernel::gradient_lattice_factor`);
    /// the pressure force is divided by it.
    pub gradient_factor: f64,
    /// Unit vector along which the front is measured.
    pub front_dir: [f64; 3],
    pub grid: Grid,
    /// Wall particle layers of the box and of inclined planes: as few as keep the kernel
    /// sum of a fluid particle at the wall complete (see README, "Scenes").
    pub wall_layers: u32,
    /// Wall particle layers under a terrain, one more than `wall_layers`: its wall columns
    /// are not aligned with the fluid's lattice, and a thin layer on a steep slope sinks up
    /// to a spacing into the wall before the wall completes its kernel sum.
    pub terrain_wall_layers: u32,
}

impl Params {
    /// Whether the bed has a friction law (Coulomb, Voellmy's turbulent part, or both): the
    /// `basal_friction` pass runs only then.
    pub fn bed_friction(&self) -> bool {
        self.friction > 0.0 || self.turbulent_drag > 0.0
    }

    pub fn kernel(&self) -> Kernel {
        Kernel::new(self.kernel, self.h, self.dimensions)
    }

    pub fn tait(&self) -> Tait {
        let tait = Tait::new(self.rho0, self.c0, self.gamma, self.clamp_negative_pressure);
        Tait { per_phase: self.per_phase_stiffness, ..tait }
    }

    /// Whether the density summation weighs neighbours by [`Params::density_weight`]: per
    /// phase, in a mixture.
    pub fn phase_weighted_density(&self) -> bool {
        self.per_phase_stiffness && self.mixture.is_some()
    }

    /// How much fluid neighbour j counts in particle i's number density under per-phase
    /// stiffness: min(1, m_j / m_i) = min(1, rho(phi_j) / rho(phi_i)), so a heavy particle
    /// counts a light one by its mass and a light one counts a heavy one by its volume
    /// (`solver::cpu::density`). 1 otherwise.
    pub fn density_weight(&self, phi_i: f64, phi_j: f64) -> f64 {
        if !self.phase_weighted_density() {
            return 1.0;
        }
        (self.rest_density(phi_j) / self.rest_density(phi_i)).min(1.0)
    }

    /// How unlike two particles' materials are, |rho_i - rho_j| / (rho_i + rho_j) of their
    /// rest densities: the weight of the impedance-weighted pressure in their pair
    /// (`pressure_pair`); 0 under the common stiffness, where one compression means one
    /// pressure in every phase.
    pub fn unlikeness(&self, phi_i: f64, phi_j: f64) -> f64 {
        if !self.phase_weighted_density() {
            return 0.0;
        }
        let (a, b) = (self.rest_density(phi_i), self.rest_density(phi_j));
        (a - b).abs() / (a + b)
    }

    /// The reference pressure at x that the pressure force measures from: the still
    /// ambient's hydrostatic pressure rho_ref g . (x - x_top), x_top the domain corner
    /// highest against gravity (so it is 0 there and rises downwards), under
    /// `numerics.reference_pressure = "ambient"`; 0 otherwise. `gravity` is the field in
    /// force (the ramp's). Mirrors `reference_pressure` in `shaders/shared/common.wgsl`.
    pub fn reference_pressure(&self, gravity: [f64; 3], x: [f64; 3]) -> f64 {
        if self.reference_density == 0.0 {
            return 0.0;
        }
        let top = |a: usize| if gravity[a] < 0.0 { self.domain_max[a] } else { self.domain_min[a] };
        self.reference_density * (0..3).map(|a| gravity[a] * (x[a] - top(a))).sum::<f64>()
    }

    /// The share of its weight a fluid particle of mass m and volume V feels: 1, or
    /// 1 - rho_ref V / m, its buoyant weight, when the pressure force leaves the ambient's
    /// hydrostatic pressure out ([`Params::reference_pressure`]): Archimedes' upthrust is
    /// the continuum's gradient of what was left out (the discrete force differs from it by
    /// the gradient's lattice factor; README, "Gravity currents"). Mirrors `buoyant_share` in
    /// `shaders/shared/common.wgsl`.
    pub fn buoyant_share(&self, volume: f64, mass: f64) -> f64 {
        1.0 - self.reference_density * volume / mass
    }

    /// Length of each axis (the period on periodic axes).
    pub fn domain_len(&self) -> [f64; 3] {
        [0, 1, 2].map(|a| self.domain_max[a] - self.domain_min[a])
    }

    /// Gravity at time t: the full vector after the ramp, (1 - cos(pi t/T))/2 of it during.
    /// Mirrors `gravity_at` in `shaders/shared/common.wgsl`.
    pub fn gravity_at(&self, t: f64) -> [f64; 3] {
        let f = ramp_factor(t, self.gravity_ramp);
        self.gravity.map(|g| g * f)
    }

    /// Largest stable time step for the given largest speed and acceleration: the acoustic
    /// CFL limit (Monaghan 1992) at the largest sound speed, the body-force limit
    /// 0.25 sqrt(h/|a|), the viscous diffusion limit 0.125 h^2/nu (Morris et al. 1997) and
    /// the same limit for Fick mixing, 0.125 h^2/kappa. Mirrors `dt_limit` in
    /// `shaders/reduce_finish.wgsl`.
    pub fn dt_limit(&self, max_speed: f64, max_accel: f64) -> f64 {
        let mut dt = self.cfl * self.h / (self.c_max + max_speed);
        if max_accel > 0.0 {
            dt = dt.min(0.25 * (self.h / max_accel).sqrt());
        }
        if self.nu_max > 0.0 {
            dt = dt.min(0.125 * self.h * self.h / self.nu_max);
        }
        let kappa = self.kappa();
        if kappa > 0.0 {
            dt = dt.min(0.125 * self.h * self.h / kappa);
        }
        dt
    }

    /// Sound speed of a particle with snow fraction phi: c0 sqrt(rho0 / rest density) under
    /// the common stiffness (c0 for a single phase), c0 per phase [m/s].
    pub fn sound_speed(&self, phi: f64) -> f64 {
        if self.per_phase_stiffness {
            return self.c0;
        }
        self.c0 * (self.rho0 / self.rest_density(phi)).sqrt()
    }

    /// The divergence limit on the speed of a particle with snow fraction phi [m/s].
    pub fn speed_limit(&self, phi: f64) -> f64 {
        if self.max_speed_scales { self.max_speed * (self.rho0 / self.rest_density(phi)).sqrt() } else { self.max_speed }
    }

    /// The Fick diffusivity in use (0: no mixing).
    pub fn kappa(&self) -> f64 {
        self.mixture.as_ref().map_or(0.0, |m| m.kappa)
    }

    /// Rest (material) density of a particle with snow fraction phi [kg/m^3].
    pub fn rest_density(&self, phi: f64) -> f64 {
        match &self.mixture {
            Some(m) => m.density(phi),
            None => self.rho0,
        }
    }

    /// Mass of a particle with snow fraction phi: its material density times the rest
    /// volume [kg].
    pub fn particle_mass(&self, phi: f64) -> f64 {
        match &self.mixture {
            Some(m) => self.volume0 * m.density(phi),
            None => self.mass,
        }
    }

    /// Dynamic viscosity of a particle with snow fraction phi [Pa s].
    pub fn viscosity(&self, phi: f64) -> f64 {
        match &self.mixture {
            Some(m) => m.viscosity(phi),
            None => self.rho0 * self.nu,
        }
    }

    /// The step to take with `remaining` seconds to the next sample: the remaining time
    /// split into equal steps no larger than `limit`, so samples land exactly on their
    /// times without a tiny last step. Mirrors `next_dt` in `shaders/reduce_finish.wgsl`.
    pub fn next_dt(remaining: f64, limit: f64) -> f64 {
        if remaining <= 0.0 {
            return 0.0;
        }
        remaining / (remaining / limit).ceil().max(1.0)
    }
}
