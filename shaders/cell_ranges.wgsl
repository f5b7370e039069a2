// Start/end of every occupied cell in the sorted key array (mirrors cell_ranges in
// src/solver/cpu/neighbors.rs). The table is cleared before this pass; each cell boundary
// is written by exactly one invocation, so no atomics are needed.

#import common

@group(0) @binding(1) var<storage, read> sorted_keys: array<u32>;
@group(0) @binding(2) var<storage, read_write> cells: array<u32>; // [2c] = start, [2c + 1] = end

@compute @workgroup_size(64)
fn main(@builtin(global_invocation_id) gid: vec3<u32>, @builtin(num_workgroups) nwg: vec3<u32>) {
    let i = linear_index(gid, nwg);
    let n = P.n_fluid;
    if (i >= n) { return; }
    let k = sorted_keys[i];
    if (i == 0u || sorted_keys[i - 1u] != k) {
        cells[2u * k] = i;
    }
    if (i + 1u == n || sorted_keys[i + 1u] != k) {
        cells[2u * k + 1u] = i + 1u;
    }
}
