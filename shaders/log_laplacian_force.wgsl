// Second pass of the Dutykh pressure correction (mirrors log_laplacian_force in
// src/solver/cpu/log_laplacian.rs): a_i += -(c/rho_i) sum_j V_j (alpha_j - alpha_i) grad W_ij / f_G.

#import common
#import kernel
#import fluid_cells

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> dens: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> cells: array<u32>;
@group(0) @binding(5) var<storage, read> alpha: array<f32>;
@group(0) @binding(6) var<storage, read_write> acc: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let xi = pos[i].xyz;
    let ai = alpha[i];
    let ci = cell_coord(xi);
    var g = vec3<f32>(0.0);
    for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
        let c = neighbor_cells(ci, o);
        let fluid = fluid_range(c);
        for (var j = fluid.x; j < fluid.y; j++) {
            let d = separation(xi, pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                let r = sqrt(r2);
                g += (1.0 / dens[j].x) * (alpha[j] - ai) * kernel_dw(r) / r * d;
            }
        }
    }
    let a = acc[i];
    let s = -P.loglap_coef * P.pressure_scale / rest_density(vel[i].w);
    acc[i] = vec4<f32>(a.xyz + s * g, a.w);
}
