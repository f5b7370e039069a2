//! Coulomb and Voellmy friction of the bed (`shaders/basal_friction.wgsl`): the tangential
//! stress a wall exerts on the fluid it holds up, mu times the normal load plus, with
//! `walls.voellmy_xi`, Voellmy's turbulent part rho g u^2 / xi, as in the friction laws of
//! avalanche models (Savage & Hutter 1989; Voellmy 1955; RAMMS; AvaFrame com1DFA).
//!
//! Per fluid particle i near a wall (walls are static):
//!
//! - the bed normal n_i = unit(sum_w -dW/dr e_iw), the direction from the wall particles
//!   around i towards i (a geometric normal, independent of the pressures);
//! - the normal load a_n = max(0, a_w . n_i), a_w the walls' pressure force on i per unit
//!   mass (the pressure term of `forces`, summed over the wall neighbours only): a wall
//!   that pulls (negative pressure) carries no load;
//! - the slip the step would reach without friction, u = v_t + dt a_t (the tangential parts
//!   of the velocity and of every other acceleration);
//! - the bed area per unit mass the particle rests on, b = (sum_w (V_i^2 + V_w^2) (-dW/dr)
//!   e_iw . n_i) / (f_G m_i): the walls' pressure force at unit pressure, so that a uniform
//!   pressure p presses each particle with p b and the bed as a whole with p times its area
//!   (sum_i m_i b_i = the bed's area on the rest lattice). Voellmy's shear stress
//!   rho g u^2 / xi is a force per bed area: on particle i, the acceleration b_i rho_i g
//!   |u|^2 / xi, spread over the particles near the bed as the load is;
//! - the friction a_f = -min(mu a_n + b rho g |u|^2 / xi, |u|/dt) u/|u|: full friction while sliding;
//!   when that would reverse the slip within the step, exactly what stops it (static
//!   friction, the particle sticks). This is the projection depth-averaged codes use so
//!   that friction never accelerates; it needs the step's dt, so the pass runs after the
//!   step is chosen, as the last term of the evaluation.
//!
//! The total friction on a resting or uniformly sliding block is mu times the load its
//! bottom layer passes to the bed, mu M g cos(theta) on a slope, whatever happens inside.
//! With dt = 0 (the evaluation before the first step) there is no friction.

use super::forces::{FluidView, WallView, pressure_pair};
use super::neighbors::{CHUNK, NeighborLists, Search};
use crate::model::Params;
use glam::DVec3;
use rayon::prelude::*;

/// Adds the bed friction to `acc` (which holds every other acceleration). `dt` is the step
/// the accelerations will be integrated over (0: none yet).
pub fn basal_friction(
    params: &Params,
    dt: f64,
    fluid: &FluidView,
    wall: &WallView,
    lists: &NeighborLists,
    acc: &mut [[f64; 3]],
) {
    if dt <= 0.0 || !params.bed_friction() {
        return;
    }
    let search = Search::new(params);
    acc.par_chunks_mut(CHUNK).zip(&lists.chunks).enumerate().for_each(|(c, (acc, list))| {
        for (k, ai) in acc.iter_mut().enumerate() {
            let wl = &list.wall;
            if wl.range(k).is_empty() {
                continue;
            }
            let i = c * CHUNK + k;
            let xi = fluid.pos[i];
            let (vi, rho_i, p_i) = (fluid.volume[i], fluid.rho[i], fluid.p[i]);
            let (mut push, mut normal, mut area) = (DVec3::ZERO, DVec3::ZERO, DVec3::ZERO);
            for n in wl.range(k) {
                let w = wl.j[n] as usize;
                let r = wl.r[n];
                if r <= 0.0 {
                    continue;
                }
                let d = search.separation(xi, wall.pos[w]);
                let e = d.map(|x| x / r);
                push += DVec3::from(pressure_pair(params, wl.dw[n], e, (vi, rho_i, p_i), (wall.volume[w], wall.rho[w], wall.p[w]), 0.0));
                area += DVec3::from(pressure_pair(params, wl.dw[n], e, (vi, rho_i, 1.0), (wall.volume[w], wall.rho[w], 1.0), 0.0));
                normal -= wl.dw[n] * DVec3::from(e);
            }
            let len = normal.length();
            if len <= 0.0 {
                continue;
            }
            let nrm = normal / len;
            let m = params.particle_mass(fluid.phi[i]);
            let load = (push.dot(nrm) / m).max(0.0);
            let bed_area = (area.dot(nrm) / m).max(0.0);
            let (v, a) = (DVec3::from(fluid.vel[i]), DVec3::from(*ai));
            // Slip the step reaches without friction.
            let u = (v - v.dot(nrm) * nrm) + dt * (a - a.dot(nrm) * nrm);
            let slip = u.length();
            if slip <= 0.0 {
                continue;
            }
            let shear = params.friction * load + params.turbulent_drag * bed_area * rho_i * slip * slip;
            let mag = shear.min(slip / dt);
            *ai = (a - mag * u / slip).to_array();
        }
    });
}
