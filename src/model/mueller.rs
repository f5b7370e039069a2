//! The kernels of Mueller, Charypar & Gross (2003) that the seed thesis uses (its section
//! 3.3.2), written with the support radius `s` (their h): poly6 for densities and for the
//! gradients and Laplacians of smooth fields, spiky for the pressure gradient (its gradient
//! does not vanish at r = 0), and the viscosity kernel's Laplacian for viscous forces.
//! Used only by the thesis formulation ([`crate::solver::thesis`]).
//!
//! In 2-D the shapes stay and the constants change: poly6 4/(pi s^8), spiky 10/(pi s^5)
//! (both integrate to one over the plane), and the viscosity Laplacian 40/(pi s^5) (s - r),
//! the constant for which sum V_j (f_j - f_i) lap W gives lap f = 2D for f = r^2 in the
//! continuum, as 45/(pi s^6) does in 3-D.

use std::f64::consts::PI;

#[derive(Clone, Copy, Debug)]
pub struct Mueller {
    /// Support radius [m].
    pub s: f64,
    /// 3, or 2 for a scene in the x-y plane.
    pub dims: u32,
}

impl Mueller {
    fn is_2d(&self) -> bool {
        self.dims == 2
    }

    /// poly6 W(r) = 315 / (64 pi s^9) (s^2 - r^2)^3.
    pub fn poly6(&self, r: f64) -> f64 {
        let s = self.s;
        if r >= s {
            return 0.0;
        }
        let q = s * s - r * r;
        if self.is_2d() {
            return 4.0 / (PI * s.powi(8)) * q * q * q;
        }
        315.0 / (64.0 * PI * s.powi(9)) * q * q * q
    }

    /// grad poly6 = g(r) x_ij with g = -945 / (32 pi s^9) (s^2 - r^2)^2.
    pub fn poly6_grad_factor(&self, r: f64) -> f64 {
        let s = self.s;
        if r >= s {
            return 0.0;
        }
        let q = s * s - r * r;
        if self.is_2d() {
            return -24.0 / (PI * s.powi(8)) * q * q;
        }
        -945.0 / (32.0 * PI * s.powi(9)) * q * q
    }

    /// lap poly6 = -945 / (32 pi s^9) (s^2 - r^2)(3 s^2 - 7 r^2).
    pub fn poly6_laplacian(&self, r: f64) -> f64 {
        let s = self.s;
        if r >= s {
            return 0.0;
        }
        if self.is_2d() {
            // f'' + f'/r of the 2-D poly6.
            return -48.0 / (PI * s.powi(8)) * (s * s - r * r) * (s * s - 3.0 * r * r);
        }
        -945.0 / (32.0 * PI * s.powi(9)) * (s * s - r * r) * (3.0 * s * s - 7.0 * r * r)
    }

    /// grad spiky = g(r) x_ij / r with g = -45 / (pi s^6) (s - r)^2 (0 at r = 0).
    pub fn spiky_grad_factor(&self, r: f64) -> f64 {
        let s = self.s;
        if r >= s || r <= 0.0 {
            return 0.0;
        }
        if self.is_2d() {
            return -30.0 / (PI * s.powi(5)) * (s - r) * (s - r) / r;
        }
        -45.0 / (PI * s.powi(6)) * (s - r) * (s - r) / r
    }

    /// lap of the viscosity kernel = 45 / (pi s^6) (s - r).
    pub fn viscosity_laplacian(&self, r: f64) -> f64 {
        let s = self.s;
        if r >= s {
            return 0.0;
        }
        if self.is_2d() {
            return 40.0 / (PI * s.powi(5)) * (s - r);
        }
        45.0 / (PI * s.powi(6)) * (s - r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// poly6 and spiky integrate to one (over the volume in 3-D, the plane in 2-D); poly6's
    /// Laplacian integrates to zero (it is a divergence); the gradient factors match finite
    /// differences of their kernels; the viscosity Laplacian gives lap(r^2) = 2D.
    #[test]
    fn kernels_are_normalised_and_consistent() {
        for dims in [3, 2] {
            let k = Mueller { s: 0.1, dims };
            let spiky = |r: f64| if dims == 2 { 10.0 / (PI * k.s.powi(5)) } else { 15.0 / (PI * k.s.powi(6)) } * (k.s - r).powi(3);
            let shell = |r: f64| if dims == 2 { 2.0 * PI * r } else { 4.0 * PI * r * r };
            let n = 20000;
            let dr = k.s / n as f64;
            let (mut w, mut lap, mut sp, mut visc) = (0.0, 0.0, 0.0, 0.0);
            for i in 0..n {
                let r = (i as f64 + 0.5) * dr;
                w += shell(r) * k.poly6(r) * dr;
                lap += shell(r) * k.poly6_laplacian(r) * dr;
                sp += shell(r) * spiky(r) * dr;
                visc += shell(r) * r * r * k.viscosity_laplacian(r) * dr;
            }
            assert!((w - 1.0).abs() < 1e-6, "{dims}-D: integral of poly6 = {w}");
            assert!((sp - 1.0).abs() < 1e-6, "{dims}-D: integral of spiky = {sp}");
            assert!(lap.abs() < 1e-4 * k.poly6(0.0), "{dims}-D: integral of lap poly6 = {lap}");
            assert!((visc - 2.0 * dims as f64).abs() < 1e-5, "{dims}-D: viscosity Laplacian of r^2 = {visc}");
            let r = 0.04;
            let fd = (k.poly6(r + 1e-7) - k.poly6(r - 1e-7)) / 2e-7;
            assert!((k.poly6_grad_factor(r) * r - fd).abs() < 1e-6 * fd.abs(), "{dims}-D poly6 gradient");
            let fd = (spiky(r + 1e-7) - spiky(r - 1e-7)) / 2e-7;
            assert!((k.spiky_grad_factor(r) * r - fd).abs() < 1e-6 * fd.abs(), "{dims}-D spiky gradient");
            // The Laplacian is f'' + (D - 1) f'/r.
            let e = 1e-5;
            let (fm, f0, fp) = (k.poly6(r - e), k.poly6(r), k.poly6(r + e));
            let fd_lap = (fp - 2.0 * f0 + fm) / (e * e) + (dims as f64 - 1.0) * (fp - fm) / (2.0 * e * r);
            assert!((k.poly6_laplacian(r) - fd_lap).abs() < 1e-4 * fd_lap.abs(), "{dims}-D poly6 Laplacian");
        }
    }
}
