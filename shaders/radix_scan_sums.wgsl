// Radix sort, pass 2b: exclusive scan, in place, of the per-chunk totals written by
// radix_scan_blocks.wgsl, by ONE workgroup looping over 1024-entry pieces with a running
// carry, so any number of chunks works. Integer adds only: exact and deterministic.
// Dispatch: exactly one workgroup.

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
@group(0) @binding(1) var<storage, read_write> sums: array<u32>;

var<workgroup> tmp: array<u32, 256>;

@compute @workgroup_size(256)
fn main(@builtin(local_invocation_index) lid: u32) {
    var carry = 0u;
    for (var piece = 0u; piece < p.num_chunks; piece += 1024u) {
        let base = piece + lid * 4u;
        var v: array<u32, 4>;
        var s = 0u;
        for (var k = 0u; k < 4u; k++) {
            let j = base + k;
            var x = 0u;
            if (j < p.num_chunks) {
                x = sums[j];
            }
            v[k] = s;
            s += x;
        }
        tmp[lid] = s;
        workgroupBarrier();
        for (var off = 1u; off < 256u; off <<= 1u) {
            var t = tmp[lid];
            if (lid >= off) {
                t += tmp[lid - off];
            }
            workgroupBarrier();
            tmp[lid] = t;
            workgroupBarrier();
        }
        let excl = carry + tmp[lid] - s;
        for (var k = 0u; k < 4u; k++) {
            let j = base + k;
            if (j < p.num_chunks) {
                sums[j] = excl + v[k];
            }
        }
        carry += tmp[255];
        // tmp is rewritten by the next piece.
        workgroupBarrier();
    }
}
