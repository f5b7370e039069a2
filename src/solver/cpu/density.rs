//! Number-density summation and the equation of state (`shaders/density.wgsl`).
//!
//! sigma_i = sum_j W_ij over fluid and wall neighbours (self included); the particle's
//! volume is 1/sigma_i and its density m_i sigma_i (Hu & Adams 2006), so pressure stays
//! continuous across density jumps. Pressure from the Tait equation with the particle's
//! own rest density rho(phi_i) and its stiffness (`model::eos`).
//!
//! With per-phase stiffness in a mixture a fluid neighbour counts by
//! [`Params::density_weight`], min(1, m_j/m_i): a heavy particle counts a lighter one by its
//! mass, so water next to air sees a free surface (its pressure does not follow the air's
//! compression, which the air's stiffness, a thousandth of the water's, lets reach
//! percents), and a light particle counts a heavier one by its volume, so air next to water
//! has its full support (Rezavand, Zhang & Hu 2020, whose water sums water only and whose
//! air counts water by volume).
//!
//! The neighbours found here are kept in `lists` for the force pass, and the volumes
//! 1/sigma_i in `volume`. `coords` and `wall_coords` are `pos` and `wall_pos` as x, y, z
//! arrays, for the search.

#[cfg(target_arch = "x86_64")]
use super::neighbors::has_avx512;
use super::neighbors::{CHUNK, Coords, ListChunk, NeighborLists, Search};
use crate::solver::grid::CellIndex;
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
    wall_near: &[bool],
    phi: &[f64],
    sigma: &mut [f64],
    volume: &mut [f64],
    rho: &mut [f64],
    p: &mut [f64],
    lists: &mut NeighborLists,
) {
    lists.resize(pos.len());
    let chunks = (
        sigma.par_chunks_mut(CHUNK),
        volume.par_chunks_mut(CHUNK),
        rho.par_chunks_mut(CHUNK),
        p.par_chunks_mut(CHUNK),
        lists.chunks.par_iter_mut(),
    );
    chunks.into_par_iter().enumerate().for_each(|(c, (sigma, volume, rho, p, list))| {
        let out = Out { sigma, volume, rho, p };
        let fluid = (pos, coords, fluid_cells);
        let wall = (wall_pos, wall_coords, wall_cells);
        let fluid_wall = (fluid, wall, wall_near, phi);
        #[cfg(target_arch = "x86_64")]
        if has_avx512() {
            // SAFETY: the CPU has AVX-512F and VL.
            return unsafe { density_chunk_avx512(params, fluid_wall, c * CHUNK, out, list) };
        }
        density_chunk(params, fluid_wall, c * CHUNK, out, list)
    });
}

/// A particle set for the search: sorted positions, as x, y, z arrays, and the cell table.
type Set<'a> = (&'a [[f64; 3]], &'a Coords, &'a CellIndex);

/// The fluid, the walls, per cell whether walls are around it
/// ([`Search::occupied_around`]), and the fluid's phi.
type Sets<'a> = (Set<'a>, Set<'a>, &'a [bool], &'a [f64]);

/// The results for the particles of one chunk.
struct Out<'a> {
    sigma: &'a mut [f64],
    volume: &'a mut [f64],
    rho: &'a mut [f64],
    p: &'a mut [f64],
}

/// [`density_chunk`] compiled for AVX-512 (the same IEEE operations, so the same bits).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl")]
fn density_chunk_avx512(params: &Params, sets: Sets, first: usize, out: Out, list: &mut ListChunk) {
    density_chunk(params, sets, first, out, list)
}

/// Density of the particles `first..` of one chunk, and their neighbour lists.
#[inline(always)]
fn density_chunk(params: &Params, sets: Sets, first: usize, out: Out, list: &mut ListChunk) {
    let ((pos, coords, cells), (wall_pos, wall_coords, wall_cells), wall_near, phi) = sets;
    let kernel = params.kernel();
    let tait = params.tait();
    let search = Search::new(params);
    let phase_weighted = params.phase_weighted_density();
    let mut w = Vec::new();
    list.fluid.clear();
    list.wall.clear();
    for k in 0..out.sigma.len() {
        let xi = pos[first + k];
        search.find_neighbors(cells, pos, coords, xi, &mut list.fluid);
        if wall_near[params.grid.key(xi) as usize] {
            search.find_neighbors(wall_cells, wall_pos, wall_coords, xi, &mut list.wall);
        } else {
            list.wall.close_empty();
        }
        let phi_i = phi[first + k];
        let mut sum = 0.0;
        for (set, pairs) in [&mut list.fluid, &mut list.wall].into_iter().enumerate() {
            // W and dW/dr (kept for the force pass) of all pairs, then the sum in list order.
            let range = pairs.range(k);
            w.resize(range.len(), 0.0);
            for (w, (&r, dw)) in w.iter_mut().zip(pairs.r[range.clone()].iter().zip(&mut pairs.dw[range.clone()])) {
                *w = kernel.w(r);
                *dw = kernel.dw_dr(r);
            }
            if phase_weighted && set == 0 {
                for (w, &j) in w.iter_mut().zip(&pairs.j[range]) {
                    *w *= params.density_weight(phi_i, phi[j as usize]);
                }
            }
            for &w in &w {
                sum += w;
            }
        }
        // Mass and rest density from the particle's own phi (both rho0 for one phase).
        out.sigma[k] = sum;
        out.volume[k] = 1.0 / sum;
        out.rho[k] = params.particle_mass(phi_i) * sum;
        out.p[k] = tait.pressure_at(out.rho[k], params.rest_density(phi_i));
    }
}

/// With a carried density (`numerics.density = "continuity"`): the density is the one the
/// continuity equation carried (`super::continuity`), the volume m/rho, the pressure the
/// Tait law's at it; sigma and the neighbour lists stay the summation's.
pub fn carried(params: &Params, carried: &[f64], volume: &mut [f64], rho: &mut [f64], p: &mut [f64]) {
    let tait = params.tait();
    (carried, volume, rho, p).into_par_iter().with_min_len(1024).for_each(|(&c, v, r, p)| {
        *r = c;
        *v = params.mass / c;
        *p = tait.pressure_at(c, params.rho0);
    });
}
