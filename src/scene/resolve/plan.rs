//! Counting a scene's particles and cells before placing any, so that a scene too large
//! for powder's limits or the machine is refused before the allocation that would fail.

use super::lattice::Lattice;
use super::normalize;
use crate::scene::{FluidBlock, Scene};

/// How many particles and cells a scene will have, and the memory they take, computed
/// without placing them, so a scene too large for the machine is refused before any
/// allocation (docs/reliability.md). Counts are upper bounds (exact for box-shaped
/// blocks; inclined planes are bounded by the box's faces).
#[derive(Clone, Debug, PartialEq)]
pub struct Plan {
    pub dx: f64,
    pub fluid: u64,
    pub wall: u64,
    pub cells: u64,
    /// Kernel support radius over the spacing (how many neighbours a particle has).
    pub support_over_dx: f64,
    /// Particle shifting is on (two more vectors per fluid particle).
    pub shifting: bool,
    /// The divergence-free formulation (its solves' arrays: on the GPU 80 bytes more per
    /// fluid particle).
    pub dfsph: bool,
}

impl Plan {
    /// Host bytes `resolve` itself takes: positions, velocities and phi of the fluid,
    /// positions of the walls, with the slack of growing vectors.
    pub fn resolve_bytes(&self) -> u64 {
        2 * (self.fluid * (24 + 24 + 8) + self.wall * 24)
    }
}

/// The plan of a prepared scene: fluid lattice points per block and release, wall points
/// of the padded box, the planes and the terrain, each bounded from above.
pub(super) fn plan_of(scene: &Scene, lat: &Lattice) -> Plan {
    let steepest = steepest_normal(scene);
    let d = &scene.domain;
    let dx = lat.dx;
    let inside: u64 = lat.n_axis.iter().product();
    let fluid = if lat.ambient {
        inside
    } else {
        let per_block = |b: &FluidBlock| -> u64 {
            d.axes()
                .map(|a| {
                    let len = b.max[a].min(lat.dmax[a]) - b.min[a].max(d.min[a]);
                    if len > 0.0 { ((len / dx).ceil() + 1.0).min(lat.n_axis[a] as f64) as u64 } else { 0 }
                })
                .product()
        };
        let blocks: u64 = scene.fluid.iter().map(per_block).sum();
        // A release: the lattice columns over its bounding box, each as deep as the
        // thickness over the steepest cell's normal, plus one.
        let releases: u64 = scene
            .release
            .iter()
            .map(|r| {
                let cols = |a: usize, (l, h): (f64, f64)| {
                    let len = h.min(lat.dmax[a]) - l.max(d.min[a]);
                    if len > 0.0 { ((len / dx).ceil() + 1.0).min(lat.n_axis[a] as f64) as u64 } else { 0 }
                };
                let depth = ((r.thickness / (dx * steepest)).ceil() as u64 + 1).min(lat.n_axis[1]);
                // A 2-D scene's interval: the columns over it, on the one plane z = 0.
                if let Some([x0, x1]) = r.interval {
                    return cols(0, (x0, x1)) * depth;
                }
                let Ok(rings) = r.outline() else { return 0 };
                let (lo, hi) = crate::scene::release::bounds(&rings);
                cols(0, (lo[0], hi[0])) * cols(2, (lo[1], hi[1])) * depth
            })
            .sum();
        (blocks + releases).min(inside)
    };
    let layers = lat.wall_layers as u64;
    let padded_axis = |a: usize| if lat.walled(&d.periodic, a) { lat.n_axis[a] + 2 * layers } else { lat.n_axis[a] };
    let padded: u64 = (0..3).map(padded_axis).product();
    // A plane's section of the padded box projects onto each face of the box with the
    // factor |n_a|, so its area is at most min_a(face_a / |n_a|) (in lattice cells, with a
    // row of slack on each side for the plane's own lattice).
    // (In 2-D the z axis has one layer and no slack: a plane is a line, one row deep.)
    let face = |a: usize| (0..3).filter(|&b| b != a).map(|b| if b < lat.dims { (lat.n_axis[b] + 2 * layers + 2) as f64 } else { 1.0 }).product::<f64>();
    let planes: u64 = scene
        .walls
        .plane
        .iter()
        .map(|p| {
            let n = normalize(p.normal);
            let section = (0..3).filter(|&a| n[a].abs() > 1e-12).map(|a| face(a) / n[a].abs()).fold(f64::MAX, f64::min);
            layers * section.ceil() as u64
        })
        .sum();
    // A terrain: one column per lattice point of the padded x-z face (the padded x axis in
    // 2-D), each as deep as the wall over the steepest cell's normal.
    let terrain: u64 = match scene.terrain.as_ref().and_then(|t| t.ground()) {
        Some(_) => {
            let columns: u64 = [0, 2].into_iter().map(padded_axis).product();
            columns * ((lat.terrain_wall_layers as f64 / steepest).ceil() as u64 + 1)
        }
        None => 0,
    };
    let wall = padded - inside + planes + terrain;
    let shifting = scene.numerics.shifting != crate::scene::Shifting::None;
    let dfsph = scene.numerics.formulation == crate::scene::Formulation::Dfsph;
    Plan { dx, fluid, wall, cells: lat.grid.cell_count(), support_over_dx: lat.kernel.support() / dx, shifting, dfsph }
}

/// The smallest y component of the terrain's surface normal over its cell centres (over
/// its segments for a profile; 1 without a terrain): how much deeper than along y a normal
/// depth reaches.
fn steepest_normal(scene: &Scene) -> f64 {
    if let Some(p) = scene.terrain.as_ref().and_then(|t| t.profile.as_ref()) {
        return p.steepest_normal_y();
    }
    let Some(dem) = scene.terrain.as_ref().and_then(|t| t.grid.as_ref()) else { return 1.0 };
    let cs = dem.cellsize;
    (0..dem.nrows)
        .flat_map(|r| (0..dem.ncols).map(move |c| ((c as f64 + 0.5) * cs, (r as f64 + 0.5) * cs)))
        .map(|(x, z)| dem.normal_y(x, z))
        .fold(1.0, f64::min)
}
