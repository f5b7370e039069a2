//! The CPU reference solver: the same discretisation as the GPU shaders, in f64, written
//! to be read. Each pass is a function with the same name as its WGSL file, so the two can
//! be compared line by line; tests use this backend as the oracle for the GPU.
//!
//! For speed, without changing a bit of the result: the neighbours are searched once per
//! step, in `density`, and kept ([`neighbors::NeighborLists`], with r and dW/dr) for
//! `forces`; the search tests its candidates without branches, eight at a time with
//! AVX-512 where the CPU has it; and the work is split into chunks of a fixed size, each
//! particle's sums running in the same order (fluid neighbours by cell z, y, x, then sorted
//! index; then the walls likewise), so nothing depends on the number of threads
//! (`tests/cpu_speed_invariance.rs`).

pub mod basal_friction;
pub mod continuity;
pub mod density;
pub mod dfsph;
pub mod dutykh_coupling;
pub mod fick_mixing;
pub mod forces;
pub mod integrate;
pub mod log_laplacian;
pub mod neighbors;
pub mod reduce;
pub mod shifting;
pub mod wall_pressure;

use self::forces::{FluidView, WallView};
use self::neighbors::{Coords, NeighborLists};
use super::grid::{CellIndex, sort_by_cell};
use super::{Advance, Backend, BackendInfo, Failure, PassCosts, Reduction};
use crate::Result;
use crate::model::Params;
use crate::record::ParticleFrame;
use crate::scene::Resolved;
use rayon::prelude::*;

/// Wall-clock time per pass, summed over profiled steps (off: one branch per pass).
#[derive(Default)]
struct PassClock {
    last: Option<std::time::Instant>,
    totals: Vec<(&'static str, f64)>,
}

impl PassClock {
    fn start(&mut self, on: bool) {
        self.last = on.then(std::time::Instant::now);
    }

    /// Charges the time since the last mark to `name`.
    fn mark(&mut self, name: &'static str) {
        if let Some(last) = self.last {
            let now = std::time::Instant::now();
            let dt = (now - last).as_secs_f64();
            match self.totals.iter_mut().find(|(n, _)| *n == name) {
                Some((_, s)) => *s += dt,
                None => self.totals.push((name, dt)),
            }
            self.last = Some(now);
        }
    }
}

/// Fluid and wall state in f64. Fluid arrays are kept sorted by cell key.
pub struct CpuSolver {
    params: Params,
    /// Simulation time of the state [s] (the gravity ramp depends on it).
    t: f64,
    pos: Vec<[f64; 3]>,
    vel: Vec<[f64; 3]>,
    acc: Vec<[f64; 3]>,
    /// Shift directions of the last force pass (`numerics.shifting`; empty without it),
    /// applied in the next drift.
    shift: Vec<([f64; 3], [f64; 3])>,
    id: Vec<u32>,
    sigma: Vec<f64>,
    /// 1/sigma, the particle volume.
    volume: Vec<f64>,
    rho: Vec<f64>,
    p: Vec<f64>,
    /// Snow volume fraction, its rate (Fick mixing) and lap(log rho) (the Dutykh pressure
    /// correction); phi is 1 and the others unused for a single-phase fluid.
    phi: Vec<f64>,
    dphi: Vec<f64>,
    alpha: Vec<f64>,
    /// With `numerics.density = "continuity"` the carried density and its rate (empty
    /// without).
    carried: Vec<f64>,
    drho: Vec<f64>,
    cells: CellIndex,
    /// Sorted index of each particle id (for reductions and frames in id order).
    order: Vec<u32>,
    /// Neighbours of each fluid particle, from `density` for `forces`.
    lists: NeighborLists,
    /// Buffers of the sort, kept from step to step: cell keys, the permutation, and the
    /// targets of the gather.
    keys: Vec<u32>,
    perm: Vec<u32>,
    gathered: Vec<[f64; 3]>,
    gathered_id: Vec<u32>,
    gathered_phi: Vec<f64>,
    /// `pos` and `wall_pos` as x, y, z arrays.
    coords: Coords,
    wall_coords: Coords,
    wall_pos: Vec<[f64; 3]>,
    wall_id: Vec<u32>,
    wall_cells: CellIndex,
    /// Per cell, whether walls are in the cells around it.
    wall_near: Vec<bool>,
    wall_p: Vec<f64>,
    wall_rho: Vec<f64>,
    wall_vel: Vec<[f64; 3]>,
    wall_phi: Vec<f64>,
    /// Summation walls: the fixed wall-wall part of each wall's number density, and the wall
    /// volumes (the rest volume for extrapolated walls).
    wall_self: Vec<f64>,
    wall_volume: Vec<f64>,
    /// The divergence-free formulation's state (`formulation = "dfsph"`; None otherwise).
    dfsph: Option<DfsphState>,
    /// Per-pass timing, when profiling.
    clock: PassClock,
    profiling: bool,
}

/// What the divergence-free formulation keeps from step to step (sorted order).
struct DfsphState {
    settings: crate::model::DfsphSettings,
    /// The step's kernel gradients and alpha_i = 1 / D_i ([`dfsph::dfsph_factor`]).
    gradients: dfsph::Gradients,
    alpha: Vec<f64>,
    /// p / rho^2 of the last density and divergence solves (their warm starts).
    pi_density: Vec<f64>,
    pi_divergence: Vec<f64>,
    scratch: dfsph::Scratch,
    /// What the solves did so far.
    solves: crate::solver::PressureSolves,
}

/// Puts `q` in the sort's order: q'[i] = q[perm[i]], through `buf`.
fn gather(q: &mut Vec<f64>, buf: &mut Vec<f64>, perm: &[u32]) {
    buf.par_iter_mut().zip(perm).for_each(|(g, &k)| *g = q[k as usize]);
    std::mem::swap(q, buf);
}

impl CpuSolver {
    /// Bytes this solver will hold for a scene of `plan`, from its arrays: about 40 f64 or
    /// u32 values per fluid particle, the neighbour lists (4 + 8 + 8 bytes per pair, the
    /// pairs being the lattice points within the kernel support, fluid and wall alike) and
    /// ~15 values per wall particle; with `formulation = "dfsph"` the cached gradients (12
    /// bytes per fluid pair, [`dfsph::Gradients`]) and the solves' 16 values per particle.
    /// Within a factor 2.5 of `memory_bytes` on the bundled scenes (tests/reliability.rs;
    /// the plan's counts are themselves upper bounds).
    pub fn estimate_bytes(plan: &crate::scene::resolve::Plan) -> u64 {
        let pairs = (4.0 / 3.0 * std::f64::consts::PI * plan.support_over_dx.powi(3)).ceil() as u64;
        let per_fluid = 40 * 8 + pairs * 20 + if plan.shifting { 48 } else { 0 } + if plan.dfsph { pairs * 12 + 16 * 8 } else { 0 };
        plan.fluid * per_fluid + plan.wall * 15 * 8 + plan.cells * 4
    }

    /// Builds the state and evaluates the initial accelerations.
    pub fn new(res: &Resolved) -> CpuSolver {
        let params = res.params.clone();
        let n_cells = params.grid.cell_count() as usize;
        // Walls never move: sort them by cell once.
        let wall_keys: Vec<u32> = res.wall_pos.iter().map(|&x| params.grid.key(x)).collect();
        let (mut wall_perm, mut wall_cells) = (Vec::new(), CellIndex::default());
        sort_by_cell(&wall_keys, n_cells, &mut wall_perm, &mut wall_cells);
        let wall_pos: Vec<[f64; 3]> = wall_perm.iter().map(|&k| res.wall_pos[k as usize]).collect();
        let n = res.fluid_pos.len();
        let nw = wall_pos.len();
        let wall_near = neighbors::Search::new(&params).occupied_around(&wall_cells);
        let wall_self = match params.pressure_force {
            crate::model::PressureForce::Conservative => wall_pressure::wall_self_sum(&params, &wall_pos),
            crate::model::PressureForce::Adami => vec![0.0; nw],
        };
        let mut s = CpuSolver {
            params,
            t: 0.0,
            pos: res.fluid_pos.clone(),
            vel: res.fluid_vel.clone(),
            acc: vec![[0.0; 3]; n],
            shift: if res.params.shifting { vec![([0.0; 3], [0.0; 3]); n] } else { Vec::new() },
            id: (0..n as u32).collect(),
            sigma: vec![0.0; n],
            volume: vec![0.0; n],
            rho: vec![0.0; n],
            p: vec![0.0; n],
            phi: res.fluid_phi.clone(),
            dphi: vec![0.0; n],
            alpha: vec![0.0; n],
            // A carried density starts at rest density (the lattice's, exactly).
            carried: if res.params.continuity { vec![res.params.rho0; n] } else { Vec::new() },
            drho: if res.params.continuity { vec![0.0; n] } else { Vec::new() },
            cells: CellIndex::default(),
            order: vec![0; n],
            lists: NeighborLists::default(),
            keys: vec![0; n],
            perm: Vec::with_capacity(n),
            gathered: vec![[0.0; 3]; n],
            gathered_id: vec![0; n],
            gathered_phi: vec![0.0; n],
            coords: Coords::default(),
            wall_coords: Coords::new(&wall_pos),
            wall_pos,
            wall_id: wall_perm,
            wall_near,
            wall_cells,
            wall_p: vec![0.0; nw],
            wall_rho: vec![0.0; nw],
            wall_vel: vec![[0.0; 3]; nw],
            wall_phi: vec![1.0; nw],
            wall_self,
            wall_volume: vec![0.0; nw],
            dfsph: res.params.dfsph.map(|settings| DfsphState {
                settings,
                gradients: dfsph::Gradients::default(),
                alpha: vec![0.0; n],
                pi_density: vec![0.0; n],
                pi_divergence: vec![0.0; n],
                scratch: dfsph::Scratch::default(),
                solves: crate::solver::PressureSolves {
                    density: crate::solver::SolveTally { tolerance: settings.density_error, ..Default::default() },
                    divergence: crate::solver::SolveTally { tolerance: settings.divergence_error, ..Default::default() },
                    ..Default::default()
                },
            }),
            clock: PassClock::default(),
            profiling: false,
        };
        s.evaluate(0.0);
        s
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The current accelerations (with d phi/dt as a fourth component), in particle-id
    /// order: what the force passes computed, for tests of single terms.
    pub fn accelerations(&self) -> Vec<[f64; 4]> {
        self.order.iter().map(|&k| {
            let (a, d) = (self.acc[k as usize], self.dphi[k as usize]);
            [a[0], a[1], a[2], d]
        }).collect()
    }

    /// A 64-bit digest (FNV-1a) of every bit of the state, in particle-id order: fluid
    /// position, velocity, acceleration, sigma, density, pressure; wall pressure, density
    /// and ghost velocity. Equal digests mean equal states, whatever the sort order; tests
    /// use it to check that results do not depend on the number of threads.
    pub fn state_digest(&self) -> u64 {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut mix = |x: f64| {
            for b in x.to_bits().to_le_bytes() {
                h = (h ^ b as u64).wrapping_mul(0x0100_0000_01b3);
            }
        };
        for &k in &self.order {
            let i = k as usize;
            self.pos[i].into_iter().chain(self.vel[i]).chain(self.acc[i]).for_each(&mut mix);
            [self.sigma[i], self.rho[i], self.p[i], self.phi[i]].into_iter().for_each(&mut mix);
        }
        let mut by_id = vec![0; self.wall_id.len()];
        for (w, &id) in self.wall_id.iter().enumerate() {
            by_id[id as usize] = w;
        }
        for w in by_id {
            [self.wall_p[w], self.wall_rho[w]].into_iter().chain(self.wall_vel[w]).for_each(&mut mix);
        }
        h
    }

    /// Neighbour search, density, wall pressure and forces at the current positions, and
    /// the terms the scene asks for; `dt` is the step they will be integrated over (0
    /// before the first; the bed friction needs it).
    fn evaluate(&mut self, dt: f64) {
        // Forces act with gravity as it is at the state's time (the ramp, if any).
        let prm = &Params { gravity: self.params.gravity_at(self.t), ..self.params.clone() };
        // cell_keys, radix sort + cell_ranges (a stable counting sort), reorder.
        let grid = prm.grid;
        self.keys.par_iter_mut().zip(&self.pos).for_each(|(k, &x)| *k = grid.key(x));
        sort_by_cell(&self.keys, grid.cell_count() as usize, &mut self.perm, &mut self.cells);
        let perm = &self.perm;
        for v in [&mut self.pos, &mut self.vel] {
            self.gathered.par_iter_mut().zip(perm).for_each(|(g, &k)| *g = v[k as usize]);
            std::mem::swap(v, &mut self.gathered);
        }
        self.gathered_id.par_iter_mut().zip(perm).for_each(|(g, &k)| *g = self.id[k as usize]);
        std::mem::swap(&mut self.id, &mut self.gathered_id);
        // The carried scalars: phi of a mixture, the density of a continuity run.
        if self.params.mixture.is_some() {
            gather(&mut self.phi, &mut self.gathered_phi, perm);
        }
        if self.params.continuity {
            gather(&mut self.carried, &mut self.gathered_phi, perm);
        }
        if let Some(df) = &mut self.dfsph {
            gather(&mut df.pi_density, &mut self.gathered_phi, perm);
            gather(&mut df.pi_divergence, &mut self.gathered_phi, perm);
        }
        self.coords.fill(&self.pos);
        for (i, &id) in self.id.iter().enumerate() {
            self.order[id as usize] = i as u32;
        }
        self.clock.mark("sort_reorder");

        density::density(
            prm,
            &self.pos,
            &self.coords,
            &self.cells,
            &self.wall_pos,
            &self.wall_coords,
            &self.wall_cells,
            &self.wall_near,
            &self.phi,
            &mut self.sigma,
            &mut self.volume,
            &mut self.rho,
            &mut self.p,
            &mut self.lists,
        );
        if self.params.continuity {
            density::carried(prm, &self.carried, &mut self.volume, &mut self.rho, &mut self.p);
        }
        self.clock.mark("density");
        if let Some(df) = &mut self.dfsph {
            // The new neighbourhood's factors, then the divergence solve on the velocities
            // the density solve left (none before the first step: nothing has moved).
            dfsph::gradients(prm, &self.pos, &self.wall_pos, &self.lists, &mut df.gradients);
            dfsph::dfsph_factor(prm, &self.lists, &df.gradients, &mut df.alpha);
            if dt > 0.0 {
                let sys = dfsph::System {
                    rho: &self.rho,
                    sigma: &self.sigma,
                    alpha: &df.alpha,
                    lists: &self.lists,
                    gradients: &df.gradients,
                };
                let done = dfsph::divergence_solve(prm, &df.settings, &sys, dt, &mut self.vel, &mut df.pi_divergence, &mut df.scratch);
                df.solves.divergence.add(done.iterations, done.error, df.settings.divergence_error);
            }
            // The step's pressure, both solves', for the record and the walls.
            self.p.par_iter_mut().zip(&self.rho).zip(df.pi_density.par_iter().zip(&df.pi_divergence)).for_each(|((p, &rho), (&a, &b))| {
                *p = (a + b) * rho * rho;
            });
            self.clock.mark("dfsph_divergence");
        }
        wall_pressure::wall_pressure(
            prm,
            &self.wall_pos,
            &self.pos,
            &self.coords,
            &self.vel,
            &self.phi,
            &self.rho,
            &self.p,
            &self.cells,
            &mut self.wall_p,
            &mut self.wall_rho,
            &mut self.wall_vel,
            &mut self.wall_phi,
            (&self.wall_self, &mut self.wall_volume),
        );
        self.clock.mark("wall_pressure");
        // The divergence-free formulation's pressure is its solves': the force pass gives
        // every other force (forces::forces leaves the pressure term out).
        let fluid =
            FluidView { pos: &self.pos, vel: &self.vel, volume: &self.volume, sigma: &self.sigma, rho: &self.rho, p: &self.p, phi: &self.phi };
        let wall = WallView {
            pos: &self.wall_pos,
            vel: &self.wall_vel,
            rho: &self.wall_rho,
            p: &self.wall_p,
            volume: &self.wall_volume,
        };
        forces::forces(prm, &fluid, &wall, &self.lists, &mut self.acc, &mut self.shift);
        if self.dfsph.is_some() {
            dfsph::wall_rise(prm, &self.pos, &self.wall_pos, &self.lists, &mut self.acc);
        }
        self.clock.mark("forces");
        if prm.continuity {
            continuity::continuity(prm, &fluid, (&self.wall_pos, &self.wall_volume), &self.lists, &mut self.drho);
            self.clock.mark("continuity");
        }
        // The mixture's passes, each only when the scene asks for its term.
        if let Some(mix) = &prm.mixture {
            if mix.mixing {
                fick_mixing::fick_mixing(prm, &self.volume, &self.phi, &self.lists, &mut self.dphi);
                self.clock.mark("fick_mixing");
            }
            if mix.coupling {
                dutykh_coupling::dutykh_coupling(prm, &fluid, &wall, &self.wall_phi, &self.lists, &mut self.acc);
                self.clock.mark("dutykh_coupling");
            }
            if mix.log_laplacian {
                log_laplacian::log_laplacian(prm, &fluid, &self.lists, &mut self.alpha);
                self.clock.mark("log_laplacian");
                log_laplacian::log_laplacian_force(prm, &fluid, &self.alpha, &self.lists, &mut self.acc);
                self.clock.mark("log_laplacian_force");
            }
        }
        // Last: the friction limits the slip every other term produces.
        if prm.bed_friction() {
            basal_friction::basal_friction(prm, dt, &fluid, &wall, &self.lists, &mut self.acc);
            self.clock.mark("basal_friction");
        }
    }

    /// One kick-drift-kick step of at most `remaining` seconds. Order of passes (the GPU
    /// encodes the same): reduce -> dt -> kick_drift -> cell_keys/sort/reorder ->
    /// density -> wall_pressure -> forces -> (mixture terms, basal_friction) -> kick. Returns the dt taken, or the failure.
    pub fn step(&mut self, remaining: f64) -> std::result::Result<f64, Failure> {
        self.clock.start(self.profiling);
        let r = self.reduce_state();
        self.clock.mark("reduce");
        if let Some((particle, cause)) = r.bad {
            return Err(Failure { particle, cause, steps_before: 0 });
        }
        if self.dfsph.is_some() {
            return Ok(self.step_dfsph(remaining, &r));
        }
        let dt = Params::next_dt(remaining, self.params.dt_limit(r.speed_max, r.accel_max));
        if dt <= 0.0 {
            return Ok(0.0);
        }
        let mixing = self.params.mixture.as_ref().is_some_and(|m| m.mixing);
        integrate::kick_drift(&self.params, dt, &mut self.pos, &mut self.vel, &self.acc, (&self.shift, r.speed_max));
        if mixing {
            integrate::half_step(dt, &mut self.phi, &self.dphi);
        }
        integrate::half_step(dt, &mut self.carried, &self.drho);
        self.clock.mark("kick_drift");
        self.t += dt;
        self.evaluate(dt);
        integrate::kick(dt, &mut self.vel, &self.acc);
        if mixing {
            integrate::half_step(dt, &mut self.phi, &self.dphi);
        }
        integrate::half_step(dt, &mut self.carried, &self.drho);
        self.clock.mark("kick");
        Ok(dt)
    }

    /// One divergence-free step (`dfsph`), from a state whose other forces `acc` holds:
    /// dt from the flow -> v* = v + dt a -> density solve -> drift -> sort, density,
    /// factors, divergence solve, every other force (in `evaluate`).
    fn step_dfsph(&mut self, remaining: f64, r: &Reduction) -> f64 {
        let df = self.dfsph.as_mut().expect("dfsph state");
        let limit = dfsph::dfsph_dt(&self.params, &df.settings, r.speed_max, r.accel_max);
        let dt = Params::next_dt(remaining, limit);
        if dt <= 0.0 {
            return 0.0;
        }
        self.vel.par_iter_mut().zip(&self.acc).with_min_len(1024).for_each(|(v, a)| (0..3).for_each(|k| v[k] += dt * a[k]));
        let sys = dfsph::System {
            rho: &self.rho,
            sigma: &self.sigma,
            alpha: &df.alpha,
            lists: &self.lists,
            gradients: &df.gradients,
        };
        let tolerance = dfsph::density_tolerance(&self.params, &df.settings, dt, limit, r.speed_max);
        let done = dfsph::density_solve(&self.params, &df.settings, tolerance, &sys, dt, &mut self.vel, &mut df.pi_density, &mut df.scratch);
        df.solves.density.add(done.iterations, done.error, tolerance);
        df.solves.steps += 1;
        self.clock.mark("dfsph_density");
        integrate::drift(&self.params, dt, &mut self.pos, &self.vel);
        self.clock.mark("kick_drift");
        self.t += dt;
        self.evaluate(dt);
        dt
    }


    fn reduce_state(&self) -> Reduction {
        let summation = self.params.pressure_force == crate::model::PressureForce::Conservative;
        let fluid = reduce::ReduceView {
            pos: &self.pos,
            vel: &self.vel,
            acc: &self.acc,
            rho: &self.rho,
            volume: &self.volume,
            phi: &self.phi,
            wall_rho: if summation { &self.wall_rho } else { &[] },
            wall_phi: if summation { &self.wall_phi } else { &[] },
            wall_pos: if summation { &self.wall_pos } else { &[] },
        };
        reduce::reduce(&self.params, &fluid, &self.id, &self.order)
    }
}

impl Backend for CpuSolver {
    fn memory_bytes(&self) -> u64 {
        fn b<T>(v: &Vec<T>) -> u64 {
            (v.capacity() * std::mem::size_of::<T>()) as u64
        }
        let coords = |c: &Coords| b(&c.x) + b(&c.y) + b(&c.z);
        let lists: u64 = self.lists.chunks.iter().map(|c| c.fluid.heap_bytes() + c.wall.heap_bytes()).sum();
        b(&self.pos) + b(&self.vel) + b(&self.acc) + b(&self.shift) + b(&self.id) + b(&self.sigma) + b(&self.volume)
            + b(&self.rho) + b(&self.p) + b(&self.phi) + b(&self.dphi) + b(&self.alpha) + b(&self.carried) + b(&self.drho)
            + b(&self.cells.first) + b(&self.order) + lists + b(&self.keys) + b(&self.perm)
            + b(&self.gathered) + b(&self.gathered_id) + b(&self.gathered_phi)
            + coords(&self.coords) + coords(&self.wall_coords) + b(&self.wall_pos) + b(&self.wall_id)
            + b(&self.wall_cells.first) + b(&self.wall_near) + b(&self.wall_p) + b(&self.wall_rho)
            + b(&self.wall_vel) + b(&self.wall_phi)
            + self.dfsph.as_ref().map_or(0, |d| {
                d.gradients.heap_bytes() + b(&d.alpha) + b(&d.pi_density) + b(&d.pi_divergence) + d.scratch.heap_bytes()
            })
    }

    fn pressure_solves(&self) -> Option<crate::solver::PressureSolves> {
        self.dfsph.as_ref().map(|df| df.solves)
    }

    fn info(&self) -> BackendInfo {
        BackendInfo {
            name: "cpu".into(),
            adapter: format!("CPU reference, {} rayon threads", rayon::current_num_threads()),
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
        for _ in 0..max_steps {
            let left = remaining - adv.elapsed;
            match self.step(left) {
                Ok(dt) if dt > 0.0 => {
                    adv.reached = dt >= left;
                    adv.elapsed += dt;
                    adv.steps += 1;
                    adv.last_dt = dt;
                    if adv.reached {
                        break;
                    }
                }
                Ok(_) => {
                    adv.reached = true;
                    break;
                }
                Err(f) => {
                    adv.failure = Some(Failure { steps_before: adv.steps, ..f });
                    break;
                }
            }
        }
        Ok(adv)
    }

    fn reduce(&mut self) -> Result<Reduction> {
        Ok(self.reduce_state())
    }

    fn profile(&mut self, t: f64, steps: u32) -> Result<Option<PassCosts>> {
        self.t = t;
        self.profiling = true;
        self.clock.totals.clear();
        let mut taken = 0;
        for _ in 0..steps {
            match self.step(1.0e30) {
                Ok(dt) if dt > 0.0 => taken += 1,
                _ => break,
            }
        }
        self.profiling = false;
        self.clock.last = None;
        let n = taken.max(1) as f64;
        let costs = self.clock.totals.iter().map(|(name, s)| (name.to_string(), s / n)).collect();
        Ok(Some(PassCosts { clock: "wall clock".into(), steps: taken, passes: costs }))
    }

    fn frame(&mut self, t: f64, step: u64) -> Result<ParticleFrame> {
        let n = self.pos.len();
        let mut fr = ParticleFrame {
            t,
            step,
            id: (0..n as u32).collect(),
            position: Vec::with_capacity(n),
            velocity: Vec::with_capacity(n),
            density: Vec::with_capacity(n),
            pressure: Vec::with_capacity(n),
            phi: vec![1.0; n],
            phase: vec![0; n],
        };
        for &k in &self.order {
            let i = k as usize;
            fr.position.push(self.pos[i].map(|c| c as f32));
            fr.velocity.push(self.vel[i].map(|c| c as f32));
            fr.density.push(self.rho[i] as f32);
            fr.pressure.push(self.p[i] as f32);
            fr.phi[fr.position.len() - 1] = self.phi[i] as f32;
        }
        Ok(fr)
    }

    fn boundary(&mut self) -> Result<ParticleFrame> {
        let nw = self.wall_pos.len();
        let mut by_id: Vec<usize> = vec![0; nw];
        for (i, &id) in self.wall_id.iter().enumerate() {
            by_id[id as usize] = i;
        }
        Ok(ParticleFrame {
            t: 0.0,
            step: 0,
            id: (0..nw as u32).collect(),
            position: by_id.iter().map(|&i| self.wall_pos[i].map(|c| c as f32)).collect(),
            velocity: vec![[0.0; 3]; nw],
            density: by_id.iter().map(|&i| self.wall_rho[i] as f32).collect(),
            pressure: by_id.iter().map(|&i| self.wall_p[i] as f32).collect(),
            phi: by_id.iter().map(|&i| self.wall_phi[i] as f32).collect(),
            phase: vec![0; nw],
        })
    }
}
