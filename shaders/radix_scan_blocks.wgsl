// Radix sort, pass 2a: exclusive scan of the digit-major histogram, 1024 entries per
// workgroup (4 per thread), in place. Each chunk's total goes to sums[chunk]; the chunk sums
// are scanned by radix_scan_sums.wgsl and added back by the scatter pass, which reads
// hist[j] + sums[j / 1024]. Integer adds only, so the result is exact and deterministic.
// Dispatch: one workgroup per chunk, 2-D grid as in dispatch_1d's convention.

#import radix
#import radix_scan

@group(0) @binding(1) var<storage, read_write> hist: array<u32>;
@group(0) @binding(2) var<storage, read_write> sums: array<u32>;

@compute @workgroup_size(256)
fn main(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let chunk = block_index(wid, nwg);
    if (chunk >= p.num_chunks) {
        return;
    }
    let base = chunk * 1024u + lid * 4u;
    var x = vec4<u32>(0u);
    for (var k = 0u; k < 4u; k++) {
        if (base + k < p.scan_len) {
            x[k] = hist[base + k];
        }
    }
    let scan = workgroup_scan(lid, x);
    for (var k = 0u; k < 4u; k++) {
        if (base + k < p.scan_len) {
            hist[base + k] = scan.excl[k];
        }
    }
    if (lid == 255u) {
        sums[chunk] = scan.total;
    }
}
