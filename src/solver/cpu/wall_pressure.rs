//! Wall particle pressure, volume and velocity from the fluid (`shaders/wall_pressure.wgsl`),
//! for static walls, in one of two ways (`numerics.pressure_force`):
//!
//! - adami: extrapolated (Adami, Hu & Adams 2012, eq. 27-28):
//!   p_w = (sum_f p_f W_wf + g . sum_f rho_f (x_w - x_f) W_wf) / sum_f W_wf, rho_w from the
//!   inverse Tait law, V_w the rest volume. A weighted average of other particles'
//!   pressures is not the derivative of any energy, so this wall does work on the fluid
//!   and an inviscid closed box gains energy;
//! - conservative: by summation, sigma_w = sum_f W_wf + sum_w' W_ww' (the wall part fixed, [`wall_self_sum`]),
//!   V_w = 1/sigma_w, rho_w = rho(phi_w) V0 sigma_w and p_w the fluid's Tait law at that
//!   density. The fluid's and the walls' number densities then come from the same sum, and
//!   the pressure force is minus the gradient of their elastic energies together: the walls
//!   store energy while compressed and give it back, and create none.
//!
//! Walls with no fluid around their cell skip the neighbour search (their sums are zero).
//!
//! Both give phi_w, the Shepard average of the fluid's phi (so a wall is neither a source
//! nor a sink of snow), and the ghost velocity v_w = -(sum_f v_f W_wf)/sum_f W_wf that makes
//! the wall no-slip in the viscous term.

use super::neighbors::{CHUNK, Coords, Pairs, Search};
use crate::solver::grid::{CellIndex, sort_by_cell};
use crate::model::{Params, PressureForce};
use rayon::prelude::*;

#[allow(clippy::too_many_arguments)]
pub fn wall_pressure(
    params: &Params,
    wall_pos: &[[f64; 3]],
    pos: &[[f64; 3]],
    coords: &Coords,
    vel: &[[f64; 3]],
    phi: &[f64],
    rho: &[f64],
    p: &[f64],
    fluid_cells: &CellIndex,
    wall_p: &mut [f64],
    wall_rho: &mut [f64],
    wall_vel: &mut [[f64; 3]],
    wall_phi: &mut [f64],
    (wall_self, wall_volume): (&[f64], &mut [f64]),
) {
    let kernel = params.kernel();
    let tait = params.tait();
    let g = params.gravity;
    let search = Search::new(params);
    let summation = params.pressure_force == PressureForce::Conservative;
    let chunks = (
        wall_p.par_chunks_mut(CHUNK),
        wall_rho.par_chunks_mut(CHUNK),
        wall_vel.par_chunks_mut(CHUNK),
        wall_phi.par_chunks_mut(CHUNK),
        wall_volume.par_chunks_mut(CHUNK),
    );
    chunks.into_par_iter().enumerate().for_each(|(c, (wall_p, wall_rho, wall_vel, wall_phi, wall_volume))| {
        let mut pairs = Pairs::default();
        // Walls are sorted by cell: whether any fluid is around a cell is asked once per
        // cell, and the walls of a cell with none (most of a large scene's) skip the search.
        // They come out as a search that found nothing would leave them.
        let mut cell = (u32::MAX, false);
        let walls = wall_p.iter_mut().zip(wall_rho.iter_mut().zip(wall_vel.iter_mut().zip(wall_phi.iter_mut().zip(wall_volume))));
        for (k, (pw, (rw, (vw, (fw, volw))))) in walls.enumerate() {
            let xw = wall_pos[c * CHUNK + k];
            pairs.clear();
            let key = params.grid.key(xw);
            if key != cell.0 {
                cell = (key, search.any_around(fluid_cells, xw));
            }
            if cell.1 {
                search.find_neighbors(fluid_cells, pos, coords, xw, &mut pairs);
            } else {
                pairs.close_empty();
            }
            let (mut sw, mut spw, mut srw, mut sv, mut sphi) = (0.0, 0.0, [0.0; 3], [0.0; 3], 0.0);
            for n in pairs.range(0) {
                let (f, r) = (pairs.j[n] as usize, pairs.r[n]);
                let d = search.separation(xw, pos[f]);
                let wk = kernel.w(r);
                sw += wk;
                spw += p[f] * wk;
                sphi += phi[f] * wk;
                for a in 0..3 {
                    srw[a] += rho[f] * d[a] * wk;
                    sv[a] += vel[f][a] * wk;
                }
            }
            let phi_w = if sw > 0.0 { sphi / sw } else { 1.0 };
            if summation {
                let sigma = sw + wall_self[c * CHUNK + k];
                *fw = phi_w;
                *volw = 1.0 / sigma;
                *rw = params.particle_mass(phi_w) * sigma;
                // Never below 0 whatever the scene's clamp: a wall does not hold the fluid
                // (and its outer layers, short of neighbours, would otherwise pull).
                *pw = tait.pressure_at(*rw, params.rest_density(phi_w)).max(0.0);
                *vw = if sw > 0.0 { sv.map(|c| -c / sw) } else { [0.0; 3] };
                continue;
            }
            *volw = params.volume0;
            if sw > 0.0 {
                let mut pr = (spw + g[0] * srw[0] + g[1] * srw[1] + g[2] * srw[2]) / sw;
                if params.clamp_negative_pressure {
                    pr = pr.max(0.0);
                }
                *pw = pr;
                *fw = sphi / sw;
                *rw = tait.density_at(pr, params.rest_density(*fw));
                *vw = sv.map(|c| -c / sw);
            } else {
                *pw = 0.0;
                *fw = 1.0;
                *rw = params.rho0;
                *vw = [0.0; 3];
            }
        }
    });
}

/// sum_w' W_ww' over the wall particles (self included) of every wall particle, in the
/// order of `wall_pos`: the fixed part of a summation wall's number density (walls never
/// move). f64, shared by both backends (the GPU gets it as an f32 per wall particle).
pub fn wall_self_sum(params: &Params, wall_pos: &[[f64; 3]]) -> Vec<f64> {
    let keys: Vec<u32> = wall_pos.iter().map(|&x| params.grid.key(x)).collect();
    let (mut perm, mut cells) = (Vec::new(), CellIndex::default());
    sort_by_cell(&keys, params.grid.cell_count() as usize, &mut perm, &mut cells);
    let sorted: Vec<[f64; 3]> = perm.iter().map(|&k| wall_pos[k as usize]).collect();
    let coords = Coords::new(&sorted);
    let search = Search::new(params);
    let kernel = params.kernel();
    let mut out = vec![0.0; wall_pos.len()];
    let mut pairs = Pairs::default();
    for (s, &k) in perm.iter().enumerate() {
        pairs.clear();
        search.find_neighbors(&cells, &sorted, &coords, sorted[s], &mut pairs);
        // In list order, as the density pass sums.
        out[k as usize] = pairs.range(0).map(|n| kernel.w(pairs.r[n])).sum();
    }
    out
}
