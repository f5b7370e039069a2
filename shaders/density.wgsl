// Number-density summation and Tait pressure (mirrors src/solver/cpu/density.rs):
// sigma_i = sum_j W_ij over fluid and wall neighbours, rho_i = m_i sigma_i, V_i = 1/sigma_i,
// p_i from the Tait law at the particle's own rest density rho(phi_i). Per phase in a
// mixture a fluid neighbour counts min(1, m_j/m_i) (density_weight in common.wgsl). With a
// carried density (mirrors carried in density.rs) rho is vel.w, V = m/rho.

#import common
#import kernel
#import fluid_cells
#import wall_cells

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> cells: array<u32>;
@group(0) @binding(3) var<storage, read> wall_pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> wall_cells: array<u32>;
// (1/V, rho, p, sigma): 1/V = sigma, or rho/m with a carried density (P.continuity, the
// density in vel.w), whose sigma still tells shifting the kernel's completeness.
@group(0) @binding(5) var<storage, read_write> dens: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> vel: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let xi = pos[i].xyz;
    let ci = cell_coord(xi);
    var sum = 0.0;
    let phi = vel[i].w;
    let rest_i = rest_density(phi);
    let weighted = P.per_phase != 0u && P.two_phase != 0u;
    for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
        let c = neighbor_cells(ci, o);
        let fluid = fluid_range(c);
        for (var j = fluid.x; j < fluid.y; j++) {
            let d = separation(xi, pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2) {
                if (weighted) {
                    sum += kernel_w(sqrt(r2)) * density_weight(rest_i, rest_density(vel[j].w));
                } else {
                    sum += kernel_w(sqrt(r2));
                }
            }
        }
        let walls = wall_range(c);
        for (var j = walls.x; j < walls.y; j++) {
            let d = separation(xi, wall_pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2) { sum += kernel_w(sqrt(r2)); }
        }
    }
    if (P.continuity != 0u) {
        let carried = vel[i].w;
        dens[i] = vec4<f32>(carried / P.mass, carried, tait_pressure_at(carried, P.rho0), sum);
        return;
    }
    let rho = particle_mass(phi) * sum;
    dens[i] = vec4<f32>(sum, rho, tait_pressure_at(rho, rest_i), sum);
}
