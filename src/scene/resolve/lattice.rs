//! The overrides applied, and the lattice fixed: spacing, the domain snapped to whole
//! layers, kernel, wall thickness and neighbour grid.
//!
//! Everything after this (counting, placing, deriving) reads these numbers and none
//! changes them, so a plan and the run it plans agree on every count.

use super::Overrides;
use crate::model::{Grid, kernel::Kernel};
use crate::scene::{Formulation, PressureForce, Resolution, Scene, Shifting};
use crate::{Error, Result};

/// Largest number of grid cells we allocate tables for.
const MAX_CELLS: u64 = 1 << 26;

/// The spacing, lattice and neighbour grid of a scene, before any particle is placed.
#[derive(Clone, Debug)]
pub(super) struct Lattice {
    /// 3, or 2: the scene's axes are x, y (z is the one plane z = 0).
    pub dims: usize,
    pub dx: f64,
    /// `domain.max` snapped to whole layers.
    pub dmax: [f64; 3],
    /// Lattice layers along each axis inside the domain.
    pub n_axis: [u64; 3],
    pub h: f64,
    pub kernel: Kernel,
    pub wall_layers: u32,
    /// `wall_layers` x dx: how far the box's and the planes' walls reach.
    pub thickness: f64,
    /// One layer more under a terrain (see `Params::terrain_wall_layers`).
    pub terrain_wall_layers: u32,
    /// `terrain_wall_layers` x dx, normal to the terrain.
    pub terrain_thickness: f64,
    pub grid: Grid,
    pub ambient: bool,
}

impl Lattice {
    /// Coordinate along axis `a` of lattice index `i`: layer centres from `domain.min`
    /// (`dmin`), negative indices outside it; 0 on the z axis of a 2-D scene.
    pub fn coord(&self, dmin: &[f64; 3], a: usize, i: i64) -> f64 {
        if a >= self.dims {
            return 0.0;
        }
        dmin[a] + (i as f64 + 0.5) * self.dx
    }

    /// Whether axis `a` ends in walls: a modelled axis that does not wrap.
    pub fn walled(&self, periodic: &[bool; 3], a: usize) -> bool {
        a < self.dims && !periodic[a]
    }
}

/// The scene with `ov` applied and its [`Lattice`].
pub(super) fn prepare(scene: &Scene, ov: &Overrides) -> Result<(Scene, Lattice)> {
    let scene = apply_overrides(scene, ov)?;
    let lattice = lattice_of(&scene)?;
    Ok((scene, lattice))
}

/// The scene with the command-line overrides in place. Each one is checked as the scene
/// key it replaces would be, so a bad flag is refused with the flag's name.
fn apply_overrides(scene: &Scene, ov: &Overrides) -> Result<Scene> {
    let mut scene = scene.clone();
    if let Some(n) = ov.particles {
        if n == 0 {
            return Err(Error::input("--particles 0: ask for at least one particle"));
        }
        scene.resolution = Resolution { spacing: None, particles: Some(n) };
    }
    if let Some(t) = ov.until {
        if !(t.is_finite() && t > 0.0) {
            return Err(Error::input(format!("--until {t}: give a positive number of seconds")));
        }
        scene.output.end_time = t;
    }
    if let Some(f) = ov.frame_every {
        if !(f.is_finite() && f > 0.0) {
            return Err(Error::input(format!("--frame-every {f}: give a positive number of seconds")));
        }
        scene.output.frame_every = f;
        if scene.output.diagnostics_every.is_some_and(|d| d > f) {
            scene.output.diagnostics_every = Some(f);
        }
    }

    if let Some(f) = ov.formulation {
        scene.numerics.formulation = f;
        // A thesis scene's fixed step means nothing to the powder formulation; otherwise the
        // same checks as for a scene that names the formulation itself.
        if f != Formulation::Thesis {
            scene.numerics.time_step = None;
        }
        crate::scene::validate::validate(&scene).map_err(|m| Error::input(format!("--formulation: {m}")))?;
    }
    Ok(scene)
}

/// The lattice of a scene: the spacing from `resolution`, every axis snapped to whole
/// layers, the kernel and the wall layers its support needs, and a neighbour grid of
/// support-sized cells covering the walls. Refuses a periodic axis shorter than two
/// kernel supports and a grid too large to allocate.
// Axes are indexed together across several arrays, hence index loops.
#[allow(clippy::needless_range_loop)]
fn lattice_of(scene: &Scene) -> Result<Lattice> {
    let d = scene.domain.clone();
    let num = &scene.numerics;

    // Particle spacing. Every axis is then snapped to a whole number of layers (walls and
    // periodic seams sit on the lattice), moving `domain.max` by at most dx/2; dx itself is
    // never changed, so fluid blocks keep the size the scene gives them.
    // With ambient air the whole domain is fluid, and `particles` counts all of it.
    // In 2-D the "volume" is an area and `particles` counts particles in the plane.
    let ambient = scene.mixture.as_ref().is_some_and(|m| m.ambient_air);
    let dims = d.axes().len();
    let root = |v: f64| if dims == 2 { v.sqrt() } else { v.cbrt() };
    let dx = match (scene.resolution.spacing, scene.resolution.particles) {
        (Some(dx), _) => dx,
        (None, Some(n)) if ambient => root(d.axes().map(|a| d.max[a] - d.min[a]).product::<f64>() / n as f64),
        (None, Some(n)) => root(fluid_volume(scene) / n as f64),
        (None, None) => unreachable!("validated"),
    };
    let mut dmax = d.max;
    let mut n_axis = [1u64; 3];
    for a in d.axes() {
        let len = d.max[a] - d.min[a];
        let layers = (len / dx).round().max(1.0);
        n_axis[a] = layers as u64;
        dmax[a] = d.min[a] + layers * dx;
    }

    let h = num.smoothing_ratio * dx;
    let kernel = Kernel::new(num.kernel, h, dims as u32);
    let support = kernel.support();
    let wall_layers = wall_layers_for(support, dx, num.pressure_force, num.shifting);
    let thickness = wall_layers as f64 * dx;
    let terrain_wall_layers = wall_layers + 1;
    let terrain_thickness = terrain_wall_layers as f64 * dx;

    for a in d.axes() {
        if d.periodic[a] && dmax[a] - d.min[a] < 2.0 * support {
            return Err(Error::input(format!(
                "domain: periodic axis {a} is {:.4} m long, less than two kernel supports (2 x {:.4} m) at spacing {:.4} m; make the domain longer on that axis or use more particles",
                dmax[a] - d.min[a], support, dx
            )));
        }
    }

    // Neighbour grid.
    let mut grid = Grid { origin: [0.0; 3], cell: [0.0; 3], dims: [0; 3] };
    for a in 0..3 {
        if a >= dims {
            // The plane z = 0 of a 2-D scene: one cell, centred on it.
            grid.origin[a] = -0.5 * support;
            grid.cell[a] = support;
            grid.dims[a] = 1;
        } else if d.periodic[a] {
            let len = dmax[a] - d.min[a];
            let n = (len / support).floor().max(1.0);
            grid.origin[a] = d.min[a];
            grid.cell[a] = len / n;
            grid.dims[a] = n as u32;
        } else {
            let lo = d.min[a] - thickness;
            let len = dmax[a] + thickness - lo;
            let n = (len / support).ceil().max(1.0);
            grid.origin[a] = lo;
            grid.cell[a] = support;
            grid.dims[a] = n as u32;
        }
    }
    if grid.cell_count() > MAX_CELLS {
        return Err(Error::input(format!(
            "domain: {} neighbour cells at spacing {dx:.4e} m exceed the limit of {MAX_CELLS}; shrink the domain or use fewer particles",
            grid.cell_count()
        )));
    }
    Ok(Lattice { dims, dx, dmax, n_axis, h, kernel, wall_layers, thickness, terrain_wall_layers, terrain_thickness, grid, ambient })
}

/// The wall layers a kernel of this support needs: as few as keep a fluid particle's
/// support complete. Layer k sits at depth (k + 1/2) dx under the wall's surface and the
/// fluid's first layer dx/2 above it, so at rest layer k is (k + 1) dx away; a particle
/// pressed to a quarter spacing off the surface, closer than the wall's pressure lets the
/// fluid come in practice, still sees every layer closer than the support if
/// (k + 3/4) dx < support. That gives 2 layers at Wendland C2 or the cubic spline with
/// h = 1.3 dx (support 2.6 dx) and 3 at h = 1.6 dx; a third layer at 1.3 was (3 dx) outside
/// every resting fluid particle's support and cost a third of the wall particles.
///
/// Two cases keep ceil(support / dx) layers, one more at these ratios:
/// - `pressure_force = "conservative"`: each wall particle has its own summation density,
///   and the layers the fluid sees need the layers behind them for it (with one layer
///   fewer the first layer's rest sum falls short, the wall turns soft and an inviscid
///   closed box no longer keeps its energy);
/// - `shifting`: the shift moves particles by up to a tenth of a spacing per step whatever
///   the pressure, and in an impact it carries some closer to a wall than the pressure
///   lets them come; with the thinner wall the 2-D dam break's surge on the far wall then
///   gained 56 % of its energy (tests/taylor_green.rs), with the deeper one 3 %.
pub(super) fn wall_layers_for(support: f64, dx: f64, force: PressureForce, shifting: Shifting) -> u32 {
    let s = support / dx;
    if force == PressureForce::Conservative || shifting != Shifting::None {
        return (s - 1e-9).ceil() as u32;
    }
    (s - 0.75 - 1e-9).ceil().max(1.0) as u32
}

/// Total volume of the fluid blocks and release areas (their area in 2-D; overlaps counted
/// twice; only used to pick dx). A release holds its area on the slope times its
/// thickness: the map area
/// over the surface normal's y component, taken at the middle of its bounding box; a 2-D
/// interval its length along the profile times the thickness.
fn fluid_volume(scene: &Scene) -> f64 {
    let axes = scene.domain.axes();
    let blocks: f64 = scene.fluid.iter().map(|b| axes.clone().map(|a| b.max[a] - b.min[a]).product::<f64>()).sum();
    let dem = scene.terrain.as_ref().and_then(|t| t.grid.as_ref());
    let profile = scene.terrain.as_ref().and_then(|t| t.profile.as_ref());
    let releases: f64 = scene
        .release
        .iter()
        .filter_map(|r| {
            if let Some([x0, x1]) = r.interval {
                return Some(profile.map_or(x1 - x0, |p| p.length(x0, x1)) * r.thickness);
            }
            let rings = r.outline().ok()?;
            let (lo, hi) = crate::scene::release::bounds(&rings);
            let ny = dem.map_or(1.0, |d| d.normal_y(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])));
            Some(crate::scene::release::area(&rings) * r.thickness / ny)
        })
        .sum();
    blocks + releases
}
