// The uniform grid: minimum-image separation, cell of a position, and the walk over the
// neighbour cells of a cell, written once for every pass that sums over neighbours (mirrors
// src/solver/cpu/neighbors.rs).
//
// WGSL has neither closures nor generics, so the walk cannot take the pair term as an
// argument. It is split instead into functions a pass composes around its own pair term,
// with one flat loop over the neighbour cells:
//
//     for (var o = first_neighbor_offset(); has_neighbor_offset(o); o = next_neighbor_offset(o)) {
//         let c = neighbor_cell(ci, o);
//         let f = fluid_range(c);                        // fluid_cells.wgsl
//         for (var j = f.x; j < f.y; j++) { /* pair term with fluid particle j */ }
//         let w = wall_range(c);                         // wall_cells.wgsl
//         for (var j = w.x; j < w.y; j++) { /* pair term with wall particle j */ }
//     }
//
// o steps through the offsets P.off_lo..=P.off_hi with x fastest, then y, then z: the order
// of the triple loop this replaces, so every sum adds its terms in the same order as before
// (and as the CPU reference). A cell outside a walled axis gives c = -1, whose ranges are
// empty. The pass keeps its accumulators as plain locals, so the compiled loop is the
// hand-written one.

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

// Linear index of the neighbour cell at offset o from c, or -1 outside a walled axis.
fn neighbor_cell(c: vec3<i32>, o: vec3<i32>) -> i32 {
    let n = vec3<i32>(P.dims.xyz);
    var v = c + o;
    if (P.periodic.x != 0u) { v.x = (v.x + n.x) % n.x; } else if (v.x < 0 || v.x >= n.x) { return -1; }
    if (P.periodic.y != 0u) { v.y = (v.y + n.y) % n.y; } else if (v.y < 0 || v.y >= n.y) { return -1; }
    if (P.periodic.z != 0u) { v.z = (v.z + n.z) % n.z; } else if (v.z < 0 || v.z >= n.z) { return -1; }
    return (v.z * n.y + v.y) * n.x + v.x;
}

// The walk's offsets run from P.off_lo to P.off_hi on each axis (-1..=1, or fewer on a
// periodic axis of under three cells; set by GpuParams::new as axis_offsets in the CPU
// reference does), stepped with compares only: on a CPU driver such as lavapipe an integer
// division per cell is scalarised and costs more than it seems.

// The first offset of the walk.
fn first_neighbor_offset() -> vec3<i32> {
    return P.off_lo.xyz;
}

// Whether offset o is still part of the walk (false once the z range is exhausted).
fn has_neighbor_offset(o: vec3<i32>) -> bool {
    return o.z <= P.off_hi.z;
}

// The offset after o: x fastest, then y, then z.
fn next_neighbor_offset(o: vec3<i32>) -> vec3<i32> {
    var n = o + vec3<i32>(1, 0, 0);
    if (n.x > P.off_hi.x) { n = vec3<i32>(P.off_lo.x, n.y + 1, n.z); }
    if (n.y > P.off_hi.y) { n = vec3<i32>(P.off_lo.x, P.off_lo.y, n.z + 1); }
    return n;
}
