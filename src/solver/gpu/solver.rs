//! The GPU solver: buffers, pipelines and the per-step command stream. Each pass is one
//! WGSL file under `shaders/` (assembled by [`super::shaders`]) mirroring the CPU function of the same name; the step
//! order is the CPU reference's ([`crate::solver::cpu::CpuSolver::step`]). A batch of steps
//! is recorded into one command buffer: the time step is chosen on the GPU by the
//! reduction, so nothing is read back until the batch ends (then only the 48-byte clock).
//! The divergence-free formulation (`dfsph`, [`super::dfsph`]) is the exception: its solves
//! iterate until their error is small enough, so each step is submitted on its own and the
//! host reads the clock and the solves' 48-byte record a few times per solve (their
//! scalars stay on the GPU).

use crate::device::{GpuContext, dispatch_1d, grid_1d};
use super::dfsph::{DfsphGpu, Shared};
use super::params::{GpuClock, GpuParams, GpuPartial, GpuSolve};
use super::shaders::assemble;
use super::sort::RadixSorter;
use crate::model::Params;
use crate::record::ParticleFrame;
use crate::scene::Resolved;
use crate::solver::grid::{CellTable, cell_ranges, sort_permutation};
use crate::solver::{Advance, Backend, BackendInfo, Failure, FailureCause, PassCosts, Reduction};
use crate::{Error, Result};

const WG: u32 = 64;
const RG: u32 = 256;

/// One compute pass: pipeline, bind group and how many items it covers.
pub struct Pass {
    pub pipeline: wgpu::ComputePipeline,
    pub bind: wgpu::BindGroup,
    pub items: u32,
    pub workgroup: u32,
}

impl Pass {
    /// The pass of shader `name`'s entry point `entry` (assembled for `kernel`) over `items`
    /// in workgroups of `workgroup`, its buffers bound as `bindings`.
    pub fn build(
        ctx: &GpuContext,
        kernel: Option<crate::model::KernelKind>,
        (name, entry): (&str, &str),
        bindings: &[(u32, &wgpu::Buffer)],
        items: u32,
        workgroup: u32,
    ) -> Result<Pass> {
        let pipeline = ctx.compute_pipeline(name, &assemble(kernel, name)?, entry)?;
        let bind = ctx.bind_group(&pipeline, bindings);
        Ok(Pass { pipeline, bind, items, workgroup })
    }

    fn record(&self, cp: &mut wgpu::ComputePass) {
        cp.set_pipeline(&self.pipeline);
        cp.set_bind_group(0, &self.bind, &[]);
        dispatch_1d(cp, self.items, self.workgroup);
    }
}

/// GPU timestamps around each pass of profiled steps: pass k writes queries 2k and 2k + 1.
struct Timer {
    queries: wgpu::QuerySet,
    names: Vec<&'static str>,
    capacity: u32,
}

impl Timer {
    /// The timestamp writes for the next pass, named `name`.
    fn next(&mut self, name: &'static str) -> Option<wgpu::ComputePassTimestampWrites<'_>> {
        let k = self.names.len() as u32;
        if 2 * k + 1 >= self.capacity {
            return None;
        }
        self.names.push(name);
        Some(wgpu::ComputePassTimestampWrites {
            query_set: &self.queries,
            beginning_of_pass_write_index: Some(2 * k),
            end_of_pass_write_index: Some(2 * k + 1),
        })
    }
}

pub struct GpuSolver {
    ctx: GpuContext,
    params: Params,
    n: u32,
    nw: u32,
    // Fluid state (sorted by cell).
    pos: wgpu::Buffer,
    vel: wgpu::Buffer,
    ids: wgpu::Buffer,
    dens: wgpu::Buffer,
    acc: wgpu::Buffer,
    pos_tmp: wgpu::Buffer,
    vel_tmp: wgpu::Buffer,
    ids_tmp: wgpu::Buffer,
    cells: wgpu::Buffer,
    // Walls (sorted once on the CPU) and their state.
    wall_state: wgpu::Buffer,
    wall_pos_host: Vec<[f32; 4]>,
    wall_id: Vec<u32>,
    // Clock and reduction result.
    clock: wgpu::Buffer,
    result: wgpu::Buffer,
    sorter: RadixSorter,
    cell_keys: Pass,
    reorder: Pass,
    cell_ranges: Pass,
    density: Pass,
    wall_pressure: Pass,
    forces: Pass,
    /// The mixture's passes, built only when the scene asks for their term.
    fick_mixing: Option<Pass>,
    dutykh_coupling: Option<Pass>,
    log_laplacian: Option<(Pass, Pass)>,
    /// The bed friction, when the scene's walls have one.
    basal_friction: Option<Pass>,
    /// The carried density's rate, with `numerics.density = "continuity"`.
    continuity: Option<Pass>,
    kick_drift: Pass,
    kick: Pass,
    reduce_partials: Pass,
    finish_step: Pass,
    finish_diag: Pass,
    /// The divergence-free formulation's passes and state (`formulation = "dfsph"`; None
    /// otherwise).
    dfsph: Option<DfsphGpu>,
}

fn v4(x: [f64; 3]) -> [f32; 4] {
    [x[0] as f32, x[1] as f32, x[2] as f32, 0.0]
}

impl GpuSolver {
    /// Uploads the scene and evaluates the initial accelerations.
    pub fn new(ctx: GpuContext, res: &Resolved) -> Result<GpuSolver> {
        let params = res.params.clone();
        let n = res.fluid_pos.len() as u32;
        let nw = res.wall_pos.len() as u32;
        check_memory(&ctx, n as u64, nw as u64, params.grid.cell_count())?;
        let gp = GpuParams::new(&params, n, nw);
        let uniform = ctx.uniform_buffer_init("params", std::slice::from_ref(&gp));

        let pos_init: Vec<[f32; 4]> = res.fluid_pos.iter().map(|&x| v4(x)).collect();
        // phi rides in the velocity's w component, so the sort carries it along; with
        // `numerics.density = "continuity"` (single phase) the carried density does, from
        // rest density.
        let w = |phi: f64| if params.continuity { params.rho0 as f32 } else { phi as f32 };
        let vel_init: Vec<[f32; 4]> =
            res.fluid_vel.iter().zip(&res.fluid_phi).map(|(&v, &phi)| [v[0] as f32, v[1] as f32, v[2] as f32, w(phi)]).collect();
        let ids_init: Vec<u32> = (0..n).collect();
        let pos = ctx.storage_buffer_init("pos", &pos_init);
        let vel = ctx.storage_buffer_init("vel", &vel_init);
        let ids = ctx.storage_buffer_init("ids", &ids_init);
        let acc = ctx.storage_buffer("acc", n as u64 * 16);
        // Two vectors per particle with particle shifting, one unused vector without.
        let shift = ctx.storage_buffer("shift", if params.shifting { n as u64 * 32 } else { 16 });
        let dens = ctx.storage_buffer("dens", n as u64 * 16);
        let pos_tmp = ctx.storage_buffer("pos_tmp", n as u64 * 16);
        let vel_tmp = ctx.storage_buffer("vel_tmp", n as u64 * 16);
        let ids_tmp = ctx.storage_buffer("ids_tmp", n as u64 * 4);
        let keys = ctx.storage_buffer("keys", n as u64 * 4);
        let n_cells = params.grid.cell_count();
        let cells = ctx.storage_buffer("cells", n_cells * 8);

        // Walls never move: sort them by cell once, here, with the CPU reference's code.
        let wall_keys: Vec<u32> = res.wall_pos.iter().map(|&x| params.grid.key(x)).collect();
        let wall_id = sort_permutation(&wall_keys);
        // A summation wall's fixed wall-wall density sum rides in w (wall_pressure.wgsl).
        let wall_self = match params.pressure_force {
            crate::model::PressureForce::Conservative => crate::solver::cpu::wall_pressure::wall_self_sum(&params, &res.wall_pos),
            crate::model::PressureForce::Adami => vec![0.0; res.wall_pos.len()],
        };
        let wall_pos_host: Vec<[f32; 4]> = wall_id
            .iter()
            .map(|&k| {
                let [x, y, z, _] = v4(res.wall_pos[k as usize]);
                [x, y, z, wall_self[k as usize] as f32]
            })
            .collect();
        let sorted_wall_keys: Vec<u32> = wall_id.iter().map(|&k| wall_keys[k as usize]).collect();
        let mut table = CellTable::default();
        cell_ranges(&sorted_wall_keys, n_cells as usize, &mut table);
        let wall_cells_host: Vec<u32> = table.start.iter().zip(&table.end).flat_map(|(&s, &e)| [s, e]).collect();
        let wall_pos = ctx.storage_buffer_init("wall_pos", &nonempty(&wall_pos_host, [0.0; 4]));
        let wall_cells = ctx.storage_buffer_init("wall_cells", &wall_cells_host);
        let wall_state = ctx.storage_buffer("wall_state", (nw.max(1) as u64) * 32);

        let clock = ctx.storage_buffer_init("clock", &[GpuClock::default()]);
        let (gx, gy) = grid_1d(n, RG);
        let partial_size = std::mem::size_of::<GpuPartial>() as u64;
        let partials = ctx.storage_buffer("partials", (gx as u64 * gy as u64).max(1) * partial_size);
        let result = ctx.storage_buffer("result", partial_size);
        if let Some(e) = ctx.take_error() {
            // A discrete GPU out of memory lands here, before any step.
            return Err(Error::Gpu(format!(
                "allocating {} of GPU buffers for {n} fluid + {nw} wall particles failed on {}: {e}; use fewer particles (--particles) or --backend cpu",
                crate::memory::gb(ctx.allocated_bytes()),
                ctx.adapter_info.name
            )));
        }

        let sorter = RadixSorter::new(&ctx, &keys, n, params.grid.key_bits())?;

        // Each pass: its shader (shaders/NAME.wgsl, assembled for the scene's kernel), entry
        // point, buffers by binding number, and the items it covers.
        let kernel = Some(params.kernel);
        let make = |name: &str, entry: &str, bindings: &[(u32, &wgpu::Buffer)], items: u32, wg: u32| {
            Pass::build(&ctx, kernel, (name, entry), bindings, items, wg)
        };
        let u = &uniform;
        let cell_keys = make("cell_keys", "main", &[(0, u), (1, &pos), (2, &keys)], n, WG)?;
        let reorder = make(
            "reorder",
            "main",
            &[(0, u), (1, sorter.permutation()), (2, &pos), (3, &vel), (4, &ids), (5, &pos_tmp), (6, &vel_tmp), (7, &ids_tmp)],
            n,
            WG,
        )?;
        let cell_ranges_pass = make("cell_ranges", "main", &[(0, u), (1, sorter.sorted_keys()), (2, &cells)], n, WG)?;
        let density = make(
            "density",
            "main",
            &[(0, u), (1, &pos), (2, &cells), (3, &wall_pos), (4, &wall_cells), (5, &dens), (6, &vel)],
            n,
            WG,
        )?;
        let wall_pressure = make(
            "wall_pressure",
            "main",
            &[(0, u), (1, &wall_pos), (2, &pos), (3, &vel), (4, &dens), (5, &cells), (6, &wall_state), (7, &clock)],
            nw,
            WG,
        )?;
        let forces = make(
            "forces",
            "main",
            &[
                (0, u),
                (1, &pos),
                (2, &vel),
                (3, &dens),
                (4, &cells),
                (5, &wall_pos),
                (6, &wall_state),
                (7, &wall_cells),
                (8, &acc),
                (9, &clock),
                (10, &shift),
            ],
            n,
            WG,
        )?;
        let continuity = if params.continuity {
            Some(make(
                "continuity",
                "main",
                &[(0, u), (1, &pos), (2, &vel), (3, &dens), (4, &cells), (5, &wall_pos), (6, &wall_state), (7, &wall_cells), (8, &acc), (9, &clock)],
                n,
                WG,
            )?)
        } else {
            None
        };
        let mix = params.mixture.clone();
        let on = |f: fn(&crate::model::MixtureParams) -> bool| mix.as_ref().is_some_and(f);
        let fick_mixing = if on(|m| m.mixing) {
            Some(make("fick_mixing", "main", &[(0, u), (1, &pos), (2, &vel), (3, &dens), (4, &cells), (5, &acc)], n, WG)?)
        } else {
            None
        };
        let dutykh_coupling = if on(|m| m.coupling) {
            Some(make(
                "dutykh_coupling",
                "main",
                &[(0, u), (1, &pos), (2, &vel), (3, &dens), (4, &cells), (5, &wall_pos), (6, &wall_state), (7, &wall_cells), (8, &acc)],
                n,
                WG,
            )?)
        } else {
            None
        };
        let log_laplacian = if on(|m| m.log_laplacian) {
            let alpha = ctx.storage_buffer("alpha", n.max(1) as u64 * 4);
            let first = make("log_laplacian", "main", &[(0, u), (1, &pos), (2, &vel), (3, &dens), (4, &cells), (5, &alpha)], n, WG)?;
            let second = make(
                "log_laplacian_force",
                "main",
                &[(0, u), (1, &pos), (2, &vel), (3, &dens), (4, &cells), (5, &alpha), (6, &acc)],
                n,
                WG,
            )?;
            Some((first, second))
        } else {
            None
        };
        let basal_friction = if params.bed_friction() {
            Some(make(
                "basal_friction",
                "main",
                &[(0, u), (1, &pos), (2, &vel), (3, &dens), (4, &wall_pos), (5, &wall_state), (6, &wall_cells), (7, &acc), (8, &clock)],
                n,
                WG,
            )?)
        } else {
            None
        };
        let kick_drift = make("kick_drift", "main", &[(0, u), (1, &clock), (2, &acc), (3, &pos), (4, &vel), (5, &shift)], n, WG)?;
        let kick = make("kick", "main", &[(0, u), (1, &clock), (2, &acc), (3, &vel)], n, WG)?;
        let reduce_partials = make(
            "reduce_partials",
            "main",
            &[(0, u), (1, &pos), (2, &vel), (3, &acc), (4, &dens), (5, &ids), (6, &partials), (7, &wall_state), (8, &wall_pos)],
            n,
            RG,
        )?;
        let finish_step = make("reduce_finish", "finish_step", &[(0, u), (1, &partials), (2, &result), (3, &clock)], 1, RG)?;
        let finish_diag = make("reduce_finish", "finish_diag", &[(0, u), (1, &partials), (2, &result)], 1, RG)?;

        let dfsph = match params.dfsph {
            Some(_) => Some(DfsphGpu::new(
                &ctx,
                &params,
                n,
                &Shared {
                    uniform: u,
                    pos: &pos,
                    vel: &vel,
                    acc: &acc,
                    dens: &dens,
                    cells: &cells,
                    wall_pos: &wall_pos,
                    wall_cells: &wall_cells,
                    clock: &clock,
                    partials: &partials,
                    result: &result,
                    permutation: sorter.permutation(),
                },
            )?),
            None => None,
        };

        if let Some(e) = ctx.take_error() {
            return Err(Error::Internal(format!("GPU setup failed: {e}")));
        }
        let solver = GpuSolver {
            ctx,
            params,
            n,
            nw,
            pos,
            vel,
            ids,
            dens,
            acc,
            pos_tmp,
            vel_tmp,
            ids_tmp,
            cells,
            wall_state,
            wall_pos_host,
            wall_id,
            clock,
            result,
            sorter,
            cell_keys,
            reorder,
            cell_ranges: cell_ranges_pass,
            density,
            wall_pressure,
            forces,
            fick_mixing,
            dutykh_coupling,
            log_laplacian,
            basal_friction,
            continuity,
            kick_drift,
            kick,
            reduce_partials,
            finish_step,
            finish_diag,
            dfsph,
        };
        let mut enc = solver.encoder();
        if solver.dfsph.is_some() {
            // No divergence solve before the first step: nothing has moved.
            solver.encode_evaluate_dfsph(&mut enc, false)?;
        } else {
            solver.encode_evaluate(&mut enc, &mut None);
        }
        solver.submit(enc)?;
        Ok(solver)
    }

    pub fn context(&self) -> &GpuContext {
        &self.ctx
    }

    pub fn params(&self) -> &Params {
        &self.params
    }

    /// The current accelerations (w: d phi/dt), in particle-id order (for tests of single
    /// terms; mirrors CpuSolver::accelerations).
    pub fn accelerations(&self) -> Result<Vec<[f64; 4]>> {
        let acc = self.read_vec4(&self.acc, self.n)?;
        let ids: Vec<u32> = self.ctx.read_buffer::<u32>(&self.ids, 0, self.n as usize)?;
        let mut out = vec![[0.0; 4]; self.n as usize];
        for (i, &id) in ids.iter().enumerate() {
            out[id as usize] = acc[i].map(|c| c as f64);
        }
        Ok(out)
    }

    fn encoder(&self) -> wgpu::CommandEncoder {
        self.ctx.device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("powder step") })
    }

    fn submit(&self, enc: wgpu::CommandEncoder) -> Result<()> {
        self.ctx.queue.submit(Some(enc.finish()));
        match self.ctx.take_error() {
            Some(e) => Err(Error::Gpu(format!("GPU error: {e}"))),
            None => Ok(()),
        }
    }

    /// Records `passes` into one compute pass, or, when timing, each into its own pass with
    /// timestamps (the split changes no result: passes only add barriers).
    fn record(&self, enc: &mut wgpu::CommandEncoder, passes: &[(&'static str, &Pass)], timer: &mut Option<&mut Timer>) {
        match timer {
            None => {
                let mut cp = enc.begin_compute_pass(&Default::default());
                for (_, p) in passes {
                    p.record(&mut cp);
                }
            }
            Some(t) => {
                for (name, p) in passes {
                    let desc = wgpu::ComputePassDescriptor { label: Some(name), timestamp_writes: t.next(name) };
                    let mut cp = enc.begin_compute_pass(&desc);
                    p.record(&mut cp);
                }
            }
        }
    }

    /// Neighbour search, density, wall pressure and forces (CpuSolver::evaluate), and the
    /// mixture passes the scene asks for.
    /// Cell keys, the radix sort and the reorder of positions, velocities and ids into cell
    /// order, and the fluid cell table cleared for `cell_ranges`: the start of every
    /// evaluate.
    fn encode_sort(&self, enc: &mut wgpu::CommandEncoder, timer: &mut Option<&mut Timer>) {
        self.record(enc, &[("cell_keys", &self.cell_keys)], timer);
        let ts = timer.as_mut().and_then(|t| t.next("radix_sort"));
        self.sorter.encode_timed(enc, ts);
        self.record(enc, &[("reorder", &self.reorder)], timer);
        enc.copy_buffer_to_buffer(&self.pos_tmp, 0, &self.pos, 0, self.pos.size());
        enc.copy_buffer_to_buffer(&self.vel_tmp, 0, &self.vel, 0, self.vel.size());
        enc.copy_buffer_to_buffer(&self.ids_tmp, 0, &self.ids, 0, self.ids.size());
        enc.clear_buffer(&self.cells, 0, None);
    }

    fn encode_evaluate(&self, enc: &mut wgpu::CommandEncoder, timer: &mut Option<&mut Timer>) {
        self.encode_sort(enc, timer);
        let mut passes: Vec<(&'static str, &Pass)> = vec![
            ("cell_ranges", &self.cell_ranges),
            ("density", &self.density),
            ("wall_pressure", &self.wall_pressure),
            ("forces", &self.forces),
        ];
        if let Some(p) = &self.continuity {
            passes.push(("continuity", p));
        }
        if let Some(p) = &self.fick_mixing {
            passes.push(("fick_mixing", p));
        }
        if let Some(p) = &self.dutykh_coupling {
            passes.push(("dutykh_coupling", p));
        }
        if let Some((lap, force)) = &self.log_laplacian {
            passes.push(("log_laplacian", lap));
            passes.push(("log_laplacian_force", force));
        }
        if let Some(p) = &self.basal_friction {
            passes.push(("basal_friction", p));
        }
        self.record(enc, &passes, timer);
    }

    /// The divergence-free formulation's evaluate (CpuSolver::evaluate with `dfsph`): sort
    /// (the kept pressures too), density, factors, the divergence solve (`divergence`:
    /// not before the first step), the step's pressure for the record and the walls, wall
    /// pressure, every other force and the walls' hydrostatic rise. Returns what the
    /// divergence solve did.
    fn encode_evaluate_dfsph(&self, enc: &mut wgpu::CommandEncoder, divergence: bool) -> Result<Option<GpuSolve>> {
        let df = self.dfsph.as_ref().expect("dfsph passes");
        self.encode_sort(enc, &mut None);
        self.record(enc, &[("reorder_pressures", df.entry("reorder_pressures"))], &mut None);
        enc.copy_buffer_to_buffer(&df.pressures_sorted, 0, &df.pressures, 0, df.pressures.size());
        self.record(enc, &[("cell_ranges", &self.cell_ranges), ("density", &self.density), ("dfsph_factor", &df.factor)], &mut None);
        let solved = if divergence { Some(self.encode_dfsph_solve(enc, false)?) } else { None };
        self.record(
            enc,
            &[
                ("record_pressure", df.entry("record_pressure")),
                ("wall_pressure", &self.wall_pressure),
                ("forces", &self.forces),
                ("wall_rise", &df.wall_rise),
            ],
            &mut None,
        );
        Ok(solved)
    }

    /// One pressure solve of the divergence-free formulation (DfsphGpu::encode_solve),
    /// submitting `enc` where the host reads the solve record.
    fn encode_dfsph_solve(&self, enc: &mut wgpu::CommandEncoder, density: bool) -> Result<GpuSolve> {
        let df = self.dfsph.as_ref().expect("dfsph passes");
        let record = |enc: &mut wgpu::CommandEncoder, passes: &[(&'static str, &Pass)]| self.record(enc, passes, &mut None);
        let mut flush = |enc: &mut wgpu::CommandEncoder| -> Result<GpuSolve> {
            let full = std::mem::replace(enc, self.encoder());
            self.submit(full)?;
            Ok(self.ctx.read_buffer::<GpuSolve>(df.state(), 0, 1)?[0])
        };
        df.encode_solve(enc, density, &record, &mut flush)
    }

    /// `max_steps` divergence-free steps (CpuSolver::step_dfsph), each submitted on its
    /// own: dt from the flow (on the GPU; the host reads the clock to stop at the sample
    /// time or a failure) -> v* = v + dt a -> density solve -> drift -> evaluate.
    fn advance_dfsph(&mut self, max_steps: u32) -> Result<()> {
        for _ in 0..max_steps {
            let df = self.dfsph.as_ref().expect("dfsph passes");
            let mut enc = self.encoder();
            self.record(&mut enc, &[("reduce_partials", &self.reduce_partials), ("finish_step", &df.finish_step)], &mut None);
            self.submit(enc)?;
            let c: GpuClock = self.ctx.read_buffer::<GpuClock>(&self.clock, 0, 1)?[0];
            if c.fail_code != 0 || c.dt <= 0.0 {
                break;
            }
            let mut enc = self.encoder();
            self.record(&mut enc, &[("predict", &df.predict)], &mut None);
            let density = self.encode_dfsph_solve(&mut enc, true)?;
            self.record(&mut enc, &[("drift", &df.drift)], &mut None);
            let divergence = self.encode_evaluate_dfsph(&mut enc, true)?;
            self.submit(enc)?;
            let df = self.dfsph.as_mut().expect("dfsph passes");
            df.solves.density.add(density.total, density.error as f64, density.tolerance as f64);
            df.solves.steps += 1;
            if let Some(d) = divergence {
                df.solves.divergence.add(d.total, d.error as f64, d.tolerance as f64);
            }
        }
        Ok(())
    }

    /// One kick-drift-kick step, dt chosen on the GPU (CpuSolver::step).
    fn encode_step(&self, enc: &mut wgpu::CommandEncoder, timer: &mut Option<&mut Timer>) {
        let first =
            [("reduce_partials", &self.reduce_partials), ("finish_step", &self.finish_step), ("kick_drift", &self.kick_drift)];
        self.record(enc, &first, timer);
        self.encode_evaluate(enc, timer);
        self.record(enc, &[("kick", &self.kick)], timer);
    }

    /// Takes `steps` steps with a GPU timestamp around every pass and returns each pass's
    /// mean time per step [s], in step order. None when the adapter has no timestamp
    /// queries. The steps are real: the state advances.
    fn profile_passes(&mut self, t: f64, steps: u32) -> Result<Option<PassCosts>> {
        if !self.ctx.timestamps || steps == 0 {
            return Ok(None);
        }
        let per_step = 20u32;
        let capacity = (2 * per_step * steps).min(4096);
        let queries = self.ctx.device.create_query_set(&wgpu::QuerySetDescriptor {
            label: Some("pass timestamps"),
            ty: wgpu::QueryType::Timestamp,
            count: capacity,
        });
        let mut timer = Timer { queries, names: Vec::new(), capacity };
        let start = GpuClock { remaining: 1.0e30, t0: t as f32, ..Default::default() };
        self.ctx.queue.write_buffer(&self.clock, 0, bytemuck::bytes_of(&start));
        let mut enc = self.encoder();
        for _ in 0..steps {
            self.encode_step(&mut enc, &mut Some(&mut timer));
        }
        let used = 2 * timer.names.len() as u64;
        let resolve = self.ctx.device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("timestamps"),
            size: used.max(1) * 8,
            usage: wgpu::BufferUsages::QUERY_RESOLVE | wgpu::BufferUsages::COPY_SRC,
            mapped_at_creation: false,
        });
        enc.resolve_query_set(&timer.queries, 0..used as u32, &resolve, 0);
        self.submit(enc)?;
        let ticks: Vec<u64> = self.ctx.read_buffer::<u64>(&resolve, 0, used as usize)?;
        let period = self.ctx.queue.get_timestamp_period() as f64 * 1e-9;
        let mut out: Vec<(String, f64)> = Vec::new();
        for (k, name) in timer.names.iter().enumerate() {
            let dt = ticks[2 * k + 1].saturating_sub(ticks[2 * k]) as f64 * period / steps as f64;
            match out.iter_mut().find(|(n, _)| n == name) {
                Some((_, s)) => *s += dt,
                None => out.push((name.to_string(), dt)),
            }
        }
        Ok(Some(PassCosts { clock: format!("GPU timestamps, {}", self.ctx.adapter_info.name), steps, passes: out }))
    }

    fn read_vec4(&self, buf: &wgpu::Buffer, n: u32) -> Result<Vec<[f32; 4]>> {
        self.ctx.read_buffer::<[f32; 4]>(buf, 0, n as usize)
    }
}

impl GpuSolver {
    /// Bytes of GPU buffers for a scene of `plan`: per fluid particle six 16-byte vectors
    /// (position, velocity, acceleration, density, two sort scratch), five u32 (ids, keys,
    /// radix sort) and the mixture's alpha; per wall particle a position, a 32-byte state
    /// and a key; two u32 per grid cell for fluid and walls each; plus the frame read-back
    /// (48 bytes per fluid particle), and with particle shifting two more vectors per fluid
    /// particle. The divergence-free formulation adds eight f32 (factor, rate, residual,
    /// preconditioned, direction, image, pressure, set), two vectors (push, start
    /// velocity) and two pairs (kept pressures, their gather) per fluid particle. Checked
    /// against `memory_bytes` in tests/reliability.rs.
    pub fn estimate_bytes(plan: &crate::scene::resolve::Plan) -> u64 {
        let shift = if plan.shifting { 32 } else { 0 };
        let dfsph = if plan.dfsph { 8 * 4 + 2 * 16 + 2 * 8 } else { 0 };
        plan.fluid * (6 * 16 + 6 * 4 + 48 + shift + dfsph) + plan.wall * (16 + 32 + 4) + plan.cells * 16
    }

    /// Refuses up front, before any particle is placed, a scene whose largest buffer exceeds
    /// the adapter's per-buffer limits, or, on an adapter that shares the host's memory (a
    /// CPU device such as lavapipe, or an integrated GPU), whose buffers exceed that memory.
    /// A discrete GPU's own memory cannot be queried through wgpu; an allocation it refuses is
    /// reported by [`GpuSolver::new`].
    pub fn check_fits(ctx: &GpuContext, plan: &crate::scene::resolve::Plan) -> Result<()> {
        check_memory(ctx, plan.fluid, plan.wall, plan.cells)?;
        if matches!(ctx.adapter_info.device_type, wgpu::DeviceType::Cpu | wgpu::DeviceType::IntegratedGpu) {
            let what = format!("the GPU backend on {} (host memory)", ctx.adapter_info.name);
            crate::memory::check_host(Self::estimate_bytes(plan) + plan.resolve_bytes(), &what, ", or --backend cpu")?;
        }
        Ok(())
    }
}

/// Refuses a scene whose largest buffer exceeds the adapter's limits.
fn check_memory(ctx: &GpuContext, n: u64, nw: u64, cells: u64) -> Result<()> {
    // The largest single buffers: 16-byte vectors per particle (fluid, or wall positions),
    // 32-byte wall states, two u32 per cell.
    let (largest, what) = [(n * 16, "fluid vectors"), (nw * 32, "wall states"), (cells * 8, "grid cells")]
        .into_iter()
        .max_by_key(|(b, _)| *b)
        .unwrap_or((0, ""));
    let lim = &ctx.limits;
    let (limit, name) = if lim.max_storage_buffer_binding_size <= lim.max_buffer_size {
        (lim.max_storage_buffer_binding_size, "max_storage_buffer_binding_size")
    } else {
        (lim.max_buffer_size, "max_buffer_size")
    };
    if largest > limit {
        return Err(Error::Gpu(format!(
            "{n} fluid + {nw} wall particles and {cells} grid cells need a GPU buffer of {} ({what}), but {} allows {} per buffer ({name}); use fewer particles (--particles) or --backend cpu",
            crate::memory::gb(largest),
            ctx.adapter_info.name,
            crate::memory::gb(limit),
        )));
    }
    Ok(())
}

fn nonempty<T: Copy>(v: &[T], fill: T) -> Vec<T> {
    if v.is_empty() { vec![fill] } else { v.to_vec() }
}

impl Backend for GpuSolver {
    fn memory_bytes(&self) -> u64 {
        self.ctx.allocated_bytes()
    }

    fn info(&self) -> BackendInfo {
        let i = &self.ctx.adapter_info;
        BackendInfo {
            name: "gpu".into(),
            adapter: format!("{} [{:?}, {:?}]", i.name, i.backend, i.device_type),
            driver: format!("{} {}", i.driver, i.driver_info).trim().to_string(),
            precision: "f32".into(),
        }
    }

    fn fluid_count(&self) -> usize {
        self.n as usize
    }

    fn advance(&mut self, t: f64, remaining: f64, max_steps: u32) -> Result<Advance> {
        let start = GpuClock { remaining: remaining as f32, t0: t as f32, ..Default::default() };
        self.ctx.queue.write_buffer(&self.clock, 0, bytemuck::bytes_of(&start));
        if self.dfsph.is_some() {
            self.advance_dfsph(max_steps)?;
        } else {
            let mut enc = self.encoder();
            for _ in 0..max_steps {
                self.encode_step(&mut enc, &mut None);
            }
            self.submit(enc)?;
        }
        let c: GpuClock = self.ctx.read_buffer::<GpuClock>(&self.clock, 0, 1)?[0];
        let failure = FailureCause::from_code(c.fail_code).map(|cause| Failure {
            particle: c.fail_id,
            cause,
            steps_before: c.fail_steps,
        });
        Ok(Advance {
            elapsed: c.elapsed as f64,
            steps: c.steps,
            last_dt: c.last_dt as f64,
            reached: c.remaining <= 0.0,
            failure,
        })
    }

    fn profile(&mut self, t: f64, steps: u32) -> Result<Option<PassCosts>> {
        if self.dfsph.is_some() {
            // The solves submit as they go (their iterations are counted on the GPU):
            // not timed per pass yet.
            return Ok(None);
        }
        self.profile_passes(t, steps)
    }

    fn pressure_solves(&self) -> Option<crate::solver::PressureSolves> {
        self.dfsph.as_ref().map(|df| df.solves)
    }

    fn reduce(&mut self) -> Result<Reduction> {
        let mut enc = self.encoder();
        {
            let mut cp = enc.begin_compute_pass(&Default::default());
            self.reduce_partials.record(&mut cp);
            self.finish_diag.record(&mut cp);
        }
        self.submit(enc)?;
        let r: GpuPartial = self.ctx.read_buffer::<GpuPartial>(&self.result, 0, 1)?[0];
        Ok(Reduction {
            mass: r.mass as f64,
            kinetic: r.kinetic as f64,
            potential: r.potential as f64,
            internal: r.internal as f64,
            compression_sum: r.compression_sum as f64,
            compression_max: r.compression_max as f64,
            speed_max: r.speed_max as f64,
            accel_max: r.accel_max as f64,
            front_max: r.front_max as f64,
            phi_sum: r.phi_sum as f64,
            air_sum: r.air_sum as f64,
            mixing_volume: r.mixing_volume as f64,
            core_front_max: r.core_front as f64,
            cloud_front_max: r.cloud_front as f64,
            cloud_top_max: r.cloud_top as f64,
            phi_min: r.phi_min as f64,
            phi_max: r.phi_max as f64,
            bad: FailureCause::from_code(r.bad_code).map(|c| (r.bad_id, c)),
        })
    }

    fn frame(&mut self, t: f64, step: u64) -> Result<ParticleFrame> {
        let n = self.n;
        let pos = self.read_vec4(&self.pos, n)?;
        let vel = self.read_vec4(&self.vel, n)?;
        let dens = self.read_vec4(&self.dens, n)?;
        let ids: Vec<u32> = self.ctx.read_buffer::<u32>(&self.ids, 0, n as usize)?;
        let mut slot = vec![0usize; n as usize];
        for (i, &id) in ids.iter().enumerate() {
            slot[id as usize] = i;
        }
        Ok(ParticleFrame {
            t,
            step,
            id: (0..n).collect(),
            position: slot.iter().map(|&i| [pos[i][0], pos[i][1], pos[i][2]]).collect(),
            velocity: slot.iter().map(|&i| [vel[i][0], vel[i][1], vel[i][2]]).collect(),
            density: slot.iter().map(|&i| dens[i][1]).collect(),
            pressure: slot.iter().map(|&i| dens[i][2]).collect(),
            // vel.w is phi, or the carried density of a single-phase continuity run.
            phi: slot.iter().map(|&i| if self.params.continuity { 1.0 } else { vel[i][3] }).collect(),
            phase: vec![0; n as usize],
        })
    }

    fn boundary(&mut self) -> Result<ParticleFrame> {
        let nw = self.nw as usize;
        let state: Vec<[f32; 8]> = if nw > 0 { self.ctx.read_buffer::<[f32; 8]>(&self.wall_state, 0, nw)? } else { vec![] };
        let mut slot = vec![0usize; nw];
        for (i, &id) in self.wall_id.iter().enumerate() {
            slot[id as usize] = i;
        }
        Ok(ParticleFrame {
            t: 0.0,
            step: 0,
            id: (0..nw as u32).collect(),
            position: slot.iter().map(|&i| [self.wall_pos_host[i][0], self.wall_pos_host[i][1], self.wall_pos_host[i][2]]).collect(),
            velocity: vec![[0.0; 3]; nw],
            density: slot.iter().map(|&i| state[i][4]).collect(),
            pressure: slot.iter().map(|&i| state[i][3]).collect(),
            phi: slot.iter().map(|&i| state[i][5]).collect(),
            phase: vec![0; nw],
        })
    }
}
