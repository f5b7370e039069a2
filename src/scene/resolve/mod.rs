//! From a validated scene to particles and parameters.
//!
//! Every particle sits on one global simple-cubic lattice of spacing dx anchored at the
//! domain's minimum corner: fluid at `min + (i + 1/2) dx` inside the domain, wall particles
//! on the same lattice in `wall_layers` layers outside each non-periodic face, so the
//! kernel sum is complete at a wall and a resting fluid starts at rest density. Inclined
//! planes get their own lattice aligned with the plane.
//!
//! [`resolve`] goes in the order each step needs the one before: `lattice.rs` applies the
//! overrides and fixes the spacing, the snapped domain and the neighbour grid; `fluid.rs`
//! places the fluid; `walls.rs` places the walls; `params.rs` derives the model parameters,
//! some of which (sound speed, densities) depend on the fluid placed. `plan.rs` counts
//! particles and cells from the lattice alone, so an oversized scene is refused before any
//! of them is allocated.

mod fluid;
mod lattice;
mod params;
mod plan;
mod walls;

pub use plan::Plan;

use super::format::*;
use crate::model::Params;
use crate::scene::terrain::Ground;
use crate::{Error, Result};
use serde::Serialize;

/// Command-line overrides of scene values.
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// Rescale resolution to about this many fluid particles.
    pub particles: Option<u64>,
    /// Replace `output.end_time`.
    pub until: Option<f64>,
    /// Replace `output.frame_every`.
    pub frame_every: Option<f64>,
    /// Replace `numerics.formulation`.
    pub formulation: Option<Formulation>,
}

/// A scene turned into particles and parameters.
#[derive(Clone, Debug, Serialize)]
pub struct Resolved {
    /// The scene with overrides applied (what the run actually used).
    pub scene: Scene,
    pub params: Params,
    #[serde(skip)]
    pub fluid_pos: Vec<[f64; 3]>,
    #[serde(skip)]
    pub fluid_vel: Vec<[f64; 3]>,
    /// Initial snow volume fraction of each fluid particle (1 for a single-phase fluid).
    #[serde(skip)]
    pub fluid_phi: Vec<f64>,
    #[serde(skip)]
    pub wall_pos: Vec<[f64; 3]>,
    pub fluid_particles: usize,
    pub wall_particles: usize,
    pub end_time: f64,
    pub frame_every: f64,
    pub diagnostics_every: f64,
}

impl Resolved {
    /// The fully resolved scene as JSON (attached to every log, hashed for its identity).
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("resolved scene serialises")
    }
}

/// The [`Plan`] of a scene with its overrides applied.
pub fn plan(scene: &Scene, ov: &Overrides) -> Result<Plan> {
    let (scene, lat) = lattice::prepare(scene, ov)?;
    Ok(plan::plan_of(&scene, &lat))
}

/// Largest number of particles a run may have: ids are 32-bit, and every GPU index too.
pub const MAX_PARTICLES: u64 = u32::MAX as u64;

/// The scene with `ov` applied, turned into fluid and wall particles and model parameters.
/// A scene whose [`Plan`] exceeds [`MAX_PARTICLES`] or the host memory is refused before
/// any particle is placed.
pub fn resolve(scene: &Scene, ov: &Overrides) -> Result<Resolved> {
    let (scene, lat) = lattice::prepare(scene, ov)?;
    let plan = plan::plan_of(&scene, &lat);
    if plan.fluid + plan.wall > MAX_PARTICLES {
        return Err(Error::input(format!(
            "resolution: the scene would have {} fluid and up to {} wall particles at spacing {:.4e} m, more than powder's limit of {MAX_PARTICLES}; use a coarser resolution",
            plan.fluid, plan.wall, plan.dx
        )));
    }
    crate::memory::check_host(plan.resolve_bytes(), "placing the particles", "")?;
    let surfaces = Surfaces::of(&scene)?;
    let fluid = fluid::place(&scene, &lat, &surfaces)?;
    let wall_pos = walls::place(&scene, &lat, &surfaces);
    let params = params::derive(&scene, lat, &fluid)?;
    let out = &scene.output;
    let diagnostics_every = out.diagnostics_every.unwrap_or(out.frame_every / 10.0);
    Ok(Resolved {
        fluid_particles: fluid.pos.len(),
        wall_particles: wall_pos.len(),
        end_time: out.end_time,
        frame_every: out.frame_every,
        diagnostics_every,
        scene: scene.clone(),
        params,
        fluid_pos: fluid.pos,
        fluid_vel: fluid.vel,
        fluid_phi: fluid.phi,
        wall_pos,
    })
}

/// What particles are placed against besides the domain's box: the inclined planes and the
/// terrain. Fluid keeps clear of both; walls under them are kept to the wall thickness.
struct Surfaces {
    /// Each plane as (a point on it, its unit normal, pointing to the fluid side).
    planes: Vec<([f64; 3], [f64; 3])>,
    terrain: Option<Ground>,
}

impl Surfaces {
    /// The scene's planes and terrain; an error for a terrain whose grid was never read
    /// (a scene parsed from text rather than loaded from its file).
    fn of(scene: &Scene) -> Result<Surfaces> {
        let planes = scene.walls.plane.iter().map(|p| (p.point, normalize(p.normal))).collect();
        let terrain = match &scene.terrain {
            Some(t) => Some(t.ground().ok_or_else(|| {
                Error::input(format!("terrain.file = \"{}\": the grid is read when the scene is loaded from its file", t.file))
            })?),
            None => None,
        };
        Ok(Surfaces { planes, terrain })
    }

    /// The signed distance of `x` from a plane, positive on the fluid side.
    fn signed(x: [f64; 3], (p, n): &([f64; 3], [f64; 3])) -> f64 {
        dot(sub(x, *p), *n)
    }

    /// The normal distance of `x` above the terrain (the surface taken as locally planar:
    /// the vertical gap times the normal's y component; a profile's at `x[0]` in 2-D);
    /// `None` without a terrain.
    fn above(&self, x: [f64; 3]) -> Option<f64> {
        self.terrain.as_ref().map(|dem| (x[1] - dem.height(x[0], x[2])) * dem.normal_y(x[0], x[2]))
    }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}
fn normalize(a: [f64; 3]) -> [f64; 3] {
    let n = norm(a);
    a.map(|c| c / n)
}
