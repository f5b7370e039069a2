//! SPH smoothing kernels in 3-D or 2-D, support radius 2h for both. The shape is the same
//! in either dimension; only the normalisation alpha_D and the rest lattice (simple cubic
//! or square) change.
//!
//! Mirrored by `shaders/shared/kernel_wendland_c2.wgsl` and `shaders/shared/kernel_cubic_spline.wgsl`.

use super::KernelKind;
use std::f64::consts::PI;

/// A kernel at a fixed smoothing length h.
#[derive(Clone, Copy, Debug)]
pub struct Kernel {
    pub kind: KernelKind,
    pub h: f64,
    /// 3 or 2: the dimension it is normalised in.
    pub dims: u32,
    /// Normalisation alpha_D so that the kernel integrates to one.
    pub norm: f64,
}

impl Kernel {
    /// The kernel normalised in `dims` dimensions (3, or 2 for a scene in the x-y plane).
    pub fn new(kind: KernelKind, h: f64, dims: u32) -> Kernel {
        let norm = match (kind, dims) {
            (KernelKind::WendlandC2, 2) => 7.0 / (4.0 * PI * h * h),
            (KernelKind::CubicSpline, 2) => 10.0 / (7.0 * PI * h * h),
            (KernelKind::WendlandC2, _) => 21.0 / (16.0 * PI * h * h * h),
            (KernelKind::CubicSpline, _) => 1.0 / (PI * h * h * h),
        };
        Kernel { kind, h, dims, norm }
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

    /// Sum of W over a full rest lattice of spacing `dx` (simple cubic, or square in 2-D),
    /// self included. Particles get volume 1 / (this sum) so that a full lattice starts
    /// exactly at rest density.
    pub fn lattice_sum(&self, dx: f64) -> f64 {
        self.sum_over_lattice(dx, |r, _| self.w(r))
    }

    /// Sum of `f(r, y)` over the rest lattice points of spacing `dx` within the support
    /// (self included, r = 0), y being the point's second coordinate: the simple-cubic
    /// lattice, or its z = 0 plane in 2-D.
    fn sum_over_lattice(&self, dx: f64, f: impl Fn(f64, f64) -> f64) -> f64 {
        let n = (self.support() / dx).ceil() as i64;
        let nz = if self.dims == 2 { 0 } else { n };
        let mut sum = 0.0;
        for i in -n..=n {
            for j in -n..=n {
                for k in -nz..=nz {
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

    /// Both kernels must integrate to one, over the volume in 3-D and over the plane in
    /// 2-D, and dW/dr must be the derivative of W.
    #[test]
    fn normalised_and_consistent() {
        for (kind, dims) in [(KernelKind::WendlandC2, 3), (KernelKind::CubicSpline, 3), (KernelKind::WendlandC2, 2), (KernelKind::CubicSpline, 2)] {
            let k = Kernel::new(kind, 0.7, dims);
            let n = 20000;
            let dr = k.support() / n as f64;
            let mut integral = 0.0;
            for i in 0..n {
                let r = (i as f64 + 0.5) * dr;
                let shell = if dims == 2 { 2.0 * PI * r } else { 4.0 * PI * r * r };
                integral += shell * k.w(r) * dr;
            }
            // Midpoint rule on a smooth integrand: error ~ 1e-8 at 20000 intervals.
            assert!((integral - 1.0).abs() < 1e-6, "{kind:?} in {dims}-D integrates to {integral}");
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
        let k13 = Kernel::new(KernelKind::WendlandC2, 1.3 * dx, 3).laplacian_lattice_factor(dx);
        let k20 = Kernel::new(KernelKind::WendlandC2, 2.0 * dx, 3).laplacian_lattice_factor(dx);
        assert!((k13 - 0.9604).abs() < 1e-3, "{k13}");
        assert!(k20 > k13 && (k20 - 1.0).abs() < 0.015, "{k20}");
        let g13 = Kernel::new(KernelKind::WendlandC2, 1.3 * dx, 3).gradient_lattice_factor(dx);
        let g20 = Kernel::new(KernelKind::WendlandC2, 2.0 * dx, 3).gradient_lattice_factor(dx);
        assert!((g13 - 0.9697).abs() < 1e-3, "{g13}");
        assert!((g20 - 1.0).abs() < 0.003, "{g20}");
    }

    /// The lattice sum approximates 1/dx^D (the continuous integral) within a few percent,
    /// in 3-D and on the square lattice of 2-D.
    #[test]
    fn lattice_sum_close_to_continuum() {
        let dx = 0.01;
        for dims in [3, 2] {
            for kind in [KernelKind::WendlandC2, KernelKind::CubicSpline] {
                let k = Kernel::new(kind, 1.3 * dx, dims);
                let s = k.lattice_sum(dx) * dx.powi(dims as i32);
                assert!((s - 1.0).abs() < 0.03, "{kind:?} in {dims}-D: lattice sum * dx^D = {s}");
            }
        }
    }

    /// The 2-D operators' rest-lattice factors behave as the 3-D ones: below one at
    /// h/dx = 1.3 (gradient 0.964, Laplacian 0.953), and at the regulariser's level once the
    /// kernel is sampled finely: the gradient's tends to one, the Laplacian's to 0.984 (the
    /// 0.01 h^2 regulariser costs 1.6 % in 2-D, 1 % in 3-D: more of the 2-D integrand,
    /// r dr against r^2 dr, lies at small r; without it the factor is 0.998 at h/dx = 2).
    #[test]
    fn lattice_factors_in_2d() {
        let dx = 0.01;
        let at = |ratio: f64| Kernel::new(KernelKind::WendlandC2, ratio * dx, 2);
        let (g13, g20) = (at(1.3).gradient_lattice_factor(dx), at(2.0).gradient_lattice_factor(dx));
        let (l13, l20) = (at(1.3).laplacian_lattice_factor(dx), at(2.0).laplacian_lattice_factor(dx));
        assert!(g13 < 1.0 && g13 > 0.9 && (g20 - 1.0).abs() < 0.005, "gradient factor {g13}, {g20}");
        let l30 = at(3.0).laplacian_lattice_factor(dx);
        assert!(l13 < 1.0 && l13 > 0.9 && l20 > l13 && (l20 - 0.984).abs() < 0.002 && (l30 - 0.984).abs() < 0.002, "Laplacian factor {l13}, {l20}, {l30}");
    }
}
