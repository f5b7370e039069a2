//! The continuity equation for a carried density (`numerics.density = "continuity"`,
//! `shaders/continuity.wgsl`):
//!
//! d rho_i/dt = sum_j m_j (v_i - v_j) . grad W_ij / f_G
//!            + sum_w rho_i V_w v_i . grad W_iw / f_G
//!            + delta h c0 sum_j 2 (rho_ji - rho_ji^H) (x_j - x_i) . grad W_ij / |x_ij|^2 V_j
//!
//! over the neighbours `density` found. The first sum is the divergence of the velocity
//! (f_G the rest lattice's gradient factor, as in the pressure force, so a uniform
//! compression reads exactly); walls stand still and lend their rest volume. The last is
//! Molteni & Colagrossi's (2009) density diffusion, which keeps the carried density
//! smooth (without it the field decouples particle by particle and the run diverges), on
//! the dynamic part of the density difference only: rho_ji^H is the hydrostatic
//! difference, left alone so a tank at rest is not diffused out of its stratification
//! (Fourtakas, Dominguez, Vacondio & Rogers 2019). It is taken at the pair's mean density
//! rho_ij: dp = rho_ij g . (x_i - x_j) and drho = dp / c^2 with the Tait law's
//! c^2 = c0^2 (rho_ij/rho0)^(gamma - 1), so rho_ji^H = rho0 g . x_ij / c0^2
//! (rho_ij/rho0)^(2 - gamma). The linear rho0 g . x_ij / c0^2 alone left a tank at H/20
//! gaining 1.5e-3 M g H of energy in 10 s (the residual flux of the Tait law's curvature);
//! at the pair's density 7.9e-4.

use super::forces::FluidView;
use super::neighbors::{CHUNK, NeighborLists, Search};
use crate::model::Params;
use rayon::prelude::*;

/// The rate of change of each fluid particle's carried density (sorted order) into `drho`.
/// A shifted particle keeps its density (the shift is a fraction of a spacing per step and
/// the diffusion smooths what it leaves; carrying it by grad rho . dr changed the
/// Taylor-Green vortex's largest speed by nothing measurable).
pub fn continuity(params: &Params, fluid: &FluidView, (wall_pos, wall_volume): (&[[f64; 3]], &[f64]), lists: &NeighborLists, drho: &mut [f64]) {
    drho.par_chunks_mut(CHUNK).zip(&lists.chunks).enumerate().for_each(|(c, (drho, list))| {
        let search = Search::new(params);
        let first = c * CHUNK;
        let diffusion = params.density_diffusion * params.h * params.c0;
        let hydrostatic = params.rho0 / (params.c0 * params.c0);
        for (k, out) in drho.iter_mut().enumerate() {
            let i = first + k;
            let (xi, vi, rho_i) = (fluid.pos[i], fluid.vel[i], fluid.rho[i]);
            let (mut divergence, mut diffused) = (0.0, 0.0);
            let fl = &list.fluid;
            for n in fl.range(k).filter(|&n| fl.r[n] > 0.0) {
                let j = fl.j[n] as usize;
                let d = search.separation(xi, fluid.pos[j]);
                let (r, dw) = (fl.r[n], fl.dw[n]);
                let vij = [vi[0] - fluid.vel[j][0], vi[1] - fluid.vel[j][1], vi[2] - fluid.vel[j][2]];
                let m_j = fluid.rho[j] * fluid.volume[j];
                divergence += m_j * dw * (vij[0] * d[0] + vij[1] * d[1] + vij[2] * d[2]) / r;
                let g_d = params.gravity[0] * d[0] + params.gravity[1] * d[1] + params.gravity[2] * d[2];
                // The hydrostatic difference at the pair's own density: dp = rho g dz, and
                // drho = dp / c^2 with the Tait law's c^2 = c0^2 (rho/rho0)^(gamma - 1).
                let rho_ij = 0.5 * (rho_i + fluid.rho[j]) / params.rho0;
                let dynamic = (fluid.rho[j] - rho_i) + hydrostatic * g_d * rho_ij.powf(2.0 - params.gamma);
                // (x_j - x_i) . grad W_ij / |x_ij|^2 = -dW/dr / r.
                diffused -= 2.0 * dynamic * dw / r * fluid.volume[j];
            }
            let wl = &list.wall;
            for n in wl.range(k).filter(|&n| wl.r[n] > 0.0) {
                let w = wl.j[n] as usize;
                let d = search.separation(xi, wall_pos[w]);
                divergence += rho_i * wall_volume[w] * wl.dw[n] * (vi[0] * d[0] + vi[1] * d[1] + vi[2] * d[2]) / wl.r[n];
            }
            *out = divergence / params.gradient_factor + diffusion * diffused;
        }
    });
}
