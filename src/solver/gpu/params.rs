//! The host-side twins of the WGSL records the GPU passes share: each `#[repr(C)]` struct
//! here is laid out exactly as its WGSL struct (same members, same names, same offsets;
//! tests/shaders.rs compares them member by member through naga, so a field added,
//! removed or moved on one side only fails that test).

use crate::model::Params;
use crate::model::Slip;
use bytemuck::{Pod, Zeroable};

/// The SPH passes' uniform parameter block, `struct Params` in `shaders/shared/common.wgsl`
/// (16-byte aligned vectors first, then scalars).
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct GpuParams {
    pub n_fluid: u32,
    pub n_wall: u32,
    pub n_cells: u32,
    pub no_slip: u32,
    pub dims: [u32; 4],
    pub periodic: [u32; 4],
    pub off_lo: [i32; 4],
    pub off_hi: [i32; 4],
    pub grid_origin: [f32; 4],
    pub cell_size: [f32; 4],
    pub domain_min: [f32; 4],
    pub domain_max: [f32; 4],
    pub domain_len: [f32; 4],
    pub gravity: [f32; 4],
    pub front_dir: [f32; 4],
    pub up: [f32; 4],
    pub h: f32,
    pub kernel_norm: f32,
    pub mass: f32,
    pub volume0: f32,
    pub rho0: f32,
    pub eos_b: f32,
    pub gamma: f32,
    pub c0: f32,
    pub mu: f32,
    pub alpha: f32,
    pub cfl: f32,
    pub max_speed: f32,
    pub nu: f32,
    pub wall_thickness: f32,
    pub clamp_negative: u32,
    pub support2: f32,
    pub gravity_ramp: f32,
    pub pressure_scale: f32,
    pub two_phase: u32,
    pub rho_plus: f32,
    pub rho_minus: f32,
    pub mu_plus: f32,
    pub mu_minus: f32,
    pub kappa: f32,
    pub coupling_coef: f32,
    pub loglap_coef: f32,
    pub c_max: f32,
    pub core_phi: f32,
    pub cloud_phi: f32,
    pub floor: f32,
    pub lap_scale: f32,
    pub mix_coef: f32,
    pub max_speed_scales: u32,
    pub friction: f32,
    /// 1: `PressureForce::Conservative` (variational pairs, summation walls), 0: `Adami`.
    pub conservative: u32,
    /// 1: the Riemann dissipation (`numerics.dissipation = "riemann"`).
    pub riemann: u32,
    /// 1: delta-plus particle shifting (`numerics.shifting`), with 1/W(dx), the shift's
    /// scale per unit of the largest speed and its cap [m] (`src/solver/cpu/shifting.rs`).
    pub shifting: u32,
    pub inv_w_dx: f32,
    pub shift_scale: f32,
    pub shift_cap: f32,
    /// 1: each particle's own Tait stiffness (`numerics.stiffness = "per-phase"`).
    pub per_phase: u32,
    /// rho of the ambient whose hydrostatic pressure the force leaves out (0: none).
    pub reference_density: f32,
    /// Voellmy's turbulent bed friction g / xi [1/m] (0: none).
    pub turbulent_drag: f32,
    /// 1: the density is carried in the velocity's w component and integrated from the
    /// continuity equation (`numerics.density = "continuity"`), with the density
    /// diffusion's delta h c0 and the hydrostatic density gradient's rho0 / c0^2
    /// (`src/solver/cpu/continuity.rs`).
    pub continuity: u32,
    pub diffusion_coef: f32,
    pub hydrostatic_coef: f32,
    /// 1: the divergence-free formulation (`formulation = "dfsph"`; the GPU mirror of
    /// `src/solver/cpu/dfsph.rs`): the force pass then leaves the pressure out, which the
    /// solves apply. Its step limit cfl dx and at-rest step cfl h / c0 ([`dfsph_dt`]),
    /// the factor's floor 1e-12 m^2 / h^(2 dims + 2) ([`dfsph_factor`]), the solves'
    /// tolerances and iteration limit (`[numerics.dfsph]`).
    ///
    /// [`dfsph_dt`]: crate::solver::cpu::dfsph::dfsph_dt
    /// [`dfsph_factor`]: crate::solver::cpu::dfsph::dfsph_factor
    pub dfsph: u32,
    pub dfsph_cfl_dx: f32,
    pub dfsph_rest_dt: f32,
    pub dfsph_factor_floor: f32,
    pub dfsph_density_error: f32,
    pub dfsph_divergence_error: f32,
    pub dfsph_max_iterations: u32,
    /// SURFACE rho0 / m: the number density below which a particle is on a free surface.
    pub dfsph_surface_sigma: f32,
    /// The block's size to a multiple of 16 bytes, as WGSL rounds a uniform struct.
    pub _pad3: u32,
    pub _pad4: u32,
}

fn v4(a: [f64; 3]) -> [f32; 4] {
    [a[0] as f32, a[1] as f32, a[2] as f32, 0.0]
}

impl GpuParams {
    pub fn new(p: &Params, n_fluid: u32, n_wall: u32) -> GpuParams {
        let g = &p.grid;
        let mut off_lo = [-1i32; 4];
        let mut off_hi = [1i32; 4];
        for a in 0..3 {
            // Mirrors axis_offsets in src/solver/cpu/neighbors.rs: one cell (z in 2-D) or
            // a periodic axis of two is walked once per cell.
            if g.dims[a] == 1 || (p.periodic[a] && g.dims[a] < 3) {
                off_lo[a] = 0;
                off_hi[a] = g.dims[a] as i32 - 1;
            }
        }
        off_lo[3] = 0;
        off_hi[3] = 0;
        let kernel = p.kernel();
        let tait = p.tait();
        let m = p.mixture.as_ref();
        let f_l = p.laplacian_factor;
        let mf = |f: &dyn Fn(&crate::model::MixtureParams) -> f64| m.map_or(0.0, f) as f32;
        let df = p.dfsph;
        let dfs = df.unwrap_or_default();
        GpuParams {
            n_fluid,
            n_wall,
            n_cells: g.cell_count() as u32,
            no_slip: (p.slip == Slip::NoSlip) as u32,
            dims: [g.dims[0], g.dims[1], g.dims[2], 0],
            periodic: [p.periodic[0] as u32, p.periodic[1] as u32, p.periodic[2] as u32, 0],
            off_lo,
            off_hi,
            grid_origin: v4(g.origin),
            cell_size: v4(g.cell),
            domain_min: v4(p.domain_min),
            domain_max: v4(p.domain_max),
            domain_len: v4(p.domain_len()),
            gravity: v4(p.gravity),
            front_dir: v4(p.front_dir),
            up: v4(p.up),
            h: p.h as f32,
            kernel_norm: kernel.norm as f32,
            mass: p.mass as f32,
            volume0: p.volume0 as f32,
            rho0: p.rho0 as f32,
            eos_b: tait.b as f32,
            gamma: p.gamma as f32,
            c0: p.c0 as f32,
            mu: (p.rho0 * p.nu / p.laplacian_factor) as f32,
            alpha: p.alpha as f32,
            cfl: p.cfl as f32,
            max_speed: p.max_speed as f32,
            nu: p.nu_max as f32,
            wall_thickness: (p.wall_layers as f64 * p.dx) as f32,
            clamp_negative: p.clamp_negative_pressure as u32,
            support2: (4.0 * p.h * p.h) as f32,
            gravity_ramp: p.gravity_ramp as f32,
            pressure_scale: (1.0 / p.gradient_factor) as f32,
            two_phase: m.is_some() as u32,
            rho_plus: mf(&|m| m.rho_plus),
            rho_minus: mf(&|m| m.rho_minus),
            mu_plus: mf(&|m| m.rho_plus * m.nu_plus / f_l),
            mu_minus: mf(&|m| m.rho_minus * m.nu_minus / f_l),
            kappa: mf(&|m| m.kappa),
            coupling_coef: mf(&|m| m.coupling_coef),
            loglap_coef: mf(&|m| m.log_laplacian_coef),
            c_max: p.c_max as f32,
            core_phi: mf(&|m| m.core_phi),
            cloud_phi: mf(&|m| m.cloud_phi),
            floor: p.floor as f32,
            lap_scale: (1.0 / f_l) as f32,
            mix_coef: mf(&|m| 2.0 * m.kappa / (p.volume0 * f_l)),
            max_speed_scales: p.max_speed_scales as u32,
            friction: p.friction as f32,
            conservative: (p.pressure_force == crate::model::PressureForce::Conservative) as u32,
            riemann: p.riemann as u32,
            shifting: p.shifting as u32,
            inv_w_dx: (1.0 / kernel.w(p.dx)) as f32,
            shift_scale: crate::solver::cpu::shifting::shifting_scale(p) as f32,
            shift_cap: (crate::solver::cpu::shifting::MAX_SHIFT * p.dx) as f32,
            per_phase: p.per_phase_stiffness as u32,
            reference_density: p.reference_density as f32,
            turbulent_drag: p.turbulent_drag as f32,
            continuity: p.continuity as u32,
            diffusion_coef: (p.density_diffusion * p.h * p.c0) as f32,
            hydrostatic_coef: (p.rho0 / (p.c0 * p.c0)) as f32,
            dfsph: df.is_some() as u32,
            dfsph_cfl_dx: (dfs.cfl * p.dx) as f32,
            dfsph_rest_dt: (dfs.cfl * p.h / p.c0) as f32,
            dfsph_factor_floor: (1.0e-12 * p.mass * p.mass / p.h.powi(2 * p.dimensions as i32 + 2)) as f32,
            dfsph_density_error: dfs.density_error as f32,
            dfsph_divergence_error: dfs.divergence_error as f32,
            dfsph_max_iterations: dfs.max_iterations,
            dfsph_surface_sigma: (crate::solver::cpu::dfsph::SURFACE * p.rho0 / p.mass) as f32,
            _pad3: 0,
            _pad4: 0,
        }
    }
}

/// The GPU clock, `struct Clock` in `shaders/shared/common.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuClock {
    pub remaining: f32,
    pub elapsed: f32,
    pub dt: f32,
    pub last_dt: f32,
    pub steps: u32,
    pub fail_code: u32,
    pub fail_id: u32,
    pub fail_steps: u32,
    /// Simulation time at the start of the batch (for the gravity ramp).
    pub t0: f32,
    /// The step's largest fluid speed (the particle shift's scale).
    pub speed_max: f32,
    /// The density solve's tolerance for this step (`dfsph::density_tolerance`).
    pub density_tolerance: f32,
    pub _pad2: u32,
}

/// The state of one divergence-free pressure solve, `struct Solve` in
/// `shaders/dfsph_solve.wgsl` (the GPU mirror of `dfsph::solve` and its conjugate
/// gradients): kept on the GPU, which computes the scalars; the host reads it to know when
/// the iterations and the active set's passes are done.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuSolve {
    /// 0: the density solve, 1: the divergence solve.
    pub kind: u32,
    pub tolerance: f32,
    /// This pass's iteration limit, its iterations, every pass's.
    pub budget: u32,
    pub iterations: u32,
    pub total: u32,
    /// [`GpuSolve::RUNNING`], [`GpuSolve::STOPPED`] (this pass's conjugate gradients) or
    /// [`GpuSolve::SETTLED`] (its starting pressure already met the tolerance over the
    /// whole fluid: the solve is done).
    pub done: u32,
    /// The active set's last pass changed it (1), and the passes so far.
    pub changed: u32,
    pub passes: u32,
    /// The mean error left (relative), r.z, the step and beta of the iteration.
    pub error: f32,
    pub rz: f32,
    pub step: f32,
    pub beta: f32,
}

impl GpuSolve {
    /// The values of `done`, as `shaders/dfsph_solve.wgsl` names them.
    pub const RUNNING: u32 = 0;
    pub const STOPPED: u32 = 1;
    pub const SETTLED: u32 = 2;
}

/// The reduction record, `struct Partial` in `shaders/shared/reduction.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Default, Pod, Zeroable)]
pub struct GpuPartial {
    pub mass: f32,
    pub kinetic: f32,
    pub potential: f32,
    pub compression_sum: f32,
    pub compression_max: f32,
    pub speed_max: f32,
    pub accel_max: f32,
    pub front_max: f32,
    pub phi_sum: f32,
    pub air_sum: f32,
    pub mixing_volume: f32,
    pub core_front: f32,
    pub cloud_front: f32,
    pub cloud_top: f32,
    pub phi_min: f32,
    pub phi_max: f32,
    pub bad_id: u32,
    pub bad_code: u32,
    pub internal: f32,
    pub _pad1: u32,
}

/// One digit pass of the radix sort ([`super::sort`]), `struct Params` in
/// `shaders/shared/radix.wgsl`.
#[repr(C)]
#[derive(Clone, Copy, Debug, Pod, Zeroable)]
pub struct RadixParams {
    /// Number of keys.
    pub n: u32,
    /// Blocks of 256 keys: `ceil(n / 256)`.
    pub num_blocks: u32,
    /// Bit offset of this pass's digit.
    pub shift: u32,
    /// `0xF`, or fewer bits in the last pass when the key width is not a multiple of 4.
    pub digit_mask: u32,
    /// 1 in the first pass: the values are the original indices.
    pub first_pass: u32,
    /// Histogram entries: `16 * num_blocks`.
    pub scan_len: u32,
    /// 1024-entry chunks of the histogram scan: `ceil(scan_len / 1024)`.
    pub num_chunks: u32,
    pub _pad: u32,
}
