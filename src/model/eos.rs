//! Tait equation of state with a common stiffness, p = B ((rho/rho0)^gamma - 1),
//! B = rho0 c0^2 / gamma (Monaghan 1994; Becker & Teschner 2007).
//! Mirrored by `tait_pressure` and `tait_density` in `shaders/shared/common.wgsl`.

/// Tait parameters of one material.
#[derive(Clone, Copy, Debug)]
pub struct Tait {
    pub rho0: f64,
    pub b: f64,
    pub gamma: f64,
    /// Clamp negative pressure to zero (free-surface tension artefact of summation density).
    pub clamp: bool,
}

impl Tait {
    pub fn new(rho0: f64, c0: f64, gamma: f64, clamp: bool) -> Tait {
        Tait { rho0, b: rho0 * c0 * c0 / gamma, gamma, clamp }
    }

    /// Pressure from density.
    pub fn pressure(&self, rho: f64) -> f64 {
        self.pressure_at(rho, self.rho0)
    }

    /// Pressure of a particle of rest density `rest` at density rho, with the common
    /// stiffness B: B ((rho/rest)^gamma - 1). Two phases at the same compression have the
    /// same pressure, which keeps it continuous across their interface.
    pub fn pressure_at(&self, rho: f64, rest: f64) -> f64 {
        let p = self.b * ((rho / rest).powf(self.gamma) - 1.0);
        if self.clamp { p.max(0.0) } else { p }
    }

    /// Density from pressure (the inverse), used for wall particles (Adami et al. 2012).
    pub fn density(&self, p: f64) -> f64 {
        self.density_at(p, self.rho0)
    }

    /// The inverse of [`Tait::pressure_at`] for rest density `rest`.
    pub fn density_at(&self, p: f64, rest: f64) -> f64 {
        rest * (p / self.b + 1.0).max(0.0).powf(1.0 / self.gamma)
    }
}
