// Radix sort, pass 3: stable scatter of keys and values (original indices) by one digit.
//
// Determinism and stability: an element's destination is
//     (exclusive scan of hist)[d * num_blocks + block] + sums[that index / 1024] + rank,
// where rank = number of EARLIER elements of the same block with the same digit d. The 256
// elements of a block are split over WG = 64 threads, 4 consecutive ones each. A thread
// counts its own elements serially in 16 per-digit counters packed two per u32 (16 bits
// each; a block has at most 256 elements, so they never overflow): 8 words. A raking
// workgroup scan of those counters gives each thread the counts of all earlier threads.
// No atomics, no dependence on scheduling: same input, same bytes.
// (Few threads with several elements each, and a scan with two barriers, because on lavapipe
// every barrier is a coroutine switch: this ran ~6x faster than a one-element-per-thread
// Hillis-Steele version.)
// Dispatch: one workgroup of WG threads per block of 256, i.e. dispatch_1d(num_blocks * WG, WG).

#import radix

@group(0) @binding(1) var<storage, read> keys_in: array<u32>;
@group(0) @binding(2) var<storage, read> vals_in: array<u32>;
@group(0) @binding(3) var<storage, read> hist: array<u32>;
@group(0) @binding(4) var<storage, read> sums: array<u32>;
@group(0) @binding(5) var<storage, read_write> keys_out: array<u32>;
@group(0) @binding(6) var<storage, read_write> vals_out: array<u32>;

const WG: u32 = 64u; // threads per block; each handles 4 consecutive elements (WG * 4 == 256)

// The 16 per-digit counters of a thread, two 16-bit fields per u32: digit d lives in word
// d / 2 (lo holds words 0..3, hi words 4..7) at bit (d % 2) * 16, read and updated with
// branch-free selects instead of dynamically indexed arrays.
struct Counts {
    lo: vec4<u32>,
    hi: vec4<u32>,
}

const SEG: u32 = 8u;   // threads per raking segment
const SEGS: u32 = 8u;  // WG / SEG

var<workgroup> cnt: array<Counts, WG>;
var<workgroup> seg_total: array<Counts, SEGS>;

const W_LO = vec4<u32>(0u, 1u, 2u, 3u);
const W_HI = vec4<u32>(4u, 5u, 6u, 7u);

// Field of digit d in c (d = 16, "no digit", reads 0).
fn field(c: Counts, d: u32) -> u32 {
    let w = vec4<u32>(d >> 1u);
    let a = select(vec4<u32>(0u), c.lo, w == W_LO) | select(vec4<u32>(0u), c.hi, w == W_HI);
    return ((a.x | a.y | a.z | a.w) >> ((d & 1u) * 16u)) & 0xFFFFu;
}

// c with digit d's field incremented (unchanged for d = 16).
fn bump(c: Counts, d: u32) -> Counts {
    let w = vec4<u32>(d >> 1u);
    let one = vec4<u32>(1u << ((d & 1u) * 16u));
    return Counts(
        c.lo + select(vec4<u32>(0u), one, w == W_LO),
        c.hi + select(vec4<u32>(0u), one, w == W_HI),
    );
}

fn digit_of(i: u32, key: u32) -> u32 {
    return select(16u, (key >> p.shift) & p.digit_mask, i < p.n);
}

fn load_key(i: u32) -> u32 {
    if (i < p.n) {
        return keys_in[i];
    }
    return 0u;
}

fn load_val(i: u32) -> u32 {
    if (i >= p.n || p.first_pass != 0u) {
        return i;
    }
    return vals_in[i];
}

fn store(i: u32, key: u32, val: u32, d: u32, rank: u32, block: u32) {
    if (i < p.n) {
        let j = d * p.num_blocks + block;
        let dst = hist[j] + sums[j / 1024u] + rank;
        keys_out[dst] = key;
        vals_out[dst] = val;
    }
}

@compute @workgroup_size(WG)
fn main(
    @builtin(workgroup_id) wid: vec3<u32>,
    @builtin(num_workgroups) nwg: vec3<u32>,
    @builtin(local_invocation_index) lid: u32,
) {
    let block = block_index(wid, nwg);
    if (block >= p.num_blocks) {
        return;
    }
    let i0 = block * 256u + lid * 4u;
    let i = vec4<u32>(i0, i0 + 1u, i0 + 2u, i0 + 3u);
    let key = vec4<u32>(load_key(i.x), load_key(i.y), load_key(i.z), load_key(i.w));
    let val = vec4<u32>(load_val(i.x), load_val(i.y), load_val(i.z), load_val(i.w));
    let d = vec4<u32>(digit_of(i.x, key.x), digit_of(i.y, key.y), digit_of(i.z, key.z), digit_of(i.w, key.w));

    // Serial counts within the thread: before.k = same-digit elements earlier in this thread.
    var c = Counts(vec4<u32>(0u), vec4<u32>(0u));
    var before: vec4<u32>;
    before.x = 0u;
    c = bump(c, d.x);
    before.y = field(c, d.y);
    c = bump(c, d.y);
    before.z = field(c, d.z);
    c = bump(c, d.z);
    before.w = field(c, d.w);
    c = bump(c, d.w);
    let own = c;

    // Workgroup scan of the per-thread counters, raking: 8 threads each scan a segment of 8
    // threads' counters serially, then every thread adds the totals of the earlier segments.
    // Two barriers in all (on CPU drivers each barrier is costly).
    cnt[lid] = c;
    workgroupBarrier();
    if (lid < SEGS) {
        var acc = Counts(vec4<u32>(0u), vec4<u32>(0u));
        for (var t = lid * SEG; t < lid * SEG + SEG; t++) {
            let o = cnt[t];
            acc = Counts(acc.lo + o.lo, acc.hi + o.hi);
            cnt[t] = acc;
        }
        seg_total[lid] = acc;
    }
    workgroupBarrier();
    // Inclusive: c counts the elements of threads 0..=lid.
    c = cnt[lid];
    for (var sg = 0u; sg < lid / SEG; sg++) {
        let o = seg_total[sg];
        c = Counts(c.lo + o.lo, c.hi + o.hi);
    }
    // c - own = counts of all earlier threads (packed fields never borrow).
    let earlier = Counts(c.lo - own.lo, c.hi - own.hi);
    store(i.x, key.x, val.x, d.x, field(earlier, d.x) + before.x, block);
    store(i.y, key.y, val.y, d.y, field(earlier, d.y) + before.y, block);
    store(i.z, key.z, val.z, d.z, field(earlier, d.z) + before.z, block);
    store(i.w, key.w, val.w, d.w, field(earlier, d.w) + before.w, block);
}
