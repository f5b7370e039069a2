//! Fick mixing of the mixture density, D rho/Dt = kappa lap(rho) (`shaders/fick_mixing.wgsl`).
//!
//! rho = rho- + phi (rho+ - rho-) is affine in phi, so the pass evolves phi:
//! d phi_i/dt = 2 kappa / (V0 f_L) sum_j V_i V_j (phi_i - phi_j) (x_ij . grad W_ij)/(r^2 + 0.01 h^2),
//! the first-derivative Laplacian of Brookshaw (1985) / Cleary & Monaghan (1999), with f_L
//! the rest-lattice factor that makes it exact for quadratic fields (V_i = V_j = V0 there).
//! The pair term is antisymmetric in i and j, so sum_i V0 rho_i, the total mass, changes
//! only by rounding. Walls exchange nothing: the zero-flux (Neumann) condition.

use super::neighbors::{CHUNK, NeighborLists};
use crate::model::Params;
use rayon::prelude::*;

/// d phi/dt of every fluid particle (sorted order).
pub fn fick_mixing(params: &Params, volume: &[f64], phi: &[f64], lists: &NeighborLists, dphi: &mut [f64]) {
    let kappa = params.kappa();
    let eta2 = 0.01 * params.h * params.h;
    let coef = 2.0 * kappa / (params.volume0 * params.laplacian_factor);
    dphi.par_chunks_mut(CHUNK).zip(&lists.chunks).enumerate().for_each(|(c, (out, list))| {
        for (k, o) in out.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let fl = &list.fluid;
            let mut s = 0.0;
            for n in fl.range(k) {
                let j = fl.j[n] as usize;
                let r = fl.r[n];
                s += volume[j] * (phi[i] - phi[j]) * (r * fl.dw[n]) / (r * r + eta2);
            }
            *o = coef * volume[i] * s;
        }
    });
}
