// The continuity equation for a carried density (mirrors src/solver/cpu/continuity.rs):
// d rho_i/dt = sum_j m_j v_ij . grad W_ij / f_G + sum_w rho_i V_w v_i . grad W_iw / f_G
//            + delta h c0 sum_j 2 (rho_ji - rho_ji^H) (x_j - x_i) . grad W_ij / r^2 V_j,
// rho_ji^H = rho0 g . x_ij / c0^2 (rho_ij / rho0)^(2 - gamma) the Tait law's hydrostatic
// difference at the pair's mean density,
// into acc[i].w, which the kicks integrate into vel.w (the carried density). f_G is
// P.pressure_scale's gradient factor (1 / pressure_scale).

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
@group(0) @binding(9) var<storage, read> clock: Clock;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let xi = pos[i].xyz;
    let vi = vel[i].xyz;
    let rho_i = dens[i].y;
    let g = gravity_at(clock.t0 + clock.elapsed);
    let ci = cell_coord(xi);
    var divergence = 0.0;
    var diffused = 0.0;
    for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
        let c = neighbor_cells(ci, o);
        let fluid = fluid_range(c);
        for (var j = fluid.x; j < fluid.y; j++) {
            let d = separation(xi, pos[j].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                let r = sqrt(r2);
                let dw = kernel_dw(r);
                let dj = dens[j];
                let v_j = 1.0 / dj.x;
                divergence += dj.y * v_j * dw * dot(vi - vel[j].xyz, d) / r;
                // The hydrostatic difference at the pair's own density (continuity.rs).
                let rho_ij = 0.5 * (rho_i + dj.y) / P.rho0;
                let dynamic = (dj.y - rho_i) + P.hydrostatic_coef * dot(g, d) * pow(rho_ij, 2.0 - P.gamma);
                diffused -= 2.0 * dynamic * dw / r * v_j;
            }
        }
        let walls = wall_range(c);
        for (var w = walls.x; w < walls.y; w++) {
            let d = separation(xi, wall_pos[w].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                let r = sqrt(r2);
                divergence += rho_i * wall[w].rho.z * kernel_dw(r) * dot(vi, d) / r;
            }
        }
    }
    let a = acc[i];
    acc[i] = vec4<f32>(a.xyz, divergence * P.pressure_scale + P.diffusion_coef * diffused);
}
