//! Tait equation of state, p = B ((rho/rest)^gamma - 1) (Monaghan 1994; Becker & Teschner
//! 2007), with either one common stiffness B = rho0 c0^2 / gamma for every phase, rho0 the
//! heaviest, or each particle's own, B = rest c0^2 / gamma (`numerics.stiffness =
//! "per-phase"`; Rezavand, Zhang & Hu 2020), which gives every phase the sound speed c0.
//! Mirrored by `tait_pressure` and `tait_density` in `shaders/shared/common.wgsl`.

/// Tait parameters of one material.
#[derive(Clone, Copy, Debug)]
pub struct Tait {
    pub rho0: f64,
    pub b: f64,
    pub gamma: f64,
    /// Clamp negative pressure to zero (free-surface tension artefact of summation density).
    pub clamp: bool,
    /// Each rest density has its own stiffness, `b * rest / rho0`.
    pub per_phase: bool,
}

impl Tait {
    pub fn new(rho0: f64, c0: f64, gamma: f64, clamp: bool) -> Tait {
        Tait { rho0, b: rho0 * c0 * c0 / gamma, gamma, clamp, per_phase: false }
    }

    /// The stiffness B of a particle of rest density `rest`: the common one, or with
    /// `per_phase` rest c0^2 / gamma, so that its sound speed sqrt(gamma B / rest) is c0.
    pub fn stiffness(&self, rest: f64) -> f64 {
        if self.per_phase { self.b * (rest / self.rho0) } else { self.b }
    }

    /// Pressure from density.
    pub fn pressure(&self, rho: f64) -> f64 {
        self.pressure_at(rho, self.rho0)
    }

    /// Pressure of a particle of rest density `rest` at density rho: B ((rho/rest)^gamma - 1)
    /// with its [`Tait::stiffness`]. Under the common stiffness two phases at the same
    /// compression have the same pressure; per phase the light one is softer.
    pub fn pressure_at(&self, rho: f64, rest: f64) -> f64 {
        let p = self.stiffness(rest) * ((rho / rest).powf(self.gamma) - 1.0);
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
        m * self.stiffness(rest) / rest * (stored + 1.0 / s - 1.0)
    }

    /// Density from pressure (the inverse), used for wall particles (Adami et al. 2012).
    pub fn density(&self, p: f64) -> f64 {
        self.density_at(p, self.rho0)
    }

    /// The inverse of [`Tait::pressure_at`] for rest density `rest`.
    pub fn density_at(&self, p: f64, rest: f64) -> f64 {
        rest * (p / self.stiffness(rest) + 1.0).max(0.0).powf(1.0 / self.gamma)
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

    /// Per phase, a light particle's stiffness is scaled by its rest density, so its sound
    /// speed sqrt(gamma B / rest) is c0 (the common law gives c0 sqrt(rho0 / rest)); density
    /// and pressure stay each other's inverse and the energy the integral of p / rho^2.
    #[test]
    fn per_phase_stiffness_gives_every_rest_density_the_sound_speed_c0() {
        let (c0, gamma) = (20.0, 7.0);
        let common = Tait::new(1000.0, c0, gamma, false);
        let per = Tait { per_phase: true, ..common };
        for rest in [1000.0, 100.0, 1.0] {
            let c = (gamma * per.stiffness(rest) / rest).sqrt();
            assert!((c - c0).abs() < 1e-12 * c0, "rest {rest}: c = {c}");
            let c_common = (gamma * common.stiffness(rest) / rest).sqrt();
            assert!((c_common - c0 * (1000.0 / rest).sqrt()).abs() < 1e-9 * c_common);
            assert_eq!(per.pressure_at(rest, rest), 0.0);
            assert_eq!(per.internal_energy_at(0.5, rest, rest), 0.0);
            for s in [0.97, 1.02] {
                let rho = s * rest;
                let p = per.pressure_at(rho, rest);
                assert!((per.density_at(p, rest) - rho).abs() < 1e-9 * rho);
                let d = 1e-6 * rest;
                let de = (per.internal_energy_at(0.5, rho + d, rest) - per.internal_energy_at(0.5, rho - d, rest)) / (2.0 * d);
                let want = 0.5 * p / (rho * rho);
                assert!((de - want).abs() <= 1e-5 * want.abs(), "rest {rest} s {s}: {de} vs {want}");
            }
        }
        assert_eq!(per.pressure_at(1010.0, 1000.0), common.pressure_at(1010.0, 1000.0));
    }
}
