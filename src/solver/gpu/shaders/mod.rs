//! The WGSL sources of every GPU pass, and the small preprocessor that assembles them.
//!
//! # Layout
//!
//! `shaders/NAME.wgsl` is one pass (its bindings and entry point, and the pair term or
//! update that is its own); `shaders/shared/NAME.wgsl` holds what several passes use. A line
//! `#import NAME` pulls in `shaders/shared/NAME.wgsl` (see `preprocess.rs` for the rules:
//! each file at most once per assembled source, imports nest, anything unknown is an
//! [`Error::Internal`] naming the pass and the import). WGSL resolves module-scope names
//! regardless of order, so where an import lands in the text does not matter.
//!
//! The smoothing kernel is an import too: a pass writes `#import kernel`, and [`assemble`]
//! resolves that name to the scene's kernel file (`kernel_wendland_c2` or
//! `kernel_cubic_spline`), so only the chosen kernel is compiled in and no pass branches on
//! the choice. A pass assembled without a kernel (the radix sort) may not import it.
//!
//! # The neighbour walk
//!
//! Thirteen passes sum over the neighbours of a particle. WGSL has no closures or generics, so
//! the walk cannot be a function taking the pair term; a textual template expanded around a
//! pair-term function would hide each pass's accumulators behind a generated signature. The
//! walk is instead a handful of functions in `shared/grid.wgsl`, `shared/fluid_cells.wgsl`
//! and `shared/wall_cells.wgsl` that a pass composes with one flat loop over the neighbour
//! cells (`first_neighbor_offset`, `has_neighbor_offset`, `next_neighbor_offset`,
//! `neighbor_cells`, `fluid_range`, `wall_range`), keeping its pair term and its accumulators
//! inline. The offset steps in the order of the triple loop it replaced (x fastest, then y,
//! then z; fluid range before wall range within a cell), so every sum adds the same terms in
//! the same order and the GPU logs stay byte-identical; it steps with compares, not an
//! integer division per cell (which lavapipe scalarises). The range functions read the tables `cells` and `wall_cells`, which
//! the importing pass declares with its other bindings (a missing one is a WGSL error that
//! tests/shaders.rs reports).
//!
//! Every source is compiled into the binary with `include_str!`: the GPU path needs no files
//! at run time.

mod preprocess;

use crate::model::KernelKind;
use crate::{Error, Result};

/// `(name, source)` for each listed file stem under `shaders/$dir`.
macro_rules! wgsl_files {
    ($dir:literal: $($name:literal),* $(,)?) => {
        &[$(($name, include_str!(concat!("../../../../shaders/", $dir, $name, ".wgsl")))),*]
    };
}

/// Every pass, by file stem. The name is also the pipeline's label.
const PASSES: &[(&str, &str)] = wgsl_files!("":
    "cell_keys",
    "reorder",
    "cell_ranges",
    "density",
    "wall_pressure",
    "forces",
    "continuity",
    "fick_mixing",
    "dutykh_coupling",
    "log_laplacian",
    "log_laplacian_force",
    "basal_friction",
    "dfsph_factor",
    "density_rate",
    "pressure_push",
    "wall_rise",
    "dfsph_solve",
    "kick_drift",
    "kick",
    "reduce_partials",
    "reduce_finish",
    "radix_histogram",
    "radix_scan_blocks",
    "radix_scan_sums",
    "radix_scatter",
);

/// Every importable file under `shaders/shared/`, by file stem.
const SHARED: &[(&str, &str)] = wgsl_files!("shared/":
    "dispatch",
    "common",
    "grid",
    "fluid_cells",
    "wall_cells",
    "pressure_pair",
    "shifting",
    "dfsph",
    "kernel_wendland_c2",
    "kernel_cubic_spline",
    "reduction",
    "radix",
    "radix_scan",
);

/// Every smoothing kernel a scene can choose (for tests that assemble every combination).
pub const KERNELS: [KernelKind; 2] = [KernelKind::WendlandC2, KernelKind::CubicSpline];

/// The shared file that `#import kernel` stands for.
fn kernel_file(kernel: KernelKind) -> &'static str {
    match kernel {
        KernelKind::WendlandC2 => "kernel_wendland_c2",
        KernelKind::CubicSpline => "kernel_cubic_spline",
    }
}

/// The names [`assemble`] takes: every pass under `shaders/`.
pub fn pass_names() -> impl Iterator<Item = &'static str> {
    PASSES.iter().map(|(name, _)| *name)
}

/// The complete WGSL source of `pass` (a name from [`pass_names`]) with its imports
/// expanded, `#import kernel` resolving to `kernel`'s file.
///
/// Errors: [`Error::Internal`] for an unknown pass, an unknown import, `#import kernel`
/// with `kernel` None, or a malformed directive; the message names the pass and the line.
pub fn assemble(kernel: Option<KernelKind>, pass: &str) -> Result<String> {
    let (_, source) = PASSES
        .iter()
        .find(|(name, _)| *name == pass)
        .ok_or_else(|| Error::Internal(format!("no shader pass '{pass}' under shaders/")))?;
    let resolve = move |import: &str| -> std::result::Result<(&'static str, &'static str), String> {
        let file = match import {
            "kernel" => kernel.map(kernel_file).ok_or("the pass is assembled without a kernel")?,
            name => name,
        };
        SHARED
            .iter()
            .find(|(name, _)| *name == file)
            .copied()
            .ok_or_else(|| format!("there is no shaders/shared/{file}.wgsl"))
    };
    preprocess::expand(&format!("{pass}.wgsl"), source, &resolve)
        .map_err(|e| Error::Internal(format!("shader pass '{pass}': {e}")))
}
