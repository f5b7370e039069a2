//! Scalar diagnostics of the fluid state, one record per sample time: part of the log's
//! vocabulary, so it lives beside its schema. The JSON form of this struct is the
//! `/diagnostics` channel; its schema is `schemas/diagnostics.schema.json`. The solvers
//! fill it, inspect, check and replay read it.

use serde::{Deserialize, Serialize};

/// Global quantities of the fluid at one sample time (SI units).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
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
    /// Mixture scenes only (absent for a single-phase fluid): snow mass rho+ V0 sum phi [kg].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snow_mass: Option<f64>,
    /// Air mass rho- V0 sum (1 - phi) [kg].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub air_mass: Option<f64>,
    /// Volume of the mixing zone, particles with 0.05 < phi < 0.95 [m^3].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mixing_volume: Option<f64>,
    /// Front of the dense core (phi >= output.core_phi) along the front direction [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub core_front: Option<f64>,
    /// Front of the cloud (phi >= output.cloud_phi) along the front direction [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cloud_front: Option<f64>,
    /// Height of the cloud's top above the domain floor, against gravity [m].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cloud_height: Option<f64>,
    /// Smallest and largest phi; outside [0, 1] is an over/undershoot of the mixing.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi_min: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub phi_max: Option<f64>,
}

/// The mixture fields of [`Diagnostics`], in column order (the schema's
/// `dependentRequired`: one present means all present).
pub const MIXTURE_COLUMNS: [&str; 8] =
    ["snow_mass", "air_mass", "mixing_volume", "core_front", "cloud_front", "cloud_height", "phi_min", "phi_max"];

/// Column names, in struct order: the `required` list of the diagnostics schema, which a
/// test keeps equal to the fields of [`Diagnostics`], then the [`MIXTURE_COLUMNS`],
/// present only in two-phase logs.
pub fn columns() -> Vec<String> {
    let schema: serde_json::Value = serde_json::from_str(super::DIAGNOSTICS_SCHEMA_JSON)
        .expect("schemas/diagnostics.schema.json is valid JSON (checked by tests)");
    let mut cols: Vec<String> = schema["required"]
        .as_array()
        .map(|a| a.iter().filter_map(|v| v.as_str().map(String::from)).collect())
        .unwrap_or_default();
    cols.extend(MIXTURE_COLUMNS.iter().map(|c| c.to_string()));
    cols
}
