// Second half kick (mirrors kick in src/solver/cpu/integrate.rs): v += dt/2 a.
@group(0) @binding(1) var<storage, read> clock: Clock;
@group(0) @binding(2) var<storage, read> acc: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read_write> vel: array<vec4<f32>>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let dt = clock.dt;
    if (dt <= 0.0) { return; }
    vel[i] = vec4<f32>(vel[i].xyz + 0.5 * dt * acc[i].xyz, 0.0);
}
