// Wall pressure, density, volume and ghost velocity from the fluid (mirrors
// src/solver/cpu/wall_pressure.rs): extrapolated (Adami, Hu & Adams 2012, eq. 27-28, static
// walls) or, with P.conservative, the wall's own number density (the fluid's sum plus the
// fixed wall-wall sum carried in wall_pos.w) and the Tait pressure at it.

#import common
#import kernel
#import fluid_cells

@group(0) @binding(1) var<storage, read> wall_pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> dens: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> cells: array<u32>;
@group(0) @binding(6) var<storage, read_write> wall: array<WallState>;
@group(0) @binding(7) var<storage, read> clock: Clock;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let w = linear_index(gid, nwg);
    if (w >= P.n_wall) { return; }
    let xw = wall_pos[w].xyz;
    let cw = cell_coord(xw);
    var sw = 0.0;
    var spw = 0.0;
    var srw = vec3<f32>(0.0);
    var sv = vec3<f32>(0.0);
    var sphi = 0.0;
    for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
        let c = neighbor_cells(cw, o);
        let fluid = fluid_range(c);
        for (var f = fluid.x; f < fluid.y; f++) {
            let d = separation(xw, pos[f].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2) {
                let wk = kernel_w(sqrt(r2));
                let df = dens[f];
                sw += wk;
                spw += df.z * wk;
                srw += df.y * d * wk;
                let vf = vel[f];
                sv += vf.xyz * wk;
                sphi += vf.w * wk;
            }
        }
    }
    if (P.conservative != 0u) {
        let sigma = sw + wall_pos[w].w;
        var phi = 1.0;
        var ghost = vec3<f32>(0.0);
        if (sw > 0.0) {
            phi = sphi / sw;
            ghost = -sv / sw;
        }
        let rho = particle_mass(phi) * sigma;
        // Never below 0: a wall does not hold the fluid (its outer layers, short of
        // neighbours, would otherwise pull).
        wall[w].vel_p = vec4<f32>(ghost, max(tait_pressure_at(rho, rest_density(phi)), 0.0));
        wall[w].rho = vec4<f32>(rho, phi, 1.0 / sigma, 0.0);
        return;
    }
    if (sw > 0.0) {
        var p = (spw + dot(gravity_at(clock.t0 + clock.elapsed), srw)) / sw;
        if (P.clamp_negative != 0u) { p = max(p, 0.0); }
        // vel.w is phi, or a carried density (P.continuity, single phase: phi = 1).
        let phi = select(sphi / sw, 1.0, P.continuity != 0u);
        wall[w].vel_p = vec4<f32>(-sv / sw, p);
        wall[w].rho = vec4<f32>(tait_density_at(p, rest_density(phi)), phi, P.volume0, 0.0);
    } else {
        wall[w].vel_p = vec4<f32>(0.0);
        wall[w].rho = vec4<f32>(P.rho0, 1.0, P.volume0, 0.0);
    }
}
