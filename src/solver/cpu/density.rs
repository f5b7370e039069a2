//! Number-density summation and the equation of state (`shaders/density.wgsl`).
//!
//! sigma_i = sum_j W_ij over fluid and wall neighbours (self included); the particle's
//! volume is 1/sigma_i and its density m_i sigma_i (Hu & Adams 2006), so pressure stays
//! continuous across density jumps. Pressure from the Tait equation.
//!
//! The neighbours found here are kept in `lists` for the force pass.

use super::neighbors::{CHUNK, CellIndex, NeighborLists, Search};
use crate::model::Params;
use rayon::prelude::*;

#[allow(clippy::too_many_arguments)]
pub fn density(
    params: &Params,
    pos: &[[f64; 3]],
    fluid_cells: &CellIndex,
    wall_pos: &[[f64; 3]],
    wall_cells: &CellIndex,
    sigma: &mut [f64],
    rho: &mut [f64],
    p: &mut [f64],
    lists: &mut NeighborLists,
) {
    let kernel = params.kernel();
    let tait = params.tait();
    let search = Search::new(params);
    lists.resize(pos.len());
    let chunks = (sigma.par_chunks_mut(CHUNK), rho.par_chunks_mut(CHUNK), p.par_chunks_mut(CHUNK), lists.chunks.par_iter_mut());
    chunks.into_par_iter().enumerate().for_each(|(c, (sigma, rho, p, list))| {
        list.clear();
        for k in 0..sigma.len() {
            let xi = pos[c * CHUNK + k];
            let mut sum = 0.0;
            search.for_each_neighbor(fluid_cells, pos, xi, |j, _, r| {
                sum += kernel.w(r);
                list.push_fluid(j);
            });
            search.for_each_neighbor(wall_cells, wall_pos, xi, |w, _, r| {
                sum += kernel.w(r);
                list.push_wall(w);
            });
            list.end_particle();
            sigma[k] = sum;
            rho[k] = params.mass * sum;
            p[k] = tait.pressure(rho[k]);
        }
    });
}
