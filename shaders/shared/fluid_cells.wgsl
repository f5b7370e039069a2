// The fluid side of the neighbour walk (see grid.wgsl). The importing pass declares the
// fluid cell table, `cells: array<u32>` ([2c] = first, [2c + 1] = one past the last sorted
// fluid particle of cell c; written by cell_ranges.wgsl each step).

#import grid

// Sorted fluid indices x..y of cell c (a neighbor_cell result); empty for c = -1.
fn fluid_range(c: i32) -> vec2<u32> {
    if (c < 0) { return vec2<u32>(0u); }
    return vec2<u32>(cells[2u * u32(c)], cells[2u * u32(c) + 1u]);
}
