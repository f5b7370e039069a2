//! The neighbour search against an O(N^2) brute force (issue 22), on both backends.
//!
//! Two small scenes, particles jittered off the lattice with a fixed seed and some moved to
//! edge cases: pairs 1e-9 (relative) inside and outside the kernel support 2h, within the
//! domain and through the periodic seams (also the corner of two seams in 3-D), fluid-wall
//! pairs at the support, coincident and near-coincident particles.
//!
//! - 2-D: x periodic (0.2 m, 7.7 supports, 7 cells), walls below and above, filled.
//! - 3-D: x periodic (0.08 m, 3 cells), z periodic (0.06 m, 2.3 supports: 2 cells, the
//!   search's special case of a period of two cells), walls below and above, two thirds
//!   filled (a free surface, empty cells above it).
//!
//! The reference: every pair (i, j) over all fluid and wall particles and over the periodic
//! images -2..2 on each periodic axis, kept when r^2 < (2h)^2, with the Wendland C2 kernel
//! written out here (normalisation included), not `powder::model::Kernel`.
use crate::common;

use common::*;
use powder::model::Params;
use powder::scene::Resolved;
use powder::scene::resolve::Overrides;
use powder::solver::cpu::density::density;
use powder::solver::cpu::neighbors::{CHUNK, Coords, NeighborLists, Search};
use powder::solver::grid::{CellIndex, sort_by_cell};
use std::f64::consts::PI;

/// The kernel support's relative offset of the edge-case pairs.
const EDGE: f64 = 1e-9;

fn scene_2d() -> String {
    r#"
name = "neighbours_2d"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [0.2, 0.1]
periodic = [true, false]
[gravity]
vector = [0.0, 0.0]
[[fluid]]
min = [0.0, 0.0]
max = [0.2, 0.1]
[resolution]
spacing = 0.01
[numerics]
sound_speed = 10.0
pressure_force = "conservative"
[output]
end_time = 0.01
frame_every = 0.01
"#
    .to_string()
}

fn scene_3d() -> String {
    r#"
name = "neighbours_3d"
[domain]
min = [0.0, 0.0, 0.0]
max = [0.08, 0.06, 0.06]
periodic = [true, false, true]
[gravity]
vector = [0.0, 0.0, 0.0]
[[fluid]]
min = [0.0, 0.0, 0.0]
max = [0.08, 0.04, 0.06]
[resolution]
spacing = 0.01
[numerics]
sound_speed = 10.0
[output]
end_time = 0.01
frame_every = 0.01
"#
    .to_string()
}

/// A 64-bit LCG (Knuth's MMIX constants): uniform in [0, 1).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Wendland C2 W(r) and dW/dr with support 2h, normalised in `dims` dimensions: alpha (1 -
/// q/2)^4 (2q + 1), alpha = 7/(4 pi h^2) in 2-D, 21/(16 pi h^3) in 3-D (Wendland 1995; Dehnen
/// & Aly 2012 with their support H = 2h).
fn wendland(r: f64, h: f64, dims: u32) -> (f64, f64) {
    let alpha = if dims == 2 { 7.0 / (4.0 * PI * h.powi(2)) } else { 21.0 / (16.0 * PI * h.powi(3)) };
    let q = r / h;
    if q >= 2.0 {
        return (0.0, 0.0);
    }
    let t = 1.0 - q / 2.0;
    (alpha * t.powi(4) * (1.0 + 2.0 * q), -5.0 * alpha / h * q * t.powi(3))
}

/// A pair of the reference or of the solver's lists: neighbour j (index into the scene's
/// fluid or wall positions), r, dW/dr.
#[derive(Clone, Copy, Debug)]
struct Pair {
    wall: bool,
    j: usize,
    r: f64,
    dw: f64,
}

/// The O(N^2) reference: for each fluid particle, every fluid (self included) and wall
/// particle over every periodic image within the support, sorted by (wall, j). Also the
/// number of candidate separations closer to the support than 1e-12 relative, where the
/// rounding of r^2 could decide (none may be, so the comparison below is exact).
fn brute_force(p: &Params, fluid: &[[f64; 3]], walls: &[[f64; 3]]) -> (Vec<Vec<Pair>>, usize) {
    let len = p.domain_len();
    let s2 = (2.0 * p.h) * (2.0 * p.h);
    let images = |a: usize| if p.periodic[a] { -2..=2 } else { 0..=0 };
    let mut ambiguous = 0;
    let lists = fluid
        .iter()
        .map(|xi| {
            let mut out = Vec::new();
            for (wall, set) in [(false, fluid), (true, walls)] {
                for (j, xj) in set.iter().enumerate() {
                    for kz in images(2) {
                        for ky in images(1) {
                            for kx in images(0) {
                                let k = [kx, ky, kz];
                                let d: [f64; 3] = std::array::from_fn(|a| xi[a] - (xj[a] + k[a] as f64 * len[a]));
                                let r2 = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
                                if (r2 - s2).abs() < 1e-12 * s2 {
                                    ambiguous += 1;
                                }
                                if r2 < s2 {
                                    let r = r2.sqrt();
                                    out.push(Pair { wall, j, r, dw: wendland(r, p.h, p.dimensions).1 });
                                }
                            }
                        }
                    }
                }
            }
            out.sort_by_key(|q| (q.wall, q.j));
            out
        })
        .collect();
    (lists, ambiguous)
}

/// The solver's lists and number densities, built as `CpuSolver::evaluate` builds them:
/// both sets sorted by cell key (`sort_by_cell`), walls' occupancy per cell
/// (`Search::occupied_around`), then `density`. Returned per fluid particle in the scene's
/// order, neighbours as scene indices, sorted by (wall, j), with sigma.
fn solver_lists(p: &Params, fluid: &[[f64; 3]], walls: &[[f64; 3]]) -> (Vec<Vec<Pair>>, Vec<f64>) {
    let n_cells = p.grid.cell_count() as usize;
    let sorted = |set: &[[f64; 3]]| {
        let keys: Vec<u32> = set.iter().map(|&x| p.grid.key(x)).collect();
        let (mut perm, mut cells) = (Vec::new(), CellIndex::default());
        sort_by_cell(&keys, n_cells, &mut perm, &mut cells);
        let pos: Vec<[f64; 3]> = perm.iter().map(|&k| set[k as usize]).collect();
        (pos, perm, cells)
    };
    let (pos, perm, cells) = sorted(fluid);
    let (wall_pos, wall_perm, wall_cells) = sorted(walls);
    let wall_near = Search::new(p).occupied_around(&wall_cells);
    let n = pos.len();
    let (mut sigma, mut volume, mut rho, mut pressure) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut lists = NeighborLists::default();
    density(
        p,
        &pos,
        &Coords::new(&pos),
        &cells,
        &wall_pos,
        &Coords::new(&wall_pos),
        &wall_cells,
        &wall_near,
        &vec![1.0; n],
        &mut sigma,
        &mut volume,
        &mut rho,
        &mut pressure,
        &mut lists,
    );
    let mut out = vec![Vec::new(); n];
    let mut sigma_by_scene = vec![0.0; n];
    for (s, &orig) in perm.iter().enumerate() {
        let chunk = &lists.chunks[s / CHUNK];
        let k = s % CHUNK;
        let mut mine = Vec::new();
        for (wall, pairs, back) in [(false, &chunk.fluid, &perm), (true, &chunk.wall, &wall_perm)] {
            for e in pairs.range(k) {
                mine.push(Pair { wall, j: back[pairs.j[e] as usize] as usize, r: pairs.r[e], dw: pairs.dw[e] });
            }
        }
        mine.sort_by_key(|q| (q.wall, q.j));
        out[orig as usize] = mine;
        sigma_by_scene[orig as usize] = sigma[s];
        assert_eq!(rho[s], p.particle_mass(1.0) * sigma[s], "rho = m sigma");
    }
    (out, sigma_by_scene)
}

/// A pair placed on purpose: particle `i` at distance 2h (1 + `offset`) of fluid particle
/// or wall `j` (minimum image), or `near` for (near-)coincident particles.
struct Edge {
    i: usize,
    wall: bool,
    j: usize,
    /// The pair must be in the lists.
    inside: bool,
}

/// The scene's fluid jittered by up to +-0.3 dx per axis (in the plane in 2-D; wrapped on
/// periodic axes, kept inside on walled ones), then particles moved to the edge cases:
/// pairs at 2h (1 -+ 1e-9) in the bulk, through each seam, through two seams at once
/// (3-D), to a wall particle, to a wall particle through a seam; one exactly coincident and
/// one 1e-9 h off another.
fn place(res: &Resolved, seed: u64) -> (Vec<[f64; 3]>, Vec<Edge>) {
    let p = &res.params;
    let (lo, hi, len) = (p.domain_min, p.domain_max, p.domain_len());
    let dims = p.dimensions as usize;
    let s = 2.0 * p.h;
    let mut rng = Lcg(seed);
    let wrap = |mut x: [f64; 3]| {
        for a in 0..3 {
            if p.periodic[a] {
                x[a] = lo[a] + (x[a] - lo[a]).rem_euclid(len[a]);
            }
        }
        x
    };
    let mut pos: Vec<[f64; 3]> = res
        .fluid_pos
        .iter()
        .map(|x| {
            let mut y = *x;
            for a in 0..dims {
                y[a] += (rng.next() - 0.5) * 0.6 * p.dx;
                if !p.periodic[a] {
                    y[a] = y[a].clamp(lo[a] + 0.05 * p.dx, hi[a] - 0.05 * p.dx);
                }
            }
            wrap(y)
        })
        .collect();
    // Unit directions: in the plane in 2-D; with a z part in 3-D.
    let dir = |ang: f64, tilt: f64| -> [f64; 3] {
        if dims == 2 {
            [ang.cos(), ang.sin(), 0.0]
        } else {
            [ang.cos() * tilt.cos(), ang.sin() * tilt.cos(), tilt.sin()]
        }
    };
    let at = |x: [f64; 3], u: [f64; 3], dist: f64| wrap(std::array::from_fn(|a| x[a] + dist * u[a]));
    let mid = |f: [f64; 3]| -> [f64; 3] { std::array::from_fn(|a| lo[a] + f[a] * len[a]) };
    let nearest_wall = |x: [f64; 3]| -> usize {
        let d2 = |w: &[f64; 3]| (0..3).map(|a| (w[a] - x[a]).powi(2)).sum::<f64>();
        (0..res.wall_pos.len()).min_by(|&a, &b| d2(&res.wall_pos[a]).total_cmp(&d2(&res.wall_pos[b]))).unwrap()
    };
    let z = if dims == 3 { 0.5 } else { 0.0 };
    let mut edges = Vec::new();
    let n = pos.len();
    let mut next = 7usize; // particles moved: every 13th from the 20th on
    let mut take = || {
        next += 13;
        next % n
    };
    // Fluid-fluid pairs: anchor fraction of the domain, direction, and per sign of offset.
    let fluid_cases: Vec<([f64; 3], [f64; 3])> = {
        let mut v = vec![
            ([0.5, 0.5, z], dir(0.3, 0.4)),       // bulk
            ([0.02, 0.3, z], dir(PI - 0.4, 0.2)), // through the x seam (low end)
            ([0.98, 0.6, z], dir(0.2, -0.3)),     // through the x seam (high end)
        ];
        if dims == 3 {
            v.push(([0.4, 0.3, 0.03], dir(1.2, -1.1))); // through the z seam
            v.push(([0.97, 0.5, 0.98], dir(0.3, 0.9))); // through both seams
            v.push(([0.03, 0.2, 0.02], dir(PI + 0.5, -0.6))); // both seams, low ends
        }
        v
    };
    for (frac, u) in fluid_cases {
        for (sign, inside) in [(-1.0, true), (1.0, false)] {
            let (i, j) = (take(), take());
            // The anchors of the two signs apart, so each pair is only near its own partner's support.
            let anchor = mid(frac);
            let anchor = if inside { anchor } else { at(anchor, [0.0, 1.0, 0.0], 0.3 * p.dx) };
            pos[j] = anchor;
            pos[i] = at(anchor, u, s * (1.0 + sign * EDGE));
            edges.push(Edge { i, wall: false, j, inside });
        }
    }
    // Fluid-wall pairs: a wall particle of the lower wall's inner layer, the fluid particle
    // up from it at the support; and the same through the x seam.
    for (x0, angles) in [(0.6, [1.2, 1.9]), (0.005, [PI - 1.1, PI - 1.3]), (0.99, [1.1, 1.3])] {
        let mut target = mid([x0, 0.0, z]);
        target[1] = lo[1] - 0.5 * p.dx;
        let w = nearest_wall(wrap(target));
        for (ang, sign, inside) in [(angles[0], -1.0, true), (angles[1], 1.0, false)] {
            let i = take();
            pos[i] = at(res.wall_pos[w], dir(ang, if dims == 3 { 0.3 } else { 0.0 }), s * (1.0 + sign * EDGE));
            assert!(pos[i][1] > lo[1], "edge particle inside the fluid region: {:?}", pos[i]);
            edges.push(Edge { i, wall: true, j: w, inside });
        }
    }
    // Coincident and near-coincident.
    for off in [0.0, EDGE * p.h] {
        let (i, j) = (take(), take());
        pos[i] = pos[j];
        pos[i][0] += off;
        edges.push(Edge { i, wall: false, j, inside: true });
    }
    (pos, edges)
}

/// CPU: the lists are the brute force's pairs, each exactly once, none more, with r and
/// dW/dr to 1e-12 of the support and of dW/dr's largest value, and sigma to 1e-13
/// relative. Measured: the lists equal the reference pair for pair in both scenes (2-D:
/// ~4 300 pairs, ~430 with walls; 3-D: ~12 600, ~1 600 with walls); r agrees to 2.4e-17 m
/// (an ulp of the coordinates, the minimum image taken differently), dW/dr to ~1e-15 of
/// its largest value and sigma to 1.0e-15 relative. A wrong minimum image, a missed cell across a seam (also
/// the period of two cells), `<=` for `<` at the support, a missed wall cell
/// (`occupied_around`) or a neighbour listed twice fails the pair comparison; a wrong
/// normalisation or kernel shape the sigma bound.
fn check_cpu_lists(text: &str, seed: u64) -> (Vec<[f64; 3]>, Resolved) {
    let res = resolve(text, &Overrides::default());
    let p = &res.params;
    let (pos, edges) = place(&res, seed);
    let (want, ambiguous) = brute_force(p, &pos, &res.wall_pos);
    assert_eq!(ambiguous, 0, "a candidate within 1e-12 of the support: the comparison would be a matter of rounding");
    let (got, sigma) = solver_lists(p, &pos, &res.wall_pos);
    let s = 2.0 * p.h;
    let dw_scale = (1..100).map(|k| wendland(k as f64 * s / 100.0, p.h, p.dimensions).1.abs()).fold(0.0, f64::max);
    // The edge cases are really there (in the reference): the test is not on a lattice only.
    for e in &edges {
        let found = want[e.i].iter().filter(|q| q.wall == e.wall && q.j == e.j).count();
        assert_eq!(found, e.inside as usize, "edge case ({} -> {} wall {}) in the reference", e.i, e.j, e.wall);
        if e.inside && e.i != e.j {
            let r = want[e.i].iter().find(|q| q.wall == e.wall && q.j == e.j).unwrap().r;
            assert!(r < 1e-6 * s || (s - r) < 2.0 * EDGE * s, "edge pair at r = {r}, support {s}");
        }
    }
    let (mut pairs, mut wall_pairs, mut worst_r, mut worst_dw, mut worst_sigma) = (0, 0, 0.0f64, 0.0f64, 0.0f64);
    for i in 0..pos.len() {
        let (w, g) = (&want[i], &got[i]);
        let ids = |l: &[Pair]| l.iter().map(|q| (q.wall, q.j)).collect::<Vec<_>>();
        assert_eq!(
            ids(g),
            ids(w),
            "particle {i} at {:?}: solver's neighbours (left) against the brute force (right)",
            pos[i]
        );
        let mut sum = 0.0;
        for (a, b) in g.iter().zip(w) {
            worst_r = worst_r.max((a.r - b.r).abs());
            worst_dw = worst_dw.max((a.dw - b.dw).abs());
            assert!(
                (a.r - b.r).abs() <= 1e-12 * s,
                "particle {i}, neighbour {:?}: r {} against {}",
                (b.wall, b.j),
                a.r,
                b.r
            );
            assert!(
                (a.dw - b.dw).abs() <= 1e-12 * dw_scale,
                "particle {i}, neighbour {:?}: dW/dr {} against {}",
                (b.wall, b.j),
                a.dw,
                b.dw
            );
            sum += wendland(b.r, p.h, p.dimensions).0;
        }
        let rel = (sigma[i] - sum).abs() / sum;
        worst_sigma = worst_sigma.max(rel);
        assert!(rel < 1e-13, "particle {i}: sigma {} against the brute force {sum}", sigma[i]);
        pairs += w.len();
        wall_pairs += w.iter().filter(|q| q.wall).count();
    }
    eprintln!(
        "{}-D, {} fluid, {} walls: {pairs} pairs ({wall_pairs} with walls) as the brute force; r within {worst_r:.1e} m, dW/dr within {:.1e} of its largest, sigma within {worst_sigma:.1e} relative",
        p.dimensions,
        pos.len(),
        res.wall_pos.len(),
        worst_dw / dw_scale
    );
    assert!(wall_pairs > 0 && pairs > 10 * pos.len(), "the scene has the pairs it is meant to");
    (pos, res)
}

#[test]
fn cpu_lists_are_the_brute_force_pairs_2d() {
    for seed in [1, 2, 3] {
        check_cpu_lists(&scene_2d(), seed);
    }
}

#[test]
fn cpu_lists_are_the_brute_force_pairs_3d() {
    for seed in [1, 2] {
        let (_, res) = check_cpu_lists(&scene_3d(), seed);
        // The z period is two cells: the search's special case (each cell once).
        assert_eq!(res.params.grid.dims[2], 2, "grid {:?}", res.params.grid.dims);
    }
}

/// The number density m sigma each backend reports in its first frame (after `new`, which
/// evaluates the initial state) at the placed positions, against m sum_j W_ij of the brute
/// force. Returns the largest relative error.
fn frame_density_error(which: Which, text: &str, seed: u64) -> f64 {
    let mut res = resolve(text, &Overrides::default());
    let (pos, _) = place(&res, seed);
    let (want, _) = brute_force(&res.params, &pos, &res.wall_pos);
    res.fluid_pos = pos;
    let p = &res.params;
    let m = p.particle_mass(1.0);
    let mut b = backend(which, &res);
    let frame = b.frame(0.0, 0).expect("frame");
    assert_eq!(frame.len(), want.len());
    let mut worst = 0.0f64;
    for (i, w) in want.iter().enumerate() {
        let rho = m * w.iter().map(|q| wendland(q.r, p.h, p.dimensions).0).sum::<f64>();
        let got = frame.density[i] as f64;
        worst = worst.max((got - rho).abs() / rho);
    }
    worst
}

/// CPU solver, the whole path (sort of the scene's particles, the search, the sums): each
/// particle's density in the f32 frame is the brute force's to the frame's rounding, half
/// an f32 ulp (2^-24 = 5.96e-8 relative; bound 6.5e-8). Measured: 5.7e-8, the rounding
/// alone. A lost or doubled pair changes a density by W(r)/sigma, above the bound for every
/// pair closer than 0.98 of the support.
#[test]
fn cpu_solver_density_is_the_brute_force_sum() {
    for (text, seed) in [(scene_2d(), 4), (scene_3d(), 5)] {
        let worst = frame_density_error(Which::Cpu, &text, seed);
        eprintln!("CPU solver: density within {worst:.2e} of the brute force");
        assert!(worst < 6.5e-8, "CPU density off the brute force by {worst:.2e} relative");
    }
}

/// GPU: there are no lists to read, so its densities (f32 throughout: positions rounded to
/// f32, separation, r, W and the sum) against the f64 brute force. The bound 2e-6 relative:
/// the coordinates (<= 0.2 m) are rounded to 7.5e-9 m, so r by up to ~2e-8 m, which moves
/// W by |dW/dr| 2e-8 ~ 2e-8/h ~ 1.5e-6 of W per pair at worst and ~1e-7 of sigma over a
/// particle's pairs with random signs; the f32 kernel and the sum of ~20 (2-D) to ~70
/// (3-D) terms add a few ulps (6e-8 each). Measured: 4.3e-7 (2-D) and 6.7e-7 (3-D), so the
/// bound has a margin of 3x; lavapipe is deterministic, another adapter may round
/// differently within the same analysis. A lost or doubled pair is seen wherever its
/// W(r)/sigma exceeds 2e-6, which is every pair closer than 0.96 of the support (Wendland
/// C2: W/W(0) = (1 - q/2)^4 (2q + 1), W(0)/sigma = 0.33 in 2-D, 0.19 in 3-D); a pair at
/// the support read as outside or inside on the GPU costs W(2h (1 - 1e-9)) ~ 1e-36 W(0),
/// which this cannot see and need not.
#[test]
fn gpu_density_is_the_brute_force_sum() {
    for (text, seed) in [(scene_2d(), 4), (scene_3d(), 5)] {
        let worst = frame_density_error(Which::Gpu, &text, seed);
        eprintln!("GPU: density within {worst:.2e} of the brute force");
        assert!(worst < 2e-6, "GPU density off the brute force by {worst:.2e} relative");
    }
}
