//! Neighbour search on the CPU over the uniform grid of [`crate::solver::grid`]: particles
//! are stably sorted by cell key, each cell's particles are a contiguous range, and a
//! particle's neighbours are found in the 27 surrounding cells (the 9 of the plane in a
//! 2-D scene, fewer on a periodic axis with under three cells).
//!
//! The fluid's neighbours are searched once per step, in `density`, and kept in
//! [`NeighborLists`] for `forces`; every pass visits a particle's neighbours in the same
//! fixed order (cells z-major, then sorted index), so the sums do not depend on threads.
//! [`Search::for_each_neighbor`] is that order written plainly; [`Search::find_neighbors`]
//! gives the same list faster (tests check one against the other).

use crate::model::{Grid, Params};
use crate::solver::grid::CellIndex;

/// Offsets to visit along one axis: all three, unless the axis has one cell (z of a 2-D
/// scene, where the walk is the 9 cells of the plane) or is periodic with two (then each
/// cell once).
fn axis_offsets(grid: &Grid, periodic: bool, axis: usize) -> &'static [i32] {
    match (periodic, grid.dims[axis]) {
        (_, 1) => &[0],
        (true, 2) => &[0, 1],
        _ => &[-1, 0, 1],
    }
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
    /// Per axis, the [`Image`] of a neighbour cell on the same side of the period's end (0),
    /// across its low end (1) and across its high end (2).
    images: [[Image; 3]; 3],
}

impl Search {
    pub fn new(params: &Params) -> Search {
        Search {
            grid: params.grid,
            periodic: params.periodic,
            len: params.domain_len(),
            support2: (2.0 * params.h) * (2.0 * params.h),
            images: [0, 1, 2].map(|a| {
                let l = params.domain_len()[a];
                match params.periodic[a] {
                    true => [0.0, l, -l].map(|shift| Image::periodic(shift, l)),
                    false => [Image::ANY; 3],
                }
            }),
        }
    }

    /// Separation x_i - x_j with the minimum-image convention on periodic axes (`separation`
    /// in `shaders/shared/grid.wgsl`): d - L round(d/L) on an axis of period L. Where the
    /// rounding is known this skips the division and the libm `round` call, with the same
    /// bits: for |d| < 0.49 L, round(d/L) is a signed zero and d - L round(d/L) = d + 0
    /// (only -0 becomes +0); for 0.51 L < |d| < 1.49 L it is +-1 and the result d -+ L. (The
    /// margins cover the rounding of d/L and of 0.49 L etc., a few ulps.)
    #[inline(always)]
    pub fn separation(&self, xi: [f64; 3], xj: [f64; 3]) -> [f64; 3] {
        let mut d = [xi[0] - xj[0], xi[1] - xj[1], xi[2] - xj[2]];
        for (d, (&periodic, &l)) in d.iter_mut().zip(self.periodic.iter().zip(&self.len)) {
            if periodic {
                let q = d.abs();
                *d = if q < 0.49 * l {
                    *d + 0.0
                } else if q > 0.51 * l && q < 1.49 * l {
                    *d - l.copysign(*d)
                } else {
                    *d - l * (*d / l).round()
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

    /// Calls `f(lo, hi, side)` for the sorted indices of the cells around `xi`, in the
    /// fixed order: cells z-major (offsets -1, 0, 1 on each axis), then sorted index. Cells
    /// next to each other along x come as one range. `side` tells, per axis, whether the
    /// range's cell is across the period's low (1) or high (2) end from `xi`'s or not (0),
    /// which picks its [`Image`].
    #[inline(always)]
    fn for_each_range(&self, cells: &CellIndex, xi: [f64; 3], f: impl FnMut(usize, usize, [u8; 3])) {
        let g = &self.grid;
        self.for_each_range_around(cells, [0, 1, 2].map(|a| g.coord(xi[a], a)), f)
    }

    /// [`Search::for_each_range`] for the cells around the cell with coordinates `cell`.
    #[inline(always)]
    fn for_each_range_around(&self, cells: &CellIndex, cell: [u32; 3], mut f: impl FnMut(usize, usize, [u8; 3])) {
        let g = &self.grid;
        let visit = |axis: usize| -> ([(u32, u8); 3], usize) {
            let c = cell[axis];
            let mut out = [(0, 0); 3];
            let mut n = 0;
            for &o in axis_offsets(g, self.periodic[axis], axis) {
                if let Some(v) = neighbor_coord(g, self.periodic[axis], axis, c, o) {
                    let unwrapped = c as i32 + o;
                    let side = if unwrapped < 0 { 1 } else if unwrapped >= g.dims[axis] as i32 { 2 } else { 0 };
                    out[n] = (v, side);
                    n += 1;
                }
            }
            (out, n)
        };
        let (zs, nz) = visit(2);
        let (ys, ny) = visit(1);
        let (xs, nx) = visit(0);
        let first = &cells.first;
        for &(cz, iz) in &zs[..nz] {
            for &(cy, iy) in &ys[..ny] {
                let row = ((cz * g.dims[1] + cy) * g.dims[0]) as usize;
                let mut k = 0;
                while k < nx {
                    // Merge x cells with consecutive keys (no wrap between them).
                    let mut last = k;
                    while last + 1 < nx && xs[last + 1].0 == xs[last].0 + 1 && xs[last + 1].1 == xs[k].1 {
                        last += 1;
                    }
                    let (lo, hi) = (first[row + xs[k].0 as usize], first[row + xs[last].0 as usize + 1]);
                    f(lo as usize, hi as usize, [xs[k].1, iy, iz]);
                    k = last + 1;
                }
            }
        }
    }

    /// Whether any of the cells around the cell of `xi` holds a particle of `cells`: one
    /// walk of the cell ranges, without looking at a particle (where it is false, a search
    /// from anywhere in that cell finds nothing).
    pub fn any_around(&self, cells: &CellIndex, xi: [f64; 3]) -> bool {
        let mut any = false;
        self.for_each_range(cells, xi, |lo, hi, _| any |= lo < hi);
        any
    }

    /// For each cell (by key), whether any of the cells around it holds a particle of
    /// `cells`: where not, a search there finds nothing and can be skipped.
    pub fn occupied_around(&self, cells: &CellIndex) -> Vec<bool> {
        let d = self.grid.dims;
        let mut out = Vec::with_capacity(self.grid.cell_count() as usize);
        for cz in 0..d[2] {
            for cy in 0..d[1] {
                for cx in 0..d[0] {
                    let mut any = false;
                    self.for_each_range_around(cells, [cx, cy, cz], |lo, hi, _| any |= lo < hi);
                    out.push(any);
                }
            }
        }
        out
    }

    /// Calls `f(j, x_ij, r)` for every particle j of `pos` (sorted, with `cells`) within the
    /// kernel support of `xi`, in a fixed order: cells z-major, then sorted index.
    #[inline(always)]
    pub fn for_each_neighbor(&self, cells: &CellIndex, pos: &[[f64; 3]], xi: [f64; 3], mut f: impl FnMut(usize, [f64; 3], f64)) {
        self.for_each_range(cells, xi, |lo, hi, _| {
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
    /// distance r (dW/dr is left for the caller to fill). Each run of candidates takes two
    /// loops: r^2 of all of them ([`Search::scan_r2`], vectorised), then [`select`] keeps
    /// those with r^2 < (2h)^2, without a branch, so the ~15 % hits among the candidates
    /// of the 27 cells cost no mispredictions.
    ///
    /// On x86-64 CPUs with AVX-512, [`scan_select_avx512`] does both in one loop, eight
    /// candidates at a time. Same IEEE operations, same bits: Rust never fuses a * b + c or
    /// reorders floating-point arithmetic.
    pub fn find_neighbors(&self, cells: &CellIndex, pos: &[[f64; 3]], coords: &Coords, xi: [f64; 3], pairs: &mut Pairs) {
        #[cfg(target_arch = "x86_64")]
        if has_avx512() {
            #[target_feature(enable = "avx512f,avx512vl,popcnt")]
            fn avx512(s: &Search, cells: &CellIndex, pos: &[[f64; 3]], coords: &Coords, xi: [f64; 3], pairs: &mut Pairs) {
                s.find_neighbors_impl::<true>(cells, pos, coords, xi, pairs)
            }
            // SAFETY: the CPU has AVX-512F and VL (checked by `has_avx512`).
            return unsafe { avx512(self, cells, pos, coords, xi, pairs) };
        }
        self.find_neighbors_impl::<false>(cells, pos, coords, xi, pairs)
    }

    /// [`Search::find_neighbors`]; `AVX512`: with [`scan_select_avx512`], only to be set
    /// where the CPU has AVX-512F and VL.
    #[inline(always)]
    fn find_neighbors_impl<const AVX512: bool>(&self, cells: &CellIndex, pos: &[[f64; 3]], coords: &Coords, xi: [f64; 3], pairs: &mut Pairs) {
        let search = *self; // locals, so the loops keep them in registers
        let begin = pairs.len();
        let mut n = begin;
        self.for_each_range(cells, xi, |lo, hi, side| {
            if lo == hi {
                return;
            }
            // Room for all candidates (and 8 more for the vector stores); the neighbours
            // are kept at the front.
            let (js, rs) = pairs.room(n, hi - lo + 8);
            n += if AVX512 {
                #[cfg(target_arch = "x86_64")]
                // SAFETY: AVX512 is only set where the CPU has AVX-512F and VL.
                unsafe {
                    scan_select_avx512(&search, xi, pos, coords, lo..hi, side, js, rs)
                }
                #[cfg(not(target_arch = "x86_64"))]
                unreachable!()
            } else {
                // r^2 into rs, then compacted in place.
                let rs = &mut rs[..hi - lo];
                if !search.scan_r2(xi, coords, lo, side, rs) {
                    for (k, r2) in rs.iter_mut().enumerate() {
                        let d = search.separation(xi, pos[lo + k]);
                        *r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                    }
                }
                select(rs, js, lo, search.support2)
            };
        });
        for r in &mut pairs.r[begin..n] {
            *r = r.sqrt();
        }
        pairs.close(n);
    }

    /// r^2 = |x_i - x_j|^2 for j = lo, lo + 1, .. into `out`, taking on each axis the
    /// image of the cell's `side` (d + shift). Returns whether that was the minimum image of
    /// [`Search::separation`] for every j (see [`Image`]); if not, the caller recomputes.
    /// No branches, so the compiler vectorises the loop.
    #[inline(always)]
    fn scan_r2(&self, xi: [f64; 3], coords: &Coords, lo: usize, side: [u8; 3], out: &mut [f64]) -> bool {
        let image = [0, 1, 2].map(|a| &self.images[a][side[a] as usize]);
        let n = out.len();
        let (x, y, z) = (&coords.x[lo..lo + n], &coords.y[lo..lo + n], &coords.z[lo..lo + n]);
        let mut all_inside = true;
        for k in 0..n {
            let d = [xi[0] - x[k], xi[1] - y[k], xi[2] - z[k]];
            for a in 0..3 {
                all_inside &= (image[a].lo < d[a]) & (d[a] < image[a].hi);
            }
            let t = [0, 1, 2].map(|a| d[a] + image[a].shift);
            out[k] = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
        }
        all_inside
    }
}

/// Keeps the candidates lo, lo + 1, .. whose r^2 (in `rs`) is below `support2`, in order:
/// moves their r^2 to the front of `rs` and writes their indices to the front of `js`.
/// Returns how many. Writes every candidate and advances by the test's result, so there is
/// no branch to mispredict.
#[inline(always)]
fn select(rs: &mut [f64], js: &mut [u32], lo: usize, support2: f64) -> usize {
    let mut m = 0;
    for k in 0..rs.len() {
        let r2 = rs[k]; // m <= k: the write never passes the read
        js[m] = (lo + k) as u32;
        rs[m] = r2;
        m += (r2 < support2) as usize;
    }
    m
}

/// [`Search::scan_r2`] and [`select`] fused, with AVX-512, eight candidates at a time:
/// for the candidates `range`, writes the neighbours' indices and r^2 to the front of `js`
/// and `rs` (which have 8 entries to spare) and returns how many. A block of eight with a
/// candidate outside the image of `side` takes the exact r^2 of [`Search::separation`]
/// instead.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512vl,popcnt")]
#[allow(clippy::too_many_arguments)]
fn scan_select_avx512(
    search: &Search,
    xi: [f64; 3],
    pos: &[[f64; 3]],
    coords: &Coords,
    range: std::ops::Range<usize>,
    side: [u8; 3],
    js: &mut [u32],
    rs: &mut [f64],
) -> usize {
    use std::arch::x86_64::*;
    let (lo, n) = (range.start, range.len());
    let xyz = [&coords.x[range.clone()], &coords.y[range.clone()], &coords.z[range]];
    assert!(js.len() >= n + 8 && rs.len() >= n + 8 && lo + n <= i32::MAX as usize);
    let limit = _mm512_set1_pd(search.support2);
    let mut index = _mm256_add_epi32(_mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7), _mm256_set1_epi32(lo as i32));
    let mut m = 0;
    for k in (0..n).step_by(8) {
        let lanes: __mmask8 = if n - k >= 8 { 0xff } else { (1u8 << (n - k)) - 1 };
        let mut inside = lanes;
        let mut r2 = _mm512_setzero_pd();
        for a in 0..3 {
            let image = &search.images[a][side[a] as usize];
            // SAFETY: reads xyz[a][k..k + 8] only where `lanes` is set, all < n.
            let xj = unsafe { _mm512_maskz_loadu_pd(lanes, xyz[a].as_ptr().add(k)) };
            let d = _mm512_sub_pd(_mm512_set1_pd(xi[a]), xj);
            inside = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(inside, _mm512_set1_pd(image.lo), d);
            inside = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(inside, d, _mm512_set1_pd(image.hi));
            let t = _mm512_add_pd(d, _mm512_set1_pd(image.shift));
            let t2 = _mm512_mul_pd(t, t);
            r2 = if a == 0 { t2 } else { _mm512_add_pd(r2, t2) }; // (t0^2 + t1^2) + t2^2
        }
        if inside != lanes {
            let mut exact = [0.0; 8];
            for (l, e) in exact.iter_mut().enumerate().take(n - k) {
                let d = search.separation(xi, pos[lo + k + l]);
                *e = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
            }
            // SAFETY: reads the 8 entries of `exact`.
            r2 = unsafe { _mm512_loadu_pd(exact.as_ptr()) };
        }
        let hit = _mm512_mask_cmp_pd_mask::<_CMP_LT_OQ>(lanes, r2, limit); // r2 < support2, false for NaN
        // SAFETY: writes 8 entries at m <= k < n, below n + 8 <= the lengths.
        unsafe {
            _mm512_storeu_pd(rs.as_mut_ptr().add(m), _mm512_maskz_compress_pd(hit, r2));
            _mm256_storeu_si256(js.as_mut_ptr().add(m) as *mut __m256i, _mm256_maskz_compress_epi32(hit, index));
        }
        m += hit.count_ones() as usize;
        index = _mm256_add_epi32(index, _mm256_set1_epi32(8));
    }
    m
}

/// Whether the CPU has AVX-512F and VL (and POPCNT, which all such CPUs have); std checks
/// once and caches the answer.
#[cfg(target_arch = "x86_64")]
#[inline]
pub fn has_avx512() -> bool {
    use std::arch::is_x86_feature_detected as has;
    has!("avx512f") && has!("avx512vl") && has!("popcnt")
}

/// Which image of a neighbour cell is next to a particle, along one axis: for
/// lo < d < hi the minimum image of [`Search::separation`] is d + shift. On a periodic axis
/// of length L, (shift, lo, hi) = (0, -0.49 L, 0.49 L) for a cell on the same side of the
/// period's end, (-L, 0.51 L, 1.49 L) or (L, -1.49 L, -0.51 L) for one across it; there
/// d + 0 has the square of the exact d + 0.0, and d -+ L is exactly d - copysign(L, d).
/// On other axes d itself, always.
#[derive(Clone, Copy, Debug)]
struct Image {
    shift: f64,
    lo: f64,
    hi: f64,
}

impl Image {
    const ANY: Image = Image { shift: 0.0, lo: f64::NEG_INFINITY, hi: f64::INFINITY };

    fn periodic(shift: f64, l: f64) -> Image {
        if shift > 0.0 {
            Image { shift, lo: -1.49 * l, hi: -0.51 * l }
        } else if shift < 0.0 {
            Image { shift, lo: 0.51 * l, hi: 1.49 * l }
        } else {
            Image { shift: 0.0, lo: -0.49 * l, hi: 0.49 * l }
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

impl Pairs {
    /// Heap bytes of the lists (memory accounting).
    pub fn heap_bytes(&self) -> u64 {
        (self.j.capacity() * 4 + self.r.capacity() * 8 + self.dw.capacity() * 8 + self.end.capacity() * 4) as u64
    }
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

    /// The entries `at..at + count` (growing the buffers if need be): (j, r) to write into.
    fn room(&mut self, at: usize, count: usize) -> (&mut [u32], &mut [f64]) {
        let (lo, hi) = (at, at + count);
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

    /// Adds a particle without neighbours.
    pub fn close_empty(&mut self) {
        self.close(self.len());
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
    use crate::solver::grid::sort_by_cell;

    /// The shortcut minimum image gives the bits of the full formula, also next to the
    /// margins, at +-0 and for separations of several periods.
    #[test]
    fn fast_separation_is_exact() {
        let full = |d: f64, l: f64| d - l * (d / l).round();
        for l in [0.02, 1.0, 0.285_75, 3.0e-3, 7.7, 0.1 + 0.2] {
            let grid = Grid { origin: [0.0; 3], cell: [l; 3], dims: [1; 3] };
            let images = [[Image::ANY; 3]; 3];
            let search = Search { grid, periodic: [true, false, true], len: [l; 3], support2: 1.0, images };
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

    /// `find_neighbors` (both compiled copies) lists exactly what `for_each_neighbor`
    /// visits, in the same order, with the same r, on grids with and without periodic axes,
    /// also with periods of one, two and three cells; `any_around` and `occupied_around`
    /// agree, and where they say no, there is no neighbour.
    #[test]
    fn find_neighbors_matches_for_each_neighbor() {
        let support = 0.1;
        for (periodic, dims) in [
            ([false, false, true], [7, 5, 4]),
            ([true, false, true], [3, 6, 2]),
            ([true, true, true], [1, 2, 3]),
            ([false, false, false], [6, 6, 6]),
        ] {
            let cell = [0, 1, 2].map(|a| if periodic[a] { 0.11 } else { support });
            let origin = [0, 1, 2].map(|a| if periodic[a] { 0.0 } else { -0.05 });
            let len = [0, 1, 2].map(|a| if periodic[a] { cell[a] * dims[a] as f64 } else { 0.6 });
            let grid = Grid { origin, cell, dims };
            let images = [0, 1, 2].map(|a| if periodic[a] { [0.0, len[a], -len[a]].map(|s| Image::periodic(s, len[a])) } else { [Image::ANY; 3] });
            let search = Search { grid, periodic, len, support2: support * support, images };
            // A jittered lattice, some particles outside the grid on walled axes.
            let mut u = 0.412_345_678_f64;
            let mut next = || {
                u = (u * 997.0 + 0.123_456_7).fract();
                u
            };
            let mut pos: Vec<[f64; 3]> = (0..3000)
                .map(|_| [0, 1, 2].map(|a| if periodic[a] { next() * len[a] } else { -0.08 + 0.66 * next() }))
                .collect();
            pos.push(pos[0]); // a coincident pair
            let keys: Vec<u32> = pos.iter().map(|&x| grid.key(x)).collect();
            let (mut perm, mut cells) = (Vec::new(), CellIndex::default());
            sort_by_cell(&keys, grid.cell_count() as usize, &mut perm, &mut cells);
            let pos: Vec<[f64; 3]> = perm.iter().map(|&k| pos[k as usize]).collect();
            let coords = Coords::new(&pos);
            let (mut fast, mut generic) = (Pairs::default(), Pairs::default());
            let (mut claimed, mut ranges) = (0, 0);
            // Half the particles searched for among the other half, for `occupied_around`.
            let others: Vec<[f64; 3]> = pos.iter().copied().filter(|x| x[0] < 0.2).collect();
            let other_keys: Vec<u32> = others.iter().map(|&x| grid.key(x)).collect();
            let (mut other_perm, mut other_cells) = (Vec::new(), CellIndex::default());
            sort_by_cell(&other_keys, grid.cell_count() as usize, &mut other_perm, &mut other_cells);
            let others: Vec<[f64; 3]> = other_perm.iter().map(|&k| others[k as usize]).collect();
            let near = search.occupied_around(&other_cells);
            for (i, &xi) in pos.iter().enumerate() {
                let mut want = Vec::new();
                search.for_each_neighbor(&cells, &pos, xi, |j, _, r| want.push((j as u32, r.to_bits())));
                search.find_neighbors(&cells, &pos, &coords, xi, &mut fast);
                search.find_neighbors_impl::<false>(&cells, &pos, &coords, xi, &mut generic);
                for got in [&fast, &generic] {
                    let got: Vec<(u32, u64)> = got.range(i).map(|n| (got.j[n], got.r[n].to_bits())).collect();
                    assert_eq!(got, want, "particle {i} at {xi:?}, periodic {periodic:?}");
                }
                if !near[grid.key(xi) as usize] {
                    search.for_each_neighbor(&other_cells, &others, xi, |j, _, _| panic!("{xi:?} has neighbour {j}"));
                }
                // The per-cell test the wall pass skips searches by is the table's.
                assert_eq!(search.any_around(&other_cells, xi), near[grid.key(xi) as usize], "{xi:?}");
                // Where the scan claims the image, it has the exact r^2 of every candidate.
                search.for_each_range(&cells, xi, |lo, hi, side| {
                    let mut r2 = vec![0.0; hi - lo];
                    if search.scan_r2(xi, &coords, lo, side, &mut r2) {
                        for (k, &r2) in r2.iter().enumerate() {
                            let d = search.separation(xi, pos[lo + k]);
                            let exact: f64 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                            assert_eq!(r2.to_bits(), exact.to_bits(), "{xi:?} {:?} {side:?}", pos[lo + k]);
                        }
                        claimed += 1;
                    }
                    ranges += 1;
                });
            }
            if (0..3).all(|a| !periodic[a] || dims[a] >= 4) {
                assert!(claimed * 10 > ranges * 9, "{claimed} of {ranges} ranges in the fast path");
            }
        }
    }
}
