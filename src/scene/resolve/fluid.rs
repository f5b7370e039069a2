//! Placing the fluid: which lattice points inside the domain get a fluid particle, and with
//! what velocity and snow fraction.
//!
//! A point is fluid when it lies in a fluid block, in a release area's slab above the
//! terrain, or anywhere with ambient air, and is clear of every plane and of the terrain.
//! Points are visited x fastest, then y, then z, and that order is the particles' order in
//! every log.

use super::Surfaces;
use super::lattice::Lattice;
use crate::scene::release::Rings;
use crate::scene::{FluidBlock, Scene};
use crate::{Error, Result};

/// The fluid particles' initial state, one entry per particle in each vector.
pub(super) struct Fluid {
    pub pos: Vec<[f64; 3]>,
    pub vel: Vec<[f64; 3]>,
    /// Snow volume fraction (1 for a single-phase fluid, 0 for ambient air).
    pub phi: Vec<f64>,
}

/// Where a release lies: a polygon's rings in (x, z), or a 2-D scene's interval of x.
enum Outline {
    Rings(Rings),
    Interval(f64, f64),
}

impl Outline {
    /// Whether the lattice column at `x` lies over it (an interval holds [x0, x1)).
    fn covers(&self, x: [f64; 3]) -> bool {
        match self {
            Outline::Rings(rings) => crate::scene::release::contains(rings, x[0], x[2]),
            Outline::Interval(x0, x1) => x[0] >= *x0 && x[0] < *x1,
        }
    }
}

/// A release area as placement needs it.
struct ReleaseArea {
    outline: Outline,
    thickness: f64,
    velocity: [f64; 3],
    phi: f64,
}

/// The scene's release areas with their outlines read and their phi settled: the scene's
/// `phi` in a mixture, 1 (all snow) otherwise.
fn release_areas(scene: &Scene) -> Result<Vec<ReleaseArea>> {
    let mut releases = Vec::with_capacity(scene.release.len());
    for (i, r) in scene.release.iter().enumerate() {
        let outline = match r.interval {
            Some([x0, x1]) => Outline::Interval(x0, x1),
            None => Outline::Rings(r.outline().map_err(|e| Error::input(format!("release[{i}].{e}")))?),
        };
        let phi = if scene.mixture.is_some() { r.phi.unwrap_or(1.0) } else { 1.0 };
        releases.push(ReleaseArea { outline, thickness: r.thickness, velocity: r.velocity, phi });
    }
    Ok(releases)
}

/// The velocity and phi of the release a lattice point `x` belongs to, given its normal
/// distance `s` above the terrain: over the release's polygon (interval), and from the dx/2 every fluid
/// keeps off a wall up to the thickness beyond it (normal distances), so a column holds
/// thickness / (dx n_y) particles on average: the slab's vertical extent. The first release
/// that holds the point wins.
fn release_at(releases: &[ReleaseArea], dx: f64, x: [f64; 3], s: Option<f64>) -> Option<([f64; 3], f64)> {
    let s = s?;
    releases
        .iter()
        .find(|r| {
            s >= 0.5 * dx - 1e-9 * dx
                && s < r.thickness + 0.5 * dx - 1e-9 * dx
                && r.outline.covers(x)
        })
        .map(|r| (r.velocity, r.phi))
}

/// The fluid particles: the lattice points inside the domain that are in a block (the first
/// block holding a point gives its velocity and phi), else in a release, else ambient air
/// at rest with phi = 0, and that keep dx/2 off every plane and the terrain. An error when
/// no point qualifies, since a run without fluid has nothing to compute.
pub(super) fn place(scene: &Scene, lat: &Lattice, surfaces: &Surfaces) -> Result<Fluid> {
    let d = &scene.domain;
    let (dx, dmax, n_axis, ambient) = (lat.dx, lat.dmax, lat.n_axis, lat.ambient);
    let releases = release_areas(scene)?;
    let mut fluid_pos = Vec::new();
    let mut fluid_vel = Vec::new();
    let mut fluid_phi = Vec::new();
    let fields = scene
        .fluid
        .iter()
        .enumerate()
        .map(|(i, b)| b.velocity.compile(&format!("fluid[{i}].velocity")).map_err(Error::input))
        .collect::<Result<Vec<_>>>()?;
    let block_phi = |b: &FluidBlock| if scene.mixture.is_some() { b.phi.unwrap_or(1.0) } else { 1.0 };
    let lattice = |a: usize, i: i64| lat.coord(&d.min, a, i);
    // A block face on the domain's face follows the face when it snaps to the lattice.
    let block_max = |b: &FluidBlock, a: usize| {
        if (b.max[a] - d.max[a]).abs() <= 1e-9 * (d.max[a] - d.min[a]) { dmax[a] } else { b.max[a] }
    };
    for k in 0..n_axis[2] as i64 {
        for j in 0..n_axis[1] as i64 {
            for i in 0..n_axis[0] as i64 {
                let x = [lattice(0, i), lattice(1, j), lattice(2, k)];
                let block = scene.fluid.iter().enumerate().find(|(_, b)| d.axes().all(|a| x[a] >= b.min[a] && x[a] < block_max(b, a)));
                if block.is_none() && !ambient && releases.is_empty() {
                    continue;
                }
                // Normal distance above the terrain, once per point (release and clearance).
                let s = surfaces.above(x);
                let released = if block.is_none() { release_at(&releases, dx, x, s) } else { None };
                if block.is_none() && released.is_none() && !ambient {
                    continue;
                }
                // Keep fluid centres at least dx/2 above a plane, the clearance they have at
                // the box walls. Where the plane cuts the lattice at an angle this leaves a
                // gap of dx/2 on average that the fluid closes by settling onto the plane;
                // keeping every centre on the fluid side instead puts some particles dx/2
                // from a wall particle and the start-up pressure spike jolts them at ~1 m/s.
                if surfaces.planes.iter().any(|pl| Surfaces::signed(x, pl) < 0.5 * dx - 1e-9 * dx) {
                    continue;
                }
                if s.is_some_and(|s| s < 0.5 * dx - 1e-9 * dx) {
                    continue;
                }
                fluid_pos.push(x);
                match (block, released) {
                    (Some((i, b)), _) => {
                        fluid_vel.push(fields[i].at(&format!("fluid[{i}].velocity"), x).map_err(Error::input)?);
                        fluid_phi.push(block_phi(b));
                    }
                    (None, Some((v, phi))) => {
                        fluid_vel.push(v);
                        fluid_phi.push(phi);
                    }
                    // Ambient air: at rest, phi = 0.
                    (None, None) => {
                        fluid_vel.push([0.0; 3]);
                        fluid_phi.push(0.0);
                    }
                }
            }
        }
    }
    if fluid_pos.is_empty() {
        return Err(Error::input(format!(
            "fluid: the blocks and release areas hold no particle at spacing {dx:.4} m; make them larger than the spacing (a release thicker than it), place them inside the domain, or refine the resolution"
        )));
    }
    Ok(Fluid { pos: fluid_pos, vel: fluid_vel, phi: fluid_phi })
}
