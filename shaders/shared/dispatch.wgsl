// The workgroup index under the dispatch convention of src/solver/gpu/context.rs: one-
// dimensional work is dispatched as a 2-D grid of workgroups once it exceeds 65535 of them.
// Imported by common.wgsl (SPH passes) and radix.wgsl (the sort).

// Linear workgroup (block) index; uniform over the workgroup, so a pass may return on it
// before a barrier.
fn block_index(wid: vec3<u32>, nwg: vec3<u32>) -> u32 {
    return wid.x + wid.y * nwg.x;
}
