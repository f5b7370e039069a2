//! Number-density summation and the equation of state (`shaders/density.wgsl`).
//!
//! sigma_i = sum_j W_ij over fluid and wall neighbours (self included); the particle's
//! volume is 1/sigma_i and its density m_i sigma_i (Hu & Adams 2006), so pressure stays
//! continuous across density jumps. Pressure from the Tait equation.

use super::neighbors::{CellTable, for_each_neighbor};
use crate::model::Params;
use rayon::prelude::*;

#[allow(clippy::too_many_arguments)]
pub fn density(
    params: &Params,
    pos: &[[f64; 3]],
    fluid_cells: &CellTable,
    wall_pos: &[[f64; 3]],
    wall_cells: &CellTable,
    sigma: &mut [f64],
    rho: &mut [f64],
    p: &mut [f64],
) {
    let kernel = params.kernel();
    let tait = params.tait();
    (sigma, rho, p).into_par_iter().enumerate().for_each(|(i, (s, r, pr))| {
        let mut sum = 0.0;
        for_each_neighbor(params, fluid_cells, pos, pos[i], |_, _, d| sum += kernel.w(d));
        for_each_neighbor(params, wall_cells, wall_pos, pos[i], |_, _, d| sum += kernel.w(d));
        *s = sum;
        *r = params.mass * sum;
        *pr = tait.pressure(*r);
    });
}
