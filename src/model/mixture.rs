//! The single-velocity snow/air mixture of Dutykh, Acary-Robert & Bresch (2011), as the seed
//! thesis's section 3.2 writes it: a particle carries the snow volume fraction phi, and
//!
//! - material density rho(phi) = phi rho+ + (1 - phi) rho-;
//! - dynamic viscosity mu(phi) = phi rho+ nu+ + (1 - phi) rho- nu- = mu0 + nu_bar rho, with
//!   nu_bar = (nu+ rho+ - nu- rho-)/(rho+ - rho-), mu0 = rho+ rho- (nu- - nu+)/(rho+ - rho-);
//! - Fick mixing D rho/Dt = kappa lap(rho), kappa = 2 nu_bar by default;
//! - momentum terms kappa ((grad v)^T grad rho - grad v grad rho) = kappa grad(rho) x curl(v)
//!   and 2 kappa mu0 grad lap(log rho) (Dutykh's 2 nu_bar and 4 nu_bar mu0 at kappa = 2 nu_bar).
//!
//! mu0 and nu_bar are singular when rho+ = rho-: there the density is uniform whatever phi
//! is, so both momentum terms vanish identically and are not built; mu(phi) is always taken
//! from its direct form, which has no singularity; and kappa must then be given unless
//! nu+ = nu- (nu_bar = nu in that limit).

use serde::{Deserialize, Serialize};

/// Relative density difference below which the two phases count as equally dense.
pub const EQUAL_DENSITY: f64 = 1e-9;

/// The single-velocity snow/air mixture of Dutykh, Acary-Robert & Bresch (2011), the seed
/// thesis's section 3.2: each particle carries the snow volume fraction phi, its material
/// density is rho = phi rho+ + (1 - phi) rho-, its dynamic viscosity
/// mu = phi rho+ nu+ + (1 - phi) rho- nu- (= mu0 + nu_bar rho), and rho diffuses by Fick's
/// law, D rho/Dt = kappa lap(rho). Every term can be switched off, and is then not computed.
/// The scene's `[mixture]` table (scene re-exports it); [`MixtureParams::new`] derives the
/// coefficients from it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Mixture {
    /// Density of the heavy phase (snow) rho+ [kg/m^3].
    pub snow_density: f64,
    /// Kinematic viscosity of the heavy phase nu+ [m^2/s] (an effective, turbulent value for
    /// a flowing avalanche; the molecular value of air is 1.5e-5).
    pub snow_viscosity: f64,
    /// Density of the light phase (air) rho- [kg/m^3]; at most `snow_density`.
    pub air_density: f64,
    /// Kinematic viscosity of the light phase nu- [m^2/s].
    pub air_viscosity: f64,
    /// Fick diffusivity kappa [m^2/s]. Default 2 nu_bar, nu_bar = (nu+ rho+ - nu- rho-)/(rho+ - rho-),
    /// as in Dutykh et al. and the seed; required when rho+ = rho- and nu+ != nu- (nu_bar is
    /// then undefined).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub diffusivity: Option<f64>,
    /// Fick mixing of the density (off: phi is carried unchanged by each particle).
    #[serde(default = "default_true")]
    pub mixing: bool,
    /// The velocity-gradient/density-gradient coupling 2 nu_bar ((grad v)^T grad rho - grad v grad rho)
    /// of the momentum equation (seed section 3.3.3.3).
    #[serde(default = "default_true")]
    pub coupling: bool,
    /// The pressure correction -4 nu_bar mu0 grad lap(log rho) of the momentum equation.
    #[serde(default = "default_true")]
    pub log_laplacian: bool,
    /// Fill the domain outside the fluid blocks with air (phi = 0) particles, so a cloud has
    /// air to entrain. Off: the mixture flows into empty space, as in the seed thesis.
    #[serde(default)]
    pub ambient_air: bool,
}

fn default_true() -> bool {
    true
}

/// Resolved mixture coefficients (SI units).
#[derive(Clone, Debug, serde::Serialize, PartialEq)]
pub struct MixtureParams {
    /// Heavy-phase (snow) density rho+ [kg/m^3].
    pub rho_plus: f64,
    /// Light-phase (air) density rho- [kg/m^3].
    pub rho_minus: f64,
    pub nu_plus: f64,
    pub nu_minus: f64,
    /// nu_bar [m^2/s]; None when rho+ = rho- and nu+ != nu- (undefined).
    pub nu_bar: Option<f64>,
    /// mu0 [Pa s]; 0 when rho+ = rho-.
    pub mu0: f64,
    /// Fick diffusivity kappa [m^2/s] (0 when mixing is off).
    pub kappa: f64,
    /// Which terms run (a term whose coefficient is zero is off).
    pub mixing: bool,
    pub coupling: bool,
    pub log_laplacian: bool,
    /// Coefficient of kappa grad(rho) x curl(v) in rho Dv/Dt (moved to the right-hand side
    /// with a minus sign by the pass) [m^2/s].
    pub coupling_coef: f64,
    /// Coefficient c of -c grad lap(log rho) in rho Dv/Dt [Pa m^2].
    pub log_laplacian_coef: f64,
    /// phi at or above which a particle is dense core / cloud (diagnostics).
    pub core_phi: f64,
    pub cloud_phi: f64,
}

impl MixtureParams {
    /// Derives the coefficients; `largest_phi` is the largest initial phi (the default core
    /// and cloud thresholds are 50 % and 1 % of it). An error is one line naming the scene key to change.
    pub fn new(m: &Mixture, core_phi: Option<f64>, cloud_phi: Option<f64>, largest_phi: f64) -> Result<MixtureParams, String> {
        let (rp, rm, np, nm) = (m.snow_density, m.air_density, m.snow_viscosity, m.air_viscosity);
        let equal = (rp - rm).abs() <= EQUAL_DENSITY * rp;
        let (nu_bar, mu0) = if equal {
            ((np == nm).then_some(np), 0.0)
        } else {
            (Some((np * rp - nm * rm) / (rp - rm)), rp * rm * (nm - np) / (rp - rm))
        };
        let kappa = match (m.diffusivity, nu_bar) {
            (Some(k), _) => k,
            (None, Some(nb)) if nb >= 0.0 => 2.0 * nb,
            (None, Some(nb)) => {
                return Err(format!(
                    "mixture: nu_bar = (nu+ rho+ - nu- rho-)/(rho+ - rho-) = {nb:.4e} m^2/s is negative, so the default diffusivity 2 nu_bar would un-mix the phases; raise mixture.snow_viscosity above {:.3e} or set mixture.diffusivity",
                    nm * rm / rp
                ));
            }
            (None, None) if m.mixing => {
                return Err(format!(
                    "mixture: snow_density = air_density = {rp} with different viscosities leaves nu_bar (and the default diffusivity 2 nu_bar) undefined; set mixture.diffusivity in m^2/s"
                ));
            }
            (None, None) => 0.0,
        };
        let mixing = m.mixing && kappa > 0.0;
        let coupling = m.coupling && !equal && kappa > 0.0;
        let log_laplacian = m.log_laplacian && !equal && kappa > 0.0 && mu0 != 0.0;
        // Thresholds relative to the release's phi (to pure snow when there is no snow).
        let base = if largest_phi > 0.0 { largest_phi } else { 1.0 };
        let core_phi = core_phi.unwrap_or(0.5 * base);
        let cloud_phi = cloud_phi.unwrap_or(0.01 * base);
        if cloud_phi >= core_phi {
            return Err(format!(
                "output.cloud_phi = {cloud_phi} must be below output.core_phi = {core_phi} (defaults: 1 % and 50 % of the largest initial phi)"
            ));
        }
        Ok(MixtureParams {
            rho_plus: rp,
            rho_minus: rm,
            nu_plus: np,
            nu_minus: nm,
            nu_bar,
            mu0,
            kappa: if mixing { kappa } else { 0.0 },
            mixing,
            coupling,
            log_laplacian,
            coupling_coef: if coupling { kappa } else { 0.0 },
            log_laplacian_coef: if log_laplacian { 2.0 * kappa * mu0 } else { 0.0 },
            core_phi,
            cloud_phi,
        })
    }

    /// Material density rho(phi) [kg/m^3].
    pub fn density(&self, phi: f64) -> f64 {
        self.rho_minus + phi * (self.rho_plus - self.rho_minus)
    }

    /// Dynamic viscosity mu(phi) [Pa s], in the direct form (no singularity at rho+ = rho-).
    pub fn viscosity(&self, phi: f64) -> f64 {
        phi * self.rho_plus * self.nu_plus + (1.0 - phi) * self.rho_minus * self.nu_minus
    }

    /// Largest kinematic viscosity mu/rho over phi in [lo, hi] (mu/rho is monotone in phi,
    /// a ratio of two linear functions, so an end point).
    pub fn max_kinematic_viscosity(&self, lo: f64, hi: f64) -> f64 {
        let nu = |phi: f64| self.viscosity(phi) / self.density(phi);
        nu(lo).max(nu(hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mix(rp: f64, rm: f64, np: f64, nm: f64) -> Mixture {
        Mixture {
            snow_density: rp,
            snow_viscosity: np,
            air_density: rm,
            air_viscosity: nm,
            diffusivity: None,
            mixing: true,
            coupling: true,
            log_laplacian: true,
            ambient_air: false,
        }
    }

    #[test]
    fn mu0_and_nu_bar_reproduce_the_direct_viscosity() {
        let m = MixtureParams::new(&mix(90.0, 5.0, 1e-3, 1.5e-5), None, None, 1.0).unwrap();
        for phi in [0.0, 0.3, 1.0] {
            let rho = m.density(phi);
            let affine = m.mu0 + m.nu_bar.unwrap() * rho;
            assert!((affine - m.viscosity(phi)).abs() <= 1e-12 * m.viscosity(phi).abs().max(1e-12));
        }
        assert_eq!(m.kappa, 2.0 * m.nu_bar.unwrap());
        assert!(m.coupling && m.log_laplacian && m.mixing);
    }

    #[test]
    fn equal_densities_have_no_singularity() {
        // Same viscosity: nu_bar = nu, the momentum terms vanish and are not built.
        let m = MixtureParams::new(&mix(100.0, 100.0, 1e-3, 1e-3), None, None, 1.0).unwrap();
        assert_eq!(m.nu_bar, Some(1e-3));
        assert_eq!((m.coupling, m.log_laplacian, m.mu0), (false, false, 0.0));
        assert_eq!(m.kappa, 2e-3);
        // Different viscosities: nu_bar undefined, diffusivity required.
        let e = MixtureParams::new(&mix(100.0, 100.0, 1e-3, 1e-5), None, None, 1.0).unwrap_err();
        assert!(e.contains("mixture.diffusivity"), "{e}");
        let mut with = mix(100.0, 100.0, 1e-3, 1e-5);
        with.diffusivity = Some(1e-4);
        assert_eq!(MixtureParams::new(&with, None, None, 1.0).unwrap().kappa, 1e-4);
    }

    #[test]
    fn negative_nu_bar_is_refused() {
        let e = MixtureParams::new(&mix(90.0, 5.0, 1e-7, 1.5e-5), None, None, 1.0).unwrap_err();
        assert!(e.contains("negative") && e.contains("mixture.snow_viscosity"), "{e}");
    }
}
