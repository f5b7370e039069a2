// First half of kick-drift-kick (mirrors kick_drift and half_step in src/solver/cpu/integrate.rs):
// v += dt/2 a; phi += dt/2 dphi/dt or rho += dt/2 drho/dt (vel.w, acc.w); x += dt v (+ the particle shift, with
// its velocity correction, when the scene shifts); wrap periodic axes. dt and the step's
// largest speed come from the GPU clock.

#import common
#import shifting

@group(0) @binding(1) var<storage, read> clock: Clock;
@group(0) @binding(2) var<storage, read> acc: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> pos: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read_write> vel: array<vec4<f32>>;
// The last force pass's shift directions and velocity corrections (P.shifting).
@group(0) @binding(5) var<storage, read> shift_in: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let dt = clock.dt;
    if (dt <= 0.0) { return; }
    let a = acc[i];
    let v4 = vel[i];
    var v = v4.xyz + 0.5 * dt * a.xyz;
    var x = pos[i].xyz + dt * v;
    if (P.shifting != 0u) {
        let s = shift(shift_in[2u * i].xyz, shift_in[2u * i + 1u].xyz, clock.speed_max);
        x += s[0];
        v += s[1];
    }
    let lo = P.domain_min.xyz;
    let L = P.domain_len.xyz;
    if (P.periodic.x != 0u) { x.x = lo.x + (x.x - lo.x) - L.x * floor((x.x - lo.x) / L.x); }
    if (P.periodic.y != 0u) { x.y = lo.y + (x.y - lo.y) - L.y * floor((x.y - lo.y) / L.y); }
    if (P.periodic.z != 0u) { x.z = lo.z + (x.z - lo.z) - L.z * floor((x.z - lo.z) / L.z); }
    vel[i] = vec4<f32>(v, v4.w + 0.5 * dt * a.w);
    pos[i] = vec4<f32>(x, 0.0);
}

// The divergence-free formulation's drift x += dt v with the solved velocities (mirrors
// drift in src/solver/cpu/integrate.rs): periodic axes wrapped.
@compute @workgroup_size(64)
fn drift(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let dt = clock.dt;
    if (dt <= 0.0) { return; }
    var x = pos[i].xyz + dt * vel[i].xyz;
    let lo = P.domain_min.xyz;
    let L = P.domain_len.xyz;
    if (P.periodic.x != 0u) { x.x = lo.x + (x.x - lo.x) - L.x * floor((x.x - lo.x) / L.x); }
    if (P.periodic.y != 0u) { x.y = lo.y + (x.y - lo.y) - L.y * floor((x.y - lo.y) / L.y); }
    if (P.periodic.z != 0u) { x.z = lo.z + (x.z - lo.z) - L.z * floor((x.z - lo.z) / L.z); }
    pos[i] = vec4<f32>(x, 0.0);
}
