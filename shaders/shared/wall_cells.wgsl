// The wall side of the neighbour walk (see grid.wgsl). The importing pass declares the wall
// cell table, `wall_cells: array<u32>` (same layout as the fluid table; built once on the
// CPU by GpuSolver::new, since walls never move).

#import grid

// Sorted wall indices x..y of cell c (a neighbor_cell result); empty for c = -1.
fn wall_range(c: i32) -> vec2<u32> {
    if (c < 0) { return vec2<u32>(0u); }
    return vec2<u32>(wall_cells[2u * u32(c)], wall_cells[2u * u32(c) + 1u]);
}
