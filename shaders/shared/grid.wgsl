// The uniform grid: minimum-image separation, cell of a position, and the walk over the
// neighbour cells of a cell, written once for every pass that sums over neighbours (mirrors
// src/solver/cpu/neighbors.rs).
//
// WGSL has neither closures nor generics, so the walk cannot take the pair term as an
// argument. It is split instead into functions a pass composes around its own pair term,
// with one flat loop over the neighbour runs:
//
//     for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
//         let c = neighbor_cells(ci, o);
//         let f = fluid_range(c);                        // fluid_cells.wgsl
//         for (var j = f.x; j < f.y; j++) { /* pair term with fluid particle j */ }
//         let w = wall_range(c);                         // wall_cells.wgsl
//         for (var j = w.x; j < w.y; j++) { /* pair term with wall particle j */ }
//     }
//
// A run is the row of neighbour cells along x at one (y, z) offset: their keys are
// consecutive, so their particles are one range of the sorted order, and the walk visits 9
// runs in 3-D (3 in 2-D) instead of 27 (9) cells. o.y and o.z step through the offsets
// P.off_lo..=P.off_hi, z slowest; o.x numbers the run's pieces: one, or two where a periodic
// x axis wraps the row (the cells before the period's end, then those after it). Within a
// run the particles come in the order the per-cell walk took them (cells x-ascending,
// sorted index), as in the CPU reference's merged ranges; a pass that sums fluid and wall
// pairs into one accumulator now adds a run's walls after its fluid, not cell by cell,
// which moves its result by f32 rounding. A cell outside a walled axis gives an empty run.
// The pass keeps its accumulators as plain locals, so the compiled loop is the hand-written
// one.

#import common

// x_i - x_j with the minimum-image convention on periodic axes.
fn separation(xi: vec3<f32>, xj: vec3<f32>) -> vec3<f32> {
    var d = xi - xj;
    let L = P.domain_len.xyz;
    if (P.periodic.x != 0u) { d.x -= L.x * round(d.x / L.x); }
    if (P.periodic.y != 0u) { d.y -= L.y * round(d.y / L.y); }
    if (P.periodic.z != 0u) { d.z -= L.z * round(d.z / L.z); }
    return d;
}

// Cell coordinates of a position, clamped into the grid.
fn cell_coord(x: vec3<f32>) -> vec3<i32> {
    let hi = vec3<f32>(P.dims.xyz) - 1.0;
    let c = clamp(floor((x - P.grid_origin.xyz) / P.cell_size.xyz), vec3<f32>(0.0), hi);
    return vec3<i32>(c);
}

fn cell_key(x: vec3<f32>) -> u32 {
    let c = vec3<u32>(cell_coord(x));
    return (c.z * P.dims.y + c.y) * P.dims.x + c.x;
}

// The run at offset o from cell c: the first and last cell key of the piece o.x of the
// row of cells c.x + P.off_lo.x ..= c.x + P.off_hi.x at (c.y + o.y, c.z + o.z), or (-1, -1)
// where that row is outside a walled axis or has no such piece.
fn neighbor_cells(c: vec3<i32>, o: vec3<i32>) -> vec2<i32> {
    let n = vec3<i32>(P.dims.xyz);
    let none = vec2<i32>(-1);
    var y = c.y + o.y;
    var z = c.z + o.z;
    if (P.periodic.y != 0u) { y = (y + n.y) % n.y; } else if (y < 0 || y >= n.y) { return none; }
    if (P.periodic.z != 0u) { z = (z + n.z) % n.z; } else if (z < 0 || z >= n.z) { return none; }
    let row = (z * n.y + y) * n.x;
    let lo = c.x + P.off_lo.x;
    let hi = c.x + P.off_hi.x;
    if (P.periodic.x == 0u) {
        if (o.x != 0) { return none; }
        return vec2<i32>(row + max(lo, 0), row + min(hi, n.x - 1));
    }
    // A periodic row that crosses the period's low end: cells lo + n.x .. n.x - 1, then 0 ..= hi;
    // its high end: lo .. n.x - 1, then 0 ..= hi - n.x (the per-cell walk's order).
    if (lo < 0) {
        if (o.x == 0) { return vec2<i32>(row + lo + n.x, row + n.x - 1); }
        return vec2<i32>(row, row + hi);
    }
    if (hi >= n.x) {
        if (o.x == 0) { return vec2<i32>(row + lo, row + n.x - 1); }
        return vec2<i32>(row, row + hi - n.x);
    }
    if (o.x != 0) { return none; }
    return vec2<i32>(row + lo, row + hi);
}

// fluid_range and wall_range (fluid_cells.wgsl, wall_cells.wgsl) turn a run into the
// sorted range of its particles: the cells' keys are consecutive, so their particles are,
// from the first occupied cell's first to the last one's end (a cell table holds 0, 0 for
// an empty cell).

// The walk's y and z offsets run from P.off_lo to P.off_hi (-1..=1, or fewer on a periodic
// axis of under three cells; set by GpuParams::new as axis_offsets in the CPU reference
// does), stepped with compares only: on a CPU driver such as lavapipe an integer division
// per cell is scalarised and costs more than it seems. o.x counts a run's pieces (two only
// on a periodic x axis).

// The first offset of the walk.
fn first_neighbor_offset() -> vec3<i32> {
    return vec3<i32>(0, P.off_lo.y, P.off_lo.z);
}

// Whether offset o is still part of the walk (false once the z range is exhausted).
fn has_neighbor_offset(o: vec3<i32>) -> bool {
    return o.z <= P.off_hi.z;
}

// The offset after o: the run's next piece, then y, then z.
fn next_neighbor_offset(o: vec3<i32>) -> vec3<i32> {
    var n = o + vec3<i32>(1, 0, 0);
    if (n.x > i32(P.periodic.x != 0u)) { n = vec3<i32>(0, n.y + 1, n.z); }
    if (n.y > P.off_hi.y) { n = vec3<i32>(0, P.off_lo.y, n.z + 1); }
    return n;
}
