//! Scalar diagnostics of the fluid state, one record per sample time: part of the log's
//! vocabulary, so it lives beside its schema. The JSON form of this struct is the
//! `/diagnostics` channel; its schema is `schemas/diagnostics.schema.json`. The solvers
//! fill it, inspect, check and replay read it.
//!
//! In a 2-D run (`powder.run` metadata `dimensions` = 2, see
//! [`LogReader::dimensions`](super::LogReader::dimensions)) the particles are slices of unit
//! depth along z, so the extensive columns ([`per_depth_columns`]: the masses, the energies
//! and the mixing volume) are per metre of depth: kg/m, J/m and m^2 instead of kg, J and
//! m^3. [`unit`] gives each column's unit for either case.

use serde::{Deserialize, Serialize};

/// Global quantities of the fluid at one sample time (SI units; in a 2-D run the masses,
/// energies and the mixing volume are per metre of depth, see [`unit`]).
#[derive(Serialize, Deserialize, Clone, Debug, PartialEq, Default)]
#[serde(deny_unknown_fields)]
pub struct Diagnostics {
    /// Number of completed time steps.
    pub step: u64,
    /// Simulation time [s].
    pub t: f64,
    /// The last time step taken [s] (0 before the first step).
    pub dt: f64,
    /// Sum of fluid particle masses [kg; kg/m in 2-D].
    pub total_mass: f64,
    /// Largest relative compression max(rho/rho0 - 1, 0) over fluid particles [-].
    pub density_error_max: f64,
    /// Mean relative compression over fluid particles [-].
    pub density_error_mean: f64,
    /// Sum of 1/2 m |v|^2 over fluid particles [J; J/m in 2-D].
    pub kinetic_energy: f64,
    /// Sum of -m g.x over fluid particles, relative to the origin [J; J/m in 2-D].
    pub potential_energy: f64,
    /// Elastic energy of the compressed fluid, sum of m times the integral of p/rho^2 drho
    /// for the equation of state in use, over the pressure gradient's lattice factor (the
    /// pressure force is divided by it, so this is the energy that force exchanges with the
    /// motion); with `numerics.reference_pressure = "ambient"` also sum p_a V over the same
    /// factor, the left-out reference pressure's share [J; J/m in 2-D].
    pub internal_energy: f64,
    /// kinetic + potential + internal energy: constant for an inviscid, conservative scheme
    /// once gravity is fully on [J; J/m in 2-D].
    pub total_energy: f64,
    /// Largest fluid particle speed [m/s].
    pub max_speed: f64,
    /// Largest fluid coordinate along the scene's front direction [m].
    pub front_position: f64,
    /// Mixture scenes only (absent for a single-phase fluid): snow mass rho+ V0 sum phi [kg; kg/m in 2-D].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub snow_mass: Option<f64>,
    /// Air mass rho- V0 sum (1 - phi) [kg; kg/m in 2-D].
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub air_mass: Option<f64>,
    /// Volume of the mixing zone, particles with 0.05 < phi < 0.95 [m^3; m^2 in 2-D].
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

/// The columns that are per metre of depth in a 2-D run (the schema's
/// `x-per-metre-of-depth-in-2d` list, which a test keeps equal to [`unit`]'s).
pub fn per_depth_columns() -> Vec<String> {
    let schema: serde_json::Value = serde_json::from_str(super::DIAGNOSTICS_SCHEMA_JSON)
        .expect("schemas/diagnostics.schema.json is valid JSON (checked by tests)");
    schema["x-per-metre-of-depth-in-2d"]
        .as_array()
        .map(|a| a.iter().filter_map(|v| v.as_str().map(String::from)).collect())
        .unwrap_or_default()
}

/// SI unit of a diagnostics column in a run of `dimensions` (3, or 2 for a scene in the x-y
/// plane, whose masses, energies and volumes are per metre of depth); "1" for a
/// dimensionless column, "" for a name that is not a column.
pub fn unit(column: &str, dimensions: u32) -> &'static str {
    let planar = dimensions == 2;
    match column {
        "step" | "density_error_max" | "density_error_mean" | "phi_min" | "phi_max" => "1",
        "t" | "dt" => "s",
        "total_mass" | "snow_mass" | "air_mass" => if planar { "kg/m" } else { "kg" },
        "kinetic_energy" | "potential_energy" | "internal_energy" | "total_energy" => if planar { "J/m" } else { "J" },
        "mixing_volume" => if planar { "m^2" } else { "m^3" },
        "max_speed" => "m/s",
        "front_position" | "core_front" | "cloud_front" | "cloud_height" => "m",
        _ => "",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn per_depth_columns_are_those_whose_unit_changes_in_2d() {
        let changed: Vec<String> = columns().into_iter().filter(|c| unit(c, 2) != unit(c, 3)).collect();
        assert_eq!(per_depth_columns(), changed);
        assert!(columns().iter().all(|c| !unit(c, 3).is_empty()), "every column has a unit");
        assert_eq!((unit("total_mass", 2), unit("kinetic_energy", 2), unit("mixing_volume", 2)), ("kg/m", "J/m", "m^2"));
    }
}
