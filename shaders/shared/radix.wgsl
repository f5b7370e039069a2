// The radix sort's parameter block `p` at binding 0, shared by the four radix passes of
// src/solver/gpu/sort.rs (one block per digit pass). Laid out as RadixParams in
// src/solver/gpu/params.rs, checked member by member by tests/shaders.rs.

#import dispatch

struct Params {
    n: u32,            // number of keys
    num_blocks: u32,   // ceil(n / 256)
    shift: u32,        // bit offset of this pass's digit
    digit_mask: u32,   // 0xF, or fewer bits in the last pass when key_bits % 4 != 0
    first_pass: u32,   // 1: values are the original indices
    scan_len: u32,     // 16 * num_blocks
    num_chunks: u32,   // ceil(scan_len / 1024)
    _pad: u32,
}

@group(0) @binding(0) var<uniform> p: Params;
