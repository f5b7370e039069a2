// Exclusive scan of 1024 u32 over one workgroup of 256 threads, 4 consecutive values per
// thread, for both levels of the radix sort's histogram scan (radix_scan_blocks.wgsl,
// radix_scan_sums.wgsl). Serial within a thread, then a Hillis-Steele scan of the 256 thread
// totals in workgroup memory. Integer adds only: exact, so the result is deterministic.

var<workgroup> scan_tmp: array<u32, 256>;

struct Scan {
    excl: vec4<u32>,  // the sum of all values before each of the thread's four
    total: u32,       // the sum of all 1024
}

// Thread `lid`'s four values x, scanned over the workgroup. Every thread of the workgroup
// must call it (it has barriers); a caller that calls it again must put a barrier between
// the calls, since all threads read `scan_tmp` until they return.
fn workgroup_scan(lid: u32, x: vec4<u32>) -> Scan {
    let v = vec4<u32>(0u, x.x, x.x + x.y, x.x + x.y + x.z);
    let s = v.w + x.w;
    scan_tmp[lid] = s;
    workgroupBarrier();
    for (var off = 1u; off < 256u; off <<= 1u) {
        var t = scan_tmp[lid];
        if (lid >= off) {
            t += scan_tmp[lid - off];
        }
        workgroupBarrier();
        scan_tmp[lid] = t;
        workgroupBarrier();
    }
    return Scan(scan_tmp[lid] - s + v, scan_tmp[255]);
}
