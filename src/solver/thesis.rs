//! The seed thesis's own algorithm (its chapter 4), kept so users can run old and new on the
//! same scene (`numerics.formulation = "thesis"`). CPU, f64, written to be read; this is a
//! comparison baseline, not a solver to trust. Per fixed step dt:
//!
//! 1. density (Algorithm 4.4): rho_i = sum_j m_j W_poly6 - (rho0_i - rho_r,i), with rho_r the
//!    particle's "reference density" that the mixing changes and rho0_i its initial one;
//! 2. pressure (Algorithm 4.5): p_i = (k rho_r / gamma) ((rho_i / rho_r)^gamma - 1), k = c0^2,
//!    clamped at zero unless `numerics.clamp_negative_pressure = false` (the seed does not
//!    clamp, and with a stiffness from the flow speed its free surface, where the poly6 sum
//!    is cut short, then pulls itself apart within ten steps: the seed's author tuned k by
//!    hand instead), and alpha_i = rho_i sum_j m_j (log rho_j / rho_j^2 + log rho_i / rho_i^2)
//!    lap W_poly6, the seed's lap(log rho);
//! 3. forces (Algorithm 4.6), with the symmetric SPH forms of the seed's section 3.3.3
//!    (`<grad f> = rho_i sum_j m_j (f_i/rho_i^2 + f_j/rho_j^2) grad W`, not the difference form):
//!    -grad p (spiky), mu lap v (viscosity kernel), -4 nu_bar mu0 grad alpha,
//!    -2 nu_bar (grad v)^T grad rho + 2 nu_bar (grad v) grad rho, rho g; and the density
//!    change D rho_r / Dt = 2 nu_bar rho_i sum_j m_j (1/rho_i + 1/rho_j) lap W_poly6;
//! 4. semi-implicit Euler (Algorithm 4.7): v += a dt, x += v dt, then the box: a particle
//!    outside is put back on the face; on the floor (the face gravity points at) its
//!    velocity is zeroed (the seed's no-slip), on the other faces its normal velocity.
//!
//! Of this project's numerics it takes the sound speed (k = c0^2), the Tait exponent, the
//! clamp, h (the support is 2h) and the fixed step; `artificial_viscosity`, the kernel choice
//! and the walls' slip condition are not part of the seed's algorithm and are not used.
//!
//! Where the seed's listing and its equations differ, the equations are followed: the
//! listing's sign of the (grad v) grad rho term is the opposite of its equation 3.3.3.3,
//! and its density change omits the rho_i factor of its section 3.3.3.2. The non-difference
//! forms of grad rho and lap rho do not vanish for a uniform field where the kernel support
//! is cut by a free surface: that, and the reference-density correction, are what the
//! seed's conclusion reports as a compressed core and an over-expanding cloud.

use super::cpu::neighbors::Search;
use super::grid::{CellIndex, sort_by_cell};
use super::cpu::reduce::{ReduceView, reduce};
use super::{Advance, Backend, BackendInfo, Failure, Reduction};
use crate::Result;
use crate::model::{Params, mueller::Mueller};
use crate::record::ParticleFrame;
use crate::scene::Resolved;
use rayon::prelude::*;

pub struct ThesisSolver {
    params: Params,
    /// Simulation time of the state (the gravity ramp).
    t: f64,
    kernel: Mueller,
    /// Thesis mixture coefficients: nu_bar, mu0 (0 for a single phase).
    nu_bar: f64,
    mu0: f64,
    pos: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
    acc: Vec<[f64; 3]>,
    /// Constant particle mass rho0_i dx^3 (seed section 4.3.1).
    mass: Vec<f64>,
    rho0: Vec<f64>,
    /// The reference density, changed by the mixing.
    rho_r: Vec<f64>,
    rho: Vec<f64>,
    p: Vec<f64>,
    alpha: Vec<f64>,
    drho: Vec<f64>,
    /// Neighbour search: sorted copy of the positions and the permutation.
    keys: Vec<u32>,
    perm: Vec<u32>,
    cells: CellIndex,
    sorted: Vec<[f64; 3]>,
    ids: Vec<u32>,
    /// rho_r as phi, and V = m / rho, for the shared reduction.
    phi: Vec<f64>,
    volume: Vec<f64>,
    /// The box's wall lattice, recorded as the boundary geometry only (the seed's faces are
    /// if-statements, not particles).
    wall_pos: Vec<[f64; 3]>,
}

impl ThesisSolver {
    pub fn new(res: &Resolved) -> ThesisSolver {
        let params = res.params.clone();
        let n = res.fluid_pos.len();
        let dx3 = params.dx.powi(3);
        let rho0: Vec<f64> = res.fluid_phi.iter().map(|&phi| params.rest_density(phi)).collect();
        let (nu_bar, mu0) = match &params.mixture {
            Some(m) => (m.nu_bar.unwrap_or(0.0), m.mu0),
            None => (0.0, 0.0),
        };
        let mut s = ThesisSolver {
            kernel: Mueller { s: 2.0 * params.h, dims: params.dimensions },
            nu_bar,
            mu0,
            pos: res.fluid_pos.clone(),
            vel: res.fluid_vel.clone(),
            acc: vec![[0.0; 3]; n],
            mass: rho0.iter().map(|r| r * dx3).collect(),
            rho_r: rho0.clone(),
            rho0,
            rho: vec![0.0; n],
            p: vec![0.0; n],
            alpha: vec![0.0; n],
            drho: vec![0.0; n],
            keys: vec![0; n],
            perm: Vec::new(),
            cells: CellIndex::default(),
            sorted: vec![[0.0; 3]; n],
            ids: (0..n as u32).collect(),
            phi: res.fluid_phi.clone(),
            volume: vec![0.0; n],
            wall_pos: res.wall_pos.clone(),
            t: 0.0,
            params,
        };
        s.evaluate();
        s
    }

    /// Dynamic viscosity of a particle of reference density rho_r: mu0 + nu_bar rho (the
    /// single-phase viscosity without a mixture).
    fn mu(&self, rho_r: f64) -> f64 {
        match &self.params.mixture {
            Some(_) => self.mu0 + self.nu_bar * rho_r,
            None => self.params.rho0 * self.params.nu,
        }
    }

    /// Visits the neighbours of particle i (original index j, x_i - x_j, r).
    fn neighbors(&self, search: &Search, i: usize, mut f: impl FnMut(usize, [f64; 3], f64)) {
        search.for_each_neighbor(&self.cells, &self.sorted, self.pos[i], |k, d, r| f(self.perm[k] as usize, d, r));
    }

    fn evaluate(&mut self) {
        let prm = &self.params;
        let grid = prm.grid;
        for (k, x) in self.keys.iter_mut().zip(&self.pos) {
            *k = grid.key(*x);
        }
        sort_by_cell(&self.keys, grid.cell_count() as usize, &mut self.perm, &mut self.cells);
        for (s, &k) in self.sorted.iter_mut().zip(&self.perm) {
            *s = self.pos[k as usize];
        }
        let search = Search::new(prm);
        let kern = self.kernel;
        let gamma = prm.gamma;
        let k_gas = prm.c0 * prm.c0;

        // 1. Density with the reference-density correction; 2. pressure.
        let rho: Vec<f64> = (0..self.pos.len())
            .into_par_iter()
            .map(|i| {
                let mut sum = 0.0;
                self.neighbors(&search, i, |j, _, r| sum += self.mass[j] * kern.poly6(r));
                sum - (self.rho0[i] - self.rho_r[i])
            })
            .collect();
        self.rho = rho;
        let clamp = prm.clamp_negative_pressure;
        self.p = (0..self.pos.len())
            .map(|i| {
                let p = k_gas * self.rho_r[i] / gamma * ((self.rho[i] / self.rho_r[i]).powf(gamma) - 1.0);
                if clamp { p.max(0.0) } else { p }
            })
            .collect();
        let alpha: Vec<f64> = (0..self.pos.len())
            .into_par_iter()
            .map(|i| {
                let ri = self.rho[i];
                let mut s = 0.0;
                self.neighbors(&search, i, |j, _, r| {
                    let rj = self.rho[j];
                    s += self.mass[j] * (rj.ln() / (rj * rj) + ri.ln() / (ri * ri)) * kern.poly6_laplacian(r);
                });
                ri * s
            })
            .collect();
        self.alpha = alpha;

        // 3. Forces and the density change.
        let g = prm.gravity_at(self.t);
        let nb = self.nu_bar;
        let coef_ll = 4.0 * nb * self.mu0;
        let out: Vec<([f64; 3], f64)> = (0..self.pos.len())
            .into_par_iter()
            .map(|i| {
                let (ri, pi, ai, vi) = (self.rho[i], self.p[i], self.alpha[i], self.vel[i]);
                let (mut gp, mut ga, mut gr, mut lv, mut lr) = ([0.0; 3], [0.0; 3], [0.0; 3], [0.0; 3], 0.0);
                let mut gv = [[0.0; 3]; 3];
                self.neighbors(&search, i, |j, d, r| {
                    if j == i {
                        return;
                    }
                    let (rj, pj, aj, vj, mj) = (self.rho[j], self.p[j], self.alpha[j], self.vel[j], self.mass[j]);
                    let spiky = kern.spiky_grad_factor(r);
                    let poly = kern.poly6_grad_factor(r);
                    let dv = [vj[0] - vi[0], vj[1] - vi[1], vj[2] - vi[2]];
                    lr += mj * (1.0 / ri + 1.0 / rj) * kern.poly6_laplacian(r);
                    for a in 0..3 {
                        gp[a] += mj * (pi / (ri * ri) + pj / (rj * rj)) * spiky * d[a];
                        ga[a] += mj * (ai / (ri * ri) + aj / (rj * rj)) * poly * d[a];
                        gr[a] += mj * (1.0 / ri + 1.0 / rj) * poly * d[a];
                        lv[a] += mj * dv[a] * kern.viscosity_laplacian(r);
                        for b in 0..3 {
                            gv[a][b] += mj * dv[a] * poly * d[b];
                        }
                    }
                });
                let mu = self.mu(self.rho_r[i]);
                let grad_rho = gr.map(|c| ri * c);
                let gvt_gr = [0, 1, 2].map(|a| (0..3).map(|b| gv[b][a] / ri * grad_rho[b]).sum::<f64>());
                let gv_gr = [0, 1, 2].map(|a| (0..3).map(|b| gv[a][b] / ri * grad_rho[b]).sum::<f64>());
                let f = [0, 1, 2].map(|a| {
                    -ri * gp[a] + mu * lv[a] / ri - coef_ll * ri * ga[a] - 2.0 * nb * gvt_gr[a] + 2.0 * nb * gv_gr[a] + ri * g[a]
                });
                (f.map(|c| c / ri), 2.0 * nb * ri * lr)
            })
            .collect();
        for (i, (a, dr)) in out.into_iter().enumerate() {
            self.acc[i] = a;
            self.drho[i] = dr;
        }
        self.sync_views();
    }

    /// phi from rho_r and V = m / rho, for the reduction and frames.
    fn sync_views(&mut self) {
        let prm = &self.params;
        for i in 0..self.pos.len() {
            self.phi[i] = match &prm.mixture {
                Some(m) if m.rho_plus > m.rho_minus => (self.rho_r[i] - m.rho_minus) / (m.rho_plus - m.rho_minus),
                _ => 1.0,
            };
            self.volume[i] = self.mass[i] / self.rho[i];
        }
    }

    /// 4. Semi-implicit Euler and the box.
    fn integrate(&mut self, dt: f64) {
        let prm = &self.params;
        let up = prm.up;
        let floor_axis = (0..3).find(|&a| up[a] != 0.0).unwrap_or(1);
        for i in 0..self.pos.len() {
            let (x, v) = (&mut self.pos[i], &mut self.vel[i]);
            for a in 0..3 {
                v[a] += self.acc[i][a] * dt;
                x[a] += v[a] * dt;
            }
            for a in 0..3 {
                let (lo, hi) = (prm.domain_min[a], prm.domain_max[a]);
                if prm.periodic[a] {
                    x[a] = lo + (x[a] - lo).rem_euclid(hi - lo);
                    continue;
                }
                let floor_face = a == floor_axis && ((up[a] > 0.0 && x[a] < lo) || (up[a] < 0.0 && x[a] > hi));
                if x[a] < lo || x[a] > hi {
                    x[a] = x[a].clamp(lo, hi);
                    if floor_face {
                        *v = [0.0; 3];
                    } else {
                        v[a] = 0.0;
                    }
                }
            }
            self.rho_r[i] += self.drho[i] * dt;
        }
    }

    fn reduce_state(&self) -> Reduction {
        let view = ReduceView {
            pos: &self.pos,
            vel: &self.vel,
            acc: &self.acc,
            rho: &self.rho,
            volume: &self.volume,
            phi: &self.phi,
            wall_rho: &[],
            wall_phi: &[],
            wall_pos: &[],
        };
        reduce(&self.params, &view, &self.ids, &self.ids)
    }
}

impl Backend for ThesisSolver {
    fn memory_bytes(&self) -> u64 {
        fn b<T>(v: &Vec<T>) -> u64 {
            (v.capacity() * std::mem::size_of::<T>()) as u64
        }
        b(&self.pos) + b(&self.vel) + b(&self.acc) + b(&self.mass) + b(&self.rho0) + b(&self.rho_r) + b(&self.rho)
            + b(&self.p) + b(&self.alpha) + b(&self.drho) + b(&self.keys) + b(&self.perm) + b(&self.cells.first)
            + b(&self.sorted) + b(&self.ids) + b(&self.phi) + b(&self.volume) + b(&self.wall_pos)
    }

    fn info(&self) -> BackendInfo {
        BackendInfo {
            name: "cpu".into(),
            adapter: format!("CPU, seed thesis formulation, {} rayon threads", rayon::current_num_threads()),
            driver: "none".into(),
            precision: "f64".into(),
        }
    }

    fn fluid_count(&self) -> usize {
        self.pos.len()
    }

    fn advance(&mut self, t: f64, remaining: f64, max_steps: u32) -> Result<Advance> {
        self.t = t;
        let mut adv = Advance { elapsed: 0.0, steps: 0, last_dt: 0.0, reached: false, failure: None };
        let fixed = self.params.fixed_dt;
        for _ in 0..max_steps {
            let r = self.reduce_state();
            if let Some((particle, cause)) = r.bad {
                adv.failure = Some(Failure { particle, cause, steps_before: adv.steps });
                break;
            }
            let left = remaining - adv.elapsed;
            if left <= 0.0 {
                adv.reached = true;
                break;
            }
            // A fixed step; only the last before a sample is shortened to land on it.
            let dt = if left <= fixed * (1.0 + 1e-9) { left } else { fixed };
            self.integrate(dt);
            self.t += dt;
            self.evaluate();
            adv.elapsed += dt;
            adv.steps += 1;
            adv.last_dt = dt;
            if dt == left {
                adv.reached = true;
                break;
            }
        }
        Ok(adv)
    }

    fn reduce(&mut self) -> Result<Reduction> {
        Ok(self.reduce_state())
    }

    fn frame(&mut self, t: f64, step: u64) -> Result<ParticleFrame> {
        let n = self.pos.len();
        Ok(ParticleFrame {
            t,
            step,
            id: (0..n as u32).collect(),
            position: self.pos.iter().map(|x| x.map(|c| c as f32)).collect(),
            velocity: self.vel.iter().map(|v| v.map(|c| c as f32)).collect(),
            density: self.rho.iter().map(|&r| r as f32).collect(),
            pressure: self.p.iter().map(|&p| p as f32).collect(),
            phi: self.phi.iter().map(|&f| f as f32).collect(),
            phase: vec![0; n],
        })
    }

    fn boundary(&mut self) -> Result<ParticleFrame> {
        // The box's geometry, as the powder formulation's wall lattice (pressure 0: the
        // seed's faces take no part in the sums).
        let nw = self.wall_pos.len();
        Ok(ParticleFrame {
            t: 0.0,
            step: 0,
            id: (0..nw as u32).collect(),
            position: self.wall_pos.iter().map(|x| x.map(|c| c as f32)).collect(),
            velocity: vec![[0.0; 3]; nw],
            density: vec![self.params.rho0 as f32; nw],
            pressure: vec![0.0; nw],
            phi: vec![1.0; nw],
            phase: vec![0; nw],
        })
    }
}
