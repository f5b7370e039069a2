// The declarations every SPH pass shares: the parameter block `P` at binding 0, the wall
// state and clock records, the dispatch index, the gravity ramp, the equation of state and the
// mixture's per-particle material. Mirrors src/model (params, eos, mixture); `Params`,
// `Clock` are laid out as GpuParams and GpuClock in src/solver/gpu/params.rs (checked member
// by member by tests/shaders.rs). Imported (`#import common`) by every pass but the radix sort.

#import dispatch

struct Params {
    n_fluid: u32,
    n_wall: u32,
    n_cells: u32,
    no_slip: u32,
    dims: vec4<u32>,
    periodic: vec4<u32>,
    off_lo: vec4<i32>,
    off_hi: vec4<i32>,
    grid_origin: vec4<f32>,
    cell_size: vec4<f32>,
    domain_min: vec4<f32>,
    domain_max: vec4<f32>,
    domain_len: vec4<f32>,
    gravity: vec4<f32>,
    front_dir: vec4<f32>,
    up: vec4<f32>,        // against gravity along a domain axis (cloud height)
    h: f32,
    kernel_norm: f32,
    mass: f32,
    volume0: f32,
    rho0: f32,
    eos_b: f32,
    gamma: f32,
    c0: f32,
    mu: f32,          // rho0 nu / laplacian lattice factor
    alpha: f32,
    cfl: f32,
    max_speed: f32,
    nu: f32,          // largest kinematic viscosity (viscous step limit)
    wall_thickness: f32,
    clamp_negative: u32,
    support2: f32,
    gravity_ramp: f32,
    pressure_scale: f32, // 1 / gradient lattice factor
    // The snow/air mixture (src/model/mixture.rs); two_phase = 0 for a single-phase fluid.
    two_phase: u32,
    rho_plus: f32,
    rho_minus: f32,
    mu_plus: f32,     // rho+ nu+ / laplacian lattice factor
    mu_minus: f32,    // rho- nu- / laplacian lattice factor
    kappa: f32,
    coupling_coef: f32,
    loglap_coef: f32,
    c_max: f32,       // largest sound speed (CFL limit)
    core_phi: f32,
    cloud_phi: f32,
    floor: f32,
    lap_scale: f32,   // 1 / laplacian lattice factor
    mix_coef: f32,    // 2 kappa / (V0 f_L)
    max_speed_scales: u32, // the speed limit scales with the particle's sound speed
    friction: f32,    // Coulomb coefficient of the bed (basal_friction.wgsl)
    conservative: u32, // 1: variational pair pressure, summation walls (numerics.pressure_force)
    riemann: u32,     // 1: Riemann dissipation on approaching pairs (forces.wgsl)
    shifting: u32,    // 1: delta-plus particle shifting (shared/shifting.wgsl)
    inv_w_dx: f32,    // 1 / W(dx)
    shift_scale: f32, // cfl (2h)^2 / c0: the shift's D per unit of the largest speed
    shift_cap: f32,   // the largest shift of one step [m]
    per_phase: u32,   // 1: each particle's own Tait stiffness rest c0^2 / gamma (numerics.stiffness)
    reference_density: f32, // rho of the ambient whose hydrostatic pressure the force leaves out; 0: none
    turbulent_drag: f32, // Voellmy's g / xi of the bed (basal_friction.wgsl); 0: none
    continuity: u32,  // 1: the density rides in vel.w, integrated by continuity.wgsl
    diffusion_coef: f32, // its density diffusion delta h c0
    hydrostatic_coef: f32, // rho0 / c0^2: the hydrostatic density gradient per unit of g . dx
    dfsph: u32,       // 1: the divergence-free formulation (forces.wgsl leaves the pressure to its solves)
    dfsph_cfl_dx: f32, // its step limit cfl dx / max |v| (reduce_finish.wgsl, dfsph_dt)
    dfsph_rest_dt: f32, // its step at rest, cfl h / c0
    dfsph_factor_floor: f32, // 1e-12 m^2 / h^(2 dims + 2): below it alpha = 0 (dfsph_factor.wgsl)
    dfsph_density_error: f32, // the solves' tolerances and iteration limit ([numerics.dfsph])
    dfsph_divergence_error: f32,
    dfsph_max_iterations: u32,
    dfsph_surface_sigma: f32, // SURFACE rho0 / m: a number density below it is a free surface
    _pad3: u32,       // to a multiple of 16 bytes
    _pad4: u32,
}

// Wall particle state written by wall_pressure.wgsl: ghost velocity and pressure in
// `vel_p`, density in `rho.x`, the extrapolated phi in `rho.y`, the volume the fluid sees
// in `rho.z` (the rest volume, or 1/sigma_w for summation walls).
struct WallState {
    vel_p: vec4<f32>,
    rho: vec4<f32>,
}

// The step clock, kept on the GPU so a batch of steps needs no readback. The CPU sets
// `remaining` (time to the next sample) before a batch; reduce_finish.wgsl picks each dt.
// Mirrors the Advance struct in src/solver/mod.rs.
struct Clock {
    remaining: f32,
    elapsed: f32,
    dt: f32,
    last_dt: f32,
    steps: u32,
    fail_code: u32,
    fail_id: u32,
    fail_steps: u32,
    t0: f32,        // simulation time at the start of the batch
    speed_max: f32, // the step's largest fluid speed (reduce_finish; the particle shift)
    density_tolerance: f32, // the density solve's for this step (reduce_finish, dfsph::density_tolerance)
    _pad2: u32,
}

@group(0) @binding(0) var<uniform> P: Params;

const WG: u32 = 64u;

// Linear invocation index under the 2-D dispatch convention of gpu/context.rs.
fn linear_index(gid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return gid.x + gid.y * nwg.x * WG;
}

// Gravity at time t, switched on over P.gravity_ramp (mirrors Params::gravity_at).
fn gravity_at(t: f32) -> vec3<f32> {
    if (P.gravity_ramp <= 0.0 || t >= P.gravity_ramp) { return P.gravity.xyz; }
    let s = max(t / P.gravity_ramp, 0.0);
    return P.gravity.xyz * (0.5 * (1.0 - cos(3.14159265358979 * s)));
}

// The ambient's hydrostatic pressure at x under gravity g, measured from the domain corner
// highest against gravity, which the pressure force leaves out with
// numerics.reference_pressure = "ambient"; 0 otherwise (Params::reference_pressure).
fn reference_pressure(g: vec3<f32>, x: vec3<f32>) -> f32 {
    if (P.reference_density == 0.0) { return 0.0; }
    let top = select(P.domain_min.xyz, P.domain_max.xyz, g < vec3<f32>(0.0));
    return P.reference_density * dot(g, x - top);
}

// The share of its weight a particle of volume v and mass m feels: its buoyant weight
// under the ambient reference pressure (Params::buoyant_share).
fn buoyant_share(v: f32, m: f32) -> f32 {
    return 1.0 - P.reference_density * v / m;
}

// The Tait stiffness of a particle of rest density `rest` (Tait::stiffness): the common
// one, or per phase scaled by rest / rho0 so that its sound speed is c0.
fn tait_b(rest: f32) -> f32 {
    if (P.per_phase != 0u) { return P.eos_b * (rest / P.rho0); }
    return P.eos_b;
}

// Tait pressure of a particle of rest density `rest` (Tait::pressure_at).
fn tait_pressure_at(rho: f32, rest: f32) -> f32 {
    var p = tait_b(rest) * (pow(rho / rest, P.gamma) - 1.0);
    if (P.clamp_negative != 0u) {
        p = max(p, 0.0);
    }
    return p;
}

// Elastic energy m * integral of p/rho^2 drho from rest to rho (Tait::internal_energy_at).
// With x = rho/rest - 1 the bracket (s^(g-1) - 1)/(g - 1) + 1/s - 1 cancels to O(x^2) in f32,
// so small compressions use its Taylor series to x^4 (relative error below x^3).
// `clamp`: the law is clamped at p = 0 (the scene's clamp for fluid, always for walls).
fn tait_energy(m: f32, rho: f32, rest: f32, clamp: bool) -> f32 {
    let x = rho / rest - 1.0;
    if (clamp && x <= 0.0) { return 0.0; }
    let g1 = P.gamma - 1.0;
    var e: f32;
    if (abs(x) < 0.02) {
        let c2 = 0.5 * (g1 + 1.0);
        let c3 = ((g1 - 1.0) * (g1 - 2.0) - 6.0) / 6.0;
        let c4 = (g1 - 1.0) * (g1 - 2.0) * (g1 - 3.0) / 24.0 + 1.0;
        e = x * x * (c2 + x * (c3 + x * c4));
    } else if (abs(g1) < 1e-6) {
        e = log(1.0 + x) + 1.0 / (1.0 + x) - 1.0;
    } else {
        e = (pow(1.0 + x, g1) - 1.0) / g1 + 1.0 / (1.0 + x) - 1.0;
    }
    return m * tait_b(rest) / rest * e;
}

fn tait_density_at(p: f32, rest: f32) -> f32 {
    return rest * pow(max(p / tait_b(rest) + 1.0, 0.0), 1.0 / P.gamma);
}

// The mixture's per-particle material (Params::rest_density, particle_mass, viscosity):
// phi rides in the w component of the velocity, so the sort moves it for free.
fn rest_density(phi: f32) -> f32 {
    if (P.two_phase == 0u) { return P.rho0; }
    return P.rho_minus + phi * (P.rho_plus - P.rho_minus);
}

fn particle_mass(phi: f32) -> f32 {
    if (P.two_phase == 0u) { return P.mass; }
    return P.volume0 * (P.rho_minus + phi * (P.rho_plus - P.rho_minus));
}

// The divergence limit on a particle's speed (Params::speed_limit).
fn speed_limit(phi: f32) -> f32 {
    if (P.max_speed_scales == 0u) { return P.max_speed; }
    return P.max_speed * sqrt(P.rho0 / rest_density(phi));
}

// Sound speed of a particle with snow fraction phi: c0 per phase, c0 sqrt(rho0 / rest)
// under the common stiffness (Params::sound_speed).
fn sound_speed(phi: f32) -> f32 {
    if (P.per_phase != 0u) { return P.c0; }
    return P.c0 * sqrt(P.rho0 / rest_density(phi));
}

// How much a fluid neighbour of rest density rest_j counts in the number density of a
// particle of rest density rest_i, per phase in a mixture: min(1, m_j/m_i)
// (Params::density_weight).
fn density_weight(rest_i: f32, rest_j: f32) -> f32 {
    return min(rest_j / rest_i, 1.0);
}

// How unlike two materials are, |rest_a - rest_b| / (rest_a + rest_b), per phase in a
// mixture; 0 otherwise (Params::unlikeness).
fn unlikeness(rest_a: f32, rest_b: f32) -> f32 {
    if (P.per_phase == 0u || P.two_phase == 0u) { return 0.0; }
    return abs(rest_a - rest_b) / (rest_a + rest_b);
}

// Dynamic viscosity over the Laplacian's lattice factor.
fn particle_mu(phi: f32) -> f32 {
    if (P.two_phase == 0u) { return P.mu; }
    return phi * P.mu_plus + (1.0 - phi) * P.mu_minus;
}
