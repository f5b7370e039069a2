// Second half kick (mirrors kick and half_step in src/solver/cpu/integrate.rs): v += dt/2 a,
// phi += dt/2 dphi/dt or rho += dt/2 drho/dt (vel.w, acc.w).

#import common

@group(0) @binding(1) var<storage, read> clock: Clock;
@group(0) @binding(2) var<storage, read> acc: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> vel: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let dt = clock.dt;
    if (dt <= 0.0) { return; }
    let a = acc[i];
    let v = vel[i];
    vel[i] = vec4<f32>(v.xyz + 0.5 * dt * a.xyz, v.w + 0.5 * dt * a.w);
}

// The divergence-free formulation's prediction v* = v + dt a of every force but the
// pressure (mirrors CpuSolver::step_dfsph): the density solve then corrects v*.
@compute @workgroup_size(64)
fn predict(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let dt = clock.dt;
    if (dt <= 0.0) { return; }
    let v = vel[i];
    vel[i] = vec4<f32>(v.xyz + dt * acc[i].xyz, v.w);
}
