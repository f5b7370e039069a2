// Gathers the particle arrays into sorted order: dst[i] = src[perm[i]] (mirrors the
// gather in CpuSolver::evaluate). Sorted arrays keep neighbours close in memory.

#import common

@group(0) @binding(1) var<storage, read> perm: array<u32>;
@group(0) @binding(2) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(3) var<storage, read> vel: array<vec4<f32>>;
@group(0) @binding(4) var<storage, read> ids: array<u32>;
@group(0) @binding(5) var<storage, read_write> pos_out: array<vec4<f32>>;
@group(0) @binding(6) var<storage, read_write> vel_out: array<vec4<f32>>;
@group(0) @binding(7) var<storage, read_write> ids_out: array<u32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    let k = perm[i];
    pos_out[i] = pos[k];
    vel_out[i] = vel[k];
    ids_out[i] = ids[k];
}
