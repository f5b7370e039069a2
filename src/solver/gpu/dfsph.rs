//! The GPU mirror of the divergence-free formulation (`numerics.formulation = "dfsph"`,
//! `src/solver/cpu/dfsph.rs`): its passes and buffers, and the host's side of its two
//! solves. Each physics term is one shader with the CPU function's name
//! (`dfsph_factor.wgsl`, `density_rate.wgsl`, `pressure_push.wgsl`, `wall_rise.wgsl`); the
//! conjugate gradients' vector operations and scalars are the entry points of
//! `dfsph_solve.wgsl`.
//!
//! The host records the CPU reference's sequence of operations and reads back only the
//! 48-byte solve record: after the start of each pass of the active set (a warm start
//! that already meets the tolerance skips the iterations), after every
//! [`ITERATIONS_PER_READ`] iterations (the GPU stops them itself: the iterations recorded
//! past the stopping test write nothing) and after each pass (whether the active set
//! changed). So a step costs a few readbacks per solve, not one per iteration, and the
//! scalars never leave the GPU: the same scene on the same adapter gives the same bits.

use super::params::GpuSolve;
use super::shaders::assemble;
use super::solver::Pass;
use crate::device::GpuContext;
use crate::model::Params;
use crate::{Error, Result};

/// Conjugate-gradient iterations recorded between two reads of the solve record: the
/// density solves take 10-40 (tests/dfsph.rs), so up to three iterations are recorded
/// in vain (each costs two neighbour passes) against one readback saved per four.
pub const ITERATIONS_PER_READ: u32 = 4;

/// The active set's passes (the CPU reference's).
const PASSES: u32 = crate::solver::cpu::dfsph::ACTIVE_SET_PASSES;

/// The buffers of the rest of the GPU solver that the formulation's passes read or write.
pub struct Shared<'a> {
    pub uniform: &'a wgpu::Buffer,
    pub pos: &'a wgpu::Buffer,
    pub vel: &'a wgpu::Buffer,
    pub acc: &'a wgpu::Buffer,
    pub dens: &'a wgpu::Buffer,
    pub cells: &'a wgpu::Buffer,
    pub wall_pos: &'a wgpu::Buffer,
    pub wall_cells: &'a wgpu::Buffer,
    pub clock: &'a wgpu::Buffer,
    pub partials: &'a wgpu::Buffer,
    pub result: &'a wgpu::Buffer,
    pub permutation: &'a wgpu::Buffer,
}

/// The formulation's GPU state and passes.
pub struct DfsphGpu {
    pub factor: Pass,
    rate_of_vel: Pass,
    rate_of_push: Pass,
    push_of_pressure: Pass,
    push_of_direction: Pass,
    pub wall_rise: Pass,
    /// v* = v + dt a (kick.wgsl), x += dt v (kick_drift.wgsl), dt from the flow
    /// (reduce_finish.wgsl).
    pub predict: Pass,
    pub drift: Pass,
    pub finish_step: Pass,
    /// dfsph_solve.wgsl's entry points, by name.
    solve: Vec<(&'static str, Pass)>,
    vel: wgpu::Buffer,
    start: wgpu::Buffer,
    state: wgpu::Buffer,
    pub pressures: wgpu::Buffer,
    pub pressures_sorted: wgpu::Buffer,
    max_iterations: u32,
    /// What the solves did so far.
    pub solves: crate::solver::PressureSolves,
}

/// dfsph_solve.wgsl's entry points and whether each covers the particles (else one
/// workgroup computes a scalar).
const ENTRIES: &[(&str, bool)] = &[
    ("begin_density", false),
    ("begin_divergence", false),
    ("solve_start", true),
    ("errors", true),
    ("select_free", true),
    ("pass_begin", false),
    ("kick", true),
    ("starting_errors", true),
    ("first_error", false),
    ("precondition", true),
    ("first_rz", false),
    ("first_direction", true),
    ("apply", true),
    ("step_size", false),
    ("update", true),
    ("iteration_error", false),
    ("next_rz", false),
    ("next_direction", true),
    ("active_set", true),
    ("pass_end", false),
    ("clamp_negative", true),
    ("compression", true),
    ("clamp_end", false),
    ("solve_end", true),
    ("record_pressure", true),
    ("reorder_pressures", true),
];

/// The bindings of dfsph_solve.wgsl: 0 the parameters, 1..=18 storage.
const SOLVE_BINDINGS: u32 = 19;

impl DfsphGpu {
    pub fn new(ctx: &GpuContext, params: &Params, n: u32, b: &Shared) -> Result<DfsphGpu> {
        let settings = params.dfsph.expect("dfsph settings");
        let kernel = Some(params.kernel);
        let nn = n.max(1) as u64;
        let scalars = |label: &str| ctx.storage_buffer(label, nn * 4);
        let alpha = scalars("dfsph alpha");
        let rate = scalars("dfsph rate");
        let residual = scalars("dfsph residual");
        let preconditioned = scalars("dfsph preconditioned");
        let direction = scalars("dfsph direction");
        let image = scalars("dfsph image");
        let pressure = scalars("dfsph pressure");
        let free = scalars("dfsph free");
        let push = ctx.storage_buffer("dfsph push", nn * 16);
        let start = ctx.storage_buffer("dfsph start", nn * 16);
        let blocks = n.div_ceil(256).max(1) as u64;
        let partials = ctx.storage_buffer("dfsph partials", blocks * 8);
        let state = ctx.storage_buffer_init("dfsph solve", &[GpuSolve::default()]);
        let pressures = ctx.storage_buffer_init("dfsph pressures", &vec![[0.0f32; 2]; nn as usize]);
        let pressures_sorted = ctx.storage_buffer("dfsph pressures sorted", nn * 8);

        let make = |name: &str, entry: &str, bindings: &[(u32, &wgpu::Buffer)], items: u32, wg: u32| {
            Pass::build(ctx, kernel, (name, entry), bindings, items, wg)
        };
        let u = b.uniform;
        let walk = |field: &'static str, input: &wgpu::Buffer, output: &wgpu::Buffer| {
            make(field, "main", &[(0, u), (1, b.pos), (2, b.cells), (3, b.wall_pos), (4, b.wall_cells), (5, input), (6, output)], n, 64)
        };
        let factor = make("dfsph_factor", "main", &[(0, u), (1, b.pos), (2, b.cells), (3, b.wall_pos), (4, b.wall_cells), (5, &alpha)], n, 64)?;
        let rate_of_vel = walk("density_rate", b.vel, &rate)?;
        let rate_of_push = walk("density_rate", &push, &rate)?;
        let push_of_pressure = walk("pressure_push", &pressure, &push)?;
        let push_of_direction = walk("pressure_push", &direction, &push)?;
        let wall_rise = make("wall_rise", "main", &[(0, u), (1, b.pos), (2, b.wall_pos), (3, b.wall_cells), (4, b.acc), (5, b.clock)], n, 64)?;
        let predict = make("kick", "predict", &[(0, u), (1, b.clock), (2, b.acc), (3, b.vel)], n, 64)?;
        let drift = make("kick_drift", "drift", &[(0, u), (1, b.clock), (3, b.pos), (4, b.vel)], n, 64)?;
        let finish_step = make("reduce_finish", "finish_dfsph_step", &[(0, u), (1, b.partials), (2, b.result), (3, b.clock)], 1, 256)?;

        // dfsph_solve.wgsl: one module, one explicit layout and one bind group for every
        // entry point.
        let storage = |binding: u32| wgpu::BindGroupLayoutEntry {
            binding,
            visibility: wgpu::ShaderStages::COMPUTE,
            ty: wgpu::BindingType::Buffer {
                ty: if binding == 0 { wgpu::BufferBindingType::Uniform } else { wgpu::BufferBindingType::Storage { read_only: false } },
                has_dynamic_offset: false,
                min_binding_size: None,
            },
            count: None,
        };
        let entries: Vec<wgpu::BindGroupLayoutEntry> = (0..SOLVE_BINDINGS).map(storage).collect();
        let scope = ctx.device.push_error_scope(wgpu::ErrorFilter::Validation);
        let layout = ctx.device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor { label: Some("dfsph_solve"), entries: &entries });
        let pipeline_layout = ctx.device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("dfsph_solve"),
            bind_group_layouts: &[Some(&layout)],
            immediate_size: 0,
        });
        let source = assemble(kernel, "dfsph_solve")?;
        let module = ctx.device.create_shader_module(wgpu::ShaderModuleDescriptor { label: Some("dfsph_solve"), source: wgpu::ShaderSource::Wgsl(source.into()) });
        let buffers: [&wgpu::Buffer; 19] = [
            u, b.clock, b.dens, &alpha, &rate, &residual, &preconditioned, &direction, &image, &pressure, &push, b.vel, &start, &free, &partials,
            &state, &pressures, &pressures_sorted, b.permutation,
        ];
        let bind = ctx.device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some("dfsph_solve"),
            layout: &layout,
            entries: &buffers.iter().enumerate().map(|(k, buf)| wgpu::BindGroupEntry { binding: k as u32, resource: buf.as_entire_binding() }).collect::<Vec<_>>(),
        });
        let mut solve = Vec::new();
        for &(entry, per_particle) in ENTRIES {
            let pipeline = ctx.device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
                label: Some(entry),
                layout: Some(&pipeline_layout),
                module: &module,
                entry_point: Some(entry),
                compilation_options: Default::default(),
                cache: None,
            });
            solve.push((entry, Pass { pipeline, bind: bind.clone(), items: if per_particle { n } else { 1 }, workgroup: 256 }));
        }
        if let Some(e) = pollster::block_on(scope.pop()) {
            return Err(Error::Internal(format!("compute pipeline 'dfsph_solve': {e}")));
        }
        let tally = |tolerance| crate::solver::SolveTally { tolerance, ..Default::default() };
        Ok(DfsphGpu {
            factor,
            rate_of_vel,
            rate_of_push,
            push_of_pressure,
            push_of_direction,
            wall_rise,
            predict,
            drift,
            finish_step,
            solve,
            vel: b.vel.clone(),
            start,
            state,
            pressures,
            pressures_sorted,
            max_iterations: settings.max_iterations,
            solves: crate::solver::PressureSolves {
                density: tally(settings.density_error),
                divergence: tally(settings.divergence_error),
                ..Default::default()
            },
        })
    }

    /// dfsph_solve.wgsl's entry point `name`.
    pub fn entry(&self, name: &str) -> &Pass {
        &self.solve.iter().find(|(n, _)| *n == name).unwrap_or_else(|| panic!("no dfsph_solve entry {name}")).1
    }

    /// The passes of dfsph_solve.wgsl named in `names`, and the push and rate passes
    /// (`push_of_pressure`, `push_of_direction`, `rate_of_vel`, `rate_of_push`), in order.
    pub fn passes<'a>(&'a self, names: &[&'static str]) -> Vec<(&'static str, &'a Pass)> {
        names
            .iter()
            .map(|&name| {
                let pass = match name {
                    "push_of_pressure" => &self.push_of_pressure,
                    "push_of_direction" => &self.push_of_direction,
                    "rate_of_vel" => &self.rate_of_vel,
                    "rate_of_push" => &self.rate_of_push,
                    _ => self.entry(name),
                };
                (name, pass)
            })
            .collect()
    }

    /// Records one solve (`density`: the density solve, else the divergence solve) into
    /// `enc`, submitting and reading the solve record where the host must decide
    /// (module doc): [`crate::solver::cpu::dfsph`]'s `solve` step by step. `submit`
    /// submits an encoder, `read` reads the record after everything submitted. Returns the
    /// record at the end (iterations of every pass in `total`, the error left in `error`).
    pub fn encode_solve(
        &self,
        enc: &mut wgpu::CommandEncoder,
        density: bool,
        record: &dyn Fn(&mut wgpu::CommandEncoder, &[(&'static str, &Pass)]),
        flush: &mut dyn FnMut(&mut wgpu::CommandEncoder) -> Result<GpuSolve>,
    ) -> Result<GpuSolve> {
        let begin = if density { "begin_density" } else { "begin_divergence" };
        // The errors without pressure pick the starting set; the warm start.
        record(enc, &self.passes(&[begin, "solve_start", "rate_of_vel", "errors", "select_free"]));
        let iteration = self.passes(&[
            "push_of_direction",
            "rate_of_push",
            "apply",
            "step_size",
            "update",
            "iteration_error",
            "precondition",
            "next_rz",
            "next_direction",
        ]);
        for pass in 0..PASSES {
            if pass > 0 {
                enc.copy_buffer_to_buffer(&self.start, 0, &self.vel, 0, self.vel.size());
            }
            // The starting pressure's kick and the error it leaves.
            record(
                enc,
                &self.passes(&[
                    "pass_begin",
                    "push_of_pressure",
                    "kick",
                    "rate_of_vel",
                    "starting_errors",
                    "first_error",
                    "precondition",
                    "first_rz",
                    "first_direction",
                ]),
            );
            let mut s = flush(enc)?;
            if s.done == GpuSolve::SETTLED {
                // Settled: the pass's starting pressure already meets the tolerance.
                record(enc, &self.passes(&["solve_end"]));
                return Ok(s);
            }
            let mut recorded = 0;
            while s.done == GpuSolve::RUNNING && recorded < self.max_iterations {
                let k = ITERATIONS_PER_READ.min(self.max_iterations - recorded);
                for _ in 0..k {
                    record(enc, &iteration);
                }
                recorded += k;
                s = flush(enc)?;
            }
            // The active set: negative pressures held at zero, compressed particles added.
            // (The iterations kept every particle's residual current: no walk.)
            record(enc, &self.passes(&["active_set", "pass_end"]));
            let s = flush(enc)?;
            if s.changed == 0 {
                record(enc, &self.passes(&["solve_end"]));
                return Ok(s);
            }
        }
        // Still negative pressures after the last pass: clamped, and the kick redone.
        record(enc, &self.passes(&["clamp_negative"]));
        enc.copy_buffer_to_buffer(&self.start, 0, &self.vel, 0, self.vel.size());
        record(enc, &self.passes(&["push_of_pressure", "kick", "rate_of_vel", "errors", "compression", "clamp_end", "solve_end"]));
        flush(enc)
    }

    /// The solve record's buffer (read back by the host).
    pub fn state(&self) -> &wgpu::Buffer {
        &self.state
    }
}
