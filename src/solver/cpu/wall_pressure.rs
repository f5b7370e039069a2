//! Wall particle pressure and velocity from the fluid (`shaders/wall_pressure.wgsl`),
//! after Adami, Hu & Adams (2012), eq. 27-28, for static walls:
//! p_w = (sum_f p_f W_wf + g . sum_f rho_f (x_w - x_f) W_wf) / sum_f W_wf,
//! rho_w from the inverse Tait law at the wall's phi_w (the Shepard average of the fluid's
//! phi, so a wall is neither a source nor a sink of snow), and the ghost velocity v_w = -(sum_f v_f W_wf)/sum_f W_wf
//! that makes the wall no-slip in the viscous term.

use super::neighbors::{CHUNK, Coords, Pairs, Search};
use crate::solver::grid::CellIndex;
use crate::model::Params;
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
) {
    let kernel = params.kernel();
    let tait = params.tait();
    let g = params.gravity;
    let search = Search::new(params);
    let chunks = (
        wall_p.par_chunks_mut(CHUNK),
        wall_rho.par_chunks_mut(CHUNK),
        wall_vel.par_chunks_mut(CHUNK),
        wall_phi.par_chunks_mut(CHUNK),
    );
    chunks.into_par_iter().enumerate().for_each(|(c, (wall_p, wall_rho, wall_vel, wall_phi))| {
        let mut pairs = Pairs::default();
        let walls = wall_p.iter_mut().zip(wall_rho.iter_mut().zip(wall_vel.iter_mut().zip(wall_phi)));
        for (k, (pw, (rw, (vw, fw)))) in walls.enumerate() {
            let xw = wall_pos[c * CHUNK + k];
            pairs.clear();
            search.find_neighbors(fluid_cells, pos, coords, xw, &mut pairs);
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
