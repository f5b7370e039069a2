//! 2-D scenes against their 3-D periodic slabs, and the 2-D rest lattice.
//!
//! A 2-D run models the plane a periodic slab models with many layers: on the same scene
//! at the same in-plane spacing, the two must tell the same story per metre of depth. They
//! are not the same discretisation (the slab's kernel is the 3-D one summed over its
//! layers, not the 2-D one), so they agree to the discretisation's error, not to rounding.
mod common;

use common::*;
use powder::model::{KernelKind, kernel::Kernel};
use powder::record::Diagnostics;
use powder::scene::resolve::Overrides;

const A: f64 = 0.05715;

/// The dam break at a/`across` as a 2-D scene and as the slab of examples/dam_break.toml
/// `layers` spacings deep (2-D: examples/dam_break_2d.toml), on the CPU reference, to
/// T = t sqrt(2g/a) = 2.
fn dam_break_pair(across: u32, layers: u32) -> (Vec<Diagnostics>, Vec<Diagnostics>, f64, f64) {
    let dx = A / across as f64;
    let depth = dx * layers as f64;
    let until = Overrides { until: Some(2.0 / (2.0 * 9.81 / A).sqrt()), ..Default::default() };
    let flat = scene_text("dam_break_2d.toml", &[("spacing = 0.00142875", &format!("spacing = {dx}"))]);
    let slab = scene_text(
        "dam_break.toml",
        &[
            ("spacing = 0.0028575", &format!("spacing = {dx}")),
            ("max = [0.28575, 0.142875, 0.02]", &format!("max = [0.28575, 0.142875, {depth}]")),
            ("max = [0.05715, 0.1143, 0.02]", &format!("max = [0.05715, 0.1143, {depth}]")),
        ],
    );
    let dir = tempfile::tempdir().unwrap();
    let (r2, r3) = (resolve(&flat, &until), resolve(&slab, &until));
    assert_eq!((r2.params.dimensions, r3.params.dimensions), (2, 3));
    assert_eq!(r3.fluid_particles, r2.fluid_particles * layers as usize, "the slab is the plane's lattice, layer by layer");
    let d2 = run_to_log(Which::Cpu, &r2, &flat, dir.path(), "plane").diagnostics().unwrap();
    let d3 = run_to_log(Which::Cpu, &r3, &slab, dir.path(), "slab").diagnostics().unwrap();
    (d2, d3, depth, dx)
}

#[test]
fn a_2d_run_agrees_with_its_periodic_slab() {
    let (d2, d3, depth, dx) = dam_break_pair(12, 8);
    assert_eq!(d2.len(), d3.len(), "both sample at the same times");
    let m2 = d2[0].total_mass;
    let m3 = d3[0].total_mass / depth;
    // Mass per metre of depth: both hold rho0 V0 per particle, V0 the inverse kernel sum on
    // the rest lattice; the square and cubic lattice sums at h/dx = 1.3 differ by 0.1 %
    // (1.0105 and 1.0095 dx^-D).
    let mass = (m2 - m3) / m3;
    eprintln!("mass per metre: 2-D {m2:.6} kg/m, slab {m3:.6} kg/m ({:+.3} %)", mass * 100.0);
    assert!(mass.abs() < 0.002, "mass per metre differs by {:.3} %", mass * 100.0);

    let (mut front, mut speed, mut energy, mut compression) = (0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let v_scale = (2.0 * 9.81 * 2.0 * A).sqrt();
    for (a, b) in d2.iter().zip(&d3) {
        assert!((a.t - b.t).abs() < 1e-12);
        front = front.max((a.front_position - b.front_position).abs() / dx);
        speed = speed.max((a.max_speed - b.max_speed).abs() / v_scale);
        // Kinetic energy per unit mass, against the free-fall scale g (2a).
        let (ea, eb) = (a.kinetic_energy / a.total_mass, b.kinetic_energy / b.total_mass);
        energy = energy.max((ea - eb).abs() / (9.81 * 2.0 * A));
        compression = compression.max((a.density_error_max - b.density_error_max).abs());
    }
    eprintln!(
        "2-D vs slab, worst over the run: front {front:.3} dx, top speed {:.2} % of sqrt(2 g 2a), specific kinetic energy {:.3} % of g 2a, density error max {compression:.2e}",
        speed * 100.0,
        energy * 100.0
    );
    // Bounds, from the measured differences (a/12, 8 layers: front 0.16 dx, specific
    // kinetic energy 0.16 % of g 2a, top speed 5.4 %, density error 5.5e-3) with a margin of
    // two to three; see the module doc for why they are not rounding-sized. The top speed
    // and the largest compression are single particles at the splashing tip, hence wider.
    // A 2-D kernel with the 3-D normalisation, or a walk that misses cells, is off by tens
    // of percent in every one.
    assert!(front < 0.5, "fronts differ by {front:.2} dx");
    assert!(speed < 0.12, "top speeds differ by {:.2} %", speed * 100.0);
    assert!(energy < 0.005, "specific kinetic energies differ by {:.2} % of g 2a", energy * 100.0);
    assert!(compression < 0.01, "density errors differ by {compression:.2e}");
}

/// The 2-D kernels on the square rest lattice: their sum is the continuum's 1/dx^2 to the
/// lattice's sampling (1 % at h/dx = 1.3), and the particle volume 1 / that sum makes a
/// fluid at rest start exactly at rest density on both backends: an interior particle's
/// summation density is rho0.
#[test]
fn the_2d_rest_lattice_starts_at_rest_density() {
    let dx = 0.01;
    for kind in [KernelKind::WendlandC2, KernelKind::CubicSpline] {
        let s = Kernel::new(kind, 1.3 * dx, 2).lattice_sum(dx) * dx * dx;
        eprintln!("{kind:?}: 2-D lattice sum x dx^2 = {s:.5}");
        assert!((s - 1.0).abs() < 0.015, "{kind:?}: {s}");
    }
    let text = r#"
name = "rest"
[domain]
dimensions = 2
min = [0.0, 0.0]
max = [0.1, 0.1]
periodic = [true, true]
[gravity]
vector = [0.0, 0.0]
[[fluid]]
min = [0.0, 0.0]
max = [0.1, 0.1]
[resolution]
spacing = 0.005
[numerics]
sound_speed = 1.0
[output]
end_time = 0.01
frame_every = 0.01
"#;
    let res = resolve(text, &Overrides::default());
    assert_eq!(res.fluid_particles, 400);
    for (which, tol) in [(Which::Cpu, 1e-12), (Which::Gpu, 1e-6)] {
        let mut b = backend(which, &res);
        let a = b.advance(0.0, 1.0, 1).unwrap();
        assert!(a.failure.is_none());
        let f = b.frame(0.0, 0).unwrap();
        let worst = f.density.iter().map(|&r| (r as f64 / res.params.rho0 - 1.0).abs()).fold(0.0, f64::max);
        eprintln!("{which:?}: periodic 2-D box at rest, worst |rho/rho0 - 1| = {worst:.2e}");
        // f64: rounding only; f32: a 20-term sum in single precision.
        assert!(worst < tol, "{which:?}: density off rest by {worst:.2e}");
    }
}
