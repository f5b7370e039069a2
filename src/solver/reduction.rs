//! The per-step reduction over fluid particles: one pass gives the time-step limits, the
//! divergence guard and every diagnostic. Mirrored by `shaders/reduce_partials.wgsl` and
//! `shaders/reduce_finish.wgsl`; both sum in a fixed order so results do not depend on
//! thread timing.

use crate::record::Diagnostics;
use crate::model::Params;

/// Why the divergence guard stopped a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum FailureCause {
    /// A position, velocity or acceleration is NaN or infinite.
    NonFinite,
    /// A speed above `numerics.max_speed`.
    TooFast,
    /// A particle passed through a wall and left the domain.
    LeftDomain,
}

impl FailureCause {
    pub fn code(self) -> u32 {
        match self {
            FailureCause::NonFinite => 1,
            FailureCause::TooFast => 2,
            FailureCause::LeftDomain => 3,
        }
    }
    pub fn from_code(c: u32) -> Option<FailureCause> {
        match c {
            1 => Some(FailureCause::NonFinite),
            2 => Some(FailureCause::TooFast),
            3 => Some(FailureCause::LeftDomain),
            _ => None,
        }
    }
}

/// A tripped guard: which particle, why, at which step of the batch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Failure {
    pub particle: u32,
    pub cause: FailureCause,
    /// Steps completed in the batch before the failing check.
    pub steps_before: u32,
}

/// Sums and extremes of the fluid state. The mixture fields stay at their empty values for a
/// single-phase fluid.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reduction {
    pub mass: f64,
    pub kinetic: f64,
    pub potential: f64,
    /// Elastic energy the pressure force exchanges with the motion (see
    /// [`Tait::internal_energy_at`](crate::model::eos::Tait::internal_energy_at)), over the
    /// gradient's lattice factor, by which the pressure force is divided.
    pub internal: f64,
    pub compression_sum: f64,
    pub compression_max: f64,
    pub speed_max: f64,
    pub accel_max: f64,
    /// Largest x . front_dir of a particle centre.
    pub front_max: f64,
    /// Sums of phi and of 1 - phi (snow and air volume over V0).
    pub phi_sum: f64,
    pub air_sum: f64,
    /// Volume of particles with 0.05 < phi < 0.95 [m^3].
    pub mixing_volume: f64,
    /// Largest x . front_dir of a dense-core (phi >= core_phi) and a cloud (phi >= cloud_phi)
    /// particle; largest x . up of a cloud particle.
    pub core_front_max: f64,
    pub cloud_front_max: f64,
    pub cloud_top_max: f64,
    pub phi_min: f64,
    pub phi_max: f64,
    /// Lowest id of a particle that failed the guard, with the cause.
    pub bad: Option<(u32, FailureCause)>,
}

impl Reduction {
    /// The identity of the reduction: zero sums, extremes at their opposite ends.
    pub fn empty() -> Reduction {
        Reduction {
            front_max: f64::MIN,
            core_front_max: f64::MIN,
            cloud_front_max: f64::MIN,
            cloud_top_max: f64::MIN,
            phi_min: f64::MAX,
            phi_max: f64::MIN,
            ..Default::default()
        }
    }

    /// The diagnostics record for this state.
    pub fn diagnostics(&self, params: &Params, n_fluid: usize, step: u64, t: f64, dt: f64) -> Diagnostics {
        // A front no particle qualifies for sits at the domain's back along the front
        // direction; a cloud with no particle has zero height.
        let back = (0..8)
            .map(|c| (0..3).map(|a| params.front_dir[a] * if c >> a & 1 == 1 { params.domain_max[a] } else { params.domain_min[a] }).sum::<f64>())
            .fold(f64::MAX, f64::min);
        // (The GPU's empty maximum is -f32::MAX, the CPU's f64::MIN.)
        let found = |m: f64| m > -1.0e30;
        let front = |m: f64| if found(m) { m + 0.5 * params.dx } else { back };
        let m = params.mixture.as_ref();
        let on = |v: f64| m.map(|_| v);
        let cloud_height =
            if found(self.cloud_top_max) { (self.cloud_top_max + 0.5 * params.dx - params.floor).max(0.0) } else { 0.0 };
        Diagnostics {
            step,
            t,
            dt,
            total_mass: self.mass,
            density_error_max: self.compression_max,
            density_error_mean: self.compression_sum / n_fluid as f64,
            kinetic_energy: self.kinetic,
            potential_energy: self.potential,
            internal_energy: self.internal,
            total_energy: self.kinetic + self.potential + self.internal,
            max_speed: self.speed_max,
            // A particle stands for a cube of side dx: the front is the cube's far face.
            front_position: self.front_max + 0.5 * params.dx,
            snow_mass: m.map(|m| m.rho_plus * params.volume0 * self.phi_sum),
            air_mass: m.map(|m| m.rho_minus * params.volume0 * self.air_sum),
            mixing_volume: on(self.mixing_volume),
            core_front: on(front(self.core_front_max)),
            cloud_front: on(front(self.cloud_front_max)),
            cloud_height: on(cloud_height),
            phi_min: on(self.phi_min),
            phi_max: on(self.phi_max),
        }
    }
}
