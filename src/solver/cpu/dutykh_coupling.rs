//! The velocity-gradient/density-gradient coupling of the Dutykh et al. (2011) momentum
//! equation (seed section 3.3.3.3; `shaders/dutykh_coupling.wgsl`):
//! rho Dv/Dt + kappa ((grad v)^T grad rho - (grad v) grad rho) = ...
//! With (grad v)_ab = d v_a / d x_b, (grad v)^T g - (grad v) g = g x curl(v), so the pass adds
//! a_i = -(kappa / rho_i) grad(rho)_i x curl(v)_i.
//!
//! Both gradients in difference form, which vanishes for a uniform field even where the
//! kernel support is truncated at a free surface:
//! grad(rho)_i = sum_j V_j (rho_j - rho_i) grad W_ij / f_G,
//! curl(v)_i = sum_j V_j grad W_ij x (v_j - v_i) / f_G,
//! with rho the material density rho(phi). Walls take part with their extrapolated phi
//! (zero normal gradient) and, at a no-slip wall, with their ghost velocity (the wall shear).

use super::forces::{FluidView, WallView};
use super::neighbors::{CHUNK, NeighborLists, Search};
use crate::model::Params;
use crate::model::Slip;
use rayon::prelude::*;

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// grad(rho) and curl(v) of particle i (sorted index `i`, chunk-local index `k`).
pub fn gradients(
    params: &Params,
    fluid: &FluidView,
    wall: &WallView,
    wall_phi: &[f64],
    list: &super::neighbors::ListChunk,
    i: usize,
    k: usize,
) -> ([f64; 3], [f64; 3]) {
    let search = Search::new(params);
    let xi = fluid.pos[i];
    let vi = fluid.vel[i];
    let rho_i = params.rest_density(fluid.phi[i]);
    let (mut g, mut w) = ([0.0; 3], [0.0; 3]);
    let mut add = |d: [f64; 3], r: f64, dw: f64, vol: f64, rho_j: f64, vj: Option<[f64; 3]>| {
        if r <= 0.0 {
            return;
        }
        let gw = d.map(|c| vol * dw * c / r);
        for a in 0..3 {
            g[a] += (rho_j - rho_i) * gw[a];
        }
        if let Some(vj) = vj {
            let c = cross(gw, [vj[0] - vi[0], vj[1] - vi[1], vj[2] - vi[2]]);
            for a in 0..3 {
                w[a] += c[a];
            }
        }
    };
    let fl = &list.fluid;
    for n in fl.range(k) {
        let j = fl.j[n] as usize;
        let d = search.separation(xi, fluid.pos[j]);
        add(d, fl.r[n], fl.dw[n], fluid.volume[j], params.rest_density(fluid.phi[j]), Some(fluid.vel[j]));
    }
    let no_slip = params.slip == Slip::NoSlip;
    let wl = &list.wall;
    for n in wl.range(k) {
        let q = wl.j[n] as usize;
        let d = search.separation(xi, wall.pos[q]);
        let v = no_slip.then_some(wall.vel[q]);
        add(d, wl.r[n], wl.dw[n], params.volume0, params.rest_density(wall_phi[q]), v);
    }
    let f = params.gradient_factor;
    (g.map(|c| c / f), w.map(|c| c / f))
}

/// Adds the coupling acceleration to `acc`.
pub fn dutykh_coupling(
    params: &Params,
    fluid: &FluidView,
    wall: &WallView,
    wall_phi: &[f64],
    lists: &NeighborLists,
    acc: &mut [[f64; 3]],
) {
    let coef = params.mixture.as_ref().map_or(0.0, |m| m.coupling_coef);
    acc.par_chunks_mut(CHUNK).zip(&lists.chunks).enumerate().for_each(|(c, (acc, list))| {
        for (k, a) in acc.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let (g, w) = gradients(params, fluid, wall, wall_phi, list, i, k);
            let s = -coef / params.rest_density(fluid.phi[i]);
            let t = cross(g, w);
            for x in 0..3 {
                a[x] += s * t[x];
            }
        }
    });
}
