//! Accelerations of fluid particles (`shaders/forces.wgsl`):
//!
//! - pressure (`numerics.pressure_force`), f_G the rest-lattice factor that makes the
//!   gradient exact for linear fields:
//!   - adami, interface-robust form (Hu & Adams 2006; Adami et al. 2012):
//!     m_i a_i = -sum_j (V_i^2 + V_j^2) p~_ij dW/dr e_ij / f_G, p~_ij = (rho_j p_i + rho_i p_j)/(rho_i + rho_j);
//!   - conservative, the variational form m_i a_i = -sum_j (p_i V_i^2 + p_j V_j^2) dW/dr e_ij / f_G:
//!     with V = 1/sigma, minus the gradient of sum_i m_i int p/rho^2 drho, so the pressure
//!     force does exactly the work the elastic energy gives up;
//! - laminar viscosity, Morris et al. (1997) first-derivative form:
//!   m_i a_i = sum_j V_i V_j (mu_i + mu_j) (x_ij . grad W)/(r^2 + 0.01 h^2) v_ij / f_L,
//!   f_L the rest-lattice factor that makes the operator exact for quadratic fields, mu the
//!   particle's own (mixture) viscosity; a wall takes the viscosity of the fluid particle;
//! - optional artificial viscosity (Monaghan 1992), alpha c0 h, on approaching pairs;
//! - optional Riemann dissipation (Zhang, Hu & Adams 2017), [`riemann_pair`], on
//!   approaching pairs, walls included (at their own zero velocity, whatever the slip, each
//!   wall pair taken along the walls' normal, [`wall_normal`]: sliding along a wall is not
//!   approaching it);
//! - gravity, or with `numerics.reference_pressure = "ambient"` the buoyant weight
//!   (m - rho- V) g, the pressures then measured from the ambient's hydrostatic pressure
//!   ([`Params::reference_pressure`]);
//! - with `numerics.shifting`, the delta-plus shift direction over the same pairs
//!   ([`super::shifting`]).
//!
//! Walls take part with their pressure and volume (`wall_pressure`: Adami's extrapolated
//! pressure with the rest volume, or their own summation density's); in the viscous terms
//! with their ghost velocity (no-slip) or not at all (free-slip).

use super::neighbors::{CHUNK, ListChunk, NeighborLists, Search};
use super::shifting::{ShiftSums, shifting_direction, shifting_pair};
use crate::model::Params;
use crate::model::{PressureForce, Slip};
use rayon::prelude::*;

/// Fluid state the force pass reads (sorted order).
pub struct FluidView<'a> {
    pub pos: &'a [[f64; 3]],
    pub vel: &'a [[f64; 3]],
    /// V_i = 1/sigma_i (m_i/rho_i with a carried density).
    pub volume: &'a [f64],
    /// sigma_i = sum_j W_ij, the number density (shifting reads the kernel's completeness
    /// from it, whichever density the pressure follows).
    pub sigma: &'a [f64],
    pub rho: &'a [f64],
    pub p: &'a [f64],
    /// Snow volume fraction (mass and viscosity of a mixture particle).
    pub phi: &'a [f64],
}

/// Wall state the force pass reads.
pub struct WallView<'a> {
    pub pos: &'a [[f64; 3]],
    pub vel: &'a [[f64; 3]],
    pub rho: &'a [f64],
    pub p: &'a [f64],
    /// V_w: the rest volume for extrapolated walls, 1/sigma_w for summation walls.
    pub volume: &'a [f64],
}

/// The pressure term of one pair's contribution to m_i a_i, with e the unit vector from j
/// to i, the sides' (volume, density, pressure) and `unlike` = [`Params::unlikeness`] of
/// their materials. With per-phase stiffness a pair of unlike particles meets at the
/// impedance-weighted pressure p~_ij = (rho_j p_i + rho_i p_j)/(rho_i + rho_j) (Z = rho c0
/// on both sides; Rezavand, Zhang & Hu 2020): in the conservative form each side's
/// pressure moves toward p~_ij by the weight `unlike`, so like particles keep the
/// variational pair exactly and water next to air feels the air's pressure, not its own
/// noise times the density ratio. (The adami form is already density-weighted.)
#[inline]
pub(super) fn pressure_pair(params: &Params, dw: f64, e: [f64; 3], (vi, rho_i, p_i): (f64, f64, f64), (vj, rho_j, p_j): (f64, f64, f64), unlike: f64) -> [f64; 3] {
    let p_ij = (rho_j * p_i + rho_i * p_j) / (rho_i + rho_j);
    let fp = match params.pressure_force {
        PressureForce::Conservative => {
            let (pi, pj) = if unlike > 0.0 { (p_i + unlike * (p_ij - p_i), p_j + unlike * (p_ij - p_j)) } else { (p_i, p_j) };
            -(vi * vi * pi + vj * vj * pj) * dw / params.gradient_factor
        }
        PressureForce::Adami => -(vi * vi + vj * vj) * p_ij * dw / params.gradient_factor,
    };
    e.map(|c| fp * c)
}

/// The low-dissipation Riemann solver's dissipative pressure for one pair, as a force on i
/// (`shaders/forces.wgsl`, `riemann_pair`): with u the approach speed along the pair
/// (v_j - v_i) . e, e the unit vector from j to i, Z = rho c each side's acoustic impedance
/// and c the particles' sound speeds, p_d = Z_i Z_j / (Z_i + Z_j) min(3 u / c_ij, 1) u for
/// u > 0 (Zhang, Hu & Adams 2017, their beta limiter; c_ij the mean sound speed), 0 for
/// separating pairs, acting as a pressure: m_i a_i = -(V_i^2 + V_j^2) p_d dW/dr e. It only
/// resists approach, so it removes kinetic energy and never adds any; it is of order
/// rho u^2 at low pair Mach numbers, so slow shear keeps its Reynolds number. For a wall
/// pair e is the pair's direction projected on the walls' normal (not a unit vector).
#[inline]
pub(super) fn riemann_pair(dw: f64, e: [f64; 3], v_ij: [f64; 3], (vi, rho_i, c_i): (f64, f64, f64), (vj, rho_j, c_j): (f64, f64, f64)) -> [f64; 3] {
    let u = -(v_ij[0] * e[0] + v_ij[1] * e[1] + v_ij[2] * e[2]);
    if u <= 0.0 {
        return [0.0; 3];
    }
    let (zi, zj) = (rho_i * c_i, rho_j * c_j);
    let beta = (3.0 * u / (0.5 * (c_i + c_j))).min(1.0);
    let pd = zi * zj / (zi + zj) * beta * u;
    let f = -(vi * vi + vj * vj) * pd * dw;
    e.map(|c| f * c)
}

/// The laminar viscosity's pair weight: the pair adds it times v_i - v_j to m_i a_i, with
/// the sides' (volume, viscosity), mu already divided by the rest-lattice factor of the
/// Laplacian (Morris et al. 1997, module doc).
#[inline]
fn laminar_pair(params: &Params, dw: f64, r: f64, (vi, mu_i): (f64, f64), (vj, mu_j): (f64, f64)) -> f64 {
    let denom = r * r + 0.01 * params.h * params.h;
    vi * vj * (mu_i + mu_j) * (r * dw) / denom
}

/// Contribution of one pair to m_i a_i (without gravity).
#[allow(clippy::too_many_arguments)]
#[inline]
fn pair_force(
    params: &Params,
    dw: f64,
    d: [f64; 3],
    r: f64,
    (vi, rho_i, p_i, v_i, mu_i): (f64, f64, f64, [f64; 3], f64),
    (vj, rho_j, p_j, v_j, mu_j): (f64, f64, f64, [f64; 3], f64),
    (pressure, viscous): (bool, bool),
    unlike: f64,
) -> [f64; 3] {
    if r <= 0.0 {
        return [0.0; 3];
    }
    let e = d.map(|c| c / r);
    let mut f = if pressure { pressure_pair(params, dw, e, (vi, rho_i, p_i), (vj, rho_j, p_j), unlike) } else { [0.0; 3] };
    if viscous {
        let v = [v_i[0] - v_j[0], v_i[1] - v_j[1], v_i[2] - v_j[2]];
        let lam = laminar_pair(params, dw, r, (vi, mu_i), (vj, mu_j));
        for a in 0..3 {
            f[a] += lam * v[a];
        }
        // Artificial: only for approaching pairs.
        let vx = v[0] * d[0] + v[1] * d[1] + v[2] * d[2];
        if params.alpha > 0.0 && vx < 0.0 {
            let mu_ij = params.h * vx / (r * r + 0.01 * params.h * params.h);
            let rho_bar = 0.5 * (rho_i + rho_j);
            let pi_ij = -params.alpha * params.c0 * mu_ij / rho_bar;
            let (mi, mj) = (rho_i * vi, rho_j * vj);
            let fa = -mi * mj * pi_ij * dw;
            for a in 0..3 {
                f[a] += fa * e[a];
            }
        }
    }
    f
}

/// `lists`: the neighbours `density` found at the same positions (with r and dW/dr), visited
/// in the same order. `shift`: with `numerics.shifting`, one entry per particle for its
/// shift direction and velocity correction ([`super::shifting`]), else empty.
pub fn forces(params: &Params, fluid: &FluidView, wall: &WallView, lists: &NeighborLists, acc: &mut [[f64; 3]], shift: &mut [([f64; 3], [f64; 3])]) {
    if shift.is_empty() {
        acc.par_chunks_mut(CHUNK).zip(&lists.chunks).enumerate().for_each(|(c, (acc, list))| {
            forces_chunk(params, fluid, wall, c * CHUNK, list, acc, None)
        });
    } else {
        let chunks = acc.par_chunks_mut(CHUNK).zip(shift.par_chunks_mut(CHUNK)).zip(&lists.chunks);
        chunks.enumerate().for_each(|(c, ((acc, shift), list))| {
            forces_chunk(params, fluid, wall, c * CHUNK, list, acc, Some(shift))
        });
    }
}

/// The unit normal of the walls around fluid particle k of a chunk (at `xi`), pointing
/// into the fluid: unit(sum_w -dW/dr e_iw), a geometric normal independent of the
/// pressures (as in [`super::basal_friction`]); zero without wall neighbours (in a corner,
/// the bisector).
fn wall_normal(search: &Search, xi: [f64; 3], wall: &WallView, wl: &super::neighbors::Pairs, k: usize) -> [f64; 3] {
    let mut normal = [0.0; 3];
    for n in wl.range(k).filter(|&n| wl.r[n] > 0.0) {
        let d = search.separation(xi, wall.pos[wl.j[n] as usize]);
        for a in 0..3 {
            normal[a] -= wl.dw[n] * d[a] / wl.r[n];
        }
    }
    let len = dot(normal, normal).sqrt();
    if len > 0.0 { normal.map(|c| c / len) } else { normal }
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The accelerations (and shift directions) of the particles `first..` of one chunk.
fn forces_chunk(
    params: &Params,
    fluid: &FluidView,
    wall: &WallView,
    first: usize,
    list: &ListChunk,
    acc: &mut [[f64; 3]],
    mut shift: Option<&mut [([f64; 3], [f64; 3])]>,
) {
    let search = Search::new(params);
    let wall_viscous = params.slip == Slip::NoSlip;
    // The divergence-free formulation's pressure is its solves' (`super::dfsph`): this
    // pass gives every other force. Its walls then act only through the viscous term
    // (no-slip) or the shift; otherwise the wall pairs are not walked at all.
    let pressure = params.dfsph.is_none();
    let walls_act = pressure || wall_viscous || params.riemann || shift.is_some();
    if !pressure && !walls_act && params.alpha == 0.0 && params.mixture.is_none() {
        return laminar_chunk(params, fluid, first, list, acc);
    }
    let kernel = params.kernel();
    let w_dx = kernel.w(params.dx);
    let completeness = |k: usize| params.particle_mass(fluid.phi[k]) * fluid.sigma[k] / params.rest_density(fluid.phi[k]);
    for (k, ai) in acc.iter_mut().enumerate() {
        let i = first + k;
        let xi = fluid.pos[i];
        let mu = |k: usize| params.viscosity(fluid.phi[k]) / params.laplacian_factor;
        let mu_i = mu(i);
        let me = (fluid.volume[i], fluid.rho[i], fluid.p[i] - params.reference_pressure(params.gravity, xi), fluid.vel[i], mu_i);
        let mut f = [0.0; 3];
        let (fl, wl) = (&list.fluid, &list.wall);
        let c_i = params.sound_speed(fluid.phi[i]);
        let mut sums = shift.as_ref().map(|_| ShiftSums::new(completeness(i)));
        for n in fl.range(k) {
            let j = fl.j[n] as usize;
            let d = search.separation(xi, fluid.pos[j]);
            let p_j = fluid.p[j] - params.reference_pressure(params.gravity, fluid.pos[j]);
            let other = (fluid.volume[j], fluid.rho[j], p_j, fluid.vel[j], mu(j));
            let unlike = params.unlikeness(fluid.phi[i], fluid.phi[j]);
            let mut fij = pair_force(params, fl.dw[n], d, fl.r[n], me, other, (pressure, true), unlike);
            if params.riemann && fl.r[n] > 0.0 {
                let e = d.map(|c| c / fl.r[n]);
                let v_ij = [0, 1, 2].map(|a| fluid.vel[i][a] - fluid.vel[j][a]);
                let c_j = params.sound_speed(fluid.phi[j]);
                let fr = riemann_pair(fl.dw[n], e, v_ij, (me.0, me.1, c_i), (other.0, other.1, c_j));
                fij = [0, 1, 2].map(|a| fij[a] + fr[a]);
            }
            if let Some(sums) = sums.as_mut().filter(|_| fl.r[n] > 0.0) {
                let e = d.map(|c| c / fl.r[n]);
                let dv = [0, 1, 2].map(|a| fluid.vel[j][a] - fluid.vel[i][a]);
                shifting_pair(sums, kernel.w(fl.r[n]) / w_dx, other.0, fl.dw[n], e, Some((completeness(j), dv)));
            }
            for a in 0..3 {
                f[a] += fij[a];
            }
        }
        let normal = if params.riemann { wall_normal(&search, xi, wall, wl, k) } else { [0.0; 3] };
        for n in wl.range(k).filter(|_| walls_act) {
            let w = wl.j[n] as usize;
            let d = search.separation(xi, wall.pos[w]);
            let p_w = wall.p[w] - params.reference_pressure(params.gravity, wall.pos[w]);
            let other = (wall.volume[w], wall.rho[w], p_w, wall.vel[w], mu_i);
            // A wall carries the law of the fluid next to it.
            let mut fiw = pair_force(params, wl.dw[n], d, wl.r[n], me, other, (pressure, wall_viscous), 0.0);
            if params.riemann && wl.r[n] > 0.0 {
                // The wall stands still; it takes the fluid particle's sound speed. The pair
                // acts along the walls' normal, e_n = (e . n) n: the approach it resists is
                // the normal one, -(v . e_n), and its force along e_n does the work
                // -K p_d u <= 0, so it only dissipates.
                let e = d.map(|c| c / wl.r[n]);
                let e_n = normal.map(|c| c * dot(e, normal));
                let fr = riemann_pair(wl.dw[n], e_n, fluid.vel[i], (me.0, me.1, c_i), (other.0, other.1, c_i));
                fiw = [0, 1, 2].map(|a| fiw[a] + fr[a]);
            }
            if let Some(sums) = sums.as_mut().filter(|_| wl.r[n] > 0.0) {
                let e = d.map(|c| c / wl.r[n]);
                shifting_pair(sums, kernel.w(wl.r[n]) / w_dx, other.0, wl.dw[n], e, None);
            }
            for a in 0..3 {
                f[a] += fiw[a];
            }
        }
        let m = params.particle_mass(fluid.phi[i]);
        let weight = params.buoyant_share(fluid.volume[i], m);
        *ai = [0, 1, 2].map(|a| f[a] / m + params.gravity[a] * weight);
        if let (Some(shift), Some(sums)) = (shift.as_deref_mut(), sums) {
            shift[k] = shifting_direction(&sums, completeness(i), params.gradient_factor);
        }
    }
}

/// [`forces_chunk`] when the pairs carry only the laminar viscosity between the particles
/// of one fluid (the divergence-free formulation with free-slip walls): the same sums in
/// the same order, so the same bits, without the separations and the terms that are zero.
/// Measured on the 3-D closed box from t = 0.2 s (`--profile 6`, two alternated runs,
/// docs/performance.md): the force pass 14.3-15.4 ms per step through [`forces_chunk`],
/// 4.3-4.6 ms here, the same diagnostics and frames bit for bit.
fn laminar_chunk(params: &Params, fluid: &FluidView, first: usize, list: &ListChunk, acc: &mut [[f64; 3]]) {
    let mu = params.viscosity(1.0) / params.laplacian_factor;
    let fl = &list.fluid;
    for (k, ai) in acc.iter_mut().enumerate() {
        let i = first + k;
        let (vi, v_i) = (fluid.volume[i], fluid.vel[i]);
        let mut f = [0.0; 3];
        for n in fl.range(k).filter(|&n| fl.r[n] > 0.0) {
            let j = fl.j[n] as usize;
            let lam = laminar_pair(params, fl.dw[n], fl.r[n], (vi, mu), (fluid.volume[j], mu));
            let v_j = fluid.vel[j];
            for a in 0..3 {
                f[a] += lam * (v_i[a] - v_j[a]);
            }
        }
        let m = params.mass;
        let weight = params.buoyant_share(vi, m);
        *ai = [0, 1, 2].map(|a| f[a] / m + params.gravity[a] * weight);
    }
}
