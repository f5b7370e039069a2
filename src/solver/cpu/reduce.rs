//! The fluid reduction (`shaders/reduce_partials.wgsl`), summed sequentially in particle-id
//! order so the result is independent of threads and of the sort order.

use crate::model::Params;
use crate::solver::{FailureCause, Reduction};

/// The fluid state the reduction reads (sorted order).
pub struct ReduceView<'a> {
    pub pos: &'a [[f64; 3]],
    pub vel: &'a [[f64; 3]],
    pub acc: &'a [[f64; 3]],
    pub rho: &'a [f64],
    pub volume: &'a [f64],
    pub phi: &'a [f64],
    /// Summation walls' density and phi (empty otherwise): their elastic energy counts.
    pub wall_rho: &'a [f64],
    pub wall_phi: &'a [f64],
    pub wall_pos: &'a [[f64; 3]],
}

/// `order[k]` = sorted index of the particle with id k, so sums run in id order.
pub fn reduce(params: &Params, fl: &ReduceView, ids: &[u32], order: &[u32]) -> Reduction {
    let mut r = Reduction::empty();
    let g = params.gravity;
    let f = params.front_dir;
    let up = params.up;
    let thickness = params.wall_layers as f64 * params.dx;
    let tait = params.tait();
    let (core_phi, cloud_phi) = params.mixture.as_ref().map_or((0.0, 0.0), |m| (m.core_phi, m.cloud_phi));
    for &k in order {
        let i = k as usize;
        let (x, v, a, phi) = (fl.pos[i], fl.vel[i], fl.acc[i], fl.phi[i]);
        let m = params.particle_mass(phi);
        let v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        let speed = v2.sqrt();
        let accel = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        let compression = (fl.rho[i] / params.rest_density(phi) - 1.0).max(0.0);
        let front = x[0] * f[0] + x[1] * f[1] + x[2] * f[2];
        r.mass += m;
        r.kinetic += 0.5 * m * v2;
        r.potential -= m * (g[0] * x[0] + g[1] * x[1] + g[2] * x[2]);
        r.internal += tait.internal_energy_at(m, fl.rho[i], params.rest_density(phi)) / params.gradient_factor;
        // With the ambient reference pressure p_a left out of the force, what the scheme
        // conserves also holds sum p_a(x) V / f_G over fluid and summation walls: the
        // pressure force of p_a is minus its gradient plus V grad p_a / f_G, which the
        // upthrust -rho- V g cancels to within (1/f_G - 1) of it, a force whose work is of
        // the order of the fluid's compression (README, "Gravity currents").
        r.internal += params.reference_pressure(g, x) * fl.volume[i] / params.gradient_factor;
        r.compression_sum += compression;
        r.compression_max = r.compression_max.max(compression);
        r.speed_max = r.speed_max.max(speed);
        r.accel_max = r.accel_max.max(accel);
        r.front_max = r.front_max.max(front);
        if params.mixture.is_some() {
            r.phi_sum += phi;
            r.air_sum += 1.0 - phi;
            if phi > 0.05 && phi < 0.95 {
                r.mixing_volume += fl.volume[i];
            }
            if phi >= core_phi {
                r.core_front_max = r.core_front_max.max(front);
            }
            if phi >= cloud_phi {
                r.cloud_front_max = r.cloud_front_max.max(front);
                r.cloud_top_max = r.cloud_top_max.max(x[0] * up[0] + x[1] * up[1] + x[2] * up[2]);
            }
            r.phi_min = r.phi_min.min(phi);
            r.phi_max = r.phi_max.max(phi);
        }
        let finite = x.iter().chain(&v).chain(&a).all(|c| c.is_finite()) && phi.is_finite();
        let cause = if !finite {
            Some(FailureCause::NonFinite)
        } else if speed > params.speed_limit(phi) {
            Some(FailureCause::TooFast)
        } else if (0..3).any(|ax| {
            !params.periodic[ax]
                && (x[ax] < params.domain_min[ax] - thickness || x[ax] > params.domain_max[ax] + thickness)
        }) {
            Some(FailureCause::LeftDomain)
        } else {
            None
        };
        if let Some(c) = cause
            && r.bad.is_none_or(|(id, _)| ids[i] < id)
        {
            r.bad = Some((ids[i], c));
        }
    }
    // Summation walls store elastic energy as the fluid does (in wall order, fixed), under
    // the clamped law their pressure follows.
    let wall_law = crate::model::eos::Tait { clamp: true, ..tait };
    for ((&rho, &phi), &x) in fl.wall_rho.iter().zip(fl.wall_phi).zip(fl.wall_pos) {
        let m = params.particle_mass(phi);
        r.internal += wall_law.internal_energy_at(m, rho, params.rest_density(phi)) / params.gradient_factor;
        r.internal += params.reference_pressure(g, x) * m / rho / params.gradient_factor;
    }
    r
}
