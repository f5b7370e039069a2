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
