// D rho_i/Dt of a velocity field u (mirrors density_rate in src/solver/cpu/dfsph.rs):
// sum_j m (u_i - u_j) . grad W_ij + WALL_MIRROR sum_w m u_i . grad W_iw (walls at rest),
// for every fluid particle. The divergence-free solves measure their error with it: of
// the velocities (how fast the density changes), and of a pressure's push, which makes it
// the transpose of pressure_push.wgsl (the wall factor is the push's), so that the system
// the conjugate gradients invert is symmetric. The pass is bound twice: to the velocities
// and to the push.

#import common
#import kernel
#import fluid_cells
#import wall_cells
#import dfsph

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> cells: array<u32>;
@group(0) @binding(3) var<storage, read> wall_pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> wall_cells: array<u32>;
// The velocity field (xyz; w is not read).
@group(0) @binding(5) var<storage, read> field: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> rate: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let xi = pos[i].xyz;
    let ui = field[i].xyz;
    let ci = cell_coord(xi);
    let m = P.mass;
    var sum = 0.0;
    for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
        let c = neighbor_cells(ci, o);
        let fluid = fluid_range(c);
        for (var j = fluid.x; j < fluid.y; j++) {
            let d = separation(xi, pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                sum += m * dot(ui - field[j].xyz, pair_gradient(d, sqrt(r2)));
            }
        }
        let w = wall_range(c);
        for (var j = w.x; j < w.y; j++) {
            let d = separation(xi, wall_pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                sum += WALL_MIRROR * m * dot(ui, pair_gradient(d, sqrt(r2)));
            }
        }
    }
    rate[i] = sum;
}
