//! From a validated scene to particles and parameters.
//!
//! Every particle sits on one global simple-cubic lattice of spacing dx anchored at the
//! domain's minimum corner: fluid at `min + (i + 1/2) dx` inside the domain, wall particles
//! on the same lattice in `wall_layers` layers outside each non-periodic face, so the
//! kernel sum is complete at a wall and a resting fluid starts at rest density. Inclined
//! planes get their own lattice aligned with the plane.

use super::format::*;
use crate::model::{Grid, MixtureParams, Params, kernel::Kernel};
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

/// Largest number of grid cells we allocate tables for.
const MAX_CELLS: u64 = 1 << 26;

/// The spacing, lattice and neighbour grid of a scene, before any particle is placed.
#[derive(Clone, Debug)]
struct Lattice {
    dx: f64,
    /// `domain.max` snapped to whole layers.
    dmax: [f64; 3],
    /// Lattice layers along each axis inside the domain.
    n_axis: [u64; 3],
    h: f64,
    kernel: Kernel,
    wall_layers: u32,
    thickness: f64,
    grid: Grid,
    ambient: bool,
}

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
}

impl Plan {
    /// Host bytes `resolve` itself takes: positions, velocities and phi of the fluid,
    /// positions of the walls, with the slack of growing vectors.
    pub fn resolve_bytes(&self) -> u64 {
        2 * (self.fluid * (24 + 24 + 8) + self.wall * 24)
    }
}

/// The [`Plan`] of a scene with its overrides applied.
pub fn plan(scene: &Scene, ov: &Overrides) -> Result<Plan> {
    let (scene, lat) = prepare(scene, ov)?;
    Ok(plan_of(&scene, &lat))
}

fn plan_of(scene: &Scene, lat: &Lattice) -> Plan {
    let steepest = steepest_normal(scene);
    let d = &scene.domain;
    let dx = lat.dx;
    let inside: u64 = lat.n_axis.iter().product();
    let fluid = if lat.ambient {
        inside
    } else {
        let per_block = |b: &FluidBlock| -> u64 {
            (0..3)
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
                let Ok(rings) = r.outline() else { return 0 };
                let (lo, hi) = super::release::bounds(&rings);
                let cols = |a: usize, (l, h): (f64, f64)| {
                    let len = h.min(lat.dmax[a]) - l.max(d.min[a]);
                    if len > 0.0 { ((len / dx).ceil() + 1.0).min(lat.n_axis[a] as f64) as u64 } else { 0 }
                };
                let depth = ((r.thickness / (dx * steepest)).ceil() as u64 + 1).min(lat.n_axis[1]);
                cols(0, (lo[0], hi[0])) * cols(2, (lo[1], hi[1])) * depth
            })
            .sum();
        (blocks + releases).min(inside)
    };
    let layers = lat.wall_layers as u64;
    let padded: u64 = (0..3).map(|a| if d.periodic[a] { lat.n_axis[a] } else { lat.n_axis[a] + 2 * layers }).product();
    // A plane's section of the padded box projects onto each face of the box with the
    // factor |n_a|, so its area is at most min_a(face_a / |n_a|) (in lattice cells, with a
    // row of slack on each side for the plane's own lattice).
    let face = |a: usize| (0..3).filter(|&b| b != a).map(|b| (lat.n_axis[b] + 2 * layers + 2) as f64).product::<f64>();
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
    // A terrain: one column per lattice point of the padded x-z face, each as deep as the
    // wall over the steepest cell's normal.
    let terrain: u64 = match scene.terrain.as_ref().and_then(|t| t.grid.as_ref()) {
        Some(_) => {
            let columns: u64 = [0, 2].iter().map(|&a| if d.periodic[a] { lat.n_axis[a] } else { lat.n_axis[a] + 2 * layers }).product();
            columns * ((layers as f64 / steepest).ceil() as u64 + 1)
        }
        None => 0,
    };
    let wall = padded - inside + planes + terrain;
    Plan { dx, fluid, wall, cells: lat.grid.cell_count(), support_over_dx: lat.kernel.support() / dx }
}

/// The smallest y component of the terrain's surface normal over its cell centres (1
/// without a terrain): how much deeper than along y a normal depth reaches.
fn steepest_normal(scene: &Scene) -> f64 {
    let Some(dem) = scene.terrain.as_ref().and_then(|t| t.grid.as_ref()) else { return 1.0 };
    let cs = dem.cellsize;
    (0..dem.nrows)
        .flat_map(|r| (0..dem.ncols).map(move |c| ((c as f64 + 0.5) * cs, (r as f64 + 0.5) * cs)))
        .map(|(x, z)| dem.normal_y(x, z))
        .fold(1.0, f64::min)
}

/// Axes are indexed together across several arrays, hence index loops.
#[allow(clippy::needless_range_loop)]
fn prepare(scene: &Scene, ov: &Overrides) -> Result<(Scene, Lattice)> {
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
        super::validate::validate(&scene).map_err(|m| Error::input(format!("--formulation: {m}")))?;
    }
    let d = scene.domain.clone();
    let num = &scene.numerics;

    // Particle spacing. Every axis is then snapped to a whole number of layers (walls and
    // periodic seams sit on the lattice), moving `domain.max` by at most dx/2; dx itself is
    // never changed, so fluid blocks keep the size the scene gives them.
    // With ambient air the whole domain is fluid, and `particles` counts all of it.
    let ambient = scene.mixture.as_ref().is_some_and(|m| m.ambient_air);
    let dx = match (scene.resolution.spacing, scene.resolution.particles) {
        (Some(dx), _) => dx,
        (None, Some(n)) if ambient => ((0..3).map(|a| d.max[a] - d.min[a]).product::<f64>() / n as f64).cbrt(),
        (None, Some(n)) => (fluid_volume(&scene) / n as f64).cbrt(),
        (None, None) => unreachable!("validated"),
    };
    let mut dmax = d.max;
    let mut n_axis = [0u64; 3];
    for a in 0..3 {
        let len = d.max[a] - d.min[a];
        let layers = (len / dx).round().max(1.0);
        n_axis[a] = layers as u64;
        dmax[a] = d.min[a] + layers * dx;
    }

    let h = num.smoothing_ratio * dx;
    let kernel = Kernel::new(num.kernel, h);
    let support = kernel.support();
    let wall_layers = (support / dx - 1e-9).ceil() as u32;
    let thickness = wall_layers as f64 * dx;

    for a in 0..3 {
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
        if d.periodic[a] {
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
    let lattice = Lattice { dx, dmax, n_axis, h, kernel, wall_layers, thickness, grid, ambient };
    Ok((scene, lattice))
}

/// Largest number of particles a run may have: ids are 32-bit, and every GPU index too.
pub const MAX_PARTICLES: u64 = u32::MAX as u64;

/// Axes are indexed together across several arrays, hence index loops.
#[allow(clippy::needless_range_loop)]
pub fn resolve(scene: &Scene, ov: &Overrides) -> Result<Resolved> {
    let (scene, lat) = prepare(scene, ov)?;
    let plan = plan_of(&scene, &lat);
    if plan.fluid + plan.wall > MAX_PARTICLES {
        return Err(Error::input(format!(
            "resolution: the scene would have {} fluid and up to {} wall particles at spacing {:.4e} m, more than powder's limit of {MAX_PARTICLES}; use a coarser resolution",
            plan.fluid, plan.wall, plan.dx
        )));
    }
    crate::memory::check_host(plan.resolve_bytes(), "placing the particles", "")?;
    let Lattice { dx, dmax, n_axis, h, kernel, wall_layers, thickness, grid, ambient } = lat;
    let d = scene.domain.clone();
    let num = &scene.numerics;

    let planes: Vec<([f64; 3], [f64; 3])> = scene
        .walls
        .plane
        .iter()
        .map(|p| (p.point, normalize(p.normal)))
        .collect();
    let signed = |x: [f64; 3], (p, n): &([f64; 3], [f64; 3])| dot(sub(x, *p), *n);
    // The terrain, and the normal distance of a point above its surface (the surface taken
    // as locally planar: the vertical gap times the normal's y component).
    let terrain = match &scene.terrain {
        Some(t) => Some(t.grid.clone().ok_or_else(|| {
            Error::input(format!("terrain.file = \"{}\": the grid is read when the scene is loaded from its file", t.file))
        })?),
        None => None,
    };
    let above = |x: [f64; 3]| terrain.as_ref().map(|dem| (x[1] - dem.height(x[0], x[2])) * dem.normal_y(x[0], x[2]));
    // Release areas: their outlines, and the velocity and phi of their snow.
    let mut releases = Vec::with_capacity(scene.release.len());
    for (i, r) in scene.release.iter().enumerate() {
        let rings = r.outline().map_err(|e| Error::input(format!("release[{i}].{e}")))?;
        let phi = if scene.mixture.is_some() { r.phi.unwrap_or(1.0) } else { 1.0 };
        releases.push((rings, r.thickness, r.velocity, phi));
    }
    // The release a lattice point belongs to: over its polygon, and from the dx/2 every
    // fluid keeps off a wall up to the thickness beyond it (normal distances), so a column
    // holds thickness / (dx n_y) particles on average: the slab's vertical extent.
    let in_release = |x: [f64; 3], s: Option<f64>| -> Option<([f64; 3], f64)> {
        let s = s?;
        releases.iter().find(|(rings, t, _, _)| {
            s >= 0.5 * dx - 1e-9 * dx && s < t + 0.5 * dx - 1e-9 * dx && super::release::contains(rings, x[0], x[2])
        }).map(|(_, _, v, phi)| (*v, *phi))
    };

    // Fluid particles: lattice points inside any block and clear of every plane wall.
    let mut fluid_pos = Vec::new();
    let mut fluid_vel = Vec::new();
    let mut fluid_phi = Vec::new();
    let block_phi = |b: &FluidBlock| if scene.mixture.is_some() { b.phi.unwrap_or(1.0) } else { 1.0 };
    let lattice = |a: usize, i: i64| d.min[a] + (i as f64 + 0.5) * dx;
    // A block face on the domain's face follows the face when it snaps to the lattice.
    let block_max = |b: &FluidBlock, a: usize| {
        if (b.max[a] - d.max[a]).abs() <= 1e-9 * (d.max[a] - d.min[a]) { dmax[a] } else { b.max[a] }
    };
    for k in 0..n_axis[2] as i64 {
        for j in 0..n_axis[1] as i64 {
            for i in 0..n_axis[0] as i64 {
                let x = [lattice(0, i), lattice(1, j), lattice(2, k)];
                let block = scene.fluid.iter().find(|b| (0..3).all(|a| x[a] >= b.min[a] && x[a] < block_max(b, a)));
                if block.is_none() && !ambient && releases.is_empty() {
                    continue;
                }
                // Normal distance above the terrain, once per point (release and clearance).
                let s = above(x);
                let released = if block.is_none() { in_release(x, s) } else { None };
                if block.is_none() && released.is_none() && !ambient {
                    continue;
                }
                // Keep fluid centres at least dx/2 above a plane, the clearance they have at
                // the box walls. Where the plane cuts the lattice at an angle this leaves a
                // gap of dx/2 on average that the fluid closes by settling onto the plane;
                // keeping every centre on the fluid side instead puts some particles dx/2
                // from a wall particle and the start-up pressure spike jolts them at ~1 m/s.
                if planes.iter().any(|pl| signed(x, pl) < 0.5 * dx - 1e-9 * dx) {
                    continue;
                }
                if s.is_some_and(|s| s < 0.5 * dx - 1e-9 * dx) {
                    continue;
                }
                fluid_pos.push(x);
                match (block, released) {
                    (Some(b), _) => {
                        fluid_vel.push(b.velocity);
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

    // Box walls: lattice points outside the interior on a non-periodic axis, within the
    // wall thickness. Points deep under an inclined plane are dropped (never reached).
    let mut wall_pos = Vec::new();
    let range = |a: usize| -> (i64, i64) {
        if d.periodic[a] { (0, n_axis[a] as i64) } else { (-(wall_layers as i64), n_axis[a] as i64 + wall_layers as i64) }
    };
    let (rx, ry, rz) = (range(0), range(1), range(2));
    for k in rz.0..rz.1 {
        for j in ry.0..ry.1 {
            for i in rx.0..rx.1 {
                let idx = [i, j, k];
                let outside = (0..3).any(|a| !d.periodic[a] && (idx[a] < 0 || idx[a] >= n_axis[a] as i64));
                if !outside {
                    continue;
                }
                let x = [lattice(0, i), lattice(1, j), lattice(2, k)];
                if planes.iter().any(|pl| signed(x, pl) < -thickness) || above(x).is_some_and(|s| s < -thickness) {
                    continue;
                }
                wall_pos.push(x);
            }
        }
    }
    // Inclined planes: their own lattice, `wall_layers` deep below the plane.
    for (p0, n) in &planes {
        plane_lattice(*p0, *n, dx, wall_layers, &d.min, &dmax, &d.periodic, thickness, &mut wall_pos);
    }
    // Terrain: under each lattice column, wall particles from normal depth dx/2 down to the
    // wall thickness, spaced dx vertically (so their number density is 1/dx^3 at any slope,
    // as on the plane lattice), kept inside the domain extended by the wall thickness.
    if let Some(dem) = &terrain {
        for k in rz.0..rz.1 {
            for i in rx.0..rx.1 {
                let (x, z) = (lattice(0, i), lattice(2, k));
                let (h, ny) = (dem.height(x, z), dem.normal_y(x, z));
                let mut y = h - 0.5 * dx / ny;
                while (h - y) * ny < thickness {
                    if y >= d.min[1] - thickness && y < dmax[1] + thickness {
                        wall_pos.push([x, y, z]);
                    }
                    y -= dx;
                }
            }
        }
    }

    // Sound speed from the largest expected speed.
    let g = scene.gravity.acceleration();
    let gmag = norm(g);
    let c0 = match num.sound_speed {
        Some(c) => c,
        None => {
            // The expected speed comes from what moves: the release, not the ambient air
            // (all of it if there is no snow at all).
            let down = if gmag > 0.0 { g.map(|c| c / gmag) } else { [0.0; 3] };
            let release_only = ambient && fluid_phi.iter().any(|&p| p > 0.0);
            let phis = &fluid_phi;
            let moving = || (0..fluid_pos.len()).filter(move |&i| !release_only || phis[i] > 0.0);
            let (lo, hi) = moving().fold((f64::MAX, f64::MIN), |(lo, hi), i| {
                let z = -dot(fluid_pos[i], down);
                (lo.min(z), hi.max(z))
            });
            let height = if gmag > 0.0 && hi >= lo { hi - lo + dx } else { 0.0 };
            let v0 = moving().map(|i| norm(fluid_vel[i])).fold(0.0, f64::max);
            let vmax = (2.0 * gmag * height).sqrt().max(v0);
            if vmax <= 0.0 {
                return Err(Error::input(
                    "numerics.sound_speed: no gravity and no initial velocity, so it cannot be derived; set numerics.sound_speed in m/s",
                ));
            }
            num.sound_speed_factor * vmax
        }
    };

    let volume0 = 1.0 / kernel.lattice_sum(dx);
    let (phi_lo, phi_hi) = fluid_phi.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let mixture = match &scene.mixture {
        Some(m) => Some(MixtureParams::new(m, scene.output.core_phi, scene.output.cloud_phi, phi_hi).map_err(Error::input)?),
        None => None,
    };
    // The common Tait stiffness is set by the heaviest particle; the lightest then has the
    // largest sound speed, c0 sqrt(rho0 / rho_min), which sets the CFL step.
    let (rho0, rho_min, nu_max) = match &mixture {
        Some(m) => (m.density(phi_hi), m.density(phi_lo), m.max_kinematic_viscosity(phi_lo, phi_hi)),
        None => (scene.material.density, scene.material.density, scene.material.viscosity),
    };
    let c_max = if rho_min < rho0 { c0 * (rho0 / rho_min).sqrt() } else { c0 };
    let (up, floor) = up_and_floor(g, &d.min, &dmax);
    let fixed_dt = match num.formulation {
        Formulation::Powder => 0.0,
        Formulation::Thesis => num.time_step.unwrap_or(num.cfl * h / c_max),
    };
    let max_speed = num.max_speed.unwrap_or(c0);
    let params = Params {
        dx,
        kernel: num.kernel,
        h,
        formulation: num.formulation,
        fixed_dt,
        rho0,
        nu: scene.material.viscosity,
        mixture,
        nu_max,
        c_max,
        up,
        floor,
        alpha: num.artificial_viscosity,
        c0,
        gamma: num.eos_exponent,
        clamp_negative_pressure: num.clamp_negative_pressure,
        gravity: g,
        gravity_ramp: scene.gravity.ramp_time,
        cfl: num.cfl,
        max_speed,
        max_speed_scales: num.max_speed.is_none() && scene.mixture.is_some(),
        domain_min: d.min,
        domain_max: dmax,
        periodic: d.periodic,
        slip: scene.walls.slip,
        friction: scene.walls.friction,
        volume0,
        mass: rho0 * volume0,
        laplacian_factor: kernel.laplacian_lattice_factor(dx),
        gradient_factor: kernel.gradient_lattice_factor(dx),
        front_dir: normalize(scene.output.front_direction),
        grid,
        wall_layers,
    };
    let out = &scene.output;
    let diagnostics_every = out.diagnostics_every.unwrap_or(out.frame_every / 10.0);
    Ok(Resolved {
        fluid_particles: fluid_pos.len(),
        wall_particles: wall_pos.len(),
        end_time: out.end_time,
        frame_every: out.frame_every,
        diagnostics_every,
        scene: scene.clone(),
        params,
        fluid_pos,
        fluid_vel,
        fluid_phi,
        wall_pos,
    })
}

/// The domain axis most opposed to gravity, as a unit vector (+y without gravity), and the
/// height of the domain's floor along it.
fn up_and_floor(g: [f64; 3], dmin: &[f64; 3], dmax: &[f64; 3]) -> ([f64; 3], f64) {
    let a = (0..3).max_by(|&i, &j| g[i].abs().total_cmp(&g[j].abs()).then(j.cmp(&i))).unwrap_or(1);
    let a = if g[a] == 0.0 { 1 } else { a };
    let mut up = [0.0; 3];
    if g[a] > 0.0 {
        up[a] = -1.0;
        (up, -dmax[a])
    } else {
        up[a] = 1.0;
        (up, dmin[a])
    }
}

/// Total volume of the fluid blocks and release areas (overlaps counted twice; only used
/// to pick dx). A release holds its area on the slope times its thickness: the map area
/// over the surface normal's y component, taken at the middle of its bounding box.
fn fluid_volume(scene: &Scene) -> f64 {
    let blocks: f64 = scene.fluid.iter().map(|b| (0..3).map(|a| b.max[a] - b.min[a]).product::<f64>()).sum();
    let dem = scene.terrain.as_ref().and_then(|t| t.grid.as_ref());
    let releases: f64 = scene
        .release
        .iter()
        .filter_map(|r| {
            let rings = r.outline().ok()?;
            let (lo, hi) = super::release::bounds(&rings);
            let ny = dem.map_or(1.0, |d| d.normal_y(0.5 * (lo[0] + hi[0]), 0.5 * (lo[1] + hi[1])));
            Some(super::release::area(&rings) * r.thickness / ny)
        })
        .sum();
    blocks + releases
}

/// Wall particles on a lattice aligned with a plane: `layers` layers at depths
/// (k + 1/2) dx below it, kept inside the domain extended by the wall thickness. When the
/// plane contains a periodic axis, that axis is one lattice direction so the seam matches.
#[allow(clippy::too_many_arguments)]
fn plane_lattice(
    p0: [f64; 3],
    n: [f64; 3],
    dx: f64,
    layers: u32,
    dmin: &[f64; 3],
    dmax: &[f64; 3],
    periodic: &[bool; 3],
    thickness: f64,
    out: &mut Vec<[f64; 3]>,
) {
    let axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let periodic_in_plane = (0..3).find(|&a| periodic[a] && dot(axes[a], n).abs() < 1e-9);
    let t2 = match periodic_in_plane {
        Some(a) => axes[a],
        None => {
            let helper = if n[0].abs() < 0.9 { axes[0] } else { axes[1] };
            normalize(cross(n, helper))
        }
    };
    let t1 = normalize(cross(t2, n));
    let lo = [0, 1, 2].map(|a| if periodic[a] { dmin[a] } else { dmin[a] - thickness });
    let hi = [0, 1, 2].map(|a| if periodic[a] { dmax[a] } else { dmax[a] + thickness });
    // Range of in-plane coordinates covering the extended box.
    let mut s_range = (f64::MAX, f64::MIN);
    let mut u_range = (f64::MAX, f64::MIN);
    for c in 0..8 {
        let corner = [0, 1, 2].map(|a| if c >> a & 1 == 1 { hi[a] } else { lo[a] });
        let r = sub(corner, p0);
        let (s, u) = (dot(r, t1), dot(r, t2));
        s_range = (s_range.0.min(s), s_range.1.max(s));
        u_range = (u_range.0.min(u), u_range.1.max(u));
    }
    let i0 = (s_range.0 / dx).floor() as i64 - 1;
    let i1 = (s_range.1 / dx).ceil() as i64 + 1;
    let (j0, j1, u_of): (i64, i64, Box<dyn Fn(i64) -> f64>) = match periodic_in_plane {
        Some(a) => {
            let nz = ((dmax[a] - dmin[a]) / dx).round() as i64;
            let base = dmin[a] - dot(p0, axes[a]);
            (0, nz, Box::new(move |j| base + (j as f64 + 0.5) * dx))
        }
        None => (
            (u_range.0 / dx).floor() as i64 - 1,
            (u_range.1 / dx).ceil() as i64 + 1,
            Box::new(move |j| (j as f64 + 0.5) * dx),
        ),
    };
    for k in 0..layers {
        let depth = (k as f64 + 0.5) * dx;
        for j in j0..j1 {
            let u = u_of(j);
            for i in i0..i1 {
                let s = (i as f64 + 0.5) * dx;
                let x = [0, 1, 2].map(|a| p0[a] + s * t1[a] + u * t2[a] - depth * n[a]);
                if (0..3).all(|a| x[a] >= lo[a] && x[a] < hi[a]) {
                    out.push(x);
                }
            }
        }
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
