// The fluid side of the neighbour walk (see grid.wgsl). The importing pass declares the
// fluid cell table, `cells: array<u32>` ([2c] = first, [2c + 1] = one past the last sorted
// fluid particle of cell c; written by cell_ranges.wgsl each step).

#import grid

// Sorted fluid indices x..y of the run of cells c.x ..= c.y (a neighbor_cells result);
// empty for c.x = -1.
fn fluid_range(c: vec2<i32>) -> vec2<u32> {
    if (c.x < 0) { return vec2<u32>(0u); }
    var lo = 0xffffffffu;
    var hi = 0u;
    for (var key = u32(c.x); key <= u32(c.y); key++) {
        let s = cells[2u * key];
        let e = cells[2u * key + 1u];
        if (e > s) {
            lo = min(lo, s);
            hi = max(hi, e);
        }
    }
    if (hi == 0u) { return vec2<u32>(0u); }
    return vec2<u32>(lo, hi);
}
