//! Divergence-free SPH (`numerics.formulation = "dfsph"`; Bender & Koschier 2015, 2017):
//! an incompressible pressure found by iteration, so the step follows the flow speed and
//! not a sound speed.
//!
//! The pressure acts as a_i = -sum_j m (pi_i + pi_j) grad W_ij / f_G - sum_w m (pi_i +
//! pi_w) grad W_iw / f_G, pi = p / rho^2. A wall particle has the fluid's mass, as in the
//! summed density, and the pressure of the particle it faces plus the hydrostatic rise
//! between them, pi_w = pi_i + g . (x_w - x_i) / rho0 (Adami et al. 2012's extrapolation
//! with the particle as the only neighbour): the 2 pi_i part is [`WALL_MIRROR`] in the
//! solves, the rise a fixed force ([`wall_rise`]). Measured on the 2-D tank H/20 at 1 s:
//! with Akinci et al. 2012's wall (pi_i alone) the floor row read 1.40 times rho g (H - y)
//! and the tank moved with 5.0e-3 J; with the mirror and the rise every depth is within
//! 2.4 % (the floor row 0.983) and 2.3e-3 J are left, a noise that starts at the free
//! surface, where the kernel is truncated.
//!
//! Two solves per step, each for the pressure that takes a relative density error out of
//! every particle inside the fluid ([`solve`]):
//!
//! - [`density_solve`], before the drift: the density predicted from the velocities,
//!   rho*_i = rho_i + dt D rho_i/Dt, brought to rest;
//! - [`divergence_solve`], after the drift and the new density: D rho_i/Dt brought to zero,
//!   so the velocity that corrected the density does not go on compressing or expanding.
//!
//! Unlike Bender & Koschier's Jacobi iterations (each particle corrected as if its
//! neighbours' pressures stayed), the system is solved by conjugate gradients: the error a
//! pressure field leaves is e - dt^2 D(G pi) / rho0, with G the pressure push and D the
//! density rate its transpose, so the system is symmetric positive definite once the free
//! surface holds pi = 0; alpha_i = 1 / D_i ([`dfsph_factor`]), the inverse of its diagonal,
//! preconditions it. Measured on a 2-D tank 20 particles deep: Jacobi with increments >= 0
//! stalled at 100 iterations, relaxed projected Jacobi took 30-100, conjugate gradients
//! about 30.
//!
//! All sums run in the neighbour lists' fixed order and the inner products in sorted
//! order on one thread, so a run does not depend on the number of threads.

use super::neighbors::{CHUNK, NeighborLists, Search};
use crate::model::{DfsphSettings, Params};
use rayon::prelude::*;

/// Kernel completeness (m sigma_i / rho0) below which a particle is on a free surface (or
/// a splash): its pressure is zero, the solves' Dirichlet condition. The value is the
/// particle shifting's ([`super::shifting::SURFACE`]): the top row of a resting surface has
/// 0.79 at h/dx = 1.3, the row below it 0.99.
pub const SURFACE: f64 = super::shifting::SURFACE;

/// A wall particle's share of its fluid neighbour's pressure in the pair term pi_i + pi_w
/// (the walls mirror the pressure, module doc). The density rate's wall term carries the
/// same factor, so that it stays the pressure push's transpose and the solves' system
/// symmetric: a particle's approach to a wall counts as the compression the mirrored
/// pressure will undo.
pub const WALL_MIRROR: f64 = 2.0;

/// The share of the last step's pressure each solve starts from. The solves find the
/// pressure, not an increment, so the last one is the best first guess there is.
pub const WARM_START: f64 = 1.0;

/// The fluid state a solve reads (sorted order).
pub struct System<'a> {
    /// Summed density, sigma (number density) and the factor alpha of each particle.
    pub rho: &'a [f64],
    pub sigma: &'a [f64],
    pub alpha: &'a [f64],
    pub lists: &'a NeighborLists,
    pub gradients: &'a Gradients,
}

/// The step's kernel gradients, found once per neighbour search and read by every
/// iteration of both solves (which then walk no geometry): grad W_ij of each fluid pair, in
/// the lists' order chunk by chunk, and each particle's wall sum b_i = sum_w m grad W_iw.
/// The walls are at rest and mirror the particle's own pressure, so their push is
/// [`WALL_MIRROR`] pi_i b_i and their density rate [`WALL_MIRROR`] v_i . b_i: one vector per
/// particle instead of a walk over its wall neighbours. Measured on the 3-D closed box
/// (31 250 fluid, 43 024 wall particles, `--profile 10` from rest): the density solve
/// 1.86 s per step before, 0.57 s with them, for 65 MB more (docs/performance.md).
///
/// The pairs' gradients are stored in f32 (rounded once, relative 6e-8; every sum over
/// them runs in f64): the solves' walks stream them from memory, 2.3 M pairs on the closed
/// box, and 16 bytes a pair with the index instead of 28 made the whole run 1.24 times
/// faster (three alternated runs, docs/performance.md). Both halves of the solves' operator
/// read the same rounded values, so it stays exactly symmetric.
#[derive(Default)]
pub struct Gradients {
    pub fluid: Vec<Vec<[f32; 3]>>,
    pub wall: Vec<[f64; 3]>,
}

impl Gradients {
    pub fn heap_bytes(&self) -> u64 {
        self.fluid.iter().map(|c| c.capacity()).sum::<usize>() as u64 * 12 + self.wall.capacity() as u64 * 24
    }
}

/// The [`Gradients`] of the current neighbour lists.
pub fn gradients(params: &Params, pos: &[[f64; 3]], wall_pos: &[[f64; 3]], lists: &NeighborLists, out: &mut Gradients) {
    let m = params.mass;
    out.fluid.resize_with(lists.chunks.len(), Vec::new);
    out.wall.resize(pos.len(), [0.0; 3]);
    out.fluid.par_iter_mut().zip(out.wall.par_chunks_mut(CHUNK)).zip(&lists.chunks).enumerate().for_each(|(c, ((fluid, wall), list))| {
        let search = Search::new(params);
        let fl = &list.fluid;
        fluid.clear();
        for (k, b) in wall.iter_mut().enumerate() {
            let xi = pos[c * CHUNK + k];
            fluid.extend(fl.range(k).map(|n| if fl.r[n] > 0.0 { gradient(search.separation(xi, pos[fl.j[n] as usize]), fl.dw[n], fl.r[n]).map(|c| c as f32) } else { [0.0; 3] }));
            let wl = &list.wall;
            let mut sum = [0.0; 3];
            for n in wl.range(k).filter(|&n| wl.r[n] > 0.0) {
                let g = gradient(search.separation(xi, wall_pos[wl.j[n] as usize]), wl.dw[n], wl.r[n]);
                (0..3).for_each(|a| sum[a] += m * g[a]);
            }
            *b = sum;
        }
    });
}

/// What one solve did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Solve {
    pub iterations: u32,
    /// The mean error when it stopped (relative).
    pub error: f64,
}

/// grad W_ij = dW/dr (x_i - x_j) / r.
#[inline]
fn gradient(d: [f64; 3], dw: f64, r: f64) -> [f64; 3] {
    d.map(|c| dw * c / r)
}

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// alpha_i = 1 / D_i of every fluid particle (0 for a particle without neighbours), from
/// the step's [`Gradients`]: D_i = (|sum_j m grad W_ij + WALL_MIRROR b_i|^2 + sum_j
/// |m grad W_ij|^2) / f_G, the diagonal of the solves' system over dt^2 / rho0.
pub fn dfsph_factor(params: &Params, lists: &NeighborLists, grads: &Gradients, alpha: &mut [f64]) {
    let m = params.mass;
    let tiny = 1.0e-12 * m * m / params.h.powi(2 * params.dimensions as i32 + 2);
    alpha.par_chunks_mut(CHUNK).zip(&lists.chunks).enumerate().for_each(|(c, (alpha, list))| {
        let fl = &list.fluid;
        let g = &grads.fluid[c];
        for (k, out) in alpha.iter_mut().enumerate() {
            let (mut sum, mut squares) = ([0.0; 3], 0.0);
            for n in fl.range(k) {
                let gm = g[n].map(|x| m * x as f64);
                (0..3).for_each(|a| sum[a] += gm[a]);
                squares += dot(gm, gm);
            }
            let b = grads.wall[c * CHUNK + k];
            let total = [0, 1, 2].map(|a| sum[a] + WALL_MIRROR * b[a]);
            let d = (dot(total, total) + squares) / params.gradient_factor;
            *out = if d > tiny { 1.0 / d } else { 0.0 };
        }
    });
}

/// D rho_i/Dt of the velocity field `vel` = sum_j m (v_i - v_j) . grad W_ij +
/// WALL_MIRROR v_i . b_i (walls at rest), for every fluid particle into `out`.
fn density_rate(params: &Params, sys: &System, vel: &[[f64; 3]], out: &mut [f64]) {
    let m = params.mass;
    out.par_chunks_mut(CHUNK).zip(&sys.lists.chunks).enumerate().for_each(|(c, (out, list))| {
        let fl = &list.fluid;
        let g = &sys.gradients.fluid[c];
        for (k, rate) in out.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let vi = vel[i];
            let mut sum = 0.0;
            let range = fl.range(k);
            for (&j, g) in fl.j[range.clone()].iter().zip(&g[range]) {
                let vj = vel[j as usize];
                sum += dot([vi[0] - vj[0], vi[1] - vj[1], vi[2] - vj[2]], g.map(|c| c as f64));
            }
            *rate = m * sum + WALL_MIRROR * dot(vi, sys.gradients.wall[i]);
        }
    });
}

/// The pressure's push per unit dt, (sum_j m (pi_i + pi_j) grad W_ij + WALL_MIRROR pi_i
/// b_i) / f_G, for every fluid particle into `out` (a pressure pi changes the velocities by
/// -dt times it). [`density_rate`] is its transpose: the system the solves invert is
/// symmetric.
fn pressure_push(params: &Params, sys: &System, pi: &[f64], out: &mut [[f64; 3]]) {
    let (m, f) = (params.mass, params.gradient_factor);
    out.par_chunks_mut(CHUNK).zip(&sys.lists.chunks).enumerate().for_each(|(c, (out, list))| {
        let fl = &list.fluid;
        let g = &sys.gradients.fluid[c];
        for (k, push) in out.iter_mut().enumerate() {
            let i = c * CHUNK + k;
            let mut sum = [0.0; 3];
            let (pi_i, range) = (pi[i], fl.range(k));
            for (&j, g) in fl.j[range.clone()].iter().zip(&g[range]) {
                let pij = pi_i + pi[j as usize];
                (0..3).for_each(|a| sum[a] += pij * g[a] as f64);
            }
            let b = sys.gradients.wall[i];
            *push = [0, 1, 2].map(|a| (m * sum[a] + WALL_MIRROR * pi[i] * b[a]) / f);
        }
    });
}

/// The solves' work arrays, kept from step to step.
#[derive(Default)]
pub struct Scratch {
    residual: Vec<f64>,
    preconditioned: Vec<f64>,
    direction: Vec<f64>,
    image: Vec<f64>,
    push: Vec<[f64; 3]>,
    /// The velocities before the solve (each pass of the active set starts from them) and
    /// which particles' pressures are free (inside the fluid and not held at zero).
    start: Vec<[f64; 3]>,
    free: Vec<bool>,
}

impl Scratch {
    pub fn heap_bytes(&self) -> u64 {
        let f = |v: &Vec<f64>| v.capacity() as u64 * 8;
        f(&self.residual) + f(&self.preconditioned) + f(&self.direction) + f(&self.image)
            + (self.push.capacity() + self.start.capacity()) as u64 * 24 + self.free.capacity() as u64
    }
}

/// A fixed-order dot product (sorted order, one thread).
fn inner(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// How many times [`solve`] may hold the particles whose pressure came out negative at zero
/// and solve again before it clamps what is left.
pub const ACTIVE_SET_PASSES: u32 = 4;

/// Solves for the pressure pi >= 0 that takes the relative density error e_i = offset_i +
/// dt D rho_i/Dt / rho0 of the velocities `vel` out of every particle inside the fluid
/// (kernel completeness at least [`SURFACE`]; pi = 0 on the free surface). The error a
/// pressure leaves is e - dt^2 D(G pi) / rho0, G = [`pressure_push`] and D =
/// [`density_rate`] its transpose, so the system is symmetric and positive definite and
/// [`conjugate_gradients`] solves it. A fluid does not pull (and a wall whose mirrored
/// pressure were negative would pull the particle into it), so the pressures that come out
/// negative are held at zero and the rest solved again (an active set, at most
/// [`ACTIVE_SET_PASSES`] passes; then clamped). `pi` holds the last step's pressure on
/// entry (the warm start) and this step's on return; `vel` leaves with its kick. The
/// iterations are those of every pass; the error is the mean compression the pressure
/// leaves inside the fluid, per particle of the fluid ([`compression_left`]).
///
/// Every error a solve stops on counts compression only, max(e, 0): a particle under
/// rest density is where a fluid may be (Bender & Koschier's and SPlisHSPlasH's density
/// error clamps the same way). The conjugate gradients still drive every free particle
/// to e = 0; they stop once the mean compression is within the tolerance. Measured: the
/// 3-D closed box to 0.4 s took 12.6 density iterations per step, where counting |e| at
/// the free particles took 18.9, with the same 175 steps; the 2-D tank's floor -1.2 %
/// (+1.4 % before), its mean compression 2.4e-4 (1.9e-4), the 2-D dam break's front 6.97 %
/// (7.0 %).
#[allow(clippy::too_many_arguments)]
fn solve(params: &Params, sys: &System, dt: f64, limits: (f64, u32), offset: impl Fn(usize) -> f64 + Sync, vel: &mut [[f64; 3]], pi: &mut [f64], scratch: &mut Scratch) -> Solve {
    let n = pi.len();
    let inside = |i: usize| params.mass * sys.sigma[i] >= SURFACE * params.rho0;
    scratch.start.clear();
    scratch.start.extend_from_slice(vel);
    // The errors without pressure: the set starts with the particles inside the fluid that
    // compress, and those the last step's pressure held.
    errors(params, sys, dt, &offset, vel, &mut scratch.residual);
    scratch.free.clear();
    scratch.free.extend((0..n).map(|i| inside(i) && (scratch.residual[i] > 0.0 || pi[i] > 0.0)));
    pi.par_iter_mut().zip(&scratch.free).with_min_len(1024).for_each(|(p, &f)| *p = if f { (WARM_START * *p).max(0.0) } else { 0.0 });
    let mut total = Solve::default();
    for pass in 0..ACTIVE_SET_PASSES {
        if pass > 0 {
            vel.copy_from_slice(&scratch.start);
        }
        let budget = limits.1.saturating_sub(total.iterations).max(1);
        let (done, settled) = conjugate_gradients(params, sys, dt, (limits.0, budget), &offset, &inside, vel, pi, scratch);
        total.iterations += done.iterations;
        if settled {
            // The pass's starting pressure, >= 0 everywhere, already leaves a mean
            // compression within the tolerance: the solve is done.
            total.error = done.error;
            return total;
        }
        // Pressures below zero are held at zero; particles left out that the pressure now
        // compresses join (the iterations kept every particle's residual current).
        let mut changed = false;
        for i in 0..n {
            let f = &mut scratch.free[i];
            if *f && pi[i] < 0.0 {
                (pi[i], *f, changed) = (0.0, false, true);
            } else if !*f && inside(i) && scratch.residual[i] > limits.0 {
                (*f, changed) = (true, true);
            }
        }
        total.error = compression_left(&scratch.residual, &inside);
        if !changed {
            return total;
        }
    }
    // Still negative pressures after the last pass: clamped, and the kick redone.
    pi.par_iter_mut().with_min_len(1024).for_each(|p| *p = p.max(0.0));
    vel.copy_from_slice(&scratch.start);
    pressure_push(params, sys, pi, &mut scratch.push);
    vel.par_iter_mut().zip(&scratch.push).with_min_len(1024).for_each(|(v, g)| (0..3).for_each(|a| v[a] -= dt * g[a]));
    errors(params, sys, dt, &offset, vel, &mut scratch.residual);
    total.error = compression_left(&scratch.residual, &inside);
    total
}

/// Each particle's relative error e_i = offset_i + dt D rho_i/Dt / rho0 under `vel`.
fn errors(params: &Params, sys: &System, dt: f64, offset: &(impl Fn(usize) -> f64 + Sync), vel: &[[f64; 3]], out: &mut Vec<f64>) {
    out.resize(vel.len(), 0.0);
    density_rate(params, sys, vel, out);
    out.par_iter_mut().enumerate().with_min_len(1024).for_each(|(i, e)| *e = offset(i) + dt * *e / params.rho0);
}

/// The error a solve leaves, per particle of the fluid: the compression max(e, 0) inside
/// the fluid (a particle under rest density is where it may be; the free particles are
/// inside), nothing on the surface.
fn compression_left(e: &[f64], inside: &impl Fn(usize) -> bool) -> f64 {
    let sum: f64 = e.iter().enumerate().map(|(i, &e)| if inside(i) { e.max(0.0) } else { 0.0 }).sum();
    if e.is_empty() { 0.0 } else { sum / e.len() as f64 }
}

/// The mean compression max(e, 0) the velocities `vel` leave at the free particles
/// ([`solve`]), per particle of the fluid, with every particle's error into
/// `scratch.residual` ([`errors`]).
fn error_left(params: &Params, sys: &System, dt: f64, offset: &(impl Fn(usize) -> f64 + Sync), vel: &[[f64; 3]], scratch: &mut Scratch) -> f64 {
    errors(params, sys, dt, offset, vel, &mut scratch.residual);
    free_compression(&scratch.residual, &scratch.free)
}

/// The mean compression max(e, 0) at the free particles, per particle of the fluid.
fn free_compression(e: &[f64], free: &[bool]) -> f64 {
    if e.is_empty() { 0.0 } else { e.iter().zip(free).map(|(&e, &f)| if f { e.max(0.0) } else { 0.0 }).sum::<f64>() / e.len() as f64 }
}

/// Conjugate gradients, preconditioned with alpha, for the free particles' pressures
/// ([`solve`]; the others stay as they are, zero): from `pi`, kicking `vel` as it goes,
/// until the mean compression left at the free particles ([`error_left`]) is at most
/// `tolerance` or after `max_iterations`. The residual is updated at every particle, free
/// or not, so the active set reads the errors without another walk over the pairs.
///
/// First, if the starting pressure (>= 0 at the start of every pass of the active set)
/// leaves a mean compression within the tolerance over every particle inside the fluid
/// ([`compression_left`]), it returns at once, settled (true), with that error: the
/// solve needs nothing more. Measured on the 3-D closed box to 0.4 s: 164 of 175 density
/// solves end so, at the start of their third or fourth pass, where every solve ran all
/// four passes and clamped before (the passes skipped did no iteration: the same result).
#[allow(clippy::too_many_arguments)]
fn conjugate_gradients(
    params: &Params,
    sys: &System,
    dt: f64,
    (tolerance, max_iterations): (f64, u32),
    offset: &(impl Fn(usize) -> f64 + Sync),
    inside: &impl Fn(usize) -> bool,
    vel: &mut [[f64; 3]],
    pi: &mut [f64],
    scratch: &mut Scratch,
) -> (Solve, bool) {
    let n = pi.len();
    for v in [&mut scratch.residual, &mut scratch.preconditioned, &mut scratch.direction, &mut scratch.image] {
        v.resize(n, 0.0);
    }
    scratch.push.resize(n, [0.0; 3]);
    // The starting pressure's kick, then the error it leaves.
    pressure_push(params, sys, pi, &mut scratch.push);
    vel.par_iter_mut().zip(&scratch.push).with_min_len(1024).for_each(|(v, g)| (0..3).for_each(|a| v[a] -= dt * g[a]));
    let mut done = Solve { iterations: 0, error: error_left(params, sys, dt, offset, vel, scratch) };
    let all = compression_left(&scratch.residual, inside);
    if all <= tolerance {
        return (Solve { iterations: 0, error: all }, true);
    }
    if done.error <= tolerance {
        return (done, false);
    }
    let Scratch { residual: r, preconditioned: z, direction: d, image: q, push, free, .. } = scratch;
    let f = dt * dt / params.rho0;
    // alpha = 1 / D_i is the inverse of the system's diagonal dt^2 D_i / rho0, over f; the
    // particles outside the set get no pressure.
    let precondition = |r: &[f64], z: &mut [f64]| {
        z.par_iter_mut().zip(r).zip(sys.alpha.par_iter().zip(&*free)).with_min_len(1024).for_each(|((z, &r), (&a, &fr))| *z = if fr { r * a / f } else { 0.0 })
    };
    precondition(r, z);
    d.copy_from_slice(z);
    let mut rz = inner(r, z);
    while done.iterations < max_iterations {
        // q = A d: the error the pressure d takes out, at every particle (d is zero outside
        // the set), so the residuals there stay current for the active set.
        pressure_push(params, sys, d, push);
        density_rate(params, sys, push, q);
        q.par_iter_mut().with_min_len(1024).for_each(|q| *q *= f);
        let dq = inner(d, q);
        if dq <= 0.0 {
            break;
        }
        let step = rz / dq;
        pi.par_iter_mut().zip(&*d).with_min_len(1024).for_each(|(p, &d)| *p += step * d);
        vel.par_iter_mut().zip(&*push).with_min_len(1024).for_each(|(v, g)| (0..3).for_each(|a| v[a] -= dt * step * g[a]));
        r.par_iter_mut().zip(&*q).with_min_len(1024).for_each(|(r, &q)| *r -= step * q);
        done.iterations += 1;
        done.error = free_compression(r, free);
        if done.error <= tolerance {
            break;
        }
        precondition(r, z);
        let rz_next = inner(r, z);
        let beta = rz_next / rz;
        rz = rz_next;
        d.par_iter_mut().zip(&*z).with_min_len(1024).for_each(|(d, &z)| *d = z + beta * *d);
    }
    (done, false)
}

/// The density solve: the pressure that brings the predicted density
/// rho*_i = rho_i + dt D rho_i/Dt to rest inside the fluid; `vel` is the predicted
/// velocity (every other force applied) and leaves with the pressure's kick.
/// `tolerance` is the step's ([`density_tolerance`]).
#[allow(clippy::too_many_arguments)]
pub fn density_solve(params: &Params, settings: &DfsphSettings, tolerance: f64, sys: &System, dt: f64, vel: &mut [[f64; 3]], pi: &mut [f64], scratch: &mut Scratch) -> Solve {
    let offset = |i: usize| sys.rho[i] / params.rho0 - 1.0;
    solve(params, sys, dt, (tolerance, settings.max_iterations), offset, vel, pi, scratch)
}

/// The divergence solve: the pressure that makes D rho_i/Dt zero inside the fluid (the
/// error is dt D rho_i/Dt / rho0).
pub fn divergence_solve(params: &Params, settings: &DfsphSettings, sys: &System, dt: f64, vel: &mut [[f64; 3]], pi: &mut [f64], scratch: &mut Scratch) -> Solve {
    solve(params, sys, dt, (settings.divergence_error, settings.max_iterations), |_| 0.0, vel, pi, scratch)
}

/// The density solve's tolerance for a step of `dt`: where the viscous limit sets the step,
/// `density_error` times dt over the flow's own step, the advective cfl dx / max |v| or
/// gravity's 0.25 sqrt(h / |g|) (whichever is shorter), at most `density_error` itself;
/// elsewhere `density_error`. The tolerance is a mean compression per step, and a solve
/// takes what it leaves out within one step: where the viscous limit makes the step much
/// shorter than the flow's, a compression the tolerance lets build up over many steps
/// comes out in one, and kicks the particles that carry it by about e h / dt.
///
/// Measured on a viscous film (tests/dfsph.rs: nu = 1e-3 m^2/s, 1 cm deep on a 0.57
/// degree slope, H/40, dt = 1.3e-5 s against a flow step of 1.4e-3 s; no particle can be
/// faster than g sin(theta) t = 2 mm/s at 0.02 s), the fastest particle by 0.02 s in the
/// log's diagnostics (every 0.01 s): with a fixed tolerance of 1e-4 1.35 m/s, 1e-5 7.7
/// mm/s, 3e-6 3.1 mm/s, 1e-6 2.0 mm/s; with this one 2.6 mm/s. The test samples every 2.5
/// ms and sees 6.9 mm/s (1.27 m/s at a fixed 1e-4; the GPU path 4.6 mm/s). The flow's step
/// taken from the largest acceleration instead of gravity (as the step limit takes it)
/// gave 4.7 and 9.9 mm/s: the jittering particles' own accelerations shortened it and
/// loosened the tolerance. Where the viscosity does not set the step (the dam break, the
/// closed box, the tank) the runs are the same bits as before. Applied at every step, it
/// also tightened the steps that an output time or an impact shortens (by up to 2 times):
/// the GPU's tank then stopped more than 1 % of its density solves short in f32.
/// `limit` is the step's limit ([`dfsph_dt`]), `dt` the step taken (at most `limit`).
pub fn density_tolerance(params: &Params, settings: &DfsphSettings, dt: f64, limit: f64, max_speed: f64) -> f64 {
    if limit < viscous_dt(params) {
        return settings.density_error;
    }
    let mut flow = f64::INFINITY;
    if max_speed > 0.0 {
        flow = settings.cfl * params.dx / max_speed;
    }
    let g = params.gravity;
    let g = (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt();
    if g > 0.0 {
        flow = flow.min(0.25 * (params.h / g).sqrt());
    }
    if flow.is_finite() { settings.density_error * (dt / flow).min(1.0) } else { settings.density_error }
}

/// The step the flow allows: cfl dx / max |v|, the body-force limit 0.25 sqrt(h / |a|)
/// of the other forces and the explicit viscosity's 0.125 h^2 / nu.
pub fn dfsph_dt(params: &Params, settings: &DfsphSettings, max_speed: f64, max_accel: f64) -> f64 {
    let mut dt = f64::INFINITY;
    if max_speed > 0.0 {
        dt = settings.cfl * params.dx / max_speed;
    }
    if max_accel > 0.0 {
        dt = dt.min(0.25 * (params.h / max_accel).sqrt());
    }
    dt = dt.min(viscous_dt(params));
    if !dt.is_finite() {
        // At rest with nothing acting: a step of the flow's own scale, h / (cfl c0).
        dt = settings.cfl * params.h / params.c0;
    }
    dt
}

/// The explicit viscosity's step limit 0.125 h^2 / nu (infinite without viscosity).
fn viscous_dt(params: &Params) -> f64 {
    if params.nu_max > 0.0 { 0.125 * params.h * params.h / params.nu_max } else { f64::INFINITY }
}

/// The walls' hydrostatic rise, pi_w - pi_i = g . (x_w - x_i) / rho0, as a push per unit dt
/// independent of the pressure: a_i -= sum_w m (g . (x_w - x_i) / rho0) grad W_iw / f_G
/// (added to the other forces).
pub fn wall_rise(params: &Params, pos: &[[f64; 3]], wall_pos: &[[f64; 3]], lists: &NeighborLists, acc: &mut [[f64; 3]]) {
    let m = params.mass;
    let g = params.gravity;
    acc.par_chunks_mut(CHUNK).zip(&lists.chunks).enumerate().for_each(|(c, (acc, list))| {
        let search = Search::new(params);
        for (k, a) in acc.iter_mut().enumerate() {
            let xi = pos[c * CHUNK + k];
            let wl = &list.wall;
            for n in wl.range(k).filter(|&n| wl.r[n] > 0.0) {
                let d = search.separation(xi, wall_pos[wl.j[n] as usize]);
                // x_w - x_i = -d.
                let rise = -(g[0] * d[0] + g[1] * d[1] + g[2] * d[2]) / params.rho0;
                let gw = gradient(d, wl.dw[n], wl.r[n]);
                (0..3).for_each(|q| a[q] -= m * rise * gw[q] / params.gradient_factor);
            }
        }
    });
}
