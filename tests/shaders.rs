//! The WGSL side of the GPU path, checked without a GPU: every pass assembles (imports
//! expanded, for every kernel) into a module naga parses and validates, and each WGSL record
//! the host writes or reads has exactly the layout of its `#[repr(C)]` Rust twin in
//! `src/solver/gpu/params.rs`, member by member and by name.
//!
//! Why: a shader that does not compile is otherwise found only on a machine with a GPU
//! adapter, and a layout mismatch (a field added, removed or moved on one side only) is not
//! found by any compiler at all: the GPU would read every later field from the wrong bytes.

use std::collections::BTreeMap;
use std::mem::{offset_of, size_of};

use powder::scene::KernelKind;
use powder::solver::gpu::params::{GpuClock, GpuParams, GpuPartial, GpuSolve, RadixParams};
use powder::solver::gpu::shaders::{KERNELS, assemble, pass_names};
use wgpu::naga;

/// Parses and validates `source` (named `what` in a failure), as wgpu would.
fn validate(what: &str, source: &str) -> naga::Module {
    let module = naga::front::wgsl::parse_str(source)
        .unwrap_or_else(|e| panic!("{what} does not parse:\n{}", e.emit_to_string(source)));
    naga::valid::Validator::new(naga::valid::ValidationFlags::all(), naga::valid::Capabilities::default())
        .validate(&module)
        .unwrap_or_else(|e| panic!("{what} does not validate:\n{}", e.emit_to_string(source)));
    module
}

fn pass_module(kernel: KernelKind, pass: &str) -> naga::Module {
    let source = assemble(Some(kernel), pass).unwrap_or_else(|e| panic!("{pass} ({kernel:?}): {e}"));
    validate(&format!("pass {pass} ({kernel:?})"), &source)
}

#[test]
fn every_pass_assembles_and_validates_for_every_kernel() {
    for kernel in KERNELS {
        for pass in pass_names() {
            pass_module(kernel, pass);
        }
    }
}

/// Without a kernel a pass either needs none (the sort, the integrator, the reduction) or
/// says that it imports one.
#[test]
fn a_pass_without_a_kernel_validates_or_names_the_kernel_import() {
    for pass in pass_names() {
        match assemble(None, pass) {
            Ok(source) => {
                validate(pass, &source);
            }
            Err(e) => {
                let m = e.to_string();
                assert!(m.contains(pass) && m.contains("#import kernel"), "{m}");
            }
        }
    }
    assert!(assemble(None, "radix_scatter").is_ok());
    assert!(assemble(None, "density").is_err());
    let m = assemble(Some(KernelKind::WendlandC2), "no_such_pass").unwrap_err().to_string();
    assert!(m.contains("no_such_pass"), "{m}");
}

#[test]
fn the_kernel_import_picks_the_scenes_kernel() {
    let wendland = assemble(Some(KernelKind::WendlandC2), "density").unwrap();
    let cubic = assemble(Some(KernelKind::CubicSpline), "density").unwrap();
    assert!(wendland.contains("shared/kernel_wendland_c2.wgsl") && !wendland.contains("kernel_cubic_spline"));
    assert!(cubic.contains("shared/kernel_cubic_spline.wgsl") && !cubic.contains("kernel_wendland_c2"));
}

/// Every `.wgsl` file directly under `shaders/` is a pass the builder knows (the render
/// shader aside, which src/render/gpu.rs loads itself), so no pass is left out of the checks
/// above and no stale file lingers.
#[test]
fn every_pass_file_is_registered() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("shaders");
    let known: Vec<&str> = pass_names().collect();
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "wgsl") {
            let stem = path.file_stem().unwrap().to_str().unwrap();
            assert!(stem == "render_particles" || known.contains(&stem), "{} is not in shaders::PASSES", path.display());
        }
    }
}

#[test]
fn the_render_shader_validates() {
    validate("render_particles.wgsl", include_str!("../shaders/render_particles.wgsl"));
}

/// A struct's members as name -> byte offset, and its size.
struct Layout {
    members: BTreeMap<String, usize>,
    size: usize,
}

/// The layout of the WGSL struct `name` in `module`.
fn wgsl_layout(module: &naga::Module, name: &str) -> Layout {
    let ty = module.types.iter().map(|(_, t)| t).find(|t| t.name.as_deref() == Some(name));
    let Some(naga::Type { inner: naga::TypeInner::Struct { members, span }, .. }) = ty else {
        panic!("no WGSL struct {name}");
    };
    let members = members.iter().map(|m| (m.name.clone().expect("named member"), m.offset as usize)).collect();
    Layout { members, size: *span as usize }
}

/// The layout of a Rust struct from its fields' names; list every field.
macro_rules! rust_layout {
    ($t:ty { $($field:ident),* $(,)? }) => {
        Layout {
            members: [$((stringify!($field).to_string(), offset_of!($t, $field))),*].into_iter().collect(),
            size: size_of::<$t>(),
        }
    };
}

/// The same members at the same offsets, by name, and the same size.
fn assert_same_layout(what: &str, wgsl: Layout, rust: Layout) {
    for (name, &offset) in &wgsl.members {
        match rust.members.get(name) {
            None => panic!("{what}: WGSL member {name} (offset {offset}) has no Rust field of that name"),
            Some(&r) => assert_eq!(r, offset, "{what}.{name}: offset {r} in Rust, {offset} in WGSL"),
        }
    }
    for name in rust.members.keys() {
        assert!(wgsl.members.contains_key(name), "{what}: Rust field {name} has no WGSL member of that name");
    }
    assert_eq!(rust.size, wgsl.size, "{what}: {} bytes in Rust, {} in WGSL", rust.size, wgsl.size);
}

#[test]
fn sph_params_match_gpu_params() {
    let rust = rust_layout!(GpuParams {
        n_fluid, n_wall, n_cells, no_slip, dims, periodic, off_lo, off_hi, grid_origin, cell_size,
        domain_min, domain_max, domain_len, gravity, front_dir, up, h, kernel_norm, mass, volume0,
        rho0, eos_b, gamma, c0, mu, alpha, cfl, max_speed, nu, wall_thickness, clamp_negative,
        support2, gravity_ramp, pressure_scale, two_phase, rho_plus, rho_minus, mu_plus, mu_minus,
        kappa, coupling_coef, loglap_coef, c_max, core_phi, cloud_phi, floor, lap_scale, mix_coef,
        max_speed_scales, friction, conservative, riemann, shifting, inv_w_dx, shift_scale, shift_cap, per_phase, reference_density, turbulent_drag, continuity,
        diffusion_coef, hydrostatic_coef, dfsph, dfsph_cfl_dx, dfsph_rest_dt, dfsph_factor_floor,
        dfsph_density_error, dfsph_divergence_error, dfsph_max_iterations, dfsph_surface_sigma, _pad3, _pad4,
    });
    assert_same_layout("Params", wgsl_layout(&pass_module(KernelKind::WendlandC2, "density"), "Params"), rust);
}

#[test]
fn clock_matches_gpu_clock() {
    let rust = rust_layout!(GpuClock {
        remaining, elapsed, dt, last_dt, steps, fail_code, fail_id, fail_steps, t0, speed_max, density_tolerance, _pad2,
    });
    assert_same_layout("Clock", wgsl_layout(&pass_module(KernelKind::WendlandC2, "forces"), "Clock"), rust);
}

#[test]
fn partial_matches_gpu_partial() {
    let rust = rust_layout!(GpuPartial {
        mass, kinetic, potential, compression_sum, compression_max, speed_max, accel_max, front_max,
        phi_sum, air_sum, mixing_volume, core_front, cloud_front, cloud_top, phi_min, phi_max, bad_id,
        bad_code, internal, _pad1,
    });
    assert_same_layout("Partial", wgsl_layout(&pass_module(KernelKind::WendlandC2, "reduce_partials"), "Partial"), rust);
}

#[test]
fn solve_matches_gpu_solve() {
    let rust = rust_layout!(GpuSolve { kind, tolerance, budget, iterations, total, done, changed, passes, error, rz, step, beta });
    assert_same_layout("Solve", wgsl_layout(&pass_module(KernelKind::WendlandC2, "dfsph_solve"), "Solve"), rust);
}

#[test]
fn radix_params_match_radix_params() {
    let rust = rust_layout!(RadixParams { n, num_blocks, shift, digit_mask, first_pass, scan_len, num_chunks, _pad });
    for pass in ["radix_histogram", "radix_scan_blocks", "radix_scan_sums", "radix_scatter"] {
        let module = validate(pass, &assemble(None, pass).unwrap());
        let rust = Layout { members: rust.members.clone(), size: rust.size };
        assert_same_layout(&format!("{pass}: Params"), wgsl_layout(&module, "Params"), rust);
    }
}
