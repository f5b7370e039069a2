//! Delta-plus particle shifting (Sun, Colagrossi, Marrone & Zhang 2017), mirrored by
//! `shaders/shared/shifting.wgsl`.
//!
//! A weakly compressible SPH flow advected with its own velocity lets particles cluster
//! along streamlines and tear apart where the pressure is low (the tensile instability); the
//! kernel sums then lose their accuracy and the flow loses its energy to particle noise.
//! Shifting moves each particle a little, every step, from crowded towards sparse regions:
//!
//!   dr_i = -D sum_j V_j (1 + R (W_ij / W(dx))^4) grad_i W_ij,   D = cfl Ma (2h)^2,
//!
//! with R = 0.2 (the term that keeps pairs from forming), Ma = max |v| / c0 of the step and
//! the sum over fluid and wall neighbours. D is the literature's: the shift is a fraction
//! Ma cfl of the support per step and falls to nothing in a fluid at rest, so it never
//! stirs a still tank. Each shift is also capped at [`MAX_SHIFT`] dx, a bound that only a
//! start-up transient reaches.
//!
//! Free surfaces: the shift would pull surface particles into the void, so a particle whose
//! kernel completeness rho_i / rho_rest (the number density over its rest value) is below
//! [`ISOLATED`] is not shifted, and one near a surface (any fluid neighbour, itself
//! included, below [`SURFACE`]) is shifted only along the surface: the component along
//! n = sum_j V_j grad W_ij (the number density's gradient, normal to the surface) is
//! removed (Sun et al.'s rule, with their position-divergence threshold read on the
//! number density the density pass already has).
//!
//! The particle carries its mass, phi and velocity unchanged: mass and momentum stay exact
//! and phi stays in [0, 1]. Sun et al. leave the velocity uncorrected too; the error of
//! doing so is of the order of the shift, O(Ma cfl h) per step.
//!
//! The direction (the sum, projected) is accumulated in the force pass, which visits the
//! same pairs; the scale D needs the step's largest speed, so the shift is applied in the
//! next step's drift ([`super::integrate::kick_drift`]).

use crate::model::Params;

/// The anti-pairing weight R of the delta-plus sum (Sun et al. 2017).
pub const R: f64 = 0.2;
/// Kernel completeness below which a particle is isolated (a splash): no shift.
pub const ISOLATED: f64 = 0.55;
/// Kernel completeness below which a particle lies on a free surface: it and its
/// neighbours are shifted tangentially only. The top row of a resting surface has 0.79 at
/// h/dx = 1.3 and 0.87 at h/dx = 1 (hence `numerics.shifting` needs h/dx >= 1), the row
/// below it 0.99; a compressed bulk stays within a few per cent of 1.
pub const SURFACE: f64 = 0.9;
/// The largest shift per step, in particle spacings.
pub const MAX_SHIFT: f64 = 0.1;

/// The sums one particle's shift needs, accumulated over its pairs.
#[derive(Clone, Copy, Debug, Default)]
pub struct ShiftSums {
    /// sum_j V_j (1 + R (W_ij/W(dx))^4) grad W_ij.
    pub s: [f64; 3],
    /// sum_j V_j grad W_ij, the surface normal (up to sign and length).
    pub n: [f64; 3],
    /// The smallest kernel completeness among the fluid neighbours, the particle included.
    pub completeness_min: f64,
    /// f_G times the velocity gradient, sum_j V_j (v_j - v_i) (x) grad W_ij over fluid
    /// neighbours: row a is grad v_a.
    pub grad_v: [[f64; 3]; 3],
}

impl ShiftSums {
    pub fn new(completeness_i: f64) -> ShiftSums {
        ShiftSums { s: [0.0; 3], n: [0.0; 3], completeness_min: completeness_i, grad_v: [[0.0; 3]; 3] }
    }
}

/// Adds pair (i, j) to the sums: `w_ratio` = W(r)/W(dx), `vj` the neighbour's volume, `dw`
/// = dW/dr and `e` the unit vector from j to i (so grad_i W_ij = dw e); for a fluid
/// neighbour its kernel completeness and the velocity difference v_j - v_i, None for a wall.
#[inline]
pub fn shifting_pair(sums: &mut ShiftSums, w_ratio: f64, vj: f64, dw: f64, e: [f64; 3], fluid_j: Option<(f64, [f64; 3])>) {
    let w2 = w_ratio * w_ratio;
    let a = vj * dw * (1.0 + R * w2 * w2);
    let b = vj * dw;
    for k in 0..3 {
        sums.s[k] += a * e[k];
        sums.n[k] += b * e[k];
    }
    if let Some((c, dv)) = fluid_j {
        sums.completeness_min = sums.completeness_min.min(c);
        for r in 0..3 {
            for k in 0..3 {
                sums.grad_v[r][k] += b * dv[r] * e[k];
            }
        }
    }
}

/// The shift direction of a particle (the shift is -D times it), with the free-surface
/// rules applied (nothing for an isolated particle, the tangential part near a surface),
/// and the velocity change per unit of that direction, (grad v) dir with the sums' gradient
/// divided by the rest lattice's factor `gradient_factor` (f_G): the particle's
/// velocity is carried to where it is shifted (v(x + dr) = v + (grad v) dr), so shifting
/// across a shear layer does not drag momentum along with it.
#[inline]
pub fn shifting_direction(sums: &ShiftSums, completeness_i: f64, gradient_factor: f64) -> ([f64; 3], [f64; 3]) {
    let dir = if completeness_i < ISOLATED {
        [0.0; 3]
    } else {
        let nn = sums.n[0] * sums.n[0] + sums.n[1] * sums.n[1] + sums.n[2] * sums.n[2];
        if sums.completeness_min >= SURFACE || nn <= 0.0 {
            sums.s
        } else {
            let sn = (sums.s[0] * sums.n[0] + sums.s[1] * sums.n[1] + sums.s[2] * sums.n[2]) / nn;
            [0, 1, 2].map(|k| sums.s[k] - sn * sums.n[k])
        }
    };
    let g = &sums.grad_v;
    let dv = [0, 1, 2].map(|r| (g[r][0] * dir[0] + g[r][1] * dir[1] + g[r][2] * dir[2]) / gradient_factor);
    (dir, dv)
}

/// D / max|v| = cfl (2h)^2 / c0: the shift's scale per unit of the step's largest speed.
pub fn shifting_scale(params: &Params) -> f64 {
    params.cfl * 4.0 * params.h * params.h / params.c0
}

/// The shift of a particle whose direction is `dir` (and velocity change `dv` per unit of
/// it), in a step whose largest speed is `speed_max`: dr = -D dir, D = [`shifting_scale`]
/// speed_max, capped at [`MAX_SHIFT`] dx, and the velocity change -D dv of the same length.
#[inline]
pub fn shift(params: &Params, (dir, dv): ([f64; 3], [f64; 3]), speed_max: f64) -> ([f64; 3], [f64; 3]) {
    let mut d = shifting_scale(params) * speed_max;
    let len = d * (dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]).sqrt();
    let cap = MAX_SHIFT * params.dx;
    if len > cap {
        d *= cap / len;
    }
    (dir.map(|c| -d * c), dv.map(|c| -d * c))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A particle with a neighbour crowding it from +x is pushed towards -x; on a surface
    /// whose normal is y, only the x part of a diagonal push remains; an isolated particle
    /// stays.
    #[test]
    fn pushes_from_crowded_to_sparse_and_respects_surfaces() {
        let mut s = ShiftSums::new(1.0);
        // j at +x of i: e (from j to i) is -x, dW/dr < 0.
        shifting_pair(&mut s, 0.5, 1.0, -2.0, [-1.0, 0.0, 0.0], Some((1.0, [0.0; 3])));
        let (d, _) = shifting_direction(&s, 1.0, 1.0);
        // The shift is -D d: towards -x, away from the crowding neighbour.
        assert!(d[0] > 0.0 && d[1] == 0.0, "{d:?}");
        let mut s = ShiftSums::new(0.7);
        s.s = [1.0, 1.0, 0.0];
        s.n = [0.0, 3.0, 0.0];
        assert_eq!(shifting_direction(&s, 0.7, 1.0).0, [1.0, 0.0, 0.0]);
        assert_eq!(shifting_direction(&s, 0.5, 1.0).0, [0.0; 3]);
        s.completeness_min = 0.95;
        assert_eq!(shifting_direction(&s, 0.95, 1.0).0, [1.0, 1.0, 0.0]);
    }

    /// The velocity correction is (grad v) dr: on a rest lattice with a linear field
    /// v = G x, the sums' gradient over f_G is G, so the correction is G dir to rounding.
    #[test]
    fn carries_a_linear_velocity_field_exactly() {
        let kernel = crate::model::kernel::Kernel::new(crate::model::KernelKind::WendlandC2, 1.3, 2);
        let (f_g, v0) = (kernel.gradient_lattice_factor(1.0), 1.0 / kernel.lattice_sum(1.0));
        let g = [[0.3, -1.2, 0.0], [0.7, 0.1, 0.0], [0.0, 0.0, 0.0]];
        let mut s = ShiftSums::new(1.0);
        for i in -3i32..=3 {
            for j in -3i32..=3 {
                let d = [-(i as f64), -(j as f64), 0.0]; // x_i - x_j, particle i at the origin
                let r = (d[0] * d[0] + d[1] * d[1]).sqrt();
                if r == 0.0 || r >= kernel.support() {
                    continue;
                }
                let xj = [i as f64, j as f64, 0.0];
                let dv = [0, 1, 2].map(|a| g[a][0] * xj[0] + g[a][1] * xj[1]);
                shifting_pair(&mut s, 0.0, v0, kernel.dw_dr(r), d.map(|c| c / r), Some((1.0, dv)));
            }
        }
        let dir = [0.2, -0.5, 0.0];
        s.s = dir;
        let (_, dv) = shifting_direction(&s, 1.0, f_g);
        for a in 0..2 {
            let exact = g[a][0] * dir[0] + g[a][1] * dir[1];
            assert!((dv[a] - exact).abs() < 1e-12, "component {a}: {} vs {exact}", dv[a]);
        }
    }
}
