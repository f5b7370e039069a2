//! Kick-drift-kick leapfrog (velocity Verlet), `shaders/kick_drift.wgsl` and
//! `shaders/kick.wgsl`: symplectic, second order, one force evaluation per step.

use crate::model::Params;

/// v += dt/2 a; x += dt v; wrap periodic axes.
pub fn kick_drift(params: &Params, dt: f64, pos: &mut [[f64; 3]], vel: &mut [[f64; 3]], acc: &[[f64; 3]]) {
    let len = params.domain_len();
    for i in 0..pos.len() {
        for a in 0..3 {
            vel[i][a] += 0.5 * dt * acc[i][a];
            pos[i][a] += dt * vel[i][a];
            if params.periodic[a] {
                let lo = params.domain_min[a];
                pos[i][a] = lo + (pos[i][a] - lo).rem_euclid(len[a]);
            }
        }
    }
}

/// v += dt/2 a.
pub fn kick(dt: f64, vel: &mut [[f64; 3]], acc: &[[f64; 3]]) {
    for (v, a) in vel.iter_mut().zip(acc) {
        for k in 0..3 {
            v[k] += 0.5 * dt * a[k];
        }
    }
}
