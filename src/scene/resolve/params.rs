//! Deriving the model parameters from the lattice and the fluid placed on it.
//!
//! Some parameters depend on the particles, not only on the scene: the sound speed on the
//! height and speed of what moves, the reference and lightest density on the range of
//! snow fractions. That is why this step runs last.

use super::fluid::Fluid;
use super::lattice::Lattice;
use super::{dot, norm, normalize};
use crate::model::{MixtureParams, Params};
use crate::scene::{Formulation, Scene};
use crate::{Error, Result};

/// The model parameters of a run: spacing and kernel from the lattice, the sound speed
/// ([`sound_speed`]), densities and viscosities from the material or the mixture over the
/// placed fluid's phi range, the thesis formulation's fixed step, and the per-particle
/// volume and mass at rest density on the lattice.
pub(super) fn derive(scene: &Scene, lat: Lattice, fluid: &Fluid) -> Result<Params> {
    let Lattice { dims, dx, dmax, h, kernel, wall_layers, terrain_wall_layers, grid, ambient, .. } = lat;
    let d = &scene.domain;
    let num = &scene.numerics;
    let g = scene.gravity.acceleration();
    let c0 = match num.sound_speed {
        Some(c) => c,
        None => sound_speed(scene, dx, ambient, g, fluid)?,
    };

    let volume0 = 1.0 / kernel.lattice_sum(dx);
    let (phi_lo, phi_hi) = fluid.phi.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &p| (lo.min(p), hi.max(p)));
    let mixture = match &scene.mixture {
        Some(m) => Some(MixtureParams::new(m, scene.output.core_phi, scene.output.cloud_phi, phi_hi).map_err(Error::input)?),
        None => None,
    };
    // The common Tait stiffness is set by the heaviest particle; the lightest then has the
    // largest sound speed, c0 sqrt(rho0 / rho_min), which sets the CFL step.
    let (rho0, rho_min, nu_max) = match &mixture {
        Some(m) => (m.density(phi_hi), m.density(phi_lo), m.max_kinematic_viscosity(phi_lo, phi_hi)),
        None => (scene.material.density, scene.material.density, scene.material.viscosity),
    };
    // Per phase, every particle's sound speed is c0.
    let per_phase = num.stiffness == crate::model::Stiffness::PerPhase;
    let c_max = if rho_min < rho0 && !per_phase { c0 * (rho0 / rho_min).sqrt() } else { c0 };
    let (up, floor) = up_and_floor(g, &d.min, &dmax);
    let fixed_dt = match num.formulation {
        Formulation::Powder | Formulation::Dfsph => 0.0,
        Formulation::Thesis => num.time_step.unwrap_or(num.cfl * h / c_max),
    };
    let max_speed = num.max_speed.unwrap_or(c0);
    let reference_density = match (num.reference_pressure, &mixture) {
        (crate::model::ReferencePressure::Ambient, Some(m)) => {
            if let Some(a) = (0..3).find(|&a| d.periodic[a] && g[a] != 0.0) {
                return Err(Error::input(format!(
                    "numerics.reference_pressure = \"ambient\" with gravity along the periodic axis {}: the ambient's hydrostatic pressure is not periodic; remove reference_pressure or make that axis walled",
                    ["x", "y", "z"][a]
                )));
            }
            m.density(0.0)
        }
        _ => 0.0,
    };
    Ok(Params {
        dimensions: dims as u32,
        dx,
        kernel: num.kernel,
        h,
        formulation: num.formulation,
        dfsph: (num.formulation == Formulation::Dfsph).then(|| num.dfsph.unwrap_or_default()),
        fixed_dt,
        rho0,
        nu: scene.material.viscosity,
        mixture,
        nu_max,
        c_max,
        up,
        floor,
        alpha: num.artificial_viscosity,
        riemann: num.dissipation == Some(crate::model::Dissipation::Riemann),
        shifting: num.shifting == crate::model::Shifting::DeltaPlus,
        continuity: num.density == crate::model::Density::Continuity,
        density_diffusion: if num.density == crate::model::Density::Continuity { num.density_diffusion } else { 0.0 },
        per_phase_stiffness: per_phase,
        reference_density,
        c0,
        gamma: num.eos_exponent,
        clamp_negative_pressure: num.clamp_negative_pressure,
        pressure_force: num.pressure_force,
        gravity: g,
        gravity_ramp: scene.gravity.ramp_time,
        cfl: num.cfl,
        max_speed,
        max_speed_scales: num.max_speed.is_none() && scene.mixture.is_some() && !per_phase,
        domain_min: d.min,
        domain_max: dmax,
        periodic: d.periodic,
        slip: scene.walls.slip,
        friction: scene.walls.friction,
        turbulent_drag: if scene.walls.voellmy_xi > 0.0 {
            g.iter().map(|c| c * c).sum::<f64>().sqrt() / scene.walls.voellmy_xi
        } else {
            0.0
        },
        volume0,
        mass: rho0 * volume0,
        laplacian_factor: kernel.laplacian_lattice_factor(dx),
        gradient_factor: kernel.gradient_lattice_factor(dx),
        front_dir: normalize(scene.output.front_direction),
        grid,
        wall_layers,
        terrain_wall_layers,
    })
}

/// The sound speed when the scene gives none: `sound_speed_factor` times the largest speed
/// expected, the free-fall speed over the height of what moves or the fastest initial
/// velocity, whichever is larger, so the fluid stays weakly compressible. What moves is the
/// release, not the ambient air (all of it if there is no snow at all). An error without
/// gravity and initial velocity, where no speed can be expected.
fn sound_speed(scene: &Scene, dx: f64, ambient: bool, g: [f64; 3], fluid: &Fluid) -> Result<f64> {
    let gmag = norm(g);
    let (fluid_pos, fluid_vel, fluid_phi) = (&fluid.pos, &fluid.vel, &fluid.phi);
    let down = if gmag > 0.0 { g.map(|c| c / gmag) } else { [0.0; 3] };
    let release_only = ambient && fluid_phi.iter().any(|&p| p > 0.0);
    let moving = || (0..fluid_pos.len()).filter(move |&i| !release_only || fluid_phi[i] > 0.0);
    let (lo, hi) = moving().fold((f64::MAX, f64::MIN), |(lo, hi), i| {
        let z = -dot(fluid_pos[i], down);
        (lo.min(z), hi.max(z))
    });
    let height = if gmag > 0.0 && hi >= lo { hi - lo + dx } else { 0.0 };
    let v0 = moving().map(|i| norm(fluid_vel[i])).fold(0.0, f64::max);
    let vmax = (2.0 * gmag * height).sqrt().max(v0);
    if vmax <= 0.0 {
        return Err(Error::input(
            "numerics.sound_speed: no gravity and no initial velocity, so it cannot be derived; set numerics.sound_speed in m/s",
        ));
    }
    Ok(scene.numerics.sound_speed_factor * vmax)
}

/// The domain axis most opposed to gravity, as a unit vector (+y without gravity), and the
/// height of the domain's floor along it.
fn up_and_floor(g: [f64; 3], dmin: &[f64; 3], dmax: &[f64; 3]) -> ([f64; 3], f64) {
    let a = (0..3).max_by(|&i, &j| g[i].abs().total_cmp(&g[j].abs()).then(j.cmp(&i))).unwrap_or(1);
    let a = if g[a] == 0.0 { 1 } else { a };
    let mut up = [0.0; 3];
    if g[a] > 0.0 {
        up[a] = -1.0;
        (up, -dmax[a])
    } else {
        up[a] = 1.0;
        (up, dmin[a])
    }
}
