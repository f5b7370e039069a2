// The wall side of the neighbour walk (see grid.wgsl). The importing pass declares the wall
// cell table, `wall_cells: array<u32>` (same layout as the fluid table; built once on the
// CPU by GpuSolver::new, since walls never move).

#import grid

// Sorted wall indices x..y of the run of cells c.x ..= c.y (a neighbor_cells result);
// empty for c.x = -1.
fn wall_range(c: vec2<i32>) -> vec2<u32> {
    if (c.x < 0) { return vec2<u32>(0u); }
    var lo = 0xffffffffu;
    var hi = 0u;
    for (var key = u32(c.x); key <= u32(c.y); key++) {
        let s = wall_cells[2u * key];
        let e = wall_cells[2u * key + 1u];
        if (e > s) {
            lo = min(lo, s);
            hi = max(hi, e);
        }
    }
    if (hi == 0u) { return vec2<u32>(0u); }
    return vec2<u32>(lo, hi);
}
