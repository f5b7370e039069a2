//! The one place a [`Backend`] is chosen and built, for the CLI, `powder bench` and the
//! tests alike: the size checks against the adapter or the host, the refusals (the thesis
//! formulation on the GPU), and `--backend auto`.
//!
//! It comes in two steps because the sizes are known before the particles are placed:
//! [`select`] takes the scene's [`Plan`] and refuses a scene too large for the chosen
//! backend before `scene::resolve` allocates anything; [`Selection::open`] then builds the
//! solver from the resolved scene. [`open`] does both for callers that have resolved already.
//!
//! `auto` runs the GPU path on a hardware adapter (discrete, integrated or virtual GPU) and
//! the CPU reference where the only adapter is a software rasteriser (Mesa's lavapipe /
//! llvmpipe, SwiftShader, WARP) or there is none: on a CPU the f64 reference with rayon is
//! about ten times faster than the compute shaders run by a software Vulkan driver, and it
//! gives the same physics. The choice and its reason are one line ([`Selection::note`]) and
//! are recorded in the log.

use super::{Backend, cpu::CpuSolver, gpu::GpuSolver, thesis::ThesisSolver};
use crate::device::GpuContext;
use crate::model::Formulation;
use crate::scene::{Resolved, resolve::Plan};
use crate::{Error, Result};

/// Which solver runs a scene (`simulate --backend`, `bench --backend`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum BackendKind {
    /// The GPU path on a hardware adapter; the CPU reference where the only adapter is a
    /// software rasteriser (lavapipe, SwiftShader, WARP) or none is found.
    #[default]
    Auto,
    /// wgpu compute shaders (f32); any Vulkan/Metal/DX12 adapter, Mesa lavapipe included.
    Gpu,
    /// The CPU reference solver (f64, rayon).
    Cpu,
}

impl BackendKind {
    /// The name on the command line.
    pub fn name(self) -> &'static str {
        match self {
            BackendKind::Auto => "auto",
            BackendKind::Gpu => "gpu",
            BackendKind::Cpu => "cpu",
        }
    }
}

/// A backend chosen and checked against the scene's size, not yet built.
pub struct Selection {
    gpu: Option<GpuContext>,
    thesis: bool,
    note: Option<String>,
}

impl Selection {
    /// For `auto`: which backend it chose and why, one line (None for an explicit choice).
    pub fn note(&self) -> Option<&str> {
        self.note.as_deref()
    }

    /// Builds the solver for the resolved scene.
    pub fn open(self, res: &Resolved) -> Result<Box<dyn Backend>> {
        Ok(match self.gpu {
            Some(ctx) => Box::new(GpuSolver::new(ctx, res)?),
            None if self.thesis => Box::new(ThesisSolver::new(res)),
            None => Box::new(CpuSolver::new(res)),
        })
    }
}

/// Chooses the backend for a scene of this size and formulation, and refuses one that
/// cannot run it: the thesis formulation on the GPU, a scene larger than the adapter's
/// buffers or the host's memory. No particle has been placed yet.
pub fn select(kind: BackendKind, plan: &Plan, formulation: Formulation) -> Result<Selection> {
    let thesis = formulation == Formulation::Thesis;
    let (gpu, note) = match kind {
        BackendKind::Gpu if thesis => {
            return Err(Error::input(
                "formulation \"thesis\" (the seed's algorithm, kept for comparison) runs on the CPU only; add --backend cpu",
            ));
        }
        BackendKind::Gpu => (Some(GpuContext::new()?), None),
        BackendKind::Cpu => (None, None),
        BackendKind::Auto if thesis => {
            (None, Some("the thesis formulation runs on the CPU reference only".to_string()))
        }
        BackendKind::Auto => match GpuContext::new() {
            Ok(ctx) if software_rasteriser(&ctx.adapter_info.name, ctx.adapter_info.device_type) => (
                None,
                Some(format!(
                    "{} is a software rasteriser (it runs on the CPU): running the CPU reference (f64), which is faster here; --backend gpu runs the shaders on it",
                    ctx.adapter_info.name
                )),
            ),
            Ok(ctx) => {
                let note = format!("GPU adapter {}", ctx.adapter_info.name);
                (Some(ctx), Some(note))
            }
            Err(e) if e.to_string().contains("no GPU adapter found") => {
                (None, Some("no GPU adapter found: running the CPU reference (f64)".to_string()))
            }
            Err(e) => (None, Some(format!("the GPU adapter cannot be used ({e}): running the CPU reference (f64)"))),
        },
    };
    match &gpu {
        Some(ctx) => GpuSolver::check_fits(ctx, plan)?,
        None => {
            let need = CpuSolver::estimate_bytes(plan) + plan.resolve_bytes();
            let (what, alternative) = match thesis {
                true => ("the thesis formulation's CPU solver", ""),
                false => ("the CPU reference solver", ", or --backend gpu"),
            };
            crate::memory::check_host(need, what, alternative)?;
        }
    }
    Ok(Selection { gpu, thesis, note })
}

/// [`select`] and [`Selection::open`] in one, for a scene already resolved.
pub fn open(kind: BackendKind, plan: &Plan, res: &Resolved) -> Result<Box<dyn Backend>> {
    select(kind, plan, res.params.formulation)?.open(res)
}

/// Whether an adapter is a software rasteriser (it runs on the CPU). wgpu reports such
/// adapters as `DeviceType::Cpu`; the names catch drivers that do not.
fn software_rasteriser(name: &str, device_type: wgpu::DeviceType) -> bool {
    let name = name.to_lowercase();
    let known = ["llvmpipe", "lavapipe", "swiftshader", "microsoft basic render"];
    device_type == wgpu::DeviceType::Cpu || known.iter().any(|k| name.contains(k))
}

#[cfg(test)]
mod tests {
    use super::software_rasteriser;
    use wgpu::DeviceType;

    #[test]
    fn software_rasterisers_are_told_from_gpus() {
        assert!(software_rasteriser("llvmpipe (LLVM 15.0.6, 256 bits)", DeviceType::Cpu));
        // Named like one but reported as something else: still software.
        assert!(software_rasteriser("SwiftShader Device (Subzero)", DeviceType::Other));
        assert!(!software_rasteriser("NVIDIA H100 80GB HBM3", DeviceType::DiscreteGpu));
        assert!(!software_rasteriser("Intel(R) UHD Graphics 630", DeviceType::IntegratedGpu));
    }
}
