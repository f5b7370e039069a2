// First pass of the Dutykh pressure correction (mirrors log_laplacian in
// src/solver/cpu/log_laplacian.rs): alpha_i = lap(log rho)_i, first-derivative form over
// fluid neighbours (walls: zero flux).

#import common
#import kernel
#import fluid_cells

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> dens: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> cells: array<u32>;
@group(0) @binding(5) var<storage, read_write> alpha: array<f32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let xi = pos[i].xyz;
    let li = log(rest_density(vel[i].w));
    let eta2 = 0.01 * P.h * P.h;
    let ci = cell_coord(xi);
    var s = 0.0;
    for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
        let c = neighbor_cells(ci, o);
        let fluid = fluid_range(c);
        for (var j = fluid.x; j < fluid.y; j++) {
            let d = separation(xi, pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2) {
                let r = sqrt(r2);
                let lj = log(rest_density(vel[j].w));
                s += (1.0 / dens[j].x) * (li - lj) * (r * kernel_dw(r)) / (r2 + eta2);
            }
        }
    }
    alpha[i] = 2.0 * P.lap_scale * s;
}
