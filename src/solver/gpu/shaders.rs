//! WGSL sources, one file per pass under `shaders/`, assembled at pipeline creation:
//! `common.wgsl` (parameters, EOS, neighbour lookup) + the scene's kernel file + the pass.
//! Only the scene's kernel is compiled in, so a pass never branches on the kernel choice.

use crate::model::KernelKind;

pub const COMMON: &str = include_str!("../../../shaders/common.wgsl");
pub const KERNEL_WENDLAND_C2: &str = include_str!("../../../shaders/kernel_wendland_c2.wgsl");
pub const KERNEL_CUBIC_SPLINE: &str = include_str!("../../../shaders/kernel_cubic_spline.wgsl");
pub const REDUCTION: &str = include_str!("../../../shaders/reduction.wgsl");

pub const CELL_KEYS: &str = include_str!("../../../shaders/cell_keys.wgsl");
pub const REORDER: &str = include_str!("../../../shaders/reorder.wgsl");
pub const CELL_RANGES: &str = include_str!("../../../shaders/cell_ranges.wgsl");
pub const DENSITY: &str = include_str!("../../../shaders/density.wgsl");
pub const WALL_PRESSURE: &str = include_str!("../../../shaders/wall_pressure.wgsl");
pub const FORCES: &str = include_str!("../../../shaders/forces.wgsl");
pub const FICK_MIXING: &str = include_str!("../../../shaders/fick_mixing.wgsl");
pub const DUTYKH_COUPLING: &str = include_str!("../../../shaders/dutykh_coupling.wgsl");
pub const LOG_LAPLACIAN: &str = include_str!("../../../shaders/log_laplacian.wgsl");
pub const LOG_LAPLACIAN_FORCE: &str = include_str!("../../../shaders/log_laplacian_force.wgsl");
pub const BASAL_FRICTION: &str = include_str!("../../../shaders/basal_friction.wgsl");
pub const KICK_DRIFT: &str = include_str!("../../../shaders/kick_drift.wgsl");
pub const KICK: &str = include_str!("../../../shaders/kick.wgsl");
pub const REDUCE_PARTIALS: &str = include_str!("../../../shaders/reduce_partials.wgsl");
pub const REDUCE_FINISH: &str = include_str!("../../../shaders/reduce_finish.wgsl");

/// Full source of an SPH pass for the given kernel.
pub fn pass_source(kernel: KernelKind, pass: &str) -> String {
    let k = match kernel {
        KernelKind::WendlandC2 => KERNEL_WENDLAND_C2,
        KernelKind::CubicSpline => KERNEL_CUBIC_SPLINE,
    };
    format!("{COMMON}\n{k}\n{pass}")
}

/// Full source of a reduction pass (no kernel needed).
pub fn reduction_source(pass: &str) -> String {
    format!("{COMMON}\n{REDUCTION}\n{pass}")
}
