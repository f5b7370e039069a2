//! Number-density summation and the equation of state (`shaders/density.wgsl`).
//!
//! sigma_i = sum_j W_ij over fluid and wall neighbours (self included); the particle's
//! volume is 1/sigma_i and its density m_i sigma_i (Hu & Adams 2006), so pressure stays
//! continuous across density jumps. Pressure from the Tait equation.
//!
//! The neighbours found here are kept in `lists` for the force pass, and the volumes
//! 1/sigma_i in `volume`. `coords` and `wall_coords` are `pos` and `wall_pos` as x, y, z
//! arrays, for the search.

use super::neighbors::{CHUNK, CellIndex, Coords, NeighborLists, Search};
use crate::model::Params;
use rayon::prelude::*;

#[allow(clippy::too_many_arguments)]
pub fn density(
    params: &Params,
    pos: &[[f64; 3]],
    coords: &Coords,
    fluid_cells: &CellIndex,
    wall_pos: &[[f64; 3]],
    wall_coords: &Coords,
    wall_cells: &CellIndex,
    sigma: &mut [f64],
    volume: &mut [f64],
    rho: &mut [f64],
    p: &mut [f64],
    lists: &mut NeighborLists,
) {
    let kernel = params.kernel();
    let tait = params.tait();
    let search = Search::new(params);
    lists.resize(pos.len());
    let chunks = (
        sigma.par_chunks_mut(CHUNK),
        volume.par_chunks_mut(CHUNK),
        rho.par_chunks_mut(CHUNK),
        p.par_chunks_mut(CHUNK),
        lists.chunks.par_iter_mut(),
    );
    chunks.into_par_iter().enumerate().for_each(|(c, (sigma, volume, rho, p, list))| {
        list.fluid.clear();
        list.wall.clear();
        for k in 0..sigma.len() {
            let xi = pos[c * CHUNK + k];
            search.find_neighbors(fluid_cells, pos, coords, xi, &mut list.fluid);
            search.find_neighbors(wall_cells, wall_pos, wall_coords, xi, &mut list.wall);
            let mut sum = 0.0;
            for pairs in [&mut list.fluid, &mut list.wall] {
                for n in pairs.range(k) {
                    let r = pairs.r[n];
                    sum += kernel.w(r);
                    pairs.dw[n] = kernel.dw_dr(r); // for the force pass
                }
            }
            sigma[k] = sum;
            volume[k] = 1.0 / sum;
            rho[k] = params.mass * sum;
            p[k] = tait.pressure(rho[k]);
        }
    });
}
