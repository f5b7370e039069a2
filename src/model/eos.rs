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

    /// Elastic (internal) energy of a particle of mass `m` and rest density `rest` at density
    /// rho: m times the integral of p/rho^2 drho from `rest` to rho, exact for this law
    /// (with the clamp, p = 0 below `rest` stores nothing). With s = rho/rest it is
    /// m B/rest [(s^(gamma-1) - 1)/(gamma - 1) + 1/s - 1] (ln s + 1/s - 1 for gamma = 1):
    /// the energy the pressure force exchanges with the motion, since with summation
    /// density that force is minus the gradient of the sum of these terms.
    /// Mirrored by `tait_energy` in `shaders/shared/common.wgsl`.
    pub fn internal_energy_at(&self, m: f64, rho: f64, rest: f64) -> f64 {
        let s = rho / rest;
        if self.clamp && s <= 1.0 {
            return 0.0;
        }
        let g1 = self.gamma - 1.0;
        let stored = if g1.abs() < 1e-12 { s.ln() } else { (s.powf(g1) - 1.0) / g1 };
        m * self.b / rest * (stored + 1.0 / s - 1.0)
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The energy is the integral of m p / rho^2: its derivative in rho, by central
    /// differences, is m p / rho^2 on both sides of the rest density, with and without the
    /// clamp, for gamma 7 and 1.
    #[test]
    fn internal_energy_is_the_integral_of_p_over_rho_squared() {
        for (gamma, clamp) in [(7.0, false), (7.0, true), (1.0, false)] {
            let t = Tait::new(1000.0, 20.0, gamma, clamp);
            let m = 0.3;
            assert_eq!(t.internal_energy_at(m, 1000.0, 1000.0), 0.0);
            for rho in [950.0, 990.0, 1001.0, 1010.0, 1050.0] {
                let d = 1e-3;
                let de = (t.internal_energy_at(m, rho + d, 1000.0) - t.internal_energy_at(m, rho - d, 1000.0)) / (2.0 * d);
                let want = m * t.pressure(rho) / (rho * rho);
                assert!((de - want).abs() <= 1e-6 * want.abs().max(1e-3), "gamma {gamma} clamp {clamp} rho {rho}: {de} vs {want}");
                assert!(t.internal_energy_at(m, rho, 1000.0) >= 0.0);
            }
        }
    }
}
