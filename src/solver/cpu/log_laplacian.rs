//! The pressure correction of the Dutykh et al. (2011) momentum equation (seed section
//! 3.3.3.3): pi = p + c lap(log rho), moved to the right-hand side as -c grad lap(log rho),
//! c = 2 kappa mu0 (4 nu_bar mu0 at kappa = 2 nu_bar). Two passes, because the gradient needs
//! the Laplacian at every neighbour first:
//!
//! - `log_laplacian` (`shaders/log_laplacian.wgsl`):
//!   alpha_i = 2 sum_j V_j (log rho_i - log rho_j) (x_ij . grad W_ij)/(r^2 + 0.01 h^2) / f_L;
//! - `log_laplacian_force` (`shaders/log_laplacian_force.wgsl`):
//!   a_i += -(c / rho_i) sum_j V_j (alpha_j - alpha_i) grad W_ij / f_G.
//!
//! rho is the material density rho(phi). Walls are left out of both sums (the zero-flux
//! condition of the mixing, under which lap(log rho) has no wall contribution).

use super::forces::FluidView;
use super::neighbors::{CHUNK, NeighborLists, Search};
use crate::model::Params;
use rayon::prelude::*;

/// alpha = lap(log rho) of every fluid particle.
pub fn log_laplacian(params: &Params, fluid: &FluidView, lists: &NeighborLists, alpha: &mut [f64]) {
    let eta2 = 0.01 * params.h * params.h;
    let coef = 2.0 / params.laplacian_factor;
    // log rho once per particle, not once per pair.
    let log_rho: Vec<f64> = fluid.phi.par_iter().map(|&phi| params.rest_density(phi).ln()).collect();
    alpha.par_chunks_mut(CHUNK).zip(&lists.chunks).enumerate().for_each(|(c, (out, list))| {
        for (k, o) in out.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let li = log_rho[i];
            let fl = &list.fluid;
            let mut s = 0.0;
            for n in fl.range(k) {
                let j = fl.j[n] as usize;
                let r = fl.r[n];
                s += fluid.volume[j] * (li - log_rho[j]) * (r * fl.dw[n]) / (r * r + eta2);
            }
            *o = coef * s;
        }
    });
}

/// Adds -(c / rho_i) grad(alpha)_i to `acc`.
pub fn log_laplacian_force(params: &Params, fluid: &FluidView, alpha: &[f64], lists: &NeighborLists, acc: &mut [[f64; 3]]) {
    let search = Search::new(params);
    let c_ll = params.mixture.as_ref().map_or(0.0, |m| m.log_laplacian_coef);
    acc.par_chunks_mut(CHUNK).zip(&lists.chunks).enumerate().for_each(|(c, (acc, list))| {
        for (k, a) in acc.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let xi = fluid.pos[i];
            let fl = &list.fluid;
            let mut g = [0.0; 3];
            for n in fl.range(k) {
                let j = fl.j[n] as usize;
                let r = fl.r[n];
                if r <= 0.0 {
                    continue;
                }
                let d = search.separation(xi, fluid.pos[j]);
                let s = fluid.volume[j] * (alpha[j] - alpha[i]) * fl.dw[n] / r;
                for x in 0..3 {
                    g[x] += s * d[x];
                }
            }
            let s = -c_ll / (params.rest_density(fluid.phi[i]) * params.gradient_factor);
            for x in 0..3 {
                a[x] += s * g[x];
            }
        }
    });
}
