//! Uniform-grid neighbour search on the CPU, mirroring `shaders/cell_keys.wgsl`,
//! `shaders/cell_ranges.wgsl` and the GPU radix sort: particles are stably sorted by cell
//! key, each cell's particles are a contiguous range, and a particle's neighbours are
//! found in the 27 surrounding cells (fewer on a periodic axis with under three cells).
//!
//! The fluid's neighbours are searched once per step, in `density`, and kept in
//! [`NeighborLists`] for `forces`; every pass visits a particle's neighbours in the same
//! fixed order (cells z-major, then sorted index), so the sums do not depend on threads.

use crate::model::{Grid, Params};

/// Cell tables for one particle set, sorted by cell key (the GPU's layout, built for it
/// here for the walls).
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

/// The CPU's cell table: cell c holds the sorted indices `first[c]..first[c + 1]`, so a run
/// of cells with consecutive keys is one range `first[a]..first[b + 1]`.
#[derive(Clone, Debug, Default)]
pub struct CellIndex {
    /// Number of particles in cells with a smaller key; `n_cells + 1` entries.
    pub first: Vec<u32>,
}

/// Counting sort by cell key (the CPU's radix sort + `cell_ranges`): fills `perm` with the
/// same stable permutation as [`sort_permutation`] (`perm[i]` = original index placed at
/// i) and `cells` with the cell table of the sorted order. Reuses both buffers.
pub fn sort_by_cell(keys: &[u32], n_cells: usize, perm: &mut Vec<u32>, cells: &mut CellIndex) {
    let first = &mut cells.first;
    first.clear();
    first.resize(n_cells + 1, 0);
    for &k in keys {
        first[k as usize + 1] += 1;
    }
    for c in 0..n_cells {
        first[c + 1] += first[c];
    }
    // Scatter in original order: stable. `next[c]` is the next free slot of cell c.
    perm.clear();
    perm.resize(keys.len(), 0);
    let mut next: Vec<u32> = first[..n_cells].to_vec();
    for (i, &k) in keys.iter().enumerate() {
        let slot = &mut next[k as usize];
        perm[*slot as usize] = i as u32;
        *slot += 1;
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

/// The constants of the neighbour search, taken from [`Params`] once per pass.
#[derive(Clone, Copy, Debug)]
pub struct Search {
    grid: Grid,
    periodic: [bool; 3],
    /// Length of each axis (the period on periodic axes).
    len: [f64; 3],
    /// Kernel support squared, (2h)^2.
    support2: f64,
    /// The period on periodic axes, infinity on the others (for [`Search::scan_r2`]).
    period: [f64; 3],
}

impl Search {
    pub fn new(params: &Params) -> Search {
        Search {
            grid: params.grid,
            periodic: params.periodic,
            len: params.domain_len(),
            support2: (2.0 * params.h) * (2.0 * params.h),
            period: [0, 1, 2].map(|a| if params.periodic[a] { params.domain_len()[a] } else { f64::INFINITY }),
        }
    }

    /// [`separation`]: x_i - x_j, minimum image on periodic axes, with the same bits but
    /// without the division and the libm `round` call where the rounding is known: for
    /// |d| < 0.49 L, round(d/L) is a signed zero and d - L round(d/L) = d + 0 (only -0
    /// becomes +0); for 0.51 L < |d| < 1.49 L it is +-1 and the result d - (+-L). (The margins
    /// cover the rounding of d/L and of 0.49 L etc., a few ulps.)
    #[inline(always)]
    pub fn separation(&self, xi: [f64; 3], xj: [f64; 3]) -> [f64; 3] {
        let mut d = [xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]];
        for a in 0..3 {
            if self.periodic[a] {
                let (l, q) = (self.len[a], d[a].abs());
                d[a] = if q < 0.49 * l {
                    d[a] + 0.0
                } else if q > 0.51 * l && q < 1.49 * l {
                    d[a] - l.copysign(d[a])
                } else {
                    d[a] - l * (d[a] / l).round()
                };
            }
        }
        d
    }

    /// Distance |d| of a separation, as the search computes it.
    #[inline(always)]
    pub fn norm(d: [f64; 3]) -> f64 {
        (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
    }

    /// Calls `f(lo, hi)` for the sorted indices of the cells around `xi`, in the fixed
    /// order: cells z-major (offsets -1, 0, 1 on each axis), then sorted index. Cells next
    /// to each other along x come as one range.
    #[inline(always)]
    fn for_each_range(&self, cells: &CellIndex, xi: [f64; 3], mut f: impl FnMut(usize, usize)) {
        let g = &self.grid;
        let visit = |axis: usize| -> ([u32; 3], usize) {
            let c = g.coord(xi[axis], axis);
            let mut out = [0; 3];
            let mut n = 0;
            for &o in axis_offsets(g, self.periodic[axis], axis) {
                if let Some(v) = neighbor_coord(g, self.periodic[axis], axis, c, o) {
                    out[n] = v;
                    n += 1;
                }
            }
            (out, n)
        };
        let (zs, nz) = visit(2);
        let (ys, ny) = visit(1);
        let (xs, nx) = visit(0);
        let first = &cells.first;
        for &cz in &zs[..nz] {
            for &cy in &ys[..ny] {
                let row = ((cz * g.dims[1] + cy) * g.dims[0]) as usize;
                let mut k = 0;
                while k < nx {
                    // Merge x cells with consecutive keys (no wrap between them).
                    let mut last = k;
                    while last + 1 < nx && xs[last + 1] == xs[last] + 1 {
                        last += 1;
                    }
                    f(first[row + xs[k] as usize] as usize, first[row + xs[last] as usize + 1] as usize);
                    k = last + 1;
                }
            }
        }
    }

    /// Calls `f(j, x_ij, r)` for every particle j of `pos` (sorted, with `cells`) within the
    /// kernel support of `xi`, in a fixed order: cells z-major, then sorted index.
    #[inline(always)]
    pub fn for_each_neighbor(&self, cells: &CellIndex, pos: &[[f64; 3]], xi: [f64; 3], mut f: impl FnMut(usize, [f64; 3], f64)) {
        self.for_each_range(cells, xi, |lo, hi| {
            for (j, &xj) in pos[lo..hi].iter().enumerate() {
                let d = self.separation(xi, xj);
                let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                if r2 < self.support2 {
                    f(lo + j, d, r2.sqrt());
                }
            }
        });
    }

    /// Appends the neighbours of `xi` among `pos` (also given as `coords`) to `pairs`, in
    /// the order of [`Search::for_each_neighbor`], as one more particle's list: index j and
    /// distance r (dW/dr is left for the caller to fill). Each run of candidates is done in
    /// two loops: r^2 of all of them ([`Search::scan_r2`], which the compiler vectorises),
    /// then the selection r^2 < (2h)^2 without a branch, so the ~15 % hits among the
    /// candidates of the 27 cells cost no mispredictions.
    #[inline(always)]
    pub fn find_neighbors(&self, cells: &CellIndex, pos: &[[f64; 3]], coords: &Coords, xi: [f64; 3], pairs: &mut Pairs) {
        let mut ranges = [(0, 0); 27];
        let mut n_ranges = 0;
        self.for_each_range(cells, xi, |lo, hi| {
            ranges[n_ranges] = (lo, hi);
            n_ranges += 1;
        });
        let ranges = &ranges[..n_ranges];
        let candidates: usize = ranges.iter().map(|&(lo, hi)| hi - lo).sum();
        let begin = pairs.len();
        let (js, rs) = pairs.room(candidates);
        let search = *self; // locals, so the loops keep them in registers
        let mut n = 0;
        for &(lo, hi) in ranges {
            // r^2 into rs[n..], then compacted in place (the write index never passes the read index).
            let base = n;
            search.scan_r2(xi, coords, lo, &mut rs[base..base + (hi - lo)]);
            for k in 0..hi - lo {
                let j = lo + k;
                let mut r2 = rs[base + k];
                if r2.is_nan() {
                    let d = search.separation(xi, pos[j]);
                    r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                }
                js[n] = j as u32;
                rs[n] = r2;
                n += (r2 < search.support2) as usize;
            }
        }
        for r in &mut rs[..n] {
            *r = r.sqrt();
        }
        pairs.close(begin + n);
    }

    /// r^2 = |x_i - x_j|^2 for j = lo, lo + 1, .. into `out`, with the minimum image taken
    /// as in [`Search::separation`] but only for |d| < 0.49 L (d itself) and
    /// 0.51 L < |d| < 1.49 L (d -+ L); elsewhere (and for non-finite d) r^2 is NaN and the
    /// caller takes the full formula. Only the sign of a zero d differs from `separation`,
    /// which r^2 does not see. No branches, so this loop runs two candidates at a time.
    #[inline(always)]
    fn scan_r2(&self, xi: [f64; 3], coords: &Coords, lo: usize, out: &mut [f64]) {
        let n = out.len();
        let (x, y, z) = (&coords.x[lo..lo + n], &coords.y[lo..lo + n], &coords.z[lo..lo + n]);
        let [lx, ly, lz] = self.period;
        let image = |d: f64, l: f64| {
            let q = d.abs();
            if q < 0.49 * l {
                d
            } else if q > 0.51 * l && q < 1.49 * l {
                d - l.copysign(d)
            } else {
                f64::NAN
            }
        };
        for k in 0..n {
            let dx = image(xi[0] - x[k], lx);
            let dy = image(xi[1] - y[k], ly);
            let dz = image(xi[2] - z[k], lz);
            out[k] = dx * dx + dy * dy + dz * dz;
        }
    }
}

/// Positions as three arrays (x, y, z), for the vectorised scan.
#[derive(Clone, Debug, Default)]
pub struct Coords {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
}

impl Coords {
    pub fn new(pos: &[[f64; 3]]) -> Coords {
        let mut c = Coords::default();
        c.fill(pos);
        c
    }

    pub fn fill(&mut self, pos: &[[f64; 3]]) {
        for (a, v) in [&mut self.x, &mut self.y, &mut self.z].into_iter().enumerate() {
            v.clear();
            v.extend(pos.iter().map(|p| p[a]));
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

/// Particles per chunk of [`NeighborLists`]: fixed, so the lists (and everything computed
/// from them) are the same for any number of threads.
pub const CHUNK: usize = 512;

/// The fluid and wall neighbours of each fluid particle, in search order, found by
/// `density` and read by `forces`. Stored per chunk of [`CHUNK`] particles so the chunks
/// can be filled in parallel; the buffers are kept from step to step.
#[derive(Clone, Debug, Default)]
pub struct NeighborLists {
    pub chunks: Vec<ListChunk>,
}

/// Neighbour lists of the particles `c * CHUNK ..` of chunk c.
#[derive(Clone, Debug, Default)]
pub struct ListChunk {
    pub fluid: Pairs,
    pub wall: Pairs,
}

/// Neighbour lists of consecutive particles: particle k's pairs are the entries
/// `range(k)`. The buffers only grow, so refilling them every step allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct Pairs {
    /// Sorted index of the neighbour.
    pub j: Vec<u32>,
    /// Distance r_ij.
    pub r: Vec<f64>,
    /// Kernel derivative dW/dr at r_ij.
    pub dw: Vec<f64>,
    /// One past the last entry of each particle.
    end: Vec<u32>,
}

impl NeighborLists {
    /// Sizes the chunks for `n` particles (contents are rebuilt by `density`).
    pub fn resize(&mut self, n: usize) {
        self.chunks.resize_with(n.div_ceil(CHUNK), ListChunk::default);
    }
}

impl Pairs {
    pub fn clear(&mut self) {
        self.end.clear();
    }

    /// Number of entries in use.
    fn len(&self) -> usize {
        self.end.last().map_or(0, |&e| e as usize)
    }

    /// Space for `count` more entries after the used ones: (j, r) to write into.
    fn room(&mut self, count: usize) -> (&mut [u32], &mut [f64]) {
        let (lo, hi) = (self.len(), self.len() + count);
        if self.j.len() < hi {
            self.j.resize(hi, 0);
            self.r.resize(hi, 0.0);
            self.dw.resize(hi, 0.0);
        }
        (&mut self.j[lo..hi], &mut self.r[lo..hi])
    }

    /// Ends the current particle's list at entry `end`.
    fn close(&mut self, end: usize) {
        self.end.push(end as u32);
    }

    /// The entries of the k-th particle.
    #[inline]
    pub fn range(&self, k: usize) -> std::ops::Range<usize> {
        let lo = if k == 0 { 0 } else { self.end[k - 1] as usize };
        lo..self.end[k] as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The counting sort gives the stable permutation and the cell table of the sort.
    #[test]
    fn counting_sort_matches_stable_sort() {
        let keys: Vec<u32> = (0..1000u32).map(|i| (i.wrapping_mul(2_654_435_761) >> 7) % 37).collect();
        let (mut perm, mut cells) = (Vec::new(), CellIndex::default());
        sort_by_cell(&keys, 40, &mut perm, &mut cells);
        assert_eq!(perm, sort_permutation(&keys));
        let sorted: Vec<u32> = perm.iter().map(|&k| keys[k as usize]).collect();
        let mut table = CellTable::default();
        cell_ranges(&sorted, 40, &mut table);
        for c in 0..40 {
            let (lo, hi) = (cells.first[c], cells.first[c + 1]);
            if lo < hi {
                assert_eq!((table.start[c], table.end[c]), (lo, hi), "cell {c}");
            } else {
                assert_eq!(table.start[c], table.end[c], "cell {c}");
            }
        }
    }

    /// The shortcut minimum image gives the bits of the full formula, also next to the
    /// margins, at +-0 and for separations of several periods.
    #[test]
    fn fast_separation_is_exact() {
        let full = |d: f64, l: f64| d - l * (d / l).round();
        for l in [0.02, 1.0, 0.285_75, 3.0e-3, 7.7, 0.1 + 0.2] {
            let grid = Grid { origin: [0.0; 3], cell: [l; 3], dims: [1; 3] };
            let search = Search { grid, periodic: [true, false, true], len: [l; 3], support2: 1.0 };
            let mut ds = vec![0.0, -0.0];
            for f in [0.25, 0.49, 0.5, 0.51, 1.0, 1.49, 1.5, 2.0, 2.5] {
                let mut x = f * l;
                for _ in 0..64 {
                    ds.extend([x, -x]);
                    x = f64::from_bits(x.to_bits() - 1);
                }
                let mut x = f * l;
                for _ in 0..64 {
                    ds.extend([x, -x]);
                    x = f64::from_bits(x.to_bits() + 1);
                }
            }
            let mut u = 0.123_456_789_f64;
            for _ in 0..20_000 {
                u = (u * 3.987_654_321 + 0.1).fract();
                ds.extend([(u - 0.5) * 5.0 * l, (u - 0.5) * l]);
            }
            for &d in &ds {
                for xj in [0.0, -0.0, 0.3 * l] {
                    let xi = d + xj;
                    let fast = search.separation([xi, xi, xi], [xj, xj, xj]);
                    let raw = xi - xj;
                    let want = [full(raw, l), raw, full(raw, l)];
                    assert_eq!(fast.map(f64::to_bits), want.map(f64::to_bits), "L = {l}, x_i = {xi}, x_j = {xj}");
                }
            }
        }
    }
}
