//! Scalar diagnostics of the fluid state, one record per sample time.
//! The JSON form of this struct is the `/diagnostics` channel; its schema is
//! `schemas/diagnostics.schema.json`.

use serde::{Deserialize, Serialize};

/// Global quantities of the fluid at one sample time (SI units).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Diagnostics {
    /// Number of completed time steps.
    pub step: u64,
    /// Simulation time [s].
    pub t: f64,
    /// The last time step taken [s] (0 before the first step).
    pub dt: f64,
    /// Sum of fluid particle masses [kg].
    pub total_mass: f64,
    /// Largest relative compression max(rho/rho0 - 1, 0) over fluid particles [-].
    pub density_error_max: f64,
    /// Mean relative compression over fluid particles [-].
    pub density_error_mean: f64,
    /// Sum of 1/2 m |v|^2 over fluid particles [J].
    pub kinetic_energy: f64,
    /// Sum of -m g.x over fluid particles, relative to the origin [J].
    pub potential_energy: f64,
    /// Largest fluid particle speed [m/s].
    pub max_speed: f64,
    /// Largest fluid coordinate along the scene's front direction [m].
    pub front_position: f64,
}
