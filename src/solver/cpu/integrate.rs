//! Kick-drift-kick leapfrog (velocity Verlet), `shaders/kick_drift.wgsl` and
//! `shaders/kick.wgsl`: symplectic, second order, one force evaluation per step.

use crate::model::Params;
use rayon::prelude::*;

/// v += dt/2 a; x += dt v (+ the particle shift, [`super::shifting::shift`], from the
/// last force pass's directions and this step's largest speed, when `shift.0` holds them);
/// wrap periodic axes.
pub fn kick_drift(params: &Params, dt: f64, pos: &mut [[f64; 3]], vel: &mut [[f64; 3]], acc: &[[f64; 3]], shift: (&[([f64; 3], [f64; 3])], f64)) {
    let len = params.domain_len();
    let (dirs, speed_max) = shift;
    (pos, vel, acc).into_par_iter().enumerate().with_min_len(1024).for_each(|(i, (x, v, acc))| {
        let (dr, dv) = if dirs.is_empty() { ([0.0; 3], [0.0; 3]) } else { super::shifting::shift(params, dirs[i], speed_max) };
        for a in 0..3 {
            v[a] += 0.5 * dt * acc[a];
            x[a] += dt * v[a] + dr[a];
            v[a] += dv[a];
            if params.periodic[a] {
                let lo = params.domain_min[a];
                x[a] = lo + (x[a] - lo).rem_euclid(len[a]);
            }
        }
    });
}

/// v += dt/2 a.
pub fn kick(dt: f64, vel: &mut [[f64; 3]], acc: &[[f64; 3]]) {
    vel.par_iter_mut().zip(acc).with_min_len(1024).for_each(|(v, a)| {
        for k in 0..3 {
            v[k] += 0.5 * dt * a[k];
        }
    });
}

/// q += dt/2 dq/dt for a carried scalar, in the same two half steps as the velocity: phi
/// under Fick mixing, the density under the continuity equation.
pub fn half_step(dt: f64, q: &mut [f64], rate: &[f64]) {
    q.par_iter_mut().zip(rate).with_min_len(1024).for_each(|(f, d)| *f += 0.5 * dt * d);
}

/// x += dt v, periodic axes wrapped: the divergence-free formulation's drift, whose
/// velocities the solves have already advanced (`super::dfsph`).
pub fn drift(params: &Params, dt: f64, pos: &mut [[f64; 3]], vel: &[[f64; 3]]) {
    let len = params.domain_len();
    pos.par_iter_mut().zip(vel).with_min_len(1024).for_each(|(x, v)| {
        for a in 0..3 {
            x[a] += dt * v[a];
            if params.periodic[a] {
                let lo = params.domain_min[a];
                x[a] = lo + (x[a] - lo).rem_euclid(len[a]);
            }
        }
    });
}
