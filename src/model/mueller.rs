//! The kernels of Mueller, Charypar & Gross (2003) that the seed thesis uses (its section
//! 3.3.2), written with the support radius `s` (their h): poly6 for densities and for the
//! gradients and Laplacians of smooth fields, spiky for the pressure gradient (its gradient
//! does not vanish at r = 0), and the viscosity kernel's Laplacian for viscous forces.
//! Used only by the thesis formulation ([`crate::solver::thesis`]).

use std::f64::consts::PI;

#[derive(Clone, Copy, Debug)]
pub struct Mueller {
    /// Support radius [m].
    pub s: f64,
}

impl Mueller {
    /// poly6 W(r) = 315 / (64 pi s^9) (s^2 - r^2)^3.
    pub fn poly6(&self, r: f64) -> f64 {
        let s = self.s;
        if r >= s {
            return 0.0;
        }
        let q = s * s - r * r;
        315.0 / (64.0 * PI * s.powi(9)) * q * q * q
    }

    /// grad poly6 = g(r) x_ij with g = -945 / (32 pi s^9) (s^2 - r^2)^2.
    pub fn poly6_grad_factor(&self, r: f64) -> f64 {
        let s = self.s;
        if r >= s {
            return 0.0;
        }
        let q = s * s - r * r;
        -945.0 / (32.0 * PI * s.powi(9)) * q * q
    }

    /// lap poly6 = -945 / (32 pi s^9) (s^2 - r^2)(3 s^2 - 7 r^2).
    pub fn poly6_laplacian(&self, r: f64) -> f64 {
        let s = self.s;
        if r >= s {
            return 0.0;
        }
        -945.0 / (32.0 * PI * s.powi(9)) * (s * s - r * r) * (3.0 * s * s - 7.0 * r * r)
    }

    /// grad spiky = g(r) x_ij / r with g = -45 / (pi s^6) (s - r)^2 (0 at r = 0).
    pub fn spiky_grad_factor(&self, r: f64) -> f64 {
        let s = self.s;
        if r >= s || r <= 0.0 {
            return 0.0;
        }
        -45.0 / (PI * s.powi(6)) * (s - r) * (s - r) / r
    }

    /// lap of the viscosity kernel = 45 / (pi s^6) (s - r).
    pub fn viscosity_laplacian(&self, r: f64) -> f64 {
        let s = self.s;
        if r >= s {
            return 0.0;
        }
        45.0 / (PI * s.powi(6)) * (s - r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// poly6 integrates to one; its Laplacian integrates to zero (it is a divergence); the
    /// gradient factor matches a finite difference of poly6.
    #[test]
    fn poly6_is_normalised_and_consistent() {
        let k = Mueller { s: 0.1 };
        let n = 20000;
        let dr = k.s / n as f64;
        let (mut w, mut lap) = (0.0, 0.0);
        for i in 0..n {
            let r = (i as f64 + 0.5) * dr;
            w += 4.0 * PI * r * r * k.poly6(r) * dr;
            lap += 4.0 * PI * r * r * k.poly6_laplacian(r) * dr;
        }
        assert!((w - 1.0).abs() < 1e-6, "integral of poly6 = {w}");
        assert!(lap.abs() < 1e-4 * k.poly6(0.0), "integral of lap poly6 = {lap}");
        let r = 0.04;
        let fd = (k.poly6(r + 1e-7) - k.poly6(r - 1e-7)) / 2e-7;
        assert!((k.poly6_grad_factor(r) * r - fd).abs() < 1e-6 * fd.abs());
    }
}
