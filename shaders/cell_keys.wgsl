// Cell key of every fluid particle (mirrors Grid::key in src/model/params.rs).

#import common
#import grid

@group(0) @binding(1) var<storage, read> pos: array<vec4<f32>>;
@group(0) @binding(2) var<storage, read_write> keys: array<u32>;

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    if (i >= P.n_fluid) { return; }
    keys[i] = cell_key(pos[i].xyz);
}
