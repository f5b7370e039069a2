//! Placing the walls: the static boundary particles of the domain's box, of the inclined
//! planes and of the terrain.
//!
//! Each wall is `wall_layers` deep (a terrain's one layer more), so a fluid particle
//! touching it has a full kernel support of particles; walls are placed box first, then each plane, then the terrain,
//! and that order is the boundary particles' order in every log.

use super::Surfaces;
use super::lattice::Lattice;
use super::{cross, dot, normalize, sub};
use crate::scene::terrain::Ground;
use crate::scene::{Domain, Scene};

/// Every wall particle of the scene: the box, the planes, the terrain.
pub(super) fn place(scene: &Scene, lat: &Lattice, surfaces: &Surfaces) -> Vec<[f64; 3]> {
    let d = &scene.domain;
    let mut wall_pos = Vec::new();
    box_walls(d, lat, surfaces, &mut wall_pos);
    // Inclined planes: their own lattice, `wall_layers` deep below the plane.
    for (p0, n) in &surfaces.planes {
        plane_lattice(*p0, *n, d, lat, &mut wall_pos);
    }
    if let Some(dem) = &surfaces.terrain {
        terrain_walls(dem, d, lat, &mut wall_pos);
    }
    wall_pos
}

/// The range of lattice indices along axis `a` that walls may occupy: the interior on a
/// periodic axis (its seam needs no wall) and on the z axis of a 2-D scene (its one plane),
/// the interior and `wall_layers` beyond each face otherwise.
fn index_range(d: &Domain, lat: &Lattice, a: usize) -> (i64, i64) {
    let (n_axis, wall_layers) = (lat.n_axis, lat.wall_layers);
    if lat.walled(&d.periodic, a) { (-(wall_layers as i64), n_axis[a] as i64 + wall_layers as i64) } else { (0, n_axis[a] as i64) }
}

/// Box walls: lattice points outside the interior on a non-periodic axis, within the
/// wall thickness. Points deeper under an inclined plane than its wall, or under the
/// terrain than its wall, are dropped: no fluid particle comes near enough to see them.
fn box_walls(d: &Domain, lat: &Lattice, surfaces: &Surfaces, out: &mut Vec<[f64; 3]>) {
    let (n_axis, thickness) = (lat.n_axis, lat.thickness);
    let lattice = |a: usize, i: i64| lat.coord(&d.min, a, i);
    let (rx, ry, rz) = (index_range(d, lat, 0), index_range(d, lat, 1), index_range(d, lat, 2));
    for k in rz.0..rz.1 {
        for j in ry.0..ry.1 {
            for i in rx.0..rx.1 {
                let idx = [i, j, k];
                let outside = (0..3).any(|a| lat.walled(&d.periodic, a) && (idx[a] < 0 || idx[a] >= n_axis[a] as i64));
                if !outside {
                    continue;
                }
                let x = [lattice(0, i), lattice(1, j), lattice(2, k)];
                if surfaces.planes.iter().any(|pl| Surfaces::signed(x, pl) < -thickness)
                    || surfaces.above(x).is_some_and(|s| s < -lat.terrain_thickness)
                {
                    continue;
                }
                out.push(x);
            }
        }
    }
}

/// Wall particles on a lattice aligned with a plane through `p0` with unit normal `n`:
/// `wall_layers` layers at depths (k + 1/2) dx below it, kept inside the domain extended by
/// the wall thickness. When the plane contains a periodic axis, that axis is one lattice
/// direction so the seam matches.
fn plane_lattice(p0: [f64; 3], n: [f64; 3], d: &Domain, lat: &Lattice, out: &mut Vec<[f64; 3]>) {
    let (dx, layers, thickness) = (lat.dx, lat.wall_layers, lat.thickness);
    // The z axis of a 2-D scene is laid out as a periodic one of a single layer centred on
    // z = 0: the plane's lattice is then one row, its line in the x-y plane.
    let flat = lat.dims == 2;
    let dmin = if flat { [d.min[0], d.min[1], -0.5 * dx] } else { d.min };
    let dmax = if flat { [lat.dmax[0], lat.dmax[1], 0.5 * dx] } else { lat.dmax };
    let periodic = if flat { [d.periodic[0], d.periodic[1], true] } else { d.periodic };
    let (dmin, dmax, periodic) = (&dmin, &dmax, &periodic);
    let axes = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];
    let periodic_in_plane = if flat { Some(2) } else { (0..3).find(|&a| periodic[a] && dot(axes[a], n).abs() < 1e-9) };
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

/// Terrain walls: under each lattice column, wall particles from normal depth dx/2 down to
/// the terrain's wall thickness, spaced dx vertically (so their number density is 1/dx^3 at any
/// slope, as on the plane lattice; 1/dx^2 under a 2-D scene's profile, whose columns are
/// the lattice's x positions on the plane z = 0), kept inside the domain extended by the
/// wall thickness.
fn terrain_walls(dem: &Ground, d: &Domain, lat: &Lattice, out: &mut Vec<[f64; 3]>) {
    let (dx, dmax, thickness) = (lat.dx, lat.dmax, lat.thickness);
    let lattice = |a: usize, i: i64| lat.coord(&d.min, a, i);
    let (rx, rz) = (index_range(d, lat, 0), index_range(d, lat, 2));
    for k in rz.0..rz.1 {
        for i in rx.0..rx.1 {
            let (x, z) = (lattice(0, i), lattice(2, k));
            let (h, ny) = (dem.height(x, z), dem.normal_y(x, z));
            let mut y = h - 0.5 * dx / ny;
            while (h - y) * ny < lat.terrain_thickness {
                if y >= d.min[1] - thickness && y < dmax[1] + thickness {
                    out.push([x, y, z]);
                }
                y -= dx;
            }
        }
    }
}
