// Radix sort, pass 2b: exclusive scan, in place, of the per-chunk totals written by
// radix_scan_blocks.wgsl, by ONE workgroup looping over 1024-entry pieces with a running
// carry, so any number of chunks works. Integer adds only: exact and deterministic.
// Dispatch: exactly one workgroup.

#import radix
#import radix_scan

@group(0) @binding(1) var<storage, read_write> sums: array<u32>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) lid: u32) {
    var carry = 0u;
    for (var piece = 0u; piece < p.num_chunks; piece += 1024u) {
        let base = piece + lid * 4u;
        var x = vec4<u32>(0u);
        for (var k = 0u; k < 4u; k++) {
            if (base + k < p.num_chunks) {
                x[k] = sums[base + k];
            }
        }
        let scan = workgroup_scan(lid, x);
        for (var k = 0u; k < 4u; k++) {
            if (base + k < p.num_chunks) {
                sums[base + k] = carry + scan.excl[k];
            }
        }
        carry += scan.total;
        // The next piece's scan rewrites scan_tmp, which the threads read until here.
        workgroupBarrier();
    }
}
