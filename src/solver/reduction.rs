//! The per-step reduction over fluid particles: one pass gives the time-step limits, the
//! divergence guard and every diagnostic. Mirrored by `shaders/reduce.wgsl`; both sum in a
//! fixed order so results do not depend on thread timing.

use super::Diagnostics;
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

/// Sums and extremes of the fluid state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Reduction {
    pub mass: f64,
    pub kinetic: f64,
    pub potential: f64,
    pub compression_sum: f64,
    pub compression_max: f64,
    pub speed_max: f64,
    pub accel_max: f64,
    /// Largest x . front_dir of a particle centre.
    pub front_max: f64,
    /// Lowest id of a particle that failed the guard, with the cause.
    pub bad: Option<(u32, FailureCause)>,
}

impl Reduction {
    /// The diagnostics record for this state.
    pub fn diagnostics(&self, params: &Params, n_fluid: usize, step: u64, t: f64, dt: f64) -> Diagnostics {
        Diagnostics {
            step,
            t,
            dt,
            total_mass: self.mass,
            density_error_max: self.compression_max,
            density_error_mean: self.compression_sum / n_fluid as f64,
            kinetic_energy: self.kinetic,
            potential_energy: self.potential,
            max_speed: self.speed_max,
            // A particle stands for a cube of side dx: the front is the cube's far face.
            front_position: self.front_max + 0.5 * params.dx,
        }
    }
}
