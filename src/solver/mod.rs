//! Solvers: the GPU path (wgpu compute shaders) and the CPU reference (f64, rayon), behind
//! one [`Backend`] trait so the run loop in [`driver`] is shared.
//!
//! Both backends take the same kick-drift-kick step (see [`cpu::CpuSolver::step`] for the
//! order of passes) and report the same [`Reduction`] of the fluid state, from which the
//! time step, the divergence guard and the diagnostics all come.

pub mod cpu;
pub mod gpu;
pub mod grid;
pub mod open;
pub mod reduction;
pub mod thesis;

pub use open::{BackendKind, Selection, open, select};
pub use reduction::{Failure, FailureCause, Reduction};

use crate::Result;
use crate::record::ParticleFrame;

/// Facts about a backend, recorded in the log's `powder.run` metadata.
#[derive(Clone, Debug)]
pub struct BackendInfo {
    /// `gpu` or `cpu`.
    pub name: String,
    pub adapter: String,
    pub driver: String,
    /// Floating-point precision of the state (`f32` or `f64`).
    pub precision: String,
}

/// What one call to [`Backend::advance`] did.
#[derive(Clone, Debug, PartialEq)]
pub struct Advance {
    /// Simulated time advanced [s].
    pub elapsed: f64,
    /// Steps that moved the state (steps with dt = 0 after reaching the target don't count).
    pub steps: u32,
    /// The last non-zero time step [s].
    pub last_dt: f64,
    /// The clipped last step landed exactly on `remaining`.
    pub reached: bool,
    /// Set when the divergence guard tripped; the state is the one that failed the check.
    pub failure: Option<Failure>,
}

/// A solver for one resolved scene.
pub trait Backend {
    fn info(&self) -> BackendInfo;
    fn fluid_count(&self) -> usize;
    /// From simulation time `t`, takes up to `max_steps` steps, each clipped so that no more
    /// than `remaining` seconds pass in total; stops early at a divergence.
    fn advance(&mut self, t: f64, remaining: f64, max_steps: u32) -> Result<Advance>;
    /// The reduction of the current state (diagnostics and guard).
    fn reduce(&mut self) -> Result<Reduction>;
    /// The current particle state, ordered by particle id.
    fn frame(&mut self, t: f64, step: u64) -> Result<ParticleFrame>;
    /// The wall particles with their current pressure, ordered by id.
    fn boundary(&mut self) -> Result<ParticleFrame>;
    /// Takes `steps` more steps from time `t` with each pass timed, and returns the mean
    /// cost of each pass per step; None where the backend cannot time its passes. The
    /// state advances (call it after the run).
    fn profile(&mut self, _t: f64, _steps: u32) -> Result<Option<PassCosts>> {
        Ok(None)
    }
    /// Bytes the solver's state occupies: every GPU buffer allocated, or the heap arrays
    /// of the CPU solver (what `powder bench` reports per particle).
    fn memory_bytes(&self) -> u64 {
        0
    }
    /// What the pressure solves of an incompressible formulation did so far; None in the
    /// weakly compressible ones, whose pressure is the equation of state's.
    fn pressure_solves(&self) -> Option<PressureSolves> {
        None
    }
}

/// What the pressure solves of `numerics.formulation = "dfsph"` did over the steps so far:
/// their cost (iterations) and whether each reached its tolerance.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PressureSolves {
    pub steps: u64,
    /// The two solves of a step: the density solve (before the drift) and the divergence
    /// solve (after it).
    pub density: SolveTally,
    pub divergence: SolveTally,
}

/// The sum over a run of one kind of pressure solve.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveTally {
    pub iterations: u64,
    /// Solves that stopped at `max_iterations` with their error above their step's
    /// tolerance.
    pub unconverged: u64,
    /// The largest error a solve stopped at, and the tolerance set (relative; a step
    /// shorter than the flow's aims tighter, `dfsph::density_tolerance`).
    pub error_max: f64,
    pub tolerance: f64,
}

impl SolveTally {
    /// Counts one solve that stopped with `iterations` done and `error` left, aiming at
    /// `tolerance`.
    pub fn add(&mut self, iterations: u32, error: f64, tolerance: f64) {
        self.iterations += iterations as u64;
        self.unconverged += (error > tolerance) as u64;
        self.error_max = self.error_max.max(error);
    }
}

impl PressureSolves {
    /// One line for the end of a run: the mean iterations per step of each solve.
    pub fn summary(&self) -> String {
        let per_step = |t: &SolveTally| t.iterations as f64 / self.steps.max(1) as f64;
        format!(
            "pressure solves: {:.1} density + {:.1} divergence iterations per step over {} steps; largest errors left {:.1e} and {:.1e} (tolerances {:.0e}, {:.0e})",
            per_step(&self.density),
            per_step(&self.divergence),
            self.steps,
            self.density.error_max,
            self.divergence.error_max,
            self.density.tolerance,
            self.divergence.tolerance
        )
    }

    /// A warning when some solves stopped at their iteration limit short of their
    /// tolerance: the run went on with a pressure that left a larger error.
    pub fn warning(&self, max_iterations: u32) -> Option<String> {
        let (d, v) = (self.density.unconverged, self.divergence.unconverged);
        (d + v > 0).then(|| {
            format!(
                "{d} density and {v} divergence solves of {} steps stopped at numerics.dfsph.max_iterations = {max_iterations} above their tolerance (largest errors left {:.1e} and {:.1e}); raise max_iterations or loosen density_error / divergence_error",
                self.steps, self.density.error_max, self.divergence.error_max
            )
        })
    }
}

/// Mean cost of each pass per step, in step order.
#[derive(Clone, Debug)]
pub struct PassCosts {
    /// How the passes were timed (GPU timestamps or wall clock).
    pub clock: String,
    /// Steps measured.
    pub steps: u32,
    /// (pass, seconds per step).
    pub passes: Vec<(String, f64)>,
}

impl PassCosts {
    /// A table: pass, ms per step, share of the measured total.
    pub fn table(&self) -> String {
        let total: f64 = self.passes.iter().map(|(_, s)| s).sum();
        let mut out = format!("per-pass cost, mean of {} steps ({}):\n", self.steps, self.clock);
        out.push_str(&format!("  {:<22} {:>10} {:>7}\n", "pass", "ms/step", "share"));
        for (name, s) in &self.passes {
            out.push_str(&format!("  {name:<22} {:>10.4} {:>6.1}%\n", s * 1e3, 100.0 * s / total.max(1e-300)));
        }
        out.push_str(&format!("  {:<22} {:>10.4}\n", "total", total * 1e3));
        out
    }
}
