// alpha_i = 1 / D_i of every fluid particle (mirrors dfsph_factor in
// src/solver/cpu/dfsph.rs): D_i = (|sum_j m grad W_ij + WALL_MIRROR sum_w m grad W_iw|^2
// + sum_j |m grad W_ij|^2) / f_G is the diagonal of the solves' system per dt^2 / rho0, so
// alpha preconditions their conjugate gradients (dfsph_solve.wgsl, `precondition`); 0 for
// a particle without neighbours (D below P.dfsph_factor_floor). Computed after each
// neighbour search, with the density.

#import common
#import kernel
#import fluid_cells
#import wall_cells
#import dfsph

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> cells: array<u32>;
@group(0) @binding(3) var<storage, read> wall_pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> wall_cells: array<u32>;
@group(0) @binding(5) var<storage, read_write> alpha: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let xi = pos[i].xyz;
    let ci = cell_coord(xi);
    let m = P.mass;
    var sum = vec3<f32>(0.0);
    var squares = 0.0;
    var walls = vec3<f32>(0.0);
    for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
        let c = neighbor_cells(ci, o);
        let fluid = fluid_range(c);
        for (var j = fluid.x; j < fluid.y; j++) {
            let d = separation(xi, pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                let g = m * pair_gradient(d, sqrt(r2));
                sum += g;
                squares += dot(g, g);
            }
        }
        let w = wall_range(c);
        for (var j = w.x; j < w.y; j++) {
            let d = separation(xi, wall_pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                walls += m * pair_gradient(d, sqrt(r2));
            }
        }
    }
    let total = sum + WALL_MIRROR * walls;
    let dd = (dot(total, total) + squares) * P.pressure_scale;
    alpha[i] = select(0.0, 1.0 / dd, dd > P.dfsph_factor_floor);
}
