//! The per-particle quantities of a frame that pictures and viewers colour by (render,
//! replay, the live viewer) and exports write (speed): part of the log's vocabulary, so
//! they live beside the frame layout.

use super::ParticleFrame;
use crate::draw::colormap::Range;

/// The particle field that sets the colour.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    /// Snow volume fraction [-].
    Phi,
    /// Density [kg/m^3].
    Density,
    /// Pressure [Pa].
    Pressure,
    /// Speed |v| [m/s].
    Speed,
}

impl Field {
    pub const ALL: [Field; 4] = [Field::Phi, Field::Density, Field::Pressure, Field::Speed];

    /// Name and unit, as the colour bar shows them.
    pub fn label(self) -> &'static str {
        match self {
            Field::Phi => "phi [-]",
            Field::Density => "density [kg/m3]",
            Field::Pressure => "pressure [Pa]",
            Field::Speed => "speed [m/s]",
        }
    }

    /// The field's value at particle `i` of `f`.
    pub fn value(self, f: &ParticleFrame, i: usize) -> f64 {
        match self {
            Field::Phi => f.phi[i] as f64,
            Field::Density => f.density[i] as f64,
            Field::Pressure => f.pressure[i] as f64,
            Field::Speed => {
                let v = f.velocity[i];
                ((v[0] as f64).powi(2) + (v[1] as f64).powi(2) + (v[2] as f64).powi(2)).sqrt()
            }
        }
    }

    /// The field's range over `f` (`None` for an empty frame or no finite values).
    pub fn range(self, f: &ParticleFrame) -> Option<Range> {
        Range::of((0..f.len()).map(|i| self.value(f, i)))
    }
}
