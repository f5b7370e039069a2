// The push of a pressure field pi = p / rho^2 per unit dt (mirrors pressure_push in
// src/solver/cpu/dfsph.rs): (sum_j m (pi_i + pi_j) grad W_ij + sum_w m WALL_MIRROR pi_i
// grad W_iw) / f_G, for every fluid particle; the pressure changes the velocities by -dt
// times it. The walls mirror the particle's pressure (pi_w = pi_i, counted twice: the
// module doc of dfsph.rs); their hydrostatic rise is the fixed force of wall_rise.wgsl.
// density_rate.wgsl is its transpose. The pass is bound twice: to the solve's pressure
// and to the conjugate gradients' search direction.

#import common
#import kernel
#import fluid_cells
#import wall_cells
#import dfsph

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> cells: array<u32>;
@group(0) @binding(3) var<storage, read> wall_pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> wall_cells: array<u32>;
@group(0) @binding(5) var<storage, read> pi: array<f32>;
@group(0) @binding(6) var<storage, read_write> push: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let xi = pos[i].xyz;
    let pi_i = pi[i];
    let ci = cell_coord(xi);
    var sum = vec3<f32>(0.0);
    for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
        let c = neighbor_cells(ci, o);
        let fluid = fluid_range(c);
        for (var j = fluid.x; j < fluid.y; j++) {
            let d = separation(xi, pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                sum += (pi_i + pi[j]) * pair_gradient(d, sqrt(r2));
            }
        }
        let w = wall_range(c);
        for (var j = w.x; j < w.y; j++) {
            let d = separation(xi, wall_pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                sum += WALL_MIRROR * pi_i * pair_gradient(d, sqrt(r2));
            }
        }
    }
    push[i] = vec4<f32>(P.mass * P.pressure_scale * sum, 0.0);
}
