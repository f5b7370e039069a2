// Fick mixing (mirrors src/solver/cpu/fick_mixing.rs): d phi_i/dt into acc[i].w,
// 2 kappa/(V0 f_L) V_i sum_j V_j (phi_i - phi_j) (x_ij . grad W_ij)/(r^2 + 0.01 h^2), over
// fluid neighbours only (walls exchange nothing). Antisymmetric pairs: mass is conserved.

#import common
#import kernel
#import fluid_cells

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> dens: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> cells: array<u32>;
@group(0) @binding(5) var<storage, read_write> acc: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let xi = pos[i].xyz;
    let phi_i = vel[i].w;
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
                s += (1.0 / dens[j].x) * (phi_i - vel[j].w) * (r * kernel_dw(r)) / (r2 + eta2);
            }
        }
    }
    acc[i].w = P.mix_coef * (1.0 / dens[i].x) * s;
}
