// The Dutykh velocity-gradient/density-gradient coupling (mirrors
// src/solver/cpu/dutykh_coupling.rs): a_i += -(kappa/rho_i) grad(rho)_i x curl(v)_i, both
// gradients in difference form over fluid and wall neighbours (walls with their
// extrapolated phi; in the curl only at a no-slip wall, with the ghost velocity).

#import common
#import kernel
#import fluid_cells
#import wall_cells

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> dens: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> cells: array<u32>;
@group(0) @binding(5) var<storage, read> wall_pos: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read> wall: array<WallState>;
@group(0) @binding(7) var<storage, read> wall_cells: array<u32>;
@group(0) @binding(8) var<storage, read_write> acc: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let xi = pos[i].xyz;
    let v4 = vel[i];
    let vi = v4.xyz;
    let rho_i = rest_density(v4.w);
    let no_slip = P.no_slip != 0u;
    let ci = cell_coord(xi);
    var g = vec3<f32>(0.0);
    var w = vec3<f32>(0.0);
    for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
        let c = neighbor_cells(ci, o);
        let fluid = fluid_range(c);
        for (var j = fluid.x; j < fluid.y; j++) {
            let d = separation(xi, pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                let r = sqrt(r2);
                let gw = (1.0 / dens[j].x) * kernel_dw(r) / r * d;
                let vj = vel[j];
                g += (rest_density(vj.w) - rho_i) * gw;
                w += cross(gw, vj.xyz - vi);
            }
        }
        let walls = wall_range(c);
        for (var q = walls.x; q < walls.y; q++) {
            let d = separation(xi, wall_pos[q].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                let r = sqrt(r2);
                let gw = P.volume0 * kernel_dw(r) / r * d;
                let s = wall[q];
                g += (rest_density(s.rho.y) - rho_i) * gw;
                if (no_slip) { w += cross(gw, s.vel_p.xyz - vi); }
            }
        }
    }
    g *= P.pressure_scale;
    w *= P.pressure_scale;
    let a = acc[i];
    acc[i] = vec4<f32>(a.xyz - (P.coupling_coef / rho_i) * cross(g, w), a.w);
}
