//! The fluid reduction (`shaders/reduce.wgsl`), summed sequentially in particle-id order
//! so the result is independent of threads and of the sort order.

use crate::model::Params;
use crate::solver::{FailureCause, Reduction};

/// `order[k]` = sorted index of the particle with id k, so sums run in id order.
pub fn reduce(params: &Params, pos: &[[f64; 3]], vel: &[[f64; 3]], acc: &[[f64; 3]], rho: &[f64], ids: &[u32], order: &[u32]) -> Reduction {
    let mut r = Reduction { front_max: f64::MIN, ..Default::default() };
    let g = params.gravity;
    let f = params.front_dir;
    let m = params.mass;
    let thickness = params.wall_layers as f64 * params.dx;
    for &k in order {
        let i = k as usize;
        let (x, v, a) = (pos[i], vel[i], acc[i]);
        let v2 = v[0] * v[0] + v[1] * v[1] + v[2] * v[2];
        let speed = v2.sqrt();
        let accel = (a[0] * a[0] + a[1] * a[1] + a[2] * a[2]).sqrt();
        let compression = (rho[i] / params.rho0 - 1.0).max(0.0);
        r.mass += m;
        r.kinetic += 0.5 * m * v2;
        r.potential -= m * (g[0] * x[0] + g[1] * x[1] + g[2] * x[2]);
        r.compression_sum += compression;
        r.compression_max = r.compression_max.max(compression);
        r.speed_max = r.speed_max.max(speed);
        r.accel_max = r.accel_max.max(accel);
        r.front_max = r.front_max.max(x[0] * f[0] + x[1] * f[1] + x[2] * f[2]);
        let finite = x.iter().chain(&v).chain(&a).all(|c| c.is_finite());
        let cause = if !finite {
            Some(FailureCause::NonFinite)
        } else if speed > params.max_speed {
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
    r
}
