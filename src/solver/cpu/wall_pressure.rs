//! Wall particle pressure and velocity from the fluid (`shaders/wall_pressure.wgsl`),
//! after Adami, Hu & Adams (2012), eq. 27-28, for static walls:
//! p_w = (sum_f p_f W_wf + g . sum_f rho_f (x_w - x_f) W_wf) / sum_f W_wf,
//! rho_w from the inverse Tait law, and the ghost velocity v_w = -(sum_f v_f W_wf)/sum_f W_wf
//! that makes the wall no-slip in the viscous term.

use super::neighbors::{CellIndex, Search};
use crate::model::Params;
use rayon::prelude::*;

#[allow(clippy::too_many_arguments)]
pub fn wall_pressure(
    params: &Params,
    wall_pos: &[[f64; 3]],
    pos: &[[f64; 3]],
    vel: &[[f64; 3]],
    rho: &[f64],
    p: &[f64],
    fluid_cells: &CellIndex,
    wall_p: &mut [f64],
    wall_rho: &mut [f64],
    wall_vel: &mut [[f64; 3]],
) {
    let kernel = params.kernel();
    let tait = params.tait();
    let g = params.gravity;
    let search = Search::new(params);
    (wall_p, wall_rho, wall_vel).into_par_iter().enumerate().for_each(|(w, (pw, rw, vw))| {
        let (mut sw, mut spw, mut srw, mut sv) = (0.0, 0.0, [0.0; 3], [0.0; 3]);
        search.for_each_neighbor(fluid_cells, pos, wall_pos[w], |f, d, r| {
            let wk = kernel.w(r);
            sw += wk;
            spw += p[f] * wk;
            for a in 0..3 {
                srw[a] += rho[f] * d[a] * wk;
                sv[a] += vel[f][a] * wk;
            }
        });
        if sw > 0.0 {
            let mut pr = (spw + g[0] * srw[0] + g[1] * srw[1] + g[2] * srw[2]) / sw;
            if params.clamp_negative_pressure {
                pr = pr.max(0.0);
            }
            *pw = pr;
            *rw = tait.density(pr);
            *vw = sv.map(|c| -c / sw);
        } else {
            *pw = 0.0;
            *rw = params.rho0;
            *vw = [0.0; 3];
        }
    });
}
