//! SPH smoothing kernels in 3-D, support radius 2h for both.
//!
//! Mirrored by `shaders/shared/kernel_wendland_c2.wgsl` and `shaders/shared/kernel_cubic_spline.wgsl`.

use super::KernelKind;
use std::f64::consts::PI;

/// A kernel at a fixed smoothing length h.
#[derive(Clone, Copy, Debug)]
pub struct Kernel {
    pub kind: KernelKind,
    pub h: f64,
    /// Normalisation alpha_D so that the kernel integrates to one.
    pub norm: f64,
}

impl Kernel {
    pub fn new(kind: KernelKind, h: f64) -> Kernel {
        let norm = match kind {
            KernelKind::WendlandC2 => 21.0 / (16.0 * PI * h * h * h),
            KernelKind::CubicSpline => 1.0 / (PI * h * h * h),
        };
        Kernel { kind, h, norm }
    }

    /// Support radius (where W drops to zero).
    pub fn support(&self) -> f64 {
        2.0 * self.h
    }

    /// W(r).
    pub fn w(&self, r: f64) -> f64 {
        let q = r / self.h;
        if q >= 2.0 {
            return 0.0;
        }
        self.norm
            * match self.kind {
                KernelKind::WendlandC2 => {
                    let t = 1.0 - 0.5 * q;
                    t * t * t * t * (2.0 * q + 1.0)
                }
                KernelKind::CubicSpline => {
                    if q < 1.0 {
                        1.0 - 1.5 * q * q + 0.75 * q * q * q
                    } else {
                        let t = 2.0 - q;
                        0.25 * t * t * t
                    }
                }
            }
    }

    /// dW/dr (non-positive).
    pub fn dw_dr(&self, r: f64) -> f64 {
        let q = r / self.h;
        if q >= 2.0 {
            return 0.0;
        }
        self.norm / self.h
            * match self.kind {
                KernelKind::WendlandC2 => {
                    let t = 1.0 - 0.5 * q;
                    -5.0 * q * t * t * t
                }
                KernelKind::CubicSpline => {
                    if q < 1.0 {
                        -3.0 * q + 2.25 * q * q
                    } else {
                        let t = 2.0 - q;
                        -0.75 * t * t
                    }
                }
            }
    }

    /// Sum of W over a full simple-cubic lattice of spacing `dx`, self included. Particles
    /// get volume 1 / (this sum) so that a full lattice starts exactly at rest density.
    pub fn lattice_sum(&self, dx: f64) -> f64 {
        self.sum_over_lattice(dx, |r, _| self.w(r))
    }

    /// Sum of `f(r, y)` over the simple-cubic lattice points of spacing `dx` within the
    /// support (self included, r = 0), y being the point's second coordinate.
    fn sum_over_lattice(&self, dx: f64, f: impl Fn(f64, f64) -> f64) -> f64 {
        let n = (self.support() / dx).ceil() as i64;
        let mut sum = 0.0;
        for i in -n..=n {
            for j in -n..=n {
                for k in -n..=n {
                    let r = dx * ((i * i + j * j + k * k) as f64).sqrt();
                    sum += f(r, dx * j as f64);
                }
            }
        }
        sum
    }
}

impl Kernel {
    /// What the SPH gradient -sum_j V_j (f_j - f_i) grad_i W_ij gives for a field with unit
    /// gradient on the rest lattice of spacing `dx` (0.970 for Wendland C2 at h/dx = 1.3):
    /// the lattice sum of the kernel gradient's first moment falls short of the continuum's
    /// one. The pressure force is divided by this factor so that a linear pressure field
    /// (hydrostatics) is balanced exactly on the rest lattice; being one constant for all
    /// pairs, the force stays antisymmetric and momentum is conserved.
    pub fn gradient_lattice_factor(&self, dx: f64) -> f64 {
        // f = y at the origin: f_j - f_i = y_j, grad_i W_ij . e_y = -y_j W'(r)/r.
        let sum = self.sum_over_lattice(dx, |r, y| if r > 0.0 { -y * y * self.dw_dr(r) / r } else { 0.0 });
        sum / self.lattice_sum(dx)
    }

    /// What the Morris/Brookshaw Laplacian, 2 sum_j V_j (x_ij . grad W)/(r^2 + 0.01 h^2)
    /// (f_i - f_j), gives for a field with unit Laplacian on the rest lattice of spacing
    /// `dx` (volume 1/lattice_sum). Below one at small h/dx (0.960 for Wendland C2 at
    /// h/dx = 1.3): the kernel is too coarsely sampled. Dividing the operator by this factor
    /// makes it exact for quadratic fields on the rest lattice, the global counterpart of
    /// the per-particle correction of Fatehi & Manzari (2011).
    pub fn laplacian_lattice_factor(&self, dx: f64) -> f64 {
        let eta2 = 0.01 * self.h * self.h;
        // Laplacian of f = y^2 / 2 at the origin: f_i - f_j = -y_j^2 / 2.
        let sum = self.sum_over_lattice(dx, |r, y| if r > 0.0 { -r * self.dw_dr(r) * y * y / (r * r + eta2) } else { 0.0 });
        sum / self.lattice_sum(dx)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both kernels must integrate to one and dW/dr must be the derivative of W.
    #[test]
    fn normalised_and_consistent() {
        for kind in [KernelKind::WendlandC2, KernelKind::CubicSpline] {
            let k = Kernel::new(kind, 0.7);
            let n = 20000;
            let dr = k.support() / n as f64;
            let mut integral = 0.0;
            for i in 0..n {
                let r = (i as f64 + 0.5) * dr;
                integral += 4.0 * PI * r * r * k.w(r) * dr;
            }
            // Midpoint rule on a smooth integrand: error ~ 1e-8 at 20000 intervals.
            assert!((integral - 1.0).abs() < 1e-6, "{kind:?} integrates to {integral}");
            for i in 1..40 {
                let r = i as f64 * 0.035;
                let e = 1e-6;
                let fd = (k.w(r + e) - k.w(r - e)) / (2.0 * e);
                assert!((fd - k.dw_dr(r)).abs() < 1e-6 * k.norm, "{kind:?} dW/dr at r={r}");
            }
        }
    }

    /// The Laplacian factor tends to one as the kernel is sampled more finely (the 0.01 h^2
    /// regulariser leaves ~1 % below one).
    #[test]
    fn laplacian_factor_converges() {
        let dx = 0.01;
        let k13 = Kernel::new(KernelKind::WendlandC2, 1.3 * dx).laplacian_lattice_factor(dx);
        let k20 = Kernel::new(KernelKind::WendlandC2, 2.0 * dx).laplacian_lattice_factor(dx);
        assert!((k13 - 0.9604).abs() < 1e-3, "{k13}");
        assert!(k20 > k13 && (k20 - 1.0).abs() < 0.015, "{k20}");
        let g13 = Kernel::new(KernelKind::WendlandC2, 1.3 * dx).gradient_lattice_factor(dx);
        let g20 = Kernel::new(KernelKind::WendlandC2, 2.0 * dx).gradient_lattice_factor(dx);
        assert!((g13 - 0.9697).abs() < 1e-3, "{g13}");
        assert!((g20 - 1.0).abs() < 0.003, "{g20}");
    }

    /// The lattice sum approximates 1/dx^3 (the continuous integral) within a few percent.
    #[test]
    fn lattice_sum_close_to_continuum() {
        let dx = 0.01;
        for kind in [KernelKind::WendlandC2, KernelKind::CubicSpline] {
            let k = Kernel::new(kind, 1.3 * dx);
            let s = k.lattice_sum(dx) * dx * dx * dx;
            assert!((s - 1.0).abs() < 0.03, "{kind:?}: lattice sum * dx^3 = {s}");
        }
    }
}
