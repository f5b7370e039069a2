// Radix sort, pass 2a: exclusive scan of the digit-major histogram, 1024 entries per
// workgroup (4 per thread), in place. Each chunk's total goes to sums[chunk]; the chunk sums
// are scanned by radix_scan_sums.wgsl and added back by the scatter pass, which reads
// hist[j] + sums[j / 1024]. Integer adds only, so the result is exact and deterministic.
// Dispatch: one workgroup per chunk, 2-D grid as in dispatch_1d's convention.

struct Params {
    n: u32,
    num_blocks: u32,
    shift: u32,
    digit_mask: u32,
    first_pass: u32,
    scan_len: u32,
    num_chunks: u32,
    _pad: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
@group(0) @binding(1) var<storage, read_write> hist: array<u32>;
@group(0) @binding(2) var<storage, read_write> sums: array<u32>;

var<workgroup> tmp: array<u32, 256>;

@compute @workgroup_size(256)
fn main(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let chunk = wid.x + wid.y * nwg.x;
    if (chunk >= p.num_chunks) {
        return;
    }
    let base = chunk * 1024u + lid * 4u;
    var v: array<u32, 4>;
    var s = 0u;
    for (var k = 0u; k < 4u; k++) {
        let j = base + k;
        var x = 0u;
        if (j < p.scan_len) {
            x = hist[j];
        }
        v[k] = s;
        s += x;
    }
    tmp[lid] = s;
    workgroupBarrier();
    // Hillis-Steele inclusive scan of the 256 per-thread totals.
    for (var off = 1u; off < 256u; off <<= 1u) {
        var t = tmp[lid];
        if (lid >= off) {
            t += tmp[lid - off];
        }
        workgroupBarrier();
        tmp[lid] = t;
        workgroupBarrier();
    }
    let excl = tmp[lid] - s;
    for (var k = 0u; k < 4u; k++) {
        let j = base + k;
        if (j < p.scan_len) {
            hist[j] = excl + v[k];
        }
    }
    if (lid == 255u) {
        sums[chunk] = tmp[255];
    }
}
