//! Uniform-grid neighbour search on the CPU, mirroring `shaders/cell_keys.wgsl`,
//! `shaders/cell_ranges.wgsl` and the GPU radix sort: particles are stably sorted by cell
//! key, each cell's particles are a contiguous range, and a particle's neighbours are
//! found in the 27 surrounding cells (fewer on a periodic axis with under three cells).

use crate::model::{Grid, Params};

/// Cell tables for one particle set, sorted by cell key.
#[derive(Clone, Debug, Default)]
pub struct CellTable {
    /// First sorted index of each cell.
    pub start: Vec<u32>,
    /// One past the last sorted index of each cell (start == end: empty).
    pub end: Vec<u32>,
}

/// Stable sort permutation of `keys`: `perm[i]` is the original index placed at i.
pub fn sort_permutation(keys: &[u32]) -> Vec<u32> {
    let mut perm: Vec<u32> = (0..keys.len() as u32).collect();
    perm.sort_by_key(|&i| keys[i as usize]);
    perm
}

/// Builds start/end tables from keys that are already sorted (`cell_ranges.wgsl`).
pub fn cell_ranges(sorted_keys: &[u32], n_cells: usize, table: &mut CellTable) {
    table.start.clear();
    table.start.resize(n_cells, 0);
    table.end.clear();
    table.end.resize(n_cells, 0);
    for (i, &k) in sorted_keys.iter().enumerate() {
        if i == 0 || sorted_keys[i - 1] != k {
            table.start[k as usize] = i as u32;
        }
        if i + 1 == sorted_keys.len() || sorted_keys[i + 1] != k {
            table.end[k as usize] = i as u32 + 1;
        }
    }
}

/// Offsets to visit along one axis: all three, unless a periodic axis has fewer than
/// three cells (then each cell once).
fn axis_offsets(grid: &Grid, periodic: bool, axis: usize) -> &'static [i32] {
    match (periodic, grid.dims[axis]) {
        (true, 1) => &[0],
        (true, 2) => &[0, 1],
        _ => &[-1, 0, 1],
    }
}

/// Separation x_i - x_j with the minimum-image convention on periodic axes.
#[inline]
pub fn separation(params: &Params, len: &[f64; 3], xi: [f64; 3], xj: [f64; 3]) -> [f64; 3] {
    let mut d = [xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]];
    for a in 0..3 {
        if params.periodic[a] {
            d[a] -= len[a] * (d[a] / len[a]).round();
        }
    }
    d
}

/// Calls `f(j, x_ij, r)` for every particle j of `pos` (sorted, with `table`) within the
/// kernel support of `xi`, in a fixed order: cells z-major, then sorted index.
#[inline]
pub fn for_each_neighbor(
    params: &Params,
    table: &CellTable,
    pos: &[[f64; 3]],
    xi: [f64; 3],
    mut f: impl FnMut(usize, [f64; 3], f64),
) {
    let grid = &params.grid;
    let len = params.domain_len();
    let support2 = (2.0 * params.h) * (2.0 * params.h);
    let c = [grid.coord(xi[0], 0), grid.coord(xi[1], 1), grid.coord(xi[2], 2)];
    for &oz in axis_offsets(grid, params.periodic[2], 2) {
        let Some(cz) = neighbor_coord(grid, params.periodic[2], 2, c[2], oz) else { continue };
        for &oy in axis_offsets(grid, params.periodic[1], 1) {
            let Some(cy) = neighbor_coord(grid, params.periodic[1], 1, c[1], oy) else { continue };
            for &ox in axis_offsets(grid, params.periodic[0], 0) {
                let Some(cx) = neighbor_coord(grid, params.periodic[0], 0, c[0], ox) else { continue };
                let cell = ((cz * grid.dims[1] + cy) * grid.dims[0] + cx) as usize;
                for j in table.start[cell]..table.end[cell] {
                    let j = j as usize;
                    let d = separation(params, &len, xi, pos[j]);
                    let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                    if r2 < support2 {
                        f(j, d, r2.sqrt());
                    }
                }
            }
        }
    }
}

#[inline]
fn neighbor_coord(grid: &Grid, periodic: bool, axis: usize, c: u32, o: i32) -> Option<u32> {
    let n = grid.dims[axis] as i32;
    let v = c as i32 + o;
    if periodic {
        Some(v.rem_euclid(n) as u32)
    } else if v < 0 || v >= n {
        None
    } else {
        Some(v as u32)
    }
}
