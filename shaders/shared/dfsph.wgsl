// What the divergence-free formulation's passes share (mirrors the constants and helpers
// of src/solver/cpu/dfsph.rs): the walls' mirror factor, the warm start, the gradient of a
// pair and the free-surface test. Imported by dfsph_factor, density_rate, pressure_push,
// wall_rise and dfsph_solve.

#import common
#import kernel

// A wall particle's share of its fluid neighbour's pressure in the pair term pi_i + pi_w
// (dfsph::WALL_MIRROR): the walls mirror the pressure; the density rate's wall term
// carries the same factor so that it stays the pressure push's transpose.
const WALL_MIRROR: f32 = 2.0;

// The share of the last step's pressure each solve starts from (dfsph::WARM_START).
const WARM_START: f32 = 1.0;

// The active set's passes before what is left negative is clamped (dfsph::ACTIVE_SET_PASSES).
const ACTIVE_SET_PASSES: u32 = 4u;

// grad W_ij = dW/dr (x_i - x_j) / r, d = x_i - x_j.
fn pair_gradient(d: vec3<f32>, r: f32) -> vec3<f32> {
    return kernel_dw(r) * d / r;
}

// Whether a particle of number density sigma is inside the fluid: kernel completeness
// m sigma / rho0 at least dfsph::SURFACE (its pressure is free; zero on the surface).
fn inside_fluid(sigma: f32) -> bool {
    return sigma >= P.dfsph_surface_sigma;
}
