// The walls' hydrostatic rise as a fixed force (mirrors wall_rise in
// src/solver/cpu/dfsph.rs): a wall particle holds the pressure of the particle it faces
// plus the rise between them, pi_w - pi_i = g . (x_w - x_i) / rho0 (Adami et al. 2012's
// extrapolation with the particle as its only neighbour). The solves apply the mirrored
// part (pressure_push.wgsl); the rise does not depend on the pressure, so it is added to
// the other forces once per step: a_i -= sum_w m (g . (x_w - x_i) / rho0) grad W_iw / f_G.
// Without it the floor row of a 2-D tank read 1.40 times rho g (H - y) (dfsph.rs).

#import common
#import kernel
#import wall_cells
#import dfsph

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> wall_pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> wall_cells: array<u32>;
@group(0) @binding(4) var<storage, read_write> acc: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> clock: Clock;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let xi = pos[i].xyz;
    let ci = cell_coord(xi);
    // Gravity as the force pass has it: batch start + time advanced so far.
    let g = gravity_at(clock.t0 + clock.elapsed);
    var a = vec3<f32>(0.0);
    for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
        let w = wall_range(neighbor_cells(ci, o));
        for (var j = w.x; j < w.y; j++) {
            let d = separation(xi, wall_pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                // x_w - x_i = -d.
                let rise = -dot(g, d) / P.rho0;
                a -= P.mass * rise * pair_gradient(d, sqrt(r2)) * P.pressure_scale;
            }
        }
    }
    let old = acc[i];
    acc[i] = vec4<f32>(old.xyz + a, old.w);
}
