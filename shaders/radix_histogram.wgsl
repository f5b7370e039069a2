// Radix sort, pass 1 of 3 per digit: per-block digit histogram.
//
// powder sorts particles by cell key every step and promises "same scene, same bytes", so the
// sort must be stable and deterministic. The workgroup atomics below only count: a count does
// not depend on the order the additions happen in, so the histogram is deterministic.
//
// Block b (256 keys) writes hist[d * num_blocks + b] = number of its keys with digit d
// (digit-major order, ready for one exclusive scan that yields global scatter offsets).
// Dispatch: one workgroup per block, 2-D grid as in GpuContext's dispatch_1d convention.

#import radix

@group(0) @binding(1) var<storage, read> keys: array<u32>;
@group(0) @binding(2) var<storage, read_write> hist: array<u32>;

var<workgroup> counts: array<atomic<u32>, 16>;

@compute @workgroup_size(256)
fn main(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let block = block_index(wid, nwg);
    if (block >= p.num_blocks) {
        return;
    }
    if (lid < 16u) {
        atomicStore(&counts[lid], 0u);
    }
    workgroupBarrier();
    let i = block * 256u + lid;
    if (i < p.n) {
        let d = (keys[i] >> p.shift) & p.digit_mask;
        atomicAdd(&counts[d], 1u);
    }
    workgroupBarrier();
    if (lid < 16u) {
        hist[lid * p.num_blocks + block] = atomicLoad(&counts[lid]);
    }
}
