// Coulomb and Voellmy friction of the bed (mirrors src/solver/cpu/basal_friction.rs): per
// fluid particle near a wall, the geometric bed normal n = unit(sum_w -dW/dr e_iw), the
// normal load a_n = max(0, a_w . n) from the walls' pressure force a_w, the bed area per
// unit mass b = max(0, b_w . n) from the same force at unit pressures, the slip the step
// reaches without friction u = v_t + dt a_t, and the friction
// -min(mu a_n + b rho (g/xi) |u|^2, |u|/dt) u/|u| added to acc. The step's dt is
// clock.dt, or the last step's when a batch has reached its end (the evaluation is then
// repeated at the same state and must give the same friction); before the first step
// there is none.

#import common
#import kernel
#import pressure_pair
#import wall_cells

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> dens: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> wall_pos: array<vec4<f32>>;
@group(0) @binding(5) var<storage, read> wall: array<WallState>;
@group(0) @binding(6) var<storage, read> wall_cells: array<u32>;
@group(0) @binding(7) var<storage, read_write> acc: array<vec4<f32>>;
@group(0) @binding(8) var<storage, read> clock: Clock;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let dt = select(clock.last_dt, clock.dt, clock.dt > 0.0);
    if (dt <= 0.0) { return; }
    let xi = pos[i].xyz;
    let di = dens[i];
    let ci = cell_coord(xi);
    var push = vec3<f32>(0.0);
    var normal = vec3<f32>(0.0);
    var area = vec3<f32>(0.0);
    for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
        let c = neighbor_cells(ci, o);
        let walls = wall_range(c);
        for (var w = walls.x; w < walls.y; w++) {
            let d = separation(xi, wall_pos[w].xyz);
            let r2 = dot(d, d);
            if (r2 < P.support2 && r2 > 0.0) {
                let r = sqrt(r2);
                let e = d / r;
                let dw = kernel_dw(r);
                let s = wall[w];
                push += pressure_pair(dw, e, 1.0 / di.x, di.y, di.z, s.rho.z, s.rho.x, s.vel_p.w, 0.0);
                area += pressure_pair(dw, e, 1.0 / di.x, di.y, 1.0, s.rho.z, s.rho.x, 1.0, 0.0);
                normal -= dw * e;
            }
        }
    }
    let len = length(normal);
    if (len <= 0.0) { return; }
    let n = normal / len;
    let v4 = vel[i];
    let a4 = acc[i];
    let m = particle_mass(v4.w);
    let load = max(dot(push, n) / m, 0.0);
    let bed_area = max(dot(area, n) / m, 0.0);
    let v = v4.xyz;
    let a = a4.xyz;
    let u = (v - dot(v, n) * n) + dt * (a - dot(a, n) * n);
    let slip = length(u);
    if (slip <= 0.0) { return; }
    let mag = min(P.friction * load + P.turbulent_drag * bed_area * di.y * slip * slip, slip / dt);
    acc[i] = vec4<f32>(a - mag * u / slip, a4.w);
}
